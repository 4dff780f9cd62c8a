"""Zero-crossing modes: how a block whose output switches with its input (Saturation, Dead Zone, Abs, Sign,
Switch, MinMax, Relay, Hit Crossing) switches exactly where its input crosses a switching point.

In continuous time such a block keeps one mode per element (which branch of its function is active) as a state
with no derivative (``num_mode_states``). Simulink's semantics: at a major step the block outputs its true
function and sets its modes from its input (``jump``); within a step (solver stages, the zero-crossing search)
it outputs the branch its modes hold, a smooth extension, so the solver never integrates across a kink; its
zero-crossing functions (input minus switching point) locate the crossing in time, and the event switches the
mode there (``on_zero_crossing``), after which the step goes on from the located time. In discrete time, fed by
constants, or with ``zero_crossing: false`` the block has no modes and switches at whatever instant its input
gets there.

An input that sits exactly on a switching point is the one case a sign test cannot place: at an event the mode
goes to the side the crossing came to (a tie toggles it), at a major step a mode that is valid on the point is
kept, so a signal that lands on a threshold and leaves it is followed from the crossing's own event.
"""
from __future__ import annotations

from quadflow.blocks.core.base import Param, SampleTime
from quadflow.blocks.core.kernel import KernelBlock, Kernels, kernel

ZERO_CROSSING = Param("zero_crossing", "bool", default=True,
                      doc="in continuous time, locate where the input crosses a switching point and switch there "
                          "(Simulink's 'enable zero-crossing detection'); false: switch at any solver stage")


class ModeSwitched(KernelBlock):
    """A KernelBlock with zero-crossing modes in continuous time: ``mode_kernels()`` gives (kernels, number of
    modes, directions) for the continuous case (None: no modes for this configuration) and ``mode_initial()``
    the modes before the first major step; the kernels ``output_shapes`` sets are the block's without modes."""

    zero_crossing: bool = True
    _modes: bool = False

    def mode_kernels(self) -> tuple[Kernels, int, tuple] | None:
        raise NotImplementedError

    def mode_initial(self) -> list[float]:
        return [0.0] * self.num_states

    def rate_resolved(self, rate: SampleTime) -> None:
        found = self.mode_kernels() if self.zero_crossing and rate.kind == "continuous" else None
        self._modes = found is not None
        if found is None:
            self.num_states = self.num_mode_states = 0
            self.zero_crossing_directions = ()
            return
        self.kernels, n, self.zero_crossing_directions = found
        self.num_states = self.num_mode_states = n

    def initial_state(self):
        return self.mode_initial() if self._modes else []


@kernel
def no_derivative(x):
    """Modes do not move between events."""
    z = [0.0] * len(x)
    return tuple(z)


# ---- a band [lo, hi] (Saturation, Dead Zone): mode 1 above hi, -1 below lo, 0 inside
@kernel
def band_mode(lo, hi, u, m):
    """The mode at a major step; on a limit, the mode m is kept if it is valid there (else inside, 0)."""
    if u > hi:
        return 1.0
    if u < lo:
        return -1.0
    if u > lo and u < hi:
        return 0.0
    if u == hi and m > -0.5:
        return m
    if u == lo and m < 0.5:
        return m
    return 0.0


@kernel
def band_mode_at_event(lo, hi, u, m):
    """The mode after a crossing of lo or hi; on a limit, the side the crossing came to (from m, the other)."""
    if u > hi:
        return 1.0
    if u < lo:
        return -1.0
    if u > lo and u < hi:
        return 0.0
    if u == hi:
        return 0.0 if m > 0.5 else 1.0
    return 0.0 if m < -0.5 else -1.0


@kernel
def band_zero_crossings(P, x, u):
    """u - hi for each element, then u - lo (P = (lo, hi), one limit per element)."""
    lo, hi = P
    n = len(x)
    z = [0.0] * (2 * n)
    for k in range(n):
        z[k] = u[k] - hi[k]
        z[n + k] = u[k] - lo[k]
    return tuple(z)


@kernel
def band_on_zero_crossing(P, x, index, u):
    lo, hi = P
    k = index % len(x)
    y = list(x)
    y[k] = band_mode_at_event(lo[k], hi[k], u[k], x[k])
    return tuple(y)


@kernel
def band_jump(P, x, u):
    lo, hi = P
    y = list(x)
    for k in range(len(x)):
        y[k] = band_mode(lo[k], hi[k], u[k], x[k])
    return tuple(y)


# ---- a sign (Abs, Sign): mode 1 for u > 0, -1 for u < 0
@kernel
def sign_mode(u, m):
    """The mode at a major step; at 0 the mode is kept."""
    if u > 0.0:
        return 1.0
    if u < 0.0:
        return -1.0
    return m


@kernel
def sign_mode_at_event(u, m):
    """The mode after u crossed 0; at 0, the side the crossing came to."""
    if u > 0.0:
        return 1.0
    if u < 0.0:
        return -1.0
    return 0.0 - m


@kernel
def sign_zero_crossings(x, u):
    return u


@kernel
def sign_on_zero_crossing(x, index, u):
    y = list(x)
    y[index] = sign_mode_at_event(u[index], x[index])
    return tuple(y)


@kernel
def sign_jump(x, u):
    y = list(x)
    for k in range(len(x)):
        y[k] = sign_mode(u[k], x[k])
    return tuple(y)
