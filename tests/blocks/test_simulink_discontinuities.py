"""Backlash, CoulombViscousFriction and WrapToZero through the engine, against Simulink's definitions written
here (sampled: element by element, exactly) and, in continuous time, against integrals worked by hand or in
closed form, with the zero crossings located at the analytic times. The autouse fixture of tests/conftest.py
reruns each diagram in the compiled tier and requires the same bits and events.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from quadflow import simulate
from quadflow.blocks.core.errors import ParameterError

DT = 1.0 / 32


def _run(blocks, wires, log, stop, step=DT):
    res = simulate({"diagram": "discontinuity_reference", "solver": {"method": "rk4", "step": step, "stop": stop},
                    "blocks": blocks, "connections": wires, "log": log})
    assert res.status == "completed"
    return res


def backlash_reference(u, width, y0):
    """Simulink's backlash on samples: y follows u - w/2 going up, u + w/2 going down, else holds."""
    y = np.empty_like(u)
    prev = np.broadcast_to(np.asarray(y0, dtype=float), np.shape(u)[1:]).copy()
    for k in range(len(u)):
        prev = np.where(u[k] - width / 2 > prev, u[k] - width / 2, np.where(u[k] + width / 2 < prev,
                                                                             u[k] + width / 2, prev))
        y[k] = prev
    return y


SAMPLED_SINE = {"type": "Sine", "amplitude": 2.0, "frequency": 2.1, "phase": 0.3, "sample_time": DT}


def test_backlash_sampled_follows_its_definition():
    blocks = {"s": SAMPLED_SINE, "c": {"type": "Clock", "sample_time": DT}, "mux": {"type": "Mux", "inputs": 2},
              "bl": {"type": "Backlash", "width": 1.5, "initial": 0.25},
              "blv": {"type": "Backlash", "width": [0.5, 1.0], "initial": [0.0, 1.0]},
              "default": {"type": "Backlash"}}
    res = _run(blocks, ["s.out -> bl.in", "s.out -> mux.in1", "c.out -> mux.in2", "mux.out -> blv.in",
                        "s.out -> default.in"], ["s.out", "mux.out", "bl.out", "blv.out", "default.out"], stop=6.0)
    u, v = res["s.out"], res["mux.out"]
    np.testing.assert_array_equal(res["bl.out"], backlash_reference(u, 1.5, 0.25))
    np.testing.assert_array_equal(res["default.out"], backlash_reference(u, 1.0, 0.0))
    np.testing.assert_array_equal(res["blv.out"], backlash_reference(v, np.array([0.5, 1.0]), [0.0, 1.0]))
    y = res["bl.out"]
    assert np.sum(np.diff(y) == 0) > 20 and np.sum(np.diff(y) > 0) > 20 and np.sum(np.diff(y) < 0) > 20


def test_backlash_continuous_engagement_located_and_release_at_the_major_step():
    """u = t up to 2 s, then 4 - t; width 1. Hand-worked: disengaged until u = 0.5 (t = 0.5, inside a step,
    located), y = t - 0.5 up to 1.5 at t = 2, held at 1.5 until u + 0.5 = 1.5 (t = 3), then y = 4.5 - t. The
    release at the peak (a step boundary) is taken at the next major step: within [2, 2 + h] the output follows
    the engaged branch, -h^2/2 in the integral. So the integral of y to t = 4 is 1.125 + 1.5 + 1.0 - h^2/2."""
    h = 0.2
    blocks = {"up": {"type": "Ramp"}, "down": {"type": "Ramp", "slope": -2.0, "start_time": 2.0},
              "u": {"type": "Sum"}, "bl": {"type": "Backlash"}, "i": {"type": "Integrator"}}
    res = _run(blocks, ["up.out -> u.in1", "down.out -> u.in2", "u.out -> bl.in", "bl.out -> i.in"],
               ["u.out", "bl.out", "i.out"], stop=4.0, step=h)
    assert abs(res["i.out"][-1] - (1.125 + 1.5 + 1.0 - h ** 2 / 2)) < 1e-9
    times = [t for t, names in res.events if "bl" in names]
    assert len(times) == 2 and abs(times[0] - 0.5) < 1e-9 and abs(times[1] - 3.0) < 1e-9
    # every major step's output is the sampled backlash of the major steps' inputs
    np.testing.assert_array_equal(res["bl.out"], backlash_reference(res["u.out"], 1.0, 0.0))


def test_backlash_continuous_without_zero_crossings_integrates_across_the_engagement():
    h = 0.2
    blocks = {"up": {"type": "Ramp"}, "bl": {"type": "Backlash", "zero_crossing": False}, "i": {"type": "Integrator"}}
    res = _run(blocks, ["up.out -> bl.in", "bl.out -> i.in"], ["i.out"], stop=2.0, step=h)
    assert not res.events
    assert abs(res["i.out"][-1] - 1.125) > 1e-4         # the kink at 0.5 falls inside a step


def friction_reference(u, offset, gain):
    return np.sign(u) * (gain * np.abs(u) + offset)


def test_coulomb_viscous_friction_sampled():
    blocks = {"s": SAMPLED_SINE, "f": {"type": "CoulombViscousFriction", "offset": 0.5, "gain": 2.0},
              "default": {"type": "CoulombViscousFriction"}, "zero": {"type": "Constant", "value": 0.0},
              "f0": {"type": "CoulombViscousFriction", "offset": 0.5}}
    res = _run(blocks, ["s.out -> f.in", "s.out -> default.in", "zero.out -> f0.in"],
               ["s.out", "f.out", "default.out", "f0.out"], stop=4.0)
    u = res["s.out"]
    np.testing.assert_array_equal(res["f.out"], friction_reference(u, 0.5, 2.0))
    # Simulink's default offsets [1, 3, 2, 0] make a 4-element output from the scalar input
    assert res["default.out"].shape == (len(u), 4)
    np.testing.assert_array_equal(res["default.out"], friction_reference(u[:, None], np.array([1.0, 3.0, 2.0, 0.0]),
                                                                         1.0))
    assert np.all(res["f0.out"] == 0.0)                 # no friction at rest


def test_coulomb_viscous_friction_continuous_switches_at_the_zero_crossings():
    """u = 2 sin(2 t): the integral of sign(u) (2 |u| + 0.5) over [0, 4] is 2 (1 - cos 8) + 0.5 (4 - pi)."""
    blocks = {"s": {"type": "Sine", "amplitude": 2.0, "frequency": 2.0},
              "f": {"type": "CoulombViscousFriction", "offset": 0.5, "gain": 2.0}, "i": {"type": "Integrator"}}
    res = _run(blocks, ["s.out -> f.in", "f.out -> i.in"], ["i.out"], stop=4.0, step=0.01)
    assert abs(res["i.out"][-1] - (2 * (1 - math.cos(8.0)) + 0.5 * (4 - math.pi))) < 1e-9
    times = [t for t, names in res.events if "f" in names]
    assert len(times) == 2 and abs(times[0] - math.pi / 2) < 1e-9 and abs(times[1] - math.pi) < 1e-9


def test_wrap_to_zero_sampled_and_at_the_threshold():
    blocks = {"r": {"type": "Ramp", "slope": 1.0, "initial": -1.0, "sample_time": DT},
              "w": {"type": "WrapToZero", "threshold": 1.5}, "default": {"type": "WrapToZero"},
              "big": {"type": "Constant", "value": 300.0}, "wb": {"type": "WrapToZero"}}
    res = _run(blocks, ["r.out -> w.in", "r.out -> default.in", "big.out -> wb.in"],
               ["r.out", "w.out", "default.out", "wb.out"], stop=4.0)
    u = res["r.out"]
    assert np.sum(u == 1.5) == 1
    np.testing.assert_array_equal(res["w.out"], np.where(u > 1.5, 0.0, u))     # at the threshold: u
    np.testing.assert_array_equal(res["default.out"], u)                      # below Simulink's 255
    assert np.all(res["wb.out"] == 0.0)


def test_wrap_to_zero_continuous_switches_at_the_located_crossings():
    """u = 2 sin(2 t), threshold 1.5: the integral over [0, 4] of u where u <= 1.5 (closed form)."""
    a = math.asin(0.75)
    above = [(a / 2, (math.pi - a) / 2), ((2 * math.pi + a) / 2, 4.0)]
    want = (1 - math.cos(8.0)) - sum(math.cos(2 * t1) - math.cos(2 * t2) for t1, t2 in above)
    blocks = {"s": {"type": "Sine", "amplitude": 2.0, "frequency": 2.0}, "w": {"type": "WrapToZero", "threshold": 1.5},
              "i": {"type": "Integrator"}}
    res = _run(blocks, ["s.out -> w.in", "w.out -> i.in"], ["i.out"], stop=4.0, step=0.01)
    assert abs(res["i.out"][-1] - want) < 1e-9
    times = [t for t, names in res.events if "w" in names]
    assert len(times) == 3
    for got, expected in zip(times, [above[0][0], above[0][1], above[1][0]]):
        assert abs(got - expected) < 1e-9


@pytest.mark.parametrize("block, match", [
    ({"type": "Backlash", "width": -1.0}, "'width': expected a deadband width >= 0"),
    ({"type": "Backlash", "initial": [[1.0]]}, "'initial': expected a number or a vector"),
    ({"type": "CoulombViscousFriction", "offset": "x"}, "'offset'"),
    ({"type": "CoulombViscousFriction", "gain": [1, 2]}, "'gain'"),
    ({"type": "WrapToZero", "threshold": "high"}, "'threshold'"),
])
def test_discontinuity_bad_parameters_name_the_parameter(block, match):
    with pytest.raises(ParameterError, match=match):
        simulate({"diagram": "bad", "solver": {"method": "rk4", "step": 0.1, "stop": 0.1},
                  "blocks": {"c": {"type": "Constant", "value": 1.0}, "b": block},
                  "connections": ["c.out -> b.in"], "log": []})
