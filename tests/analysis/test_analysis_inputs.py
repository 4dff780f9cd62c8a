"""Analysis inputs validated. A sample time too short for the diagram's dynamics (the
unstable textbook loop K = 10 at ts = 1e-17 s was "closed loop stable, PM 6 deg"), operating-point times past
the diagram's run (`linearize --at 1e300`, `loops at: 1e12` hung), op.json files with non-finite values or
attributes that are not states, and `--sweep` without `at:` (no file:line): each a one-line error, exit 2.
Verdicts at admissible sample times are checked against python-control's ZOH discretisation."""
from __future__ import annotations

import json
import math
import os
from pathlib import Path

import control
import numpy as np
import pytest
from scipy.linalg import expm

from quadflow.runner.cli import main

ROOT = Path(__file__).resolve().parents[2]
A = ROOT / "diagrams" / "analysis"
TEXTBOOK = A / "textbook_loop.yaml"


def one_error(capsys, argv, *words) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err and "internal error" not in err, err
    for w in words:
        assert w in err, err
    return err


def loops_file(tmp_path: Path, K: float, ts: str | None, at: str | None = None) -> Path:
    lines = [f"diagram: {TEXTBOOK}"] + ([f"ts: {ts}"] if ts else []) + ([f"at: {at}"] if at else []) + \
        [f"set: {{K: {K}}}", "loops:", "  unity: {break_at: controller.out, reference: reference.out, "
                                      "output: plant.out}"]
    path = tmp_path / "loops.yaml"
    path.write_text("\n".join(lines) + "\n")
    return path


def sampled_closed_loop_stable(K: float, ts: float) -> bool:
    """python-control: K / (s (s+1) (s+2)) sampled with a zero-order hold, closed by unity feedback."""
    Ld = control.c2d(control.tf([K], [1, 3, 2, 0]), ts, method="zoh")
    return bool(np.max(np.abs(control.feedback(Ld, 1).poles())) < 1.0)


# ------------------------------------------------------------------------------------------ sample times
@pytest.mark.parametrize("ts", ["1e-17", "1e-20", "1e-5"])
def test_a_sample_time_too_short_for_the_loop_is_refused(tmp_path, capsys, ts):
    path = loops_file(tmp_path, 10.0, ts)
    err = one_error(capsys, ["loops", str(path)], f"{path}:2: ts: sample time", "too short",
                    "use a sample time of at least")
    # the bound is 1e-4 / |lambda|max with lambda the closed diagram's poles (K = 10: s^3 + 3 s^2 + 2 s + 10)
    w = max(abs(np.roots([1, 3, 2, 10])))
    assert f"{1e-4 / w:.3g} s" in err, err


@pytest.mark.parametrize("K,ts", [(10.0, 4e-5), (10.0, 0.01), (2.0, 4e-5), (2.0, 0.05), (7.0, 0.02)])
def test_verdicts_at_admissible_sample_times_agree_with_python_control(tmp_path, capsys, K, ts):
    path = loops_file(tmp_path, K, repr(ts))
    code = main(["loops", str(path)])
    out = capsys.readouterr().out
    stable = sampled_closed_loop_stable(K, ts)
    assert code == (0 if stable else 1) and ("closed loop stable" in out) == stable, out
    assert stable == (K < 6)          # by hand: the gain margin of K / (s (s+1) (s+2)) is 6 / K


def test_linearize_refuses_a_sample_time_lost_in_rounding_and_takes_one_just_above(tmp_path, capsys):
    msd = A / "mass_spring_damper.yaml"
    argv = ["linearize", str(msd), "--input", "force.out", "--output", "pos.out"]
    one_error(capsys, argv + ["--ts", "1e-12"], "too short", "below 1e-08")
    # m x'' + c x' + k x = F: |lambda| = sqrt(k / m) = 2 rad/s, so the bound is 5e-9 s; 1e-7 s is taken and
    # its A - I agrees with expm(A ts) - I to the resolution promised (3 digits)
    out = tmp_path / "lin.json"
    assert main(argv + ["--ts", "1e-7", "-o", str(out)]) == 0
    capsys.readouterr()
    lin = json.loads(out.read_text())
    p = [lin["states"].index(n) for n in ("pos/x[0]", "vel/x[0]")]
    Ad = np.array(lin["A"])[np.ix_(p, p)]
    want = expm(np.array([[0.0, 1.0], [-4.0, -0.3]]) * 1e-7)
    np.testing.assert_allclose(Ad - np.eye(2), want - np.eye(2), rtol=0, atol=1e-3 * 4e-7)


# ------------------------------------------------------------------------------------------ times
@pytest.mark.parametrize("at,words", [("1e300", "after the diagram's stop time 20 s"),
                                      ("1e999", "expected a finite number of seconds"),
                                      ("-1", "before the diagram's start time"),
                                      ("21", "after the diagram's stop time 20 s")])
def test_linearize_at_a_time_outside_the_run_is_refused(capsys, at, words):
    one_error(capsys, ["linearize", str(TEXTBOOK), "--input", "controller.out", "--output", "plant.out",
                       "--ts", "0.01", "--at", at], words)


def test_loops_at_a_time_outside_the_run_names_the_loops_file_line(tmp_path, capsys):
    path = loops_file(tmp_path, 2.0, "1/50", at="1e12")
    one_error(capsys, ["loops", str(path)], f"{path}:3: at: operating point time", "stop time 20 s")
    path = loops_file(tmp_path, 2.0, "1/50", at="soon")
    one_error(capsys, ["loops", str(path)], f"{path}:3: ", "expected a number of seconds")


def test_sweep_without_at_names_the_file_and_line_with_a_hint(tmp_path, capsys):
    path = loops_file(tmp_path, 2.0, "1/50")
    one_error(capsys, ["loops", str(path), "--sweep"], f"{path}:4: --sweep needs 'at:'", "e.g. 'at: 2.0'")


# ------------------------------------------------------------------------------------------ op.json
@pytest.fixture
def op_json(tmp_path, capsys):
    """A trimmed operating point of the digital PI loop (continuous and discrete states)."""
    path = tmp_path / "op.json"
    assert main(["trim", str(A / "pi_loop.yaml"), "--at", "1.0", "-o", str(path)]) == 0
    capsys.readouterr()
    data = json.loads(path.read_text())
    assert "pid" in data["discrete"] and "_x" in data["discrete"]["pid"]
    return path


def _linearize_at(path):
    return ["linearize", str(A / "pi_loop.yaml"), "--input", "pid.out", "--output", "sensor.out", "--open",
            "pid.out", "--ts", "0.05", "--at", str(path)]


def test_the_trimmed_point_loads(op_json, capsys):
    assert main(_linearize_at(op_json)) == 0
    # the loop opened at the PI's output: the plant 2 / (0.5 s + 1) through the hold and the delay, DC gain 2
    assert "DC gain: 2" in capsys.readouterr().out


@pytest.mark.parametrize("edit,words", [
    (lambda d: d["states"].update(plant=["NaN"]), "expected finite numbers"),
    (lambda d: d["states"].update(plant="abc"), "expected finite numbers"),
    (lambda d: d["states"].update(plant=[True]), "expected finite numbers"),
    (lambda d: d["discrete"]["pid"].update(_x="abc"), "expected finite numbers"),
    (lambda d: d["discrete"]["pid"].update(_x={"list": [1.0, "x"]}), "expected finite numbers"),
    (lambda d: d["discrete"]["pid"].update(kp=100.0), "keeps no such state"),           # a parameter
    (lambda d: d["discrete"]["pid"].update(_ev=1.0), "keeps no such state"),            # not a float state
    (lambda d: d["discrete"]["pid"].update(__class__=1.0), "keeps no such state"),
    (lambda d: d["discrete"]["pid"].update(output=1.0), "keeps no such state"),         # a method
    (lambda d: d["discrete"]["setpoint"].update(_t=1.0) if "setpoint" in d["discrete"]
     else d["discrete"].update(setpoint={"time": 9.0}), "keeps no such state"),        # a block without updates
    (lambda d: d["discrete"]["pid"].update(_x={"tuple": [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]}), "expected"),
    (lambda d: d["offsets"].update({"pid.out": "1"}), "expected finite numbers"),
    (lambda d: d.update(time="1e300"), "after the diagram's stop time"),
    (lambda d: d.update(time="nan"), "time: expected a finite number of seconds"),
    (lambda d: d.update(run="rm -rf"), "unknown key 'run'"),
    (lambda d: d.update(discrete=[1]), "discrete: expected a mapping"),
])
def test_a_bad_operating_point_is_refused(op_json, capsys, edit, words):
    data = json.loads(op_json.read_text())
    edit(data)
    op_json.write_text(json.dumps(data))
    one_error(capsys, _linearize_at(op_json), words)


@pytest.mark.parametrize("token", ["NaN", "Infinity", "-Infinity", "1e999"])
def test_non_finite_json_numbers_are_refused(op_json, capsys, token):
    text = op_json.read_text()
    data = json.loads(text)
    value = data["states"]["plant"][0]
    op_json.write_text(text.replace(repr(value), token, 1))
    assert token in op_json.read_text()
    one_error(capsys, _linearize_at(op_json), str(op_json))


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no named pipes")
def test_a_fifo_as_operating_point_is_refused(tmp_path, capsys):
    fifo = tmp_path / "op.json"
    os.mkfifo(fifo)
    one_error(capsys, _linearize_at(fifo), "not a regular file")


def test_the_refusal_bound_is_where_the_sampled_verdict_becomes_blind():
    """Why 1e-4: just below the bound the unstable K = 10 loop's pole moves less than the 1e-6 per sample
    counted as marginal; at the bound's 40-fold (4e-5 s above) it is well outside."""
    sigma = max(r.real for r in np.roots([1, 3, 2, 10]))            # the unstable closed-loop pole, 1/s
    w = max(abs(np.roots([1, 3, 2, 10])))
    assert sigma > 0 and math.exp(sigma * 1e-17) - 1 < 1e-6          # 1e-17 s: blind (the defect)
    assert math.exp(sigma * 4e-5) - 1 > 1e-6 and 4e-5 > 1e-4 / w   # 4e-5 s: admitted and seen
