"""Benchmark: microseconds per RK4 step of the quadcopter plant, alone and with motors and IMU.

Each diagram hovers for 10 s at a 1 ms RK4 step (10,000 steps) through ``runner.interpreted.engine.Simulation``; only
``sim.run()`` is timed (best of 3). Also the bare right-hand side ``quadcopter_rhs`` (4 calls = one RK4 step's
worth of derivatives). Target for the plant: under 25 us per step. Run: ``python bench/bench_plant.py``."""
from __future__ import annotations

import math
import sys
import tempfile
import time
import timeit
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

M, CT, G = 1.023, 1.3555e-5, 9.81
W_HOVER = math.sqrt(M * G / (4 * CT))
RPM_HOVER = W_HOVER * 60 / (2 * math.pi)
THR_HOVER = (RPM_HOVER - 976.2) / 80.584

PLANT = f"""
diagram: bench_plant
solver: {{method: rk4, step: 0.001, stop: 10}}
blocks:
  w: {{type: Constant, value: [{W_HOVER!r}, {W_HOVER!r}, {W_HOVER!r}, {W_HOVER!r}]}}
  zero: {{type: Constant, value: [0, 0, 0]}}
  quad: {{type: Quadcopter, position: [0, 0, 1]}}
connections:
  - w.out -> quad.omega
  - zero.out -> quad.f_dist, quad.m_dist
log: [quad.position]
"""

PLANT_MOTORS_IMU = f"""
diagram: bench_plant_motors_imu
solver: {{method: rk4, step: 0.001, stop: 10}}
blocks:
  thr: {{type: Constant, value: [{THR_HOVER!r}, {THR_HOVER!r}, {THR_HOVER!r}, {THR_HOVER!r}]}}
  mot: {{type: Motor, quantum: 0, initial_rpm: {RPM_HOVER!r}}}
  zero: {{type: Constant, value: [0, 0, 0]}}
  quad: {{type: Quadcopter, position: [0, 0, 1]}}
  imu: {{type: IMU, sample_time: 0.001, seed: 1}}
connections:
  - thr.out -> mot.throttle
  - mot.omega -> quad.omega
  - zero.out -> quad.f_dist, quad.m_dist
  - quad.rates -> imu.rates
  - quad.specific_force -> imu.specific_force
log: [quad.position, imu.accel]
"""


def time_diagram(text: str, repeats: int = 3) -> tuple[float, float]:
    """(best microseconds per step, hover drift in m) for a diagram text."""
    from quadflow.runner.api import compile
    from quadflow.runner.interpreted.engine import Simulation
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "d.yaml"
        path.write_text(text)
        plan = compile(path)
    best = math.inf
    for _ in range(repeats):
        sim = Simulation(plan)
        t0 = time.perf_counter()
        res = sim.run()
        best = min(best, time.perf_counter() - t0)
        if res.error is not None:
            raise res.error
    steps = len(res.time) - 1
    drift = float(abs(res["quad.position"] - [0, 0, 1]).max())
    return best / steps * 1e6, drift


def time_rhs(number: int = 200_000) -> float:
    """Microseconds for 4 calls of the bare right-hand side."""
    from quadflow.blocks.vehicle.plant import Quadcopter, quadcopter_rhs
    quad = Quadcopter(position=[0, 0, 1])
    P, x = quad.P, tuple(quad.initial_state())
    w, z = (W_HOVER,) * 4, (0.0, 0.0, 0.0)
    best = min(timeit.repeat(lambda: quadcopter_rhs(P, x, w, z, z), number=number, repeat=3))
    return 4 * best / number * 1e6


def main() -> int:
    rows = [("quadcopter_rhs x 4 (bare function)", time_rhs(), None),
            ("plant (Quadcopter), engine", *time_diagram(PLANT)),
            ("plant + 4 motors + IMU 1 kHz, engine", *time_diagram(PLANT_MOTORS_IMU))]
    print(f"{'case':<40} {'us/step':>8} {'hover drift over 10 s':>22}")
    for name, us, drift in rows:
        print(f"{name:<40} {us:8.2f} {'' if drift is None else f'{drift:.2e} m':>22}")
    plant_us = rows[1][1]
    print(f"target for the plant: < 25 us/step -> {'met' if plant_us < 25 else 'NOT met'}")
    return 0 if plant_us < 25 else 1


if __name__ == "__main__":
    sys.exit(main())
