"""The block API: ports, parameters, sample times and the Block base class.

A block declares, as class attributes or per instance in ``configure``:

* ``inputs`` / ``outputs``: tuples of :class:`Port` (name, shape, dtype, per-input direct feedthrough);
* ``params``: a tuple of :class:`Param` (kind, default, unit, doc, validation);
* ``num_states``: the number of continuous states (then ``derivative`` is required);
* ``zero_crossing_directions``: one entry per zero-crossing function (+1 rising, -1 falling, 0 either).

and implements the methods the engine calls (all times in seconds, floats):

* ``output(t, *u)``, or ``output(t, x, *u)`` when ``num_states > 0``: returns the output value, or a tuple of
  values in declared order when there are several outputs;
* ``derivative(t, x, *u)``: a sequence of ``num_states`` floats;
* ``update(t, *u)``: advances discrete state held on ``self`` (called at the block's sample hits, after all
  outputs); for blocks with continuous states ``jump(t, x, *u)`` may return a new state (or None) at major steps;
* ``zero_crossings(t, x, *u)`` and ``on_zero_crossing(t, x, index, *u)`` (returns the new state);
* ``start()``: called before each run, after the sample time is resolved (``self.dt`` is then the period in
  seconds, or None for continuous blocks); resets discrete state.

Values on wires are Python floats for scalar ports and numpy arrays (or tuples of floats) for vector ports.
Nothing here is called per step by the engine except the methods above; validation belongs in ``configure``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path
from typing import Any, Callable, ClassVar, Sequence

import numpy as np

from quadflow.blocks.core.errors import ParameterError

# ----------------------------------------------------------------------------------------------- sample times


@dataclass(frozen=True)
class SampleTime:
    """When a block runs. ``kind`` is continuous, discrete, inherited or constant; period/offset in seconds."""

    kind: str
    period: Fraction | None = None
    offset: Fraction = Fraction(0)

    def __post_init__(self):
        if self.kind not in ("continuous", "discrete", "inherited", "constant"):
            raise ValueError(f"unknown sample time kind {self.kind!r}")

    @property
    def is_discrete(self) -> bool:
        return self.kind == "discrete"

    def __str__(self) -> str:
        if self.kind != "discrete":
            return self.kind
        hz = 1 / self.period
        rate = f"{float(hz):g} Hz" if hz.denominator == 1 or float(hz) < 1e9 else ""
        off = f" offset {self.offset}" if self.offset else ""
        return f"discrete {self.period} s ({rate}){off}"


CONTINUOUS = SampleTime("continuous")
INHERITED = SampleTime("inherited")
CONSTANT = SampleTime("constant")


def exact_time(value: Any, what: str = "time") -> Fraction:
    """A time in seconds as an exact rational: Fractions stay exact, floats are read from their shortest repr."""
    if isinstance(value, bool):
        raise ParameterError(f"{what}: expected a number of seconds, got {value!r}")
    if isinstance(value, (Fraction, int)):
        return Fraction(value)
    if isinstance(value, (float, np.floating)):
        if not math.isfinite(value):
            raise ParameterError(f"{what}: expected a finite number of seconds, got {value!r}")
        return Fraction(repr(float(value)))
    raise ParameterError(f"{what}: expected a number of seconds, got {value!r}")


def discrete(period: Any, offset: Any = 0) -> SampleTime:
    """A discrete sample time of ``period`` seconds (exact rational) with an optional offset."""
    p = exact_time(period, "sample time")
    o = exact_time(offset, "sample time offset")
    if p <= 0:
        raise ParameterError(f"sample time must be positive, got {p}")
    if not 0 <= o < p:
        raise ParameterError(f"sample time offset must be in [0, period), got {o}")
    return SampleTime("discrete", p, o)


def parse_sample_time(value: Any) -> SampleTime:
    """Simulink's conventions: -1 inherited, 0 continuous, inf constant, T or [T, offset] discrete."""
    if isinstance(value, SampleTime):
        return value
    if isinstance(value, (list, tuple, np.ndarray)):
        if len(value) != 2:
            raise ParameterError(f"sample_time: expected T or [T, offset], got {list(value)!r}")
        return discrete(value[0], value[1])
    if isinstance(value, str):
        key = value.strip().lower()
        table = {"inherited": INHERITED, "continuous": CONTINUOUS, "constant": CONSTANT}
        if key in table:
            return table[key]
        raise ParameterError(f"sample_time: expected a number, 'continuous', 'inherited' or 'constant', "
                             f"got {value!r}")
    if isinstance(value, (float, np.floating)) and math.isinf(value) and value > 0:
        return CONSTANT
    t = exact_time(value, "sample_time")
    if t == -1:
        return INHERITED
    if t == 0:
        return CONTINUOUS
    if t < 0:
        raise ParameterError(f"sample_time must be positive (or -1 inherited, 0 continuous), got {value!r}")
    return discrete(t)


# ----------------------------------------------------------------------------------------------------- ports

DTYPES = ("float", "int", "bool", "any")


@dataclass(frozen=True)
class Port:
    """A named, typed port. ``shape`` is () for scalars, (n,) for vectors, or 'any' to inherit from the driver
    (inputs) or from the block's inputs (outputs). ``feedthrough`` (inputs only): the output at time t reads
    this input at time t. An ``optional`` input left unconnected reads ``default``."""

    name: str
    shape: tuple | str = ()
    dtype: str = "float"
    feedthrough: bool = True
    optional: bool = False
    default: Any = 0.0
    unit: str = ""
    doc: str = ""

    def __post_init__(self):
        if self.dtype not in DTYPES:
            raise ValueError(f"port {self.name}: dtype must be one of {DTYPES}")
        if self.shape != "any":
            object.__setattr__(self, "shape", tuple(int(n) for n in self.shape))

    def describe(self) -> str:
        shape = "any shape" if self.shape == "any" else ("scalar" if self.shape == () else
                                                         "x".join(map(str, self.shape)))
        bits = [shape, self.dtype]
        if self.unit:
            bits.append(self.unit)
        if self.optional:
            bits.append(f"optional, default {self.default!r}")
        return f"{self.name} ({', '.join(bits)})" + (f": {self.doc}" if self.doc else "")


def shape_of(value: Any) -> tuple:
    """The shape of a value on a wire: () for a Python or numpy scalar, else numpy's shape."""
    if isinstance(value, (float, int, bool, np.generic)):
        return ()
    return tuple(np.shape(value))


# ------------------------------------------------------------------------------------------------ parameters

REQUIRED = object()  # marker: the parameter has no default
PARAM_KINDS = ("float", "int", "bool", "str", "choice", "vector", "matrix", "array", "time", "sample_time",
               "any", "path", "data")


@dataclass(frozen=True)
class Param:
    """A block parameter. ``kind`` says how a YAML value is converted:

    float/int/bool (scalars), str/choice (taken literally from YAML, not evaluated), vector (1-D float array),
    matrix (2-D float array), array (float array of any shape), time (exact rational seconds), sample_time
    (see :func:`parse_sample_time`), any (the evaluated value as is), path (a file name relative to the
    diagram), data (a YAML mapping/list taken literally, never evaluated: inline tables and systems).
    ``check`` returns an error message or None; ``minimum``/``maximum`` bound scalar kinds."""

    name: str
    kind: str = "float"
    default: Any = REQUIRED
    unit: str = ""
    doc: str = ""
    choices: tuple = ()
    minimum: float | None = None
    maximum: float | None = None
    exclusive_minimum: bool = False
    check: Callable[[Any], str | None] | None = None

    def __post_init__(self):
        if self.kind not in PARAM_KINDS:
            raise ValueError(f"param {self.name}: kind must be one of {PARAM_KINDS}")

    @property
    def literal(self) -> bool:
        """str, choice, path and data parameters are taken literally from YAML, never evaluated."""
        return self.kind in ("str", "choice", "path", "data")

    @property
    def required(self) -> bool:
        return self.default is REQUIRED

    def convert(self, value: Any, base_dir: Path | None = None) -> Any:
        """Convert an evaluated value to this parameter's kind, or raise ParameterError saying what was expected."""
        k, name = self.kind, self.name
        try:
            if k == "float":
                out = _to_float(value, name)
            elif k == "int":
                if isinstance(value, bool) or not float(value).is_integer():
                    raise ParameterError(f"parameter '{name}': expected an integer, got {value!r}")
                out = int(value)
            elif k == "bool":
                if isinstance(value, (bool, np.bool_)) or value in (0, 1):
                    out = bool(value)
                else:
                    raise ParameterError(f"parameter '{name}': expected true or false, got {value!r}")
            elif k in ("str", "choice"):
                if not isinstance(value, str):
                    raise ParameterError(f"parameter '{name}': expected a string, got {value!r}")
                out = str(value)
                if k == "choice" and out not in self.choices:
                    raise ParameterError(f"parameter '{name}': expected one of {', '.join(self.choices)}, "
                                         f"got {out!r}")
            elif k == "path":
                if not isinstance(value, str):
                    raise ParameterError(f"parameter '{name}': expected a file name, got {value!r}")
                out = (base_dir / value) if base_dir is not None else Path(value)
            elif k == "vector":
                out = np.atleast_1d(_to_array(value, name))
                if out.ndim != 1:
                    raise ParameterError(f"parameter '{name}': expected a vector, got shape {out.shape}")
            elif k == "matrix":
                out = _to_array(value, name)
                if out.ndim < 2:
                    out = np.atleast_2d(out)
                if out.ndim != 2:
                    raise ParameterError(f"parameter '{name}': expected a matrix, got shape {out.shape}")
            elif k == "array":
                out = _to_array(value, name)
            elif k == "time":
                out = exact_time(value, f"parameter '{name}'")
            elif k == "sample_time":
                out = parse_sample_time(value)
            else:  # any, data
                out = value
        except ParameterError:
            raise
        except (TypeError, ValueError, OverflowError) as exc:
            raise ParameterError(f"parameter '{name}': expected {k}, got {value!r} ({exc})") from None
        if k in ("float", "int", "time") and (self.minimum is not None or self.maximum is not None):
            if self.minimum is not None and (out < self.minimum or (self.exclusive_minimum and out == self.minimum)):
                rel = ">" if self.exclusive_minimum else ">="
                raise ParameterError(f"parameter '{name}': must be {rel} {self.minimum}, got {_fmt(out)}")
            if self.maximum is not None and out > self.maximum:
                raise ParameterError(f"parameter '{name}': must be <= {self.maximum}, got {_fmt(out)}")
        if self.check is not None:
            problem = self.check(out)
            if problem:
                raise ParameterError(f"parameter '{name}': {problem}")
        return out

    def describe(self) -> str:
        bits = [self.kind]
        if self.kind == "choice":
            bits = ["one of " + "|".join(self.choices)]
        if self.unit:
            bits.append(self.unit)
        if self.required:
            bits.append("required")
        else:
            bits.append(f"default {_fmt(self.default)}")
        return f"{self.name} ({', '.join(bits)})" + (f": {self.doc}" if self.doc else "")


def _fmt(v: Any) -> str:
    if isinstance(v, np.ndarray):
        return np.array2string(v, separator=", ", threshold=8)
    if isinstance(v, SampleTime):
        return str(v)
    return repr(v) if isinstance(v, str) else str(v)


def _to_float(value: Any, name: str) -> float:
    if isinstance(value, (bool, np.bool_)):
        raise ParameterError(f"parameter '{name}': expected a number, got {value!r}")
    if isinstance(value, np.ndarray) and value.size == 1:
        value = value.item()
    if not isinstance(value, (int, float, Fraction, np.integer, np.floating)):
        raise ParameterError(f"parameter '{name}': expected a number, got {value!r}")
    out = float(value)
    if math.isnan(out):
        raise ParameterError(f"parameter '{name}': expected a number, got NaN")
    return out


def _to_array(value: Any, name: str) -> np.ndarray:
    if isinstance(value, str):
        raise ParameterError(f"parameter '{name}': expected numbers, got the string {value!r}")
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"parameter '{name}': expected numbers (a list or a list of lists), "
                             f"got {value!r}") from None
    if np.isnan(arr).any():
        raise ParameterError(f"parameter '{name}': contains NaN")
    return arr


SAMPLE_TIME_PARAM = Param("sample_time", "sample_time", default=-1, unit="s",
                          doc="-1 inherited, 0 continuous, T or [T, offset] discrete, inf constant")


def sample_time_param(default: Any = -1) -> Param:
    """The standard sample_time parameter with a block-specific default."""
    return Param("sample_time", "sample_time", default=default, unit="s", doc=SAMPLE_TIME_PARAM.doc)


# ----------------------------------------------------------------------------------------------------- block


class Block:
    """Base class of every block. Subclasses set the class attributes and override the methods they need."""

    type_name: ClassVar[str] = ""
    category: ClassVar[str] = ""
    params: ClassVar[tuple[Param, ...]] = ()
    inputs: tuple[Port, ...] = ()
    outputs: tuple[Port, ...] = ()
    num_states: int = 0
    #: the last ``num_mode_states`` of the states are zero-crossing modes: no derivative, changed only by
    #: ``jump`` and ``on_zero_crossing`` (an adaptive solver's error norm leaves them out)
    num_mode_states: int = 0
    zero_crossing_directions: tuple[int, ...] = ()
    #: a block that only makes sense sampled (UnitDelay, discrete filters) refuses to inherit 'continuous'
    requires_discrete: ClassVar[bool] = False
    default_sample_time: ClassVar[Any] = -1

    def __init__(self, name: str = "", base_dir: Path | None = None, **values: Any):
        self.name = name
        self.dt: float | None = None
        known = {p.name: p for p in self.all_params()}
        unknown = [k for k in values if k not in known]
        if unknown:
            raise ParameterError(f"{self.type_name or type(self).__name__} has no parameter "
                                 f"'{unknown[0]}' (its parameters: {', '.join(known) or 'none'})")
        for p in known.values():
            if p.name in values:
                v = p.convert(values[p.name], base_dir)
            elif p.required:
                raise ParameterError(f"missing required parameter '{p.name}' ({p.describe()})")
            else:
                v = p.default
                if p.kind == "sample_time":
                    v = parse_sample_time(v)
                elif p.kind in ("vector", "matrix", "array") and v is not None:
                    v = p.convert(v, base_dir)
            setattr(self, p.name, v)
        self.configure()

    @classmethod
    def all_params(cls) -> tuple[Param, ...]:
        """The declared parameters, plus sample_time unless the block declares it or opts out."""
        names = {p.name for p in cls.params}
        if "sample_time" in names or cls.default_sample_time is None:
            return cls.params
        return cls.params + (sample_time_param(cls.default_sample_time),)

    # ------------------------------------------------------------------ hooks a block overrides
    def configure(self) -> None:
        """Derive constants from parameters and set per-instance ports/states. Raise ParameterError on bad values."""

    def output_shapes(self, input_shapes: Sequence[tuple]) -> list[tuple]:
        """Output shapes given the input shapes. Default: declared shapes; 'any' takes the first input's shape."""
        first = next((s for s in input_shapes if s != "any"), ())
        return [first if p.shape == "any" else p.shape for p in self.outputs]

    def rate_resolved(self, rate: "SampleTime") -> None:
        """Called by the compiler once the block's sample time is resolved, before its states are laid out: a
        block whose states depend on its rate (zero-crossing modes exist only in continuous time) sets
        ``num_states``, ``zero_crossing_directions`` and its kernels here."""

    def initial_state(self) -> Sequence[float]:
        """Initial continuous state (length num_states)."""
        return [0.0] * self.num_states

    def start(self) -> None:
        """Reset discrete state before a run; ``self.dt`` is set."""

    def output(self, t: float, *args: Any) -> Any:
        raise NotImplementedError(f"{type(self).__name__}.output")

    def derivative(self, t: float, x: Sequence[float], *u: Any) -> Sequence[float]:
        raise NotImplementedError(f"{type(self).__name__}.derivative")

    def update(self, t: float, *u: Any) -> None:
        """Discrete state update at a sample hit (not defined: the block has no discrete state)."""

    def jump(self, t: float, x: Sequence[float], *u: Any):
        """Continuous-state blocks: a new state at a major step (a reset), or None."""
        return None

    def zero_crossings(self, t: float, x: Sequence[float], *u: Any) -> Sequence[float]:
        return ()

    def on_zero_crossing(self, t: float, x: Sequence[float], index: int, *u: Any) -> Sequence[float]:
        return x

    def finish(self) -> None:
        """Release resources after a run (also after a failed one)."""

    # ------------------------------------------------------------------ introspection used by the engine
    @property
    def has_update(self) -> bool:
        return type(self).update is not Block.update

    @property
    def has_jump(self) -> bool:
        return type(self).jump is not Block.jump

    @property
    def sample_time_declared(self) -> SampleTime:
        st = getattr(self, "sample_time", None)
        return st if isinstance(st, SampleTime) else parse_sample_time(self.default_sample_time
                                                                        if self.default_sample_time is not None
                                                                        else -1)

    def input_index(self, name: str) -> int:
        for i, p in enumerate(self.inputs):
            if p.name == name:
                return i
        raise KeyError(name)

    def output_index(self, name: str) -> int:
        for i, p in enumerate(self.outputs):
            if p.name == name:
                return i
        raise KeyError(name)

    @classmethod
    def summary(cls) -> str:
        doc = (cls.__doc__ or "").strip().splitlines()
        return doc[0] if doc else ""

    def __repr__(self) -> str:
        return f"<{self.type_name or type(self).__name__} {self.name!r}>"


# -------------------------------------------------------------------------------------------------- registry

REGISTRY: dict[str, type[Block]] = {}


#: attribute names a parameter may not take: they are the engine's interface to every block
RESERVED_PARAM_NAMES = frozenset(n for n in dir(Block) if not n.startswith("_")) - {"inputs", "outputs"} | {
    "name", "dt", "resolved_sample_time"}


def check_param_names(c: type[Block]) -> None:
    """A parameter named like a Block method (start, output, ...) would shadow it: refuse at definition."""
    for p in c.params:
        if p.name in RESERVED_PARAM_NAMES:
            raise TypeError(f"block {c.__name__}: parameter name '{p.name}' is reserved (it would shadow "
                            f"Block.{p.name}); choose another name")


def register(cls: type[Block] | None = None, *, name: str | None = None, category: str | None = None):
    """Class decorator: make a Block subclass available to YAML under ``name`` (default: the class name)."""

    def deco(c: type[Block]) -> type[Block]:
        if not (isinstance(c, type) and issubclass(c, Block)):
            raise TypeError(f"{c!r} is not a Block subclass")
        check_param_names(c)
        c.type_name = name or c.__dict__.get("type_name") or c.__name__
        if category:
            c.category = category
        REGISTRY[c.type_name] = c
        return c

    return deco(cls) if cls is not None else deco


def as_vector(value: Any) -> np.ndarray:
    """A wire value as a 1-D float array (tuples, lists and arrays accepted)."""
    return np.asarray(value, dtype=float).reshape(-1)


@dataclass
class BlockInfo:
    """What `quadflow blocks` prints for one block type."""

    name: str
    category: str
    summary: str
    params: list[str] = field(default_factory=list)
    inputs: list[str] = field(default_factory=list)
    outputs: list[str] = field(default_factory=list)
