"""The FMU block: a Functional Mock-up Unit (FMI 2.0 or 3.0, Co-Simulation or Model Exchange) in a diagram.

    plant: {type: FMU, file: plant.fmu}                                   # Co-Simulation if it has it
    ball:  {type: FMU, file: ball.fmu, kind: me, parameters: {e: 0.8}}     # Model Exchange

Parameters
    file        the .fmu (relative to the diagram)
    kind        auto (Co-Simulation if the FMU has it, else Model Exchange) | cs | me
    sample_time Co-Simulation communication step in s, like every block's sample time (default: the FMU's
                DefaultExperiment stepSize), offset to start_time (hits at start_time + k sample_time);
                ``step`` is its former name, still accepted (not both)
    parameters  mapping variable name -> value, set after instantiation, before initialization: parameters
                (fixed or tunable) and variables with an exact/approx start value (e.g. a state's start)
    inputs, outputs
                comma-separated variable names to expose as ports (default: every input / output variable);
                outputs may also name local variables
    start_time  the time the FMU is initialized at (give the solver's start if it is not 0)
    tolerance   passed to the FMU at setup (its internal solver, Co-Simulation), default undefined
    logging     switch the FMU's debug logging on and print its messages to stderr
    validate    validate modelDescription.xml against the FMI schema (default true)
    max_unpacked_mb, max_members
                the archive is refused before anything is extracted if it unpacks to more than max_unpacked_mb
                MB (default 256) or has more than max_members members (default 20000); a member with an
                absolute path or '..', a symbolic link, or a member over 1 MiB packed more than 200 times (a
                zip bomb) is always refused; extraction counts the bytes it writes against the same limit

Ports: one port per input / output variable, named by :func:`fmu.info.port_name` (an identifier is kept;
otherwise runs of other characters become "_": der(x) -> der_x, a.b[1] -> a_b_1; duplicates get _2, ...); an FMI 3
array variable is a vector or matrix port of its shape (elements row-major). Values on the wires are floats:
Integer/Enumeration variables are read as floats and written rounded half away from zero, checked against the
type's range, the declared min/max and the enumeration's items (a value that does not fit stops the run with the
variable, time and value); Booleans are 1.0/0.0 and written as "non-zero". Unit and start value come from the
model description; an unconnected input keeps its start value.

Co-Simulation: the block is discrete with ``sample_time`` h; ``update(t, u)`` sets the inputs and calls
doStep(t, h) at the engine's exact tick times. An input that a selected output declares it depends on (the model
structure's ``dependencies``) has direct feedthrough: at each sample ``output(t, u)`` sets the inputs first, then
reads the outputs (which the FMU computes with them). Other outputs are those after the last step, and inputs
that no output declares act at the next sample. At the start the instance stays in Initialization Mode until
the block's first evaluation, which sets the inputs it receives there and then ends initialization (fmpy's first
row is the same); an input without direct feedthrough whose driver the engine evaluates later (a feedback
loop, or the driver after the FMU in the diagram) gives its start value then. An FMU that declares no
dependencies is read that way throughout (taking unknown dependencies as direct feedthrough would make every such
FMU in a feedback loop an algebraic loop).

Model Exchange: the block is continuous with the FMU's continuous states. ``derivative``/``output`` set time,
states and inputs and read derivatives / outputs. Each event indicator is a zero crossing (either direction);
at a crossing the FMI event iteration runs and the (possibly re-initialized) states are returned. At each major
step ``jump`` calls completedIntegratorStep (when the FMU asks for it) and handles the step event it may ask for.
Time events: the block announces the FMU's nextEventTime to the engine (``next_time_event``), which splits or
clamps its step to land on it exactly and calls ``on_time_event`` there; the row logged at an event instant shows
the values after the event (as a Co-Simulation FMU's outputs at a communication point).
``state_events: false``: the indicators are not zero crossings; they are read at every major step, and one whose
domain (z > 0 or z <= 0) differs from the previous major step's is an event handled at that step's end, after its
outputs (the row at that instant shows the values before the event, as for a native block's jump()). Events are
then late by up to one step but never lost.
Inputs: at the start the connected inputs are set in Initialization Mode (fmu/modex.py re-initializes the FMU
when they differ from their start values). A continuous input (floating point, variability continuous) is set in
Continuous-Time Mode before every evaluation. A discrete input (variability discrete, or an
Integer/Boolean/Enumeration) is set in Event Mode only (FMI 2.0 section 3.2.3, FMI 3.0 section 3.2.1): the first
output evaluation at or after the last major step that sees it changed enters Event Mode at that instant, sets
it and iterates the event, then reads the outputs, so the row at the change shows the outputs after it, as
fmpy's input events do; derivatives and indicators see the value the FMU holds, and a change first seen at a
major step's end is handled there. Either kind has direct feedthrough unless the model structure says no
selected output depends on it.

Resources: ``start()`` extracts the FMU into a temporary folder, loads it and instantiates it; ``finish()``
(called by the engine after every run, also a failed or interrupted one) terminates and frees the instance and
removes the folder. A weakref finalizer (run at interpreter exit at the latest) does the same if ``finish`` is
never called. ``open_instances()`` lists what is currently alive (for tests).

FMU state: ``save_state()`` returns a token and ``restore_state(token)`` rolls the FMU back to it (FMUs with
canGetAndSetFMUstate only); tokens are freed when the instance is.
"""
from __future__ import annotations

import math
import weakref
from ctypes import byref, c_void_p
from fractions import Fraction
from pathlib import Path

from quadflow.blocks.core.base import CONTINUOUS, Block, Param, Port, SampleTime, discrete, register
from quadflow.blocks.core.errors import FMUError, ParameterError

from .cosim import PENDING, bind_cosim
from .info import MAX_MEMBERS, MAX_UNPACKED_MB, FMUInfo, check_sizes, port_names, read_fmu, unit_of
from .instance import STATUS, FMUStateToken, _Instance, fmi2_callbacks, fmi3_logger, open_instances
from .modex import bind_model_exchange
from .transfer import reader, split_writers, write_one, writer
from .variables import (check_parameters, continuous_input, declared_feedthrough, input_feedthrough,
                        port_default, port_doc, select_variables, state_starts)

__all__ = ["FMU", "FMUStateToken", "open_instances"]


def _check_mapping(value):
    if value is None or isinstance(value, dict):
        return None
    return f"expected a mapping of FMU variable names to values, got {value!r}"


@register(category="fmu")
class FMU(Block):
    """A Functional Mock-up Unit (FMI 2.0/3.0, Co-Simulation or Model Exchange); ports from its model description."""

    params = (
        Param("file", "path", doc="the .fmu file (relative to the diagram)"),
        Param("kind", "choice", default="auto", choices=("auto", "cs", "me"),
              doc="cs Co-Simulation, me Model Exchange, auto: cs if the FMU has it"),
        Param("sample_time", "time", default=None, unit="s", minimum=0, exclusive_minimum=True,
              doc="Co-Simulation communication step, the block's sample time; default the FMU's "
                  "DefaultExperiment stepSize"),
        Param("step", "time", default=None, unit="s", minimum=0, exclusive_minimum=True,
              doc="the former name of sample_time, still accepted (give one of the two)"),
        Param("parameters", "any", default=None, check=_check_mapping,
              doc="{variable: value} set before initialization (parameters, start values)"),
        Param("inputs", "str", default=None, doc="comma-separated input variables to expose (default all)"),
        Param("outputs", "str", default=None, doc="comma-separated variables to expose as outputs (default all "
                                                   "outputs)"),
        Param("start_time", "time", default=0, unit="s", doc="the FMU's start time (the solver's start)"),
        Param("tolerance", "float", default=None, doc="relative tolerance for the FMU's own solver"),
        Param("logging", "bool", default=False, doc="FMU debug logging, printed to stderr"),
        Param("validate", "bool", default=True, doc="validate modelDescription.xml against the FMI schema"),
        Param("max_unpacked_mb", "float", default=MAX_UNPACKED_MB, unit="MB", minimum=0, exclusive_minimum=True,
              doc="refuse an archive that unpacks to more (checked before extraction)"),
        Param("max_members", "int", default=MAX_MEMBERS, minimum=1,
              doc="refuse an archive with more members (checked before extraction)"),
        Param("state_events", "bool", default=True,
              doc="Model Exchange: locate the FMU's event indicators as zero crossings; false: read them at the "
                  "major steps only, and an indicator that changed sign since the previous one is an event at "
                  "that step's end (as a native block's jump())"),
    )
    default_sample_time = None   # from the kind: discrete `step` (cs) or continuous (me)

    # ------------------------------------------------------------------------------------------ configure
    def configure(self):
        sel_in, sel_out = self.inputs, self.outputs   # the params; the names are reused for the port tuples
        self.inputs, self.outputs = (), ()
        self.file = Path(self.file)
        self._path = self.file
        info = read_fmu(self.file, validate=self.validate, max_unpacked_mb=self.max_unpacked_mb,
                        max_members=self.max_members)
        self._info: FMUInfo = info
        md = info.md
        self._v3 = not md.fmiVersion.startswith("2")
        kinds = info.kinds
        kind = self.kind
        if kind == "auto":
            kind = "cs" if "cs" in kinds else ("me" if "me" in kinds else "")
            if not kind:
                raise FMUError(f"FMU {self._path}: only Scheduled Execution, which quadflow does not run")
        elif kind not in kinds:
            have = " and ".join({"cs": "Co-Simulation", "me": "Model Exchange", "se": "Scheduled Execution"}[k]
                                for k in kinds)
            raise FMUError(f"parameter 'kind': FMU {self._path} has no "
                           f"{'Co-Simulation' if kind == 'cs' else 'Model Exchange'} interface (it has {have})")
        self._kind = kind
        self._cs = kind == "cs"
        self._iface = info.interface(kind)
        check_sizes(info, kind, md.modelVariables)      # a hostile model description: absurd sizes refused
        self._ident = self._iface.modelIdentifier
        info.library_member(self._ident)    # FMUError when there is no binary for this platform
        self._can_state = bool(getattr(self._iface, "canGetAndSetFMUstate", False))

        # ports
        variables = [v for v in md.modelVariables if getattr(v, "alias", None) is None]
        self._in_vars = select_variables(info, sel_in, [v for v in variables if v.causality == "input"], "inputs",
                                     only_inputs=True)
        self._out_vars = select_variables(info, sel_out, [v for v in variables if v.causality == "output"], "outputs")
        self._in_continuous = [continuous_input(v) for v in self._in_vars]
        if self._cs:   # direct feedthrough where the model structure declares it (see the module docstring)
            feed = declared_feedthrough(md, self._in_vars, self._out_vars)
        else:   # discrete inputs too: they are set in Event Mode before the outputs are read (fmu/modex.py)
            feed = input_feedthrough(md, self._in_vars, self._out_vars)
        in_names = port_names([v.name for v in self._in_vars])
        out_names = port_names([v.name for v in self._out_vars])
        self.inputs = tuple(Port(n, shape=tuple(v.shape or ()), feedthrough=f, optional=True,
                                 default=port_default(v), unit=unit_of(v), doc=port_doc(n, v))
                            for n, v, f in zip(in_names, self._in_vars, feed))
        self.outputs = tuple(Port(n, shape=tuple(v.shape or ()), unit=unit_of(v), doc=port_doc(n, v))
                             for n, v in zip(out_names, self._out_vars))

        # parameters from the diagram
        self._settings = check_parameters(info, self.parameters or {}, variables)

        # rate and states: sample_time (or its former name, step) is the Co-Simulation communication step
        given = self.sample_time if not isinstance(self.sample_time, SampleTime) else None
        if given is not None and self.step is not None:
            raise ParameterError("parameter 'step': the former name of 'sample_time'; give sample_time alone")
        key = "step" if self.step is not None else "sample_time"
        given = self.step if self.step is not None else given
        if self._cs:
            step = given
            if step is None:
                de = md.defaultExperiment
                if de is None or de.stepSize is None:
                    raise FMUError(f"parameter 'sample_time': FMU {self._path} has no DefaultExperiment stepSize; "
                                   f"set sample_time (the communication step in seconds)")
                step = Fraction(de.stepSize)
                if step <= 0:
                    raise FMUError(f"parameter 'sample_time': the FMU's DefaultExperiment stepSize is "
                                   f"{de.stepSize}; set a positive sample_time")
            self._step = step
            # sample hits at start_time + k step (FMI: the first doStep starts at the FMU's start time)
            self.sample_time = discrete(step, Fraction(self.start_time) % step)
            self.num_states = 0
            self.output = self._cs_output_now if any(p.feedthrough for p in self.inputs) else self._cs_output
        else:
            if given is not None:
                raise ParameterError(f"parameter '{key}': only for Co-Simulation (this block runs the FMU's Model "
                                     f"Exchange interface, integrated by the diagram's solver)")
            self.sample_time = CONTINUOUS
            self.num_states = int(md.numberOfContinuousStates)
            self._nz = int(md.numberOfEventIndicators)
            self.zero_crossing_directions = (0,) * self._nz if self.state_events else ()
            if self.num_states:
                self.output = self._me_output
                self.derivative = self._me_derivative
            else:
                self.output = self._me_output_nox
            self._x_start = state_starts(md)
        self._inst: _Instance | None = None
        self._finalizer = None
        self._unbind()

    # ---------------------------------------------------------------------------------- engine interface
    @property
    def has_update(self) -> bool:
        return self._cs or self.num_states == 0

    @property
    def has_jump(self) -> bool:
        return (not self._cs) and self.num_states > 0

    def initial_state(self):
        if self._inst is not None and self._x0 is not None:
            return list(self._x0)
        return list(self._x_start) if not self._cs else []

    def start(self):
        self.finish()
        inst = _Instance(self._path, self.name or self._ident, self.logging, (self.max_unpacked_mb, self.max_members))
        self._inst = inst
        self._finalizer = weakref.finalize(self, inst.release)
        try:
            self._open(inst)
        except BaseException:
            self.finish()
            raise

    def finish(self):
        inst, self._inst = self._inst, None
        if self._finalizer is not None:
            self._finalizer.detach()
            self._finalizer = None
        if inst is not None:
            inst.release()
        self._unbind()

    def update(self, t, *u):
        self._update(t, u)

    def jump(self, t, x, *u):
        return self._jump(t, x, u)

    def zero_crossings(self, t, x, *u):
        return self._zc(t, x, u)

    def on_zero_crossing(self, t, x, index, *u):
        return self._event(t, x, u)

    @property
    def has_time_events(self) -> bool:
        """Model Exchange: the FMU's nextEventTime is a time event the engine lands on (runner/interpreted/engine.py)."""
        return not self._cs

    def next_time_event(self) -> float:
        """The nextEventTime of the last event iteration (inf when the FMU defined none)."""
        return self._next_event

    def on_time_event(self, t, x, *u):
        """At t = nextEventTime: set time, states and inputs, enter Event Mode, iterate, back to Continuous-Time
        Mode; the states after the event (FMI 2.0 section 3.2.2, FMI 3.0 section 3.2.1: the importer must call
        EnterEventMode when time has reached nextEventTime)."""
        return self._event(t, x, u)

    def _cs_output(self, t, *u):
        y = self._y
        if y is PENDING:              # the first evaluation: the inputs in Initialization Mode (fmu/cosim.py)
            self._init_outputs(t, u)
            y = self._y
        return y

    def _cs_output_now(self, t, *u):
        return self._now(t, u)

    def _me_output(self, t, x, *u):
        return self._me_out(t, x, u)

    def _me_output_nox(self, t, *u):
        return self._me_out(t, (), u)

    def _me_derivative(self, t, x, *u):
        return self._der(t, x, u)

    # ------------------------------------------------------------------------------------- FMU state
    def save_state(self) -> FMUStateToken:
        """Save the FMU's current state (getFMUState); returns a token for :meth:`restore_state`."""
        inst = self._running("save_state")
        if not self._can_state:
            raise FMUError(f"FMU {self._path}: cannot save its state (canGetAndSetFMUstate is false)")
        ptr = c_void_p()
        name = "fmi3GetFMUState" if self._v3 else "fmi2GetFMUstate"
        self._check(inst.fmu._functions[name](inst.comp, byref(ptr)), name, None)
        token = FMUStateToken(ptr, inst.key, self._t_last, self._y, self._next_event)
        inst.tokens.append(token)
        return token

    def restore_state(self, token: FMUStateToken) -> None:
        """Roll the FMU back to a state saved by :meth:`save_state` in this run."""
        inst = self._running("restore_state")
        if not isinstance(token, FMUStateToken) or token.owner != inst.key or token.ptr is None:
            raise FMUError(f"FMU {self._path}: restore_state needs a token saved by this block in this run")
        name = "fmi3SetFMUState" if self._v3 else "fmi2SetFMUstate"
        self._check(inst.fmu._functions[name](inst.comp, token.ptr), name, token.time)
        self._y, self._next_event, self._t_last = token.outputs, token.next_event, token.time
        for last in self._input_lasts:  # the restored FMU may hold other input values: send them again
            last[0] = None

    def _running(self, what: str) -> _Instance:
        if self._inst is None or self._inst.comp is None:
            raise FMUError(f"FMU {self._path}: {what} needs a running instance (between start and finish)")
        return self._inst

    # -------------------------------------------------------------------------------------- internals
    def _unbind(self):
        def not_started(*args):
            raise FMUError(f"FMU {self._path}: not instantiated (start() was not called or the run is over)")
        self._update = self._jump = self._zc = self._event = self._me_out = self._der = self._now = not_started
        self._init_outputs = not_started
        self._y = tuple(0.0 for _ in self.outputs) if len(self.outputs) != 1 else 0.0
        self._x0 = None
        self._t_last = None
        self._next_event = math.inf
        self._input_lasts = []

    def _fail(self, what: str, status: int, t: float | None, extra: str = "") -> FMUError:
        inst = self._inst
        if inst is not None:
            inst.level = max(inst.level, status)
        label = STATUS[status] if 0 <= status < len(STATUS) else f"status {status}"
        at = f" at t = {t:.9g} s" if t is not None else ""
        return FMUError(f"FMU {self._path}: {what} returned {label}{at}{extra}{inst.say() if inst else ''}")

    def _check(self, status: int, what: str, t: float | None) -> None:
        if status > 1:
            raise self._fail(what, status, t)

    def _open(self, inst: _Instance) -> None:
        """Extract, load, instantiate, set parameters, initialize; bind the step functions."""
        inst.extract()
        md = self._info.md
        v3 = self._v3
        cls_name = ("FMU3" if v3 else "FMU2") + ("Slave" if self._cs else "Model")
        import fmpy.fmi2 as fmi2
        import fmpy.fmi3 as fmi3
        cls = getattr(fmi3 if v3 else fmi2, cls_name)
        kwargs = dict(guid=md.guid, unzipDirectory=str(inst.dir), modelIdentifier=self._ident,
                      instanceName=inst.name)
        try:
            inst.fmu = cls(**kwargs)
        except Exception as exc:
            raise FMUError(f"FMU {self._path}: could not load its shared library "
                           f"({self._info.library_member(self._ident)}): {exc}") from None
        fmu = inst.fmu
        pre = "fmi3" if v3 else "fmi2"
        problem = ""
        try:
            if v3:
                log3 = fmi3_logger(inst.key)
                if self._cs:
                    fmu.instantiate(visible=False, loggingOn=self.logging, eventModeUsed=False,
                                    earlyReturnAllowed=False, logMessage=log3)
                else:
                    fmu.instantiate(visible=False, loggingOn=self.logging, logMessage=log3)
            else:
                inst.callbacks = fmi2_callbacks(inst.key)
                fmu.instantiate(visible=False, callbacks=inst.callbacks, loggingOn=self.logging)
        except Exception as exc:
            problem = str(exc)
        if not fmu.component:
            func = f"{pre}Instantiate{('CoSimulation' if self._cs else 'ModelExchange') if v3 else ''}"
            detail = "" if not problem or problem.startswith("Failed to instantiate") else f": {problem}"
            raise FMUError(f"FMU {self._path}: instantiation failed ({func} returned NULL{detail})"
                           f"{inst.say()}")
        inst.comp = c_void_p(fmu.component) if not isinstance(fmu.component, c_void_p) else fmu.component
        comp = inst.comp
        F = fmu._functions
        t0 = float(self.start_time)
        tol = self.tolerance
        block = weakref.proxy(self)   # closures stored on the block must not keep it alive (finalizer)
        settings = self._settings

        def call(name, *args):
            status = F[name](comp, *args)
            if status > 1:
                raise block._fail(name, status, t0)
            return status

        def enter_init():
            """Parameters and start values, then Initialization Mode (inputs may be set there)."""
            for v, value in settings:
                write_one(F, comp, v3, v, value, t0, block._fail)
            if v3:
                call("fmi3EnterInitializationMode", tol is not None, tol or 0.0, t0, False, 0.0)
            else:
                call("fmi2SetupExperiment", tol is not None, tol or 0.0, t0, False, 0.0)
                call("fmi2EnterInitializationMode")

        def exit_init():
            call(f"{pre}ExitInitializationMode")
            inst.initialized = True

        def reset():
            inst.initialized = False
            call(f"{pre}Reset")

        enter_init()
        self._t_last = t0
        if not self._cs:
            exit_init()     # Model Exchange: the initial states now; inputs at t0 re-initialize (fmu/modex.py)
        self._bind(inst, t0, (enter_init, exit_init, reset))

    def _bind(self, inst: _Instance, t0: float, init) -> None:
        """Build the value readers/writers and put the Co-Simulation or Model Exchange functions in place;
        ``init``: (enter_init, exit_init, reset) of the instance."""
        F, comp = inst.fmu._functions, inst.comp
        block = weakref.proxy(self)   # closures stored on the block must not keep it alive (finalizer)

        def fail(what, status, t, extra=""):
            return block._fail(what, status, t, extra)
        read = reader(F, comp, self._v3, self._out_vars, fail)
        one = len(self._out_vars) == 1

        def outputs(t):
            ys = read(t)
            return ys[0] if one else tuple(ys)
        if self._cs:
            write, last = writer(F, comp, self._v3, self._in_vars, fail, f"FMU {self._path}")
            self._input_lasts = [last]
            bind_cosim(block, inst, t0, outputs, write, fail, init[1])
        else:
            writers = split_writers(F, comp, self._v3, self._in_vars, self._in_continuous, fail, f"FMU {self._path}")
            self._input_lasts = writers[3]
            starts = [p.default for p in self.inputs]
            bind_model_exchange(block, inst, t0, outputs, writers[:3], fail, (starts,) + tuple(init))

    def _first_call(self, func, t0: float, attr: str = "_update"):
        """Wrap the first major-step call: check the engine starts where the FMU was initialized, then put
        ``func`` itself in place (no cost on later steps)."""
        block = weakref.proxy(self)

        def first(t, *args):
            if abs(t - t0) > 1e-9 * max(1.0, abs(t0)):
                raise FMUError(f"parameter 'start_time': FMU {block._path} was initialized at t = {t0:g} s but "
                               f"the simulation starts at t = {t:g} s; set start_time to the solver's start")
            setattr(block, attr, func)
            return func(t, *args)
        return first
