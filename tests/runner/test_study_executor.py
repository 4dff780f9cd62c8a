"""A study picks its executor by its size: a few seconds of runs in this process, more on a local Dask cluster,
--scheduler's cluster when given, --workers and --executor as asked; the choice is printed in one line and
each session records its executor, the overhead per run and the engine tier of every run."""
from __future__ import annotations

import json

import pandas as pd
import pytest

import quadflow
from quadflow.blocks.core.errors import QuadflowError
from quadflow.runner.cli import main
from quadflow.runner.studies.study_exec import DASK_WORTH_S, choose_executor, cores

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


@pytest.mark.parametrize("runs, run_s, cores, kind, workers", [
    (9, 1.0, 2, "serial", 1),                 # a 3x3 sweep of 1 s runs: 9 s, less than a cluster is worth
    (200, 0.03, 2, "serial", 1),              # 200 runs of 30 ms: 6 s
    (200, 1.0, 2, "local", 2),                # 200 s of runs: the cluster, one worker per core
    (50, 1.0, 8, "local", 8),
    (3, 60.0, 8, "local", 3),                 # long runs: never more workers than runs
    (1, 600.0, 8, "serial", 1),               # one run: nothing to share out
    (1000, 1.0, 1, "serial", 1),              # one core: a cluster runs no more at once
])
def test_the_size_decides(runs, run_s, cores, kind, workers):
    choice = choose_executor(runs, run_s, n_cores=cores)
    assert (choice.kind, choice.workers) == (kind, workers)
    assert choice.line().startswith("executor: ") and "\n" not in choice.line()


def test_the_threshold_is_the_work_in_all():
    just_under = choose_executor(10, 0.99 * DASK_WORTH_S / 10, n_cores=4)
    just_over = choose_executor(10, 1.01 * DASK_WORTH_S / 10, n_cores=4)
    assert just_under.kind == "serial" and just_over.kind == "local"


def test_what_is_asked_is_taken():
    assert choose_executor(5, 0.001, scheduler="tls://10.0.0.1:8786", n_cores=8).kind == "remote"
    assert choose_executor(10_000, 10.0, executor="serial", n_cores=8).kind == "serial"
    dask = choose_executor(4, 0.001, executor="dask", n_cores=8)
    assert dask.kind == "local" and dask.reason == "--executor dask"
    assert choose_executor(10_000, 10.0, workers=1, n_cores=8).kind == "serial"
    notes: list[str] = []
    two = choose_executor(9, 0.001, workers=2, notices=notes)          # --workers 2: a cluster of 2 (cores)
    assert two.workers == min(2, cores()) and two.kind == ("local" if two.workers > 1 else "serial")
    assert choose_executor(9, None, n_cores=8).kind == "serial"          # not measured yet: start here
    with pytest.raises(QuadflowError, match="--executor"):
        choose_executor(9, 1.0, executor="threads")
    with pytest.raises(QuadflowError, match="--workers"):
        choose_executor(9, 1.0, workers=0)


def test_a_small_sweep_runs_here_and_says_so(write, tmp_path, capsys):
    path = write("lag.yaml", LAG)
    out = tmp_path / "s"
    assert main(["sweep", str(path), "--grid", "tau=0.5,1,2", "--grid", "gain=1,2,3", "--out", str(out),
                 "--no-plots", "--no-progress"]) == 0
    captured = capsys.readouterr()
    lines = [line for line in captured.err.splitlines() if line.startswith("executor:")]
    assert len(lines) == 1 and lines[0].startswith("executor: in this process (9 runs of about")
    table = pd.read_parquet(out / "results.parquet")
    assert table["worker"].str.startswith("local-").all()          # no Dask worker made a run
    assert set(table["tier"]) == {"compiled"}                       # auto: the compiled tier
    session = json.loads((out / "study.json").read_text())["sessions"][0]
    assert session["executor"]["kind"] == "serial" and session["tiers"] == {"compiled": 9}
    phase = session["phases"][0]
    assert phase["runs"] == 9 and phase["overhead_per_run_ms"] is not None
    assert "9 runs in this process: overhead" in captured.out       # the summary prints the overhead


def test_a_forced_dask_study_prints_its_overhead(write, tmp_path, capsys):
    path = write("lag.yaml", LAG)
    out = tmp_path / "d"
    assert main(["sweep", str(path), "--grid", "tau=0.5,1,2,4", "--executor", "dask", "--out", str(out),
                 "--no-plots", "--no-progress"]) == 0
    captured = capsys.readouterr()
    assert "executor: a local Dask cluster of" in captured.err
    session = json.loads((out / "study.json").read_text())["sessions"][0]
    assert session["cluster"]["kind"] == "local" and session["startup_s"] > 0
    phase = session["phases"][-1]
    assert phase["kind"] == "local" and phase["runs"] == 4
    # the overhead is the workers' time beyond the runs' own: slots x wall - the runs' wall_s, per run
    table = pd.read_parquet(out / "results.parquet")
    assert phase["runs_own_s"] == pytest.approx(table["wall_s"].sum(), abs=1e-3)
    expected = 1000 * (phase["slots"] * phase["wall_s"] - phase["runs_own_s"]) / 4
    # study.json keeps wall_s and runs_own_s to 0.1 ms and the overhead to 1 us, computed before rounding
    rounding = 1000 * (phase["slots"] + 1) * 0.5e-4 / 4 + 0.5e-3
    assert phase["overhead_per_run_ms"] == pytest.approx(expected, abs=rounding)
    assert "4 runs on Dask (local cluster" in captured.out and "ms a run" in captured.out
    assert not table["worker"].str.startswith("local-").any()


def test_the_executor_option_is_checked(write, tmp_path):
    path = write("lag.yaml", LAG)
    with pytest.raises(QuadflowError, match="--executor: expected one of auto, serial, dask"):
        quadflow.study({"diagram": str(path), "factors": {"tau": [1, 2]}}, tmp_path / "x", executor="pool")
    assert not (tmp_path / "x").exists()
