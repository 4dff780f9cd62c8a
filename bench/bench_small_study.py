"""Benchmark: small studies against a plain loop, and the study runner's overhead per run on Dask.

1. A 3x3 sweep of a 5 s diagram (diagrams/missions/corridor.yaml stopped at 5 s, level x seed), timed side by
   side in one run: a plain loop of ``quadflow.simulate`` calls (each run's metrics read) against
   ``quadflow.sweep`` (the study runner: the executor chosen by the study's size, the table, the summaries),
   both in the engine's ``auto`` tier and again ``--engine interpreted`` (runs of about a second, as a diagram
   without a C compiler runs). Prints each wall time and the ratio sweep / loop (target: within 1.3x).
2. A 200-run study of a diagram whose run takes about 30 ms (diagrams/hybrid_flight.yaml stopped at 6.5 s, a
   drawn seed each) on a local Dask cluster (``executor="dask"``), and the same study with the executor left
   to the study (``auto``): prints the executor, the cluster's start-up, and the overhead per run: the
   workers' time in the run phase (its wall time times the worker threads) less the runs' own time
   (``quadflow.simulate`` and the metrics inside the worker), per run (target <= 2 ms on Dask).

Imports and the compiled tier's one-time C build are paid before the timing (a warm-up run of each
diagram), so that both sides time the runs and the runner, not the first import. Each case is repeated
``--repeat`` times, the loop and the sweep alternating; the median is printed. The machine may be shared: the
load is printed before and after.

Run: ``python bench/bench_small_study.py [--repeat 3] [--runs 200] [--skip-interpreted]``."""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CORRIDOR = ROOT / "diagrams" / "missions" / "corridor.yaml"
FLIGHT = ROOT / "diagrams" / "hybrid_flight.yaml"
LEVELS, SEEDS = [0, 1, 2], [1, 2, 3]


def plain_loop(engine: str) -> list[dict]:
    import quadflow
    rows = []
    for level in LEVELS:
        for seed in SEEDS:
            res = quadflow.simulate(CORRIDOR, {"level": str(level), "seed": str(seed)}, stop=5, engine=engine)
            rows.append(dict(res.metrics, level=level, seed=seed))
    return rows


def study_sweep(engine: str):
    import quadflow
    return quadflow.sweep(CORRIDOR, level=LEVELS, seed=SEEDS, stop=5, engine=engine)


def small_sweep(engine: str, repeat: int) -> float:
    plain_loop(engine)[:1]                  # warm-up: imports, parse and C caches
    study_sweep(engine)
    loops, sweeps = [], []
    for _ in range(repeat):
        t = time.perf_counter()
        rows = plain_loop(engine)
        loops.append(time.perf_counter() - t)
        t = time.perf_counter()
        table = study_sweep(engine)
        sweeps.append(time.perf_counter() - t)
    _same(rows, table)
    loop, sweep = statistics.median(loops), statistics.median(sweeps)
    phase = table.attrs["session"]["phases"]
    print(f"3x3 sweep of a 5 s diagram, engine {engine} ({table['tier'].iloc[0]} tier, "
          f"{1000 * table['wall_s'].mean():.0f} ms a run):")
    print(f"  plain loop of quadflow.simulate  {loop:8.3f} s")
    print(f"  quadflow.sweep (study runner)    {sweep:8.3f} s   executor: "
          f"{', '.join(p['kind'] for p in phase)}")
    ratio = sweep / loop
    print(f"  ratio sweep / loop               {ratio:8.3f}    (target <= 1.3: {'met' if ratio <= 1.3 else 'MISSED'})")
    return ratio


def _same(rows: list[dict], table) -> None:
    """The sweep's metrics are the loop's, run by run."""
    import math
    by = {(int(r["level"]), int(r["seed"])): r for _, r in table.iterrows()}
    for row in rows:
        other = by[(row["level"], row["seed"])]
        for k, v in row.items():
            if k in ("level", "seed") or not isinstance(v, float):
                continue
            if not (v == other[k] or (math.isnan(v) and math.isnan(other[k]))):
                raise SystemExit(f"the sweep's {k} differs from the loop's at level {row['level']}, seed "
                                 f"{row['seed']}: {other[k]} != {v}")


def flights(runs: int) -> dict:
    return {"study": "bench-small-study", "diagram": str(FLIGHT), "stop": 6.5, "factors": {"seed": {"seed": True}},
            "samples": runs, "seed": 2024,
            "metrics": [{"name": "z_end_m", "kind": "final", "signal": "plant.position[2]"}]}


def many_short_runs(runs: int) -> float | None:
    import quadflow
    quadflow.simulate(FLIGHT, stop=6.5)          # warm-up: the C build
    worst = None
    for executor in ("dask", "auto"):
        with tempfile.TemporaryDirectory(prefix="qf-bench-") as tmp:
            t = time.perf_counter()
            table = quadflow.study(flights(runs), Path(tmp) / "s", executor=executor, plots=False)
            wall = time.perf_counter() - t
        session = table.attrs["session"]
        print(f"{runs}-run study of a {1000 * table['wall_s'].median():.0f} ms diagram, executor {executor}: "
              f"{wall:.2f} s in all ({(table['status'] == 'completed').sum()} completed)")
        print(f"  {session['executor']['kind']}: {session['executor']['reason']}")
        for p in session["phases"]:
            if not p["runs"]:
                continue
            start = f", start-up {session['startup_s']:.2f} s" if p["kind"] != "serial" else ""
            print(f"  {p['runs']:4d} runs {p['kind']:<6} ({p['slots']} slot(s){start}): phase {p['wall_s']:.3f} s, "
                  f"runs' own {p['runs_own_s']:.3f} s, overhead {p['overhead_per_run_ms']:.3f} ms a run")
            if p["kind"] != "serial":
                worst = p["overhead_per_run_ms"] if worst is None else max(worst, p["overhead_per_run_ms"])
    if worst is not None:
        print(f"  overhead per run on Dask: {worst:.3f} ms (target <= 2 ms: {'met' if worst <= 2 else 'MISSED'})")
    return worst


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--runs", type=int, default=200)
    p.add_argument("--skip-interpreted", action="store_true")
    args = p.parse_args(argv)
    print(f"load before: {os.getloadavg()[0]:.2f} ({os.cpu_count()} cores)")
    small_sweep("auto", args.repeat)
    if not args.skip_interpreted:
        small_sweep("interpreted", args.repeat)
    many_short_runs(args.runs)
    print(f"load after: {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
