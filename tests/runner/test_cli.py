"""The command line over the Python API: run with --out, check, draw, blocks, schema."""
from __future__ import annotations

import json
from pathlib import Path

import jsonschema
import numpy as np
import pytest
import yaml

from quadflow.runner.cli import main
from quadflow.runner.results.schema import diagram_schema

ROOT = Path(__file__).resolve().parents[2]
DIAGRAM = """
diagram: first_order
description: a first-order lag driven by a step
parameters: {tau: 0.5}
solver: {method: rk4, step: 0.001, stop: 3}
blocks:
  src: {type: Step, time: 0}
  lag: {type: TransferFunction, num: [1], den: [tau, 1]}
connections: [src.out -> lag.in]
log: [src.out, lag.out]
plots:
  - {title: Step response, signals: [src.out, lag.out], ylabel: "y"}
"""


def test_run_writes_results_record_and_plots(write, tmp_path, capsys):
    path = write("fo.yaml", DIAGRAM)
    out = tmp_path / "res"
    assert main(["run", str(path), "--out", str(out), "--set", "tau=0.25"]) == 0
    files = {p.name for p in out.iterdir()}
    assert {"signals.npz", "signals.csv", "run.json", "step_response.png"} <= files
    data = np.load(out / "signals.npz")
    t, y = data["time"], data["lag.out"]
    assert np.max(np.abs(y - (1 - np.exp(-t / 0.25)))) < 1e-9   # analytic step response, tau overridden
    rec = json.loads((out / "run.json").read_text())
    assert rec["parameters"]["tau"] == 0.25 and rec["status"] == "completed"
    assert len(rec["sha256"]) == 64 and rec["solver"]["method"] == "rk4"
    assert rec["versions"]["numpy"] == np.__version__
    header = (out / "signals.csv").read_text().splitlines()[0]
    assert header == "time,src.out,lag.out"


def test_failed_run_still_writes_and_exits_nonzero(write, tmp_path, capsys):
    path = write("boom.yaml", """
        diagram: boom
        solver: {method: rk4, step: 0.01, stop: 100}
        blocks:
          x: {type: Integrator, initial: 1}
          g: {type: Gain, gain: 200}
        connections: [x.out -> g.in, g.out -> x.in]
        log: [x.out]
        """)
    code = main(["run", str(path), "--out", str(tmp_path / "r")])
    err = capsys.readouterr().err
    assert code == 1 and "NaN or infinite" in err and "at t =" in err
    rec = json.loads((tmp_path / "r" / "run.json").read_text())
    assert rec["status"] == "failed" and rec["rows"] > 0


def test_draw_blocks_schema(write, tmp_path, capsys):
    path = write("fo.yaml", DIAGRAM)
    assert main(["draw", str(path), "--out", str(tmp_path / "d.png")]) == 0
    assert (tmp_path / "d.png").read_bytes()[:4] == b"\x89PNG"
    assert main(["blocks", "Gain", "Integrator"]) == 0
    out = capsys.readouterr().out
    assert "Gain: y = k u" in out and "param  gain (any, default 1.0)" in out
    assert "in     in (scalar, float), no feedthrough" in out          # Integrator's input
    assert main(["schema", "--out", str(tmp_path / "s.json")]) == 0
    schema = json.loads((tmp_path / "s.json").read_text())
    jsonschema.Draft202012Validator.check_schema(schema)


def _diagrams():
    return sorted(p for p in (ROOT / "diagrams").rglob("*.yaml"))


def test_every_shipped_diagram_validates_against_the_schema():
    validator = jsonschema.Draft202012Validator(diagram_schema())
    files = _diagrams()
    assert files, "no diagrams shipped"
    for f in files:
        doc = yaml.safe_load(f.read_text())
        if not isinstance(doc, dict) or "blocks" not in doc:
            continue          # FIS twins and other data files are not diagrams
        errors = sorted(validator.iter_errors(doc), key=str)
        assert not errors, f"{f.name}: {errors[0].message} at {list(errors[0].path)}"


def test_schema_rejects_unknown_block_parameter():
    validator = jsonschema.Draft202012Validator(diagram_schema())
    bad = yaml.safe_load(DIAGRAM)
    bad["blocks"]["lag"]["numerator"] = [1]
    assert list(validator.iter_errors(bad))


def test_help_and_no_command(capsys):
    with pytest.raises(SystemExit) as info:
        main(["--help"])
    assert info.value.code == 0
    assert "run" in capsys.readouterr().out
    assert main([]) == 2


def test_xy_plot_with_one_x_per_signal(write, tmp_path):
    path = write("xy.yaml", """
        diagram: circle
        solver: {method: rk4, step: 0.01, stop: 6.3}
        blocks:
          c: {type: Sine, frequency: 1, phase: pi / 2}
          s: {type: Sine, frequency: 1}
          c2: {type: Gain, gain: 2}
          s2: {type: Gain, gain: 2}
        connections: [c.out -> c2.in, s.out -> s2.in]
        log: [c.out, s.out, c2.out, s2.out]
        plots:
          - {title: Two circles, x: [c.out, c2.out], signals: [s.out, s2.out], equal_axes: true, file: xy.png}
        """)
    assert main(["run", str(path), "--out", str(tmp_path / "o")]) == 0
    assert (tmp_path / "o" / "xy.png").read_bytes()[:4] == b"\x89PNG"
    bad = write("bad.yaml", path.read_text().replace("x: [c.out, c2.out]", "x: [c.out, nope.out]"))
    assert main(["check", str(bad)]) == 2
