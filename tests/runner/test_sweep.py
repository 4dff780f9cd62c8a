"""`quadflow sweep`: the grid's runs, on a local Dask cluster, give the same numbers as single runs (analytic
check); --grid values are expressions (lists, calls with commas) and its errors speak of --grid."""
from __future__ import annotations

import math

import pandas as pd
import pytest

from quadflow.blocks.core.errors import QuadflowError
from quadflow.runner.cli import main
from quadflow.runner.studies.sweep import parse_grid, split_top_level

LAG = """
diagram: lag
parameters: {tau: 1.0, gain: 1.0}
solver: {method: rk4, step: 0.001, stop: 2}
blocks:
  src: {type: Step, time: 0, final: gain}
  lag: {type: TransferFunction, num: [1], den: [tau, 1]}
connections: [src.out -> lag.in]
log: [lag.out]
metrics:
  - {name: y_end, kind: final, signal: lag.out}
"""


def test_sweep_grid_matches_analytic(write, tmp_path, capsys):
    """y(2) = gain (1 - exp(-2 / tau)) for a first-order lag; two worker processes (a real LocalCluster)."""
    path = write("lag.yaml", LAG)
    out = tmp_path / "sweep"
    code = main(["sweep", str(path), "--grid", "tau=0.5,1,2", "--grid", "gain=linspace(1,3,2)", "--jobs", "2",
                 "--out", str(out), "--no-plots"])
    assert code == 0
    table = pd.read_parquet(out / "results.parquet")
    assert len(table) == 6
    assert sorted(zip(table["tau"], table["gain"])) == [(a, b) for a in (0.5, 1, 2) for b in (1.0, 3.0)]
    for _, r in table.iterrows():
        assert r["status"] == "completed"
        assert abs(r["y_end"] - r["gain"] * (1 - math.exp(-2 / r["tau"]))) < 1e-9
    assert table["worker"].nunique() == 2           # both workers took runs
    assert len(pd.read_csv(out / "results.csv")) == 6
    assert "6 runs, 6 completed, 0 failed" in capsys.readouterr().out


def test_sweep_reports_bad_points(write, tmp_path, capsys):
    path = write("lag.yaml", LAG)
    code = main(["sweep", str(path), "--grid", "tau=1,[1, 2]", "--grid", "gain=1", "--jobs", "1", "--out",
                 str(tmp_path / "s"), "--no-plots"])
    assert code == 1
    out = capsys.readouterr().out
    assert "1 failed" in out
    table = pd.read_parquet(tmp_path / "s" / "results.parquet")
    bad = table[table["tau"] == "[1, 2]"]
    assert list(bad["status"]) == ["error"] and bad["error"].iloc[0]
    assert math.isnan(bad["y_end"].iloc[0])
    assert table.loc[table["tau"] == "1", "status"].tolist() == ["completed"]


def test_grid_values_are_expressions():
    assert split_top_level("1, max(2,3), [4, 5], 'a,b'") == ["1", "max(2,3)", "[4, 5]", "'a,b'"]
    grid = parse_grid(["kp=linspace(1,4,3)", "w=[0,0,1],[1,0,0]", "ki=1/2"])
    assert grid == {"kp": "linspace(1,4,3)", "w": ["[0,0,1]", "[1,0,0]"], "ki": "1/2"}


def test_grid_levels_from_one_expression(write, tmp_path):
    """kp=linspace(1,4,3) is three levels 1, 2.5, 4 (not split at its commas); a list of vectors is vector levels."""
    from quadflow.runner.studies.study import prepare, _spec
    from quadflow.runner.studies.sweep import sweep_study
    path = write("lag.yaml", LAG)
    spec = _spec(sweep_study(path, parse_grid(["tau=linspace(1,4,3)", "gain=[1, 2]"])))
    runs = prepare(spec).runs
    assert [r.values["tau"] for r in runs] == [1.0, 1.0, 2.5, 2.5, 4.0, 4.0]
    assert [r.overrides["gain"] for r in runs[:2]] == ["1", "2"]


@pytest.mark.parametrize("arg, message", [
    ("kp", "--grid expects NAME=EXPR"),
    ("kp=", "--grid expects NAME=EXPR"),
    ("kp=1,,2", "--grid kp: an empty value"),
    ("kp=linspace(1,4", "--grid kp: invalid expression"),
    ("kp=foo(1)", "--grid kp: in 'foo(1)': function 'foo' is not allowed"),
])
def test_grid_errors_speak_of_grid(arg, message):
    with pytest.raises(QuadflowError) as err:
        parse_grid([arg])
    assert message in str(err.value) and "--set" not in str(err.value)


def test_sweep_cli_errors(write, tmp_path, capsys):
    path = write("lag.yaml", LAG)
    assert main(["sweep", str(path), "--grid", "kp=1,2", "--out", str(tmp_path / "a")]) == 2
    err = capsys.readouterr().err
    assert "'kp' is not a parameter of lag.yaml" in err and "Traceback" not in err
    assert main(["sweep", str(path), "--grid", "tau=(1"]) == 2
    assert "--grid tau:" in capsys.readouterr().err
    assert main(["sweep", str(path)]) == 2
    assert "at least one --grid" in capsys.readouterr().err


def test_worker_count_never_exceeds_runs_or_cores(write, tmp_path, capsys):
    from quadflow.runner.studies.study_exec import cores, plan_workers
    notes: list[str] = []
    assert plan_workers(64, 3, notes) == min(3, cores())
    assert notes and "--workers 64: using" in notes[0]
    notes.clear()
    assert plan_workers(64, 10_000, notes) == cores() and f"the {cores()} cores" in notes[0]
    notes.clear()
    assert plan_workers(None, 1, notes) == 1 and not notes
    path = write("lag.yaml", LAG)
    assert main(["sweep", str(path), "--grid", "tau=1", "--workers", "8", "--out", str(tmp_path / "w"),
                 "--no-plots"]) == 0
    assert "--workers 8: using 1 (no more worker processes than the 1 runs to make)" in capsys.readouterr().err
