"""Every kind of bad command line and bad diagram the command line meets, in one table: each exits with code 2,
prints one ``error:`` line (argparse's own usage line before it for a bad command word or option), cites the file
and line (or the option), names the nearest valid names, never repeats its subject and never shows a traceback."""
from __future__ import annotations

import re
import textwrap

import pytest

from quadflow.runner.cli import main

GOOD = """\
diagram: lag
parameters: {kp: 2.0, tau: 0.5}
solver: {method: rk4, step: 0.01, stop: 1}
blocks:
  ref: {type: Step, time: 0}
  err: {type: Sum, signs: "+-"}
  pid: {type: PID, kp: kp, ki: 0.0}
  lag: {type: TransferFunction, num: [1], den: [tau, 1]}
connections:
  - ref.out -> err.in1
  - lag.out -> err.in2
  - ref.out -> pid.ref
  - lag.out -> pid.meas
  - pid.out -> lag.in
log: [lag.out, pid.out, ref.out]
metrics:
  - {name: st, kind: settling_time, signal: lag.out, reference: ref.out}
plots:
  - {title: response, signals: [lag.out]}
"""

SUB = """\
diagram: plant
inports:
  omega: {value: 2.0}
outports: [y]
blocks:
  k: {type: Gain, gain: 3.0}
  lag: {type: TransferFunction, num: [1], den: [1, 1]}
connections:
  - in.omega -> k.in
  - k.out -> lag.in
  - lag.out -> out.y
log: [lag.out]
"""

LOOPS = """\
diagram: lag.yaml
ts: 0.01
loops:
  main: {break_at: pid.out, output: lag.out}
"""

# (id, argv with {d} the diagram, the text replaced in GOOD (old, new) or None, where, suggestion)
#   where: "LINE" -> the diagram's file and that line; "--opt" -> the option is named first; "FILE" -> the file
CASES = [
    ("block type", ["check", "{d}"], ("type: TransferFunction", "type: TransferFunctoin"), 8, "TransferFunction"),
    ("parameter", ["check", "{d}"], ("ki: 0.0", "kii: 0.0"), 7, "did you mean ki"),
    ("parameter abbreviated", ["check", "{d}"], ("ki: 0.0", "kpp: 0.0"), 7, "did you mean kp"),
    ("input port", ["check", "{d}"], ("-> pid.meas", "-> pid.measurement"), 13, "did you mean meas?"),
    ("output port", ["check", "{d}"], ("lag.out -> err.in2", "lag.output -> err.in2"), 11, "did you mean out?"),
    ("block in a connection", ["check", "{d}"], ("ref.out -> err.in1", "rf.out -> err.in1"), 10,
     "did you mean ref?"),
    ("section", ["check", "{d}"], ("connections:", "conections:"), 9, "did you mean 'connections'"),
    ("solver setting", ["check", "{d}"], ("stop: 1}", "stpo: 1}"), 3, "did you mean stop"),
    ("solver method", ["check", "{d}"], ("method: rk4", "method: rk5"), 3, "did you mean rk45, rk3, rk4?"),
    ("logged signal", ["check", "{d}"], ("log: [lag.out,", "log: [lag.ou,"), 15, "did you mean out?"),
    ("metric kind", ["check", "{d}"], ("kind: settling_time", "kind: settling"), 17, "did you mean settling_time?"),
    ("metric key", ["check", "{d}"], ("reference: ref.out}", "referense: ref.out}"), 17, "did you mean reference?"),
    ("metric signal", ["check", "{d}"], ("signal: lag.out, ref", "signal: lag.ot, ref"), 17, "did you mean lag.out?"),
    ("plot key", ["check", "{d}"], ("{title: response", "{titel: response"), 19, "did you mean title"),
    ("expression name", ["check", "{d}"], ("den: [tau, 1]", "den: [taux, 1]"), 8, "tau"),
    ("--set name", ["run", "{d}", "--set", "kpp=3"], None, "--set kpp", "did you mean kp?"),
    ("--format", ["run", "{d}", "--format", "csvv"], None, "--format", "did you mean csv?"),
    ("trim --input", ["trim", "{d}", "--input", "pid.ot"], None, "FILE", "did you mean pid.out?"),
    ("linearize --output", ["linearize", "{d}", "--input", "pid.out", "--output", "lag.outt"], None, "FILE",
     "did you mean lag.out?"),
    ("linearize component", ["linearize", "{d}", "--input", "pid.out[1]", "--output", "lag.out"], None, "FILE",
     "only [0]"),
]

ARGPARSE = [
    ("command word", ["rnu", "{d}"], "did you mean run?"),
    ("option", ["run", "{d}", "--stpo", "1"], "did you mean --stop"),
    ("choice", ["run", "{d}", "--engine", "compild"], "did you mean compiled?"),
    ("analysis option", ["trim", "{d}", "--inptu", "pid.out"], "did you mean --input?"),
]


def _run(capsys, argv):
    code = main(argv)
    out, err = capsys.readouterr()
    return code, err


def _check_message(err: str):
    assert "Traceback" not in err
    lines = [ln for ln in err.splitlines() if ln.startswith("error:")]
    assert len(lines) == 1, err
    line = lines[0]
    # the subject is said once: "block 'pid': block 'pid' ..." nowhere
    m = re.search(r"block '([^']+)': (.*)", line)
    if m:
        assert f"'{m.group(1)}' has" not in m.group(2) and f"block '{m.group(1)}'" not in m.group(2), line
    return line


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_each_error_path_names_where_and_the_nearest_names(case, tmp_path, capsys):
    _, argv, change, where, hint = case
    text = GOOD
    if change is not None:
        assert change[0] in text
        text = text.replace(change[0], change[1], 1)
    d = tmp_path / "lag.yaml"
    d.write_text(text)
    code, err = _run(capsys, [a.format(d=d) for a in argv])
    assert code == 2, err
    line = _check_message(err)
    if isinstance(where, int):
        assert line.startswith(f"error: {d}:{where}: "), line
    elif where == "FILE":
        assert line.startswith(f"error: {d}: "), line
    else:
        assert line.startswith(f"error: {where}"), line
    assert hint in line, line


@pytest.mark.parametrize("case", ARGPARSE, ids=[c[0] for c in ARGPARSE])
def test_bad_command_words_and_options_name_the_nearest(case, tmp_path, capsys):
    _, argv, hint = case
    d = tmp_path / "lag.yaml"
    d.write_text(GOOD)
    with pytest.raises(SystemExit) as e:
        main([a.format(d=d) for a in argv])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and hint in err.splitlines()[-1], err


def test_an_inport_is_named_as_the_connections_name_it(tmp_path, capsys):
    """`in.omega` is the inport in connections, analysis inputs and --set alike."""
    d = tmp_path / "plant.yaml"
    d.write_text(SUB)
    assert main(["trim", str(d), "--input", "in.omega", "--output", "lag.out=6"]) == 0
    out = capsys.readouterr().out
    assert re.search(r"input\s+in\.omega\s+\[?2\]?", out), out          # y = 3 omega at rest: omega = 2
    assert main(["check", str(d), "--set", "in.omega=5"]) == 0
    capsys.readouterr()
    code, err = _run(capsys, ["check", str(d), "--set", "in.omga=5"])
    assert code == 2 and "did you mean in.omega?" in _check_message(err)
    bad = SUB.replace("in.omega -> k.in", "in.omeg -> k.in")
    d.write_text(bad)
    code, err = _run(capsys, ["check", str(d)])
    line = _check_message(err)
    assert code == 2 and line.startswith(f"error: {d}:9: ") and "did you mean omega?" in line


def test_loops_sweep_without_at_names_the_file_line_and_what_to_add(tmp_path, capsys):
    (tmp_path / "lag.yaml").write_text(GOOD)
    spec = tmp_path / "loops.yaml"
    spec.write_text(LOOPS)
    code, err = _run(capsys, ["loops", str(spec), "--sweep"])
    line = _check_message(err)
    assert code == 2 and re.match(rf"error: {re.escape(str(spec))}:\d+: ", line), line
    assert "needs 'at:'" in line and "e.g. 'at:" in line and "None" not in line


def test_a_diagram_given_as_a_dict_is_cited_by_name_with_its_yaml_line_shown():
    import yaml

    from quadflow.blocks.core.errors import QuadflowError
    from quadflow.runner.api import compile
    d = yaml.safe_load(GOOD.replace("-> pid.meas", "-> pid.measure"))
    with pytest.raises(QuadflowError) as e:
        compile(d)
    assert e.value.file == "<diagram 'lag'>" and ".yaml" not in str(e.value)
    first, shown = str(e.value).split("\n")
    assert first.startswith(f"<diagram 'lag'>:{e.value.line}: block 'pid': no input port 'measure'")
    assert shown.strip() == f"{e.value.line} | - lag.out -> pid.measure"
    text = GOOD.replace("kind: settling_time", "kind: settle")
    with pytest.raises(QuadflowError) as e:
        compile(text)
    assert str(e.value).startswith("<diagram 'lag'>:17: metrics: unknown kind 'settle'")
