"""Errors that teach (issue 17): case-insensitive suggestions, YAML syntax errors in plain words with the line,
a block written at the top level explained as such, a unit written into an expression, and notices for a
defaulted solver and an empty log."""
from __future__ import annotations

import pytest

from quadflow.runner.cli import main
from quadflow.runner.model.suggest import did_you_mean, nearest

GOOD = """
diagram: good
parameters: {k: 2.0}
solver: {method: rk4, step: 0.01, stop: 1}
blocks:
  src: {type: Step, time: 0.5}
  gain: {type: Gain, gain: k}
  ctl: {type: PID, kp: 1.0}
  fb: {type: Constant, value: 0}
connections:
  - src.out -> gain.in
  - gain.out -> ctl.ref
  - fb.out -> ctl.meas
log: [ctl.out]
"""


def one_error(capsys, path, *extra):
    code = main(["check", str(path), *extra])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "Traceback" not in err[0], err
    return err[0]


def test_nearest_prefers_a_case_only_difference():
    assert nearest("pid", ["PID", "PIDD2", "Wind"]) == ["PID"]
    assert nearest("Pdi", ["PID", "PIDD2", "Wind"])[0] == "PID"
    assert "case-sensitive" in did_you_mean("gain", ["Gain"])
    assert did_you_mean("zzz", ["Gain"]) == ""


@pytest.mark.parametrize("old,new,expect", [
    ("type: PID,", "type: pid,", "unknown block type 'pid'; nearest: PID \\(names are case-sensitive\\)"),
    ("type: Gain,", "type: GAIN,", "nearest: Gain \\(names are case-sensitive\\)"),
    ("gain: k}", "Gain: k}", "Gain has no parameter 'Gain'.*did you mean gain\\? \\(names are case-sensitive\\)"),
    ("gain.out -> ctl.ref", "gain.out -> ctl.Ref", "no input port 'Ref'.*did you mean ref\\?"),
    ("src.out -> gain.in", "Src.out -> gain.in", "unknown block 'Src' in connection; did you mean src\\?"),
])
def test_suggestions_ignore_case(write, capsys, old, new, expect):
    import re
    text = GOOD.replace(old, new)
    assert text != GOOD
    line = one_error(capsys, write("bad.yaml", text))
    assert re.search(expect, line), line


@pytest.mark.parametrize("old,new,line,words", [
    ("  gain: {type: Gain, gain: k}", "   gain: {type: Gain, gain: k}", 6,
     "indented differently from the lines above it ('gain: {type: Gain, gain: k}')"),
    ("  gain: {type: Gain, gain: k}", "\tgain: {type: Gain, gain: k}", 6, "tab character: YAML indents with spaces"),
    ("  - gain.out -> ctl.ref", " - gain.out -> ctl.ref", 11, "this list item is indented differently"),
    ("diagram: good", "diagram: good: better", 1, "an unexpected ':'"),
    ("solver: {method: rk4, step: 0.01, stop: 1}", "solver: {method: rk4, step: 0.01, stop: 1", 3,
     "the {...} mapping opened on this line is not closed with '}'"),
    ("log: [ctl.out]", "log: [ctl.out", 13, "the [...] list opened on this line is not closed with ']'"),
    ("diagram: good", "diagram: 'good", 1, "the quote opened on this line is never closed"),
    ("diagram: good", "diagram: @good", 1, "a value cannot start with '@'.*put the value in quotes"),
])
def test_yaml_syntax_errors_in_plain_words(write, capsys, old, new, line, words):
    import re
    text = GOOD.replace(old, new)
    assert text != GOOD
    msg = one_error(capsys, write("bad.yaml", text))
    assert f"bad.yaml:{line}: invalid YAML: " in msg, msg
    assert re.search(words if ".*" in words else re.escape(words), msg), msg
    for raw in ("<block end>", "<block mapping start>", "while parsing", "while scanning"):
        assert raw not in msg


def test_a_block_at_the_top_level_is_explained(write, capsys):
    text = GOOD + "plant: {type: TransferFunction, num: [1], den: [1, 1]}\n"
    msg = one_error(capsys, write("bad.yaml", text))
    assert "bad.yaml:14: 'plant' looks like a block (it has a 'type') but it is written at the top level" in msg
    assert "inside the 'blocks:' section" in msg and "plots" not in msg


@pytest.mark.parametrize("old,new,words", [
    ("time: 0.5}", "time: 500ms}", "parameter 'time': units are not written in expressions \\('500ms'\\).*s: 0.5"),
    ("time: 0.5}", "time: 2 min}", "units are not written in expressions.*s: 120"),
    ("kp: 1.0}", "kp: 1.0, limits: [-10deg, 10deg]}", "units are not written in expressions"),
])
def test_a_unit_in_an_expression_is_explained(write, capsys, old, new, words):
    import re
    msg = one_error(capsys, write("bad.yaml", GOOD.replace(old, new)))
    assert re.search(words, msg), msg


def test_a_defaulted_solver_and_an_empty_log_are_noticed(write, capsys, tmp_path):
    text = GOOD.replace("solver: {method: rk4, step: 0.01, stop: 1}\n", "").replace("log: [ctl.out]\n", "")
    path = write("quiet.yaml", text)
    assert main(["run", str(path), "--stop", "0.1", "--no-progress"]) == 0
    err = capsys.readouterr().err
    assert "note: " in err and "no 'solver:' section: using method rk4, step 0.001 s" in err
    assert "stop" not in err.split("section: using")[1].split("(")[0]      # --stop was given
    assert "nothing is logged: add a 'log: [block.port, ...]' section or a Scope block" in err
    assert main(["check", str(path)]) == 0
    err = capsys.readouterr().err
    assert "using method rk4, step 0.001 s, stop 10 s" in err
    partial = write("partial.yaml", GOOD.replace("{method: rk4, step: 0.01, stop: 1}", "{stop: 1}"))
    assert main(["check", str(partial)]) == 0
    err = capsys.readouterr().err
    assert "solver settings not given: using method rk4, step 0.001 s (" in err and "nothing is logged" not in err
