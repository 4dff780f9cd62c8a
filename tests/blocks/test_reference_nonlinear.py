"""Blocks with logic through the engine against references written here: the quantizer
(exact decimal rounding, halves away from zero), rate limiter, dead zone and relay (Simulink's definitions,
written as numpy recursions), the Plus and X mixers (section 5's matrices, switched in flight), ControlFrame
(scipy's rotations), the discrete integrator (Simulink's three methods with limits) and the discrete transfer
function (scipy.signal.lfilter).

The scripted inputs are sampled ramps on a binary grid (k/32: every value exact), so that the quantizer's
halves, the dead zone's edges and the relay's switching points are hit exactly, plus sines and pulses that
cross every threshold in both directions. The tests require the branches to have been visited. Agreement is
1e-12 (exact where the operation is exact); the autouse fixture of tests/conftest.py reruns each compilable
diagram in the compiled tier and requires the same bits (RateLimiter is Python-only: its diagrams run
interpreted only).
"""
from __future__ import annotations

import math
from decimal import ROUND_HALF_UP, Decimal

import numpy as np
import pytest
from scipy import signal
from scipy.spatial.transform import Rotation

from quadflow import simulate

DT = 1.0 / 32          # exact in binary: ramps sampled at k DT are exact multiples of 1/32


def _run(blocks, wires, log, stop, step=DT):
    res = simulate({"diagram": "logic_reference", "solver": {"method": "rk4", "step": step, "stop": stop},
                    "blocks": blocks, "connections": wires, "log": log})
    assert res.status == "completed"
    return res


# a triangle on the k/32 grid: -2.5 + t up to t = 5 (2.5), then down at -1 per s to -2.5 at t = 10
TRIANGLE = {
    "up": {"type": "Ramp", "slope": 1.0, "initial": -2.5, "sample_time": DT},
    "down": {"type": "Ramp", "slope": -2.0, "start_time": 5.0, "sample_time": DT},
    "tri": {"type": "Sum", "signs": "++"},
}
TRIANGLE_WIRES = ["up.out -> tri.in1", "down.out -> tri.in2"]


# ============================================================================ quantizer

def quantize_reference(u, q):
    """q round(u / q), the quotient rounded exactly (Decimal holds the float exactly), halves away from 0."""
    out = np.empty(np.shape(u))
    flat = out.reshape(-1)
    for i, v in enumerate(np.asarray(u, dtype=float).reshape(-1)):
        n = Decimal(float(v) / q).quantize(Decimal(1), rounding=ROUND_HALF_UP)   # HALF_UP: away from zero
        flat[i] = q * float(n)
    return out


def test_quantizer_matches_exact_rounding():
    blocks = dict(TRIANGLE)
    blocks.update({
        "sine": {"type": "Sine", "amplitude": 3.7, "frequency": 1.3, "sample_time": DT},
        "vec": {"type": "Mux", "inputs": 2},
        "q_quarter": {"type": "Quantizer", "interval": 0.25},
        "q_throttle": {"type": "Quantizer", "interval": 0.1},       # the motors' 0.1 % (reference model s. 3)
        "q_vector": {"type": "Quantizer", "interval": 0.5},
        "q_sine": {"type": "Quantizer", "interval": 0.3},
    })
    wires = TRIANGLE_WIRES + ["tri.out -> q_quarter.in", "tri.out -> q_throttle.in", "tri.out -> vec.in1",
                              "sine.out -> vec.in2", "vec.out -> q_vector.in", "sine.out -> q_sine.in"]
    res = _run(blocks, wires, ["tri.out", "sine.out", "vec.out", "q_quarter.out", "q_throttle.out",
                               "q_vector.out", "q_sine.out"], stop=10.0)
    tri, sine = res["tri.out"], res["sine.out"]
    assert tri[0] == -2.5 and tri[160] == 2.5 and tri[-1] == -2.5
    for name, u, q in (("q_quarter", tri, 0.25), ("q_throttle", tri, 0.1), ("q_vector", res["vec.out"], 0.5),
                       ("q_sine", sine, 0.3)):
        np.testing.assert_array_equal(res[f"{name}.out"], quantize_reference(u, q), err_msg=name)
    # exact halves were met on both sides of zero (u/q = k + 1/2 exactly) and rounded away from zero
    halves = np.abs(tri / 0.25 - np.round(tri / 0.25)) == 0.5
    assert np.sum(halves & (tri > 0)) >= 10 and np.sum(halves & (tri < 0)) >= 10
    got = res["q_quarter.out"][halves]
    np.testing.assert_array_equal(np.abs(got), np.abs(tri[halves]) + 0.125)


# ============================================================================ dead zone

def dead_zone_reference(u, lower, upper):
    return np.where(u > upper, u - upper, np.where(u < lower, u - lower, 0.0))


def test_dead_zone_matches_its_definition_on_both_sides():
    blocks = dict(TRIANGLE)
    blocks.update({
        "sine": {"type": "Sine", "amplitude": 2.0, "frequency": 2.2, "sample_time": DT},
        "vec": {"type": "Mux", "inputs": 2},
        "dz": {"type": "DeadZone", "lower": -0.5, "upper": 0.75},
        "dz_vec": {"type": "DeadZone", "lower": -1.25, "upper": 0.25},
        "dz_point": {"type": "DeadZone", "lower": 0.5, "upper": 0.5},
    })
    wires = TRIANGLE_WIRES + ["tri.out -> dz.in", "tri.out -> vec.in1", "sine.out -> vec.in2", "vec.out -> dz_vec.in",
                              "tri.out -> dz_point.in"]
    res = _run(blocks, wires, ["tri.out", "vec.out", "dz.out", "dz_vec.out", "dz_point.out"], stop=10.0)
    tri = res["tri.out"]
    np.testing.assert_array_equal(res["dz.out"], dead_zone_reference(tri, -0.5, 0.75))
    np.testing.assert_array_equal(res["dz_vec.out"], dead_zone_reference(res["vec.out"], -1.25, 0.25))
    np.testing.assert_array_equal(res["dz_point.out"], dead_zone_reference(tri, 0.5, 0.5))
    # every region visited, the edges themselves included (they give 0)
    assert np.sum(tri == -0.5) == 2 and np.sum(tri == 0.75) == 2
    assert np.sum(tri > 0.75) > 50 and np.sum(tri < -0.5) > 50 and np.sum((tri > -0.5) & (tri < 0.75)) > 50


# ============================================================================ relay

def relay_reference(u, on_point, off_point, on_value, off_value, initial_on=False):
    """Simulink's relay: on when u >= on_point, off when u <= off_point, else as before."""
    on = np.zeros(np.shape(u), dtype=bool)
    state = np.broadcast_to(np.asarray(initial_on, dtype=bool), np.shape(u)[1:]).copy()
    switches = 0
    for k in range(len(u)):
        new = np.where(u[k] >= on_point, True, np.where(u[k] <= off_point, False, state))
        switches += int(np.sum(new != state))
        state = new
        on[k] = state
    return np.where(on, on_value, off_value), switches


def test_relay_hysteresis_both_ways():
    blocks = dict(TRIANGLE)
    blocks.update({
        "sine": {"type": "Sine", "amplitude": 1.5, "frequency": 3.0, "phase": 0.2, "sample_time": DT},
        "vec": {"type": "Mux", "inputs": 2},
        "relay": {"type": "Relay", "on_point": 0.5, "off_point": -0.25, "on_value": 2.0, "off_value": -1.0},
        "relay_on": {"type": "Relay", "on_point": 1.0, "off_point": 0.0, "on_value": 1.0, "off_value": 0.0,
                     "initial_on": True},
        "relay_vec": {"type": "Relay", "on_point": 0.75, "off_point": -0.5, "on_value": 5.0, "off_value": 3.0},
        "relay_default": {"type": "Relay"},
    })
    wires = TRIANGLE_WIRES + ["tri.out -> relay.in", "sine.out -> relay_on.in", "tri.out -> vec.in1",
                              "sine.out -> vec.in2", "vec.out -> relay_vec.in", "sine.out -> relay_default.in"]
    res = _run(blocks, wires, ["tri.out", "sine.out", "vec.out", "relay.out", "relay_on.out", "relay_vec.out",
                               "relay_default.out"], stop=10.0)
    tri, sine = res["tri.out"], res["sine.out"]
    want, n = relay_reference(tri, 0.5, -0.25, 2.0, -1.0)
    np.testing.assert_array_equal(res["relay.out"], want)
    assert n == 2                                      # on at exactly 0.5 going up, off at exactly -0.25 down
    k_on, k_off = np.nonzero(np.diff(want))[0] + 1
    assert tri[k_on] == 0.5 and tri[k_off] == -0.25
    # between the points the relay holds: off on the way up, on on the way down
    mid = (tri > -0.25) & (tri < 0.5)
    t = res.time
    assert np.all(want[mid & (t < 5)] == -1.0) and np.all(want[mid & (t > 5)] == 2.0)
    want, n = relay_reference(sine, 1.0, 0.0, 1.0, 0.0, True)
    np.testing.assert_array_equal(res["relay_on.out"], want)
    assert n >= 8 and want[0] == 1.0 and sine[0] < 1.0          # initially on, held until the first off point
    want, n = relay_reference(res["vec.out"], 0.75, -0.5, 5.0, 3.0)
    np.testing.assert_array_equal(res["relay_vec.out"], want)
    assert n >= 10
    eps = 2.220446049250313e-16
    np.testing.assert_array_equal(res["relay_default.out"], relay_reference(sine, eps, eps, 1.0, 0.0)[0])


# ============================================================================ rate limiter

def rate_limiter_reference(u, t, rising, falling, initial=None, discrete_period=None):
    """Simulink's rate limiter: y = y_prev + clip(u - y_prev, falling h, rising h), h the time since the
    previous step (the sample period when discrete); the first output is ``initial`` limited over one period
    (discrete), ``initial`` itself (continuous), or u when no initial is given."""
    u = np.asarray(u, dtype=float)
    y = np.empty_like(u)
    prev = initial
    limited = {"up": 0, "down": 0}
    for k in range(len(u)):
        if prev is None:
            y[k] = u[k]
        elif discrete_period is None and k == 0:
            y[k] = prev
        else:
            h = discrete_period if discrete_period is not None else t[k] - t[k - 1]
            y[k] = np.clip(u[k], prev + falling * h, prev + rising * h)
            limited["up"] += int(np.sum(u[k] > prev + rising * h))
            limited["down"] += int(np.sum(u[k] < prev + falling * h))
        prev = y[k]
    return y, limited


def test_rate_limiter_discrete_and_continuous():
    blocks = {
        "sq": {"type": "Pulse", "amplitude": 2.0, "period": 2.0, "duty": 50, "delay": 0.5},
        "sine": {"type": "Sine", "amplitude": 0.6, "frequency": 2.0},
        "u": {"type": "Sum", "signs": "++"},
        "ud": {"type": "ZeroOrderHold", "sample_time": 0.05},
        "vec": {"type": "Mux", "inputs": 2},
        "rl_d": {"type": "RateLimiter", "rising": 3.0, "falling": -1.5, "initial": 1.0, "sample_time": 0.05},
        "rl_d_noinit": {"type": "RateLimiter", "rising": 2.0, "falling": -4.0, "sample_time": 0.05},
        "rl_c": {"type": "RateLimiter", "rising": 2.5, "falling": -1.0, "initial": -0.5, "sample_time": 0},
        "rl_vec": {"type": "RateLimiter", "rising": 1.0, "falling": -3.0, "initial": [0.5, -0.5],
                   "sample_time": 0.05},
    }
    wires = ["sq.out -> u.in1", "sine.out -> u.in2", "u.out -> ud.in", "ud.out -> rl_d.in", "ud.out -> rl_d_noinit.in",
             "u.out -> rl_c.in", "ud.out -> vec.in1", "sine.out -> vec.in2", "vec.out -> rl_vec.in"]
    log = ["u.out", "ud.out", "vec.out", "rl_d.out", "rl_d_noinit.out", "rl_c.out", "rl_vec.out"]
    res = _run(blocks, wires, log, stop=6.0, step=0.01)
    t = res.time
    hits = np.isclose(t / 0.05, np.round(t / 0.05), rtol=0, atol=1e-9)
    assert np.sum(hits) == 121
    for name, kw in (("rl_d", dict(rising=3.0, falling=-1.5, initial=1.0)),
                     ("rl_d_noinit", dict(rising=2.0, falling=-4.0))):
        want, limited = rate_limiter_reference(res["ud.out"][hits], t[hits], discrete_period=0.05, **kw)
        np.testing.assert_allclose(res[f"{name}.out"][hits], want, rtol=0, atol=1e-12, err_msg=name)
        assert limited["up"] >= 10 and limited["down"] >= 10, limited
        # held between the hits
        np.testing.assert_array_equal(res[f"{name}.out"], np.repeat(res[f"{name}.out"][hits], 5)[:len(t)])
    want, limited = rate_limiter_reference(res["u.out"], t, 2.5, -1.0, initial=-0.5)
    np.testing.assert_allclose(res["rl_c.out"], want, rtol=0, atol=1e-12)
    assert limited["up"] >= 20 and limited["down"] >= 20, limited
    want, limited = rate_limiter_reference(res["vec.out"][hits], t[hits], 1.0, -3.0, initial=np.array([0.5, -0.5]),
                                           discrete_period=0.05)
    np.testing.assert_allclose(res["rl_vec.out"][hits], want, rtol=0, atol=1e-12)
    assert limited["up"] >= 10 and limited["down"] >= 10, limited


# ============================================================================ mixers

PLUS = np.array([[1, 0, -1, -1], [1, 1, 0, 1], [1, 0, 1, -1], [1, -1, 0, 1]], dtype=float)   # section 5
X = np.array([[1, -1, -1, -1], [1, 1, -1, 1], [1, 1, 1, -1], [1, -1, 1, 1]], dtype=float)


def test_plus_and_x_mixers_switched_in_flight():
    """Throttles = M [Z, phi, theta, psi] with M section 5's Plus or X matrix, config switching through 0, 0.49
    (Plus), 0.5 and 0.99 (X)."""
    blocks = {
        "z": {"type": "Sine", "amplitude": 5.0, "frequency": 0.5, "bias": 38.87, "sample_time": DT},
        "phi": {"type": "Sine", "amplitude": 4.0, "frequency": 3.0, "sample_time": DT},
        "theta": {"type": "Sine", "amplitude": 3.0, "frequency": 2.3, "phase": 1.0, "sample_time": DT},
        "psi": {"type": "Sine", "amplitude": 2.0, "frequency": 1.7, "phase": 2.0, "sample_time": DT},
        "c1": {"type": "Pulse", "amplitude": 0.5, "period": 1.0, "duty": 50, "delay": 0.25, "sample_time": DT},
        "c2": {"type": "Pulse", "amplitude": 0.49, "period": 0.75, "duty": 50, "delay": 0.125, "sample_time": DT},
        "config": {"type": "Sum", "signs": "++"},
        "mix": {"type": "Mixer"},
        "plus": {"type": "Mixer"},
    }
    wires = ["c1.out -> config.in1", "c2.out -> config.in2", "config.out -> mix.config"]
    wires += [f"{s}.out -> {m}.{s}" for s in ("z", "phi", "theta", "psi") for m in ("mix", "plus")]
    log = ["z.out", "phi.out", "theta.out", "psi.out", "config.out", "mix.throttle", "plus.throttle"]
    res = _run(blocks, wires, log, stop=4.0)
    cmd = np.column_stack([res[f"{s}.out"] for s in ("z", "phi", "theta", "psi")])
    config = res["config.out"]
    assert {round(c, 2) for c in config} == {0.0, 0.49, 0.5, 0.99}
    want = np.where((config >= 0.5)[:, None], cmd @ X.T, cmd @ PLUS.T)
    np.testing.assert_allclose(res["mix.throttle"], want, rtol=1e-14, atol=1e-12)
    np.testing.assert_allclose(res["plus.throttle"], cmd @ PLUS.T, rtol=1e-14, atol=1e-12)
    # and the moments the throttles make (section 2 with throttle in place of w^2): X gives sqrt(2) d_x / d ...
    d, dx = 1.0, math.sin(math.pi / 4)
    w = res["plus.throttle"]
    L, M = d * (w[:, 1] - w[:, 3]), d * (w[:, 2] - w[:, 0])
    np.testing.assert_allclose(L, 2 * cmd[:, 1], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(M, 2 * cmd[:, 2], rtol=1e-12, atol=1e-12)
    wx = res["mix.throttle"][config >= 0.5]
    Lx = dx * (-wx[:, 0] + wx[:, 1] + wx[:, 2] - wx[:, 3])
    np.testing.assert_allclose(Lx / (2 * d), math.sqrt(2) * cmd[config >= 0.5, 1], rtol=1e-12, atol=1e-12)


def test_control_frame_against_scipy_rotations():
    """R_c = R_b Rz(alpha) (alpha 0, +-45 deg by airframe and config), its ZYX angles (scipy), yaw kept
    continuous with psi + alpha; rates Rz(alpha)' omega; psi_ref + alpha."""
    blocks = {
        "phi": {"type": "Sine", "amplitude": 0.9, "frequency": 1.1, "sample_time": DT},
        "theta": {"type": "Sine", "amplitude": 1.1, "frequency": 0.7, "phase": 0.4, "sample_time": DT},
        "psi": {"type": "Ramp", "slope": 2.0, "initial": -3.0, "sample_time": DT},
        "euler": {"type": "Mux", "inputs": 3},
        "p": {"type": "Sine", "amplitude": 1.0, "frequency": 2.0, "sample_time": DT},
        "q": {"type": "Sine", "amplitude": 2.0, "frequency": 1.0, "sample_time": DT},
        "r": {"type": "Sine", "amplitude": 0.5, "frequency": 3.0, "sample_time": DT},
        "rates": {"type": "Mux", "inputs": 3},
        "ref": {"type": "Sine", "amplitude": 0.2, "frequency": 1.0, "sample_time": DT},
        "config": {"type": "Pulse", "amplitude": 1.0, "period": 1.5, "duty": 50, "delay": 0.5, "sample_time": DT},
        "cf_plus": {"type": "ControlFrame", "airframe": "plus"},
        "cf_x": {"type": "ControlFrame", "airframe": "x"},
    }
    wires = ["phi.out -> euler.in1", "theta.out -> euler.in2", "psi.out -> euler.in3", "p.out -> rates.in1",
             "q.out -> rates.in2", "r.out -> rates.in3"]
    for c in ("cf_plus", "cf_x"):
        wires += [f"config.out -> {c}.config", f"euler.out -> {c}.euler", f"rates.out -> {c}.rates",
                  f"ref.out -> {c}.psi_ref"]
    log = ["euler.out", "rates.out", "ref.out", "config.out"] + [f"{c}.{p}" for c in ("cf_plus", "cf_x")
                                                                for p in ("euler_c", "rates_c", "psi_ref_c", "alpha")]
    res = _run(blocks, wires, log, stop=4.0)
    eul, om, config = res["euler.out"], res["rates.out"], res["config.out"]
    for name, airframe in (("cf_plus", "plus"), ("cf_x", "x")):
        x_on = config >= 0.5
        alpha = np.where(x_on, 0.0, -math.pi / 4) if airframe == "x" else np.where(x_on, math.pi / 4, 0.0)
        np.testing.assert_array_equal(res[f"{name}.alpha"], alpha)
        rb = Rotation.from_euler("ZYX", eul[:, ::-1])
        rc = rb * Rotation.from_euler("z", alpha.reshape(-1, 1))
        yaw, pitch, roll = rc.as_euler("ZYX").T
        base = eul[:, 2] + alpha
        yaw = base + np.mod(yaw - base + math.pi, 2 * math.pi) - math.pi
        want = np.column_stack([roll, pitch, yaw])
        np.testing.assert_allclose(res[f"{name}.euler_c"], want, rtol=0, atol=1e-12, err_msg=name)
        rates = Rotation.from_euler("z", alpha.reshape(-1, 1)).inv().apply(om)
        np.testing.assert_allclose(res[f"{name}.rates_c"], rates, rtol=0, atol=1e-12, err_msg=name)
        np.testing.assert_allclose(res[f"{name}.psi_ref_c"], res["ref.out"] + alpha, rtol=0, atol=1e-15)
    assert np.ptp(eul[:, 2]) > 7.0                  # the yaw went once around: the continuity was exercised


# ============================================================================ discrete integrator, transfer function

def discrete_integrator_reference(u, method, k, ts, initial, lower=-math.inf, upper=math.inf):
    """Simulink's Discrete-Time Integrator, y[0] = initial, then
    forward y[n] = y[n-1] + K T u[n-1]; backward y[n] = y[n-1] + K T u[n];
    trapezoidal y[n] = y[n-1] + K T (u[n] + u[n-1]) / 2; y clipped to [lower, upper]."""
    y = np.empty_like(np.asarray(u, dtype=float))
    y[0] = np.clip(initial, lower, upper)
    for n in range(1, len(u)):
        inc = {"forward": u[n - 1], "backward": u[n], "trapezoidal": (u[n] + u[n - 1]) / 2}[method]
        y[n] = np.clip(y[n - 1] + k * ts * inc, lower, upper)
    return y


def test_discrete_integrator_and_transfer_function():
    ts = 0.02
    blocks = {"u": {"type": "Sine", "amplitude": 3.0, "frequency": 2.0, "phase": 1.2, "sample_time": ts},
              "w": {"type": "Sine", "amplitude": 1.0, "frequency": 5.0, "sample_time": ts},
              "uv": {"type": "Mux", "inputs": 2}}
    wires = ["u.out -> uv.in1", "w.out -> uv.in2"]
    cases = {}
    for m in ("forward", "backward", "trapezoidal"):
        cases[f"di_{m}"] = dict(method=m, gain=2.0, initial=0.3)
        cases[f"di_{m}_lim"] = dict(method=m, gain=2.0, initial=0.3, lower=-1.0, upper=0.75)
        cases[f"di_{m}_vec"] = dict(method=m, gain=-1.5, initial=[0.1, -0.2], lower=-0.5, upper=0.6)
    for name, p in cases.items():
        blocks[name] = {"type": "DiscreteIntegrator", **p, "sample_time": ts}
        wires.append(f"{'uv' if name.endswith('vec') else 'u'}.out -> {name}.in")
    tfs = {"tf2": ([0.5, -0.2, 0.1], [1.0, -1.2, 0.5]), "tf_strict": ([1.0], [1.0, -0.5]),
           "tf3": ([0.0, 0.3, 0.1, -0.05], [2.0, -1.0, 0.3, 0.1])}
    for name, (num, den) in tfs.items():
        blocks[name] = {"type": "DiscreteTransferFunction", "num": num, "den": den, "sample_time": ts}
        wires.append(f"u.out -> {name}.in")
    res = _run(blocks, wires, ["u.out", "uv.out"] + [f"{n}.out" for n in list(cases) + list(tfs)], stop=4.0,
               step=ts)
    u, uv = res["u.out"], res["uv.out"]
    for name, p in cases.items():
        want = discrete_integrator_reference(uv if name.endswith("vec") else u, p["method"], p["gain"], ts,
                                             np.asarray(p["initial"]), p.get("lower", -math.inf),
                                             p.get("upper", math.inf))
        np.testing.assert_allclose(res[f"{name}.out"], want, rtol=1e-12, atol=1e-12, err_msg=name)
        if "lower" in p:
            assert np.sum(want == p["lower"]) > 5 and np.sum(want == p["upper"]) > 5, name
    for name, (num, den) in tfs.items():
        b, a = np.array(num, dtype=float), np.array(den, dtype=float)
        b = np.concatenate([np.zeros(len(a) - len(b)), b])            # descending powers of z -> of z^-1
        want = signal.lfilter(b / a[0], a / a[0], u)
        np.testing.assert_allclose(res[f"{name}.out"], want, rtol=1e-12, atol=1e-12, err_msg=name)
