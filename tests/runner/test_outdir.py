"""The results-folder contract: nothing leaves --out, and a results folder is whole or absent (SIGKILL included,
two runs at once included)."""
from __future__ import annotations

import json
import multiprocessing
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from quadflow.runner.api import simulate
from quadflow.runner.cli import main
from quadflow.runner.results.rundir import OutputFolderError, RunFolder

LAG = """
diagram: lag
parameters: {tau: 0.5, stop: 1}
solver: {method: rk4, step: 0.01, stop: stop}
blocks:
  src: {type: Step, time: 0}
  lag: {type: TransferFunction, num: [1], den: [tau, 1]}
connections: [src.out -> lag.in]
log: [src.out, lag.out]
plots:
  - {title: Step response, signals: [lag.out]PLOTFILE}
"""


def lag(plotfile: str = "") -> str:
    return LAG.replace("PLOTFILE", plotfile)


def tree(root: Path) -> set[str]:
    """Every file and folder under root, as paths relative to it."""
    return {str(p.relative_to(root)) for p in root.rglob("*")}


def run(*argv) -> int:
    return main([str(a) for a in argv])


# ----------------------------------------------------------------------------------- 1. nothing leaves --out
@pytest.mark.parametrize("name, expect", [
    ("/tmp/abs.png", "plain file name"),
    ("../up.png", "plain file name"),
    ("sub/dir.png", "plain file name"),
    ("sub\\\\dir.png", "plain file name"),
    ("..", "plain file name"),
    (".hidden.png", "hidden"),
    ("C:evil.png", "no drive"),
    ("run.json", "must end in|file of the run"),
    ("signals.npz", "must end in"),
    ("plot.txt", "must end in .png, .svg, .pdf"),
    ("", "expected a file name"),
])
def test_plot_file_must_be_a_plain_name(write, tmp_path, capsys, name, expect):
    path = write("d.yaml", lag(f", file: {json.dumps(name)}"))
    for argv in (["check", path], ["run", path, "--out", tmp_path / "res"]):
        assert run(*argv) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and "Traceback" not in err
        assert "d.yaml:10: plots: file" in err and __import__("re").search(expect, err), err
    assert tree(tmp_path) == {"d.yaml"}                     # nothing written anywhere


def test_two_plots_with_one_file_refused_and_titles_made_unique(write, tmp_path, capsys):
    text = lag(", file: a.png").replace("plots:\n", "plots:\n  - {title: Other, signals: [src.out], file: a.png}\n")
    assert run("check", write("d.yaml", text)) == 2
    assert "d.yaml:11: plots: file: 'a.png' is given to two plots" in capsys.readouterr().err
    text = lag().replace("plots:\n", "plots:\n  - {title: Step response, signals: [src.out]}\n")
    assert run("run", write("e.yaml", text), "--out", tmp_path / "res") == 0
    assert {"step_response.png", "step_response_2.png"} <= set(os.listdir(tmp_path / "res"))


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.text(alphabet="ab./\\_-:~$ \x00", min_size=0, max_size=8).map(lambda s: s + ".png"))
def test_any_plot_file_name_stays_inside_out(tmp_path_factory, name):
    root = tmp_path_factory.mktemp("names")
    work = root / "work"
    work.mkdir()
    (work / "d.yaml").write_text(lag(f", file: {json.dumps(name)}"))
    code = main(["check", str(work / "d.yaml")])
    if code == 0:
        assert main(["run", str(work / "d.yaml"), "--out", str(work / "res")]) == 0
        outside = {p for p in tree(root) if not p.startswith("work/res/") and p not in ("work", "work/d.yaml",
                                                                                        "work/res")}
        assert not outside, outside
        assert name in os.listdir(work / "res")
    else:
        assert code == 2 and tree(root) == {"work", "work/d.yaml"}


# ----------------------------------------------------------------------------------- 2. whole or absent
def test_an_earlier_run_is_replaced_as_a_whole(write, tmp_path):
    res = tmp_path / "res"
    assert run("run", write("a.yaml", lag(", file: first.png")), "--out", res) == 0
    assert (res / "first.png").exists()
    assert run("run", write("b.yaml", lag(", file: second.png")), "--out", res, "--set", "tau=0.25") == 0
    files = set(os.listdir(res))
    assert "first.png" not in files and "second.png" in files     # nothing of the first run is left
    rec = json.loads((res / "run.json").read_text())
    assert rec["parameters"]["tau"] == 0.25 and rec["status"] == "completed"
    assert tree(tmp_path) == {"a.yaml", "b.yaml", "res"} | {f"res/{f}" for f in files}   # no staging, no lock


@pytest.mark.parametrize("setup, expect", [
    (lambda p: p.write_text("x"), "exists and is not a folder"),
    (lambda p: (p.mkdir(), (p / "notes.txt").write_text("mine")), "is not a quadflow results folder"),
])
def test_out_that_is_not_a_results_folder_is_refused_before_running(write, tmp_path, capsys, setup, expect):
    out = tmp_path / "res"
    setup(out)
    before = {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()}
    path = write("d.yaml", lag())
    for argv in (["run", path, "--out", out], ["check", path, "--out", out]):
        assert run(*argv) == 2
        err = capsys.readouterr().err
        assert expect in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file() and p.name != "d.yaml"} == before


def test_out_inside_a_file_or_unwritable_is_refused(write, tmp_path, capsys):
    (tmp_path / "f").write_text("x")
    assert run("run", write("d.yaml", lag()), "--out", tmp_path / "f" / "res") == 2
    assert "is not a folder" in capsys.readouterr().err


def test_a_failed_output_keeps_the_signals_and_says_what_failed(write, tmp_path, capsys, monkeypatch):
    from quadflow.runner.results import exports

    def disk_full(res, path):
        path.write_bytes(b"partial")
        raise OSError(28, "No space left on device")
    monkeypatch.setitem(exports.WRITERS, "csv", disk_full)
    out = tmp_path / "res"
    assert run("run", write("d.yaml", lag()), "--out", out) == 1
    err = capsys.readouterr().err
    assert "signals.csv not written: No space left on device" in err
    rec = json.loads((out / "run.json").read_text())
    assert rec["status"] == "failed" and rec["simulation"] == "completed"
    assert rec["failures"][0]["output"] == "signals.csv"
    assert not (out / "signals.csv").exists()                     # no truncated file beside run.json
    data = np.load(out / "signals.npz")
    assert np.allclose(data["lag.out"], 1 - np.exp(-data["time"] / 0.5), atol=1e-9)


def test_a_plot_that_fails_to_draw_keeps_the_signals(write, tmp_path, capsys, monkeypatch):
    from quadflow.runner.results import plots

    def broken(results, spec, path, sources=None):     # what the YAML cannot show: the renderer failing
        path.write_bytes(b"\x89PNG partial")
        raise MemoryError("Agg cannot allocate the canvas")
    monkeypatch.setattr(plots, "draw_plot", broken)
    out = tmp_path / "res"
    assert run("run", write("d.yaml", lag()), "--out", out) == 1
    rec = json.loads((out / "run.json").read_text())
    assert rec["status"] == "failed" and "step_response.png not written: MemoryError" in rec["error"]
    assert {"signals.npz", "signals.csv", "run.json"} <= set(os.listdir(out))
    assert "step_response.png" not in os.listdir(out)


def _save_in_child(res, out):
    res.save(out)
    os._exit(0)


def _whole(out: Path, runs: dict) -> str:
    """Which run the folder holds (asserting it holds all of that run and nothing of another)."""
    rec = json.loads((out / "run.json").read_text())
    name = "a" if rec["parameters"]["tau"] == 0.5 else "b"
    res = runs[name]
    assert set(os.listdir(out)) == set(rec["outputs"]) if "outputs" in rec else True
    data = np.load(out / "signals.npz")
    assert rec["rows"] == res.rows == len(data["time"])
    assert np.array_equal(data["lag.out"], res["lag.out"])
    lines = (out / "signals.csv").read_text().splitlines()
    assert len(lines) == res.rows + 1 and float(lines[-1].split(",")[2]) == res["lag.out"][-1]
    return name


def test_sigkill_at_random_moments_of_the_save_leaves_a_whole_folder(write, tmp_path):
    text = lag().replace("stop: 1}", "stop: 400}")
    runs = {"a": simulate(write("a.yaml", text)), "b": simulate(write("a.yaml", text), {"tau": "0.25"})}
    out = tmp_path / "res"
    runs["a"].save(out)
    ctx = multiprocessing.get_context("fork")
    started = time.perf_counter()
    child = ctx.Process(target=_save_in_child, args=(runs["b"], out))
    child.start()
    child.join()
    duration = time.perf_counter() - started                 # one whole save, in a child like the killed ones
    state = _whole(out, runs)
    assert state == "b"
    rng = random.Random(20240610)
    outcomes = []
    for k in range(15):
        new = "a" if state == "b" else "b"
        child = ctx.Process(target=_save_in_child, args=(runs[new], out))
        child.start()
        if k % 3 != 2:                                       # killed at a random moment of its save
            time.sleep(rng.uniform(0.0, duration))
            os.kill(child.pid, signal.SIGKILL)
        child.join()
        now = _whole(out, runs)
        assert now in (state, new)                           # the previous whole run, or the new whole run
        outcomes.append((k % 3 != 2, now == new))
        state = now
    runs["a"].save(out)                                      # the next run removes what the killed ones left
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.yaml", "res"]
    assert any(killed and not done for killed, done in outcomes)   # some kills did interrupt a save


def test_two_runs_at_once_into_one_folder_give_one_result_and_one_clear_error(write, tmp_path):
    import shutil
    shutil.copy(Path(__file__).parent / "data" / "wait_blocks.py", tmp_path / "wait_blocks.py")
    go = tmp_path / "go"
    text = lag().replace("diagram: lag\n", "diagram: lag\nimports: [wait_blocks.py]\n").replace(
        "  src: {type: Step, time: 0}", f"  src: {{type: Step, time: 0}}\n  hold: {{type: WaitForFile, path: '{go}'}}")
    path = write("d.yaml", text)
    out = tmp_path / "res"
    cmd = [sys.executable, "-m", "quadflow.runner.cli", "run", str(path), "--out", str(out), "--no-progress"]
    first = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lock = tmp_path / ".res.lock"
    deadline = time.time() + 120
    while not lock.exists() and first.poll() is None and time.time() < deadline:
        time.sleep(0.01)
    assert lock.exists(), "the first run never took the folder's lock"     # it now waits in a block's start()
    second = subprocess.run(cmd + ["--set", "tau=0.25"], capture_output=True, text=True, timeout=120)
    go.write_text("")
    out1, err1 = first.communicate(timeout=300)
    assert first.returncode == 0, err1
    assert second.returncode == 2
    assert second.stderr.strip().splitlines()[-1] == (
        f"error: --out {out}: another quadflow run is writing into this folder now; wait for it to finish or "
        f"choose another folder")
    assert json.loads((out / "run.json").read_text())["parameters"]["tau"] == 0.5
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.yaml", "go", "res", "wait_blocks.py"]


def test_the_python_api_refuses_a_folder_in_use(write, tmp_path):
    res = simulate(write("d.yaml", lag()))
    with RunFolder(tmp_path / "res"):
        with pytest.raises(OutputFolderError, match="another quadflow run is writing"):
            res.save(tmp_path / "res")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.yaml"]
