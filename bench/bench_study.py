"""Benchmark: 200 short flights (diagrams/hybrid_flight.yaml stopped at 6.5 s: the diagram's own metric windows
start at 6 s, and a run must reach them to compile; one drawn seed each), made side by side in one run:

1. serial, one ``quadflow.simulate`` after the other in this process (what a script would do);
2. serial through the study runner in this process (``workers=1``: the worker's caches, no parallelism);
3. the old process pool: ``runner/studies/sweep.py`` as it was before the study runner (a ProcessPoolExecutor of two
   processes, every run loading and compiling the diagram afresh), reproduced below as it stood;
4. the study runner on Dask, a LocalCluster of 2 worker processes.

Prints runs per minute, the speed-ups against (1) and (2), and the scheduling overhead per run: the Dask run
phase's wall time times the workers, less the time the runs themselves took inside the workers, per run (what
scheduling, batching, transfer and the Parquet stream cost, idle time included), and the CPU time the client
and scheduler's process spent per run. Every method must give the same metrics, run by
run. The machine is shared: run it when `uptime` shows a low load; the load is printed before and after.

Run: ``python bench/bench_study.py [--runs 200] [--stop 6.5] [--repeat 1] [--engine auto]``. With the
compiled tier (``auto``, where there is a C compiler) a 6.5 s flight takes about 30 ms, so the cluster's start
(about 1.6 s) weighs on 200 runs; ``--engine interpreted`` measures the runner with runs of about 0.3 s."""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

HERE = Path(__file__).resolve().parent
FLIGHT = str(HERE.parent / "diagrams" / "hybrid_flight.yaml")
METRICS = [{"name": "z_end_m", "kind": "final", "signal": "plant.position[2]"},
           {"name": "alt_rms_m", "kind": "rms_error", "signal": "plant.position[2]", "reference": "mission.pos[2]"},
           {"name": "pitch_rms_rad", "kind": "rms", "signal": "ctrl.theta_c"}, "mode_switches"]


def flights(runs: int, stop: float, engine: str = "auto") -> dict:
    return {"study": "bench-flights", "diagram": FLIGHT, "stop": stop, "factors": {"seed": {"seed": True}},
            "samples": runs, "seed": 2024, "metrics": METRICS, "options": {"engine": engine}}


def metric_specs(plan) -> list[dict]:
    """METRICS with the diagram's metrics named by name looked up in its metrics: section."""
    declared = {m["name"]: m for m in plan.diagram.extra["metrics"]}
    return [m if isinstance(m, dict) else declared[m] for m in METRICS]


def old_run_point(path: str, overrides: dict, stop: float) -> dict:
    """runner/studies/sweep.py's run_point before the study runner: load, compile and run, then the metrics."""
    from quadflow.runner.api import compile
    from quadflow.runner.interpreted.engine import Simulation
    from quadflow.runner.results.metrics import compute_metrics
    row = dict(overrides)
    plan = compile(path, overrides, stop)
    res = Simulation(plan).run()
    row["status"] = res.status
    row.update(compute_metrics(metric_specs(plan), res, plan.diagram.file))
    return row


def old_pool(points: list[dict], stop: float, jobs: int) -> list[dict]:
    """runner/studies/sweep.py's sweep() before the study runner: one task per point, results in order."""
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        futures = [pool.submit(old_run_point, FLIGHT, p, stop) for p in points]
        return [f.result() for f in futures]


def serial_simulate(points: list[dict], stop: float, engine: str) -> list[dict]:
    import quadflow
    from quadflow.runner.results.metrics import compute_metrics
    rows = []
    for p in points:
        res = quadflow.simulate(FLIGHT, p, stop=stop, engine=engine)
        rows.append(compute_metrics(metric_specs(res.plan), res, FLIGHT))
    return rows


def load() -> str:
    return ", ".join(f"{x:.2f}" for x in os.getloadavg())


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=200)
    ap.add_argument("--stop", type=float, default=6.5)
    ap.add_argument("--repeat", type=int, default=1, help="best of N, the methods interleaved")
    ap.add_argument("--engine", choices=("auto", "compiled", "interpreted"), default="auto",
                    help="the tier of every run but the old pool's (which is the interpreted engine, as it was)")
    args = ap.parse_args()
    import quadflow
    from quadflow.runner.studies.study import _spec, prepare
    study = flights(args.runs, args.stop, args.engine)
    points = [r.overrides for r in prepare(_spec(study)).runs]
    names = ["z_end_m", "alt_rms_m", "pitch_rms_rad", "mode_switches"]
    print(f"{args.runs} flights of {Path(FLIGHT).name}, stop {args.stop:g} s, engine {args.engine}; "
          f"{os.cpu_count()} cores; "
          f"load average before: {load()}")
    results: dict[str, tuple[float, object]] = {}

    def timed(name: str, fn):
        """Best of --repeat calls, methods interleaved by the caller's loop."""
        t = time.perf_counter()
        out = fn()
        wall = time.perf_counter() - t
        if name not in results or wall < results[name][0]:
            results[name] = (wall, out)

    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.repeat):
            timed("serial, quadflow.simulate", lambda: serial_simulate(points, args.stop, args.engine))
            timed("serial, study runner (workers=1)",
                  lambda: quadflow.study(study, Path(tmp) / f"serial{k}", workers=1))
            timed("old process pool, 2 processes", lambda: old_pool(points, args.stop, 2))
            timed("Dask LocalCluster, 2 workers", lambda: quadflow.study(study, Path(tmp) / f"dask{k}", workers=2))
    ref = results["serial, quadflow.simulate"][1]
    cached = results["serial, study runner (workers=1)"][1]
    pool = results["old process pool, 2 processes"][1]
    dask = results["Dask LocalCluster, 2 workers"][1]
    same = True
    for table in (cached, dask):
        by_id = table.set_index("run_id")
        same &= all(by_id.loc[i, n] == float(ref[i][n]) for i in range(len(points)) for n in names)
    same &= all(float(pool[i][n]) == float(ref[i][n]) for i in range(len(points)) for n in names)
    base = results["serial, quadflow.simulate"][0]
    cached_s = results["serial, study runner (workers=1)"][0]
    print(f"{'method':<36} {'wall s':>8} {'runs/min':>9} {'x serial':>9} {'x serial runner':>16}")
    for name, (wall, _) in results.items():
        print(f"{name:<36} {wall:8.1f} {60 * args.runs / wall:9.0f} {base / wall:9.2f} {cached_s / wall:16.2f}")
    session = dask.attrs["session"]
    phase = session["run_phase_s"]
    workers = session["cluster"]["workers"]
    busy = float(dask["wall_s"].sum())
    overhead_ms = 1000 * (phase * workers - busy) / args.runs
    client_ms = 1000 * session["client_cpu_s"] / args.runs
    print(f"Dask: cluster start and shutdown {results['Dask LocalCluster, 2 workers'][0] - phase:.1f} s; "
          f"run phase {phase:.1f} s ({60 * args.runs / phase:.0f} runs/min, {base / phase:.2f}x serial); "
          f"scheduling overhead {overhead_ms:.1f} ms per run "
          f"({phase:.2f} s x {workers} workers - {busy:.2f} s inside the runs, over {args.runs} runs); "
          f"CPU of the client and scheduler process {client_ms:.1f} ms per run")
    print(f"same metrics, run by run, for every method: {'yes' if same else 'NO'}")
    print(f"load average after: {load()}")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
