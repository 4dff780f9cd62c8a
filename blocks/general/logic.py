"""Logic and comparison blocks: Relational Operator, Logical Operator, Compare To Constant, Compare To Zero and
the Detect blocks (rise, fall, increase, decrease, change) of Simulink's Logic and Bit Operations library. The engine's signals are floats: true is 1.0, false 0.0, and an
input is true when it is not 0 (NaN counts as true, as in C).

The comparisons <, <=, >, >= have zero-crossing modes in continuous time (blocks/core/modes.py): the
difference of the two compared values is the switching function, so a continuous input crossing the other (or
the constant) switches the output at the located crossing, and within a step the output holds its mode.
"""
from __future__ import annotations

import numpy as np

from quadflow.blocks.core.base import Param, Port, register
from quadflow.blocks.core.errors import ParameterError
from quadflow.blocks.core.kernel import KernelBlock, KernelState, Kernels, Pack, kernel
from quadflow.blocks.core.modes import ZERO_CROSSING, ModeSwitched, no_derivative, sign_mode, sign_mode_at_event

#: Simulink's relational operators (``!=`` is accepted for ``~=``). Its one-input tests isInf, isNaN and
#: isFinite are not offered: a signal that is not finite stops the run (the engine's check of every signal)
RELATIONS = ("==", "~=", "<", "<=", ">=", ">", "!=")
#: the comparisons whose switching is a zero crossing of a - b
_ORDERED = ("<", "<=", ">=", ">")


@kernel
def relate(op, a, b):
    """1.0 when ``a RELATIONS[op] b`` holds, else 0.0."""
    if op == 0.0:
        return 1.0 if a == b else 0.0
    if op == 1.0 or op == 6.0:
        return 1.0 if a != b else 0.0
    if op == 2.0:
        return 1.0 if a < b else 0.0
    if op == 3.0:
        return 1.0 if a <= b else 0.0
    if op == 4.0:
        return 1.0 if a >= b else 0.0
    return 1.0 if a > b else 0.0


@kernel
def relate_mode(op, m):
    """The ordered comparison's value on the side m of a - b (1 above, -1 below)."""
    above = m > 0.0
    if op == 2.0 or op == 3.0:
        return 0.0 if above else 1.0
    return 1.0 if above else 0.0


# P = (operator code, 1.0 when u holds both operands (the Relational Operator: u = (a elements..., b elements...))
# else 0.0, b: the second operand per element (a Compare To block's constant; unused with two inputs))
@kernel
def operands(P, u, n, k):
    """(a, b) of element k of n."""
    if P[1] != 0.0:
        return (u[k], u[n + k])
    b = P[2]
    return (u[k], b[k])


@kernel
def compare_element(P, u, n, k):
    ab = operands(P, u, n, k)
    return relate(P[0], ab[0], ab[1])


@kernel
def compare_vector(P, u):
    """One input (a Compare To block's): u holds the elements a."""
    n = len(u)
    y = [0.0] * n
    for k in range(n):
        y[k] = compare_element(P, u, n, k)
    return tuple(y)


@kernel
def compare_vector2(P, u):
    """Two inputs: u = (a elements..., b elements...)."""
    n = len(u) // 2
    y = [0.0] * n
    for k in range(n):
        y[k] = compare_element(P, u, n, k)
    return tuple(y)


@kernel
def compare_scalar(P, u):
    y = compare_vector(P, u)
    return y[0]


@kernel
def compare_scalar2(P, u):
    y = compare_vector2(P, u)
    return y[0]


@kernel
def compare_modes(P, x, major, u):
    """The comparison at a major step; within a step the value on the side each mode holds."""
    n = len(x)
    y = [0.0] * n
    for k in range(n):
        if major != 0.0:
            ab = operands(P, u, n, k)
            y[k] = relate(P[0], ab[0], ab[1])
        else:
            y[k] = relate_mode(P[0], x[k])
    return tuple(y)


@kernel
def compare_modes_scalar(P, x, major, u):
    y = compare_modes(P, x, major, u)
    return y[0]


@kernel
def compare_zero_crossings(P, x, u):
    """a - b for each element."""
    n = len(x)
    z = [0.0] * n
    for k in range(n):
        ab = operands(P, u, n, k)
        z[k] = ab[0] - ab[1]
    return tuple(z)


@kernel
def compare_on_zero_crossing(P, x, index, u):
    n = len(x)
    y = list(x)
    ab = operands(P, u, n, index)
    y[index] = sign_mode_at_event(ab[0] - ab[1], x[index])
    return tuple(y)


@kernel
def compare_jump(P, x, u):
    n = len(x)
    y = list(x)
    for k in range(n):
        ab = operands(P, u, n, k)
        y[k] = sign_mode(ab[0] - ab[1], x[k])
    return tuple(y)


def _width(shape) -> int:
    return int(np.prod(shape)) if shape not in ((), "any") else 1


class _Comparison(ModeSwitched):
    """A comparison y = (a op b) element-wise, a from the inputs and b from the inputs or a constant."""

    outputs = (Port("out", shape="any"),)

    def _out_shape(self, input_shapes):
        shapes = [s for s in input_shapes if s not in ((), "any")]
        if self._constant is not None and np.ndim(self._constant):
            shapes.append(np.shape(self._constant))
        try:
            return tuple(np.broadcast_shapes(*shapes)) if shapes else ()
        except ValueError:
            raise ValueError(f"cannot compare shapes {', '.join(str(tuple(s)) for s in shapes)} element by "
                             f"element") from None

    _constant = None

    def output_shapes(self, input_shapes):
        self._shape = out = self._out_shape(input_shapes)
        names = tuple(p.name for p in self.inputs)
        two = len(self.inputs) == 2
        self.kernels = Kernels(output=(compare_scalar2 if two else compare_scalar) if out == () else
                               (compare_vector2 if two else compare_vector), inputs=(Pack(names, _width(out)),))
        return [out]

    def mode_kernels(self):
        if self.operator not in _ORDERED:
            return None
        n = _width(self._shape)
        return (Kernels(output=compare_modes_scalar if self._shape == () else compare_modes,
                        derivative=no_derivative, jump=compare_jump, zero_crossings=compare_zero_crossings,
                        on_zero_crossing=compare_on_zero_crossing, inputs=self.kernels.inputs), n, (0,) * n)

    def mode_initial(self):
        return [1.0] * self.num_states

    def kernel_state(self) -> KernelState:
        both = self._constant is None
        b = np.broadcast_to(np.asarray(0.0 if self._constant is None else self._constant, dtype=float),
                            self._shape or (1,))
        return KernelState((float(RELATIONS.index(self.operator)), 1.0 if both else 0.0, tuple(b.reshape(-1).tolist())))


_OPERATOR_DOC = "one of " + ", ".join(RELATIONS)


@register(category="logic")
class RelationalOperator(_Comparison):
    """y = 1.0 when ``in1 operator in2`` holds, else 0.0, element-wise (Simulink's Relational Operator).

    operator: ==, ~= (or !=), <, <=, >=, > compare in1 with in2. Inputs broadcast (a scalar against a vector).
    In continuous time the ordered comparisons switch at the located crossing of in1 - in2 (zero-crossing
    modes)."""

    params = (Param("operator", "choice", default="<=", choices=RELATIONS, doc=_OPERATOR_DOC), ZERO_CROSSING)

    def configure(self):
        self.inputs = (Port("in1", shape="any", doc="left operand"), Port("in2", shape="any", doc="right operand"))


def _constant_value(value, name):
    try:
        c = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"parameter '{name}': expected a number or a vector, got {value!r}") from None
    if c.ndim > 1:
        raise ParameterError(f"parameter '{name}': expected a number or a vector, got shape {c.shape}")
    if np.isnan(c).any():
        raise ParameterError(f"parameter '{name}': contains NaN")
    return float(c) if c.ndim == 0 else c


_COMPARE_OPERATORS = RELATIONS


@register(category="logic")
class CompareToConstant(_Comparison):
    """y = 1.0 when ``in operator constant`` holds, else 0.0, element-wise (Simulink's Compare To Constant).

    ``constant`` is a number, or a vector of the input's length (one per element). In continuous time the
    ordered comparisons switch at the located crossing of the constant (zero-crossing modes)."""

    params = (Param("operator", "choice", default="<=", choices=_COMPARE_OPERATORS,
                    doc="one of " + ", ".join(_COMPARE_OPERATORS)),
              Param("constant", "any", default=3.0, doc="the value compared with (number or vector)"),
              ZERO_CROSSING)
    inputs = (Port("in", shape="any"),)

    def configure(self):
        self._constant = _constant_value(self.constant, "constant")


@register(category="logic")
class CompareToZero(_Comparison):
    """y = 1.0 when ``in operator 0`` holds, else 0.0, element-wise (Simulink's Compare To Zero). In continuous
    time the ordered comparisons switch at the located zero crossing of the input."""

    params = (Param("operator", "choice", default="<=", choices=_COMPARE_OPERATORS,
                    doc="one of " + ", ".join(_COMPARE_OPERATORS)),
              ZERO_CROSSING)
    inputs = (Port("in", shape="any"),)
    _constant = 0.0


# ---------------------------------------------------------------------------------------- Logical Operator

LOGIC_OPERATORS = ("AND", "OR", "NAND", "NOR", "XOR", "NXOR", "NOT")


@kernel
def logic_of(op, u, e, n, k):
    """LOGIC_OPERATORS[op] over elements e, e + n, ..., of the k operands (true: not 0.0)."""
    count = 0
    for j in range(k):
        if u[j * n + e] != 0.0:
            count += 1
    if op == 0.0:
        return 1.0 if count == k else 0.0
    if op == 1.0:
        return 1.0 if count > 0 else 0.0
    if op == 2.0:
        return 0.0 if count == k else 1.0
    if op == 3.0:
        return 0.0 if count > 0 else 1.0
    if op == 4.0:
        return 1.0 if count % 2 == 1 else 0.0
    if op == 5.0:
        return 0.0 if count % 2 == 1 else 1.0
    return 0.0 if count > 0 else 1.0


@kernel
def logic_reduce(P, u):
    """Over all elements of the one input (or of several scalar inputs)."""
    return logic_of(P[0], u, 0, 1, len(u))


@kernel
def logic_elementwise(P, u):
    """Element by element over the inputs (P[1]: one 0.0 per input)."""
    k = len(P[1])
    n = len(u) // k
    y = [0.0] * n
    for e in range(n):
        y[e] = logic_of(P[0], u, e, n, k)
    return tuple(y)


@register(category="logic")
class LogicalOperator(KernelBlock):
    """y = the logical operation over the inputs: 1.0 true, 0.0 false; an input is true when it is not 0
    (Simulink's Logical Operator).

    operator: AND (all true), OR (any), NAND, NOR, XOR (an odd number true), NXOR (an even number), NOT (the one
    input negated, element-wise). ``inputs`` sets the number of input ports in1..inN (Simulink's 'number of
    input ports'); several inputs combine element by element (scalars broadcast); a single input (other than
    NOT) combines its own elements into a scalar."""

    params = (Param("operator", "choice", default="AND", choices=LOGIC_OPERATORS,
                    doc="one of " + ", ".join(LOGIC_OPERATORS)),
              Param("inputs", "int", default=2, minimum=1, doc="number of input ports (NOT: 1)"))
    outputs = (Port("out", shape="any"),)

    def configure(self):
        n = self.inputs          # the parameter; replaced by the port tuple below
        if self.operator == "NOT":
            if n not in (1, 2):          # 2: the default left as it is
                raise ParameterError(f"parameter 'inputs': NOT takes one input, got {n}")
            n = 1
        self._n = n
        self.inputs = (Port("in", shape="any"),) if n == 1 else \
            tuple(Port(f"in{i + 1}", shape="any") for i in range(n))

    def output_shapes(self, input_shapes):
        names = tuple(p.name for p in self.inputs)
        if self._n == 1 and self.operator != "NOT":
            self.kernels = Kernels(output=logic_reduce, inputs=(Pack(names),))
            return [()]
        shapes = [s for s in input_shapes if s not in ((), "any")]
        try:
            out = tuple(np.broadcast_shapes(*shapes)) if shapes else ()
        except ValueError:
            raise ValueError(f"the inputs have shapes {', '.join(str(tuple(s)) for s in shapes)}: they must "
                             f"match (or be scalars)") from None
        if out == ():
            self.kernels = Kernels(output=logic_reduce, inputs=(Pack(names, 1),))
        else:
            self.kernels = Kernels(output=logic_elementwise, inputs=(Pack(names, _width(out)),))
        return [out]

    def kernel_state(self) -> KernelState:
        return KernelState((float(LOGIC_OPERATORS.index(self.operator)), (0.0,) * self._n))


# ---------------------------------------------------------------------------------------------- Detect blocks
# d = the previous input per element (``initial`` before the first sample); P = (detection code,)

DETECTIONS = ("rise_positive", "rise_nonnegative", "fall_negative", "fall_nonpositive", "increase", "decrease",
              "change")


@kernel
def detected(code, prev, u):
    """1.0 when going from prev to u is the detection DETECTIONS[code]."""
    if code == 0.0:
        return 1.0 if u > 0.0 and prev <= 0.0 else 0.0
    if code == 1.0:
        return 1.0 if u >= 0.0 and prev < 0.0 else 0.0
    if code == 2.0:
        return 1.0 if u < 0.0 and prev >= 0.0 else 0.0
    if code == 3.0:
        return 1.0 if u <= 0.0 and prev > 0.0 else 0.0
    if code == 4.0:
        return 1.0 if u > prev else 0.0
    if code == 5.0:
        return 1.0 if u < prev else 0.0
    return 1.0 if u != prev else 0.0


@kernel
def detect_output(P, d, u):
    y = [0.0] * len(u)
    for k in range(len(u)):
        y[k] = detected(P[0], d[k], u[k])
    return tuple(y)


@kernel
def detect_output_scalar(P, d, u):
    return detected(P[0], d[0], u[0])


@kernel
def detect_update(d, u):
    return u


class _Detect(KernelBlock):
    """y = 1.0 at the sample hit where the input makes the detection (against the previous hit's input)."""

    params = (Param("initial", "any", default=0.0, doc="the input before the first sample (Simulink's initial "
                                                         "condition)"),)
    inputs = (Port("in", shape="any"),)
    outputs = (Port("out", shape="any"),)
    requires_discrete = True
    _detection = ""

    def configure(self):
        self._init = _constant_value(self.initial, "initial")

    def output_shapes(self, input_shapes):
        shapes = [s for s in (input_shapes[0], np.shape(self._init)) if s not in ((), "any")]
        if len(shapes) == 2 and tuple(shapes[0]) != tuple(shapes[1]):
            raise ValueError(f"parameter 'initial' has shape {np.shape(self._init)} but the input is "
                             f"{tuple(shapes[0])}")
        self._shape = out = tuple(shapes[0]) if shapes else ()
        self.kernels = Kernels(output=detect_output_scalar if out == () else detect_output, update=detect_update,
                               inputs=(Pack(("in",), _width(out)),))
        return [out]

    def kernel_state(self) -> KernelState:
        init = np.broadcast_to(np.asarray(self._init, dtype=float), self._shape or (1,))
        return KernelState((float(DETECTIONS.index(self._detection)),), tuple(init.reshape(-1).tolist()))


@register(category="logic")
class DetectRisePositive(_Detect):
    """y = 1.0 when u > 0 and the previous sample's u <= 0, else 0.0 (Simulink's Detect Rise Positive),
    element-wise; sampled (at the solver step by default)."""

    _detection = "rise_positive"


@register(category="logic")
class DetectRiseNonnegative(_Detect):
    """y = 1.0 when u >= 0 and the previous sample's u < 0, else 0.0 (Simulink's Detect Rise Nonnegative)."""

    _detection = "rise_nonnegative"


@register(category="logic")
class DetectFallNegative(_Detect):
    """y = 1.0 when u < 0 and the previous sample's u >= 0, else 0.0 (Simulink's Detect Fall Negative)."""

    _detection = "fall_negative"


@register(category="logic")
class DetectFallNonpositive(_Detect):
    """y = 1.0 when u <= 0 and the previous sample's u > 0, else 0.0 (Simulink's Detect Fall Nonpositive)."""

    _detection = "fall_nonpositive"


@register(category="logic")
class DetectIncrease(_Detect):
    """y = 1.0 when u is above the previous sample's u, else 0.0 (Simulink's Detect Increase)."""

    _detection = "increase"


@register(category="logic")
class DetectDecrease(_Detect):
    """y = 1.0 when u is below the previous sample's u, else 0.0 (Simulink's Detect Decrease)."""

    _detection = "decrease"


@register(category="logic")
class DetectChange(_Detect):
    """y = 1.0 when u differs from the previous sample's u, else 0.0 (Simulink's Detect Change)."""

    _detection = "change"
