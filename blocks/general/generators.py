"""Simulink's signal generators beyond the basic sources: Chirp Signal, Repeating Sequence, Counter Free-Running
and Counter Limited (times in s, frequencies in Hz; outputs in the units of their values, counts as floats).
"""
from __future__ import annotations

import math

import numpy as np

from quadflow.blocks.core.base import Param, Port, register
from quadflow.blocks.core.errors import ParameterError
from quadflow.blocks.core.kernel import KernelBlock, KernelState, Kernels, kernel


# ----------------------------------------------------------------------------------------------------- Chirp

@kernel
def chirp_output(P, t):
    """sin(2 pi (f1 + (f2 - f1) t / (2 T)) t): the instantaneous frequency f1 + (f2 - f1) t / T, in Hz."""
    f1, target_time, f2 = P
    return math.sin(2.0 * math.pi * (f1 + (f2 - f1) * t / (2.0 * target_time)) * t)


@register(category="sources")
class Chirp(KernelBlock):
    """y = sin(2 pi (f1 + (f2 - f1) t / (2 T)) t) (Simulink's Chirp Signal): a unit sine whose frequency rises
    linearly from ``initial_frequency`` f1 at t = 0 to ``target_frequency`` f2 at ``target_time`` T (Hz, s), and
    keeps changing at that rate after it. Time-based from t = 0 (Simulink requires a start time of 0)."""

    params = (Param("initial_frequency", "float", default=0.1, unit="Hz", doc="frequency at t = 0"),
              Param("target_time", "float", default=100.0, unit="s", minimum=0.0, exclusive_minimum=True,
                    doc="time at which the frequency reaches target_frequency"),
              Param("target_frequency", "float", default=1.0, unit="Hz", doc="frequency at target_time"))
    outputs = (Port("out"),)
    default_sample_time = 0
    kernels = Kernels(output=chirp_output)

    def configure(self):
        if not math.isfinite(self.target_time):
            raise ParameterError("parameter 'target_time': must be finite")

    def kernel_state(self) -> KernelState:
        return KernelState((self.initial_frequency, self.target_time, self.target_frequency))


# ------------------------------------------------------------------------------------------ Repeating Sequence
# P = (times, values, first time, period)

@kernel
def repeating_output(P, t):
    """The table (times, values) interpolated linearly at t folded into one period (a time within rounding,
    1e-12 relative, of a period's start counts as that start)."""
    times, values, t0, period = P
    ph = (t - t0) / period
    tol = 1e-12 * (abs(ph) if abs(ph) > 1.0 else 1.0)
    frac = ph - math.floor(ph + tol)
    if frac < tol:
        frac = 0.0
    tau = t0 + frac * period
    n = len(times)
    # the last time at or before tau (the value after a jump at a repeated time)
    lo = 0
    hi = n - 1
    for _ in range(64):
        if hi - lo <= 1:
            break
        mid = (lo + hi) // 2
        if times[mid] <= tau:
            lo = mid
        else:
            hi = mid
    i = lo
    t1 = times[i]
    t2 = times[i + 1]
    if tau <= t1:
        return values[i]
    if tau >= t2:
        return values[i + 1]
    return values[i] + (tau - t1) * (values[i + 1] - values[i]) / (t2 - t1)


@register(category="sources")
class RepeatingSequence(KernelBlock):
    """A periodic signal through the points (``times``, ``values``), interpolated linearly (Simulink's Repeating
    Sequence): the period is the last time minus the first; at t the table is read at the first time plus t's
    position in its period. A time may repeat (a jump: the value after it applies from that instant)."""

    params = (Param("times", "vector", default=[0.0, 2.0], unit="s", doc="time values, increasing"),
              Param("values", "vector", default=[0.0, 2.0], doc="output values, one per time"))
    outputs = (Port("out"),)
    default_sample_time = 0
    kernels = Kernels(output=repeating_output)

    def configure(self):
        t, v = self.times, self.values
        if t.size < 2:
            raise ParameterError(f"parameter 'times': expected at least two time values, got {t.size}")
        if v.size != t.size:
            raise ParameterError(f"parameter 'values': expected {t.size} values (one per time), got {v.size}")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(v))):
            raise ParameterError("parameter 'times': times and values must be finite")
        steps = np.diff(t)
        if np.any(steps < 0):
            k = int(np.argmax(steps < 0))
            raise ParameterError(f"parameter 'times': must not decrease, but element {k + 1} ({t[k + 1]:g}) follows "
                                 f"{t[k]:g}")
        if not t[-1] > t[0]:
            raise ParameterError(f"parameter 'times': the last time must be after the first (the period), got "
                                 f"{t[0]:g} to {t[-1]:g}")
        if np.any((steps[1:] == 0) & (steps[:-1] == 0)):
            raise ParameterError("parameter 'times': a time may repeat once (a jump), not three times")

    def kernel_state(self) -> KernelState:
        t = tuple(float(x) for x in self.times)
        return KernelState((t, tuple(float(x) for x in self.values), t[0], t[-1] - t[0]))


# ---------------------------------------------------------------------------------------------------- Counters

@kernel
def counter_output(d):
    return d[0]


@kernel
def counter_update(P, d):
    """One count up, back to 0 after the largest count P[0]."""
    return (d[0] + 1.0 if d[0] < P[0] else 0.0,)


class _Counter(KernelBlock):
    outputs = (Port("out"),)
    requires_discrete = True
    kernels = Kernels(output=counter_output, update=counter_update)
    _top = 0

    def kernel_state(self) -> KernelState:
        return KernelState((float(self._top),), (0.0,))


@register(category="sources")
class CounterFreeRunning(_Counter):
    """Counts the sample hits: 0, 1, ..., 2^bits - 1, then 0 again (Simulink's Counter Free-Running; an unsigned
    integer of ``bits`` bits overflowing)."""

    params = (Param("bits", "int", default=16, minimum=1, maximum=52, doc="number of bits of the count"),)

    def configure(self):
        self._top = 2 ** self.bits - 1


@register(category="sources")
class CounterLimited(_Counter):
    """Counts the sample hits: 0, 1, ..., upper_limit, then 0 again (Simulink's Counter Limited)."""

    params = (Param("upper_limit", "int", default=7, minimum=0, maximum=2 ** 52,
                    doc="the largest count before wrapping to 0"),)

    def configure(self):
        self._top = self.upper_limit
