"""No silent wrong answer: a NaN or infinity in any signal (logged or not) or state stops the run with the time
and the block that produced it; unknown YAML tags are refused; run.json holds exact values that do not fit a
float as text."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from quadflow.runner.api import simulate
from quadflow.runner.cli import main

pytestmark = [pytest.mark.usefixtures("plan_form"),   # both forms of the interpreted tier's code
              pytest.mark.both_tiers]              # and the compiled tier, compared (tests/conftest.py)

DATA = Path(__file__).parent / "data"


@pytest.fixture
def nan_dir(tmp_path):
    shutil.copy(DATA / "nan_blocks.py", tmp_path / "nan_blocks.py")
    return tmp_path


def diagram(bad: str, solver: str = "{method: rk4, step: 0.01, stop: 1}", extra: str = "") -> str:
    return f"""diagram: nan
imports: [nan_blocks.py]
solver: {solver}
blocks:
  src: {{type: Sine, frequency: 1}}
  bad: {bad}
  sat: {{type: Saturation, upper: 1, lower: -1}}
  lag: {{type: TransferFunction, num: [1], den: [0.2, 1]}}
  g: {{type: Gain, gain: 2}}
{extra}connections: [src.out -> bad.in, src.out -> sat.in, sat.out -> lag.in, bad.out -> g.in]
log: [lag.out, g.out]
"""


@pytest.mark.parametrize("value, kind", [("nan", "float"), ("inf", "float"), ("-inf", "tuple"),
                                          ("nan", "array")])
@pytest.mark.parametrize("solver", ["{method: rk4, step: 0.01, stop: 1}", "{method: dopri5, stop: 1, "
                                    "log_interval: 0.01, max_step: 0.01}"])
def test_an_unlogged_signal_that_goes_bad_stops_the_run(nan_dir, value, kind, solver):
    path = nan_dir / "d.yaml"
    path.write_text(diagram(f"{{type: BadAt, at: 0.5, value: {value}, kind: {kind}}}", solver))
    res = simulate(path, raise_on_error=False)
    assert res.status == "failed"           # blamed on the block that produced it, not on g downstream
    assert res.error.block == "bad" and res.error.time == pytest.approx(0.5)
    assert "signal bad.out became NaN or infinite" in str(res.error) and "d.yaml:6" in str(res.error)
    assert res.time[-1] < 0.5 + 1e-9                        # nothing after the bad step was logged


def test_a_nan_that_vanishes_downstream_is_still_caught(nan_dir):
    # the NaN feeds only the comparison of a Switch, which then selects a finite input: the logged output
    # would look fine, but a signal of the run was NaN
    extra = "  sw: {type: Switch, threshold: 0}\n"
    text = diagram("{type: BadAt, at: 0.25}", extra=extra).replace(
        "bad.out -> g.in]", "src.out -> g.in, src.out -> sw.in1, bad.out -> sw.ctrl, src.out -> sw.in3]")
    text = text.replace("log: [lag.out, g.out]", "log: [lag.out, sw.out]")
    (nan_dir / "d.yaml").write_text(text)
    res = simulate(nan_dir / "d.yaml", raise_on_error=False)
    assert res.status == "failed" and res.error.block == "bad" and res.error.time == pytest.approx(0.25)


def test_a_state_that_blows_up_names_its_block(tmp_path):
    (tmp_path / "d.yaml").write_text("""diagram: boom
solver: {method: rk4, step: 0.01, stop: 100}
blocks:
  x: {type: Integrator, initial: 1}
  g: {type: Gain, gain: 200}
connections: [x.out -> g.in, g.out -> x.in]
""")
    res = simulate(tmp_path / "d.yaml", raise_on_error=False)
    assert res.status == "failed" and res.error.block == "x"
    # x' = 200 x from 1 with RK4 at h = 0.01 (z = 2): x_k = 7^k (R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24 = 7), and
    # the last stage evaluates 200 * 7 x_k, which overflows 1.8e308 once 7^k > 1.28e305, i.e. from k = 362:
    # the state is no longer finite after the step that starts at t = 3.62
    assert res.error.time == pytest.approx(3.63)


def test_a_constant_that_is_nan_is_caught_at_the_start(nan_dir):
    (nan_dir / "d.yaml").write_text(diagram("{type: BadAt, at: 0.5}", extra="  c: {type: ConstantNaN}\n"))
    res = simulate(nan_dir / "d.yaml", raise_on_error=False)
    assert res.status == "failed" and res.error.block == "c" and res.error.time == 0.0


def test_finite_values_whose_sum_overflows_are_not_a_false_stop(nan_dir):
    extra = "  h1: {type: Huge}\n  h2: {type: Huge}\n"
    (nan_dir / "d.yaml").write_text(diagram("{type: BadAt, at: 5}", extra=extra))
    res = simulate(nan_dir / "d.yaml")
    assert res.ok and res.time[-1] == pytest.approx(1.0)


def test_the_command_line_reports_time_and_block_and_writes_the_run(nan_dir, capsys):
    (nan_dir / "d.yaml").write_text(diagram("{type: BadAt, at: 0.5}"))
    assert main(["run", str(nan_dir / "d.yaml"), "--out", str(nan_dir / "res")]) == 1
    err = capsys.readouterr().err
    assert "block 'bad': signal bad.out became NaN or infinite (at t = 0.5 s)" in err
    rec = json.loads((nan_dir / "res" / "run.json").read_text())
    assert rec["status"] == "failed" and rec["stopped_at"] == 0.5


@pytest.mark.parametrize("tagged", ["!custom {type: Step}", "!!python/object:os.system {type: Step}",
                                    "!!set {a, b}", "!!omap [{type: Step}]", "{type: !!binary aGVsbG8=}",
                                    "{type: Step, time: !!timestamp 2020-01-01}", "!Step {}",
                                    "{type: Step, time: !!python/tuple [1, 2]}"])
def test_non_standard_yaml_tags_are_refused_not_dropped(tmp_path, capsys, tagged):
    (tmp_path / "d.yaml").write_text(f"diagram: t\nblocks:\n  src: {tagged}\n")
    assert main(["check", str(tmp_path / "d.yaml")]) == 2
    err = capsys.readouterr().err
    assert "d.yaml:3: " in err and "YAML tag" in err and "not part of the diagram format" in err, err


def test_standard_tags_are_read(tmp_path, capsys):
    (tmp_path / "d.yaml").write_text("diagram: !!str t\nsolver: {stop: !!float 1, step: !!str 0.01}\n"
                                     "blocks: !!map\n  src: {type: Step, time: !!int 0}\nlog: !!seq [src.out]\n")
    assert main(["check", str(tmp_path / "d.yaml")]) == 0


def test_run_json_keeps_exact_values_that_do_not_fit_a_float(tmp_path):
    (tmp_path / "d.yaml").write_text("""diagram: exact
parameters: {big: 10**400, tiny: 1/10**400, third: 1/3, wide: 2**60, Ts: 1/350}
solver: {method: rk4, step: Ts, stop: 0.1}
blocks:
  src: {type: Step, time: 0}
log: [src.out]
""")
    assert main(["run", str(tmp_path / "d.yaml"), "--out", str(tmp_path / "res")]) == 0
    p = json.loads((tmp_path / "res" / "run.json").read_text())["parameters"]
    assert p["big"] == "1" + "0" * 400 and p["tiny"] == "1/1" + "0" * 400
    assert p["third"] == 1 / 3 and p["Ts"] == 1 / 350 and p["wide"] == str(2 ** 60)


def test_a_simulation_run_again_after_a_failure_fails_the_same_way(nan_dir):
    """Every run starts from zero signals (as the compiled tier's): a Simulation run again after a NaN stopped
    it is not stopped at once by the previous run's NaN, and fails at the same step, naming the same block."""
    from quadflow.runner.api import compile
    from quadflow.runner.interpreted.engine import Simulation
    path = nan_dir / "d.yaml"
    path.write_text(diagram("{type: BadAt, at: 0.5, value: nan, kind: array}"))
    sim = Simulation(compile(path))
    first, again = sim.run(), sim.run()
    assert first.status == again.status == "failed"
    assert again.error.block == first.error.block == "bad" and again.error.time == first.error.time
    assert np.array_equal(first.time, again.time) and np.array_equal(first["lag.out"], again["lag.out"])


def test_a_block_that_spoils_an_earlier_output_in_place_is_caught(write, tmp_path, monkeypatch):
    """Signals are checked after every output of the step, not block by block: a block that writes NaN into
    the array it reads (an earlier block's output) is caught at that step, naming the earlier block, also
    when the large form puts the two blocks in different functions (one block a function here)."""
    from quadflow.runner.interpreted import pygen_large
    monkeypatch.setattr(pygen_large, "LINES_PER_PART", 1)
    (tmp_path / "spoil.py").write_text(
        "import numpy as np\n"
        "from quadflow import Block, Port\n"
        "class Ramp2(Block):\n"
        "    outputs = (Port('out', shape=(2,)),)\n"
        "    default_sample_time = 0\n"
        "    def output(self, t):\n"
        "        return np.array([1.0, t])\n"
        "class Spoiler(Block):\n"
        "    inputs = (Port('in', shape=(2,)),)\n"
        "    outputs = (Port('out'),)\n"
        "    default_sample_time = 0\n"
        "    def output(self, t, u):\n"
        "        if t >= 0.5:\n"
        "            u[0] = np.nan\n"
        "        return 1.0\n")
    path = write("spoil.yaml", """
        diagram: spoil
        imports: [spoil.py]
        solver: {method: rk4, step: 0.1, stop: 1}
        blocks:
          a: {type: Ramp2}
          b: {type: Spoiler}
        connections: [a.out -> b.in]
        log: [b.out]
        """)
    res = simulate(path, raise_on_error=False)
    assert res.status == "failed" and res.error.block == "a" and res.error.time == pytest.approx(0.5)
