"""PID edge cases that the mutation run of blocks/control/pid.py (bench/mutation.py, docs/testing.md) left
untested: clamping anti-windup at an output exactly on a limit, and below the lower limit with a small positive
integrator input. Step sizes, gains and inputs are dyadic, so every value is exact and the comparisons at
equality happen as written; each run is checked against a recursion written here from the PID equations (and
the hand-worked numbers in the docstrings), never against the module's own output."""
from __future__ import annotations

import numpy as np
import pytest

from quadflow import simulate
from quadflow.blocks.core.errors import QuadflowError

T = 0.25        # the step (discrete: the sample period; continuous: the Euler step), exact in binary


def run(pid: str, e0: float, e1: float, switch: float, stop: float):
    """e = e0 until t = switch, then e1 (ref a discrete Step at the step T, meas 0), logged every step."""
    text = f"""
diagram: pid_edge
solver: {{method: euler, step: {T}, stop: {stop}}}
blocks:
  ref: {{type: Step, time: {switch}, initial: {e0}, final: {e1}, sample_time: {T}}}
  meas: {{type: Constant, value: 0.0}}
  pid: {pid}
connections: [ref.out -> pid.ref, meas.out -> pid.meas]
log: [pid.out]
"""
    return simulate(text)


def clamping_reference(kp, ki, lo, hi, x0, errors):
    """Outputs of a PID with clamping anti-windup integrated by forward Euler at the step T: out_k = sat(u_k),
    u_k = kp e_k + x_k; the integrator input ki e_k is zeroed when u_k > hi and it is positive, or u_k < lo and it
    is negative (strict: an output on the limit is not saturated); x_{k+1} = x_k + T (that input). The discrete
    PID with the forward integrator and the continuous PID under Euler steps both follow it."""
    x, out = x0, []
    for e in errors:
        u = kp * e + x
        di = ki * e
        if (u > hi and di > 0.0) or (u < lo and di < 0.0):
            di = 0.0
        out.append(min(max(u, lo), hi))
        x = x + T * di
    return np.array(out)


TIMES = {"discrete": f"sample_time: {T}", "continuous": "sample_time: 0"}


@pytest.mark.parametrize("time", ["discrete", "continuous"])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_clamping_integrates_while_the_output_is_exactly_on_the_limit(time, sign):
    """kp = 0, ki = 1, e = 1 until t = 1 then -1, limits [-0.5, 0.5], clamping, T = 0.25 (sign -1: everything
    mirrored onto the lower limit). The integrator climbs 0, 0.25, 0.5: at t = 0.5 the output is exactly the
    limit 0.5, not above it, so the step still integrates (x = 0.75), and only then is clamped; when e turns
    negative at t = 1 the integrator comes down from 0.75: out = 0, .25, .5, .5, .5, .5, .25, 0, -.25.
    Clamping already at u == hi would hold x at 0.5 and bring the output down one step earlier."""
    pid = f"{{type: PID, kp: 0, ki: 1, limits: [-0.5, 0.5], anti_windup: clamping, {TIMES[time]}}}"
    res = run(pid, sign, -sign, switch=1.0, stop=2.0)
    k = np.round(res.time / T).astype(int)
    assert np.array_equal(res.time, k * T) and len(k) == 9
    errors = np.where(k * T < 1.0, sign, -sign)
    want = clamping_reference(0.0, 1.0, -0.5, 0.5, 0.0, errors)
    assert np.array_equal(want, sign * np.array([0, .25, .5, .5, .5, .5, .25, 0, -.25]))    # the hand-worked run
    assert np.array_equal(res["pid.out"], want)


@pytest.mark.parametrize("time", ["discrete", "continuous"])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_clamping_lets_a_small_input_integrate_out_of_saturation(time, sign):
    """Below the lower limit, clamping stops only a negative integrator input: with ki e = 0.5 (kp = 0, ki = 0.5,
    e = 1) and the integrator starting at -1 under limits [-0.5, 0.5], x = -1 + 0.5 t climbs out, and the output
    leaves the limit after t = 1: out = -.5 (t <= 1), -.375, -.25, -.125, 0 at t = 2 (sign -1: mirrored, the
    upper limit). An input between 0 and 1 counted as pushing outward would hold the output at the limit."""
    pid = (f"{{type: PID, kp: 0, ki: 0.5, limits: [-0.5, 0.5], anti_windup: clamping, "
           f"initial_integrator: {-sign}, {TIMES[time]}}}")
    res = run(pid, sign, sign, switch=10.0, stop=2.0)
    k = np.round(res.time / T).astype(int)
    assert np.array_equal(res.time, k * T) and len(k) == 9
    want = clamping_reference(0.0, 0.5, -0.5, 0.5, -sign, np.full(len(k), sign))
    assert np.array_equal(want, sign * np.array([-.5, -.5, -.5, -.5, -.5, -.375, -.25, -.125, 0]))
    assert np.array_equal(res["pid.out"], want)


def limited_integrator_reference(kp, ki, ilo, ihi, errors):
    """Outputs of a continuous PID whose integral term x is bounded to [ilo, ihi], under Euler steps of T:
    out_k = kp e_k + x_k, the integrator input ki e_k stopped at a limit it pushes past, and the state brought
    back onto the limit at every major step (x_{k+1} = clip(x_k + T ki e_k)), so that a step that overshoots
    the limit leaves the state on it, not beyond."""
    x, out = 0.0, []
    for e in errors:
        out.append(kp * e + x)
        di = ki * e
        if (x >= ihi and di > 0.0) or (x <= ilo and di < 0.0):
            di = 0.0
        x = min(max(x + T * di, ilo), ihi)
    return np.array(out)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_a_one_sided_integrator_limit_catches_an_euler_step_that_overshoots_it(sign):
    """Continuous PID, kp = 1, ki = 1, integrator_limits [-inf, 0.375] (sign -1: e mirrored, [-0.375, inf]),
    Euler steps of 0.25, e = 1 until t = 1 then -1. The integral 0, 0.25 steps to 0.5, past the limit: the major
    step puts it back on 0.375, where it is held; from t = 1 it comes down from 0.375: out = 1, 1.25, 1.375,
    1.375, -0.625, -0.875, -1.125, -1.375, -1.625. An integral left at 0.5 would come down from there (-0.75 at
    t = 1.25): the output's clamp of the I term hides the overshoot only while it is held. (RK4 at this step
    happens to land on the limit, which is why this takes Euler.)"""
    lim = "[-.inf, 0.375]" if sign > 0 else "[-0.375, .inf]"
    res = run(f"{{type: PID, kp: 1, ki: 1, integrator_limits: {lim}, sample_time: 0}}", sign, -sign,
              switch=1.0, stop=2.0)
    k = np.round(res.time / T).astype(int)
    assert np.array_equal(res.time, k * T) and len(k) == 9
    errors = np.where(k * T < 1.0, sign, -sign)
    ilo, ihi = (-np.inf, 0.375) if sign > 0 else (-0.375, np.inf)
    want = limited_integrator_reference(1.0, 1.0, ilo, ihi, errors)
    assert np.array_equal(want, sign * np.array([1, 1.25, 1.375, 1.375, -.625, -.875, -1.125, -1.375, -1.625]))
    assert np.array_equal(res["pid.out"], want)


@pytest.mark.parametrize("time", ["discrete", "continuous"])
def test_a_pid_given_no_gains_is_simulinks_default_pi(time):
    """Simulink's PID Controller defaults: P = 1, I = 1, D = 0, no offset, the integrator starting at 0. With e = 1
    and forward Euler steps of 0.25 that is out = e + int e = 1 + t exactly: 1, 1.25, 1.5, 1.75, 2 at t = 1."""
    res = run(f"{{type: PID, {TIMES[time]}}}", 1.0, 1.0, switch=10.0, stop=1.0)
    assert np.array_equal(res.time, T * np.arange(5))
    assert np.array_equal(res["pid.out"], 1.0 + res.time)


@pytest.mark.parametrize("time", ["discrete", "continuous"])
def test_a_slow_derivative_filter_below_one_per_second_is_accepted(time):
    """N need only be positive: n = 0.5 1/s (a slow filter) is a valid PID. kp = ki = 0, kd = 1, e = 1: the
    filtered derivative d = N (e - w), w' = d (forward Euler at 0.25: w <- w + 0.25 d), so out = d = 0.5, 0.4375,
    0.3828125, ... (w = 0, 0.125, 0.234375, ...)."""
    res = run(f"{{type: PID, kp: 0, ki: 0, kd: 1, n: 0.5, {TIMES[time]}}}", 1.0, 1.0, switch=10.0, stop=1.0)
    w, want = 0.0, []
    for _ in range(5):
        d = 0.5 * (1.0 - w)
        want.append(d)
        w += T * d
    assert want[:3] == [0.5, 0.4375, 0.3828125]
    assert np.array_equal(res.time, T * np.arange(5))
    assert np.array_equal(res["pid.out"], want)


def test_a_derivative_filter_coefficient_of_zero_is_refused():
    """N must be positive (exclusive minimum 0): n = 0 is refused, naming the parameter."""
    with pytest.raises(QuadflowError, match="'n'"):
        run("{type: PID, kp: 0, ki: 0, kd: 1, n: 0, sample_time: 0}", 1.0, 1.0, switch=10.0, stop=1.0)


@pytest.mark.parametrize("time", ["discrete", "continuous"])
def test_back_calculation_defaults_to_a_gain_of_one(time):
    """kb left out is kb = 1 (Simulink's default back-calculation coefficient). kp = 0, ki = 1, e = 1 until
    t = 1 then -1, limits [-0.5, 0.5], forward Euler at 0.25: x <- x + 0.25 (ki e + kb (sat(x) - x)), so x =
    0, .25, .5, .75, .9375 at t = 1 (kb = 0 would give 1), and the output comes off the limit at t = 1.5: .30859375."""
    res = run(f"{{type: PID, kp: 0, ki: 1, limits: [-0.5, 0.5], anti_windup: back_calculation, {TIMES[time]}}}",
              1.0, -1.0, switch=1.0, stop=2.0)
    k = np.round(res.time / T).astype(int)
    assert np.array_equal(res.time, k * T) and len(k) == 9
    x, want = 0.0, []
    for e in np.where(k * T < 1.0, 1.0, -1.0):
        us = min(max(x, -0.5), 0.5)
        want.append(us)
        x += T * (e + 1.0 * (us - x))
    assert want == [0, .25, .5, .5, .5, .5, .30859375, .05859375, -.19140625]     # x(1.25) = .578125, x(1.5) = .30859375
    assert np.array_equal(res["pid.out"], want)
