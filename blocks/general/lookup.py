"""Lookup tables: 1-D, 2-D and n-D tables of a function sampled on a grid (Simulink's Lookup Tables library; the
output is in the table's units, each input in its breakpoints' units).

The table is sampled at the breakpoints: ``table[i1][i2]...[iN] = F(breakpoints1[i1], ..., breakpointsN[iN])``;
input ``in1`` (Simulink's first input port) selects along the first dimension (the rows), ``in2`` along the
second (the columns), and so on. Between breakpoints the block interpolates, outside them it extrapolates:

* ``interpolation``: ``linear`` (Simulink's 'Linear point-slope': with f = (u - b[i]) / (b[i+1] - b[i]),
  y = y[i] + f (y[i+1] - y[i]), applied one dimension after the other), ``linear_lagrange`` (y = (1 - f) y[i]
  + f y[i+1]), ``nearest`` (the breakpoint nearest the input; halfway between two, the higher one), ``flat``
  (Simulink's 'Flat': the table value at the breakpoint at or below the input, 'use input below');
* ``extrapolation``: ``clip`` (the input held at the first or last breakpoint) or ``linear`` (the end interval's
  line extended; with linear interpolation only, as in Simulink).

A breakpoint hit exactly gives its table value exactly. Vector inputs are looked up element by element (all
inputs of one shape, or scalars). Breakpoints must be finite and strictly increasing, at least two per dimension.
"""
from __future__ import annotations

import numpy as np

from quadflow.blocks.core.base import Param, Port, register
from quadflow.blocks.core.errors import ParameterError
from quadflow.blocks.core.kernel import KernelBlock, KernelState, Kernels, Pack, kernel

INTERPOLATIONS = ("linear", "linear_lagrange", "nearest", "flat")
EXTRAPOLATIONS = ("clip", "linear")
#: the most dimensions an n-D table may have (Simulink's limit is 30; the kernel visits 2^N corners)
MAX_DIMENSIONS = 10


@kernel
def lookup_locate(bp, off, n, x, method, extrap):
    """(interval index k, fraction f) of input x in the breakpoints bp[off:off + n] (n >= 2): y is then made from
    the table at k and k + 1 with weight f on k + 1. method 0 linear, 1 linear Lagrange, 2 nearest, 3 flat;
    extrap 0 clip, 1 linear. f = 0.0 means only k is read (k may then be n - 1)."""
    first = bp[off]
    last = bp[off + n - 1]
    if x < first:
        if method < 2.0 and extrap != 0.0:
            return (0.0, (x - first) / (bp[off + 1] - first))
        return (0.0, 0.0)
    if x >= last:
        if method < 2.0:
            if extrap != 0.0 and x > last:
                b = bp[off + n - 2]
                return (float(n - 2), (x - b) / (last - b))
            return (float(n - 2), 1.0)
        return (float(n - 1), 0.0)
    # first <= x < last: the interval k with bp[k] <= x < bp[k + 1], by bisection
    lo = 0
    hi = n - 1
    for _ in range(64):
        if hi - lo <= 1:
            break
        mid = (lo + hi) // 2
        if bp[off + mid] <= x:
            lo = mid
        else:
            hi = mid
    b0 = bp[off + lo]
    b1 = bp[off + lo + 1]
    if method == 3.0:
        return (float(lo), 0.0)
    if method == 2.0:
        if x - b0 < b1 - x:
            return (float(lo), 0.0)
        return (float(lo + 1), 0.0)
    return (float(lo), (x - b0) / (b1 - b0))


@kernel
def lookup_blend(method, v0, v1, f):
    """The value at fraction f between v0 and v1 (exactly v0 at f = 0 and v1 at f = 1)."""
    if f == 0.0:
        return v0
    if f == 1.0:
        return v1
    if method == 1.0:
        return (1.0 - f) * v0 + f * v1
    return v0 + f * (v1 - v0)


# P = (method, extrapolation, sizes (one float per dimension), breakpoints (all, concatenated), table (row-major,
# the last dimension fastest), strides (one float per dimension), a zero per corner (2^N))
@kernel
def lookup_value(P, u, e, w):
    """The table's value at the point whose coordinate along dimension j is u[j w + e]."""
    method, extrap, sizes, bp, table, strides, corners = P
    nd = len(sizes)
    ks = list(sizes)
    fs = list(sizes)
    off = 0
    for j in range(nd):
        n = int(sizes[j])
        kf = lookup_locate(bp, off, n, u[j * w + e], method, extrap)
        ks[j] = kf[0]
        fs[j] = kf[1]
        off += n
    v = list(corners)
    for c in range(len(corners)):
        idx = 0
        bit = 1
        for j in range(nd):
            i = int(ks[j])
            if (c // bit) % 2 == 1 and fs[j] != 0.0:
                i += 1
            idx += i * int(strides[j])
            bit *= 2
        v[c] = table[idx]
    m = len(corners)
    for j in range(nd):
        m = m // 2
        for i in range(m):
            v[i] = lookup_blend(method, v[2 * i], v[2 * i + 1], fs[j])
    return v[0]


@kernel
def lookup_scalar(P, u):
    return lookup_value(P, u, 0, 1)


@kernel
def lookup_vector(P, u):
    w = len(u) // len(P[2])
    y = [0.0] * w
    for e in range(w):
        y[e] = lookup_value(P, u, e, w)
    return tuple(y)


def _breakpoints(value, name: str) -> np.ndarray:
    bp = np.asarray(value, dtype=float)
    if bp.ndim != 1:
        raise ParameterError(f"parameter '{name}': expected a vector of breakpoints, got shape {bp.shape}")
    if bp.size < 2:
        raise ParameterError(f"parameter '{name}': expected at least two breakpoints, got {bp.size}")
    if not np.all(np.isfinite(bp)):
        raise ParameterError(f"parameter '{name}': breakpoints must be finite, got {bp.tolist()}")
    steps = np.diff(bp)
    if np.any(steps <= 0):
        k = int(np.argmax(steps <= 0))
        raise ParameterError(f"parameter '{name}': breakpoints must be strictly increasing, but element {k + 1} "
                             f"({bp[k + 1]:g}) follows {bp[k]:g}")
    return bp


class _Lookup(KernelBlock):
    """A table of N dimensions: ``_setup(table, [breakpoint vectors], [their parameter names])``."""

    inputs: tuple = ()
    outputs = (Port("out", shape="any"),)

    def _setup(self, table, bps, names):
        if self.extrapolation == "linear" and self.interpolation in ("nearest", "flat"):
            raise ParameterError(f"parameter 'extrapolation': 'linear' needs a linear interpolation (linear or "
                                 f"linear_lagrange); with '{self.interpolation}' use 'clip'")
        table = np.asarray(table, dtype=float)
        bps = [_breakpoints(b, n) for b, n in zip(bps, names)]
        want = tuple(b.size for b in bps)
        if table.shape != want:
            sizes = " x ".join(str(s) for s in want)
            raise ParameterError(f"parameter 'table': expected {sizes} values (one per breakpoint"
                                 f"{' combination' if len(want) > 1 else ''}: "
                                 f"{', '.join(f'{n} has {s}' for n, s in zip(names, want))}), got shape "
                                 f"{table.shape}")
        if np.isnan(table).any():
            raise ParameterError("parameter 'table': contains NaN")
        strides = [1] * len(want)
        for j in range(len(want) - 2, -1, -1):
            strides[j] = strides[j + 1] * want[j + 1]
        self._P = (float(INTERPOLATIONS.index(self.interpolation)), float(EXTRAPOLATIONS.index(self.extrapolation)),
                   tuple(float(s) for s in want), tuple(float(v) for b in bps for v in b.tolist()),
                   tuple(table.reshape(-1).tolist()), tuple(float(s) for s in strides), (0.0,) * (2 ** len(want)))
        n = len(want)
        self.inputs = (Port("in", shape="any"),) if n == 1 else \
            tuple(Port(f"in{j + 1}", shape="any", doc=f"looked up in {names[j]}") for j in range(n))

    def output_shapes(self, input_shapes):
        shapes = [s for s in input_shapes if s not in ((), "any")]
        for s in shapes:
            if s != shapes[0]:
                raise ValueError(f"the inputs have shapes {', '.join(str(tuple(x)) for x in shapes)}: a vector "
                                 f"lookup needs one shape (or scalars)")
        out = tuple(shapes[0]) if shapes else ()
        width = int(np.prod(out)) if out else 1
        names = tuple(p.name for p in self.inputs)
        self.kernels = Kernels(output=lookup_scalar if out == () else lookup_vector, inputs=(Pack(names, width),))
        return [out]

    def kernel_state(self) -> KernelState:
        return KernelState(self._P)


_METHODS = (Param("interpolation", "choice", default="linear", choices=INTERPOLATIONS,
                  doc="between breakpoints: linear (point-slope) | linear_lagrange | nearest | flat (value below)"),
            Param("extrapolation", "choice", default="clip", choices=EXTRAPOLATIONS,
                  doc="outside the breakpoints: clip (hold the end value) | linear (extend the end interval)"))


@register(category="lookup")
class LookupTable1D(_Lookup):
    """y = F(u) from a 1-D table: ``table[i]`` is F at ``breakpoints[i]`` (Simulink's 1-D Lookup Table).

    Interpolation linear (point-slope), linear_lagrange, nearest (ties to the higher breakpoint) or flat (the
    value at or below); extrapolation clip or linear. Element-wise on a vector input; units: the input in the
    breakpoints' units, the output in the table's."""

    params = (Param("table", "vector", default=np.tanh(np.arange(-5.0, 6.0)).tolist(),
                    doc="table data, one value per breakpoint"),
              Param("breakpoints", "vector", default=list(range(-5, 6)),
                    doc="breakpoints (Simulink's Breakpoints 1), strictly increasing"),) + _METHODS

    def configure(self):
        self._setup(self.table, [self.breakpoints], ["breakpoints"])


@register(category="lookup")
class LookupTable2D(_Lookup):
    """y = F(in1, in2) from a 2-D table: ``table[i][j]`` is F at (``breakpoints1[i]``, ``breakpoints2[j]``): in1
    selects the row, in2 the column (Simulink's 2-D Lookup Table, u1 and u2).

    Interpolation linear (bilinear, point-slope along the rows then the columns), linear_lagrange, nearest or
    flat, per dimension; extrapolation clip or linear. Element-wise on vector inputs of one shape."""

    params = (Param("table", "matrix", default=[[4.0, 5.0, 6.0], [16.0, 19.0, 20.0], [10.0, 18.0, 23.0]],
                    doc="table data, one row per breakpoints1 value, one column per breakpoints2 value"),
              Param("breakpoints1", "vector", default=[1.0, 2.0, 3.0],
                    doc="row breakpoints (for in1), strictly increasing"),
              Param("breakpoints2", "vector", default=[4.0, 5.0, 6.0],
                    doc="column breakpoints (for in2), strictly increasing")) + _METHODS

    def configure(self):
        self._setup(self.table, [self.breakpoints1, self.breakpoints2], ["breakpoints1", "breakpoints2"])


@register(category="lookup")
class LookupTableND(_Lookup):
    """y = F(in1, ..., inN) from an N-D table (N = the number of breakpoint vectors, 1 to 10): ``table[i1]...[iN]``
    is F at (``breakpoints[0][i1]``, ..., ``breakpoints[N-1][iN]``), in1 along the first dimension (Simulink's
    n-D Lookup Table). Multilinear (point-slope, one dimension after the other), Lagrange, nearest or flat
    interpolation per dimension; clip or linear extrapolation. Element-wise on vector inputs of one shape."""

    params = (Param("table", "array", doc="table data, nested lists, dimension j of length len(breakpoints[j])"),
              Param("breakpoints", "any", doc="a list of N breakpoint vectors, each strictly increasing"),
              ) + _METHODS

    def configure(self):
        bps = self.breakpoints
        if isinstance(bps, np.ndarray):
            bps = list(bps)
        if not isinstance(bps, (list, tuple)) or not bps or \
                not all(isinstance(b, (list, tuple, np.ndarray)) for b in bps):
            raise ParameterError(f"parameter 'breakpoints': expected a list of breakpoint vectors (one per table "
                                 f"dimension), got {self.breakpoints!r}")
        if len(bps) > MAX_DIMENSIONS:
            raise ParameterError(f"parameter 'breakpoints': at most {MAX_DIMENSIONS} dimensions, got {len(bps)}")
        try:
            vectors = [np.asarray(b, dtype=float) for b in bps]
        except (TypeError, ValueError):
            raise ParameterError(f"parameter 'breakpoints': expected numbers, got {self.breakpoints!r}") from None
        self._setup(self.table, vectors, [f"breakpoints[{j}]" for j in range(len(vectors))])
