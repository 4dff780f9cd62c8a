"""Engine semantics against analytic references: solvers, exact multi-rate ticks, zero crossings, loops."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from quadflow.blocks.core.errors import CompileError
from quadflow.runner.api import compile, simulate
from quadflow.runner.interpreted.engine import Simulation

pytestmark = [pytest.mark.usefixtures("plan_form"),   # both forms of the interpreted tier's code
              pytest.mark.both_tiers]              # and the compiled tier, compared (tests/conftest.py)

DATA = Path(__file__).parent / "data"

MSD = """
diagram: msd
parameters: {m: 1.0, k: 4.0, c: 0.4}
solver: {method: METHOD, step: 0.001, stop: 10, rtol: 1e-8, atol: 1e-10}
blocks:
  acc: {type: Sum, signs: "--"}
  inv_m: {type: Gain, gain: 1/m}
  v: {type: Integrator, initial: 0}
  x: {type: Integrator, initial: 1}
  kx: {type: Gain, gain: k}
  cv: {type: Gain, gain: c}
connections:
  - kx.out -> acc.in1
  - cv.out -> acc.in2
  - acc.out -> inv_m.in
  - inv_m.out -> v.in
  - v.out -> x.in, cv.in
  - x.out -> kx.in
log: [x.out, v.out]
"""


def msd_exact(t, m=1.0, k=4.0, c=0.4):
    """x(t) of m x'' + c x' + k x = 0, x(0) = 1, x'(0) = 0 (underdamped)."""
    wn = math.sqrt(k / m)
    z = c / (2 * math.sqrt(k * m))
    wd = wn * math.sqrt(1 - z * z)
    return np.exp(-z * wn * t) * (np.cos(wd * t) + z * wn / wd * np.sin(wd * t))


def test_mass_spring_damper_rk4_matches_analytic(write):
    res = simulate(write("msd.yaml", MSD.replace("METHOD", "rk4")))
    assert len(res.time) == 10001
    err = np.max(np.abs(res["x.out"] - msd_exact(res.time)))
    assert err < 1e-6


def test_mass_spring_damper_variable_step_within_tolerance_in_fewer_steps(write):
    path = write("msd.yaml", MSD.replace("METHOD", "dopri5").replace("step: 0.001, ", ""))
    sim = Simulation(compile(path))
    res = sim.run()
    assert res.ok
    err = np.max(np.abs(res["x.out"] - msd_exact(res.time)))
    assert err < 1e-6            # rtol 1e-8 on an O(1) signal over 10 s: global error stays well below 1e-6
    assert sim.steps < 10000 / 10   # far fewer steps than RK4 at 1 ms
    assert res.time[-1] == 10.0


def test_euler_is_first_order(write):
    """Halving the step halves Euler's error (order 1), a check on the Butcher-table machinery."""
    errs = []
    for h in ("0.002", "0.001"):
        res = simulate(write("e.yaml", MSD.replace("METHOD", "euler").replace("0.001", h)))
        errs.append(np.max(np.abs(res["x.out"] - msd_exact(res.time))))
    assert 1.8 < errs[0] / errs[1] < 2.2


def test_multirate_hits_are_exact():
    plan = compile(DATA / "multirate.yaml")
    sim = Simulation(plan)
    res = sim.run()
    assert res.ok
    slow = plan.block("slow").block
    fast = plan.block("fast").block
    assert slow.count == 35000          # 100 s at 350 Hz, updates on [0, 100)
    assert fast.count == 100000
    assert all(t == k / 350 for k, t in enumerate(slow.times))
    assert all(t == k / 1000 for k, t in enumerate(fast.times))
    assert len(res.time) == 1001         # log interval 0.1 s, both ends included


def test_bouncing_ball_bounce_times():
    g, e, h0 = 9.81, 0.8, 10.0
    t = math.sqrt(2 * h0 / g)
    expected = [t]
    v = g * t
    while True:
        v *= e
        t += 2 * v / g
        if t > 8:
            break
        expected.append(t)
    for method in ("rk4", "dopri5"):
        plan = compile(DATA / "ball.yaml")
        if method == "dopri5":
            from quadflow.runner.plan.solvers import get_solver
            plan.solver.table = get_solver("dopri5")
        sim = Simulation(plan)
        res = sim.run()
        assert res.ok
        got = [t for t, _ in sim.events]
        assert len(got) == len(expected)
        assert max(abs(a - b) for a, b in zip(got, expected)) < 1e-6
        assert res["ball.z"].min() > -1e-9


LOOP = """
diagram: loop
solver: {stop: 1}
blocks:
  src: {type: Step, time: 0}
  add: {type: Sum, signs: "+-"}
  g1: {type: Gain, gain: 0.5}
  g2: {type: Gain, gain: 2}
connections:
  - src.out -> add.in1
  - add.out -> g1.in
  - g1.out -> g2.in
  - g2.out -> BACK
log: [add.out]
"""


def test_algebraic_loop_is_reported_with_blocks_and_lines(write):
    path = write("loop.yaml", LOOP.replace("BACK", "add.in2"))
    with pytest.raises(CompileError) as info:
        compile(path)
    msg = str(info.value)
    for name, line in (("add", 5), ("g1", 6), ("g2", 7)):
        assert f"{name} (line {line})" in msg
    assert "g2.out -> add.in2" in msg


def test_loop_broken_by_unit_delay_runs(write):
    text = LOOP.replace("BACK", "z.in").replace("connections:", "  z: {type: UnitDelay, sample_time: 0.01}\n"
                                                  "connections:\n  - z.out -> add.in2")
    res = simulate(write("loop_ok.yaml", text))
    # add[k] = 1 - 0.5*2*add[k-1] alternates 1, 0, 1, 0 on the delay's ticks
    a = res["add.out"]
    t = res.time
    on_hits = a[np.isclose(np.mod(t + 1e-12, 0.01), 0, atol=1e-9)]
    assert set(np.round(on_hits[:10], 12)) == {0.0, 1.0}


def test_nan_stops_the_run_and_keeps_partial_results(write):
    path = write("nan.yaml", """
        diagram: blowup
        solver: {method: rk4, step: 0.01, stop: 100}
        blocks:
          x: {type: Integrator, initial: 1}
          sq: {type: Gain, gain: 1e300}
        connections:
          - x.out -> sq.in
          - sq.out -> x.in
        log: [x.out]
        """)
    res = simulate(path, raise_on_error=False)
    assert res.status == "failed"
    assert res.error.time is not None and res.error.time < 1.0
    assert res.rows > 0 and np.all(np.isfinite(res["x.out"][:-1]))
    assert "x" in str(res.error)


def test_block_exception_names_block_and_time(write, tmp_path):
    (tmp_path / "bad_blocks.py").write_text(
        "from quadflow import Block, Port\n"
        "class Fails(Block):\n"
        "    inputs = (Port('in'),)\n"
        "    outputs = (Port('out'),)\n"
        "    def output(self, t, u):\n"
        "        if t >= 0.5:\n"
        "            raise ZeroDivisionError('boom')\n"
        "        return u\n")
    path = write("fails.yaml", """
        diagram: fails
        imports: [bad_blocks.py]
        solver: {method: rk4, step: 0.01, stop: 1}
        blocks:
          c: {type: Step, time: 0}
          f: {type: Fails}
        connections: [c.out -> f.in]
        log: [f.out]
        """)
    res = simulate(path, raise_on_error=False)
    assert res.status == "failed"
    assert res.error.block == "f"
    assert "boom" in str(res.error)
    assert res.error.time == 0.5                     # the step at which the block raised
    assert res.rows == 50


def test_stop_override_and_exact_end(write):
    res = simulate(write("m.yaml", MSD.replace("METHOD", "rk4")), stop=2.5)
    assert res.time[-1] == 2.5 and len(res.time) == 2501


def test_unconnected_optional_input_reads_its_default(write):
    import shutil
    shutil.copy(DATA / "user_blocks.py", write("dummy.txt", "").parent / "user_blocks.py")
    res = simulate(write("opt.yaml", """
        diagram: optional
        imports: [user_blocks.py]
        solver: {stop: 0.02, step: 0.01}
        blocks:
          src: {type: Step, time: 0, final: 1}
          b: {type: AddBias}
          c: {type: AddBias}
          k: {type: Constant, value: -1}
        connections: [src.out -> b.in, src.out -> c.in, k.out -> c.bias]
        log: [b.out, c.out]
        """))
    assert np.allclose(res["b.out"], 3.5) and np.allclose(res["c.out"], 0.0)


def test_stateful_block_fed_by_constants_still_runs_in_time(write):
    """A Sum fed by constants is constant; an integrator-like block with state is not (it evolves)."""
    res = simulate(write("c.yaml", """
        diagram: const_fed
        solver: {method: rk4, step: 0.1, stop: 1}
        blocks:
          one: {type: Constant, value: 1}
          two: {type: Sum, signs: "++"}
          x: {type: Integrator, sample_time: -1}
        connections: [one.out -> two.in1, one.out -> two.in2, two.out -> x.in]
        log: [two.out, x.out]
        """))
    assert np.allclose(res["two.out"], 2.0)
    assert np.allclose(res["x.out"], 2.0 * res.time)


def test_parameter_names_may_not_shadow_block_methods(write, tmp_path):
    from quadflow.blocks.core.errors import DiagramError
    (tmp_path / "shadow_blocks.py").write_text(
        "from quadflow import Block, Param, Port\n"
        "class Shadow(Block):\n"
        "    params = (Param('start', 'float', default=1.0),)\n"
        "    outputs = (Port('out'),)\n"
        "    def output(self, t):\n"
        "        return 1.0\n")
    path = write("s.yaml", """
        diagram: shadow
        imports: [shadow_blocks.py]
        blocks: {s: {type: Shadow}}
        """)
    with pytest.raises(DiagramError, match=r"parameter name 'start' is reserved"):
        simulate(path)


def test_stateless_block_with_jump_and_events_reset_between_runs(write):
    import shutil
    shutil.copy(DATA / "user_blocks.py", write("dummy.txt", "").parent / "user_blocks.py")
    plan = compile(write("sj.yaml", """
        diagram: stateless_jump
        imports: [user_blocks.py]
        solver: {method: rk4, step: 0.1, stop: 1}
        blocks: {c: {type: StatelessJump}}
        log: [c.y]
        """))
    res = Simulation(plan).run()
    assert res.ok and plan.block("c").block.jumps == 10       # every major step but the final one
    sim = Simulation(compile(DATA / "ball.yaml"))
    sim.run()
    first = len(sim.events)
    sim.run()
    assert len(sim.events) == first == 4


def test_variable_step_lands_exactly_on_every_sample_hit(write):
    import shutil
    shutil.copy(DATA / "user_blocks.py", write("dummy.txt", "").parent / "user_blocks.py")
    plan = compile(write("dp.yaml", """
        diagram: dp_hits
        imports: [user_blocks.py]
        solver: {method: dopri5, stop: 2, rtol: 1e-8, atol: 1e-10}
        blocks:
          src: {type: Sine, frequency: 3}
          plant: {type: TransferFunction, num: [1], den: [0.1, 1]}
          slow: {type: HitCounter, sample_time: 1/350}
        connections: [src.out -> plant.in, plant.out -> slow.in]
        log: [plant.out]
        """))
    sim = Simulation(plan)
    res = sim.run()
    slow = plan.block("slow").block
    assert slow.count == 700 and all(t == k / 350 for k, t in enumerate(slow.times))
    # the continuous output is still right between the hits (analytic first-order response to sin(3t))
    t = res.time
    w, tau = 3.0, 0.1
    exact = (np.sin(w * t) - w * tau * np.cos(w * t) + w * tau * np.exp(-t / tau)) / (1 + (w * tau) ** 2)
    assert np.max(np.abs(res["plant.out"] - exact)) < 1e-6


def test_ctrl_c_keeps_what_was_logged(write, tmp_path):
    import json
    import shutil
    from quadflow.runner.cli import main
    shutil.copy(DATA / "user_blocks.py", tmp_path / "user_blocks.py")
    path = write("int.yaml", """
        diagram: interrupted
        imports: [user_blocks.py]
        solver: {method: rk4, step: 0.01, stop: 10}
        blocks:
          src: {type: Step, time: 0}
          stop_here: {type: InterruptAt, at: 0.5}
        connections: [src.out -> stop_here.in]
        log: [stop_here.out]
        """)
    res = simulate(path, raise_on_error=False)
    assert res.status == "interrupted" and res.rows == 50 and "interrupted" in str(res.error)
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 1
    rec = json.loads((tmp_path / "out" / "run.json").read_text())
    assert rec["status"] == "interrupted" and rec["rows"] == 50


def test_a_derivative_that_is_not_a_number_fails_the_run(write, tmp_path):
    """A block whose derivative is not a number (a string) fails the run at its first stage, in both forms of
    the interpreted tier (the large form converts states to float64 and must not read "0.5" as 0.5)."""
    (tmp_path / "wrong.py").write_text(
        "from quadflow import Block, Port\n"
        "class Wrong(Block):\n"
        "    outputs = (Port('x'),)\n"
        "    num_states = 1\n"
        "    default_sample_time = 0\n"
        "    def initial_state(self):\n"
        "        return [1.0]\n"
        "    def output(self, t, x):\n"
        "        return x[0]\n"
        "    def derivative(self, t, x):\n"
        "        return ('0.5',)\n")
    path = write("wrong.yaml", """
        diagram: wrong
        imports: [wrong.py]
        solver: {method: rk4, step: 0.1, stop: 1}
        blocks:
          w: {type: Wrong}
        log: [w.x]
        """)
    res = simulate(path, raise_on_error=False, engine="interpreted")
    assert res.status == "failed" and res.error.time == 0.0 and res.rows == 1
