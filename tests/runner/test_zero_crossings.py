"""Zero crossings located where they happen, in both tiers: each event against its closed-form time,
for every solver, several step sizes and offsets within the step; the tiers equal bit for bit (times, signals,
events); the state after the event what the block's semantics say.

References are analytic: a limited integrator of a constant reaches its limit at U / c, of a ramp at
sqrt(2 U / a), of cos(t) at asin(U); a ball dropped from h0 lands at sqrt(2 h0 / g) and then every
2 e^k v1 / g later. Runge-Kutta methods integrate a polynomial of degree below their order exactly, so for the
ramps and the parabola the only error left is the location's, which must be within ``zero_crossing_tol``."""
from __future__ import annotations

import math

import numpy as np
import pytest

from quadflow.runner import ccompile
from quadflow.runner.api import simulate

needs_cc = pytest.mark.skipif(ccompile.find_compiler() is None, reason="no C compiler")
pytestmark = [pytest.mark.usefixtures("plan_form"), pytest.mark.both_tiers]

FIXED = ["euler", "heun", "midpoint", "ralston", "rk3", "rk4", "rk38"]
VARIABLE = ["dopri5", "bs23"]
ORDER = {"euler": 1, "heun": 2, "midpoint": 2, "ralston": 2, "rk3": 3, "rk4": 4, "rk38": 4, "dopri5": 5, "bs23": 3}
TOL = 1e-10


def limited(method: str, step: float, source: dict, upper: float, lower: float = -1e9, stop: float = 1.0,
            extra: str = "") -> dict:
    solver = {"method": method, "stop": stop}
    if method in FIXED:
        solver["step"] = step
    else:
        solver.update(max_step=step, rtol=1e-10, atol=1e-12)
    if extra:
        solver["zero_crossing_tol"] = float(extra)
    return {"diagram": "limited", "solver": solver,
            "blocks": {"src": source, "int": {"type": "Integrator", "upper": upper, "lower": lower}},
            "connections": ["src.out -> int.in"], "log": ["int.out", "src.out"]}


def both(diagram: dict):
    """The run in each tier, checked equal bit for bit (logged times, signals, events)."""
    a = simulate(diagram, engine="interpreted")
    if ccompile.find_compiler() is None:
        return a
    b = simulate(diagram, engine="compiled")
    assert np.array_equal(a.time, b.time)
    for label in a.labels:
        assert np.array_equal(a[label], b[label]), label
    assert a.events == b.events
    return a


CASES = [(m, h, off) for m in FIXED + VARIABLE for h in (0.01, 1 / 64) for off in (0.1, 0.5, 0.93)]


@pytest.mark.parametrize("method, step, offset", CASES)
def test_a_constant_reaches_the_upper_limit_at_its_time(method, step, offset):
    c = 2.0
    t_hit = (37 + offset) * step if method in FIXED else 0.4 + offset * 0.01     # `offset` into a step
    upper = c * t_hit
    res = both(limited(method, step, {"type": "Constant", "value": c}, upper))
    assert len(res.events) == 1 and res.events[0][1] == ["int"]
    t_ev = res.events[0][0]
    assert 0.0 <= t_ev - t_hit <= TOL + 4 * math.ulp(t_hit)          # after the crossing, within the tolerance
    y, t = res["int.out"], res.time
    assert np.all(y[t >= t_ev] == upper)                               # held exactly at the limit from then on
    before = t < t_hit
    assert np.allclose(y[before], c * t[before], rtol=0, atol=1e-12)


@pytest.mark.parametrize("method", FIXED + VARIABLE)
@pytest.mark.parametrize("step", [0.01, 0.003])
def test_a_ramp_reaches_the_lower_limit_at_its_time(method, step):
    a, lower = -3.0, -0.2                                              # x = a t^2 / 2 reaches lower at sqrt(2 lower / a)
    t_hit = math.sqrt(2 * lower / a)
    res = both(limited(method, step, {"type": "Ramp", "slope": a}, upper=1e9, lower=lower))
    t_ev = res.events[0][0]
    if ORDER[method] >= 2:                                             # exact on a parabola: only the location's error
        assert 0.0 <= t_ev - t_hit <= TOL + 4 * math.ulp(t_hit)
    else:                                                              # Euler lags: its own error, O(h)
        assert abs(t_ev - t_hit) <= 2 * step
    y, t = res["int.out"], res.time
    assert np.all(y[t >= t_ev] == lower)


@pytest.mark.parametrize("method", ["rk4", "rk38", "dopri5"])
def test_held_at_the_limit_then_released_when_the_input_turns(method):
    """u = cos t, x = sin t up to 0.5 (at asin 0.5 = pi/6), held while cos t > 0, released at pi/2 where
    u turns inward: then x = 0.5 + sin t - 1."""
    d = limited(method, 0.001, {"type": "Sine", "amplitude": 1, "frequency": 1.0, "phase": math.pi / 2},
                upper=0.5, stop=3.0)
    res = both(d)
    (t_ev, _), (t_free, _) = res.events                               # the hit, then the release
    assert abs(t_ev - math.pi / 6) <= 1e-9 and abs(t_free - math.pi / 2) <= 1e-9
    y, t = res["int.out"], res.time
    held = (t >= t_ev) & (t <= math.pi / 2)
    assert np.all(y[held] == 0.5)
    after = t > math.pi / 2 + 0.01
    assert np.allclose(y[after], 0.5 + np.sin(t[after]) - 1.0, atol=1e-9)


def test_each_element_of_a_vector_integrator_is_located():
    d = {"diagram": "vec", "solver": {"method": "rk4", "step": 0.01, "stop": 1},
         "blocks": {"src": {"type": "Constant", "value": [1.0, -2.0, 0.5]},
                    "int": {"type": "Integrator", "initial": [0, 0, 0], "upper": 0.3333, "lower": -0.7777}},
         "connections": ["src.out -> int.in"], "log": ["int.out"]}
    res = both(d)
    times = [t for t, _ in res.events]
    want = [0.3333, 0.7777 / 2, 0.3333 / 0.5]
    assert len(times) == 3 and all(0 <= t - w <= TOL + 1e-15 for t, w in zip(sorted(times), sorted(want)))
    assert [names for _, names in res.events] == [["int"]] * 3
    y, t = res["int.out"], res.time
    assert list(y[-1]) == [0.3333, -0.7777, 0.3333]
    assert np.allclose(y[t < 0.3, 2], 0.5 * t[t < 0.3], atol=1e-12)


@pytest.mark.parametrize("tol", [1e-3, 1e-6, 1e-12])
def test_the_tolerance_is_the_solvers_setting_and_bounds_the_location(tol):
    t_hit = 0.5 + 0.0037
    res = both(limited("rk4", 0.01, {"type": "Constant", "value": 1.0}, t_hit, extra=repr(tol)))
    t_ev = res.events[0][0]
    assert 0.0 <= t_ev - t_hit <= tol + 4 * math.ulp(t_hit)
    assert res.plan.solver.describe()["zero_crossing_tol"] == tol


def test_the_integrator_case_of_the_issue():
    """A constant 1 into an Integrator with upper 0.503 (RK4, h = 0.01 s): the event at 0.503 s (it was
    0.5036 s, the crossing searched on stages clamped at the limit) and the output 0.503 from then on."""
    res = both(limited("rk4", 0.01, {"type": "Constant", "value": 1.0}, 0.503))
    (t_ev, names), = res.events
    assert names == ["int"] and abs(t_ev - 0.503) <= TOL
    y = res["int.out"]
    assert np.all(y[res.time >= 0.51] == 0.503)


def test_a_bouncing_ball_bounces_at_its_analytic_times(write):
    """The user block of tests/runner/data (Python, interpreted): z'' = -g from h0, v -> -e v at z = 0."""
    from pathlib import Path
    ball = Path(__file__).parent / "data" / "ball.yaml"
    g, e, h0 = 9.81, 0.8, 10.0
    res = simulate(ball, engine="interpreted")
    t1 = math.sqrt(2 * h0 / g)
    v = g * t1
    want = [t1]
    while want[-1] < 8.0:
        v *= e
        want.append(want[-1] + 2 * v / g)
    want = [t for t in want if t <= 8.0]
    got = [t for t, _ in res.events]
    assert len(got) == len(want)
    for k, (a, b) in enumerate(zip(got, want)):          # exact integration of the parabola, errors add up
        assert abs(a - b) <= (k + 1) * (TOL + 1e-14), (k, a, b)
