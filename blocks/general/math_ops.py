"""Math blocks: gains, sums, products and element-wise functions (units follow their inputs).

Each block's math is kernels (docs/kernels.md), chosen once the input shapes are known: scalars, vectors
(element by element, scalars broadcast) or, for Gain, a matrix product."""
from __future__ import annotations

import math

import numpy as np

from quadflow.blocks.core.base import Param, Port, register
from quadflow.blocks.core.errors import ParameterError
from quadflow.blocks.core.kernel import KernelBlock, KernelState, Kernels, Pack, kernel
from quadflow.blocks.core.modes import (ZERO_CROSSING, ModeSwitched, band_jump, band_on_zero_crossing,
                                        band_zero_crossings, no_derivative, sign_jump, sign_on_zero_crossing,
                                        sign_zero_crossings)


def _broadcast(input_shapes) -> tuple:
    shapes = [s for s in input_shapes if s != "any"]
    return np.broadcast_shapes(*shapes) if shapes else ()


def _all_scalar(input_shapes) -> bool:
    """True when every input is known to be a scalar (then the float kernels apply)."""
    return all(s == () for s in input_shapes)


def _width(shape) -> int:
    return int(np.prod(shape)) if shape not in ((), "any") else 1


def _floats(v):
    """A parameter as the kernels' P item: a float, or a tuple of floats (row-major)."""
    a = np.asarray(v, dtype=float)
    return float(a) if a.ndim == 0 else tuple(a.reshape(-1).tolist())


# ------------------------------------------------------------------------------------------------- Gain

@kernel
def gain_scalar(P, u):
    return P[0] * u


@kernel
def gain_vector(P, u):
    """y[i] = k u[i] (k a float, u a vector)."""
    y = [0.0] * len(u)
    for i in range(len(u)):
        y[i] = P[0] * u[i]
    return tuple(y)


@kernel
def gain_elementwise(P, u):
    """y[i] = k[i] u[i] (u broadcast to k's length by the engine)."""
    k = P[0]
    y = [0.0] * len(k)
    for i in range(len(k)):
        y[i] = k[i] * u[i]
    return tuple(y)


@kernel
def matvec(M, v, rows):
    """M v for M row-major with len(v) columns and ``rows`` rows (an int)."""
    m = len(v)
    y = [0.0] * rows
    for i in range(rows):
        acc = 0.0
        for j in range(m):
            acc += M[i * m + j] * v[j]
        y[i] = acc
    return tuple(y)


@kernel
def affine(M, x, N, u):
    """M x + N u for row-major M (len(x) columns) and N (len(u) columns); each row summed in one accumulator,
    x's terms first."""
    n = len(x)
    m = len(u)
    rows = len(M) // n
    y = [0.0] * rows
    for i in range(rows):
        acc = 0.0
        for j in range(n):
            acc += M[i * n + j] * x[j]
        for j in range(m):
            acc += N[i * m + j] * u[j]
        y[i] = acc
    return tuple(y)


@kernel
def gain_matrix(P, u):
    """y = K u, K row-major with len(u) columns."""
    K = P[0]
    return matvec(K, u, len(K) // len(u))


@register(category="math")
class Gain(KernelBlock):
    """y = k u, with k a scalar (element-wise) or a matrix (y = K u)."""

    params = (Param("gain", "any", default=1.0, doc="scalar, or matrix for y = K u"),)
    inputs = (Port("in", shape="any"),)
    outputs = (Port("out", shape="any"),)

    def configure(self):
        k = np.asarray(self.gain, dtype=float)
        if k.ndim > 2:
            raise ParameterError(f"parameter 'gain': expected a scalar, vector or matrix, got shape {k.shape}")
        self._k = float(k) if k.ndim == 0 else k
        self._matrix = k.ndim == 2

    def output_shapes(self, input_shapes):
        u = input_shapes[0]
        if self._matrix:
            if u not in ("any", (self._k.shape[1],)):
                raise ValueError(f"gain matrix is {self._k.shape} but the input has shape {u}")
            self.kernels = Kernels(output=gain_matrix)
            return [(self._k.shape[0],)]
        if isinstance(self._k, np.ndarray):
            out = np.broadcast_shapes(self._k.shape, () if u == "any" else u)
            self._kfull = np.broadcast_to(self._k, out)
            self.kernels = Kernels(output=gain_elementwise, inputs=(Pack(("in",), _width(out)),))
            return [out]
        self.kernels = Kernels(output=gain_scalar if u in ((), "any") else gain_vector)
        return [u if u != "any" else ()]

    def kernel_state(self) -> KernelState:
        if isinstance(self._k, np.ndarray):
            return KernelState((_floats(self._kfull if not self._matrix else self._k),))
        return KernelState((self._k,))


# -------------------------------------------------------------------------------------------- Sum, Product

@kernel
def signed_sum(signs, u, i, n):
    """sum over inputs j of +-u[j n + i] (u: the inputs' flat elements, each n long), from 0.0."""
    acc = 0.0
    for j in range(len(signs)):
        if signs[j] > 0.0:
            acc = acc + u[j * n + i]
        else:
            acc = acc - u[j * n + i]
    return acc


@kernel
def sum_scalar(P, u):
    return signed_sum(P[0], u, 0, 1)


@kernel
def sum_vector(P, u):
    n = len(u) // len(P[0])
    y = [0.0] * n
    for i in range(n):
        y[i] = signed_sum(P[0], u, i, n)
    return tuple(y)


@register(category="math")
class Sum(KernelBlock):
    """y = sum of the inputs with signs: ``signs: "+-+"`` makes inputs in1, in2, in3 with those signs."""

    params = (Param("signs", "str", default="++", doc="one + or - per input, e.g. '+-'"),)

    def configure(self):
        s = self.signs.replace("|", "")
        if not s or any(c not in "+-" for c in s):
            raise ParameterError(f"parameter 'signs': expected a string of + and -, got {self.signs!r}")
        self._signs = tuple(1.0 if c == "+" else -1.0 for c in s)
        self.inputs = tuple(Port(f"in{i + 1}", shape="any") for i in range(len(s)))
        self.outputs = (Port("out", shape="any"),)

    def output_shapes(self, input_shapes):
        out = _broadcast(input_shapes)
        names = tuple(p.name for p in self.inputs)
        self.kernels = Kernels(output=sum_scalar if out == () else sum_vector,
                               inputs=(Pack(names, _width(out)),))
        return [out]

    def kernel_state(self) -> KernelState:
        return KernelState((self._signs,))


@kernel
def product_of(ops, u, i, n):
    """1.0 times or divided by each input's element i in turn (u as in signed_sum; ops 1.0 '*', -1.0 '/')."""
    acc = 1.0
    for j in range(len(ops)):
        if ops[j] > 0.0:
            acc = acc * u[j * n + i]
        else:
            acc = acc / u[j * n + i]
    return acc


@kernel
def product_scalar(P, u):
    return product_of(P[0], u, 0, 1)


@kernel
def product_vector(P, u):
    n = len(u) // len(P[0])
    y = [0.0] * n
    for i in range(n):
        y[i] = product_of(P[0], u, i, n)
    return tuple(y)


@register(category="math")
class Product(KernelBlock):
    """Element-wise product and quotient: ``ops: "*/"`` makes inputs in1, in2 and y = in1 / in2.

    Each character, * or /, multiplies or divides by its input (y starts from 1). One input: '*' passes it
    through, '/' gives its reciprocal. Inputs broadcast (a scalar scales a vector). A scalar division by zero
    stops the run with an error naming the block (interpreted engine; compiled, the result is inf or NaN)."""

    params = (Param("ops", "str", default="**", doc="one * or / per input, e.g. '**/'"),)

    def configure(self):
        s = self.ops.replace("|", "")
        if not s or any(c not in "*/" for c in s):
            raise ParameterError(f"parameter 'ops': expected a string of * and /, got {self.ops!r}")
        self._ops = tuple(1.0 if c == "*" else -1.0 for c in s)
        self.inputs = tuple(Port(f"in{i + 1}", shape="any") for i in range(len(s)))
        self.outputs = (Port("out", shape="any"),)

    def output_shapes(self, input_shapes):
        out = _broadcast(input_shapes)
        names = tuple(p.name for p in self.inputs)
        self.kernels = Kernels(output=product_scalar if out == () else product_vector,
                               inputs=(Pack(names, _width(out)),))
        return [out]

    def kernel_state(self) -> KernelState:
        return KernelState((self._ops,))


# ------------------------------------------------------------------------------------ element-wise functions

@kernel
def abs_scalar(u):
    return abs(u)


@kernel
def abs_vector(u):
    y = [0.0] * len(u)
    for i in range(len(u)):
        y[i] = abs(u[i])
    return tuple(y)


@kernel
def abs_modes(x, major, u):
    """|u| at a major step; within a step u times the sign mode (1 or -1)."""
    y = [0.0] * len(x)
    for k in range(len(x)):
        y[k] = abs(u[k]) if major != 0.0 else x[k] * u[k]
    return tuple(y)


@kernel
def abs_modes_scalar(x, major, u):
    y = abs_modes(x, major, u)
    return y[0]


@kernel
def sign_of(u):
    return 1.0 if u > 0.0 else (-1.0 if u < 0.0 else 0.0)


@kernel
def sign_scalar(u):
    return sign_of(u)


@kernel
def sign_vector(u):
    y = [0.0] * len(u)
    for i in range(len(u)):
        y[i] = sign_of(u[i])
    return tuple(y)


@kernel
def sign_modes(x, major, u):
    """sign(u) at a major step; within a step the sign mode (1 or -1)."""
    y = [0.0] * len(x)
    for k in range(len(x)):
        y[k] = sign_of(u[k]) if major != 0.0 else x[k]
    return tuple(y)


@kernel
def sign_modes_scalar(x, major, u):
    y = sign_modes(x, major, u)
    return y[0]


class _SignSwitched(ModeSwitched):
    """Abs and Sign: in continuous time one sign mode per element, switched where the element crosses 0."""

    params = (ZERO_CROSSING,)
    inputs = (Port("in", shape="any"),)
    outputs = (Port("out", shape="any"),)
    _plain: tuple = ()
    _moded: tuple = ()

    def output_shapes(self, input_shapes):
        self._scalar = _all_scalar(input_shapes)
        self._width = _width(input_shapes[0]) if input_shapes[0] != "any" else 1
        self.kernels = Kernels(output=self._plain[0] if self._scalar else self._plain[1])
        return [input_shapes[0] if input_shapes[0] != "any" else ()]

    def mode_kernels(self):
        n = self._width
        out = self._moded[0] if self._scalar else self._moded[1]
        return (Kernels(output=out, derivative=no_derivative, jump=sign_jump, zero_crossings=sign_zero_crossings,
                        on_zero_crossing=sign_on_zero_crossing, inputs=(Pack(("in",), n),)), n, (0,) * n)

    def mode_initial(self):
        return [1.0] * self.num_states


@register(category="math")
class Abs(_SignSwitched):
    """y = |u|, element-wise; in continuous time the sign change of each element is a zero crossing."""

    _plain = (abs_scalar, abs_vector)
    _moded = (abs_modes_scalar, abs_modes)


@register(category="math")
class Sign(_SignSwitched):
    """y = 1 for u > 0, -1 for u < 0, 0 for u = 0, element-wise (Simulink's Sign); in continuous time the sign
    change of each element is a zero crossing."""

    _plain = (sign_scalar, sign_vector)
    _moded = (sign_modes_scalar, sign_modes)


MATH_FUNCTIONS = ("exp", "log", "log10", "sqrt", "square", "reciprocal", "sin", "cos", "tan", "asin", "acos",
                  "atan", "sinh", "cosh", "tanh", "sign", "atan2", "hypot", "pow", "min", "max")
_BINARY = ("atan2", "hypot", "pow", "min", "max")


@kernel
def math_function(code, a, b):
    """MATH_FUNCTIONS[code] of a (and b for the two-input ones); math's domain errors raise in Python."""
    if code < 8.0:
        if code == 0.0:
            return math.exp(a)
        if code == 1.0:
            return math.log(a)
        if code == 2.0:
            return math.log10(a)
        if code == 3.0:
            return math.sqrt(a)
        if code == 4.0:
            return a * a
        if code == 5.0:
            return 1.0 / a
        if code == 6.0:
            return math.sin(a)
        return math.cos(a)
    if code < 16.0:
        if code == 8.0:
            return math.tan(a)
        if code == 9.0:
            return math.asin(a)
        if code == 10.0:
            return math.acos(a)
        if code == 11.0:
            return math.atan(a)
        if code == 12.0:
            return math.sinh(a)
        if code == 13.0:
            return math.cosh(a)
        if code == 14.0:
            return math.tanh(a)
        return 1.0 if a > 0.0 else (-1.0 if a < 0.0 else 0.0 * a)
    if code == 16.0:
        return math.atan2(a, b)
    if code == 17.0:
        return math.hypot(a, b)
    if code == 18.0:
        return math.pow(a, b)
    if code == 19.0:
        return min(a, b)
    return max(a, b)


@kernel
def math_function_ieee(code, a, b):
    """math_function with IEEE results (NaN, inf) where Python's math raises: numpy's results, for vectors."""
    if (code == 1.0 or code == 2.0) and a <= 0.0:
        return -math.inf if a == 0.0 else math.nan
    if code == 3.0 and a < 0.0:
        return math.nan
    if code == 5.0 and a == 0.0:
        return math.copysign(math.inf, a)
    if (code == 9.0 or code == 10.0) and (a > 1.0 or a < -1.0):
        return math.nan
    if (code == 0.0 or code == 12.0 or code == 13.0) and (a > 710.0 or a < -710.0):
        if code == 0.0:
            return math.inf if a > 0.0 else 0.0
        return math.copysign(math.inf, a) if code == 12.0 else math.inf
    if code == 18.0:
        if a < 0.0 and math.floor(b) != b:
            return math.nan
        if a == 0.0 and b < 0.0:
            return math.inf
    return math_function(code, a, b)


@kernel
def math_function1(P, u):
    return math_function(P[0], u, 0.0)


@kernel
def math_function2(P, a, b):
    return math_function(P[0], a, b)


@kernel
def math_function_vector(P, u):
    """Element-wise over u = in1's elements (a one-input function)."""
    y = [0.0] * len(u)
    for i in range(len(u)):
        y[i] = math_function_ieee(P[0], u[i], 0.0)
    return tuple(y)


@kernel
def math_function_vector2(P, u):
    """Element-wise over u = (in1 elements..., in2 elements...) (a two-input function)."""
    n = len(u) // 2
    y = [0.0] * n
    for i in range(n):
        y[i] = math_function_ieee(P[0], u[i], u[i + n])
    return tuple(y)


@register(category="math")
class MathFunction(KernelBlock):
    """y = f(u) element-wise for a whitelisted ``function``; atan2, hypot, pow, min and max take two inputs.

    One-input functions read port ``in``; two-input ones read ``in1`` and ``in2``: atan2(in1, in2) is the angle
    of (x = in2, y = in1) in rad, pow is in1 ** in2. Angles are in rad. On scalars a domain error (log of a
    negative number, asin(2), pow(-8, 1/3)) stops an interpreted run with an error naming the block (compiled:
    NaN, reported by the check of the logged signals); vectors follow IEEE and numpy (NaN or inf)."""

    params = (Param("function", "choice", default="exp", choices=MATH_FUNCTIONS,
                    doc="one of " + ", ".join(MATH_FUNCTIONS)),)

    def configure(self):
        two = self.function in _BINARY
        self.inputs = (Port("in1", shape="any"), Port("in2", shape="any")) if two else (Port("in", shape="any"),)
        self.outputs = (Port("out", shape="any"),)

    def output_shapes(self, input_shapes):
        two = len(self.inputs) == 2
        out = _broadcast(input_shapes)
        if out == ():
            self.kernels = Kernels(output=math_function2 if two else math_function1)
        else:
            names = tuple(p.name for p in self.inputs)
            self.kernels = Kernels(output=math_function_vector2 if two else math_function_vector,
                                   inputs=(Pack(names, _width(out)),))
        return [out]

    def kernel_state(self) -> KernelState:
        return KernelState((float(MATH_FUNCTIONS.index(self.function)),))


def _limits(value, name):
    arr = np.asarray(value, dtype=float)
    if arr.ndim > 1:
        raise ParameterError(f"parameter '{name}': expected a scalar or a vector, got shape {arr.shape}")
    if np.isnan(arr).any():
        raise ParameterError(f"parameter '{name}': contains NaN")
    return float(arr) if arr.ndim == 0 else arr


@kernel
def saturate(lo, hi, u):
    return lo if u < lo else (hi if u > hi else u)


@kernel
def saturation_scalar(P, u):
    return saturate(P[0], P[1], u)


@kernel
def saturation_vector(P, u):
    lo, hi = P
    y = [0.0] * len(u)
    for i in range(len(u)):
        y[i] = saturate(lo[i], hi[i], u[i])
    return tuple(y)


@kernel
def saturation_modes(P, x, major, u):
    """The saturated u at a major step; within a step the branch each mode holds (1 upper, -1 lower, 0 u)."""
    lo, hi = P
    y = [0.0] * len(x)
    for k in range(len(x)):
        if major != 0.0:
            y[k] = saturate(lo[k], hi[k], u[k])
        elif x[k] > 0.5:
            y[k] = hi[k]
        elif x[k] < -0.5:
            y[k] = lo[k]
        else:
            y[k] = u[k]
    return tuple(y)


@kernel
def saturation_modes_scalar(P, x, major, u):
    y = saturation_modes(P, x, major, u)
    return y[0]


@register(category="math")
class Saturation(ModeSwitched):
    """y = min(max(u, lower), upper), element-wise; limits are scalars or vectors (one per element). In
    continuous time reaching and leaving a limit are zero crossings (blocks/core/modes.py)."""

    params = (Param("upper", "any", default=0.5, doc="upper limit (scalar or list)"),
              Param("lower", "any", default=-0.5, doc="lower limit (scalar or list)"),
              ZERO_CROSSING)
    inputs = (Port("in", shape="any"),)
    outputs = (Port("out", shape="any"),)

    def configure(self):
        self._hi = _limits(self.upper, "upper")
        self._lo = _limits(self.lower, "lower")
        try:
            above = np.greater(self._lo, self._hi)
        except ValueError:
            raise ParameterError(f"parameter 'lower': {np.size(self._lo)} limits but 'upper' has "
                                 f"{np.size(self._hi)}") from None
        if np.any(above):
            raise ParameterError(f"parameter 'lower': must not exceed 'upper' (lower {self.lower}, "
                                 f"upper {self.upper})")

    def output_shapes(self, input_shapes):
        shape = _broadcast([input_shapes[0], np.shape(self._hi), np.shape(self._lo)])
        self._shape = shape
        if shape == ():
            self.kernels = Kernels(output=saturation_scalar)
        else:
            self.kernels = Kernels(output=saturation_vector, inputs=(Pack(("in",), _width(shape)),))
        return [shape]

    def mode_kernels(self):
        n = _width(self._shape)
        return (Kernels(output=saturation_modes_scalar if self._shape == () else saturation_modes,
                        derivative=no_derivative, jump=band_jump, zero_crossings=band_zero_crossings,
                        on_zero_crossing=band_on_zero_crossing, inputs=(Pack(("in",), n),)), n, (0,) * (2 * n))

    def kernel_state(self) -> KernelState:
        if self._shape == () and not self._modes:
            return KernelState((self._lo, self._hi))
        shape = self._shape if self._shape != () else (1,)
        return KernelState(tuple(_floats(np.broadcast_to(v, shape)) for v in (self._lo, self._hi)))


SWITCH_CRITERIA = ("u2 >= threshold", "u2 > threshold", "u2 != 0")


@kernel
def switch_passes(P, c):
    """1.0 when the control value c meets the criterion (P = (criterion code, threshold))."""
    if P[0] == 0.0:
        return 1.0 if c >= P[1] else 0.0
    if P[0] == 1.0:
        return 1.0 if c > P[1] else 0.0
    return 1.0 if c != 0.0 else 0.0


@kernel
def switch_output(P, a, c, b):
    return a if switch_passes(P, c) != 0.0 else b


@kernel
def switch_elementwise(P, a, c, b):
    y = [0.0] * len(a)
    for i in range(len(a)):
        y[i] = a[i] if switch_passes(P, c[i]) != 0.0 else b[i]
    return tuple(y)


@kernel
def pass_mode(c, threshold, m):
    """A Switch's mode at a major step (1 passes in1, 0 in3): by the side of the threshold, kept on it."""
    if c > threshold:
        return 1.0
    if c < threshold:
        return 0.0
    return m


@kernel
def pass_mode_at_event(c, threshold, m):
    """The mode after ctrl crossed the threshold; on it, the side the crossing came to."""
    if c > threshold:
        return 1.0
    if c < threshold:
        return 0.0
    return 1.0 - m


@kernel
def switch_modes(P, x, major, a, c, b):
    """in1 or in3 by the criterion at a major step, by the mode within a step."""
    passes = switch_passes(P, c) if major != 0.0 else x[0]
    return a if passes != 0.0 else b


@kernel
def switch_modes_elementwise(P, x, major, a, c, b):
    y = [0.0] * len(a)
    for i in range(len(a)):
        passes = switch_passes(P, c[i]) if major != 0.0 else x[i]
        y[i] = a[i] if passes != 0.0 else b[i]
    return tuple(y)


@kernel
def switch_zero_crossings(P, x, a, c, b):
    return (c - P[1],)


@kernel
def switch_zero_crossings_elementwise(P, x, a, c, b):
    z = [0.0] * len(c)
    for i in range(len(c)):
        z[i] = c[i] - P[1]
    return tuple(z)


@kernel
def switch_on_zero_crossing(P, x, index, a, c, b):
    return (pass_mode_at_event(c, P[1], x[0]),)


@kernel
def switch_on_zero_crossing_elementwise(P, x, index, a, c, b):
    y = list(x)
    y[index] = pass_mode_at_event(c[index], P[1], x[index])
    return tuple(y)


@kernel
def switch_jump(P, x, a, c, b):
    return (pass_mode(c, P[1], x[0]),)


@kernel
def switch_jump_elementwise(P, x, a, c, b):
    y = list(x)
    for i in range(len(x)):
        y[i] = pass_mode(c[i], P[1], x[i])
    return tuple(y)


@register(category="math")
class Switch(ModeSwitched):
    """y = in1 if the control input ctrl (Simulink's u2) meets ``criterion``, else in3.

    criterion: 'u2 >= threshold' (default), 'u2 > threshold' or 'u2 != 0'. in1 and in3 have the same shape; a
    vector ctrl of that shape switches element by element. In continuous time ctrl crossing the threshold is a
    zero crossing (blocks/core/modes.py; not for 'u2 != 0', which differs from 'u2 = 0' only at an instant)."""

    params = (Param("criterion", "choice", default="u2 >= threshold", choices=SWITCH_CRITERIA,
                    doc="when in1 passes: " + " | ".join(SWITCH_CRITERIA)),
              Param("threshold", "float", default=0.0, doc="compared with ctrl"),
              ZERO_CROSSING)
    inputs = (Port("in1", shape="any", doc="passed when the criterion holds"),
              Port("ctrl", shape="any", doc="control input (u2)"),
              Port("in3", shape="any", doc="passed otherwise"))
    outputs = (Port("out", shape="any"),)

    def output_shapes(self, input_shapes):
        a, c, b = input_shapes
        if a != "any" and b != "any" and a != b:
            raise ValueError(f"in1 is {_text(a)} but in3 is {_text(b)}; they must match")
        data = a if a != "any" else b
        if c not in ("any", ()) and data != "any" and c != data:
            raise ValueError(f"ctrl is {_text(c)}: expected a scalar or {_text(data)} like in1 and in3")
        self._ctrl_width = 1 if c in ((), "any") else _width(c)
        self._elementwise = c not in ((), "any")
        self.kernels = Kernels(output=switch_elementwise if self._elementwise else switch_output)
        return [data if data != "any" else ()]

    def mode_kernels(self):
        if self.criterion == "u2 != 0":
            return None
        n = self._ctrl_width
        if self._elementwise:
            return (Kernels(output=switch_modes_elementwise, derivative=no_derivative, jump=switch_jump_elementwise,
                            zero_crossings=switch_zero_crossings_elementwise,
                            on_zero_crossing=switch_on_zero_crossing_elementwise), n, (0,) * n)
        return (Kernels(output=switch_modes, derivative=no_derivative, jump=switch_jump,
                        zero_crossings=switch_zero_crossings, on_zero_crossing=switch_on_zero_crossing), 1, (0,))

    def kernel_state(self) -> KernelState:
        return KernelState((float(SWITCH_CRITERIA.index(self.criterion)), self.threshold))


def _text(shape) -> str:
    return "a scalar" if shape == () else f"shape {tuple(shape)}"


@kernel
def extremum(P, u, i, n, k):
    """The min (P[0] = 0.0) or max of elements i, i + n, ..., of the first k inputs (Python's min/max)."""
    y = u[i]
    for j in range(1, k):
        v = u[j * n + i]
        if P[0] == 0.0:
            y = min(y, v)
        else:
            y = max(y, v)
    return y


@kernel
def minmax_scalar(P, u):
    """Of all the elements (several scalar inputs, or one vector input)."""
    return extremum(P, u, 0, 1, len(u))


@kernel
def minmax_vector(P, u):
    n = len(u) // len(P[1])         # P[1]: one 0.0 per input (their count, as a length)
    y = [0.0] * n
    for i in range(n):
        y[i] = extremum(P, u, i, n, len(u) // n)
    return tuple(y)


@kernel
def minmax_pick(P, u, i, n, k, pref):
    """The candidate (0 .. k-1) holding element i's extreme (candidate j's value u[j n + i]); ties go to
    candidate pref."""
    best = pref
    bv = u[pref * n + i]
    for j in range(k):
        v = u[j * n + i]
        if (P[0] == 0.0 and v < bv) or (P[0] != 0.0 and v > bv):
            best = j
            bv = v
    return best


@kernel
def minmax_modes(P, x, major, u):
    """The extreme of each element at a major step; within a step the candidate its mode selected."""
    n = len(x)
    k = len(u) // n
    y = [0.0] * n
    for i in range(n):
        y[i] = extremum(P, u, i, n, k) if major != 0.0 else u[int(x[i]) * n + i]
    return tuple(y)


@kernel
def minmax_modes_scalar(P, x, major, u):
    y = minmax_modes(P, x, major, u)
    return y[0]


@kernel
def minmax_zero_crossings(P, x, u):
    """For each element i and candidate j: candidate j minus the selected one (rising for max, falling for min
    means j takes over)."""
    n = len(x)
    k = len(u) // n
    z = [0.0] * (n * k)
    for i in range(n):
        s = int(x[i])
        for j in range(k):
            z[i * k + j] = u[j * n + i] - u[s * n + i]
    return tuple(z)


@kernel
def minmax_on_zero_crossing(P, x, index, u):
    n = len(x)
    k = len(u) // n
    i = index // k
    y = list(x)
    y[i] = float(minmax_pick(P, u, i, n, k, index - i * k))
    return tuple(y)


@kernel
def minmax_jump(P, x, u):
    n = len(x)
    k = len(u) // n
    y = list(x)
    for i in range(n):
        y[i] = float(minmax_pick(P, u, i, n, k, int(x[i])))
    return tuple(y)


@register(category="math")
class MinMax(ModeSwitched):
    """y = the minimum (or maximum) of the inputs, element-wise; with one input, of the input's elements. In
    continuous time another input overtaking the selected one is a zero crossing (blocks/core/modes.py)."""

    params = (Param("function", "choice", default="min", choices=("min", "max"), doc="min or max"),
              Param("inputs", "int", default=1, minimum=1, doc="number of inputs in1..inN"),
              ZERO_CROSSING)

    def configure(self):
        n = self.inputs          # the parameter; replaced by the port tuple below
        self.inputs = tuple(Port(f"in{i + 1}", shape="any") for i in range(n))
        self.outputs = (Port("out", shape="any"),)
        self._n = n

    def output_shapes(self, input_shapes):
        names = tuple(p.name for p in self.inputs)
        if self._n == 1:
            self._out, self._candidates = (), _width(input_shapes[0])
            self.kernels = Kernels(output=minmax_scalar, inputs=(Pack(names),))
            return [()]
        out = _broadcast(input_shapes)
        self._out, self._candidates = out, self._n
        self.kernels = Kernels(output=minmax_scalar if out == () else minmax_vector,
                               inputs=(Pack(names, _width(out)),))
        return [out]

    def mode_kernels(self):
        n = _width(self._out)
        direction = 1 if self.function == "max" else -1
        return (Kernels(output=minmax_modes_scalar if self._out == () else minmax_modes, derivative=no_derivative,
                        jump=minmax_jump, zero_crossings=minmax_zero_crossings,
                        on_zero_crossing=minmax_on_zero_crossing, inputs=self.kernels.inputs),
                n, (direction,) * (n * self._candidates))

    def kernel_state(self) -> KernelState:
        return KernelState((0.0 if self.function == "min" else 1.0, (0.0,) * self._n))
