"""The kernel convention (docs/kernels.md), what a block author uses: the ``@kernel`` decorator, a block's math
as kernels, its per-run values, its random draws, and the Block methods made from the kernels (for code that
calls blocks directly). Kernels are written in a subset of Python that runs as Python (the interpreted engine)
and that runner/compiled/ctranslate turns into C (the compiled engine).

A :class:`KernelBlock` sets ``self.kernels`` (a :class:`Kernels`) in ``configure`` or ``output_shapes`` and
returns its per-run values from ``kernel_state()`` (a :class:`KernelState`: the parameter tuple P, the initial
discrete state d and, for random blocks, a :class:`NoiseStream`). Both engines call the kernels: the
interpreted one as Python, the compiled one as their C translation.
"""
from __future__ import annotations

import copy

import inspect
from dataclasses import dataclass
from functools import lru_cache
from typing import Any, Callable, NamedTuple

import numpy as np

from quadflow.blocks.core.base import Block

def kernel(func=None):
    """Mark a function as a kernel: the translator may translate it, and calls to it from other kernels."""
    def mark(f):
        f.__qf_kernel__ = True
        return f
    return mark(func) if func is not None else mark


#: the leading parameters a kernel may take, by name and in this order; the others are the block's inputs
#: ``major`` is 1.0 when the kernel is called at a major step (and by direct calls), 0.0 at a solver stage, a
#: zero-crossing search or an event: a block with zero-crossing modes computes its true function at major steps
#: and the mode-held extension in between (Simulink's major/minor semantics)
SPECIAL = ("P", "t", "x", "d", "w", "noise", "index", "major")
ROLES = ("output", "derivative", "update", "jump", "zero_crossings", "on_zero_crossing")
CHUNK = 1024


@dataclass(frozen=True)
class Pack:
    """Several ports as one kernel argument: the flat tuple of their elements, each port's value first
    broadcast to ``width`` elements when ``width`` is given (a scalar repeated) - for blocks with any number of
    inputs (Sum, Product, Mux)."""
    ports: tuple
    width: int | None = None


@dataclass(frozen=True)
class Kernels:
    """A block's kernels, one per role it has (None: the block has no such part).

    ``inputs`` maps the kernels' input parameters to the block's ports: a port name, a :class:`Pack` of ports, or
    a constant (a float or a tuple) for an input the configuration leaves out; None means the ports in order.
    ``work`` is the number of floats the output kernel hands on to the update kernel (returned after the
    outputs, read as ``w``). ``flat_outputs``: the output kernel returns the flat tuple of all its outputs'
    elements (the engine splits it by the outputs' shapes), for blocks whose output count is configured.
    ``bookkeeping``: the update keeps only bookkeeping that does not change what the block computes near a
    state (a cache of a pure function of the inputs, the reference of an angle's unwrapping), so that analysis
    may hold it at its operating value in a continuous-time linearization."""

    output: Callable | None = None
    derivative: Callable | None = None
    update: Callable | None = None
    jump: Callable | None = None
    zero_crossings: Callable | None = None
    on_zero_crossing: Callable | None = None
    inputs: tuple | None = None
    work: int = 0
    flat_outputs: bool = False
    bookkeeping: bool = False

    def roles(self):
        for r in ROLES:
            f = getattr(self, r)
            if f is not None:
                yield r, f


class KernelState(NamedTuple):
    """What one run starts from: parameters P (floats, possibly nested tuples), discrete state d, random draws."""
    P: tuple
    d: tuple = ()
    noise: "NoiseStream | None" = None


@lru_cache(maxsize=None)
def signature(func: Callable) -> tuple[tuple, int]:
    """(the special parameters a kernel takes, in order; the number of input parameters after them)."""
    names = list(inspect.signature(func).parameters)
    specials = []
    pos = 0
    for name in names:
        if name in SPECIAL:
            if specials and SPECIAL.index(name) <= SPECIAL.index(specials[-1]):
                raise TypeError(f"kernel {func.__qualname__}: special parameters must come in the order "
                                f"{', '.join(SPECIAL)}")
            if pos != len(specials):
                raise TypeError(f"kernel {func.__qualname__}: '{name}' must come before the inputs")
            specials.append(name)
        pos += 1
    return tuple(specials), len(names) - len(specials)


ROW_SLICE = 64          # rows of a chunk next_row turns into tuples at once


class NoiseStream:
    """Rows of ``width`` random draws for one block, made in chunks of 1024 rows from one numpy Generator.

    The interpreted engine takes one row per update (``next_row``), the compiled one hands the C code the
    next n rows at once (``take``): both read the same sequence. ``draw(rng, shape)`` makes a chunk."""

    def __init__(self, rng: np.random.Generator, width: int, draw: Callable[[Any, tuple], np.ndarray]):
        self.rng, self.width, self._draw = rng, int(width), draw
        self._chunk = np.zeros((0, self.width))
        self._rows: list = []       # rows _base.. of the chunk as tuples of floats (next_row's, made a slice at a time)
        self._base = 0
        self._i = 0

    def __deepcopy__(self, memo):
        """The stream at the same place (the rows are tuples of floats: shared, the list copied)."""
        out = memo[id(self)] = object.__new__(NoiseStream)
        out.rng, out.width, out._draw = copy.deepcopy(self.rng, memo), self.width, self._draw
        out._chunk, out._i, out._base = self._chunk.copy(), self._i, self._base
        out._rows = list(self._rows)
        return out

    def _refill(self):
        self._chunk = np.asarray(self._draw(self.rng, (CHUNK, self.width)), dtype=float).reshape(CHUNK, self.width)
        self._rows, self._base = [], 0
        self._i = 0

    def next_row(self) -> tuple:
        if self._i >= len(self._chunk):
            self._refill()
        j = self._i - self._base
        if not 0 <= j < len(self._rows):
            # a slice of rows at a time: an interpreted run reads them all, a compiled run's start one or two
            self._base, j = self._i, 0
            self._rows = [tuple(r) for r in self._chunk[self._i:self._i + ROW_SLICE].tolist()]
        row = self._rows[j]
        self._i += 1
        return row

    def take(self, n: int) -> np.ndarray:
        out = np.empty((n, self.width))
        k = 0
        while k < n:
            if self._i >= len(self._chunk):
                self._refill()
            m = min(n - k, len(self._chunk) - self._i)
            out[k:k + m] = self._chunk[self._i:self._i + m]
            self._i += m
            k += m
        return out


@kernel
def commit(w):
    """An update that takes the state its output computed (the work): filters that step in their output."""
    return w


def normal_draws(rng, shape):
    return rng.standard_normal(shape)


def uniform_draws(rng, shape):
    return rng.random(shape)


class KernelBlock(Block):
    """A block whose math is kernels. Subclasses set ``self.kernels`` and define ``kernel_state()``; the Block
    methods below run the kernels on state kept on the block (the engines call the kernels themselves)."""

    kernels: Kernels | None = None
    #: Block methods called directly return vectors as tuples (else numpy arrays)
    direct_tuples = False

    def kernel_state(self) -> KernelState:
        """P, d and the random draws of one run (called after the sample time is resolved)."""
        return KernelState(())

    # ------------------------------------------------------------------ introspection used by the engine
    @property
    def has_update(self) -> bool:
        return self.kernels is not None and self.kernels.update is not None

    @property
    def has_jump(self) -> bool:
        return self.kernels is not None and self.kernels.jump is not None

    @property
    def update_is_bookkeeping(self) -> bool:
        """True when the update keeps no state of the dynamics (see Kernels.bookkeeping)."""
        return self.kernels is not None and self.kernels.bookkeeping

    def kernel_inputs(self) -> tuple:
        """Per kernel input: ('port', index), ('pack', (indices...), width) or ('const', value)."""
        ks = self.kernels
        if ks.inputs is None:
            return tuple(("port", i) for i in range(len(self.inputs)))
        names = [p.name for p in self.inputs]
        out = []
        for a in ks.inputs:
            if isinstance(a, str):
                out.append(("port", names.index(a)))
            elif isinstance(a, Pack):
                out.append(("pack", tuple(names.index(p) for p in a.ports), a.width))
            else:
                out.append(("const", a))
        return tuple(out)

    # ------------------------------------------------------------------ the Block methods, from the kernels
    def start(self) -> None:
        self._qf_shaped = True
        self.kernel_run_state = st = self.kernel_state()
        self._x = st.d          # the discrete state d (named as the Python blocks named theirs: analysis sees it)
        self._qf_w = ()

    def _ready(self, args):
        """Direct calls (tests, tools) before a compile: shapes from the arguments, then a fresh start."""
        if not getattr(self, "_qf_shaped", False):
            self.output_shapes([np.shape(a) if not isinstance(a, (int, float)) else () for a in args])
            self._qf_shaped = True
        if not hasattr(self, "kernel_run_state"):
            self.start()

    def _call(self, role: str, t, x, args, index=None, major=1.0):
        self._ready(args)
        f = getattr(self.kernels, role)
        st = self.kernel_run_state
        ins = []

        def value(j):
            return args[j] if j < len(args) else self.inputs[j].default
        for entry in self.kernel_inputs():
            if entry[0] == "const":
                ins.append(entry[1])
            elif entry[0] == "port":
                ins.append(value(entry[1]))
            else:
                ins.append(pack_values([value(j) for j in entry[1]], entry[2]))
        specials, nin = signature(f)
        if nin == 0:
            ins = []
        values = {"P": st.P, "t": t, "x": x, "d": self._x, "w": self._qf_w, "index": index, "major": major}
        if "noise" in specials:
            values["noise"] = st.noise.next_row()
        return f(*(values[s] for s in specials), *ins)

    def _split_x(self, args):
        return (tuple(args[0]), args[1:]) if self.num_states else ((), args)

    def output(self, t, *args):
        x, u = self._split_x(args)
        y = self._call("output", t, x, u)
        if self.kernels.work:
            *y, self._qf_w = y
            y = y[0] if len(self.outputs) == 1 else tuple(y)
        if self.kernels.flat_outputs:
            y = split_flat(y, [getattr(self, "_out_shapes", None) or [p.shape for p in self.outputs]][0])
        # direct calls see vectors as numpy arrays (or, with direct_tuples, as tuples of floats)
        if self.direct_tuples:
            return y
        if len(self.outputs) == 1:
            return np.array(y, dtype=float) if isinstance(y, tuple) else y
        return tuple(np.array(v, dtype=float) if isinstance(v, tuple) else v for v in y)

    def derivative(self, t, x, *u):
        return self._call("derivative", t, tuple(x), u)

    def update(self, t, *args):
        if self.kernels is None or self.kernels.update is None:
            return
        x, u = self._split_x(args) if self.num_states and len(args) > len(self.inputs) else ((), args)
        self._x = self._call("update", t, x, u)

    def jump(self, t, x, *u):
        if self.kernels is None or self.kernels.jump is None:
            return None
        r = tuple(self._call("jump", t, tuple(x), u))
        return None if r == tuple(x) else r          # Block.jump: None when the state does not move

    def zero_crossings(self, t, x, *u):
        return self._call("zero_crossings", t, tuple(x), u)

    def on_zero_crossing(self, t, x, index, *u):
        return self._call("on_zero_crossing", t, tuple(x), u, index=index)


def pack_values(values, width):
    """The flat tuple of a Pack's port values (each broadcast to ``width`` when given)."""
    out = []
    for v in values:
        if isinstance(v, (int, float)):
            out.extend([float(v)] * (width or 1))
        else:
            out.extend(float(e) for e in np.asarray(v, dtype=float).reshape(-1))
    return tuple(out)


def split_flat(y, shapes):
    """A flat output tuple split into one value per output (a float for a scalar output)."""
    out, k = [], 0
    for shape in shapes:
        size = int(np.prod(shape)) if shape not in ((), "any") else 1
        out.append(y[k] if shape in ((), "any") else tuple(y[k:k + size]))
        k += size
    return out[0] if len(out) == 1 else tuple(out)
