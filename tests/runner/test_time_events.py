"""Time events (engine, no FMU): a block announces the time of its next event; the fixed-step solver splits its
step there, the variable-step solver clamps its step to it, and the event is handled at that instant. The row
logged at an event instant shows the values after the event. References: exact integrals of staircases and
ramps (both solvers integrate constants and ramps exactly between events)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from quadflow.blocks.core.errors import CompileError
from quadflow.runner.api import compile
from quadflow.runner.interpreted.engine import Simulation

pytestmark = [pytest.mark.usefixtures("plan_form"),   # both forms of the interpreted tier's code
              pytest.mark.both_tiers]              # and the compiled tier, compared (tests/conftest.py)

BLOCKS = """
import math
from quadflow.blocks.core.base import Block, Param, Port


class Staircase(Block):
    \"\"\"Output n on [n, n+1): a counter incremented by a time event at every whole second.\"\"\"
    outputs = (Port("out"),)
    default_sample_time = 0
    has_time_events = True
    params = (Param("first", default=1.0),)

    def start(self):
        self.n = 0.0
        self.next = float(self.first)

    def output(self, t):
        return self.n

    def next_time_event(self):
        return self.next

    def on_time_event(self, t, x):
        self.n += 1.0
        self.next = t + 1.0
        return x

class Sawtooth(Block):
    \"\"\"dx/dt = 1, reset to 0 by a time event every `period` s (x = t - the last reset).\"\"\"
    outputs = (Port("out"),)
    num_states = 1
    default_sample_time = 0
    has_time_events = True
    params = (Param("period", default=0.7),)

    def start(self):
        self.k = 1

    def output(self, t, x):
        return x[0]

    def derivative(self, t, x):
        return (1.0,)

    def next_time_event(self):
        return self.k * self.period

    def on_time_event(self, t, x):
        self.k += 1
        return (0.0,)

class Stuck(Block):
    outputs = (Port("out"),)
    default_sample_time = 0
    has_time_events = True

    def output(self, t):
        return 0.0

    def next_time_event(self):
        return 0.5

    def on_time_event(self, t, x):
        return x

class Sampled(Block):
    outputs = (Port("out"),)
    has_time_events = True
    default_sample_time = 0.1

    def output(self, t):
        return 0.0

    def next_time_event(self):
        return math.inf

    def on_time_event(self, t, x):
        return x
"""

STAIRS = """
diagram: stairs
imports: [time_blocks.py]
solver: {method: METHOD, STEP stop: 9.3}
blocks:
  s: {type: Staircase, first: FIRST}
  i: {type: Integrator}
connections:
  - s.out -> i.in
log: [s.out, i.out]
"""

SOLVERS = [("rk4", "step: 0.3,"), ("dopri5", "max_step: 0.3,")]


def run(write, text):
    write("time_blocks.py", BLOCKS)
    sim = Simulation(compile(write("d.yaml", text)))
    res = sim.run()
    assert res.ok, res.error
    return sim, res


def staircase_integral(t):
    n = np.floor(t)
    return n * (n - 1) / 2 + n * (t - n)


@pytest.mark.parametrize("method, step", SOLVERS)
def test_staircase_events_land_exactly_and_are_integrated_exactly(write, method, step):
    sim, res = run(write, STAIRS.replace("METHOD", method).replace("STEP", step).replace("FIRST", "1"))
    t = res.time
    assert [e for e, _ in sim.time_events] == [float(k) for k in range(1, 10)]
    assert all(names == ["s"] for _, names in sim.time_events)
    assert np.array_equal(res["s.out"], np.floor(t))                 # the row at t = 9 shows 9 (after)
    assert res["s.out"][np.flatnonzero(t == 9.0)[0]] == 9.0
    assert np.max(np.abs(res["i.out"] - staircase_integral(t))) < 1e-12
    assert abs(res["i.out"][-1] - 38.7) < 1e-12                     # 0+1+...+8 + 9 * 0.3
    if method == "rk4":                                             # events split steps, they are not rows
        assert np.allclose(t, np.arange(32) * 0.3, atol=1e-12, rtol=0)


@pytest.mark.parametrize("method, step", SOLVERS)
def test_stateful_block_reset_by_time_events(write, method, step):
    text = """
    diagram: saw
    imports: [time_blocks.py]
    solver: {method: METHOD, STEP stop: 5}
    blocks:
      w: {type: Sawtooth, period: 0.7}
    log: [w.out]
    """.replace("METHOD", method).replace("STEP", step)
    sim, res = run(write, text)
    events = [k * 0.7 for k in range(1, 8)]
    assert [e for e, _ in sim.time_events] == events
    last = np.array([max([0.0] + [e for e in events if e <= tt]) for tt in res.time])
    assert np.max(np.abs(res["w.out"] - (res.time - last))) < 1e-12


@pytest.mark.parametrize("method, step", SOLVERS)
def test_event_at_the_start_time_is_handled_before_the_first_row(write, method, step):
    sim, res = run(write, STAIRS.replace("METHOD", method).replace("STEP", step).replace("FIRST", "0"))
    assert sim.time_events[0][0] == 0.0 and res["s.out"][0] == 1.0
    assert np.array_equal(res["s.out"], np.floor(res.time) + 1)


def test_an_event_that_does_not_advance_is_an_error(write):
    text = STAIRS.replace("Staircase, first: FIRST", "Stuck").replace("METHOD", "rk4").replace("STEP", "step: 0.3,")
    write("time_blocks.py", BLOCKS)
    res = Simulation(compile(write("d.yaml", text))).run()
    assert res.status == "failed"
    assert "more than 1000 time events at one instant" in str(res.error) and math.isclose(res.error.time, 0.5)


def test_time_events_need_continuous_time(write):
    write("time_blocks.py", BLOCKS)
    text = STAIRS.replace("Staircase, first: FIRST", "Sampled").replace("METHOD", "rk4").replace("STEP", "step: 0.3,")
    with pytest.raises(CompileError, match="a block with time events must run in continuous time"):
        compile(write("d.yaml", text))
