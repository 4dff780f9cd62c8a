"""Discontinuous blocks: quantizer, rate limiter, dead zone, relay and hit crossing (Simulink semantics; units
follow the input).

Each block's math is kernels (docs/kernels.md), element-wise on vectors, except the rate limiter's (Python
only). Dead zone, relay and hit crossing have zero-crossing modes in continuous time (blocks/core/modes.py).
Saturation lives in ``math_ops``.
"""
from __future__ import annotations

import math

import numpy as np

from quadflow.blocks.core.base import Block, Param, Port, register
from quadflow.blocks.core.errors import ParameterError
from quadflow.blocks.core.kernel import KernelBlock, KernelState, Kernels, Pack, kernel
from quadflow.blocks.core.modes import (ZERO_CROSSING, ModeSwitched, band_jump, band_on_zero_crossing,
                                        band_zero_crossings, no_derivative)

_IN = (Port("in", shape="any"),)
_OUT = (Port("out", shape="any"),)


def _shape(input_shapes):
    u = input_shapes[0]
    return () if u == "any" else u


def _width(shape) -> int:
    return int(np.prod(shape)) if shape != () else 1


@kernel
def _round_half_away(x):
    """Round to the nearest integer, halves away from zero (exact for every float)."""
    a = abs(x)
    f = math.floor(a)
    if a - f >= 0.5:
        f += 1.0
    return math.copysign(f, x) if f else 0.0


@kernel
def quantize(P, u):
    return P[0] * _round_half_away(u / P[0])


@kernel
def quantize_vector(P, u):
    y = [0.0] * len(u)
    for i in range(len(u)):
        y[i] = quantize(P, u[i])
    return tuple(y)


@register(category="nonlinear")
class Quantizer(KernelBlock):
    """y = q round(u / q), rounding halves away from zero (Simulink's Quantizer; q = ``interval``).

    The motors' throttle quantizer (0.1 %, reference model section 3) is ``interval: 0.1``."""

    params = (Param("interval", "float", default=0.5, minimum=0.0, exclusive_minimum=True,
                    doc="quantization interval q (> 0), in the input's units"),)
    inputs = _IN
    outputs = _OUT
    direct_tuples = True

    def output_shapes(self, input_shapes):
        s = _shape(input_shapes)
        self.kernels = Kernels(output=quantize if s == () else quantize_vector)
        return [s]

    def kernel_state(self) -> KernelState:
        return KernelState((self.interval,))


def _non_positive(v):
    return None if v <= 0 else f"the falling slew rate is negative or zero (Simulink's sign), e.g. -{v:g}; got {v:g}"


@register(category="nonlinear")
class RateLimiter(Block):
    """Limits the slope of the signal: y changes by at most ``rising`` dt upward and ``falling`` dt downward.

    Simulink's Rate Limiter: with dt the time since the previous (major or sample) step,
    y = y_prev + rising dt if (u - y_prev)/dt > rising, y_prev + falling dt if below falling, else u.
    Slew rates in input units per second; ``falling`` is negative (or zero). Discrete: dt is the sample
    period. The first output is ``initial`` limited over one period when it is given (discrete), ``initial``
    (continuous), or the input itself when it is not."""

    params = (Param("rising", "float", default=1.0, minimum=0.0, unit="1/s", doc="rising slew rate (>= 0)"),
              Param("falling", "float", default=-1.0, unit="1/s", check=_non_positive,
                    doc="falling slew rate (<= 0, Simulink's sign)"),
              Param("initial", "any", default=None, doc="output before the first step (default: none, "
                                                          "the first output is the input)"))
    inputs = _IN
    outputs = _OUT

    def configure(self):
        if self.initial is not None:
            try:
                self._y0 = np.asarray(self.initial, dtype=float)
            except (TypeError, ValueError):
                raise ParameterError(f"parameter 'initial': expected a number or a list, got {self.initial!r}") \
                    from None
            if self._y0.ndim == 0:
                self._y0 = float(self._y0)
        else:
            self._y0 = None

    def output_shapes(self, input_shapes):
        return [_shape(input_shapes)]

    def start(self):
        self._y = self._y0
        self._t = None

    def _limit(self, t, u):
        y = self._y
        if y is None:
            return u
        if self.dt is not None:
            h = self.dt
        elif self._t is None:
            return y
        else:
            h = t - self._t
        if np.ndim(u) or np.ndim(y):
            return np.clip(u, y + self.falling * h, y + self.rising * h)
        up = y + self.rising * h
        if u > up:
            return up
        down = y + self.falling * h
        return down if u < down else u

    def output(self, t, u):
        return self._limit(t, u)

    def update(self, t, u):
        y = self._limit(t, u)
        self._y = y.copy() if isinstance(y, np.ndarray) else y
        self._t = t


@kernel
def dead_zone(lo, hi, u):
    return u - hi if u > hi else (u - lo if u < lo else 0.0)


@kernel
def dead_zone_scalar(P, u):
    return dead_zone(P[0], P[1], u)


@kernel
def dead_zone_vector(P, u):
    y = [0.0] * len(u)
    for i in range(len(u)):
        y[i] = dead_zone(P[0], P[1], u[i])
    return tuple(y)


@kernel
def dead_zone_modes(P, x, major, u):
    """The dead zone at a major step; within a step the branch each mode holds (1 u - upper, -1 u - lower,
    0 zero)."""
    lo, hi = P
    y = [0.0] * len(x)
    for k in range(len(x)):
        if major != 0.0:
            y[k] = dead_zone(lo[k], hi[k], u[k])
        elif x[k] > 0.5:
            y[k] = u[k] - hi[k]
        elif x[k] < -0.5:
            y[k] = u[k] - lo[k]
    return tuple(y)


@kernel
def dead_zone_modes_scalar(P, x, major, u):
    y = dead_zone_modes(P, x, major, u)
    return y[0]


@register(category="nonlinear")
class DeadZone(ModeSwitched):
    """y = 0 for lower <= u <= upper, u - upper above, u - lower below (Simulink's Dead Zone). In continuous
    time entering and leaving the zone are zero crossings (blocks/core/modes.py)."""

    params = (Param("lower", "float", default=-0.5, doc="start of the dead zone"),
              Param("upper", "float", default=0.5, doc="end of the dead zone"),
              ZERO_CROSSING)
    inputs = _IN
    outputs = _OUT

    def configure(self):
        if self.lower > self.upper:
            raise ParameterError(f"parameter 'lower': the dead zone's start {self.lower:g} is above its end "
                                 f"{self.upper:g}")

    def output_shapes(self, input_shapes):
        s = self._shape = _shape(input_shapes)
        self.kernels = Kernels(output=dead_zone_scalar if s == () else dead_zone_vector)
        return [s]

    def mode_kernels(self):
        n = _width(self._shape)
        return (Kernels(output=dead_zone_modes_scalar if self._shape == () else dead_zone_modes,
                        derivative=no_derivative, jump=band_jump, zero_crossings=band_zero_crossings,
                        on_zero_crossing=band_on_zero_crossing, inputs=(Pack(("in",), n),)), n, (0,) * (2 * n))

    def kernel_state(self) -> KernelState:
        if not self._modes:
            return KernelState((self.lower, self.upper))
        n = _width(self._shape)
        return KernelState(((self.lower,) * n, (self.upper,) * n))


# P = (on_point, off_point, on_value, off_value, initial_on (1.0 or 0.0), element count)
@kernel
def relay_on(P, u, on):
    """1.0 when the relay is on after input u, having been ``on`` (hysteresis: on from on_point up, off from
    off_point down, else as it was)."""
    if u >= P[0]:
        return 1.0
    if u <= P[1]:
        return 0.0
    return on


@kernel
def relay_output(P, d, u):
    """The relay's outputs: on_value or off_value after input u, from the state d of the last major step."""
    y = [0.0] * len(u)
    for k in range(len(u)):
        y[k] = P[2] if relay_on(P, u[k], d[k]) != 0.0 else P[3]
    return tuple(y)


@kernel
def relay_output_scalar(P, d, u):
    y = relay_output(P, d, u)
    return y[0]


@kernel
def relay_update(P, d, u):
    z = [0.0] * len(u)
    for k in range(len(u)):
        z[k] = relay_on(P, u[k], d[k])
    return tuple(z)


@kernel
def relay_modes(P, x, major, u):
    """At a major step the relay after input u; within a step the state its modes hold."""
    y = [0.0] * len(x)
    for k in range(len(x)):
        on = relay_on(P, u[k], x[k]) if major != 0.0 else x[k]
        y[k] = P[2] if on != 0.0 else P[3]
    return tuple(y)


@kernel
def relay_modes_scalar(P, x, major, u):
    y = relay_modes(P, x, major, u)
    return y[0]


@kernel
def relay_zero_crossings(P, x, u):
    """u - on_point (rising: on) for each element, then u - off_point (falling: off)."""
    n = len(x)
    z = [0.0] * (2 * n)
    for k in range(n):
        z[k] = u[k] - P[0]
        z[n + k] = u[k] - P[1]
    return tuple(z)


@kernel
def relay_on_zero_crossing(P, x, index, u):
    n = len(x)
    y = list(x)
    if index < n:
        y[index] = 1.0
    else:
        y[index - n] = 0.0
    return tuple(y)


@kernel
def relay_jump(P, x, u):
    return relay_update(P, x, u)


@register(category="nonlinear")
class Relay(ModeSwitched):
    """Relay with hysteresis (Simulink): switches on when u >= on_point, off when u <= off_point, else holds.

    Output ``on_value`` while on, ``off_value`` while off. Sampled, the state changes at sample hits and the
    output of that hit already shows it; in continuous time u reaching on_point (rising) and off_point
    (falling) are zero crossings, located in time (blocks/core/modes.py); with ``zero_crossing: false`` the
    state changes at major steps."""

    params = (Param("on_point", "float", default=2.220446049250313e-16, doc="switch-on point"),
              Param("off_point", "float", default=2.220446049250313e-16, doc="switch-off point (<= on_point)"),
              Param("on_value", "float", default=1.0, doc="output when on"),
              Param("off_value", "float", default=0.0, doc="output when off"),
              Param("initial_on", "bool", default=False, doc="state before the first step"),
              ZERO_CROSSING)
    inputs = _IN
    outputs = _OUT

    def configure(self):
        if self.off_point > self.on_point:
            raise ParameterError(f"parameter 'off_point': must not be above on_point ({self.off_point:g} > "
                                 f"{self.on_point:g})")

    def output_shapes(self, input_shapes):
        s = self._shape = _shape(input_shapes)
        n = _width(s)
        self.kernels = Kernels(output=relay_output_scalar if s == () else relay_output, update=relay_update,
                               inputs=(Pack(("in",), n),))
        return [s]

    def mode_kernels(self):
        n = _width(self._shape)
        return (Kernels(output=relay_modes_scalar if self._shape == () else relay_modes, derivative=no_derivative,
                        jump=relay_jump, zero_crossings=relay_zero_crossings, on_zero_crossing=relay_on_zero_crossing,
                        inputs=(Pack(("in",), n),)), n, (1,) * n + (-1,) * n)

    def mode_initial(self):
        return [1.0 if self.initial_on else 0.0] * self.num_states

    def kernel_state(self) -> KernelState:
        P = (self.on_point, self.off_point, self.on_value, self.off_value)
        if self._modes:
            return KernelState(P)
        return KernelState(P, (1.0 if self.initial_on else 0.0,) * _width(self._shape))


HIT_DIRECTIONS = ("either", "rising", "falling")


@kernel
def hit_crossed(P, prev, u):
    """1.0 when going from prev to u crosses the offset P[0] in the direction P[1] (0 either, 1 rising,
    2 falling): reaching it counts, leaving it does not."""
    rising = prev < P[0] and u >= P[0]
    falling = prev > P[0] and u <= P[0]
    if P[1] == 1.0:
        return 1.0 if rising else 0.0
    if P[1] == 2.0:
        return 1.0 if falling else 0.0
    return 1.0 if rising or falling else 0.0


@kernel
def hit_output(P, d, major, u):
    """1.0 at the major step (or sample hit) where the input crossed the offset since the previous one."""
    if major == 0.0 or d[1] == 0.0:
        return 0.0
    return hit_crossed(P, d[0], u)


@kernel
def hit_update(P, d, u):
    return (u, 1.0)


@kernel
def hit_modes(x, major):
    """The hit flag at a major step (set by the crossing's event, cleared after the step); 0 within a step."""
    return x[0] if major != 0.0 else 0.0


@kernel
def hit_zero_crossings(P, x, u):
    return (u - P[0],)


@kernel
def hit_on_zero_crossing(x, index):
    return (1.0,)


@kernel
def hit_jump(x):
    return (0.0,)


@register(category="nonlinear")
class HitCrossing(ModeSwitched):
    """y = 1.0 at the step where the input reaches ``offset`` in ``direction`` (rising, falling or either),
    0.0 otherwise (Simulink's Hit Crossing). In continuous time the crossing is a zero crossing, located in time
    (``Results.events``) and shown at the next major step; sampled (or with ``zero_crossing: false``), at the
    first sample hit (major step) at or past it. Within a step the output is 0: a hit has no duration."""

    params = (Param("offset", "float", default=0.0, doc="the value whose crossing is detected"),
              Param("direction", "choice", default="either", choices=HIT_DIRECTIONS,
                    doc="which crossings count: either | rising | falling"),
              ZERO_CROSSING)
    inputs = (Port("in"),)
    outputs = (Port("out"),)

    def output_shapes(self, input_shapes):
        self.kernels = Kernels(output=hit_output, update=hit_update)
        return [()]

    def mode_kernels(self):
        direction = (0, 1, -1)[HIT_DIRECTIONS.index(self.direction)]
        return (Kernels(output=hit_modes, derivative=no_derivative, jump=hit_jump,
                        zero_crossings=hit_zero_crossings, on_zero_crossing=hit_on_zero_crossing), 1, (direction,))

    def kernel_state(self) -> KernelState:
        P = (self.offset, float(HIT_DIRECTIONS.index(self.direction)))
        return KernelState(P) if self._modes else KernelState(P, (0.0, 0.0))
