"""Units checked across wires (a warning, or an error with --strict-units), and plots that do what they say:
Scope figures with their title and labels, --plot/--no-plot, discrete signals as steps, legends with block,
port and unit."""
from __future__ import annotations

import math

import numpy as np
import pytest

from quadflow.runner.api import compile, simulate
from quadflow.runner.cli import main
from quadflow.runner.results.plots import draw_figure, figure_specs
from quadflow.runner.model.units import UnitSyntaxError, parse_unit, same_unit

WIRED = """
diagram: wired
solver: {method: rk4, step: 0.01, stop: 0.2}
blocks:
  here: {type: Constant, value: [0, 0, 0]}
  wall: {type: WallTurbulence, point: [1, 0, 0], normal: [-1, 0, 0], sample_time: 0.05}
  wind: {type: Wind, sample_time: 0.05}
connections:
  - here.out -> wall.position
  - wall.v_turb -> wind.v_drone
  - wall.force -> wind.v_extra
log: [wind.v_wind]
"""


def test_unit_algebra_by_hand():
    n = parse_unit("N")
    assert n.dim == parse_unit("kg m/s^2").dim == parse_unit("kg m s^-2").dim and n.scale == 1.0
    assert math.isclose(parse_unit("deg").scale, math.pi / 180)
    assert math.isclose(parse_unit("RPM").scale / parse_unit("rad/s").scale, 2 * math.pi / 60)
    assert same_unit("m/s", "m s^-1") and same_unit("1/s", "Hz") and same_unit("N m/(rad/s)^2", "kg m^2/rad^2")
    assert not same_unit("rad", "deg") and not same_unit("m/s", "N") and not same_unit("RPM", "rad/s")
    assert math.isclose(parse_unit("rad/s/sqrt(Hz)").dim[2], -0.5)
    with pytest.raises(UnitSyntaxError):
        parse_unit("furlong")


def test_a_unit_mismatch_is_a_warning_by_default(write, capsys):
    path = write("wired.yaml", WIRED)
    plan = compile(path)
    assert [m for m, _w in plan.unit_problems] == [
        "unit mismatch: wall.force is in N but wind.v_extra expects m/s"]
    assert plan.unit_problems[0][1].line == 10                 # the wire's line
    assert main(["check", str(path)]) == 0
    err = capsys.readouterr().err
    assert "warning: " in err and "wired.yaml:10: unit mismatch: wall.force is in N but wind.v_extra expects m/s" in err
    assert "v_turb" not in err                                 # m/s into m/s is fine


def test_strict_units_make_it_an_error(write, capsys):
    path = write("wired.yaml", WIRED)
    assert main(["check", str(path), "--strict-units"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "wired.yaml:10: unit mismatch: wall.force is in N" in err[0]
    assert main(["run", str(path), "--strict-units"]) == 2
    ok = write("ok.yaml", WIRED.replace("  - wall.force -> wind.v_extra\n", ""))
    assert main(["check", str(ok), "--strict-units"]) == 0
    assert "warning" not in capsys.readouterr().err


def test_the_flagship_has_no_unit_mismatch():
    from pathlib import Path
    root = Path(__file__).resolve().parents[2]
    assert compile(root / "diagrams" / "hybrid_flight.yaml", strict_units=True).unit_problems == []


SCOPED = """
diagram: scoped
solver: {method: rk4, step: 0.001, stop: 1}
blocks:
  sine: {type: Sine, frequency: 6.283185307179586}
  hold: {type: ZeroOrderHold, sample_time: 0.1}
  here: {type: Constant, value: [0, 0, 0]}
  wall: {type: WallTurbulence, point: [2, 0, 0], normal: [-1, 0, 0], sample_time: 0.1}
  sc: {type: Scope, inputs: 2, title: Sampled sine, ylabel: volts, labels: [continuous, held]}
  sc2: {type: Scope, inputs: 1}
connections:
  - sine.out -> hold.in, sc.in1
  - hold.out -> sc.in2
  - here.out -> wall.position
  - wall.distance -> sc2.in1
"""


def _lines(ax):
    return {l.get_label(): l for l in ax.get_lines()}


def test_a_diagram_with_only_scopes_writes_their_figures(write, tmp_path, capsys):
    path = write("scoped.yaml", SCOPED)
    out = tmp_path / "res"
    assert main(["run", str(path), "--out", str(out), "--no-progress"]) == 0
    assert (out / "sc.png").read_bytes()[:4] == b"\x89PNG" and (out / "sc2.png").exists()
    res = simulate(path)
    specs = {s["_scope"]: s for s in figure_specs(res)}
    fig = draw_figure(res, specs["sc"])
    ax = fig.axes[0]
    assert ax.get_title() == "Sampled sine" and ax.get_ylabel() == "volts" and ax.get_xlabel() == "time (s)"
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["continuous", "held"]
    fig2 = draw_figure(res, specs["sc2"])
    ax2 = fig2.axes[0]
    assert ax2.get_title() == "sc2"                              # no title: the block's name
    assert [t.get_text() for t in ax2.get_legend().get_texts()] == ["wall.distance (m)"]   # driver and unit
    assert ax2.get_ylabel() == "m"
    np.testing.assert_allclose(_lines(ax2)["wall.distance (m)"].get_ydata(), 2.0)   # 2 m from the wall


def test_discrete_signals_are_drawn_as_steps(write):
    res = simulate(write("scoped.yaml", SCOPED))
    spec = next(s for s in figure_specs(res) if s.get("_scope") == "sc")
    lines = _lines(draw_figure(res, spec).axes[0])
    assert lines["held"].get_drawstyle() == "steps-post"
    assert lines["continuous"].get_drawstyle() == "default"
    held = lines["held"].get_ydata()
    t = res.time
    k = np.floor(t / 0.1 + 1e-9) * 0.1                          # zero-order hold of sin(2 pi t) at 10 Hz
    np.testing.assert_allclose(held, np.sin(2 * np.pi * k), atol=1e-12)


def test_declared_plot_legends_name_block_port_and_unit(write):
    text = SCOPED + "log: [wall.distance, wall.force, hold.out]\nplots:\n" \
        "  - {title: Wall, signals: [wall.distance, 'wall.force[0]', hold.out], file: wall.png}\n"
    res = simulate(write("p.yaml", text))
    spec = next(s for s in figure_specs(res) if s.get("title") == "Wall")
    ax = draw_figure(res, spec).axes[0]
    assert [t.get_text() for t in ax.get_legend().get_texts()] == [
        "wall.distance (m)", "wall.force[0] (N)", "hold.out"]
    assert ax.get_ylabel() == ""                                  # no common unit: no guessed label


def test_plot_and_no_plot(write, tmp_path, capsys, monkeypatch):
    path = write("scoped.yaml", SCOPED)
    assert main(["run", str(path), "--out", str(tmp_path / "a"), "--no-plot"]) == 0
    assert not list((tmp_path / "a").glob("*.png")) and (tmp_path / "a" / "signals.npz").exists()
    monkeypatch.chdir(tmp_path)
    assert main(["run", str(path), "--plot"]) == 0                # no --out: the figures only
    assert sorted(p.name for p in (tmp_path / "scoped_plots").iterdir()) == ["sc.png", "sc2.png"]
    assert "wrote 2 plots to scoped_plots/" in capsys.readouterr().out
    assert main(["run", str(path)]) == 0                          # neither: nothing written
    assert not (tmp_path / "signals.npz").exists()
