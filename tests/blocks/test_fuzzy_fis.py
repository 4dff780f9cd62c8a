"""MATLAB .fis files and the inline YAML mapping: round trips, the supervisor's two forms, malformed files."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from quadflow.blocks.core.errors import QuadflowError
from quadflow.blocks.fuzzy.fis_format import FISError, format_fis, parse_fis, read_fis, write_fis
from quadflow.blocks.fuzzy.fis_yaml import fis_from_dict, fis_to_dict, load_fis_yaml
from quadflow.blocks.fuzzy.system import FIS, MF, Rule, Variable

ROOT = Path(__file__).resolve().parents[2]
SUPERVISOR = ROOT / "diagrams" / "supervisor.fis"
TWIN = ROOT / "diagrams" / "supervisor_fis.yaml"


def random_inputs(fis: FIS, n: int, seed: int):
    """n input vectors, 10 % beyond each range on both sides (to exercise clipping)."""
    rng = np.random.default_rng(seed)
    cols = [rng.uniform(lo - 0.1 * (hi - lo), hi + 0.1 * (hi - lo), n) for lo, hi in (v.range for v in fis.inputs)]
    return [tuple(float(c[i]) for c in cols) for i in range(n)]


# A small MATLAB-style file; the line numbers in the malformed-file tests below refer to it.
TIPPER = """\
[System]
Name='tipper'
Type='mamdani'
Version=2.0
NumInputs=2
NumOutputs=1
NumRules=3
AndMethod='min'
OrMethod='max'
ImpMethod='min'
AggMethod='max'
DefuzzMethod='centroid'

[Input1]
Name='service'
Range=[0 10]
NumMFs=3
MF1='poor':'gaussmf',[1.5 0]
MF2='good':'gaussmf',[1.5 5]
MF3='excellent':'gaussmf',[1.5 10]

[Input2]
Name='food'
Range=[0 10]
NumMFs=2
MF1='rancid':'trapmf',[0 0 1 3]
MF2='delicious':'trapmf',[7 9 10 10]

[Output1]
Name='tip'
Range=[0 30]
NumMFs=3
MF1='cheap':'trimf',[0 5 10]
MF2='average':'trimf',[10 15 20]
MF3='generous':'trimf',[20 25 30]

[Rules]
1 1, 1 (1) : 2
2 0, 2 (1) : 1
3 -1, 3 (0.5) : 1
"""


def replace_line(text: str, lineno: int, new: str | None) -> str:
    lines = text.splitlines()
    if new is None:
        del lines[lineno - 1]
    else:
        lines[lineno - 1] = new
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------------------------------------ reading


def test_parse_matlab_file():
    fis = parse_fis(TIPPER, file="tipper.fis")
    assert fis.name == "tipper" and fis.type == "mamdani" and fis.defuzz_method == "centroid"
    assert [v.name for v in fis.inputs] == ["service", "food"] and fis.outputs[0].range == (0.0, 30.0)
    assert fis.inputs[0].mfs[1] == MF("good", "gaussmf", (1.5, 5.0))
    assert fis.rules == (Rule((1, 1), (1,), 1.0, 2), Rule((2, 0), (2,), 1.0, 1), Rule((3, -1), (3,), 0.5, 1))
    # gaussmf inputs run exactly (only the output MFs must be piecewise linear)
    assert 0 < fis.evaluate((3, 8))[0] < 30


def test_write_has_matlab_layout():
    text = format_fis(parse_fis(TIPPER))
    assert text == TIPPER  # the same layout writefis uses, byte for byte


def test_round_trip_supervisor_1000_inputs(tmp_path):
    fis = read_fis(SUPERVISOR)
    again = read_fis(write_fis(fis, tmp_path / "copy.fis"))
    assert again == fis
    for x in random_inputs(fis, 1000, seed=1):
        for method in ("exact", "sampled"):
            assert again.evaluate(x, method=method) == fis.evaluate(x, method=method)


def test_round_trip_sugeno_and_yaml(tmp_path):
    z = Variable("z", (-5, 5), (MF("c", "constant", (1.25,)), MF("lin", "linear", (0.1, -2.0, 1e-05))))
    x = tuple(Variable(n, (0, 1), (MF("lo", "zmf", (0.2, 0.8)), MF("hi", "smf", (0.2, 0.8)))) for n in "ab")
    fis = FIS("sg", x, (z,), (Rule((1, -2), (1,)), Rule((2, 0), (2,), 0.25, 2)), type="sugeno",
              and_method="prod", or_method="probor", imp_method="prod", agg_method="sum", defuzz_method="wtaver")
    assert read_fis(write_fis(fis, tmp_path / "s.fis")) == fis
    assert read_fis(write_fis(fis, tmp_path / "s.yaml")) == fis
    assert fis_from_dict(fis_to_dict(fis, rules="matlab")) == fis
    for v in random_inputs(fis, 200, seed=2):
        assert read_fis(tmp_path / "s.fis").evaluate(v) == fis.evaluate(v)


def test_yaml_twin_is_the_same_system():
    fis, twin = read_fis(SUPERVISOR), read_fis(TWIN)
    assert twin == fis
    for x in random_inputs(fis, 1000, seed=3):
        assert twin.evaluate(x) == fis.evaluate(x)
        assert twin.evaluate(x, method="sampled") == fis.evaluate(x, method="sampled")


def test_dict_round_trip_text_rules():
    fis = read_fis(SUPERVISOR)
    d = fis_to_dict(fis)
    assert d["rules"][0] == "if disturbance is high then mode is extra_stable and config is x"
    assert fis_from_dict(yaml.safe_load(yaml.safe_dump(d, sort_keys=False))) == fis


def test_rule_text_forms():
    base = fis_to_dict(parse_fis(TIPPER))
    base["rules"] = [
        "if service is poor or food is rancid then tip is cheap",
        "IF service is good THEN tip is average",
        "if service is excellent and food is not rancid then tip is generous (0.5)",
        "1 1, 1 (1) : 2",
        [2, 0, 2, 1, 1],
    ]
    fis = fis_from_dict(base)
    assert fis.rules == (Rule((1, 1), (1,), 1.0, 2), Rule((2, 0), (2,)), Rule((3, -1), (3,), 0.5),
                         Rule((1, 1), (1,), 1.0, 2), Rule((2, 0), (2,)))
    for bad, msg in [("if waiter is poor then tip is cheap", "unknown input 'waiter'"),
                     ("if service is awful then tip is cheap", "no MF 'awful'"),
                     ("if service is poor and service is good then tip is cheap", "twice"),
                     ("if service poor then tip is cheap", "is <mf>"),
                     ("if service is poor tip is cheap", "then"),
                     ("if service is poor then tip is cheap (2)", "weight"),
                     ("1 1, 4 (1) : 1", "out of range")]:
        base["rules"] = [bad]
        with pytest.raises(FISError, match=msg):
            fis_from_dict(base)
    sup = fis_to_dict(read_fis(SUPERVISOR))
    sup["rules"] = ["if pitch_cmd is neg_low and roll_cmd is neg_low or disturbance is low then mode is aerobatic"]
    with pytest.raises(FISError, match="either 'and' or 'or'"):
        fis_from_dict(sup)


def test_fractions_and_ints_accepted_in_mapping():
    from fractions import Fraction
    d = fis_to_dict(parse_fis(TIPPER))
    d["inputs"][0]["range"] = [Fraction(0), Fraction(10)]
    assert fis_from_dict(d).inputs[0].range == (0.0, 10.0)


# ------------------------------------------------------------------------------------------ malformed files


@pytest.mark.parametrize("edit,line,msg", [
    # missing section: [Input2] (lines 22-28) deleted -> reported at NumInputs=2 (line 5)
    (lambda t: "\n".join(t.splitlines()[:21] + t.splitlines()[28:]) + "\n", 5, r"missing section \[Input2\]"),
    # bad MF type on line 19
    (lambda t: replace_line(t, 19, "MF2='good':'cubicmf',[1.5 5]"), 19, "unknown type 'cubicmf'"),
    # rule index out of range: output MF 4 of 3 on line 39
    (lambda t: replace_line(t, 39, "2 0, 4 (1) : 1"), 39, "out of range"),
    # input MF index out of range (negative) on line 38
    (lambda t: replace_line(t, 38, "-4 1, 3 (1) : 1"), 38, "out of range"),
    # wrong NumMFs (line 17 says 4, three MF lines follow)
    (lambda t: replace_line(t, 17, "NumMFs=4"), 17, "NumMFs=4 but"),
    # wrong NumRules (line 7 says 4, three rule lines)
    (lambda t: replace_line(t, 7, "NumRules=4"), 7, "NumRules=4 but"),
    # wrong NumInputs: 1 but [Input2] exists (its header is line 22)
    (lambda t: replace_line(t, 5, "NumInputs=1"), 22, r"\[Input2\] but NumInputs=1"),
    # wrong count of rule indices on line 38
    (lambda t: replace_line(t, 38, "1 1 1, 1 (1) : 2"), 38, "expected 2 input and 1 output"),
    # bad numbers
    # (the file's text is never repeated in a message: the bad token is not quoted back)
    (lambda t: replace_line(t, 16, "Range=[0 ten]"), 16, "bad number$"),
    (lambda t: replace_line(t, 33, "MF1='cheap':'trimf',[0 5 1O]"), 33, "bad number$"),
    (lambda t: replace_line(t, 6, "NumOutputs=one"), 6, "bad number$"),
    (lambda t: replace_line(t, 40, "3 -1, 3 (0.5) : x"), 40, "bad number"),
    # MF parameters that MATLAB rejects, wrong parameter count
    (lambda t: replace_line(t, 34, "MF2='average':'trimf',[20 15 10]"), 34, "a <= b <= c"),
    (lambda t: replace_line(t, 35, "MF3='generous':'trimf',[20 25]"), 35, "takes 3 parameters"),
    # missing [Rules] (lines 37-40 deleted) -> at NumRules=3 (line 7)
    (lambda t: "\n".join(t.splitlines()[:36]) + "\n", 7, r"missing section \[Rules\]"),
    # unknown method, unknown section, garbage line, duplicate key
    (lambda t: replace_line(t, 12, "DefuzzMethod='median'"), 12, "defuzzification method"),
    (lambda t: replace_line(t, 29, "[Outputs1]"), 29, "unknown section"),
    (lambda t: replace_line(t, 26, "MF1 'rancid' trapmf"), 26, "expected Key=value"),
    (lambda t: replace_line(t, 27, "MF1='delicious':'trapmf',[7 9 10 10]"), 27, "given twice"),
    # a Sugeno MF in a Mamdani output
    (lambda t: replace_line(t, 35, "MF3='generous':'constant',[25]"), 35, "Sugeno"),
])
def test_malformed_fis_reports_file_and_line(edit, line, msg):
    with pytest.raises(FISError, match=msg) as info:
        parse_fis(edit(TIPPER), file="tipper.fis")
    err = info.value
    assert isinstance(err, QuadflowError)
    assert (err.file, err.line) == ("tipper.fis", line)
    assert str(err).startswith(f"tipper.fis:{line}: ")


def test_missing_system_section():
    # keys before any section header (line 2 once the header is gone), or a file opening with [Input1]
    with pytest.raises(FISError, match=r"missing section \[System\]") as info:
        parse_fis(TIPPER.replace("[System]", "% no system header"), file="t.fis")
    assert info.value.line == 2
    with pytest.raises(FISError, match=r"missing section \[System\]") as info:
        parse_fis("\n".join(TIPPER.splitlines()[13:]), file="t.fis")
    assert info.value.line == 1


def test_unreadable_file(tmp_path):
    with pytest.raises(FISError, match="cannot read") as info:
        read_fis(tmp_path / "nope.fis")
    assert info.value.file == str(tmp_path / "nope.fis")


def test_yaml_errors_carry_lines(tmp_path):
    good = TWIN.read_text()
    lines = good.splitlines()
    k = next(i for i, s in enumerate(lines) if "if pitch_cmd is pos_high" in s)
    lines[k] = lines[k].replace("pos_high", "pos_huge")
    with pytest.raises(FISError, match="no MF 'pos_huge'") as info:
        load_fis_yaml("\n".join(lines), file="s.yaml")
    assert (info.value.file, info.value.line) == ("s.yaml", k + 1)
    lines = good.splitlines()
    k = next(i for i, s in enumerate(lines) if "aerobatic: [trapmf" in s)
    lines[k] = lines[k].replace("trapmf", "trapezoid")
    with pytest.raises(FISError, match="unknown type 'trapezoid'") as info:
        load_fis_yaml("\n".join(lines), file="s.yaml")
    assert info.value.line == k + 1
    with pytest.raises(FISError, match="unknown key 'rulez'") as info:
        load_fis_yaml(good.replace("rules:", "rulez:"), file="s.yaml")
    assert info.value.line == next(i for i, s in enumerate(lines) if s.startswith("rules:")) + 1
    with pytest.raises(FISError, match="YAML syntax") as info:
        load_fis_yaml("name: [unclosed\n", file="s.yaml")
    assert info.value.file == "s.yaml"


# ------------------------------------------------------------------------------------ runner/paper/fis_tools.py


def test_fis_eval_and_surface(tmp_path):
    from quadflow.runner.paper.fis_tools import fis_eval, fis_surface
    assert fis_eval(SUPERVISOR, [60, 0, 5]) == dict(zip(("mode", "config"), read_fis(SUPERVISOR).evaluate((60, 0, 5))))
    assert fis_eval(TWIN, {"pitch_cmd": 60, "roll_cmd": 0, "disturbance": 5}, method="sampled")["mode"] > 0.6
    with pytest.raises(FISError, match="expected 3 input values") as info:
        fis_eval(SUPERVISOR, [1, 2])
    assert info.value.file == str(SUPERVISOR)
    png = fis_surface(SUPERVISOR, ("pitch_cmd", "roll_cmd"), "mode", tmp_path / "s.png",
                      fixed={"disturbance": 5}, points=11)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert fis_surface(SUPERVISOR, ("disturbance",), "config", tmp_path / "c.png", points=11).is_file()
    for kw, msg in [({"inputs": ("pitch_cmd", "yaw")}, "unknown input 'yaw'"),
                    ({"output": "speed"}, "unknown output 'speed'"),
                    ({"inputs": ("pitch_cmd", "pitch_cmd")}, "one or two different inputs")]:
        args = {"inputs": ("pitch_cmd", "roll_cmd"), "output": "mode", **kw}
        with pytest.raises(FISError, match=msg):
            fis_surface(SUPERVISOR, out_png=tmp_path / "x.png", **args)


def test_inline_system_in_a_diagram_is_data_not_expressions(tmp_path):
    """The supervisor's mapping written inline in a diagram gives the same outputs as its .fis file."""
    import yaml
    from pathlib import Path

    from quadflow.runner.api import simulate
    root = Path(__file__).resolve().parents[2] / "diagrams"
    system = yaml.safe_load((root / "supervisor_fis.yaml").read_text())
    diagram = {
        "diagram": "inline_fis", "solver": {"stop": 0.02, "step": 0.01},
        "blocks": {
            "p": {"type": "Constant", "value": 60}, "r": {"type": "Constant", "value": -10},
            "d": {"type": "Constant", "value": 5},
            "inline": {"type": "FuzzyInference", "system": system},
            "file": {"type": "FuzzyInference", "file": str(root / "supervisor.fis")}},
        "connections": [f"{s}.out -> inline.{n}, file.{n}" for s, n in
                        zip("prd", [i["name"] for i in system["inputs"]])],
        "log": ["inline.mode", "file.mode", "inline.config", "file.config"]}
    path = tmp_path / "inline.yaml"
    path.write_text(yaml.safe_dump(diagram, sort_keys=False))
    res = simulate(path)
    assert res["inline.mode"][-1] == res["file.mode"][-1] > 0.5        # large pitch, calm air: Aerobatic
    assert res["inline.config"][-1] == res["file.config"][-1]


def test_a_one_output_fis_runs_in_both_tiers(tmp_path):
    """A FuzzyInference with one output port: its kernel returns the bare value (the interpreted tier stored
    the flat 1-tuple in the signal and the run failed, 'setting an array element with a sequence')."""
    from quadflow.runner.api import simulate
    text = ("[System]\nName='one'\nType='mamdani'\nNumInputs=1\nNumOutputs=1\nNumRules=2\n\n[Input1]\nName='x'\n"
            "Range=[0 1]\nNumMFs=2\nMF1='lo':'trimf',[-1 0 1]\nMF2='hi':'trimf',[0 1 2]\n\n[Output1]\nName='y'\n"
            "Range=[0 1]\nNumMFs=2\nMF1='lo':'trimf',[-1 0 1]\nMF2='hi':'trimf',[0 1 2]\n\n[Rules]\n"
            "1, 1 (1) : 1\n2, 2 (1) : 1\n")
    (tmp_path / "one.fis").write_text(text)
    path = tmp_path / "d.yaml"
    path.write_text("diagram: one\nsolver: {method: rk4, step: 0.01, stop: 0.02}\nblocks:\n"
                    "  x: {type: Constant, value: 1.0}\n  fis: {type: FuzzyInference, file: one.fis}\n"
                    "connections: [x.out -> fis.x]\nlog: [fis.y]\n")
    # x = 1: only 'hi' fires, fully: the centroid of the triangle [0 1 2] cut to [0, 1] is 2/3
    assert simulate(path, plots=False)["fis.y"][-1] == pytest.approx(2.0 / 3.0, abs=1e-12)
