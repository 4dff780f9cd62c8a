"""Ensembles against one call per run, measured in one run of this script.

1. Per-run overhead: a tiny diagram (a lag, RK4, a few steps, no noise) as an ensemble of N runs at two stop
   times; the difference of the two is N x the extra arithmetic, so the overhead of a run is
   ``T(short)/N - (T(long) - T(short))/N`` (the cost of a run beyond its steps, in us).
2. The flagship (diagrams/hybrid_flight.yaml, seeded wind, wall turbulence and sensor noise): ``--runs``
   flights (default 10,000) as one ensemble with seeds 0..N-1 (``--threads``, default 2), against
   ``quadflow.simulate`` once per flight (``--solo`` flights of it, default 10, extrapolated). Prints runs per
   second, the ratio and what 10,000 flights take at that rate.

    nice -n 5 python bench/bench_ensemble.py --runs 200       # a shared machine: fewer runs, extrapolated
"""
from __future__ import annotations

import argparse
import os
import time

TINY = """\
diagram: tiny
parameters: {tau: 0.5}
solver: {method: rk4, step: 0.01, stop: STOP}
blocks:
  src: {type: Step, time: 0, final: 1}
  lag: {type: TransferFunction, num: [1], den: [tau, 1]}
connections: [src.out -> lag.in]
log: [lag.out]
"""


def tiny_overhead(n: int, vary: bool, cpu: bool = False) -> tuple[float, float, float]:
    """(per-run overhead, per-step cost, cost of a short run) in us; ``vary``: tau differs per run (the lag
    rebuilt by the loader each run), else the same run repeated; ``cpu``: of the CPU time the runs took (the
    ensemble's ``cpu_s``), else of their wall time."""
    from quadflow.runner.run.ensemble import ensemble
    times = {}
    for stop, steps in (("0.02", 2), ("0.2", 20)):
        text = TINY.replace("STOP", stop)
        ensemble(text)                                  # warm: the library built and cached
        best = float("inf")
        for _ in range(3):
            e = ensemble(text, {"tau": [0.5, 0.25] * (n // 2)}) if vary else ensemble(text, runs=n)
            assert (e.table["status"] == "completed").all()
            best = min(best, e.cpu_s if cpu else e.wall_s - e.setup_s)
        times[steps] = best
    per_step = (times[20] - times[2]) / (18 * n)
    overhead = times[2] / n - 2 * per_step
    return overhead * 1e6, per_step * 1e6, times[2] / n * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=10_000, help="flagship flights in the ensemble (default 10,000)")
    ap.add_argument("--solo", type=int, default=10, help="flagship flights made one call each (default 10)")
    ap.add_argument("--threads", type=int, default=2, help="threads of the flagship ensemble (default 2)")
    ap.add_argument("--tiny", type=int, default=20_000, help="tiny runs for the overhead (default 20,000)")
    args = ap.parse_args()
    os.environ.setdefault("MPLBACKEND", "Agg")
    import quadflow
    from quadflow.runner.run.ensemble import ensemble
    flagship = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "diagrams", "hybrid_flight.yaml")
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")

    over, step_us, run_us = tiny_overhead(args.tiny, False)
    print(f"tiny lag, the same run repeated: {args.tiny} runs, {run_us:.2f} us a 2-step run, {step_us:.3f} us a "
          f"step -> per-run overhead {over:.2f} us")
    over, step_us, run_us = tiny_overhead(args.tiny, False, cpu=True)
    print(f"  the same in CPU time: {run_us:.2f} us a 2-step run -> per-run overhead {over:.2f} us")
    n_vary = max(2, args.tiny // 20)
    over, step_us, run_us = tiny_overhead(n_vary, True)
    print(f"tiny lag, tau varied (the lag rebuilt each run): {n_vary} runs -> per-run overhead {over:.1f} us")

    quadflow.simulate(flagship, {"seed": "0"}, engine="compiled")        # warm both paths' caches
    t0 = time.perf_counter()
    for s in range(args.solo):
        quadflow.simulate(flagship, {"seed": str(s)}, engine="compiled")
    solo_s = (time.perf_counter() - t0) / args.solo
    e = ensemble(flagship, seeds=args.runs, threads=args.threads)
    ok = int((e.table["status"] == "completed").sum())
    per = (e.wall_s - e.setup_s) / args.runs
    print(f"flagship, one call per run: {solo_s * 1e3:.1f} ms a flight ({1 / solo_s:.2f} runs/s; {args.solo} flights)")
    print(f"flagship ensemble ({args.threads} thread(s)): {args.runs} flights ({ok} completed) in {e.wall_s:.1f} s (set-up {e.setup_s:.2f} s): "
          f"{per * 1e3:.1f} ms a flight, {1 / per:.2f} runs/s; ratio {solo_s / per:.2f}x")
    print(f"10,000 flights at this rate: {10_000 * per / 60:.1f} min ({args.threads} thread(s), one process); "
          f"target 3 min on 2 cores")
    cpu = e.cpu_s / args.runs
    print(f"CPU time: {cpu * 1e3:.1f} ms a flight (every thread's; target <= 36 ms a flight a core): 10,000 "
          f"flights on 2 cores at this CPU cost {10_000 * cpu / 2 / 60:.1f} min")
    print(f"rebuilt per run: {', '.join(e.rebuilt)}")


if __name__ == "__main__":
    main()
