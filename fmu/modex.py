"""Model Exchange: the FMU block's derivatives, outputs, event indicators and events over the FMI 2 / FMI 3
Model Exchange functions (set time, states and inputs; get derivatives, outputs and indicators; event mode).

Inputs at the start: the block initializes the FMU when it starts, with the inputs' start
values, for the initial states the engine asks for before any input is known. At its first evaluation, when a
connected input differs from its start value, the FMU is reset and initialized again with the inputs set in
Initialization Mode (as fmpy does); initial states that this changes are used from then on and returned by
the first ``jump``. Discrete inputs: the first output evaluation at or after the last major step that sees a
discrete input changed enters Event Mode at that instant, sets it and iterates, before the outputs are read,
so the row at the change shows the outputs after it (fmpy's input events); derivatives and indicators always
see the discrete inputs the FMU holds. A change first seen at a major step's end is handled there."""
from __future__ import annotations

import math

import numpy as np
from ctypes import byref, c_bool, c_double, c_int

from quadflow.blocks.core.errors import FMUError


def _differs(u, starts) -> bool:
    for value, start in zip(u, starts):
        a, b = np.asarray(value, dtype=float), np.asarray(start, dtype=float)
        if a.shape != b.shape or not np.array_equal(a, b):
            return True
    return False


def bind_model_exchange(block, inst, t0: float, outputs, writers, fail, init) -> None:
    """Initialize the event iteration and put the evaluation functions in place (``block``: a weakref proxy).
    ``writers``: (write_continuous, write_discrete, discrete_changed) of :func:`fmu.transfer.split_writers`;
    ``init``: (the inputs' start values, enter_init, exit_init, reset)."""
    write, write_discrete, discrete_changed = writers
    starts, enter_init, exit_init, reset = init
    F, comp = inst.fmu._functions, inst.comp
    v3 = block._v3
    pre = "fmi3" if v3 else "fmi2"
    nx, nz = block.num_states, block._nz
    set_time = F[f"{pre}SetTime"]
    set_x = F[f"{pre}SetContinuousStates"]
    get_x = F[f"{pre}GetContinuousStates"]
    get_dx = F["fmi3GetContinuousStateDerivatives" if v3 else "fmi2GetDerivatives"]
    get_z = F[f"{pre}GetEventIndicators"]
    enter_event = F[f"{pre}EnterEventMode"]
    enter_ct = F[f"{pre}EnterContinuousTimeMode"]
    completed = F[f"{pre}CompletedIntegratorStep"]
    xbuf, dxbuf, zbuf = (c_double * max(nx, 1))(), (c_double * max(nx, 1))(), (c_double * max(nz, 1))()
    has_inputs = bool(block._in_vars)
    needs_cis = bool(getattr(block._iface, "needsCompletedIntegratorStep", False))
    no_set = not block._can_state
    cis_enter, cis_term = (c_bool(), c_bool()) if v3 else (c_int(), c_int())
    cis_refs = (byref(cis_enter), byref(cis_term))

    def set_all(t, x, u):
        s = set_time(comp, t)
        if s > 1:
            raise fail(f"{pre}SetTime", s, t)
        if nx:
            xbuf[:] = x
            s = set_x(comp, xbuf, nx)
            if s > 1:
                raise fail(f"{pre}SetContinuousStates", s, t)
        if has_inputs:
            write(u, t)

    if v3:
        flags = [c_bool() for _ in range(5)]
        nxt = c_double()
        uds = F["fmi3UpdateDiscreteStates"]
        uds_refs = tuple(byref(f) for f in flags) + (byref(nxt),)

        def discrete_states(t):
            for _ in range(1000):
                s = uds(comp, *uds_refs)
                if s > 1:
                    raise fail("fmi3UpdateDiscreteStates", s, t)
                if flags[1].value:
                    raise FMUError(f"FMU {block._path}: asked to terminate the simulation at t = {t:.9g} s"
                                   f"{inst.say()}")
                if not flags[0].value:
                    return nxt.value if flags[4].value else math.inf
            raise FMUError(f"FMU {block._path}: event iteration did not converge at t = {t:.9g} s")
    else:
        from fmpy.fmi2 import fmi2EventInfo
        info = fmi2EventInfo()
        nds = F["fmi2NewDiscreteStates"]
        info_ref = byref(info)

        def discrete_states(t):
            for _ in range(1000):
                s = nds(comp, info_ref)
                if s > 1:
                    raise fail("fmi2NewDiscreteStates", s, t)
                if info.terminateSimulation:
                    raise FMUError(f"FMU {block._path}: asked to terminate the simulation at t = {t:.9g} s"
                                   f"{inst.say()}")
                if not info.newDiscreteStatesNeeded:
                    return info.nextEventTime if info.nextEventTimeDefined else math.inf
            raise FMUError(f"FMU {block._path}: event iteration did not converge at t = {t:.9g} s")

    def states(t):
        if not nx:
            return ()
        s = get_x(comp, xbuf, nx)
        if s > 1:
            raise fail(f"{pre}GetContinuousStates", s, t)
        return tuple(xbuf)

    poll = nz > 0 and not block.state_events
    domains = [None]      # state_events false: (z > 0) of each indicator after the last major step or event

    def read_domains(t):
        s = get_z(comp, zbuf, nz)
        if s > 1:
            raise fail(f"{pre}GetEventIndicators", s, t)
        return tuple([z > 0.0 for z in zbuf[:nz]])

    def event_iteration(t, enter=True, u=None):
        """Enter Event Mode (unless already in it), set the discrete inputs, iterate to convergence, enter
        Continuous-Time Mode; the continuous states after the event."""
        if enter:
            s = enter_event(comp)
            if s > 1:
                raise fail(f"{pre}EnterEventMode", s, t)
        if u is not None:
            write_discrete(u, t)
        block._next_event = discrete_states(t)
        s = enter_ct(comp)
        if s > 1:
            raise fail(f"{pre}EnterContinuousTimeMode", s, t)
        if poll:
            domains[0] = read_domains(t)
        return states(t)

    # initialization ends in event mode for Model Exchange: settle it, enter continuous time
    block._x0 = event_iteration(t0, enter=False)
    pending = [None]      # (t, states) an event at an output evaluation (or a re-initialization) produced
    last_event = [t0]
    has_discrete = not all(block._in_continuous)

    def start_inputs(t, x, u):
        """The first evaluation: re-initialize with the connected inputs when they are not the start values;
        the states to evaluate with."""
        bind()
        if not has_inputs or not _differs(u, starts):
            return x
        reset()
        for last in block._input_lasts:
            last[0] = None
        enter_init()
        write(u, t0)                            # every input, in Initialization Mode
        write_discrete(u, t0)
        exit_init()
        x0 = event_iteration(t0, enter=False)
        if nx and tuple(x0) != tuple(block._x0):
            pending[0] = (t0, x0)
        block._x0 = x0
        return x0 if pending[0] is not None else x

    def current(t, x):
        p = pending[0]
        return p[1] if p is not None and p[0] == t else x

    def me_out(t, x, u):
        x = current(t, x)
        set_all(t, x, u)
        if has_discrete and t >= last_event[0] and t >= block._t_last and discrete_changed(u, t):
            xs = event_iteration(t, u=u)        # a discrete input changed: Event Mode at this instant
            last_event[0] = t
            if nx and tuple(xs) != tuple(x):
                pending[0] = (t, xs)
        return outputs(t)

    def der(t, x, u):
        set_all(t, current(t, x), u)
        s = get_dx(comp, dxbuf, nx)
        if s > 1:
            raise fail("fmi3GetContinuousStateDerivatives" if v3 else "fmi2GetDerivatives", s, t)
        return dxbuf[:nx]

    def zc(t, x, u):
        set_all(t, current(t, x), u)
        s = get_z(comp, zbuf, nz)
        if s > 1:
            raise fail(f"{pre}GetEventIndicators", s, t)
        return zbuf[:nz]

    def event(t, x, u):
        pending[0] = None
        set_all(t, x, u)
        last_event[0] = t
        return event_iteration(t, u=u)

    def step_done(t, x, u):
        """At a major step: completedIntegratorStep, and an event if it asks for one (a step event) or a
        discrete input changed (an external event: FMI 3.0 section 3.1, "the importer plans discrete changes to
        inputs"); discrete inputs are set in Event Mode only. (Time events are not handled here: the engine
        stops at nextEventTime and calls ``on_time_event`` there.) States an event at this instant's output
        evaluation changed are returned."""
        p, pending[0] = pending[0], None
        if p is not None and p[0] == t:
            x = p[1]
        set_all(t, x, u)
        block._t_last = t
        enter = False
        if needs_cis:
            s = completed(comp, no_set, *cis_refs)
            if s > 1:
                raise fail(f"{pre}CompletedIntegratorStep", s, t)
            if cis_term.value:
                raise FMUError(f"FMU {block._path}: asked to terminate the simulation at t = {t:.9g} s"
                               f"{inst.say()}")
            enter = bool(cis_enter.value)
        if poll and read_domains(t) != domains[0]:
            enter = True      # a state event seen at the step's end (FMI 3.0 section 3.1: a domain change)
        if enter or discrete_changed(u, t):
            last_event[0] = t
            return event_iteration(t, u=u)
        return x if p is not None and p[0] == t else None

    def first(func, major: bool = False, with_x: bool = True):
        """``func`` behind the first evaluation's re-initialization (only at t0; a major step elsewhere is a
        start time the FMU was not initialized at)."""
        def call(t, *args):
            at_start = abs(t - t0) <= 1e-9 * max(1.0, abs(t0))
            if major and not at_start:
                raise FMUError(f"parameter 'start_time': FMU {block._path} was initialized at t = {t0:g} s "
                               f"but the simulation starts at t = {t:g} s; set start_time to the solver's start")
            x, u = args if with_x else ((), args[0])
            if at_start:
                x = start_inputs(t, x, u)
            return func(t, x, u) if with_x else func(t, u)
        return call

    def bind():
        block._me_out = me_out
        block._der = der
        block._zc = zc
        block._event = event
        if nx:
            block._jump = step_done
        else:
            block._update = lambda t, u: step_done(t, (), u)

    block._me_out = first(me_out)
    block._der = first(der)
    block._zc = first(zc)
    block._event = first(event)
    if nx:
        block._jump = first(step_done, major=True)
    else:
        block._update = first(lambda t, u: step_done(t, (), u), major=True, with_x=False)
