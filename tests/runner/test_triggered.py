"""Triggered and enabled-and-triggered subsystems (``trigger:`` on a subsystem, ``trigger_type``), against hand
references, in both engine tiers bit for bit and both forms of the interpreted tier's code.

Simulink's semantics: the subsystem's blocks (all inheriting their sample time) run once at each edge of the
trigger signal, their outputs held in between; no edge at the first evaluation; in continuous time the
trigger's crossing is a zero crossing and the subsystem runs at the located instant. With an enable as well,
an edge runs the subsystem only while it is enabled."""
from __future__ import annotations

import math

import numpy as np
import pytest

from quadflow.blocks.core.errors import QuadflowError
from quadflow.runner.api import simulate
from quadflow.runner.compiled import ccompile

pytestmark = [pytest.mark.usefixtures("plan_form"), pytest.mark.both_tiers]
TOL = 1e-10

SAMPLER = """
diagram: sampler
inports: [u]
outports: [y]
blocks:
  g: {type: Gain, gain: 1.0}
connections:
  - in.u -> g.in
  - g.out -> out.y
"""

COUNTER = """
diagram: counter
outports: [n]
blocks:
  one: {type: Constant, value: 1.0}
  delay: {type: UnitDelay}
  add: {type: Sum, signs: "++"}
connections:
  - one.out -> add.in1
  - delay.out -> add.in2
  - add.out -> delay.in
  - add.out -> out.n
"""


def both(path):
    a = simulate(path, engine="interpreted")
    assert a.status == "completed", a.error
    if ccompile.find_compiler() is None:
        return a
    b = simulate(path, engine="compiled")
    assert b.status == "completed", b.error
    assert np.array_equal(a.time, b.time)
    for label in a.labels:
        assert np.array_equal(a[label], b[label]), label
    assert a.events == b.events
    return a


def top(write, settings: str, source: str = "sine", sub: str = "sampler.yaml", extra_blocks: str = "",
        solver: str = "{method: rk4, step: 0.01, stop: 3}"):
    """Line 8: the subsystem ``h``."""
    write("sampler.yaml", SAMPLER)
    write("counter.yaml", COUNTER)
    sampler = sub == "sampler.yaml"
    return write("top.yaml", f"""
        diagram: top
        solver: {solver}
        blocks:
          sine: {{type: Sine, frequency: 2.0}}
          clock: {{type: Clock}}
          square: {{type: Pulse, period: 0.5, duty: 50, delay: 0.13}}
          wave: {{type: Sine, frequency: {math.pi!r}, bias: -0.5}}
          h: {{type: {sub}, {settings}}}{extra_blocks}
        connections: [{f'{source}.out -> h.u' if sampler else ''}]
        log: [{'h.y' if sampler else 'h.n'}]
        """)


def last_edge(t, edges):
    """The latest edge at or before each t (nan before the first)."""
    idx = np.searchsorted(edges, t + 1e-9, side="right") - 1
    return np.where(idx >= 0, np.asarray(edges)[np.maximum(idx, 0)], np.nan)


@pytest.mark.parametrize("kind, phase", [("rising", 0.0), ("falling", 0.25), ("either", None)])
def test_sine_sampled_at_the_square_waves_edges(write, kind, phase):
    """y = sin(2 t_k) at the latest edge t_k of the square wave (rising at 0.13 + 0.5 k, falling 0.25 later),
    0 before the first; held between edges."""
    res = both(top(write, f"trigger: square.out, trigger_type: {kind}"))
    rising = [0.13 + 0.5 * k for k in range(6)]
    edges = rising if phase == 0.0 else [e + 0.25 for e in rising] if phase else sorted(
        rising + [e + 0.25 for e in rising])
    tk = last_edge(res.time, edges)
    want = np.where(np.isnan(tk), 0.0, np.sin(2.0 * np.nan_to_num(tk)))
    np.testing.assert_allclose(res["h.y"], want, rtol=0, atol=1e-13)


def test_a_continuous_trigger_runs_the_subsystem_at_the_located_crossing(write):
    """Trigger sin(pi t) - 1/2 rising at 1/6 + 2k: the subsystem samples the clock at the crossing, located
    within zero_crossing_tol after it."""
    res = both(top(write, "trigger: wave.out", source="clock"))
    y = res["h.y"]
    for crossing in (1 / 6, 2 + 1 / 6):
        got = y[(res.time > crossing + 0.01) & (res.time < crossing + 0.5)]
        assert np.all(got == got[0]) and 0.0 <= got[0] - crossing <= TOL, (got[0], crossing)
    assert np.all(y[res.time < 1 / 6] == 0.0)


@pytest.mark.parametrize("trigger", ["square.out", "wave.out"])
def test_a_triggered_counter_counts_edges(write, trigger):
    """UnitDelay + Sum inside: n = the number of rising edges so far (the delay runs at the trigger's edges
    only, whatever the solver's steps)."""
    res = both(top(write, f"trigger: {trigger}", sub="counter.yaml"))
    edges = [0.13 + 0.5 * k for k in range(6)] if trigger == "square.out" else [1 / 6, 2 + 1 / 6]
    want = np.array([sum(1 for e in edges if e <= t + (1e-9 if trigger == "square.out" else -1e-9))
                     for t in res.time])
    np.testing.assert_array_equal(res["h.n"], want)


def test_enabled_and_triggered_runs_at_edges_while_enabled(write):
    """Edges of the square wave counted only while sin(pi t) - 1/2 > 0 (t mod 2 in (1/6, 5/6)): the edges at
    0.13 + 0.5 k inside: 0.63 and 2.63 (0.13 and 1.13, 1.63, 2.13 are outside)."""
    res = both(top(write, "trigger: square.out, enable: wave.out", sub="counter.yaml"))
    edges = [0.63, 2.63]
    want = np.array([sum(1 for e in edges if e <= t + 1e-9) for t in res.time])
    np.testing.assert_array_equal(res["h.n"], want)


# -------------------------------------------------------------------------------------------- refusals
def test_a_continuous_state_inside_is_refused(write):
    write("sampler.yaml", SAMPLER.replace("g: {type: Gain, gain: 1.0}", "g: {type: Integrator}"))
    path = write("top.yaml", """
        diagram: top
        blocks:
          c: {type: Constant, value: 1.0}
          square: {type: Pulse, period: 0.5}
          h: {type: sampler.yaml, trigger: square.out}
        connections: [c.out -> h.u]
        """)
    with pytest.raises(QuadflowError) as e:
        simulate(path)
    m = e.value.message
    assert "triggered subsystem 'h'" in m and "h.g" in m and "continuous states" in m
    assert e.value.file.endswith("top.yaml") and e.value.line == 5


def test_a_declared_sample_time_inside_is_refused(write):
    path = top(write, "trigger: square.out", sub="counter.yaml")
    write("counter.yaml", COUNTER.replace("delay: {type: UnitDelay}", "delay: {type: UnitDelay, sample_time: 0.1}"))
    with pytest.raises(QuadflowError) as e:
        simulate(path)
    assert "declares sample time" in e.value.message and e.value.line == 8


def test_a_bad_trigger_type_is_refused(write):
    path = top(write, "trigger: square.out, trigger_type: upwards")
    with pytest.raises(QuadflowError) as e:
        simulate(path)
    assert "trigger_type must be 'rising' or 'falling' or 'either'" in e.value.message and e.value.line == 8


def test_trigger_type_without_a_trigger_is_refused(write):
    path = top(write, "trigger_type: rising")
    with pytest.raises(QuadflowError) as e:
        simulate(path)
    assert "needs 'trigger: <signal>'" in e.value.message and e.value.line == 8
