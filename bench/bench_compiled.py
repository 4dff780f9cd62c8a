"""Benchmark: quadflow's two tiers side by side with PathSim and a numba loop, in one run.

1. The PID loop of bench/pid_loop.yaml (a PID with filtered derivative around 1/(s^2+2s+1), 10 s at 1 ms RK4,
   y logged every step): quadflow interpreted, quadflow compiled, PathSim, the same loop hand-written in Python
   and under numba (@njit). Microseconds per step, ratios, and y(10) against the exact value.
2. The flagship flight (diagrams/hybrid_flight.yaml, 62 s): interpreted and compiled, real-time factors, and
   whether the two tiers logged the same signals bit for bit.
3. Building the flagship: load + check, code generation, C compilation cold (empty cache) and from the cache.

Run: ``python bench/bench_compiled.py`` (``--quick`` skips the interpreted flagship). Only runs are timed
(best of several), except in part 3. Targets (issue 12): compiled <= 0.1 us/step and within 5x of numba;
flagship compiled >= 500x real time; build + compile of the flagship < 5 s cold, < 0.5 s cached.
"""
from __future__ import annotations

import math
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import peers  # noqa: E402

FLAGSHIP = HERE.parent / "diagrams" / "hybrid_flight.yaml"


def best(fn, repeat):
    out, t_best = None, math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        t_best = min(t_best, time.perf_counter() - t0)
    return t_best, out


def pid_loop_python(kp=peers.KP, ki=peers.KI, kd=peers.KD, n=peers.N, h=peers.H, steps=peers.N_STEPS):
    """The benchmark loop by hand: RK4 on [x1, x2, xi, xf] (plant in canonical form, PID with filter), y logged."""
    ys = np.empty(steps + 1)
    x1 = x2 = xi = xf = 0.0
    r = 1.0
    for k in range(steps):
        ys[k] = x1

        def f(a1, a2, ai, af):
            e = r - a1
            u = kp * e + ki * ai + kd * n * (e - af)
            return a2, -a1 - 2.0 * a2 + u, e, n * (e - af)
        k1 = f(x1, x2, xi, xf)
        k2 = f(x1 + 0.5 * h * k1[0], x2 + 0.5 * h * k1[1], xi + 0.5 * h * k1[2], xf + 0.5 * h * k1[3])
        k3 = f(x1 + 0.5 * h * k2[0], x2 + 0.5 * h * k2[1], xi + 0.5 * h * k2[2], xf + 0.5 * h * k2[3])
        k4 = f(x1 + h * k3[0], x2 + h * k3[1], xi + h * k3[2], xf + h * k3[3])
        x1 += h / 6.0 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        x2 += h / 6.0 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        xi += h / 6.0 * (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2])
        xf += h / 6.0 * (k1[3] + 2 * k2[3] + 2 * k3[3] + k4[3])
    ys[steps] = x1
    return ys


def _numba_loop():
    from numba import njit

    @njit(cache=False)
    def f(a1, a2, ai, af, kp, ki, kd, n):
        e = 1.0 - a1
        u = kp * e + ki * ai + kd * n * (e - af)
        return a2, -a1 - 2.0 * a2 + u, e, n * (e - af)

    @njit(cache=False)
    def loop(kp, ki, kd, n, h, steps):
        ys = np.empty(steps + 1)
        x1 = x2 = xi = xf = 0.0
        for k in range(steps):
            ys[k] = x1
            a = f(x1, x2, xi, xf, kp, ki, kd, n)
            b = f(x1 + 0.5 * h * a[0], x2 + 0.5 * h * a[1], xi + 0.5 * h * a[2], xf + 0.5 * h * a[3], kp, ki, kd, n)
            c = f(x1 + 0.5 * h * b[0], x2 + 0.5 * h * b[1], xi + 0.5 * h * b[2], xf + 0.5 * h * b[3], kp, ki, kd, n)
            d = f(x1 + h * c[0], x2 + h * c[1], xi + h * c[2], xf + h * c[3], kp, ki, kd, n)
            x1 += h / 6.0 * (a[0] + 2 * b[0] + 2 * c[0] + d[0])
            x2 += h / 6.0 * (a[1] + 2 * b[1] + 2 * c[1] + d[1])
            xi += h / 6.0 * (a[2] + 2 * b[2] + 2 * c[2] + d[2])
            xf += h / 6.0 * (a[3] + 2 * b[3] + 2 * c[3] + d[3])
        ys[steps] = x1
        return ys
    return loop


def part_pid(repeat: int) -> None:
    from quadflow.runner.api import compile
    from quadflow.runner.compiled.ctier import CompiledSimulation
    from quadflow.runner.interpreted.engine import Simulation
    ref = peers.reference_y10()
    steps = peers.N_STEPS
    plan = compile(HERE / "pid_loop.yaml")
    rows = []
    t, res = best(Simulation(plan).run, repeat)
    rows.append(("quadflow interpreted", t / steps * 1e6, float(res["plant.out"][-1])))
    y_interp = res["plant.out"]
    csim = CompiledSimulation(compile(HERE / "pid_loop.yaml"))
    t, res = best(csim.run, repeat * 5)
    rows.append(("quadflow compiled", t / steps * 1e6, float(res["plant.out"][-1])))
    same = np.array_equal(y_interp, res["plant.out"])
    try:
        y10, us, _ = peers.run_pathsim()
        rows.append(("pathsim", us, y10))
    except ImportError as exc:
        print(f"pathsim: not installed ({exc})")
    t, ys = best(pid_loop_python, max(1, repeat // 3))
    rows.append(("python loop (by hand)", t / steps * 1e6, float(ys[-1])))
    try:
        loop = _numba_loop()
        loop(peers.KP, peers.KI, peers.KD, peers.N, peers.H, steps)     # compile outside the timing
        t, ys = best(lambda: loop(peers.KP, peers.KI, peers.KD, peers.N, peers.H, steps), repeat * 20)
        rows.append(("numba loop (@njit)", t / steps * 1e6, float(ys[-1])))
    except ImportError as exc:
        print(f"numba: not installed ({exc})")
    comp = rows[1][1]
    print(f"PID loop, {steps} RK4 steps of 1 ms; reference y(10) = {ref:.15f}")
    print(f"  {'':<24} {'us/step':>9} {'/ compiled':>10} {'y(10)':>19} {'|y - ref|':>9}")
    for name, us, y in rows:
        print(f"  {name:<24} {us:9.4f} {us / comp:10.2f} {y:19.15f} {abs(y - ref):9.1e}")
    numba = next((us for name, us, _ in rows if name.startswith("numba")), None)
    print(f"  compiled == interpreted bit for bit: {same}; compiled {comp:.4f} us/step (target <= 0.1)"
          + (f", {comp / numba:.2f}x numba (target <= 5)" if numba else ""))


def part_flagship(repeat: int, interpreted: bool) -> None:
    from quadflow.runner.api import compile
    from quadflow.runner.compiled.ctier import CompiledSimulation
    from quadflow.runner.interpreted.engine import Simulation
    span = 62.0
    print(f"flagship {FLAGSHIP.name}, {span:g} s of flight")
    csim = CompiledSimulation(compile(FLAGSHIP))
    t_c, res_c = best(csim.run, repeat)
    if not res_c.ok:
        raise SystemExit(f"compiled flagship: {res_c.error}")
    print(f"  compiled     {t_c:8.3f} s  {span / t_c:8.1f}x real time (target >= 500)")
    if interpreted:
        t_i, res_i = best(Simulation(compile(FLAGSHIP)).run, 1)
        same = all(np.array_equal(res_i[lab], res_c[lab]) for lab in res_i.labels) and \
            np.array_equal(res_i.time, res_c.time)
        print(f"  interpreted  {t_i:8.3f} s  {span / t_i:8.1f}x real time (README before issue 12: ~23x)")
        print(f"  compiled / interpreted speed: {t_i / t_c:.1f}x; logged signals equal bit for bit: {same}")


def part_build() -> None:
    from quadflow.runner.compiled import ccompile
    from quadflow.runner.api import compile
    from quadflow.runner.compiled.ctier import CompiledSimulation
    print("building the flagship (imports already done)")
    with tempfile.TemporaryDirectory() as tmp:
        old = os.environ.get("QUADFLOW_CACHE")
        os.environ["QUADFLOW_CACHE"] = tmp
        try:
            for label in ("cold (empty cache)", "from the cache"):
                t0 = time.perf_counter()
                plan = compile(FLAGSHIP)
                t1 = time.perf_counter()
                sim = CompiledSimulation(plan)
                t2 = time.perf_counter()
                print(f"  {label:<20} load+check {t1 - t0:6.3f} s, codegen {sim.codegen_s:6.3f} s, "
                      f"C compile {sim.compile_s:6.3f} s, total {t2 - t0:6.3f} s "
                      f"(target {'< 5' if 'cold' in label else '< 0.5'} s)")
        finally:
            if old is None:
                os.environ.pop("QUADFLOW_CACHE", None)
            else:
                os.environ["QUADFLOW_CACHE"] = old
    print(f"  compiler: {ccompile.find_compiler().describe()}")


def main() -> int:
    quick = "--quick" in sys.argv
    part_pid(3)
    part_flagship(3, interpreted=not quick)
    part_build()
    return 0


if __name__ == "__main__":
    sys.exit(main())
