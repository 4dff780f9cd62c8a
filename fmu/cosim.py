"""Co-Simulation: the FMU block's ``update`` as one fmi2DoStep / fmi3DoStep per sample hit.

The instance stays in Initialization Mode until the block's first evaluation at the start time: its inputs
are set there, then initialization ends and the outputs are read (FMI 2.0 section 4.2.4, FMI 3.0 section
4.2.1: inputs may be set in Initialization Mode), so the first row shows the outputs of the connected inputs,
not of their start values (fmpy's first row is the same)."""
from __future__ import annotations

from ctypes import byref, c_bool, c_double

from quadflow.blocks.core.errors import FMUError


#: the block's outputs before its first evaluation (initialization not yet ended)
PENDING = object()


def bind_cosim(block, inst, t0: float, outputs, write, fail, exit_init) -> None:
    """Put the initialization at the first evaluation and the step function in place (``block`` is a weakref
    proxy; ``exit_init`` ends Initialization Mode)."""
    F, comp = inst.fmu._functions, inst.comp
    v3 = block._v3
    block._y = PENDING

    def initialize(t, u):
        if abs(t - t0) > 1e-9 * max(1.0, abs(t0)):
            raise FMUError(f"parameter 'start_time': FMU {block._path} was initialized at t = {t0:g} s but "
                           f"the simulation starts at t = {t:g} s; set start_time to the solver's start")
        write(u, t0)            # every input, in Initialization Mode
        exit_init()
        block._y = outputs(t0)
    block._init_outputs = initialize
    do_step = F["fmi3DoStep" if v3 else "fmi2DoStep"]
    h = float(block._step)
    no_set = not block._can_state
    if v3:
        ev, term, early, last = c_bool(), c_bool(), c_bool(), c_double()
        refs = (byref(ev), byref(term), byref(early), byref(last))

        def update(t, u):
            write(u, t)
            s = do_step(comp, t, h, no_set, *refs)
            if s > 1:
                raise fail(f"fmi3DoStep (step {h:g} s)", s, t,
                           f", last successful time {last.value:.9g} s" if s == 2 else "")
            if term.value:
                raise FMUError(f"FMU {block._path}: asked to terminate the simulation at t = "
                               f"{t + h:.9g} s (fmi3DoStep){inst.say()}")
            block._y = outputs(t)
            block._t_last = t + h
    else:
        get_real_status = F["fmi2GetRealStatus"]

        def update(t, u):
            write(u, t)
            s = do_step(comp, t, h, no_set)
            if s > 1:
                extra = ""
                if s == 2:
                    last = c_double()
                    try:
                        if get_real_status(comp, 2, byref(last)) <= 1:   # fmi2LastSuccessfulTime
                            extra = f", last successful time {last.value:.9g} s"
                    except Exception:
                        pass
                raise fail(f"fmi2DoStep (step {h:g} s)", s, t, extra)
            block._y = outputs(t)
            block._t_last = t + h

    def first_update(t, u):
        if block._y is PENDING:
            initialize(t, u)
        update(t, u)
    block._update = block._first_call(first_update, t0)

    def now(t, u):      # outputs with direct feedthrough: this sample's inputs first (see fmu/block.py)
        if block._y is PENDING:
            initialize(t, u)
        write(u, t)
        block._y = outputs(t)
        return block._y
    block._now = now
