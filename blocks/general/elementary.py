"""Simulink's small math blocks that MathFunction and Gain's kernels nearly cover: Bias, Unary Minus,
Trigonometric Function, Sqrt and Dot Product (units follow the input; angles in rad).

Each reuses the existing kernels where they compute the same thing (Gain's for Unary Minus, MathFunction's for
the trigonometric and square-root functions it has, and adds kernels
only for what they lack (asinh, acosh, atanh, the signed and reciprocal square roots, the bias).
"""
from __future__ import annotations

import math

import numpy as np

from quadflow.blocks.core.base import Param, Port, register
from quadflow.blocks.core.errors import ParameterError
from quadflow.blocks.core.kernel import KernelBlock, KernelState, Kernels, Pack, kernel
from quadflow.blocks.general.math_ops import (MATH_FUNCTIONS, MathFunction, gain_scalar, gain_vector)


def _width(shape) -> int:
    return int(np.prod(shape)) if shape not in ((), "any") else 1


def _broadcast(input_shapes, *more) -> tuple:
    shapes = [s for s in list(input_shapes) + list(more) if s not in ((), "any")]
    try:
        return tuple(np.broadcast_shapes(*shapes)) if shapes else ()
    except ValueError:
        raise ValueError(f"shapes {', '.join(str(tuple(s)) for s in shapes)} do not match element by element") \
            from None


# ---------------------------------------------------------------------------------------------------- Bias

@kernel
def bias_scalar(P, u):
    return u + P[0]


@kernel
def bias_vector(P, u):
    """y[i] = u[i] + b[i] (u broadcast to b's length by the engine)."""
    b = P[0]
    y = [0.0] * len(u)
    for i in range(len(u)):
        y[i] = u[i] + b[i]
    return tuple(y)


@register(category="math")
class Bias(KernelBlock):
    """y = u + bias (Simulink's Bias), element-wise; ``bias`` a number or one per element, in the input's
    units."""

    params = (Param("bias", "any", default=0.0, doc="added to the input (number or vector)"),)
    inputs = (Port("in", shape="any"),)
    outputs = (Port("out", shape="any"),)

    def configure(self):
        try:
            b = np.asarray(self.bias, dtype=float)
        except (TypeError, ValueError):
            raise ParameterError(f"parameter 'bias': expected a number or a vector, got {self.bias!r}") from None
        if b.ndim > 1 or np.isnan(b).any():
            raise ParameterError(f"parameter 'bias': expected a number or a vector (no NaN), got {self.bias!r}")
        self._b = b

    def output_shapes(self, input_shapes):
        self._shape = out = _broadcast(input_shapes, self._b.shape)
        self.kernels = Kernels(output=bias_scalar) if out == () else \
            Kernels(output=bias_vector, inputs=(Pack(("in",), _width(out)),))
        return [out]

    def kernel_state(self) -> KernelState:
        if self._shape == ():
            return KernelState((float(self._b),))
        return KernelState((tuple(np.broadcast_to(self._b, self._shape).reshape(-1).tolist()),))


# --------------------------------------------------------------------------------------------- Unary Minus

@register(category="math")
class UnaryMinus(KernelBlock):
    """y = -u, element-wise (Simulink's Unary Minus; Gain's kernels with k = -1, which negate exactly)."""

    inputs = (Port("in", shape="any"),)
    outputs = (Port("out", shape="any"),)

    def output_shapes(self, input_shapes):
        u = input_shapes[0]
        self.kernels = Kernels(output=gain_scalar if u in ((), "any") else gain_vector)
        return [u if u != "any" else ()]

    def kernel_state(self) -> KernelState:
        return KernelState((-1.0,))


# ------------------------------------------------------------------------- functions MathFunction lacks

EXTRA_FUNCTIONS = ("asinh", "acosh", "atanh", "signedSqrt", "rSqrt")


@kernel
def extra_function(code, a):
    """EXTRA_FUNCTIONS[code] of a; math's domain errors raise in Python."""
    if code == 0.0:
        return math.asinh(a)
    if code == 1.0:
        return math.acosh(a)
    if code == 2.0:
        return math.atanh(a)
    if code == 3.0:
        return math.sqrt(a) if a >= 0.0 else 0.0 - math.sqrt(0.0 - a)
    return 1.0 / math.sqrt(a)


@kernel
def extra_function_ieee(code, a):
    """extra_function with IEEE results (NaN, inf) where Python's math raises: for vectors, as numpy."""
    if code == 1.0 and a < 1.0:
        return math.nan
    if code == 2.0:
        if a > 1.0 or a < -1.0:
            return math.nan
        if a == 1.0 or a == -1.0:
            return math.copysign(math.inf, a)
    if code == 4.0:
        if a < 0.0:
            return math.nan
        if a == 0.0:
            return math.copysign(math.inf, a)
    return extra_function(code, a)


@kernel
def extra_function_scalar(P, u):
    return extra_function(P[0], u)


@kernel
def extra_function_vector(P, u):
    y = [0.0] * len(u)
    for i in range(len(u)):
        y[i] = extra_function_ieee(P[0], u[i])
    return tuple(y)


class _Functions(MathFunction):
    """A MathFunction restricted to some functions, with those it lacks (EXTRA_FUNCTIONS) added."""

    def configure(self):
        if self.function in MATH_FUNCTIONS:
            super().configure()
            return
        self.inputs = (Port("in", shape="any"),)
        self.outputs = (Port("out", shape="any"),)

    def output_shapes(self, input_shapes):
        if self.function in MATH_FUNCTIONS:
            return super().output_shapes(input_shapes)
        u = input_shapes[0]
        self.kernels = Kernels(output=extra_function_scalar if u in ((), "any") else extra_function_vector)
        return [u if u != "any" else ()]

    def kernel_state(self) -> KernelState:
        if self.function in MATH_FUNCTIONS:
            return super().kernel_state()
        return KernelState((float(EXTRA_FUNCTIONS.index(self.function)),))


TRIG_FUNCTIONS = ("sin", "cos", "tan", "asin", "acos", "atan", "atan2", "sinh", "cosh", "tanh", "asinh", "acosh",
                  "atanh")


@register(category="math")
class TrigonometricFunction(_Functions):
    """y = f(u), element-wise, f one of sin, cos, tan, asin, acos, atan, atan2, sinh, cosh, tanh, asinh, acosh,
    atanh (Simulink's Trigonometric Function); angles in rad. atan2 takes two inputs: atan2(in1, in2) is the
    angle of (x = in2, y = in1), as Simulink's u1 and u2. Outside a function's domain (asin(2), acosh(0.5),
    atanh(1)) a scalar stops an interpreted run with an error naming the block (compiled: NaN or inf, reported
    by the check of the signals); vectors follow IEEE and numpy."""

    params = (Param("function", "choice", default="sin", choices=TRIG_FUNCTIONS,
                    doc="one of " + ", ".join(TRIG_FUNCTIONS)),)


SQRT_FUNCTIONS = ("sqrt", "signedSqrt", "rSqrt")


@register(category="math")
class Sqrt(_Functions):
    """y = sqrt(u) (``sqrt``), sign(u) sqrt(|u|) (``signedSqrt``) or 1 / sqrt(u) (``rSqrt``), element-wise
    (Simulink's Sqrt). A negative input to sqrt or rSqrt is outside the domain (as for MathFunction)."""

    params = (Param("function", "choice", default="sqrt", choices=SQRT_FUNCTIONS,
                    doc="one of " + ", ".join(SQRT_FUNCTIONS)),)


# --------------------------------------------------------------------------------------------- Dot Product

@kernel
def dot_product(a, b):
    """sum of a[i] b[i] from 0.0, in index order (the arithmetic of Gain's matrix product, one row)."""
    acc = 0.0
    for i in range(len(a)):
        acc += a[i] * b[i]
    return acc


@register(category="math")
class DotProduct(KernelBlock):
    """y = sum over i of in1[i] in2[i] (Simulink's Dot Product, on real signals); a scalar input is broadcast
    to the other's length. The output is a scalar in the product of the inputs' units."""

    inputs = (Port("in1", shape="any"), Port("in2", shape="any"))
    outputs = (Port("out"),)

    def output_shapes(self, input_shapes):
        shape = _broadcast(input_shapes)
        if len(shape) > 1:
            raise ValueError(f"the inputs have shape {shape}: Dot Product takes vectors")
        n = _width(shape)
        self.kernels = Kernels(output=dot_product, inputs=(Pack(("in1",), n), Pack(("in2",), n)))
        return [()]
