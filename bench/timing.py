"""Timing shared by the bench scripts: the best of several runs of a diagram, the simulation run only."""
from __future__ import annotations

import time
from pathlib import Path


def best_run(path: Path, label: str, repeat: int = 3):
    """(best wall time in s of ``Simulation.run()`` over ``repeat`` runs, the last Results); exits on failure."""
    from quadflow.runner.api import compile
    from quadflow.runner.interpreted.engine import Simulation
    sim = Simulation(compile(path))
    best = float("inf")
    res = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        res = sim.run()
        best = min(best, time.perf_counter() - t0)
        if not res.ok:
            raise SystemExit(f"{label}: {res.error}")
    return best, res
