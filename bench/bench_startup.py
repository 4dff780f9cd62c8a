"""Benchmark: the command line's start-up, side by side in one run: a fresh ``quadflow run`` of the flagship
(diagrams/hybrid_flight.yaml, with --out: signals, metrics and the four plots, SVG by quadflow's own writer) from a cold cache (an empty
QUADFLOW_CACHE: the kernels translated and the C compiled), from a warm one, and from one that holds the
compiled library but not the kernels' C translations (each process translates them again, as before they were
kept on disk), a warm one with ``--no-plot`` (the figures' cost, by
difference), and ``quadflow check`` of the flagship, each as a subprocess, several times; prints the medians
(and min/max) of the wall time against the targets (a warm run under 0.5 s, 0.3 s the aim; a check under
0.3 s), and the median CPU time of each (less sensitive to other work on the machine than the wall time).

Python's byte-code cache is part of a normal install's warm state: the subprocesses run with it on, written
into a scratch folder (PYTHONPYCACHEPREFIX), whatever PYTHONDONTWRITEBYTECODE says here; ``--env-as-is`` runs
them with the environment unchanged instead. The machine's load is printed: timings taken while other work runs
are noisy, compare medians of one run.

Run: ``python bench/bench_startup.py`` (``--repeat N`` for the warm runs and checks, default 5;
``--cold N``, default 2).
"""
from __future__ import annotations

import argparse
import os
import re
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FLAGSHIP = ROOT / "diagrams" / "hybrid_flight.yaml"
TARGETS = {"run, warm cache": (0.5, 0.3), "check": (0.3, 0.3)}


def command() -> list[str]:
    """The console script installed beside this interpreter (what a venv's ``quadflow`` is), else the first on
    PATH. A version manager's shim on PATH (pyenv's is a bash script that execs ``pyenv exec``) costs ~0.1 s
    of every command and is not quadflow's; the script beside the interpreter is what it finally runs."""
    beside = Path(sys.executable).parent / "quadflow"
    if beside.is_file() and os.access(beside, os.X_OK):
        return [str(beside)]
    exe = shutil.which("quadflow")
    return [exe] if exe else [sys.executable, "-m", "quadflow.runner.cli"]


CPU: dict[int, float] = {}          # id of a wall-time list -> the CPU seconds of the same runs, in order


def _cpu() -> float:
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def timed(argv: list[str], env: dict, into: list | None = None) -> tuple[float, str]:
    """(wall seconds, stdout) of one subprocess; with ``into``, its wall time is appended there and its CPU
    time (user + system, of the command and the compiler it starts) to CPU[id(into)]."""
    c0, t0 = _cpu(), time.perf_counter()
    r = subprocess.run(argv, env=env, cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        raise SystemExit(f"{' '.join(argv)} failed ({r.returncode}):\n{r.stdout}\n{r.stderr}")
    if into is not None:
        into.append(wall)
        CPU.setdefault(id(into), []).append(_cpu() - c0)
    return wall, r.stdout


def load() -> str:
    try:
        return "load average " + ", ".join(f"{v:.2f}" for v in os.getloadavg())
    except OSError:
        return "load average unknown"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--cold", type=int, default=2)
    ap.add_argument("--env-as-is", action="store_true")
    a = ap.parse_args()
    qf = command()
    with tempfile.TemporaryDirectory(prefix="qf-bench-start-") as tmp:
        tmp = Path(tmp)
        env = dict(os.environ)
        if not a.env_as_is:
            env.pop("PYTHONDONTWRITEBYTECODE", None)
            env["PYTHONPYCACHEPREFIX"] = str(tmp / "pycache")
        warm_cache = tmp / "cache-warm"
        run = qf + ["run", str(FLAGSHIP), "--no-progress", "--out"]
        check = qf + ["check", str(FLAGSHIP)]
        print(f"{' '.join(qf)} on {FLAGSHIP.relative_to(ROOT)}; {load()} at the start")
        timed(run + [str(tmp / "prime")], dict(env, QUADFLOW_CACHE=str(warm_cache)))    # byte-code, cache
        no_tr = tmp / "cache-libraries-only"          # the libraries cached, the translations not
        shutil.copytree(warm_cache, no_tr, symlinks=True)
        rows: dict[str, list[float]] = {"run, cold cache": [], "run, warm cache": [],
                                        "run, warm cache, --no-plot": [], "run, no cached C translations": [],
                                        "check": []}
        sim = []
        for k in range(max(a.repeat, a.cold)):             # interleaved, so that a busy spell hits them all
            if k < a.cold:
                cold = tmp / f"cache-cold-{k}"
                timed(run + [str(tmp / f"cold-{k}")], dict(env, QUADFLOW_CACHE=str(cold)), rows["run, cold cache"])
                shutil.rmtree(cold, ignore_errors=True)
            if k < a.repeat:
                _, out = timed(run + [str(tmp / f"warm-{k}")], dict(env, QUADFLOW_CACHE=str(warm_cache)),
                               rows["run, warm cache"])
                timed(run + [str(tmp / f"no-plot-{k}"), "--no-plot"], dict(env, QUADFLOW_CACHE=str(warm_cache)),
                      rows["run, warm cache, --no-plot"])          # what the four figures cost, by difference
                for entry in no_tr.glob("qf_tr_*.json"):   # as before the translations were kept on disk
                    entry.unlink()
                timed(run + [str(tmp / f"no-tr-{k}")], dict(env, QUADFLOW_CACHE=str(no_tr)),
                      rows["run, no cached C translations"])
                m = re.search(r"simulated in ([0-9.]+) s", out)
                if m:
                    sim.append(float(m.group(1)))
                timed(check, dict(env, QUADFLOW_CACHE=str(warm_cache)), rows["check"])
        print(f"{'wall time':30s} {'median':>8s} {'min':>7s} {'max':>7s} {'CPU':>7s}   target")
        for name, times in rows.items():
            if not times:
                continue
            med = statistics.median(times)
            target = TARGETS.get(name)
            verdict = "" if target is None else (
                f"< {target[0]} s ({'met' if med < target[0] else f'{med / target[0]:.1f}x over'}; "
                f"aim {target[1]} s)")
            cpu = statistics.median(CPU[id(times)])
            print(f"{name:30s} {med:7.3f}s {min(times):6.3f}s {max(times):6.3f}s {cpu:6.3f}s   {verdict}  "
                  f"[{len(times)} runs]")
        if sim:
            print(f"the flight itself (the run's own timing, in-process): median {statistics.median(sim):.3f} s")
        print(f"{load()} at the end; byte-code cache "
              f"{'as the environment says' if a.env_as_is else 'on (a scratch PYTHONPYCACHEPREFIX)'}")


if __name__ == "__main__":
    main()
