"""Control blocks: the PID and PIDD2 controllers of the tracking controller (reference model section 6).

One block type runs in continuous or in discrete time, following its sample time: ``sample_time: 0`` gives a
continuous controller whose integrator and derivative-filter states the solver integrates; ``sample_time: T``
a discrete controller with Simulink's Discrete PID Controller formulas (T = sample period, F(z) the integrator
method: forward T/(z-1), backward T z/(z-1), trapezoidal T/2 (z+1)/(z-1)):

    parallel:  u = Kp e + Ki F_I(z) e + Kd N / (1 + N F_D(z)) e
    ideal:     u = Kp (e + Ki F_I(z) e + Kd N / (1 + N F_D(z)) e)

(continuous: F(z) -> 1/s). An inherited sample time (-1, the default) takes the rate the diagram resolves for
the block: discrete when it is fed by discrete blocks, continuous otherwise. Units: ``e = ref - meas`` in the
units of the measured signal, ``out`` in the actuator's units (percent throttle in the flight controller),
gains accordingly; times in seconds, N in 1/s.
"""
from __future__ import annotations

import math

from quadflow.blocks.core.base import Param, Port, register
from quadflow.blocks.core.errors import ParameterError
from quadflow.blocks.general.continuous import RESET_CODES, RESET_MODES, fires
from quadflow.blocks.core.kernel import KernelBlock, KernelState, Kernels, kernel

METHODS = ("forward", "backward", "trapezoidal")
#: the fraction of T by which each method's integrator output reads its current input (y = s + c0 T u)
_DIRECT = {"forward": 0.0, "backward": 1.0, "trapezoidal": 0.5}
_INF2 = [-math.inf, math.inf]


def _pair(value, name: str) -> tuple[float, float]:
    if len(value) != 2:
        raise ParameterError(f"parameter '{name}': expected [lower, upper], got {list(value)!r}")
    lo, hi = float(value[0]), float(value[1])
    if not lo < hi:
        raise ParameterError(f"parameter '{name}': lower limit {lo:g} must be below the upper limit {hi:g}")
    return lo, hi


def _pid_params(derivative: str, integral_limits, kd2: bool) -> tuple[Param, ...]:
    ps = [Param("kp", "float", default=1.0, doc="proportional gain"),
          Param("ki", "float", default=1.0, unit="1/s", doc="integral gain"),
          Param("kd", "float", default=0.0, unit="s", doc="derivative gain")]
    if kd2:
        ps.append(Param("kd2", "float", default=0.0, unit="s^2",
                        doc="second-derivative gain (on the rate's filtered derivative)"))
    ps += [
        Param("n", "float", default=100.0, unit="1/s", minimum=0.0, exclusive_minimum=True,
              doc="derivative filter coefficient N (filter pole at -N)"),
        Param("form", "choice", default="parallel", choices=("parallel", "ideal"),
              doc="parallel: Kp e + Ki I + Kd D; ideal: Kp (e + Ki I + Kd D)"),
        Param("derivative_on", "choice", default=derivative, choices=("error", "rate"),
              doc="error: N-filtered derivative of e; rate: -kd * the 'rate' input (measured d meas/dt)"),
        Param("integrator_method", "choice", default="forward", choices=METHODS,
              doc="discrete integrator F_I: forward, backward or trapezoidal Euler"),
        Param("filter_method", "choice", default="forward", choices=METHODS,
              doc="discrete derivative filter F_D: forward, backward or trapezoidal Euler"),
        Param("limits", "vector", default=_INF2, doc="output saturation [lower, upper]"),
        Param("anti_windup", "choice", default="none", choices=("none", "clamping", "back_calculation"),
              doc="clamping stops integrating while saturated and pushing outward; back_calculation "
                  "adds kb (u_sat - u) to the integrator input"),
        Param("kb", "float", default=1.0, unit="1/s", minimum=0.0, doc="back-calculation gain"),
        Param("integrator_limits", "vector", default=_INF2,
              doc="bounds on the integral term (output units)"),
        Param("integral_limits", "vector", default=integral_limits,
              doc="bounds on the integral of e (error x s): the I term is Ki sat(int e)"),
        Param("initial_integrator", "float", default=0.0, doc="integral term at the start (output units)"),
        Param("tracking_mode", "choice", default="off", choices=("off", "gain", "exact"),
              doc="gain: integrator input += kt (track - out) while 'tracking' > 0.5; exact: the integral "
                  "term is set so that the output equals 'track' while 'tracking' > 0.5"),
        Param("kt", "float", default=1.0, unit="1/s", minimum=0.0, doc="tracking gain (tracking_mode gain)"),
        Param("reset", "choice", default="none", choices=RESET_MODES,
              doc="external reset of the integrator and filter states by the 'reset' input"),
        Param("offset", "float", default=0.0,
              doc="constant added to the output (e.g. the hover throttle, 38.87 %)"),
    ]
    return tuple(ps)


@register(category="control")
class PID(KernelBlock):
    """PID controller: out = sat(P + I + D + ff + offset), e = ref - meas, continuous or discrete (module doc).

    Ports: ``ref``, ``meas``; ``rate`` (derivative_on: rate, the measured rate of meas: the paper's Aerobatic
    mode u = Kp e + Ki int e - Kd rate, reference model section 6); ``track`` and the optional flag
    ``tracking`` (tracking_mode gain or exact, default 1 = tracking; both read only for the state update, so a
    switch may feed its output back to ``track`` without an algebraic loop); ``reset`` (reset set); ``ff``
    (optional feed-forward added before saturation). Output ``out``.

    Discrete details: the derivative filter d = N (e - w) with w = F_D(z) d is solved in closed form for the
    backward and trapezoidal methods; clamping zeroes the integrator input at a step whose output, computed
    with it, is saturated in the direction the input pushes; the back-calculation term kb (u_sat - u) and the
    tracking term are integrated explicitly (they enter the state, not the same step's output), so no method
    has an algebraic loop. ``integrator_limits`` bound the I term, ``integral_limits`` bound int e (then the I
    term is Ki sat(int e)); both apply at once if both are given. Ideal form: Ki and Kd are multiplied by Kp.
    A reset returns the I term to ``initial_integrator`` and the filter states to zero (Simulink), in the
    same step (discrete) or at the major step (continuous)."""

    params = _pid_params("error", _INF2, kd2=False)
    _has_kd2 = False

    # ------------------------------------------------------------------ configuration
    def configure(self):
        kd2 = getattr(self, "kd2", 0.0) if self._has_kd2 else 0.0
        k = self.kp if self.form == "ideal" else 1.0
        self._kp = self.kp
        self._ki = k * self.ki
        self._kd = k * self.kd
        self._kd2 = k * kd2
        self._lo, self._hi = _pair(self.limits, "limits")
        ilo, ihi = _pair(self.integrator_limits, "integrator_limits")
        glo, ghi = _pair(self.integral_limits, "integral_limits")
        if self._ki != 0.0 and (math.isfinite(glo) or math.isfinite(ghi)):
            a, b = sorted((self._ki * glo, self._ki * ghi))
            ilo, ihi = max(ilo, a), min(ihi, b)
            if not ilo < ihi:
                raise ParameterError("parameter 'integral_limits': together with 'integrator_limits' they leave "
                                     "no room for the integral term")
        self._ilo, self._ihi = ilo, ihi
        if not ilo <= self.initial_integrator <= ihi:
            raise ParameterError(f"parameter 'initial_integrator': {self.initial_integrator:g} is outside the "
                                 f"integrator limits [{ilo:g}, {ihi:g}]")
        if self.anti_windup != "none" and not (math.isfinite(self._lo) or math.isfinite(self._hi)):
            raise ParameterError(f"parameter 'anti_windup': {self.anti_windup} needs finite output 'limits'")
        self._rate_mode = self.derivative_on == "rate"
        self._d1 = (not self._rate_mode) and (self._kd != 0.0 or self._kd2 != 0.0)
        self._d2 = self._kd2 != 0.0
        self._clamping = self.anti_windup == "clamping"
        self._backcalc = self.anti_windup == "back_calculation"
        self._track_gain = self.tracking_mode == "gain"
        self._track_exact = self.tracking_mode == "exact"
        self._limited_i = math.isfinite(ilo) or math.isfinite(ihi)
        st = self.sample_time_declared
        if st.kind == "discrete":
            self._check_filter(float(st.period))
        self._set_mode(st.kind == "discrete")

    def _check_filter(self, ts: float):
        if (self._d1 or self._d2) and self.filter_method == "forward" and self.n * ts >= 2.0:
            raise ParameterError(f"parameter 'n': the forward-Euler derivative filter is unstable for N*T >= 2 "
                                 f"(N = {self.n:g} 1/s, T = {ts:g} s); lower N or use filter_method backward "
                                 f"or trapezoidal")

    def _set_mode(self, discrete: bool):
        self._discrete = discrete
        ins = [Port("ref", doc="set point"), Port("meas", doc="measured value; e = ref - meas")]
        if self._rate_mode:
            ins.append(Port("rate", doc="measured rate d(meas)/dt"))
        if self.tracking_mode != "off":
            ins.append(Port("track", feedthrough=False, doc="value to track (the plant input actually applied)"))
            ins.append(Port("tracking", feedthrough=False, optional=True, default=1.0,
                            doc="> 0.5: track (the controller is inactive)"))
        if self.reset != "none":
            ins.append(Port("reset", feedthrough=discrete, doc="reset trigger"))
        ins.append(Port("ff", optional=True, default=0.0, doc="feed-forward added before saturation"))
        self.inputs = tuple(ins)
        self.outputs = (Port("out"),)
        self._nfilt = int(self._d1) + int(self._d2)
        names = [p.name for p in ins]

        def port(name, default):
            return name if name in names else default
        inputs = ("ref", "meas", port("rate", 0.0), port("track", 0.0), port("tracking", 0.0),
                  port("reset", 0.0), "ff")
        if discrete:
            self.num_states = 0
            self.kernels = Kernels(output=pid_discrete_output, update=pid_discrete_update, inputs=inputs, work=9)
        else:
            self.num_states = 1 + self._nfilt
            jumps = self.reset != "none" or self._track_exact or self._limited_i
            self.kernels = Kernels(output=pid_continuous_output, derivative=pid_continuous_derivative,
                                   jump=pid_continuous_jump if jumps else None,
                                   update=pid_continuous_update if self.reset != "none" else None,
                                   inputs=inputs)

    @property
    def resolved_sample_time(self):
        return getattr(self, "_resolved", None)

    @resolved_sample_time.setter
    def resolved_sample_time(self, st):
        # The compiler sets this once it has resolved an inherited rate: follow it (continuous states or not).
        self._resolved = st
        if (st.kind == "discrete") != self._discrete:
            self._set_mode(st.kind == "discrete")

    def initial_state(self):
        return [self.initial_integrator] + [0.0] * self._nfilt

    def kernel_state(self) -> KernelState:
        ts = c0 = c1 = 0.0
        nf = self.n
        if self._discrete:
            ts = self.dt
            if ts is None:
                st = self.sample_time_declared
                if st.kind != "discrete":
                    raise ParameterError("a discrete PID needs a discrete sample time")
                ts = float(st.period)
            self._check_filter(ts)
            c0 = _DIRECT[self.integrator_method] * ts
            c1 = ts - c0
            nf = self.n / (1.0 + self.n * _DIRECT[self.filter_method] * ts)
        flags = (self._rate_mode, self._d1, self._d2, self._clamping, self._backcalc, self._track_gain,
                 self._track_exact)
        P = (self._kp, self._ki, self._kd, self._kd2, nf, self._lo, self._hi, self._ilo, self._ihi, self.offset,
             self.kb, self.kt, self.initial_integrator, c0, c1, ts) + tuple(1.0 if f else 0.0 for f in flags) + \
            (float(RESET_CODES[self.reset]),)
        if self._discrete:
            return KernelState(P, (self.initial_integrator, 0.0, 0.0, 0.0))
        return KernelState(P, (0.0,))           # the reset input at the previous major step

    @property
    def integrator(self) -> float:
        """The integral term's current value (discrete: the state the next output starts from)."""
        return self._x[0]


# ------------------------------------------------------------------ the kernels (docs/kernels.md)
# P = (kp, ki, kd, kd2, nf, lo, hi, ilo, ihi, offset, kb, kt, i0, c0, c1, ts, rate_mode, d1, d2, clamping,
#      backcalc, track_gain, track_exact, reset): gains as configured (ideal form already folded in), nf the
# derivative filter coefficient (discrete: solved for the filter method), limits, the integrator's direct
# share c0 = c T and c1 = T - c0, flags 1.0/0.0 and the reset mode's code. Inputs: ref, meas, rate, track,
# tracking, reset, ff (0.0 where the configuration has no such port).


@kernel
def pid_discrete_output(P, d, ref, meas, rate, track, tracking, rst, ff):
    """The discrete PID's output, and the work its update needs: (us, (ie, yi, u, us, base, d1, d2, s1, s2))."""
    kp, ki, kd, kd2, nf, lo, hi, ilo, ihi, offset, kb, kt, i0, c0, c1, ts, rate_mode, has_d1, has_d2, \
        clamping, backcalc, track_gain, track_exact, reset = P
    s, s1, s2, prev_rst = d
    e = ref - meas
    if reset != 0.0 and fires(reset, prev_rst, rst) != 0.0:
        s = i0
        s1 = 0.0
        s2 = 0.0
    d1 = 0.0
    d2 = 0.0
    if rate_mode != 0.0:
        dterm = -kd * rate
        if has_d2 != 0.0:
            d2 = nf * (rate - s1)
            dterm -= kd2 * d2
    elif has_d1 != 0.0:
        d1 = nf * (e - s1)
        dterm = kd * d1
        if has_d2 != 0.0:
            d2 = nf * (d1 - s2)
            dterm += kd2 * d2
    else:
        dterm = 0.0
    base = kp * e + dterm + ff + offset
    ie = ki * e
    yi = s + c0 * ie
    if yi > ihi:
        yi = ihi
    elif yi < ilo:
        yi = ilo
    u = base + yi
    if clamping != 0.0 and ((u > hi and ie > 0.0) or (u < lo and ie < 0.0)):
        ie = 0.0
        yi = min(max(s, ilo), ihi)
        u = base + yi
    us = hi if u > hi else (lo if u < lo else u)
    return us, (ie, yi, u, us, base, d1, d2, s1, s2)


@kernel
def pid_discrete_update(P, d, w, ref, meas, rate, track, tracking, rst, ff):
    """The discrete PID's next state (s, s1, s2, previous reset input) from its output's work."""
    kp, ki, kd, kd2, nf, lo, hi, ilo, ihi, offset, kb, kt, i0, c0, c1, ts, rate_mode, has_d1, has_d2, \
        clamping, backcalc, track_gain, track_exact, reset = P
    ie, yi, u, us, base, d1, d2, s1, s2 = w
    s1n = d[1]
    s2n = d[2]
    corr = 0.0
    if backcalc != 0.0:
        corr = kb * (us - u)
    if (track_gain != 0.0 or track_exact != 0.0) and tracking > 0.5:
        if track_gain != 0.0:
            corr += kt * (track - us)
        else:
            yi = track - base
    s = yi + c1 * ie + ts * corr
    if s > ihi:
        s = ihi
    elif s < ilo:
        s = ilo
    if rate_mode != 0.0:
        if has_d2 != 0.0:
            s1n = s1 + ts * d2
    elif has_d1 != 0.0:
        s1n = s1 + ts * d1
        if has_d2 != 0.0:
            s2n = s2 + ts * d2
    prev = rst if reset != 0.0 else d[3]
    return (s, s1n, s2n, prev)


@kernel
def pid_continuous_terms(P, x, ref, meas, rate, ff):
    """(e, base = P + D + ff + offset, d1, d2) from the states x = [I, filter states...]."""
    kp, kd, kd2, n = P[0], P[2], P[3], P[4]
    e = ref - meas
    d1 = 0.0
    d2 = 0.0
    if P[16] != 0.0:
        dterm = -kd * rate
        if len(x) > 1:
            d2 = n * (rate - x[1])
            dterm -= kd2 * d2
    elif len(x) > 1:
        d1 = n * (e - x[1])
        dterm = kd * d1
        if len(x) > 2:
            d2 = n * (d1 - x[2])
            dterm += kd2 * d2
    else:
        dterm = 0.0
    return (e, kp * e + dterm + ff + P[9], d1, d2)


@kernel
def pid_continuous_output(P, x, ref, meas, rate, track, tracking, rst, ff):
    e, base, d1, d2 = pid_continuous_terms(P, x, ref, meas, rate, ff)
    lo, hi, ilo, ihi = P[5], P[6], P[7], P[8]
    xi = x[0]
    u = base + (ihi if xi > ihi else (ilo if xi < ilo else xi))
    return hi if u > hi else (lo if u < lo else u)


@kernel
def pid_continuous_derivative(P, x, ref, meas, rate, track, tracking, rst, ff):
    kp, ki, kd, kd2, nf, lo, hi, ilo, ihi, offset, kb, kt, i0, c0, c1, ts, rate_mode, has_d1, has_d2, \
        clamping, backcalc, track_gain, track_exact, reset = P
    e, base, d1, d2 = pid_continuous_terms(P, x, ref, meas, rate, ff)
    xi = x[0]
    u = base + (ihi if xi > ihi else (ilo if xi < ilo else xi))
    us = hi if u > hi else (lo if u < lo else u)
    di = ki * e
    if clamping != 0.0 and ((u > hi and di > 0.0) or (u < lo and di < 0.0)):
        di = 0.0
    if backcalc != 0.0:
        di += kb * (us - u)
    if track_gain != 0.0 and tracking > 0.5:
        di += kt * (track - us)
    if (x[0] >= ihi and di > 0.0) or (x[0] <= ilo and di < 0.0):
        di = 0.0
    if len(x) == 1:
        return (di,)
    if len(x) == 2:             # one filter state: the rate's (derivative on the rate) or the error's
        if rate_mode != 0.0:
            return (di, d2)
        return (di, d1)
    return (di, d1, d2)         # two cascaded filters on the error (PIDD2, derivative_on: error)


@kernel
def pid_continuous_jump(P, x, d, ref, meas, rate, track, tracking, rst, ff):
    """At a major step: the reset, exact tracking and the integrator limits applied to the states."""
    y = list(x)
    if P[23] != 0.0 and fires(P[23], d[0], rst) != 0.0:
        y[0] = P[12]
        for k in range(1, len(x)):
            y[k] = 0.0
    if P[22] != 0.0 and tracking > 0.5:
        e, base, d1, d2 = pid_continuous_terms(P, y, ref, meas, rate, ff)
        y[0] = track - base
    y[0] = min(max(y[0], P[7]), P[8])
    return tuple(y)


@kernel
def pid_continuous_update(P, d, ref, meas, rate, track, tracking, rst, ff):
    """The reset input remembered for the next major step's edge detection."""
    return (rst,)


@register(category="control")
class PIDD2(PID):
    """PID plus a second-derivative term (reference model section 6, Extra Stable mode):

        out = sat(Kp e + Ki sat(int e) - (Kd q + Kd2 dq/dt) + ff + offset)

    with q the measured ``rate`` input and dq/dt its N-filtered derivative (same filter method as the D term),
    the integral of e clamped at +-10 by default (``integral_limits``). With ``derivative_on: error`` the D and D2
    terms are Kd d and Kd2 dd of the N-filtered first and second derivatives of e (two cascaded filters).
    Every other option, port and the discrete/continuous behaviour are those of PID."""

    params = _pid_params("rate", [-10.0, 10.0], kd2=True)
    _has_kd2 = True
