"""quadflow.sweep: a full factorial over named parameters as a DataFrame whose rows are the metrics of separate
quadflow.simulate runs; and the analysis functions at the top level (quadflow.trim, linearize, loops, tune)."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import quadflow
from quadflow.blocks.core.errors import QuadflowError

ROOT = Path(__file__).resolve().parents[2]
PI_LOOP = ROOT / "diagrams" / "analysis" / "pi_loop.yaml"


def test_sweep_rows_are_separate_runs():
    table = quadflow.sweep(PI_LOOP, kp=[0.2, 0.4, 0.8], ki=[0.1, 0.3, 0.9])
    assert isinstance(table, pd.DataFrame) and len(table) == 9
    assert sorted(zip(table["kp"], table["ki"])) == [(a, b) for a in (0.2, 0.4, 0.8) for b in (0.1, 0.3, 0.9)]
    assert (table["status"] == "completed").all()
    for _, row in table.iterrows():
        alone = quadflow.simulate(PI_LOOP, {"kp": repr(row["kp"]), "ki": repr(row["ki"])}).metrics
        for name in ("iae", "effort_rms", "overshoot_pct"):
            assert row[name] == alone[name], (row["kp"], row["ki"], name)
    assert table.attrs["folder"] is None            # no folder left behind without out=


def test_sweep_of_a_diagram_built_in_python_with_fixed_values(tmp_path):
    d = {"diagram": "lag", "parameters": {"tau": 1.0, "gain": 1.0},
         "solver": {"method": "rk4", "step": 0.001, "stop": 2},
         "blocks": {"src": {"type": "Step", "time": 0, "final": "gain"},
                    "lag": {"type": "TransferFunction", "num": [1], "den": ["tau", 1]}},
         "connections": ["src.out -> lag.in"], "log": ["lag.out"],
         "metrics": [{"name": "y_end", "kind": "final", "signal": "lag.out"}]}
    table = quadflow.sweep(d, tau=np.array([0.5, 2.0]), fixed={"gain": 3}, stop=1, out=tmp_path / "s")
    assert list(table["tau"]) == [0.5, 2.0]
    for _, r in table.iterrows():                   # y(1) = gain (1 - exp(-1 / tau)), rk4 at 1 ms
        assert r["y_end"] == pytest.approx(3 * (1 - math.exp(-1 / r["tau"])), abs=1e-9)
    assert (tmp_path / "s" / "results.parquet").is_file() and table.attrs["folder"]


def test_sweep_levels_from_one_expression_and_the_grid_mapping():
    table = quadflow.sweep(PI_LOOP, {"kp": "linspace(0.2, 0.6, 3)"}, metrics=["iae"])
    assert len(table) == 3 and "effort_rms" not in table.columns and table["iae"].notna().all()


def test_sweep_refuses_what_it_cannot_run():
    with pytest.raises(QuadflowError, match="at least one parameter"):
        quadflow.sweep(PI_LOOP)
    with pytest.raises(QuadflowError, match="kp: expected at least one value"):
        quadflow.sweep(PI_LOOP, kp=[])
    with pytest.raises(QuadflowError, match="'kq' is not a parameter of pi_loop.yaml"):
        quadflow.sweep(PI_LOOP, kq=[1, 2])


def test_the_analysis_functions_are_at_the_top():
    from quadflow.runner.analysis.linearize import linearize
    from quadflow.runner.analysis.trim import trim
    for name in ("sweep", "trim", "linearize", "loops", "tune"):
        assert callable(getattr(quadflow, name)) and name in quadflow.__all__
    top = quadflow.linearize(PI_LOOP, ["pid.out"], ["pid.out"], openings=["pid.out"], ts=0.05,
                             overrides={"kp": "0.5"})
    ref = linearize(PI_LOOP, ["pid.out"], ["pid.out"], openings=["pid.out"], ts=0.05, overrides={"kp": "0.5"})
    for a, b in ((top.A, ref.A), (top.B, ref.B), (top.C, ref.C), (top.D, ref.D)):
        np.testing.assert_array_equal(a, b)
    # YAML text is a diagram too (loaded here, the overrides applied)
    text_sys = quadflow.linearize(PI_LOOP.read_text(), ["pid.out"], ["pid.out"], openings=["pid.out"], ts=0.05,
                                  overrides={"kp": "0.5"})
    np.testing.assert_array_equal(text_sys.A, ref.A)
    hover = ROOT / "diagrams" / "analysis" / "mass_spring_damper.yaml"
    assert type(quadflow.trim(hover)) is type(trim(hover))


def test_top_level_loops_matches_the_command(tmp_path, capsys):
    from quadflow.runner.cli import main
    file = tmp_path / "loops.yaml"
    file.write_text(f"diagram: {PI_LOOP}\nts: 0.05\nloops:\n  pi: {{break_at: pid.out}}\n")
    rows = quadflow.loops(file)
    assert [r["loop"] for r in rows] == ["pi"] and rows[0]["closed_loop_stable"]
    assert main(["loops", str(file), "--json", str(tmp_path / "l.json")]) == 0
    import json
    cli = json.loads((tmp_path / "l.json").read_text())
    assert cli[0]["phase_margin_deg"] == rows[0]["phase_margin_deg"]
    assert cli[0]["gain_crossover_rad_s"] == rows[0]["gain_crossover_rad_s"]
