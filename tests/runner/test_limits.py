"""Resource limits on every input: each class of oversized input, generated here, is refused with a one-line
error that names its limit, exit 2, and nothing written; raising the limit lets a legitimate big input through."""
from __future__ import annotations

import json
import re

import pytest

from quadflow import limits
from quadflow.runner.cli import main

HEAD = """diagram: big
parameters: {PARAMS}
solver: {method: rk4, step: 0.01, stop: 0.1}
blocks:
  src: {type: Constant, value: VALUE}
log: [src.out]
"""


def diagram(params: str = "{}", value: str = "1.0") -> str:
    return HEAD.replace("{PARAMS}", params).replace("VALUE", value)


def refused(tmp_path, capsys, path, limit: str | None, *extra, expect: str = "") -> str:
    for argv in (["check", str(path)], ["run", str(path), "--out", str(tmp_path / "res")]):
        assert main(list(extra) + argv) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and "Traceback" not in err, err
        if limit:
            assert f"(limit {limit} = " in err and f"--limit {limit}=N" in err, err
        assert re.search(expect, err), err
    assert not (tmp_path / "res").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".res")]
    return err


# ----------------------------------------------------------------------------------------------------- YAML
def test_alias_bomb_is_refused_not_expanded(tmp_path, capsys):
    lines = ["diagram: bomb", "parameters:", "  l0: &l0 [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]"]
    for k in range(1, 10):          # 10**10 elements if expanded
        lines.append(f"  l{k}: &l{k} [" + ", ".join([f"*l{k - 1}"] * 10) + "]")
    lines += ["blocks:", "  src: {type: Constant, value: 1}"]
    path = tmp_path / "bomb.yaml"
    path.write_text("\n".join(lines) + "\n")
    refused(tmp_path, capsys, path, "max_yaml_nodes", expect="bomb.yaml:")


def test_node_budget_counts_what_aliases_add_not_what_is_written():
    """A plain document bigger than the node budget loads (its size is the file limit's business: a diagram of
    100,000 blocks builds over a million nodes); the same budget refuses the nodes aliases and merges add."""
    from quadflow.blocks.core.errors import DiagramError
    from quadflow.runner.model.yamlio import load_yaml_text
    plain = "values:\n" + "".join(f"  k{i}: [{i}, {i + 1}]\n" for i in range(500))     # 2001 nodes written
    aliased = "a: &a [1, 2, 3, 4, 5, 6, 7, 8, 9]\nb: [" + ", ".join(["*a"] * 20) + "]\n"   # 200 nodes added
    merged = "a: &a {x: 1, y: 2}\nb: [" + ", ".join(["{<<: *a}"] * 60) + "]\n"            # 3 added per use
    with limits.override(max_yaml_nodes=150):
        assert len(load_yaml_text(plain)["values"]) == 500
        for text in (aliased, merged):
            with pytest.raises(DiagramError, match="max_yaml_nodes"):
                load_yaml_text(text)
    with limits.override(max_yaml_nodes=250):
        assert len(load_yaml_text(aliased)["b"]) == 20 and load_yaml_text(merged)["b"][59] == {"x": 1, "y": 2}


@pytest.mark.parametrize("kind", ["csv", "npz"])
def test_a_data_file_is_held_to_the_input_file_limit(tmp_path, capsys, kind):
    """FromData's table: a CSV by its size, an .npz by what it unpacks to (a few KB of zeros that unpack to
    8 MB are refused before anything is unpacked); raising the limit lets it through."""
    import numpy as np
    n = 500_000
    if kind == "csv":
        (tmp_path / "data.csv").write_text("time,y\n" + "".join(f"{i * 0.001:.3f},0\n" for i in range(n)))
    else:
        np.savez_compressed(tmp_path / "data.npz", time=np.arange(n) * 0.001, y=np.zeros(n))
        assert (tmp_path / "data.npz").stat().st_size < 2_000_000 < 2 * 8 * n
    path = tmp_path / "d.yaml"
    path.write_text(f"diagram: d\nsolver: {{method: rk4, step: 0.01, stop: 0.1}}\nblocks:\n"
                    f"  table: {{type: FromData, file: data.{kind}}}\nlog: [table.out]\n")
    refused(tmp_path, capsys, path, "max_file_bytes", "--limit", "max_file_bytes=2000000",
            expect=r"block 'table'.*data\." + kind + " holds")
    assert main(["--limit", "max_file_bytes=20000000", "check", str(path)]) == 0


def test_self_referencing_alias_and_deep_nesting(tmp_path, capsys):
    (tmp_path / "a.yaml").write_text(diagram("{a: &a [1, *a]}"))
    refused(tmp_path, capsys, tmp_path / "a.yaml", "max_yaml_depth")
    (tmp_path / "b.yaml").write_text(diagram("{a: " + "[" * 3000 + "]" * 3000 + "}"))
    refused(tmp_path, capsys, tmp_path / "b.yaml", "max_yaml_depth")


def test_input_file_size_has_an_overridable_default(tmp_path, capsys):
    path = tmp_path / "huge.yaml"
    pad = "# " + "x" * 1000 + "\n"
    path.write_text(diagram() + pad * (limits.DEFAULTS["max_file_bytes"] // len(pad) + 1))
    refused(tmp_path, capsys, path, "max_file_bytes", expect=r"huge.yaml is larger than 16,777,216 bytes")
    assert main(["--limit", "max_file_bytes=40000000", "check", str(path)]) == 0
    assert limits.get("max_file_bytes") == limits.DEFAULTS["max_file_bytes"]     # for that command only


def test_bad_limit_option(tmp_path, capsys):
    (tmp_path / "d.yaml").write_text(diagram())
    for bad in ("max_file_byte=3", "max_file_bytes=-1", "max_file_bytes=lots"):
        assert main(["--limit", bad, "check", str(tmp_path / "d.yaml")]) == 2
        assert "--limit" in capsys.readouterr().err


# ------------------------------------------------------------------------------------------ exact numbers
@pytest.mark.parametrize("params", [
    "{p0: 1/3, " + ", ".join(f"p{k}: p{k - 1} * p{k - 1}" for k in range(1, 14)) + "}",   # 3**8192
    "{a: 1/7**300 + 1/11**300 + 1/13**300 + 1/17**300}",          # sums grow the denominator
    "{a: (2/3)**1000 * (5/7)**1000}",
    "{a: " + "9" * 1500 + "}",                                     # a YAML integer literal
    "{a: '" + "9" * 1500 + " + 1'}",                               # an integer literal in an expression
])
def test_exact_numbers_are_capped_at_every_step(tmp_path, capsys, params):
    (tmp_path / "d.yaml").write_text(diagram(params))
    refused(tmp_path, capsys, tmp_path / "d.yaml", "max_rational_digits", expect=r"d.yaml:2: ")


def test_exact_numbers_below_the_cap_stay_exact(tmp_path, capsys):
    (tmp_path / "d.yaml").write_text(diagram("{a: (1/3)**600, b: a * 3**600}", value="b"))
    assert main(["check", str(tmp_path / "d.yaml")]) == 0


# ------------------------------------------------------------------------------------------------ arrays
@pytest.mark.parametrize("value", [
    "zeros(2000, 2000)",                                  # each dimension is fine, the total is not
    "ones(1, 3000) * ones(3000, 1)",                      # broadcasting
    "ones(3000, 1) == ones(1, 3000)",
    "transpose([linspace(0, 1, 3000)]) @ [linspace(0, 1, 3000)]",   # an outer product by @
    "dot(transpose([linspace(0, 1, 3000)]), [linspace(0, 1, 3000)])",
    "diag(linspace(0, 1, 5000))",
    "eye(5000)",
    "array([ones(600000), ones(600000)])",
    "[ones(700000), ones(700000)] * 2",
])
def test_arrays_are_capped_by_total_elements(tmp_path, capsys, value):
    (tmp_path / "d.yaml").write_text(diagram(value=json.dumps(value)))
    refused(tmp_path, capsys, tmp_path / "d.yaml", None,
            expect=r"d.yaml:5: .*(max_array_elements|cannot be compared)")


# ------------------------------------------------------------------------------------------- expressions
@pytest.mark.parametrize("expr", ["-" * 5000 + "1", "1" + " + 1" * 5000, "sin(" * 150 + "1" + ")" * 150,
                                  "[" * 150 + "1" + "]" * 150, "x" * 20000])
def test_deep_or_long_expressions(tmp_path, capsys, expr):
    (tmp_path / "d.yaml").write_text(diagram(value=f"'{expr}'"))
    err = refused(tmp_path, capsys, tmp_path / "d.yaml", None, expect=r"d.yaml:5: ")
    assert re.search(r"max_expression_depth|max_expression_chars|invalid expression", err)


def test_float_overflow_and_nan_in_expressions(tmp_path, capsys):
    for value, expect in (("exp(700) * exp(700)", "overflows the range of a float"),
                          ("1e300 * 1e300", "too large for a float"),
                          ("inf - inf", r"not a number \(NaN\)"), (".nan", "NaN is not a value")):
        (tmp_path / "d.yaml").write_text(diagram(value=value))
        refused(tmp_path, capsys, tmp_path / "d.yaml", None, expect="d.yaml:5: .*" + expect)


# ------------------------------------------------------------------------------------------ stop and step
@pytest.mark.parametrize("solver, limit, expect", [
    ("{method: rk4, step: 0.01, stop: 10**400}", None, r"solver.stop: too large for a float"),
    ("{method: rk4, step: 0.01, stop: 1e300}", "max_schedule_ticks", r"needs 1e\+302 ticks"),
    ("{method: rk4, step: 1e-300, stop: 1}", "max_schedule_ticks", r"ticks of its time base"),
    ("{method: rk4, step: 1, start: 1e17, stop: 2e17}", None, r"below the float resolution"),
    ("{method: dopri5, stop: 1e-400}", None, r"stop time must be after|too small"),
])
def test_stop_and_step_that_overflow(tmp_path, capsys, solver, limit, expect):
    text = diagram().replace("{method: rk4, step: 0.01, stop: 0.1}", solver)
    (tmp_path / "d.yaml").write_text(text)
    refused(tmp_path, capsys, tmp_path / "d.yaml", limit, expect="d.yaml:3: .*" + expect)


def test_stop_from_the_command_line(tmp_path, capsys):
    (tmp_path / "d.yaml").write_text(diagram())
    assert main(["run", str(tmp_path / "d.yaml"), "--stop", "1e300"]) == 2
    assert "max_schedule_ticks" in capsys.readouterr().err


# ------------------------------------------------------------------------------------------------- .fis
def fis_text(n_mfs: int = 2, n_rules: int = 1, rng: str = "[0 1]", rule: str | None = None) -> str:
    mfs = "\n".join(f"MF{k + 1}='m{k}':'trimf',[{k / n_mfs} {(k + 0.5) / n_mfs} {(k + 1) / n_mfs}]"
                    for k in range(n_mfs))
    rules = "\n".join(rule or f"{k % n_mfs + 1}, {k % n_mfs + 1} (1) : 1" for k in range(n_rules))
    return (f"[System]\nName='big'\nType='mamdani'\nNumInputs=1\nNumOutputs=1\nNumRules={n_rules}\n\n"
            f"[Input1]\nName='x'\nRange=[0 1]\nNumMFs={n_mfs}\n{mfs}\n\n"
            f"[Output1]\nName='y'\nRange={rng}\nNumMFs={n_mfs}\n{mfs}\n\n[Rules]\n{rules}\n")


FIS_DIAGRAM = """diagram: f
solver: {method: rk4, step: 0.01, stop: 0.1}
blocks:
  x: {type: Constant, value: 0.5}
  fis: {type: FuzzyInference, file: big.fis}
connections: [x.out -> fis.x]
log: [fis.y]
"""


@pytest.mark.parametrize("fis, limit, expect", [
    (fis_text(n_mfs=1500), "max_fis_mfs", r"big.fis:\d+: block 'fis': too many MFs in \[Input1\]"),
    (fis_text(n_rules=12000), "max_fis_rules", r"big.fis:\d+: block 'fis': too many rules"),
    (fis_text().replace("NumRules=1", "NumRules=1e15"), "max_fis_rules", r"big.fis:6: block 'fis': NumRules="),
    (fis_text().replace("NumInputs=1", "NumInputs=1000000000000"), "max_fis_variables", r"big.fis:4: "),
    (fis_text(rng="[-1e308 1e308]"), None, r"big.fis:17: .*variable 'y': range overflows"),
    (fis_text(rule="1e400, 1 (1) : 1"), None, r"big.fis:23: .*rule 1: an MF index must be an integer"),
    (fis_text(rule="nan, 1 (1) : 1"), None, r"big.fis:23: .*rule 1: an MF index must be an integer"),
])
def test_fis_limits(tmp_path, capsys, fis, limit, expect):
    (tmp_path / "big.fis").write_text(fis)
    (tmp_path / "d.yaml").write_text(FIS_DIAGRAM)
    refused(tmp_path, capsys, tmp_path / "d.yaml", limit, expect=expect)


def test_a_big_fis_loads_when_its_limit_is_raised(tmp_path, capsys):
    (tmp_path / "big.fis").write_text(fis_text(n_mfs=1500))
    (tmp_path / "d.yaml").write_text(FIS_DIAGRAM)
    assert main(["--limit", "max_fis_mfs=2000", "check", str(tmp_path / "d.yaml")]) == 0


def test_fis_errors_never_repeat_the_file(tmp_path, capsys):
    secret = "hunter2:S3cr3t/passw0rd"
    for bad in (f"Range=[0 {secret}]", f"{secret}", f"Type='{secret}'", f"MF1={secret}"):
        text = fis_text().replace("Range=[0 1]", bad, 1)
        (tmp_path / "big.fis").write_text(text)
        (tmp_path / "d.yaml").write_text(FIS_DIAGRAM)
        assert main(["check", str(tmp_path / "d.yaml")]) == 2
        err = capsys.readouterr().err
        assert "big.fis:" in err and "S3cr3t" not in err and "hunter2" not in err, err
