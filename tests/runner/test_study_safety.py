"""Studies against hostile or unlucky folders and inputs: --overwrite replaces only a folder a study provably
made, names and options are never paths out of the study folder, --resume refuses a store it did not write (or
one changed since), one study at a time per folder, a design too large is refused before it is built, and every
interruption (an injected Ctrl-C in a run, a real SIGTERM) leaves a truthful record that --resume completes."""
from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pandas as pd
import pytest

from quadflow.blocks.core.errors import QuadflowError
from quadflow.runner.cli import main
from quadflow.runner.studies.study import StudyInterrupted, study

LAG = """
diagram: lag
parameters: {tau: 1.0, gain: 1.0}
solver: {method: rk4, step: 0.01, stop: 1}
blocks:
  src: {type: Step, time: 0, final: gain}
  lag: {type: TransferFunction, num: [1], den: [tau, 1]}
connections: [src.out -> lag.in]
log: [lag.out]
metrics:
  - {name: y_end, kind: final, signal: lag.out}
"""


@pytest.fixture
def lag(write):
    return write("lag.yaml", LAG)


def cli(*args) -> int:
    return main(["study", *map(str, args), "--no-plots", "--no-progress", "--workers", "1"])


def tree(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


# ----------------------------------------------------------------------------------------------- --overwrite
def test_overwrite_leaves_a_folder_with_a_hand_written_record(lag, write, tmp_path, capsys):
    """A study.json alone proves nothing: the folder and the user's file survive, exit 2."""
    path = write("s.yaml", f"diagram: {lag}\nfactors: {{tau: [1, 2]}}\n")
    out = tmp_path / "thesis"
    out.mkdir()
    (out / "study.json").write_text("{}")
    (out / "chapter1.tex").write_text("months of work")
    before = tree(out)
    assert cli(path, "--out", out, "--overwrite") == 2
    assert "not provably a quadflow study folder" in capsys.readouterr().err
    assert tree(out) == before and sorted(os.listdir(out)) == ["chapter1.tex", "study.json"]


def test_overwrite_of_a_real_study_holding_a_user_file_is_refused(lag, write, tmp_path, capsys):
    path = write("s.yaml", f"diagram: {lag}\nfactors: {{tau: [1, 2]}}\n")
    out = tmp_path / "s"
    assert cli(path, "--out", out) == 0
    (out / "notes.txt").write_text("mine")
    assert cli(path, "--out", out, "--overwrite") == 2
    assert "holds files a study does not write (notes.txt)" in capsys.readouterr().err
    assert (out / "notes.txt").read_text() == "mine" and (out / "results.parquet").is_file()
    (out / "notes.txt").unlink()
    (out / "signals").mkdir()
    (out / "signals" / "draft.txt").write_text("mine too")
    assert cli(path, "--out", out, "--overwrite") == 2
    assert "(signals/draft.txt)" in capsys.readouterr().err and (out / "signals" / "draft.txt").is_file()
    shutil.rmtree(out / "signals")
    assert cli(path, "--out", out, "--overwrite") == 0          # a study's own folder is replaced


@pytest.mark.parametrize("where", [".", "..", "home"])
def test_current_home_and_ancestor_folders_are_never_study_folders(lag, write, tmp_path, monkeypatch, capsys,
                                                                   where):
    path = write("s.yaml", f"diagram: {lag}\nfactors: {{tau: [1, 2]}}\n")
    work = tmp_path / "home" / "work"
    work.mkdir(parents=True)
    (work / "mine.txt").write_text("mine")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    monkeypatch.chdir(work)
    before = tree(tmp_path / "home")
    target = tmp_path / "home" if where == "home" else where
    for extra in ([], ["--overwrite"], ["--resume"]):
        assert cli(path, "--out", target, *extra) == 2
        err = capsys.readouterr().err
        assert "a study needs a folder of its own" in err and "Traceback" not in err
    assert tree(tmp_path / "home") == before


# ----------------------------------------------------------------------------------------------- names as paths
@pytest.mark.parametrize("name", ["../../escaped", "/tmp/escaped-study", "a/b", ".."])
def test_a_study_name_is_not_a_path(lag, write, tmp_path, monkeypatch, capsys, name):
    work = tmp_path / "a" / "b"
    work.mkdir(parents=True)
    monkeypatch.chdir(work)
    path = write("s.yaml", f"study: {json.dumps(name)}\ndiagram: {lag}\nfactors: {{tau: [1, 2]}}\n")
    assert cli(path) == 2
    err = capsys.readouterr().err
    assert f"{path}:1:" in err and "expected a plain name" in err
    assert not (tmp_path / "escaped").exists() and not Path("/tmp/escaped-study").exists()
    assert not (work / "results").exists()


def test_a_run_option_cannot_write_outside_the_study_folder(lag, write, tmp_path, capsys):
    elsewhere = tmp_path / "elsewhere"
    path = write("s.yaml", f"diagram: {lag}\nfactors: {{tau: [1, 2]}}\noptions:\n  out: {elsewhere}\n")
    assert cli(path, "--out", tmp_path / "s") == 2
    err = capsys.readouterr().err
    assert f"{path}:4:" in err and "options: 'out' is refused" in err
    assert not elsewhere.exists() and not (tmp_path / "s").exists()


# ----------------------------------------------------------------------------------------------- bounds
@pytest.mark.parametrize("design, line, message", [
    ('factors:\n  tau: "linspace(1, 2, 10000)"\n  gain: "linspace(1, 2, 10000)"\n', 4,
     "factor 'gain': 10,000 levels make the design larger than max_runs allows (at most 100 levels here"),
    ('factors:\n  tau: "linspace(1, 2, 1000000)"\n  gain: "linspace(1, 2, 1000000)"\n', 4,
     "factor 'gain': 1,000,000 levels"),
    ("factors:\n  gain: {uniform: [1, 2]}\nsamples: 1000000000\n", 4,
     "samples: 1,000,000,000: more than max_runs = 1,000,000 runs"),
    ("factors:\n  tau: [1, 2, 3]\n  gain: [1, 2, 3, 4]\nmax_runs: 10\n", 4,
     "factor 'gain': 4 levels make the design larger"),
])
def test_a_design_too_large_is_refused_before_it_is_built(lag, write, tmp_path, capsys, design, line, message):
    path = write("s.yaml", f"diagram: {lag}\n{design}")
    assert cli(path, "--out", tmp_path / "s") == 2
    err = capsys.readouterr().err
    assert f"{path}:{line}:" in err and message in err and "max_runs" in err
    assert not (tmp_path / "s").exists()


def test_max_runs_raises_the_limit(lag, write, tmp_path):
    path = write("s.yaml", f"diagram: {lag}\nfactors: {{tau: [1, 2, 3], gain: [1, 2, 3, 4]}}\nmax_runs: 12\n")
    assert len(study(path, tmp_path / "s", workers=1, plots=False)) == 12


# ----------------------------------------------------------------------------------------------- --resume
@pytest.fixture
def half_done(lag, write, tmp_path):
    """A study of four runs stopped by Ctrl-C after two (its folder and study file)."""
    path = write("a.yaml", f"diagram: {lag}\nfactors: {{tau: [0.5, 1, 2, 4]}}\n")
    out = tmp_path / "a"

    def stop_at_2(progress):
        if progress.done >= 2:
            raise KeyboardInterrupt

    with pytest.raises(StudyInterrupted):
        study(path, out, workers=1, plots=False, on_progress=stop_at_2)
    return path, out


def other_study(write, tmp_path) -> Path:
    """Another study (another diagram, another factor), finished: its results.parquet."""
    other = write("other.yaml", LAG.replace("gain: 1.0", "gain: 5.0"))
    path = write("b.yaml", f"diagram: {other}\nfactors: {{gain: [10, 20, 30, 40]}}\n")
    study(path, tmp_path / "b", workers=1, plots=False)
    return tmp_path / "b" / "results.parquet"


def resume_refused(path, out, capsys, message) -> None:
    assert cli(path, "--out", out, "--resume") == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err and "internal error" not in err


def test_resume_refuses_another_studys_results(half_done, write, tmp_path, capsys):
    path, out = half_done
    shutil.copy(other_study(write, tmp_path), out / "results.parquet")
    resume_refused(path, out, capsys, "its content changed since this study wrote it")


def test_resume_refuses_a_foreign_part(half_done, write, tmp_path, capsys):
    path, out = half_done
    (out / "parts").mkdir()
    shutil.copy(other_study(write, tmp_path), out / "parts" / "000007.parquet")
    resume_refused(path, out, capsys, "was not written by this study")


def test_resume_refuses_edited_metrics(half_done, capsys):
    path, out = half_done
    table = pd.read_parquet(out / "results.parquet")
    table.loc[0, "y_end"] = 42.0
    table.to_parquet(out / "results.parquet", index=False)
    resume_refused(path, out, capsys, "its content changed since this study wrote it")


def test_resume_refuses_a_truncated_table(half_done, capsys):
    path, out = half_done
    data = (out / "results.parquet").read_bytes()
    (out / "results.parquet").write_bytes(data[: len(data) // 2])
    resume_refused(path, out, capsys, "its content changed since this study wrote it")


def test_resume_refuses_a_part_linked_elsewhere(half_done, capsys):
    path, out = half_done
    (out / "parts").mkdir()
    (out / "parts" / "000009.parquet").symlink_to("/etc/passwd")
    resume_refused(path, out, capsys, "is a symbolic link")


@pytest.mark.parametrize("text", ["{not json", "[]", ""])
def test_resume_refuses_a_corrupt_record(half_done, capsys, text):
    path, out = half_done
    (out / "study.json").write_text(text)
    resume_refused(path, out, capsys, "study.json")


def test_resume_completes_a_study_cut_short(half_done, capsys):
    path, out = half_done
    assert cli(path, "--out", out, "--resume") == 0
    assert "4 runs, 4 completed" in capsys.readouterr().out
    assert sorted(pd.read_parquet(out / "results.parquet")["run_id"]) == [0, 1, 2, 3]


@pytest.mark.parametrize("second", ["resume", "new"])
def test_one_study_at_a_time_in_a_folder(half_done, second):
    """While a study runs in a folder, a second one (a --resume, or a new study) stops at once; the first
    finishes with every run once."""
    path, out = half_done
    inside, release = threading.Event(), threading.Event()
    result: dict = {}

    def hold(progress):
        inside.set()
        release.wait(120)

    first = threading.Thread(target=lambda: result.update(table=study(path, out, workers=1, plots=False,
                                                                      resume=True, on_progress=hold)))
    first.start()
    try:
        assert inside.wait(120)
        with pytest.raises(QuadflowError, match="another study is using this folder now"):
            study(path, out, workers=1, plots=False, resume=second == "resume")
    finally:
        release.set()
        first.join(120)
    assert sorted(result["table"]["run_id"]) == [0, 1, 2, 3]


# ----------------------------------------------------------------------------------------------- interruptions
STOPPER = """
import os

from quadflow.blocks.core.base import Block, Param, Port


class StopOnce(Block):
    \"\"\"Passes its input through; when armed and the flag file exists, removes it and raises KeyboardInterrupt
    mid-run (where a Ctrl-C lands: inside the engine's loop).\"\"\"

    params = (Param("armed", default=0.0),)
    inputs = (Port("in"),)
    outputs = (Port("out"),)

    def output(self, t, u):
        flag = os.environ.get("QF_TEST_STOP_FLAG", "")
        if self.armed and t > 0.5 and flag and os.path.exists(flag):
            os.remove(flag)
            raise KeyboardInterrupt
        return u
"""


def test_ctrl_c_inside_a_run_is_an_interruption_and_resume_makes_that_run(write, tmp_path, monkeypatch):
    """A Ctrl-C landing inside a run (the engine keeps the partial run as 'interrupted'): the study stops,
    that run is not done, the record says interrupted; --resume makes it."""
    (tmp_path / "stop_blocks.py").write_text(STOPPER)
    path = write("stop.yaml", """
        diagram: stop
        imports: [stop_blocks.py]
        parameters: {armed: 0, gain: 1}
        solver: {method: rk4, step: 0.01, stop: 1}
        blocks:
          src: {type: Step, time: 0, final: gain}
          lag: {type: TransferFunction, num: [1], den: [1, 1]}
          stop: {type: StopOnce, armed: armed}
        connections: [src.out -> lag.in, lag.out -> stop.in]
        log: [stop.out]
    """)
    flag = tmp_path / "flag"
    flag.write_text("")
    monkeypatch.setenv("QF_TEST_STOP_FLAG", str(flag))
    spec = {"diagram": str(path), "factors": {"armed": [0, 0, 1, 0]}}
    out = tmp_path / "s"
    with pytest.raises(StudyInterrupted) as err:
        study(spec, out, workers=1, plots=False)
    assert (err.value.done, err.value.total) == (2, 4)
    rec = json.loads((out / "study.json").read_text())
    assert rec["status"] == "interrupted" and rec["sessions"][0]["runs_finished"] == 2
    assert sorted(pd.read_parquet(out / "results.parquet")["run_id"]) == [0, 1]
    table = study(spec, out, workers=1, plots=False, resume=True)
    assert sorted(table["run_id"]) == [0, 1, 2, 3] and (table["status"] == "completed").all()
    assert list(table["session"]) == [1, 1, 2, 2]


def test_sigterm_leaves_a_truthful_record_and_resume_completes(tmp_path):
    """SIGTERM to a one-worker study (the command's own process): exit 143, the record says interrupted and
    counts exactly the runs kept; --resume makes every other run once."""
    import yaml
    noisy = str(Path(__file__).parent / "data" / "noisy_lag.yaml")
    spec = {"diagram": noisy, "stop": 15, "factors": {"tau": [0.25, 0.5], "seed": {"seed": True}},
            "samples": 20, "seed": 3}
    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump(spec))
    out = tmp_path / "s"
    base = [sys.executable, "-m", "quadflow.runner.cli", "study", str(path), "--out", str(out), "--no-plots",
            "--workers", "1"]
    proc = subprocess.Popen(base, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline and not list((out / "parts").glob("*.parquet")):
            time.sleep(0.05)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert "interrupted (SIGTERM)" in err and "continue with --resume" in err and "Traceback" not in err
    kept = pd.read_parquet(out / "results.parquet")
    rec = json.loads((out / "study.json").read_text())
    assert rec["status"] == "interrupted" and rec["sessions"][0]["status"] == "interrupted"
    assert rec["sessions"][0]["runs_finished"] == len(kept) < 40
    assert rec["sessions"][0]["runs_not_made"] == 40 - len(kept)
    done = subprocess.run(base + ["--resume"], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert "40 runs, 40 completed" in done.stdout
    table = pd.read_parquet(out / "results.parquet")
    assert sorted(table["run_id"]) == list(range(40)) and (table["session"] == 1).sum() == len(kept)


# ----------------------------------------------------------------------------------------------- remote schedulers
@pytest.mark.parametrize("extra, message", [
    ([], "needs the cluster's security (--security FILE"),
    (["--security", "SEC"], "a 'tcp://' address is not encrypted"),
])
def test_a_scheduler_by_address_needs_its_security(lag, write, tmp_path, capsys, extra, message):
    from quadflow.runner.studies.study_exec import write_security
    security = write_security(tmp_path / "tls")
    path = write("s.yaml", f"diagram: {lag}\nfactors: {{tau: [1, 2]}}\n")
    args = [a.replace("SEC", str(security)) for a in extra]
    assert main(["study", str(path), "--out", str(tmp_path / "s"), "--scheduler", "tcp://127.0.0.1:8786",
                 *args]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "s").exists()


def test_security_files_are_private_and_checked(tmp_path, capsys):
    from quadflow.runner.studies.study_exec import load_security, write_security
    security = write_security(tmp_path / "tls")
    assert (tmp_path / "tls").stat().st_mode & 0o777 == 0o700
    assert (tmp_path / "tls" / "key.pem").stat().st_mode & 0o777 == 0o600
    assert load_security(security).require_encryption
    os.chmod(tmp_path / "tls" / "key.pem", 0o644)
    with pytest.raises(QuadflowError, match="readable by other users"):
        load_security(security)
    bad = tmp_path / "bad.yaml"
    bad.write_text("tls_ca_file: cert.pem\ntls_cert: x\n")
    with pytest.raises(QuadflowError, match=rf"{bad}:2: unknown key 'tls_cert'"):
        load_security(bad)
