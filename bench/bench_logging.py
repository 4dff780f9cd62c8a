"""Logging at scale and the cost of the run's checks, this checkout side by side with a baseline (default: main).

Three measurements, each in fresh processes so that peak memory is per run:

1. Peak RSS and wall time of a run that logs 100 signals, at 10^4, 10^5 and 10^6 steps: this checkout streams
   them to an HDF5 store in chunks (what ``quadflow run --out`` does); the baseline keeps them in memory.
2. Writing 10^5 rows of 100 signals as CSV (and the npz + CSV pair the baseline's ``Results.save`` writes).
3. The flagship (diagrams/hybrid_flight.yaml), whose every signal and state this checkout checks for NaN and
   infinity at every step: best simulation time of each, runs interleaved, and the ratio (target: within 5 %).

    python bench/bench_logging.py [--baseline REF] [--steps 1e4,1e5,1e6] [--repeat 3]

The baseline is checked out with ``git worktree add --detach`` into a temporary folder (removed afterwards) and
imported as ``quadflow`` through a symlink put first on PYTHONPATH. The machine is shared: every time is the
best of ``--repeat`` runs.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHILD_RUN = r"""
import json, sys, time
from quadflow.runner.api import compile
from quadflow.runner.interpreted.engine import Simulation
path, store, repeat = sys.argv[1], sys.argv[2], int(sys.argv[3])
sim = Simulation(compile(path))
best = float("inf")
for _ in range(repeat):
    t0 = time.perf_counter()
    res = sim.run(store=store) if store != "-" else sim.run()
    best = min(best, time.perf_counter() - t0)
    assert res.status == "completed", res.error
    rows = res.rows
    if store != "-":
        res.store.close()
print(json.dumps({"wall": best, "rows": rows}))
"""

CHILD_CSV = r"""
import json, sys, time, tempfile
from pathlib import Path
from quadflow.runner.api import compile
from quadflow.runner.interpreted.engine import Simulation
path, ours, repeat = sys.argv[1], sys.argv[2] == "ours", int(sys.argv[3])
out = Path(tempfile.mkdtemp())
sim = Simulation(compile(path))
res = sim.run(store=str(out / "store.h5")) if ours else sim.run()
times = {}
if ours:
    from quadflow.runner.results.exports import write_csv, write_npz
    for name, fn in (("csv", lambda: write_csv(res, out / "s.csv")),
                     ("npz_csv", lambda: (write_npz(res, out / "s.npz"), write_csv(res, out / "s.csv")))):
        best = float("inf")
        for _ in range(repeat):
            t0 = time.perf_counter(); fn(); best = min(best, time.perf_counter() - t0)
        times[name] = best
else:
    best = float("inf")
    for k in range(repeat):
        t0 = time.perf_counter(); res.save(out / f"r{k}", plots=False); best = min(best, time.perf_counter() - t0)
    times["npz_csv"] = best
print(json.dumps({**times, "rows": res.rows, "columns": len(res.labels)}))
"""


def diagram_100_signals(folder: Path, steps: int) -> Path:
    """A sine through a 100-wide gain, split into 100 logged scalar signals; ``steps`` fixed steps of 1 ms."""
    path = folder / f"log100_{steps}.yaml"
    lines = ["diagram: log100", f"solver: {{method: rk4, step: 0.001, stop: {steps} / 1000}}", "blocks:",
             "  src: {type: Sine, frequency: 3}", "  g: {type: Gain, gain: 'linspace(1, 2, 100)'}",
             "  d: {type: Demux, outputs: 100}", "connections: [src.out -> g.in, g.out -> d.in]",
             "log: [" + ", ".join(f"d.out{k}" for k in range(1, 101)) + "]"]
    path.write_text("\n".join(lines) + "\n")
    return path


def child(code: str, args: list[str], shim: Path | None) -> tuple[dict, float]:
    """Run ``code`` in a fresh interpreter (the baseline's quadflow when ``shim`` is given); (its JSON output,
    its peak RSS in MB, which it reports itself from getrusage)."""
    env = dict(os.environ)
    if shim is not None:
        env["PYTHONPATH"] = str(shim) + os.pathsep + env.get("PYTHONPATH", "")
    code += "\nimport resource; print(json.dumps({'rss_kb': resource.getrusage(resource.RUSAGE_SELF).ru_maxrss}))\n"
    proc = subprocess.run([sys.executable, "-c", code] + args, capture_output=True, env=env, text=True)
    if proc.returncode:
        raise SystemExit(f"child failed:\n{proc.stderr}")
    lines = proc.stdout.strip().splitlines()
    return json.loads(lines[-2]), json.loads(lines[-1])["rss_kb"] / 1024


def baseline_checkout(ref: str, folder: Path) -> Path:
    """A detached worktree of ``ref`` and a shim folder that makes it importable as ``quadflow``."""
    tree = folder / "baseline"
    subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(tree), ref], check=True,
                   capture_output=True)
    shim = folder / "shim"
    shim.mkdir()
    (shim / "quadflow").symlink_to(tree)
    return shim


def memory_table(folder: Path, shim: Path, steps: list[int], repeat: int) -> None:
    print(f"\n1. 100 logged signals: peak RSS (MB) and wall time of the run (s), best of {repeat} "
          f"(one run at 10^6 steps)")
    print(f"{'steps':>9} | {'baseline RSS':>12} {'ours RSS':>9} | {'baseline s':>10} {'ours s':>7}")
    for n in steps:
        path = diagram_100_signals(folder, n)
        reps = 1 if n >= 10 ** 6 else repeat
        base, base_rss = child(CHILD_RUN, [str(path), "-", str(reps)], shim)
        ours, ours_rss = child(CHILD_RUN, [str(path), str(folder / "store.h5"), str(reps)], None)
        print(f"{n:>9.0e} | {base_rss:>12.0f} {ours_rss:>9.0f} | {base['wall']:>10.2f} {ours['wall']:>7.2f}")


def csv_export(folder: Path, shim: Path, repeat: int) -> None:
    print("\n2. writing 10^5 rows x 100 signals (s)")
    path = diagram_100_signals(folder, 10 ** 5)
    base, _ = child(CHILD_CSV, [str(path), "baseline", str(repeat)], shim)
    ours, _ = child(CHILD_CSV, [str(path), "ours", str(repeat)], None)
    print(f"  CSV alone (ours, from the HDF5 store): {ours['csv']:.2f} s   (target under 3 s)")
    print(f"  npz + CSV: baseline {base['npz_csv']:.2f} s (Results.save), ours {ours['npz_csv']:.2f} s: "
          f"{base['npz_csv'] / ours['npz_csv']:.1f}x faster")


def flagship(folder: Path, shim: Path, repeat: int) -> None:
    print(f"\n3. flagship diagrams/hybrid_flight.yaml: best simulation time (s) of {repeat} x 2 runs each, "
          f"processes interleaved")
    best = {"baseline": float("inf"), "ours": float("inf")}
    for _ in range(repeat):
        for name, sh, tree in (("baseline", shim, folder / "baseline"), ("ours", None, ROOT)):
            res, _ = child(CHILD_RUN, [str(tree / "diagrams" / "hybrid_flight.yaml"), "-", "2"], sh)
            best[name] = min(best[name], res["wall"])
    ratio = best["ours"] / best["baseline"]
    print(f"  baseline {best['baseline']:.3f} s, ours {best['ours']:.3f} s: ours/baseline {ratio:.3f} "
          f"({(ratio - 1) * 100:+.1f} %; target within +5 %)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--baseline", default="main", help="git ref to compare with (default: main)")
    ap.add_argument("--steps", default="1e4,1e5,1e6", help="run lengths for the memory table")
    ap.add_argument("--repeat", type=int, default=3, help="runs per measurement; the best is reported")
    ap.add_argument("--parts", default="1,2,3", help="which measurements (1 memory, 2 CSV, 3 flagship)")
    args = ap.parse_args()
    steps = [int(float(s)) for s in args.steps.split(",")]
    parts = set(args.parts.split(","))
    with tempfile.TemporaryDirectory(prefix="bench-logging-") as d:
        folder = Path(d)
        shim = baseline_checkout(args.baseline, folder)
        try:
            print(f"baseline: {args.baseline}; this checkout: {ROOT}")
            if "1" in parts:
                memory_table(folder, shim, steps, args.repeat)
            if "2" in parts:
                csv_export(folder, shim, args.repeat)
            if "3" in parts:
                flagship(folder, shim, args.repeat)
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(folder / "baseline")],
                           capture_output=True)


if __name__ == "__main__":
    main()
