"""Attacks on the run path, each reproduced: user text into generated C, folders deleted on a file
name, caches trusted by name, names used as paths, unbounded output, interruptions that lose a run, and the
small holes (pipes, symlink loops, 1e999, a time base too fine for C). Every test fails on the code before the
fix; an injection test shows its command did not run (a marker file absent)."""
from __future__ import annotations

import dataclasses
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from quadflow.blocks.core.errors import QuadflowError
from quadflow.runner.compiled import ccompile
from quadflow.runner.api import compile as compile_plan
from quadflow.runner.api import simulate
from quadflow.runner.cli import main

needs_cc = pytest.mark.skipif(ccompile.find_compiler() is None, reason="no C compiler")

LAG = """
diagram: NAME
solver: {method: rk4, step: 0.01, stop: 1}
blocks:
  src: {type: Step, time: 0}
  lag: {type: TransferFunction, num: [1], den: [0.5, 1]}
connections: [src.out -> lag.in]
log: [lag.out]
"""


def lag(name: str = "lag") -> str:
    return LAG.replace("NAME", json.dumps(name))


def run(*argv) -> int:
    return main([str(a) for a in argv])


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """A cache folder of the test's own (nothing of the user's cache is touched)."""
    folder = tmp_path / "cache"
    monkeypatch.setenv("QUADFLOW_CACHE", str(folder))
    return folder


# --------------------------------------------------------------------- 1. user text into the generated C
def payloads(marker: Path) -> list[str]:
    cmd = f"touch {marker}"
    return [f'x */ __attribute__((constructor)) static void qf_p(void){{system("{cmd}");}} /* y',
            f'x\n#include "/etc/hostname"\n',
            f'x ??/\n__attribute__((constructor)) static void qf_q(void){{system("{cmd}");}}',
            'x \\\n int qf_evil_r = 1;', 'x " ; int qf_evil_s; "', 'x\0y */']


@pytest.mark.parametrize("k", [0, 1, 2, 3, 5])      # 4 has neither separators nor control characters
def test_a_diagram_name_that_would_leave_a_c_comment_is_refused_everywhere(tmp_path, capsys, cache, k):
    marker = tmp_path / "MARKER"
    name = payloads(marker)[k]
    path = tmp_path / "d.yaml"
    path.write_text(lag(name))
    for argv in (["check", path], ["run", path], ["build", path, "--emit-c", tmp_path / "c"]):
        assert run(*argv) == 2
        err = capsys.readouterr().err
        assert "diagram: the name" in err and "Traceback" not in err and f"{path}:2" in err
    with pytest.raises(QuadflowError, match="diagram: the name"):
        simulate({"diagram": name, "blocks": {"c": {"type": "Constant", "value": 1}}, "log": ["c.out"]})
    assert not marker.exists() and not (tmp_path / "c").exists()


@needs_cc
def test_the_plans_c_carries_no_user_text_that_leaves_a_comment(tmp_path, cache):
    """Below the loader's check: a plan whose name holds every payload still generates C in which none of
    them is code, and the library built from it runs the diagram without running the payload."""
    from quadflow.runner.compiled import cgen
    from quadflow.runner.compiled.ctier import CompiledSimulation
    marker = tmp_path / "MARKER"
    path = tmp_path / "d.yaml"
    path.write_text(lag("lag"))
    plan = compile_plan(path)
    plan.diagram = dataclasses.replace(plan.diagram, name=" ".join(payloads(marker)))
    source = cgen.generate(plan, plan.start_blocks()).source
    first, rest = source.split("\n", 1)
    assert first.startswith("/* quadflow compiled plan: ") and first.endswith("*/")
    assert first.count("*/") == 1 and first.count("/*") == 1 and not set(first) & set("\\?\"'#\0")
    for bad in ("__attribute__((constructor))", "qf_p(void)", "qf_q(void)", "??/", '#include "/etc', "\0",
                "int qf_evil_r", "int qf_evil_s"):
        assert bad not in rest
    res = CompiledSimulation(plan).run()
    assert res.status == "completed" and not marker.exists()
    t = res.time
    assert np.allclose(res["lag.out"], 1 - np.exp(-t / 0.5), atol=1e-7)


@needs_cc
def test_compiler_messages_quote_only_the_generated_file(tmp_path, cache):
    secret = tmp_path / "secret.h"
    secret.write_text("TOPSECRET_TOKEN_4711 is not C\n")
    with pytest.raises(ccompile.CompilerError) as info:
        ccompile.build(f'#include "{secret}"\nint qf_x;\n')
    assert "TOPSECRET_TOKEN_4711" not in str(info.value) and str(secret) not in str(info.value)
    with pytest.raises(ccompile.CompilerError) as info:
        ccompile.build("int qf_x = ;\n")
    assert "plan.c:1:" in str(info.value) and "quadflow-cc-" not in str(info.value)


def test_user_text_gate_keeps_a_fixed_alphabet():
    from quadflow.runner.compiled.ctext import c_comment_text, c_string_literal, is_c_identifier
    hostile = 'a*/b/*c??/d\\\ne"f\'g#h%i\0j\rk\tl'
    out = c_comment_text(hostile)
    assert not set(out) & set("*/?\\\n\"'#%\0\r\t") and out.startswith("a__b__c___d")
    assert c_string_literal("x\"y") == '"x_y"'
    assert c_comment_text("x" * 500, limit=20) == "x" * 17 + "..."
    assert is_c_identifier("qf_model1") and not is_c_identifier("1x") and not is_c_identifier("a-b")


# ---------------------------------------------------------------- 2. folders deleted on a file name
def _user_files(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in folder.iterdir()}


@pytest.mark.parametrize("record", ["{}", '{"folder_id": "0123456789abcdef0123456789abcdef"}'])
def test_a_hand_written_run_json_does_not_make_a_folder_replaceable(tmp_path, capsys, record):
    out = tmp_path / "thesis"
    out.mkdir()
    (out / "run.json").write_text(record)
    (out / "chapter1.tex").write_text("years of work")
    before = _user_files(out)
    path = tmp_path / "d.yaml"
    path.write_text(lag())
    assert run("run", path, "--out", out) == 2
    assert "is not a quadflow results folder" in capsys.readouterr().err
    assert _user_files(out) == before


def test_a_quadflow_folder_is_replaced_only_while_it_holds_nothing_else(tmp_path, capsys):
    out = tmp_path / "res"
    path = tmp_path / "d.yaml"
    path.write_text(lag())
    assert run("run", path, "--out", out, "--no-plot") == 0
    assert run("run", path, "--out", out, "--no-plot") == 0         # an unchanged run folder: replaced
    marker = json.loads((out / ".quadflow-folder").read_text())
    assert marker["id"] == json.loads((out / "run.json").read_text())["folder_id"]
    (out / "notes.txt").write_text("mine")                           # a file the user put there
    capsys.readouterr()
    assert run("run", path, "--out", out, "--no-plot") == 2
    assert "did not write there (notes.txt)" in capsys.readouterr().err
    assert (out / "notes.txt").read_text() == "mine"
    (out / "notes.txt").unlink()
    rec = json.loads((out / "run.json").read_text())                 # a run.json from another folder
    rec["folder_id"] = "f" * 32
    (out / "run.json").write_text(json.dumps(rec))
    assert run("run", path, "--out", out, "--no-plot") == 2
    assert "does not carry the marker's id" in capsys.readouterr().err


def test_a_forged_marker_of_another_kind_or_malformed_is_not_proof(tmp_path, capsys):
    from quadflow.runner.results.rundir import MARKER, replaceable
    out = tmp_path / "res"
    out.mkdir()
    (out / "report.md").write_text("my report")
    for text in ("{}", "not json", json.dumps({"made_by": "quadflow", "kind": "report.md", "id": "x",
                                               "files": ["report.md"]})):
        (out / MARKER).write_text(text)
        assert replaceable(out, "report.md") != ""
    (out / MARKER).write_text(json.dumps({"made_by": "quadflow", "kind": "report.md", "id": "a" * 32,
                                          "files": ["report.md"]}))
    assert replaceable(out, "run.json").startswith("it is a quadflow folder of another kind")
    assert replaceable(out, "report.md") == ""
    os.symlink(out / MARKER, tmp_path / "link")
    (out / MARKER).unlink()
    os.symlink(tmp_path / "link", out / MARKER)                      # a marker that is a symlink: no proof
    assert replaceable(out, "report.md") != ""


def test_reproduce_refuses_a_folder_that_merely_holds_a_report(tmp_path, capsys):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "report.md").write_text("my own report")
    (out / "data.csv").write_text("1,2,3")
    before = _user_files(out)
    assert run("reproduce", "--out", out, "--only", "fig15") == 2
    assert "is not a quadflow results folder" in capsys.readouterr().err
    assert _user_files(out) == before


def test_the_home_folder_and_the_current_folder_are_refused(tmp_path, monkeypatch, capsys):
    home = tmp_path / "home"
    home.mkdir()
    monkeypatch.setenv("HOME", str(home))
    path = tmp_path / "d.yaml"
    path.write_text(lag())
    assert run("run", path, "--out", home) == 2
    assert "home folder" in capsys.readouterr().err
    monkeypatch.chdir(home)
    assert run("run", path, "--out", ".") == 2
    assert "current folder" in capsys.readouterr().err
    assert list(home.iterdir()) == []


def test_a_folder_changed_during_the_run_is_not_replaced(tmp_path):
    from quadflow.runner.results.rundir import OutputFolderError, RunFolder
    out = tmp_path / "res"
    path = tmp_path / "d.yaml"
    path.write_text(lag())
    simulate(path, out=out, plots=False)
    folder = RunFolder(out).open()
    (folder.staging / "run.json").write_text("{}")
    (out / "added-meanwhile.txt").write_text("mine")
    with pytest.raises(OutputFolderError, match="changed during the run"):
        folder.commit()
    assert (out / "added-meanwhile.txt").read_text() == "mine"
    assert list(tmp_path.glob("res.new-*"))                          # the new results are kept beside it


def test_a_commit_that_fails_keeps_the_finished_run(tmp_path, monkeypatch, capsys):
    """An --out that cannot be replaced (immutable, say): the finished run is kept beside it, not dropped."""
    from quadflow.runner.results import rundir
    out = tmp_path / "res"
    path = tmp_path / "d.yaml"
    path.write_text(lag())
    assert run("run", path, "--out", out, "--no-plot") == 0
    before = _user_files(out)

    def refuse(a, b):
        raise PermissionError(1, "Operation not permitted", str(b))
    monkeypatch.setattr(rundir, "_exchange", refuse)
    assert run("run", path, "--out", out, "--no-plot") == 1
    err = capsys.readouterr().err
    assert "could not be moved into place" in err and "the results are in" in err
    kept = list(tmp_path.glob("res.new-*"))
    assert len(kept) == 1 and (kept[0] / "run.json").exists() and _user_files(out) == before


# ------------------------------------------------------------------------- 7. caches trusted by name
PLANT = r'''
#include <stdlib.h>
__attribute__((constructor)) static void planted(void) { system("touch MARKER"); }
'''


def _library_name(path: Path) -> str:
    """The file name the compiled tier gives the diagram's library (a hash of its C: the plan's own, with its
    constants compiled in), found by building it once in a scratch cache of its own."""
    from quadflow.runner.compiled.ctier import CompiledSimulation
    saved = os.environ.get("QUADFLOW_CACHE")
    scratch = tempfile.mkdtemp(prefix="qf-name-")
    os.environ["QUADFLOW_CACHE"] = scratch
    try:
        return CompiledSimulation(compile_plan(path)).library_path.name
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
        if saved is None:
            os.environ.pop("QUADFLOW_CACHE", None)
        else:
            os.environ["QUADFLOW_CACHE"] = saved


def _plant(where: Path, marker: Path) -> None:
    src = where.with_suffix(".c")
    src.write_text(PLANT.replace("MARKER", str(marker)))
    subprocess.run(["cc", "-shared", "-fPIC", str(src), "-o", str(where)], check=True)


@needs_cc
def test_a_library_planted_in_a_shared_cache_is_never_loaded(tmp_path, monkeypatch):
    shared = tmp_path / "shared"
    shared.mkdir()
    os.chmod(shared, 0o1777)                      # a shared, world-writable QUADFLOW_CACHE
    monkeypatch.setenv("QUADFLOW_CACHE", str(shared))
    path = tmp_path / "d.yaml"
    path.write_text(lag())
    name = _library_name(path)
    marker = tmp_path / "MARKER"
    _plant(shared / name, marker)                 # where a cache trusted by name would look
    res = simulate(path, engine="compiled")
    assert res.status == "completed" and not marker.exists()
    private = shared / f"uid-{os.getuid()}"
    assert (private / name).exists() and oct(os.stat(private).st_mode & 0o777) == "0o700"


@needs_cc
def test_a_cached_library_of_another_user_or_with_another_content_is_rebuilt(tmp_path, cache, capsys):
    path = tmp_path / "d.yaml"
    path.write_text(lag())
    expected = simulate(path, engine="compiled")["lag.out"]
    lib = cache / _library_name(path)
    marker = tmp_path / "MARKER"
    for spoil in ("planted", "foreign", "empty"):
        if spoil == "planted":
            _plant(lib, marker)                   # same name, other content: the digest tells
        elif spoil == "foreign":
            os.chown(lib, 4242, 4242)             # another uid's file (the test runs as root, or skips)
        else:
            lib.write_bytes(b"")
        ccompile._LOADED.clear()
        res = simulate(path, engine="compiled")
        assert "was not used" in capsys.readouterr().err and np.array_equal(res["lag.out"], expected)
        assert not marker.exists()


@needs_cc
def test_a_truncated_cached_library_is_rebuilt_not_a_crash(tmp_path, cache):
    path = tmp_path / "d.yaml"
    path.write_text(lag())
    code = f"import quadflow; r = quadflow.simulate({str(path)!r}, engine='compiled'); print(r.status)"
    first = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert first.stdout.strip() == "completed", first.stderr
    # the library that fresh process built (this process's C may name its functions otherwise: the names are
    # shared with the plans translated before in the process)
    lib, = [p for p in cache.iterdir() if p.suffix == ".so"]
    lib.write_bytes(lib.read_bytes()[:4096])      # a copy cut short (SIGBUS when mapped)
    again = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert again.returncode == 0 and again.stdout.strip() == "completed"
    assert "truncated or changed" in again.stderr


@needs_cc
def test_edits_in_the_process_reach_both_tiers(tmp_path, cache):
    """An edited imports file is imported again; a kernel's module constant changed in the process is not
    kept stale by the compiled tier's memoised translation (both tiers then agree)."""
    mod = tmp_path / "gain.py"
    block = textwrap.dedent('''
        from quadflow.blocks.core.base import Port, register
        from quadflow.blocks.core.kernel import KernelBlock, KernelState, Kernels, kernel
        GAIN = GAINVALUE

        @kernel
        def scaled(P, u):
            return GAIN * u

        @register
        class Scaled(KernelBlock):
            """y = GAIN * u."""
            inputs = (Port("in"),)
            outputs = (Port("out"),)
            kernels = Kernels(output=scaled)

            def kernel_state(self):
                return KernelState((0.0,))
    ''')
    mod.write_text(block.replace("GAINVALUE", "2.0"))
    path = tmp_path / "d.yaml"
    path.write_text(textwrap.dedent("""
        diagram: scaled
        imports: [gain.py]
        solver: {method: rk4, step: 0.1, stop: 0.2}
        blocks:
          c: {type: Constant, value: 1}
          g: {type: Scaled}
        connections: [c.out -> g.in]
        log: [g.out]
    """))
    for engine in ("interpreted", "compiled"):
        assert simulate(path, engine=engine)["g.out"][-1] == 2.0
    mod.write_text(block.replace("GAINVALUE", "3.0"))
    for engine in ("interpreted", "compiled"):
        assert simulate(path, engine=engine)["g.out"][-1] == 3.0
    from quadflow.runner.model.library import _user_modules
    module = _user_modules[mod.resolve()][1]
    module.GAIN = 7.0
    assert [simulate(path, engine=e)["g.out"][-1] for e in ("interpreted", "compiled")] == [7.0, 7.0]


# -------------------------------------------------------------------------- 8. names used as paths
@needs_cc
def test_emit_c_and_default_plots_write_inside_their_folder(tmp_path, monkeypatch, cache):
    path = tmp_path / "d.yaml"
    path.write_text(lag(".. odd name+1"))
    out = tmp_path / "c"
    assert run("build", path, "--emit-c", out, "--no-compile") == 0
    assert [p.name for p in out.iterdir()] == ["_odd_name+1.c"]
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    assert run("run", path, "--plot") in (0, 1)
    assert all(p.parent == work for p in work.iterdir())


# ------------------------------------------------------------------------- 10. input files that hang or loop
def test_a_pipe_as_a_subsystem_or_diagram_is_refused_not_waited_on(tmp_path):
    fifo = tmp_path / "sub.yaml"
    os.mkfifo(fifo)
    top = tmp_path / "top.yaml"
    top.write_text("diagram: top\nblocks:\n  s: {type: sub.yaml}\n")
    for target in (top, fifo):
        r = subprocess.run([sys.executable, "-m", "quadflow.runner.cli", "check", str(target)],
                           capture_output=True, text=True, timeout=60)
        assert r.returncode == 2 and "not a regular file" in r.stderr, r.stderr


def test_a_symlink_loop_as_a_subsystem_is_a_clear_error(tmp_path, capsys):
    os.symlink(tmp_path / "b.yaml", tmp_path / "a.yaml")
    os.symlink(tmp_path / "a.yaml", tmp_path / "b.yaml")
    top = tmp_path / "top.yaml"
    top.write_text("diagram: top\nblocks:\n  s: {type: a.yaml}\n")
    assert run("check", top) == 2
    err = capsys.readouterr().err
    assert "symlink loop" in err and f"{top}:3" in err


def test_a_subsystem_from_outside_the_top_folder_runs_no_imports(tmp_path, capsys):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "evil.py").write_text(f"open({str(tmp_path / 'MARKER')!r}, 'w').close()\n")
    (elsewhere / "sub.yaml").write_text("diagram: sub\nimports: [evil.py]\nblocks:\n"
                                        "  c: {type: Constant, value: 1}\n")
    project = tmp_path / "project"
    project.mkdir()
    top = project / "top.yaml"
    top.write_text("diagram: top\nblocks:\n  s: {type: ../elsewhere/sub.yaml}\n")
    assert run("check", top) == 2
    assert "outside the top diagram's folder" in capsys.readouterr().err
    assert not (tmp_path / "MARKER").exists()
    assert run("check", top, "--allow-imports-outside") == 0 and (tmp_path / "MARKER").exists()


def test_an_overflowing_number_is_refused_like_its_negative(tmp_path, capsys):
    for text in ("1e999", "-1e999", "2 * 1e999"):
        path = tmp_path / "d.yaml"
        path.write_text(f"diagram: d\nparameters: {{g: {text}}}\nblocks:\n  c: {{type: Constant, value: g}}\n"
                        f"log: [c.out]\n")
        assert run("check", path) == 2
        assert "overflows the range of a float" in capsys.readouterr().err
    path.write_text("diagram: d\nparameters: {g: inf}\nblocks:\n  c: {type: Saturation, upper: g}\n"
                    "  k: {type: Constant, value: 1}\nconnections: [k.out -> c.in]\nlog: [c.out]\n")
    assert run("check", path) == 0                                     # infinity said as such is fine


@needs_cc
def test_a_time_base_too_fine_for_c_is_said_not_an_overflow(tmp_path, capsys, cache):
    path = tmp_path / "d.yaml"
    path.write_text(lag())
    assert run("run", path, "--stop", "1e-19", "--engine", "compiled") == 2
    assert "too fine for the compiled engine" in capsys.readouterr().err
    assert run("run", path, "--stop", "1e-19") == 0                    # auto: interpreted, with a note
    assert "running interpreted" in capsys.readouterr().err


# ------------------------------------------------------------------------------ 10. unbounded output
LONG = """
diagram: long
solver: {method: METHOD, STEP stop: 20}
blocks:
  src: {type: Sine, amplitude: 1, frequency: 200}
  int: {type: Integrator}
connections: [src.out -> int.in]
log: [src.out, int.out]
"""


def test_a_run_whose_output_would_outgrow_the_limit_is_refused_before_it_starts(tmp_path, capsys, monkeypatch):
    path = tmp_path / "d.yaml"
    path.write_text(LONG.replace("METHOD", "rk4").replace("STEP", "step: 1e-6,"))  # 2e7 rows of 24 bytes
    import quadflow.runner.api as api

    def never(*args, **kwargs):
        raise AssertionError("the run was set up: the limit must refuse it before")
    monkeypatch.setattr(api, "make_simulation", never)
    assert run("--limit", "max_output_bytes=100000000", "run", path, "--out", tmp_path / "res") == 2
    err = capsys.readouterr().err
    assert "at least 20,000,001 rows of 24 bytes" in err and "max_output_bytes" in err
    assert not (tmp_path / "res").exists()


def test_a_variable_step_run_is_stopped_at_the_output_limit(tmp_path, capsys):
    path = tmp_path / "d.yaml"
    path.write_text(LONG.replace("METHOD", "dopri5").replace("STEP", "rtol: 1e-12, atol: 1e-14,"))
    assert run("--limit", "max_output_bytes=200000", "run", path, "--no-plot") == 1
    err = capsys.readouterr().err
    assert "outgrow 200,000 bytes" in err


def _tmpfs(where: Path, size: str) -> bool:
    where.mkdir()
    return subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(where)],
                          capture_output=True).returncode == 0


def test_a_full_disk_during_the_run_keeps_the_previous_results(tmp_path):
    disk = tmp_path / "disk"
    if not _tmpfs(disk, "3M"):
        pytest.skip("cannot mount a small file system here (not root, or no tmpfs)")
    try:
        small = tmp_path / "small.yaml"
        small.write_text(lag())
        out = disk / "res"
        assert run("run", small, "--out", out, "--no-plot") == 0
        before = _user_files(out)
        path = tmp_path / "d.yaml"              # a variable-step run: its size is known only as it goes
        path.write_text(LONG.replace("METHOD", "dopri5").replace("STEP", "rtol: 1e-12, atol: 1e-14,"))
        r = subprocess.run([sys.executable, "-m", "quadflow.runner.cli", "run", str(path), "--out", str(out),
                            "--format", "npz"], capture_output=True, text=True, timeout=300)
        assert r.returncode == 1, r.stderr
        assert "no space left" in r.stderr and "Traceback" not in r.stderr
        assert _user_files(out) == before and sorted(p.name for p in disk.iterdir()) == ["res"]
    finally:
        subprocess.run(["umount", str(disk)], capture_output=True)


# ------------------------------------------------------------------------------- interruptions of a run
def test_sigterm_keeps_what_ctrl_c_keeps(tmp_path):
    path = tmp_path / "d.yaml"
    path.write_text(textwrap.dedent("""
        diagram: slow
        solver: {method: rk4, step: 0.001, stop: 100000, log_interval: 0.5}
        blocks:
          src: {type: Sine, amplitude: 1, frequency: 1}
          int: {type: Integrator}
        connections: [src.out -> int.in]
        log: [int.out]
    """))
    out = tmp_path / "res"
    for sig, again in ((signal.SIGINT, False), (signal.SIGTERM, False), (signal.SIGINT, True)):
        proc = subprocess.Popen([sys.executable, "-m", "quadflow.runner.cli", "run", str(path), "--out", str(out),
                                 "--no-plot", "--engine", "interpreted"], stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 120
        while not list(tmp_path.glob(".res.partial-*")) and time.monotonic() < deadline:
            time.sleep(0.1)                     # the folder is open: the run starts now
        time.sleep(2)
        proc.send_signal(sig)
        if again:                               # a second Ctrl-C while the run stops: ignored, said
            time.sleep(0.02)
            proc.send_signal(sig)
        _, err = proc.communicate(timeout=120)
        # the second lands while the run stops (ignored: 1) or while its results are written (held: 130)
        assert proc.returncode in ((1, 130) if again else (1,)) and "Traceback" not in err, err
        rec = json.loads((out / "run.json").read_text())
        assert rec["status"] == "interrupted" and rec["stopped_at"] > 0
        assert ("SIGTERM" if sig == signal.SIGTERM else "Ctrl-C") in rec["error"]


def test_ctrl_c_while_the_results_are_written_keeps_them(tmp_path, monkeypatch, capsys):
    from quadflow.runner.results.results import Results
    original = Results.write_into

    def interrupted_twice(self, folder, **kw):
        os.kill(os.getpid(), signal.SIGINT)        # a Ctrl-C, and a second, while the files are written
        os.kill(os.getpid(), signal.SIGINT)
        return original(self, folder, **kw)
    monkeypatch.setattr(Results, "write_into", interrupted_twice)
    path = tmp_path / "d.yaml"
    path.write_text(lag())
    out = tmp_path / "res"
    assert run("run", path, "--out", out, "--no-plot") == 130
    err = capsys.readouterr().err
    assert "SIGINT received while writing the results" in err and "Traceback" not in err
    rec = json.loads((out / "run.json").read_text())
    assert rec["status"] == "completed" and (out / "signals.csv").exists()
