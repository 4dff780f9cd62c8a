"""PID and PIDD2 through the engine against recursions written here from the equations.

Every configuration the blocks offer (parallel and ideal form; forward, backward and trapezoidal integrator and
derivative filter; derivative on the error or on the measured rate; no anti-windup, clamping, back-calculation;
integrator and integral limits; tracking by gain and exact; every reset mode; PIDD2's second derivative on the
rate and on the error) is run in one diagram through ``quadflow.simulate``, fed by scripted sources that
saturate the output at BOTH limits and let it leave them again, and each block's logged output is compared
with a reference recursion written below from Simulink's Discrete PID formulas (the module doc of
blocks/control/pid.py and reference model section 6), not from the kernels:

    u = sat(Kp e + I + D + ff + offset),  I = Ki F_I(z) e,  D = Kd N / (1 + N F_D(z)) e    (ideal: Ki, Kd x Kp)

F(z) forward T/(z-1), backward T z/(z-1), trapezoidal T/2 (z+1)/(z-1), each run as Simulink's discrete
integrator (state x, output y = x + (direct share) T u, x' = y + (rest) T u, both clipped to the limits).
The continuous controller is checked against the same equations as an ODE, integrated by a classical RK4
written here. Agreement is 1e-12; the autouse fixture of tests/conftest.py repeats each run in the compiled
tier and requires the same bits.

The reference flags which branches each configuration visited (saturated high and low, left each, clamping
active on each side, limits reached), and the tests require them: an input that never reaches a branch would
let a wrong branch pass.
"""
from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from quadflow import simulate

TS = 0.01
STOP = 6.0
INF = math.inf
METHODS = ("forward", "backward", "trapezoidal")
#: share of T by which each integrator method's output reads its current input (the rest enters the state)
DIRECT = {"forward": 0.0, "backward": 1.0, "trapezoidal": 0.5}
LIMITS = (-1.0, 1.5)

# ----------------------------------------------------------------------------------------- scripted sources
# ref: a slow cosine of 2.5 (its integral has zero mean, so even without anti-windup the integrator does not
# wind off to one side) that drives the output well past both limits and back twice in 6 s, with a square
# wave of +-0.3 on top; meas: noise (so the derivative filters have transients at every sample); rate: a
# noisy sine; ff: a fast small sine; track / tracking / rst: pulses that switch several times.
SOURCES = {
    "r_sine": {"type": "Sine", "amplitude": 2.5, "frequency": 2.0, "phase": math.pi / 2, "sample_time": TS},
    "r_bias": {"type": "Constant", "value": 0.3},
    "r_pulse": {"type": "Pulse", "amplitude": -0.6, "period": 0.9, "duty": 50, "delay": 0.25,
                "sample_time": TS},
    "ref": {"type": "Sum", "signs": "+++"},
    "meas": {"type": "RandomNumber", "variance": 0.04, "seed": 7, "sample_time": TS},
    "q_sine": {"type": "Sine", "amplitude": 1.2, "frequency": 3.1, "sample_time": TS},
    "q_noise": {"type": "RandomNumber", "variance": 0.25, "seed": 11, "sample_time": TS},
    "rate": {"type": "Sum", "signs": "++"},
    "ff": {"type": "Sine", "amplitude": 0.3, "frequency": 7.0, "phase": 1.0, "sample_time": TS},
    "track": {"type": "Sine", "amplitude": 0.9, "frequency": 1.3, "bias": 0.2, "sample_time": TS},
    "tracking": {"type": "Pulse", "amplitude": 1.0, "period": 1.1, "duty": 40, "delay": 0.5, "sample_time": TS},
    "rst": {"type": "Pulse", "amplitude": 1.0, "period": 1.3, "duty": 45, "delay": 0.8, "sample_time": TS},
}
SOURCE_WIRES = ["r_sine.out -> ref.in1", "r_bias.out -> ref.in2", "r_pulse.out -> ref.in3",
                "q_sine.out -> rate.in1", "q_noise.out -> rate.in2"]
SIGNALS = ("ref", "meas", "rate", "ff", "track", "tracking", "rst")


def _configurations():
    """name -> (block type, parameters): every form, method, derivative source and anti-windup mode."""
    cfgs = {}
    gains = {"kp": 0.8, "ki": 1.0, "kd": 0.05, "n": 40.0}
    for form, im, fm, aw, don in itertools.product(("parallel", "ideal"), METHODS, METHODS,
                                                   ("none", "clamping", "back_calculation"), ("error", "rate")):
        cfgs[f"pid_{form}_{im}_{fm}_{aw}_{don}"] = ("PID", dict(
            gains, form=form, integrator_method=im, filter_method=fm, anti_windup=aw, derivative_on=don,
            kb=5.0, limits=list(LIMITS), offset=0.2))
    for fm, aw, don in itertools.product(METHODS, ("none", "clamping", "back_calculation"), ("rate", "error")):
        cfgs[f"pidd2_{fm}_{aw}_{don}"] = ("PIDD2", dict(
            gains, kd2=0.002, form="parallel", integrator_method="trapezoidal", filter_method=fm, anti_windup=aw,
            derivative_on=don, kb=5.0, limits=list(LIMITS), integral_limits=[-0.04, 0.06]))
    for im, aw in itertools.product(METHODS, ("none", "clamping", "back_calculation")):
        cfgs[f"ilim_{im}_{aw}"] = ("PID", dict(
            gains, integrator_method=im, anti_windup=aw, kb=2.0, limits=list(LIMITS),
            integrator_limits=[-0.12, 0.1], initial_integrator=0.05))
        cfgs[f"glim_{im}_{aw}"] = ("PID", dict(
            gains, form="ideal", integrator_method=im, anti_windup=aw, kb=2.0, limits=list(LIMITS),
            integral_limits=[-0.15, 0.1], integrator_limits=[-1.0, 0.07]))
    for im, mode in itertools.product(METHODS, ("gain", "exact")):
        cfgs[f"track_{im}_{mode}"] = ("PID", dict(
            gains, integrator_method=im, tracking_mode=mode, kt=30.0, limits=list(LIMITS),
            anti_windup="back_calculation", kb=3.0))
    for im, rmode in itertools.product(METHODS, ("rising", "falling", "either", "level")):
        cfgs[f"reset_{im}_{rmode}"] = ("PIDD2", dict(
            gains, kd2=0.003, derivative_on="error", integrator_method=im, filter_method="trapezoidal",
            reset=rmode, initial_integrator=-0.15, limits=list(LIMITS), anti_windup="clamping"))
    return cfgs


CONFIGS = _configurations()


def _diagram(configs, sample_time=TS, solver=None):
    blocks = dict(SOURCES)
    wires = list(SOURCE_WIRES)
    for name, (kind, params) in configs.items():
        blocks[name] = {"type": kind, **params, "sample_time": sample_time}
        ports = ["ref.out -> {}.ref", "meas.out -> {}.meas", "ff.out -> {}.ff"]
        if params.get("derivative_on", "rate" if kind == "PIDD2" else "error") == "rate":
            ports.append("rate.out -> {}.rate")
        if params.get("tracking_mode", "off") != "off":
            ports += ["track.out -> {}.track", "tracking.out -> {}.tracking"]
        if params.get("reset", "none") != "none":
            ports.append("rst.out -> {}.reset")
        wires += [p.format(name) for p in ports]
    return {"diagram": "pid_reference",
            "solver": solver or {"method": "rk4", "step": TS, "stop": STOP},
            "blocks": blocks, "connections": wires,
            "log": [f"{s}.out" for s in SIGNALS] + [f"{n}.out" for n in configs]}


# ----------------------------------------------------------------------------------------- the references

def fires(mode, prev, now):
    """Simulink's reset triggers: rising (<= 0 to > 0), falling (> 0 to <= 0), either, level (> 0)."""
    rise = prev <= 0.0 < now
    fall = prev > 0.0 >= now
    return {"rising": rise, "falling": fall, "either": rise or fall, "level": now > 0.0}[mode]


class FilteredDerivative:
    """d = N / (1 + N F(z)) v, i.e. d[k] = N (v[k] - w[k]) with w = F(z) d, solved for d[k] per method:

    forward      w[k] = w[k-1] + T d[k-1]
    backward     w[k] = w[k-1] + T d[k]               -> d[k] = N (v - w[k-1]) / (1 + N T)
    trapezoidal  w[k] = w[k-1] + T/2 (d[k] + d[k-1])  -> d[k] = N (v - w[k-1] - T/2 d[k-1]) / (1 + N T/2)
    """

    def __init__(self, n, method, ts):
        self.n, self.method, self.ts = n, method, ts
        self.reset()

    def reset(self):
        self.w = 0.0
        self.d = 0.0

    def __call__(self, v):
        n, ts = self.n, self.ts
        if self.method == "forward":
            w = self.w + ts * self.d
            d = n * (v - w)
        elif self.method == "backward":
            d = n * (v - self.w) / (1.0 + n * ts)
            w = self.w + ts * d
        else:
            d = n * (v - self.w - 0.5 * ts * self.d) / (1.0 + 0.5 * n * ts)
            w = self.w + 0.5 * ts * (d + self.d)
        self.w, self.d = w, d
        return d


def _bounds(kind, p):
    """The bounds on the integral term: integrator_limits, intersected with Ki x integral_limits."""
    k = p["kp"] if p.get("form") == "ideal" else 1.0
    ki = k * p["ki"]
    ilo, ihi = p.get("integrator_limits", (-INF, INF))
    glo, ghi = p.get("integral_limits", (-10.0, 10.0) if kind == "PIDD2" else (-INF, INF))
    a, b = sorted((ki * glo, ki * ghi))
    return max(ilo, a), min(ihi, b)


def discrete_pid_reference(kind, p, sig, ts=TS):
    """The discrete PID(D2)'s output sequence and the branches it visited."""
    k = p["kp"] if p.get("form") == "ideal" else 1.0
    kp, ki, kd, kd2 = p["kp"], k * p["ki"], k * p.get("kd", 0.0), k * p.get("kd2", 0.0)
    lo, hi = p["limits"]
    ilo, ihi = _bounds(kind, p)
    clip = lambda v: min(max(v, ilo), ihi)              # noqa: E731
    c_now = DIRECT[p.get("integrator_method", "forward")]
    aw = p.get("anti_windup", "none")
    on_rate = p.get("derivative_on", "rate" if kind == "PIDD2" else "error") == "rate"
    track_mode = p.get("tracking_mode", "off")
    reset_mode = p.get("reset", "none")
    i0 = p.get("initial_integrator", 0.0)
    f1 = FilteredDerivative(p["n"], p.get("filter_method", "forward"), ts)
    f2 = FilteredDerivative(p["n"], p.get("filter_method", "forward"), ts)
    x = i0                                   # the integrator's state (its output = x + c_now T input)
    prev_rst = 0.0
    out = np.empty(len(sig["ref"]))
    seen = {"high": 0, "low": 0, "left high": 0, "left low": 0, "clamp high": 0, "clamp low": 0,
            "I at upper": 0, "I at lower": 0, "resets": 0}
    state = "in"
    for j in range(len(out)):
        e = sig["ref"][j] - sig["meas"][j]
        if reset_mode != "none":
            if fires(reset_mode, prev_rst, sig["rst"][j]):
                x = i0
                f1.reset()
                f2.reset()
                seen["resets"] += 1
            prev_rst = sig["rst"][j]
        if on_rate:
            dterm = -kd * sig["rate"][j] - (kd2 * f2(sig["rate"][j]) if kd2 else 0.0)
        elif kd or kd2:
            d1 = f1(e)
            dterm = kd * d1 + (kd2 * f2(d1) if kd2 else 0.0)
        else:
            dterm = 0.0
        base = kp * e + dterm + sig["ff"][j] + p.get("offset", 0.0)
        ie = ki * e
        y = clip(x + c_now * ts * ie)
        u = base + y
        if aw == "clamping" and ((u > hi and ie > 0) or (u < lo and ie < 0)):
            seen["clamp high" if u > hi else "clamp low"] += 1
            ie = 0.0
            y = clip(x)
            u = base + y
        us = min(max(u, lo), hi)
        out[j] = us
        # branches visited
        now = "high" if u > hi else ("low" if u < lo else "in")
        if now != "in":
            seen[now] += 1
        elif state != "in":
            seen[f"left {state}"] += 1
        state = now
        seen["I at upper"] += y == ihi
        seen["I at lower"] += y == ilo
        # the state update: back-calculation and tracking enter the state, integrated over one period
        corr = p["kb"] * (us - u) if aw == "back_calculation" else 0.0
        if track_mode != "off" and sig["tracking"][j] > 0.5:
            if track_mode == "gain":
                corr += p["kt"] * (sig["track"][j] - us)
            else:
                y = sig["track"][j] - base
        x = clip(y + (1.0 - c_now) * ts * ie + ts * corr)
    return out, seen


# ----------------------------------------------------------------------------------------- the tests
#: each diagram runs once, inside the first test that needs it, so that tests/conftest.py's autouse fixture
#: (function-scoped) has patched the engine: the run is interpreted and repeated compiled, bit for bit (a
#: module-scoped fixture would run before it, in the default tier only)
_RUNS: dict = {}


@pytest.fixture
def discrete_run():
    if "discrete_run" in _RUNS:
        return _RUNS["discrete_run"]
    res = simulate(_diagram(CONFIGS))
    assert res.status == "completed"
    np.testing.assert_allclose(res.time, np.arange(len(res.time)) * TS, rtol=0, atol=1e-12)
    assert len(res.time) == round(STOP / TS) + 1
    _RUNS["discrete_run"] = res
    return res


def _sig(res):
    return {s: res[f"{s}.out"] for s in SIGNALS}


@pytest.mark.parametrize("name", list(CONFIGS))
def test_discrete_pid_matches_its_recursion(discrete_run, name):
    kind, p = CONFIGS[name]
    ref, seen = discrete_pid_reference(kind, p, _sig(discrete_run))
    got = discrete_run[f"{name}.out"]
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12, err_msg=name)
    # the input reached every branch of this configuration
    assert seen["high"] > 20 and seen["low"] > 20, seen
    assert seen["left high"] >= 2 and seen["left low"] >= 2, seen
    if p.get("anti_windup") == "clamping":
        assert seen["clamp high"] > 10 and seen["clamp low"] > 10, seen
    if "integrator_limits" in p or "integral_limits" in p:
        assert seen["I at upper"] >= 3 and seen["I at lower"] >= 3, seen
    if p.get("reset", "none") != "none":
        assert seen["resets"] >= 3, seen


def test_the_scripted_input_separates_the_anti_windup_modes(discrete_run):
    """Clamping and back-calculation leave each limit sooner than no anti-windup: the recursions would agree
    with a block that ignored anti_windup only if the input never wound the integrator up."""
    sig = _sig(discrete_run)
    name = "pid_parallel_trapezoidal_forward_{}_error"
    outs = {aw: discrete_run[name.format(aw) + ".out"] for aw in ("none", "clamping", "back_calculation")}
    for aw in ("clamping", "back_calculation"):
        assert np.max(np.abs(outs[aw] - outs["none"])) > 0.5
    low = sig["ref"] < 0                   # the low half-waves: none stays at the lower limit longer
    assert np.sum(outs["none"][low] == LIMITS[0]) > np.sum(outs["clamping"][low] == LIMITS[0])


def test_clamping_leaves_the_lower_limit_when_the_error_turns():
    """By hand, one block: e = -2 for 0.5 s saturates at the lower limit (clamped, the I term frozen at its
    value when the output reached the limit); at e = +0.5 the output leaves the limit at the first sample."""
    p = {"kp": 1.0, "ki": 2.0, "limits": [-1.0, 1.0], "anti_windup": "clamping"}
    res = simulate({
        "diagram": "clamp_low", "solver": {"method": "rk4", "step": TS, "stop": 1.0},
        "blocks": {"r": {"type": "Step", "time": 0.5, "initial": -2.0, "final": 0.5, "sample_time": TS},
                   "m": {"type": "Constant", "value": 0.0},
                   "pid": {"type": "PID", **p, "sample_time": TS}},
        "connections": ["r.out -> pid.ref", "m.out -> pid.meas"], "log": ["pid.out"]})
    u = res["pid.out"]
    # the I term integrates -4 per s while u = -2 + I > -1 ... it never is: saturated from the first sample
    # on, integrator input pushing outward, so I stays 0: u = -1 while e = -2; then u = 0.5 + 0 + 2*0.5*T k
    np.testing.assert_array_equal(u[:50], -1.0)
    k = np.arange(51)
    np.testing.assert_allclose(u[50:], 0.5 + 2.0 * 0.5 * TS * k, rtol=0, atol=1e-12)


# ----------------------------------------------------------------------------------------- continuous time

H = 0.002
CSTOP = 3.0


def _continuous_sources():
    """Continuous sine sources: the RK4 stages read them at t + c h."""
    src = {"ref": (2.5, 2.0, math.pi / 2, 0.0), "meas": (0.4, 9.0, 0.0, 0.0), "rate": (1.5, 5.0, 0.7, 0.0),
           "ff": (0.3, 7.0, 1.0, 0.0), "track": (0.9, 1.3, 0.0, 0.2), "tracking": (1.0, 2.5, 0.0, 0.5)}
    return src


def _continuous_configs():
    cfgs = {}
    gains = {"kp": 0.8, "ki": 1.0, "kd": 0.05, "n": 40.0}
    for form, aw, don in itertools.product(("parallel", "ideal"), ("none", "clamping", "back_calculation"),
                                           ("error", "rate")):
        cfgs[f"c_{form}_{aw}_{don}"] = ("PID", dict(gains, form=form, anti_windup=aw, derivative_on=don, kb=5.0,
                                                    limits=list(LIMITS), offset=0.2))
    for aw, don in itertools.product(("none", "clamping", "back_calculation"), ("rate", "error")):
        cfgs[f"c_pidd2_{aw}_{don}"] = ("PIDD2", dict(gains, kd2=0.002, anti_windup=aw, derivative_on=don,
                                                     kb=5.0, limits=list(LIMITS), integral_limits=[-1e3, 1e3]))
    cfgs["c_track_gain"] = ("PID", dict(gains, tracking_mode="gain", kt=4.0, limits=list(LIMITS),
                                        anti_windup="back_calculation", kb=3.0))
    # the states' jumps at the major steps: integrator limits, exact tracking, resets
    for aw in ("none", "clamping", "back_calculation"):
        cfgs[f"c_ilim_{aw}"] = ("PID", dict(gains, anti_windup=aw, kb=2.0, limits=list(LIMITS),
                                            integrator_limits=[-0.3, 0.2], initial_integrator=0.1))
    cfgs["c_track_exact"] = ("PID", dict(gains, tracking_mode="exact", limits=list(LIMITS)))
    for rmode in ("rising", "falling", "either", "level"):
        cfgs[f"c_reset_{rmode}"] = ("PIDD2", dict(gains, kd2=0.003, derivative_on="error", reset=rmode,
                                                  initial_integrator=-0.15, limits=list(LIMITS),
                                                  anti_windup="clamping"))
    return cfgs


CCONFIGS = _continuous_configs()


def _continuous_diagram():
    blocks, wires = {}, []
    for s, (a, w, ph, b) in _continuous_sources().items():
        blocks[s] = {"type": "Sine", "amplitude": a, "frequency": w, "phase": ph, "bias": b}
    # the reset input: read at the major steps only (logged there for the reference)
    blocks["rst"] = {"type": "Pulse", "amplitude": 1.0, "period": 0.7, "duty": 40, "delay": 0.3}
    for name, (kind, params) in CCONFIGS.items():
        blocks[name] = {"type": kind, **params, "sample_time": 0}
        ports = ["ref", "meas", "ff"]
        if params.get("derivative_on", "rate" if kind == "PIDD2" else "error") == "rate":
            ports.append("rate")
        if params.get("tracking_mode", "off") != "off":
            ports += ["track", "tracking"]
        wires += [f"{s}.out -> {name}.{s}" for s in ports]
        if params.get("reset", "none") != "none":
            wires.append(f"rst.out -> {name}.reset")
    return {"diagram": "cpid_reference", "solver": {"method": "rk4", "step": H, "stop": CSTOP},
            "blocks": blocks, "connections": wires, "log": ["rst.out"] + [f"{n}.out" for n in CCONFIGS]}


def continuous_pid_reference(kind, p, times, rst=None, h=H):
    """The continuous PID(D2) from its ODE, x = [I, filter states], by classical RK4 (written here):

    u = base + I, base = Kp e + D + ff + offset; D = Kd N (e - x1) (+ Kd2 N (N (e - x1) - x2)) on the error,
    -Kd rate (- Kd2 N (rate - x1)) on the rate; x1' = N (e - x1) (or N (rate - x1)), x2' = N (d1 - x2);
    I' = Ki e (0 under clamping while saturated and pushing outward) + kb (sat(u) - u) + kt (track - sat(u)),
    and 0 at an integrator limit pushing outward. At each major step, after the output: a reset (the trigger
    between the previous and this major step's ``rst``) returns I to initial_integrator and the filters to 0;
    exact tracking sets I = track - base while tracking > 0.5; I is clipped to its limits."""
    src = _continuous_sources()

    def sig(name, t):
        a, w, ph, b = src[name]
        return a * np.sin(w * t + ph) + b

    k = p["kp"] if p.get("form") == "ideal" else 1.0
    kp, ki, kd, kd2, n = p["kp"], k * p["ki"], k * p["kd"], k * p.get("kd2", 0.0), p["n"]
    lo, hi = p["limits"]
    aw = p.get("anti_windup", "none")
    on_rate = p.get("derivative_on", "rate" if kind == "PIDD2" else "error") == "rate"
    gain_track = p.get("tracking_mode") == "gain"
    exact_track = p.get("tracking_mode") == "exact"
    ilo, ihi = _bounds(kind, p)
    reset_mode = p.get("reset", "none")

    def terms(t, x):
        e = sig("ref", t) - sig("meas", t)
        dx = []
        if on_rate:
            q = sig("rate", t)
            dterm = -kd * q
            if kd2:
                dd = n * (q - x[1])
                dterm -= kd2 * dd
                dx = [dd]
        else:
            d1 = n * (e - x[1])
            dterm = kd * d1
            dx = [d1]
            if kd2:
                d2 = n * (d1 - x[2])
                dterm += kd2 * d2
                dx.append(d2)
        base = kp * e + dterm + sig("ff", t) + p.get("offset", 0.0)
        return e, base + min(max(x[0], ilo), ihi), dx, base

    def f(t, x):
        e, u, dx, _ = terms(t, x)
        us = min(max(u, lo), hi)
        di = ki * e
        if aw == "clamping" and ((u > hi and di > 0) or (u < lo and di < 0)):
            di = 0.0
        if aw == "back_calculation":
            di += p["kb"] * (us - u)
        if gain_track and sig("tracking", t) > 0.5:
            di += p["kt"] * (sig("track", t) - us)
        if (x[0] >= ihi and di > 0) or (x[0] <= ilo and di < 0):
            di = 0.0
        return np.array([di] + dx)

    nstates = 1 + (0 if on_rate and not kd2 else 1) + (1 if kd2 and not on_rate else 0)
    x = np.zeros(nstates)
    x[0] = p.get("initial_integrator", 0.0)
    out = np.empty(len(times))
    sides = set()
    prev_rst = 0.0
    for j, t in enumerate(times):
        u = terms(t, x)[1]
        out[j] = min(max(u, lo), hi)
        sides.add("high" if u > hi else ("low" if u < lo else "in"))
        if x[0] == ihi or x[0] == ilo:
            sides.add("I at upper" if x[0] == ihi else "I at lower")
        # the major step's jumps
        if reset_mode != "none":
            if fires(reset_mode, prev_rst, rst[j]):
                x[:] = 0.0
                x[0] = p.get("initial_integrator", 0.0)
                sides.add("reset")
            prev_rst = rst[j]
        if exact_track and sig("tracking", t) > 0.5:
            x[0] = sig("track", t) - terms(t, x)[3]
            sides.add("tracked")
        x[0] = min(max(x[0], ilo), ihi)
        k1 = f(t, x)
        k2 = f(t + h / 2, x + h / 2 * k1)
        k3 = f(t + h / 2, x + h / 2 * k2)
        k4 = f(t + h, x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return out, sides


@pytest.fixture
def continuous_run():
    if "continuous_run" in _RUNS:
        return _RUNS["continuous_run"]
    res = simulate(_continuous_diagram())
    assert res.status == "completed"
    assert len(res.time) == round(CSTOP / H) + 1
    _RUNS["continuous_run"] = res
    return res


@pytest.mark.parametrize("name", list(CCONFIGS))
def test_continuous_pid_matches_rk4_of_its_ode(continuous_run, name):
    kind, p = CCONFIGS[name]
    t = continuous_run.time
    ref, sides = continuous_pid_reference(kind, p, t, continuous_run["rst.out"])
    np.testing.assert_allclose(continuous_run[f"{name}.out"], ref, rtol=1e-12, atol=1e-12, err_msg=name)
    # (exact tracking holds the output at 'track', inside the limits, half of the time: one side suffices)
    assert {"high", "low", "in"} <= sides | ({"low"} if p.get("tracking_mode") == "exact" else set()), sides
    if "integrator_limits" in p:
        assert {"I at upper", "I at lower"} <= sides, sides
    assert ("reset" in sides) == (p.get("reset", "none") != "none")
    assert ("tracked" in sides) == (p.get("tracking_mode") == "exact")
