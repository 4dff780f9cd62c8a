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

from quadflow.runner.compiled import ccompile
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


# ============================================================================ the switching blocks
# Each block is fed ramps (and constants) whose crossing time t_c is chosen `offset` into a step, and its output
# is integrated. A located crossing splits the step there and the block's branch changes exactly at t_c, so the
# integrand is a polynomial on each side of the event and a Runge-Kutta method of order p integrates it
# exactly where its degree is below p: the integral then equals its closed form to rounding, which a crossing
# searched late, a branch changed at the wrong instant or a stage that saw the wrong branch all break.

def ramp(slope: float, initial: float = 0.0) -> dict:
    return {"type": "Ramp", "slope": slope, "initial": initial}


def const(value: float) -> dict:
    return {"type": "Constant", "value": value}


def _piecewise(before, after):
    """A closed-form integral: before(t) up to t_c, after(t) from t_c on."""
    return lambda t_c: (lambda t: np.where(t < t_c, before(t, t_c), after(t, t_c)))


# name: (blocks with the block under test 'b' given t_c, wires, integral of b.out, the integrand's degree)
SWITCHING = {
    "saturation, upper": (
        lambda tc: {"src": ramp(2.0), "b": {"type": "Saturation", "upper": 2 * tc, "lower": -1.0}},
        ["src.out -> b.in"], _piecewise(lambda t, c: t * t, lambda t, c: c * c + 2 * c * (t - c)), 1),
    "saturation, lower": (
        lambda tc: {"src": ramp(-2.0), "b": {"type": "Saturation", "upper": 1.0, "lower": -2 * tc}},
        ["src.out -> b.in"], _piecewise(lambda t, c: -t * t, lambda t, c: -c * c - 2 * c * (t - c)), 1),
    "saturation, vector": (
        lambda tc: {"src": ramp(2.0), "b": {"type": "Saturation", "upper": [2 * tc, 9.0], "lower": -1.0},
                    "sel": {"type": "Selector", "indices": [0]}},
        ["src.out -> b.in", "b.out -> sel.in"], _piecewise(lambda t, c: t * t, lambda t, c: c * c + 2 * c * (t - c)),
        1),
    "dead zone": (
        lambda tc: {"src": ramp(2.0), "b": {"type": "DeadZone", "upper": 2 * tc, "lower": -1.0}},
        ["src.out -> b.in"], _piecewise(lambda t, c: 0 * t, lambda t, c: (t - c) ** 2), 1),
    "abs": (
        lambda tc: {"src": ramp(2.0, -2 * tc), "b": {"type": "Abs"}},
        ["src.out -> b.in"], _piecewise(lambda t, c: 2 * c * t - t * t, lambda t, c: c * c + (t - c) ** 2), 1),
    "sign": (
        lambda tc: {"src": ramp(2.0, -2 * tc), "b": {"type": "Sign"}},
        ["src.out -> b.in"], _piecewise(lambda t, c: -t, lambda t, c: t - 2 * c), 0),
    "switch, >=": (
        lambda tc: {"ctrl": ramp(1.0), "a": const(3.0), "c": const(-1.0),
                    "b": {"type": "Switch", "threshold": tc}},
        ["a.out -> b.in1", "ctrl.out -> b.ctrl", "c.out -> b.in3"],
        _piecewise(lambda t, c: -t, lambda t, c: -c + 3 * (t - c)), 0),
    "switch, > falling": (
        lambda tc: {"ctrl": ramp(-1.0, 2 * tc), "a": const(3.0), "c": const(-1.0),
                    "b": {"type": "Switch", "threshold": tc, "criterion": "u2 > threshold"}},
        ["a.out -> b.in1", "ctrl.out -> b.ctrl", "c.out -> b.in3"],
        _piecewise(lambda t, c: 3 * t, lambda t, c: 3 * c - (t - c)), 0),
    "max": (
        lambda tc: {"u1": ramp(2.0), "u2": const(2 * tc), "b": {"type": "MinMax", "function": "max", "inputs": 2}},
        ["u1.out -> b.in1", "u2.out -> b.in2"],
        _piecewise(lambda t, c: 2 * c * t, lambda t, c: 2 * c * c + t * t - c * c), 1),
    "min of a vector's elements": (
        lambda tc: {"u1": ramp(-2.0), "u2": const(-2 * tc), "v": {"type": "Mux", "inputs": 2},
                    "b": {"type": "MinMax", "function": "min"}},
        ["u1.out -> v.in1", "u2.out -> v.in2", "v.out -> b.in1"],
        _piecewise(lambda t, c: -2 * c * t, lambda t, c: -2 * c * c - (t * t - c * c)), 1),
    "relay": (
        lambda tc: {"src": ramp(2.0), "b": {"type": "Relay", "on_point": 2 * tc, "off_point": -5.0,
                                             "on_value": 4.0, "off_value": -1.0}},
        ["src.out -> b.in"], _piecewise(lambda t, c: -t, lambda t, c: -c + 4 * (t - c)), 0),
}
STEPS = [(0.01, 0.1), (0.01, 0.93), (1 / 64, 0.5)]


def switching(name: str, method: str, step: float, t_c: float, stop: float = 1.0):
    make, wires, _integral, _degree = SWITCHING[name]
    blocks = make(t_c)
    out = "sel.out" if "sel" in blocks else "b.out"
    blocks["int"] = {"type": "Integrator"}
    solver = {"method": method, "stop": stop}
    if method in FIXED:
        solver["step"] = step
    else:
        solver.update(max_step=step, rtol=1e-10, atol=1e-12)
    return {"diagram": "switching", "solver": solver, "blocks": blocks,
            "connections": wires + [f"{out} -> int.in"], "log": ["b.out", "int.out"]}


@pytest.mark.parametrize("name", list(SWITCHING))
@pytest.mark.parametrize("method", FIXED + VARIABLE)
@pytest.mark.parametrize("step, offset", STEPS)
def test_a_switching_block_switches_at_its_crossing_time(name, method, step, offset):
    t_c = (37 + offset) * step if method in FIXED else 0.4 + offset * 0.01
    res = both(switching(name, method, step, t_c))
    assert len(res.events) == 1 and res.events[0][1] == ["b"], res.events
    t_ev = res.events[0][0]
    assert 0.0 <= t_ev - t_c <= TOL + 4 * math.ulp(t_c)              # after the crossing, within the tolerance
    _make, _wires, integral, degree = SWITCHING[name]
    if ORDER[method] > degree:        # the integrand is a polynomial the method integrates exactly on each side
        want = integral(t_c)(res.time)
        # what is left: the located time's error times the jump of the integrand (at most a few units)
        assert np.allclose(res["int.out"], want, rtol=0, atol=8 * TOL + 1e-13), \
            np.max(np.abs(res["int.out"] - want))


@pytest.mark.parametrize("method", ["euler", "rk4", "dopri5"])
def test_without_zero_crossings_the_kink_is_integrated_across(method):
    """The same diagram with ``zero_crossing: false``: no event, and the integral misses the closed form by
    the step's share of the kink (what the modes remove; dopri5's error control shrinks its steps around the
    kink, so it ends only about 4e-10 off, against rounding with the crossing located)."""
    t_c = 37.5 * 0.01
    diagram = switching("saturation, upper", method, 0.01, t_c)
    diagram["blocks"]["b"]["zero_crossing"] = False
    res = both(diagram)
    assert res.events == []
    error = np.max(np.abs(res["int.out"] - SWITCHING["saturation, upper"][2](t_c)(res.time)))
    assert error > (1e-7 if method in FIXED else 1e-11)


@pytest.mark.parametrize("method", ["rk4", "bs23"])
def test_a_saturated_sine_enters_and_leaves_at_its_arcsine_times(method):
    """sin t into Saturation(upper = sin 0.7): held from 0.7 to pi - 0.7, both crossings located."""
    t_in = 0.7
    diagram = {"diagram": "sine", "solver": {"method": method, "stop": 3.0, "step": 0.01}
               if method in FIXED else {"method": method, "stop": 3.0, "max_step": 0.01, "rtol": 1e-9},
               "blocks": {"src": {"type": "Sine"}, "b": {"type": "Saturation", "upper": math.sin(t_in), "lower": -2}},
               "connections": ["src.out -> b.in"], "log": ["b.out", "src.out"]}
    res = both(diagram)
    times = [t for t, names in res.events]
    assert len(times) == 2
    for got, want in zip(times, [t_in, math.pi - t_in]):
        assert 0.0 <= got - want <= 2 * TOL
    t, y = res.time, res["b.out"]
    held = (t > times[0]) & (t < times[1])
    assert np.all(y[held] == math.sin(t_in)) and np.array_equal(y[~held], res["src.out"][~held])


@pytest.mark.parametrize("method", FIXED + VARIABLE)
@pytest.mark.parametrize("direction, slope", [("rising", 2.0), ("falling", -2.0), ("either", -2.0)])
def test_hit_crossing_marks_the_step_after_its_located_time(method, direction, slope):
    t_c = 37.4 * 0.01 if method in FIXED else 0.4037
    blocks = {"src": ramp(slope), "b": {"type": "HitCrossing", "offset": slope * t_c, "direction": direction},
              "int": {"type": "Integrator"}}
    diagram = switching("relay", method, 0.01, t_c)
    diagram.update(blocks=blocks, connections=["src.out -> b.in", "b.out -> int.in"])
    res = both(diagram)
    assert len(res.events) == 1 and 0.0 <= res.events[0][0] - t_c <= TOL + 4 * math.ulp(t_c)
    hits = res.time[res["b.out"] == 1.0]
    assert len(hits) == 1 and hits[0] >= res.events[0][0] and not np.any(res.time[(res.time > t_c)] < hits[0])
    assert np.all(res["int.out"] == 0.0)                                 # a hit has no duration


def test_a_wrong_direction_is_no_hit():
    blocks = {"src": ramp(2.0), "b": {"type": "HitCrossing", "offset": 0.5, "direction": "falling"},
              "int": {"type": "Integrator"}}
    diagram = switching("relay", "rk4", 0.01, 0.25)
    diagram.update(blocks=blocks, connections=["src.out -> b.in", "b.out -> int.in"])
    res = both(diagram)
    assert res.events == [] and np.all(res["b.out"] == 0.0)


def test_a_relay_switches_on_and_off_at_its_two_points():
    """sin t into a relay on at 0.5, off at -0.25: on at asin 0.5, off at pi + asin 0.25, on again at
    2 pi + asin 0.5; the output's integral is exact (constants on each side)."""
    diagram = {"diagram": "relay", "solver": {"method": "rk4", "stop": 7.0, "step": 0.01},
               "blocks": {"src": {"type": "Sine"}, "b": {"type": "Relay", "on_point": 0.5, "off_point": -0.25,
                                                          "on_value": 2.0, "off_value": -1.0},
                          "int": {"type": "Integrator"}},
               "connections": ["src.out -> b.in", "b.out -> int.in"], "log": ["b.out", "int.out"]}
    res = both(diagram)
    want = [math.asin(0.5), math.pi + math.asin(0.25), 2 * math.pi + math.asin(0.5)]
    got = [t for t, _ in res.events]
    assert len(got) == 3 and all(0.0 <= g - w <= 2 * TOL for g, w in zip(got, want))
    on, off, on2 = want
    exact = -on + 2.0 * (off - on) - (on2 - off) + 2.0 * (7.0 - on2)
    assert res["int.out"][-1] == pytest.approx(exact, abs=1e-8)


def test_discrete_and_constant_fed_blocks_have_no_modes():
    """Zero crossings exist only in continuous time: a sampled Saturation or one fed by a constant has no
    states and no events."""
    from quadflow.runner.api import compile as compile_plan
    diagram = {"diagram": "rates", "solver": {"method": "rk4", "step": 0.01, "stop": 1.0},
               "blocks": {"src": ramp(2.0), "zoh": {"type": "ZeroOrderHold", "sample_time": 0.1},
                          "sampled": {"type": "Saturation", "upper": 0.5}, "k": const(3.0),
                          "fixed": {"type": "Saturation", "upper": 0.5}, "cont": {"type": "Saturation", "upper": 0.5}},
               "connections": ["src.out -> zoh.in", "zoh.out -> sampled.in", "k.out -> fixed.in", "src.out -> cont.in"],
               "log": ["sampled.out", "fixed.out", "cont.out"]}
    plan = compile_plan(diagram)
    states = {pb.name: pb.block.num_states for pb in plan.blocks}
    assert states["sampled"] == 0 and states["fixed"] == 0 and states["cont"] == 1
    assert [plan.blocks[i].name for i in plan.zc_blocks] == ["cont"]


# ============================================================================ the reset integrator
@pytest.mark.parametrize("method", FIXED + VARIABLE)
@pytest.mark.parametrize("edge, slope", [("rising", 1.0), ("falling", -1.0), ("either", 1.0), ("either", -1.0)])
@pytest.mark.parametrize("limited", [False, True])
def test_an_integrator_resets_at_the_located_edge(method, edge, slope, limited):
    """A constant 1 integrated and reset (to 0) where a ramp reset input crosses 0 at t_c: the state is t
    before, t - t_c after (a constant integrand: exact for every method, up to the located time's error); the
    edge is taken once (not again at the next major step)."""
    t_c = 37.3 * 0.01 if method in FIXED else 0.4037
    integrator = {"type": "Integrator", "reset": edge}
    if limited:
        integrator["upper"] = 5.0
    diagram = switching("relay", method, 0.01, t_c)
    diagram.update(blocks={"one": const(1.0), "r": ramp(slope, -slope * t_c), "int": integrator},
                   connections=["one.out -> int.in", "r.out -> int.reset"], log=["int.out"])
    res = both(diagram)
    assert len(res.events) == 1 and 0.0 <= res.events[0][0] - t_c <= TOL + 4 * math.ulp(t_c)
    t, y = res.time, res["int.out"]
    assert np.allclose(y, np.where(t < t_c, t, t - t_c), rtol=0, atol=2 * TOL)


def test_a_sampled_reset_is_taken_at_its_sample_hit():
    """A reset input that changes at major steps only (a pulse sampled at 0.1 s) resets there, once per edge;
    as for every jump, the row of that major step still shows the value before it."""
    diagram = {"diagram": "sampled_reset", "solver": {"method": "rk4", "step": 0.01, "stop": 1.0},
               "blocks": {"one": const(1.0), "p": {"type": "Pulse", "period": 0.4, "duty": 50, "amplitude": 1.0,
                                                    "sample_time": 0.1},
                          "int": {"type": "Integrator", "reset": "rising"}},
               "connections": ["one.out -> int.in", "p.out -> int.reset"], "log": ["int.out", "p.out"]}
    res = both(diagram)
    t, y = res.time, res["int.out"]
    last_edge = np.where(t > 0.8 + 1e-12, 0.8, np.where(t > 0.4 + 1e-12, 0.4, 0.0))
    assert np.allclose(y, t - last_edge, rtol=0, atol=1e-12)
