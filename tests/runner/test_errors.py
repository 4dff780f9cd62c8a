"""Bad input: each gives one clear line naming file and line, and a non-zero exit, never a traceback."""
from __future__ import annotations

import re

import pytest

from quadflow.runner.cli import main

GOOD = """
diagram: good
parameters: {k: 2.0}
solver: {method: rk4, step: 0.01, stop: 1}
blocks:
  src: {type: Step, time: 0.5}
  gain: {type: Gain, gain: k}
  plant: {type: TransferFunction, num: [1], den: [1, 1]}
connections:
  - src.out -> gain.in
  - gain.out -> plant.in
log: [plant.out]
"""


def run_cli(capsys, *argv):
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def check_error(capsys, path, expect: str, line: int):
    code, _out, err = run_cli(capsys, "check", str(path))
    assert code == 2
    lines = [l for l in err.strip().splitlines() if l]
    assert len(lines) == 1, err                      # one line
    assert "Traceback" not in err
    assert re.search(rf"{re.escape(path.name)}:{line}: ", lines[0]), lines[0]
    assert re.search(expect, lines[0]), lines[0]
    return lines[0]


def test_good_diagram_checks(write, capsys):
    code, out, err = run_cli(capsys, "check", str(write("good.yaml", GOOD)))
    assert code == 0 and "execution order" in out and err == ""


@pytest.mark.parametrize("old,new,expect,line", [
    ("type: Gain,", "type: Gian,", r"unknown block type 'Gian'; nearest: Gain", 6),
    ("gain.out -> plant.in", "gain.out -> plant.input", r"block 'plant': no input port 'input'.*in", 10),
    ("src.out -> gain.in", "src.outt -> gain.in", r"no output port 'outt'", 9),
    ("gain: k}", "gian: k}", r"Gain has no parameter 'gian'.*did you mean gain", 6),
    ("gain: k}", "gain: kk}", r"unknown name 'kk'", 6),
    ("gain: k}", "gain: __import__('os')}", r"'__import__' is not allowed|name '__import__' is not allowed", 6),
    ("gain: k}", "gain: k.real}", r"attribute access is not allowed", 6),
    ("gain: k}", "gain: '(lambda: 1)()'}", r"only calls of whitelisted functions", 6),
    ("gain: k}", "gain: 'lambda: 1'}", r"lambda is not allowed", 6),
    ("gain: k}", "gain: 10**10**10}", r"exponent .* is larger than", 6),
    ("gain: k}", "gain: open('x')}", r"function 'open' is not allowed", 6),
    ("gain: k}", "gain: 2 +* k}", r"invalid expression", 6),
    ("time: 0.5}", "time: [1, 2]}", r"parameter 'time': expected a number", 5),
    ("num: [1], den: [1, 1]}", "num: [1, 2, 3], den: [1, 1]}", r"improper transfer function", 7),
    ("parameters: {k: 2.0}", "parameters: {k: 1/0}", r"division by zero", 2),
])
def test_bad_input_one_line_error(write, capsys, old, new, expect, line):
    text = GOOD.replace(old, new)
    assert text != GOOD
    check_error(capsys, write("bad.yaml", text), expect, line)


def test_two_drivers_on_one_input(write, capsys):
    text = GOOD.replace("  - gain.out -> plant.in", "  - gain.out -> plant.in\n  - src.out -> plant.in")
    check_error(capsys, write("bad.yaml", text), r"input plant.in has two drivers \(first at bad.yaml:10\)", 11)


def test_shape_mismatch(write, capsys):
    text = GOOD.replace("gain: {type: Gain, gain: k}", "gain: {type: Gain, gain: [[1], [2]]}")
    text = text.replace("src: {type: Step, time: 0.5}", "src: {type: Step, time: 0.5}\n  c: {type: Constant, value: [1.0]}")
    text = text.replace("src.out -> gain.in", "c.out -> gain.in")
    check_error(capsys, write("bad.yaml", text), r"shape mismatch: gain.out is shape \(2,\) but input 'in' expects a scalar",
                11)


def test_unconnected_input(write, capsys):
    text = GOOD.replace("  - gain.out -> plant.in\n", "")
    check_error(capsys, write("bad.yaml", text), r"block 'plant': input 'in' is not connected", 7)


def test_missing_required_parameter(write, capsys):
    text = GOOD.replace("plant: {type: TransferFunction, num: [1], den: [1, 1]}",
                        "plant: {type: StateSpace, A: [[1]], B: [[1]]}")
    check_error(capsys, write("bad.yaml", text), r"missing required parameter 'C'", 7)


def test_yaml_syntax_error(write, capsys):
    # the line is the one that opened the list, which is where the mistake is (PyYAML notices it on line 6)
    check_error(capsys, write("bad.yaml", GOOD.replace("blocks:", "blocks: [")),
                r"invalid YAML: the \[\.\.\.\] list opened on this line is not closed .*noticed on line 6", 4)


def test_duplicate_block(write, capsys):
    text = GOOD.replace("  gain: {type: Gain, gain: k}", "  gain: {type: Gain, gain: k}\n  gain: {type: Gain}")
    check_error(capsys, write("bad.yaml", text), r"duplicate key 'gain' \(first at line 6\)", 7)


def test_unknown_section(write, capsys):
    check_error(capsys, write("bad.yaml", GOOD.replace("log:", "logs:")), r"unknown section 'logs'.*did you mean 'log'", 11)


def test_missing_file_and_bad_set(write, capsys, tmp_path):
    code, _o, err = run_cli(capsys, "run", str(tmp_path / "nope.yaml"))
    assert code == 2 and "file not found" in err and "Traceback" not in err
    code, _o, err = run_cli(capsys, "run", str(write("good.yaml", GOOD)), "--set", "kq=3")
    assert code == 2 and "--set kq: no such parameter" in err and "did you mean k" in err
    code, _o, err = run_cli(capsys, "run", str(write("good.yaml", GOOD)), "--set", "k")
    assert code == 2 and "--set expects name=value" in err


def test_yaml_boolean_block_name(write, capsys):
    text = GOOD.replace("  src: {type: Step, time: 0.5}", "  off: {type: Step, time: 0.5}").replace(
        "src.out -> gain.in", "off.out -> gain.in")
    check_error(capsys, write("bad.yaml", text), r"block name False is not a string.*quote the name", 5)


def test_solver_stop_without_value(write, capsys):
    # found by the hypothesis fuzzer: 'stop:' with nothing after it used to crash the compiler
    text = GOOD.replace("solver: {method: rk4, step: 0.01, stop: 1}", "solver: {method: rk4, step: 0.01, stop: }")
    check_error(capsys, write("bad.yaml", text), r"solver.stop: expected a number of seconds, got nothing", 3)


def test_a_line_is_filled_only_with_its_own_file():
    """An error about another file (a .fis, a table) keeps that file and takes no line of the diagram's."""
    from quadflow.blocks.core.errors import QuadflowError
    assert str(QuadflowError("bad").located(file="d.yaml", line=5, block="f")) == "d.yaml:5: block 'f': bad"
    assert str(QuadflowError("bad", file="t.fis").located(file="d.yaml", line=5)) == "t.fis: bad"
    assert str(QuadflowError("bad", file="d.yaml").located(file="d.yaml", line=5)) == "d.yaml:5: bad"
    assert str(QuadflowError("bad", file="t.fis", line=2).located(file="d.yaml", line=5)) == "t.fis:2: bad"
