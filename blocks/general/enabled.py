"""The blocks the loader adds to an enabled subsystem (runner/model/diagram.py): its enable gate and, for
``outputs_when_disabled: reset``, one output block per outport. They are not in the block library: a diagram
declares an enable on the subsystem (``enable:``), never these blocks.

The gate outputs 1.0 while the subsystem is enabled and 0.0 while it is disabled; the engines run the
subsystem's blocks (outputs, updates, derivatives) only while it reads above 0 (runner/plan/compiler.py's
``Plan.enabled_by``). In continuous time the gate is a zero-crossing block (blocks/core/modes.py): its mode is
the enabled state, set from the enable signal at every major step, held within a step, and switched where the
enable signal crosses 0, located in time by the engine's zero-crossing search. In discrete time it reads its
input at its own hits.
"""
from __future__ import annotations

from quadflow.blocks.core.base import Port
from quadflow.blocks.core.kernel import KernelBlock, KernelState, Kernels, kernel
from quadflow.blocks.core.modes import ModeSwitched, no_derivative


@kernel
def gate_plain(u):
    """Enabled (1.0) while the enable signal is above 0."""
    return 1.0 if u > 0.0 else 0.0


@kernel
def gate_moded(x, major, u):
    """The enable's true value at a major step, the mode within a step."""
    if major > 0.5:
        return 1.0 if u > 0.0 else 0.0
    return x[0]


@kernel
def gate_jump(x, u):
    """The mode at a major step: enabled while the enable signal is above 0 (0 itself disables)."""
    return (1.0 if u > 0.0 else 0.0,)


@kernel
def gate_zero_crossings(x, u):
    return (u,)


@kernel
def gate_on_zero_crossing(x, index, u):
    """After the enable crossed 0: enabled above it, disabled at or below it."""
    return (1.0 if u > 0.0 else 0.0,)


@kernel
def gate_previous(d, u):
    """The enabled state of this major step, kept as the previous one of the next (for a reset on enabling);
    the rest of d (the subsystem's initial states) is kept."""
    y = list(d)
    y[0] = 1.0 if u > 0.0 else 0.0
    return tuple(y)


class EnableGate(ModeSwitched):
    """An enabled subsystem's gate: 1.0 while its enable signal is above 0, else 0.0 (see the module).

    With ``track_previous`` the gate keeps the enabled state of the previous major step as its discrete state,
    so that the engines can reset the subsystem's states on the step it is enabled again; the rest of that
    state is the initial values they are reset to (filled in by the plan at the start of a run,
    ``Plan.start_blocks``)."""

    type_name = "EnableGate"
    inputs = (Port("in"),)
    outputs = (Port("out"),)

    def __init__(self, name: str, track_previous: bool = False, **kw):
        super().__init__(name=name, **kw)
        self.track_previous = bool(track_previous)
        self.kernels = self._with_previous(Kernels(output=gate_plain))

    def _with_previous(self, ks: Kernels) -> Kernels:
        if not self.track_previous:
            return ks
        return Kernels(output=ks.output, derivative=ks.derivative, jump=ks.jump, zero_crossings=ks.zero_crossings,
                       on_zero_crossing=ks.on_zero_crossing, update=gate_previous)

    def output_shapes(self, input_shapes):
        if input_shapes[0] not in ((), "any", (1,)):
            raise ValueError(f"an enable signal must be a scalar, got shape {tuple(input_shapes[0])}")
        return [()]

    def mode_kernels(self):
        return (self._with_previous(Kernels(output=gate_moded, derivative=no_derivative, jump=gate_jump,
                                            zero_crossings=gate_zero_crossings,
                                            on_zero_crossing=gate_on_zero_crossing)), 1, (0,))

    def rate_resolved(self, rate):
        super().rate_resolved(rate)
        if not self._modes:
            self.kernels = self._with_previous(Kernels(output=gate_plain))

    def mode_initial(self):
        return [0.0]

    def kernel_state(self) -> KernelState:
        return KernelState((), (0.0,) if self.track_previous else ())


@kernel
def held_or_initial_scalar(P, u, g):
    """The subsystem's output while enabled, its initial value while disabled."""
    return u if g > 0.0 else P[0]


@kernel
def held_or_initial_vector(P, u, g):
    n = len(u)
    y = [0.0] * n
    for k in range(n):
        y[k] = u[k] if g > 0.0 else P[0][k]
    return tuple(y)


class EnabledOutput(KernelBlock):
    """An enabled subsystem's outport with ``outputs_when_disabled: reset``: the subsystem's value while it is
    enabled, ``initial`` while it is disabled."""

    type_name = "EnabledOutput"
    inputs = (Port("in", shape="any"), Port("enable"))
    outputs = (Port("out", shape="any"),)

    def __init__(self, name: str, initial=0.0, **kw):
        super().__init__(name=name, **kw)
        self.initial = initial

    def output_shapes(self, input_shapes):
        shape = input_shapes[0] if input_shapes[0] != "any" else ()
        self._shape = tuple(shape)
        size = 1
        for k in self._shape:
            size *= k
        init = self.initial
        if isinstance(init, (list, tuple)):
            vals = [float(v) for v in init]
            if len(vals) not in (1, size) or (self._shape == () and len(vals) != 1):
                raise ValueError(f"initial has {len(vals)} values, the outport carries {size}")
        else:
            vals = [float(init)]
        if len(self._shape) > 1:
            raise ValueError("outputs_when_disabled: reset takes scalar and vector outports")
        self._values = vals * size if len(vals) == 1 else vals
        self.kernels = Kernels(output=held_or_initial_scalar if self._shape == () else held_or_initial_vector)
        return [self._shape]

    def kernel_state(self) -> KernelState:
        if self._shape == ():
            return KernelState((self._values[0],))
        return KernelState((tuple(self._values),))


#: trigger_type -> the code a trigger gate's P holds
TRIGGER_TYPES = {"rising": 1.0, "falling": -1.0, "either": 0.0}


@kernel
def trigger_edge(code, prev, u):
    """1.0 when the trigger went from prev to u across 0 in the direction ``code`` (1 rising: from below 0 to
    0 or above, or from 0 to above; -1 falling, the mirror; 0 either), else 0.0."""
    rising = (prev < 0.0 and u >= 0.0) or (prev == 0.0 and u > 0.0)
    falling = (prev > 0.0 and u <= 0.0) or (prev == 0.0 and u < 0.0)
    if code > 0.5:
        return 1.0 if rising else 0.0
    if code < -0.5:
        return 1.0 if falling else 0.0
    return 1.0 if rising or falling else 0.0


@kernel
def trigger_plain(P, d, u):
    """At a hit: an edge since the previous hit (none at the first, as Simulink's default initial trigger state)."""
    if d[1] < 0.5:
        return 0.0
    return trigger_edge(P[0], d[0], u)


@kernel
def trigger_moded(P, x, u):
    """Continuous time: an edge from the trigger's sign at the last major step or event (the mode; 2.0 before
    the first) to its value now. The engines run the subsystem at the crossing's event (and at a major step
    that finds an edge no event located)."""
    if x[0] > 1.5:
        return 0.0
    return trigger_edge(P[0], x[0], u)


@kernel
def trigger_update(d, u):
    """The trigger's value of this step, the previous one of the next."""
    return (u, 1.0)


@kernel
def trigger_jump(x, u):
    return (1.0 if u > 0.0 else (-1.0 if u < 0.0 else 0.0),)


@kernel
def trigger_on_zero_crossing(x, index, u):
    return (1.0 if u > 0.0 else (-1.0 if u < 0.0 else 0.0),)


class TriggerGate(ModeSwitched):
    """A triggered subsystem's gate: 1.0 when its trigger signal has crossed 0 in the direction of
    ``trigger_type``, else 0.0; the subsystem's blocks run then only. In discrete time it compares its input
    with the previous hit's (its d). In continuous time the trigger's crossing of 0 is a zero crossing: the
    mode is the trigger's sign at the last major step or event, and the engines run the subsystem (outputs and
    updates) at the crossing's event, located in time, before the mode takes the new sign."""

    type_name = "TriggerGate"
    inputs = (Port("in"),)
    outputs = (Port("out"),)

    def __init__(self, name: str, trigger_type: str = "rising", **kw):
        super().__init__(name=name, **kw)
        self.trigger_type = trigger_type
        self.kernels = Kernels(output=trigger_plain, update=trigger_update)

    def output_shapes(self, input_shapes):
        if input_shapes[0] not in ((), "any", (1,)):
            raise ValueError(f"a trigger signal must be a scalar, got shape {tuple(input_shapes[0])}")
        return [()]

    def mode_kernels(self):
        return (Kernels(output=trigger_moded, derivative=no_derivative, jump=trigger_jump,
                        zero_crossings=gate_zero_crossings, on_zero_crossing=trigger_on_zero_crossing), 1, (0,))

    def rate_resolved(self, rate):
        super().rate_resolved(rate)
        if not self._modes:
            self.kernels = Kernels(output=trigger_plain, update=trigger_update)

    def mode_initial(self):
        return [2.0]          # no sign yet: no edge at the first evaluation (Simulink's default)

    def kernel_state(self) -> KernelState:
        return KernelState((TRIGGER_TYPES[self.trigger_type],), () if self._modes else (0.0, 0.0))
