"""Fcn: one expression of the input ``u`` (Simulink's Fcn block), run as a kernel in both engine tiers.

The expression is Simulink's syntax: ``u`` (a scalar input) or its elements ``u(1)``, ``u[1]`` (1-based), numbers,
``pi`` and ``e``, ``+ - * /``, ``^`` (power), unary minus, the comparisons ``== != < > <= >=`` and ``&& || !``
(1 for true, 0 for false), and the functions in ``FUNCTIONS``. It is parsed with Python's ``ast`` after a
token-level translation of ``^ && || !``, and every node is checked against a whitelist; it is never evaluated.
The block's kernel is Python source written from the checked tree alone: numbers written back from their float
values, ``u`` and its integer indices, and the names of ``FUNCTIONS``' translations, so no text of the user's
reaches the kernel. Both tiers run that kernel (the compiled tier translates it to C like any other kernel).
"""
from __future__ import annotations

import ast
import hashlib
import io
import linecache
import math
import re
import tokenize

from quadflow.blocks.core.base import Param, Port, register
from quadflow.blocks.core.errors import ParameterError
from quadflow.blocks.core.kernel import KernelBlock, KernelState, Kernels, kernel

#: Simulink's Fcn functions -> (number of arguments, the kernel text with {0}, {1} for the arguments)
FUNCTIONS = {
    "sin": (1, "math.sin({0})"), "cos": (1, "math.cos({0})"), "tan": (1, "math.tan({0})"),
    "asin": (1, "math.asin({0})"), "acos": (1, "math.acos({0})"), "atan": (1, "math.atan({0})"),
    "atan2": (2, "math.atan2({0}, {1})"), "sinh": (1, "math.sinh({0})"), "cosh": (1, "math.cosh({0})"),
    "tanh": (1, "math.tanh({0})"), "exp": (1, "math.exp({0})"), "log": (1, "math.log({0})"),
    "ln": (1, "math.log({0})"), "log10": (1, "math.log10({0})"), "sqrt": (1, "math.sqrt({0})"),
    "abs": (1, "abs({0})"), "fabs": (1, "abs({0})"), "floor": (1, "float(math.floor({0}))"),
    "ceil": (1, "float(math.ceil({0}))"), "hypot": (2, "math.hypot({0}, {1})"), "pow": (2, "({0} ** {1})"),
    "power": (2, "({0} ** {1})"), "rem": (2, "math.fmod({0}, {1})"), "min": (2, "min({0}, {1})"),
    "max": (2, "max({0}, {1})"), "sgn": (1, "(1.0 if {0} > 0.0 else (-1.0 if {0} < 0.0 else 0.0))"),
}
CONSTANTS = {"pi": math.pi, "e": math.e}
MAX_LENGTH = 2000            # characters of an expression
MAX_NODES = 400              # nodes of its tree
MAX_EXPONENT = 1024.0        # |a constant exponent| (beyond it every finite base but 1 overflows or vanishes)
_COMPARE = {ast.Eq: "==", ast.NotEq: "!=", ast.Lt: "<", ast.Gt: ">", ast.LtE: "<=", ast.GtE: ">="}
_BINARY = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/", ast.Pow: "**"}
_EXPECTED = "u, u(i), a number, pi, e, + - * / ^, a comparison, && || !, or one of " + ", ".join(sorted(FUNCTIONS))


def _error(text: str, token: str, expected: str) -> ParameterError:
    return ParameterError(f"parameter 'expression': {token!r} in {text!r} is not allowed; expected {expected}")


def _to_python(text: str) -> str:
    """Simulink's operators as Python's, token by token (a string, an attribute or any other token that is
    not part of the syntax stays as it is and is refused by the tree's check)."""
    if len(text) > MAX_LENGTH:
        raise ParameterError(f"parameter 'expression': longer than {MAX_LENGTH} characters ({len(text)})")
    if any(c in text for c in "\n\r;"):
        raise ParameterError(f"parameter 'expression': one expression on one line expected, got {text!r}")
    out = re.sub(r"&&", " and ", text)
    out = re.sub(r"\|\|", " or ", out)
    out = re.sub(r"!(?!=)", " not ", out)
    out = out.replace("^", "**")
    try:
        list(tokenize.generate_tokens(io.StringIO(out).readline))
    except (tokenize.TokenError, SyntaxError, IndentationError):
        raise ParameterError(f"parameter 'expression': {text!r} is not a complete expression (unbalanced "
                             f"brackets?)") from None
    return out


class _Writer:
    """The kernel's text from a checked tree; ``width`` the input's number of elements (None: a scalar)."""

    def __init__(self, text: str):
        self.text, self.nodes, self.max_index = text, 0, 0

    def bad(self, node, expected=_EXPECTED):
        seg = ast.get_source_segment(self.src, node) if hasattr(self, "src") else None
        raise _error(self.text, seg or type(node).__name__, expected)

    def number(self, node) -> str:
        v = node.value
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            self.bad(node, "a number")
        if isinstance(v, int) and abs(v) > 2 ** 53:
            self.bad(node, "a number of at most 2^53 (a float's integers)")
        f = float(v)
        if not math.isfinite(f):
            self.bad(node, "a finite number")
        return repr(f)

    def element(self, node, index_node) -> str:
        if not isinstance(index_node, ast.Constant) or isinstance(index_node.value, bool) or \
                not isinstance(index_node.value, int) or index_node.value < 1:
            self.bad(index_node, "an element index: a whole number from 1")
        k = int(index_node.value)
        if k > 1_000_000:
            self.bad(index_node, "an element index of the input")
        self.max_index = max(self.max_index, k)
        return f"U[{k - 1}]"

    def write(self, node) -> str:
        self.nodes += 1
        if self.nodes > MAX_NODES:
            raise ParameterError(f"parameter 'expression': more than {MAX_NODES} terms in {self.text!r}")
        if isinstance(node, ast.Constant):
            return self.number(node)
        if isinstance(node, ast.Name):
            if node.id == "u":
                return "u0"
            if node.id in CONSTANTS:
                return repr(CONSTANTS[node.id])
            self.bad(node, "u, pi or e (names)")
        if isinstance(node, ast.Subscript):
            if not (isinstance(node.value, ast.Name) and node.value.id == "u"):
                self.bad(node, "u[i], an element of the input")
            return self.element(node, node.slice)
        if isinstance(node, ast.Call):
            f = node.func
            if node.keywords or any(isinstance(a, ast.Starred) for a in node.args):
                self.bad(node, "a function of plain arguments")
            if isinstance(f, ast.Name) and f.id == "u":
                if len(node.args) != 1:
                    self.bad(node, "u(i) with one index")
                return self.element(node, node.args[0])
            if not isinstance(f, ast.Name) or f.id not in FUNCTIONS:
                self.bad(f, "one of the functions " + ", ".join(sorted(FUNCTIONS)))
            n, form = FUNCTIONS[f.id]
            if len(node.args) != n:
                self.bad(node, f"{f.id} of {n} argument{'s' if n > 1 else ''}")
            args = [self.write(a) for a in node.args]
            return "(" + form.format(*args) + ")" if "{0}" in form else form
        if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
            if isinstance(node.op, ast.Pow):
                ex = node.right
                if isinstance(ex, ast.UnaryOp) and isinstance(ex.op, (ast.USub, ast.UAdd)):
                    ex = ex.operand
                if isinstance(ex, ast.Constant) and isinstance(ex.value, (int, float)) and \
                        not isinstance(ex.value, bool) and abs(float(ex.value)) > MAX_EXPONENT:
                    self.bad(node.right, f"an exponent of at most {MAX_EXPONENT:g} in size")
            return f"({self.write(node.left)} {_BINARY[type(node.op)]} {self.write(node.right)})"
        if isinstance(node, ast.UnaryOp):
            if isinstance(node.op, ast.USub):
                return f"(-{self.write(node.operand)})"
            if isinstance(node.op, ast.UAdd):
                return self.write(node.operand)
            if isinstance(node.op, ast.Not):
                return f"(1.0 if {self.write(node.operand)} == 0.0 else 0.0)"
        if isinstance(node, ast.BoolOp):
            parts = [f"{self.write(v)} != 0.0" for v in node.values]
            join = " and " if isinstance(node.op, ast.And) else " or "
            return f"(1.0 if {join.join(parts)} else 0.0)"
        if isinstance(node, ast.Compare):
            if len(node.ops) != 1 or type(node.ops[0]) not in _COMPARE:
                self.bad(node, "one comparison (== != < > <= >=) at a time")
            return f"(1.0 if {self.write(node.left)} {_COMPARE[type(node.ops[0])]} " \
                   f"{self.write(node.comparators[0])} else 0.0)"
        self.bad(node)


def parse_expression(text: str) -> tuple[str, int]:
    """Check ``text`` and write it as the kernel's expression of ``u0`` (the scalar input) or ``U`` (the input's
    elements); returns (that expression, the highest element index used: 0 for only ``u``)."""
    if not isinstance(text, str) or not text.strip():
        raise ParameterError("parameter 'expression': expected an expression of u, e.g. 'sin(u(1)) * 2'")
    src = _to_python(text.strip())
    try:
        tree = ast.parse(src, mode="eval")
    except SyntaxError as exc:
        token = src[exc.offset - 1:].split()[0] if exc.offset and exc.offset <= len(src) and src[exc.offset - 1:]\
            .split() else src
        raise _error(text, token, _EXPECTED) from None
    w = _Writer(text)
    w.src = src
    return w.write(tree.body), w.max_index


_KERNELS: dict[str, object] = {}


def fcn_kernel(body: str, vector: bool):
    """The output kernel for a written expression: a function of the source ``body`` only, made once per
    process and given a source file of its own (so that the C translator reads it as it reads any kernel)."""
    lines = ["@kernel", "def fcn_output(u):"]
    if "U[" in body:
        lines.append("    U = u" if vector else "    U = (u,)")
    if "u0" in body:
        lines.append("    u0 = u[0]" if vector else "    u0 = u")
    lines.append(f"    return float({body})")
    source = "\n".join(lines) + "\n"
    key = source
    if key not in _KERNELS:
        name = f"<quadflow fcn {hashlib.sha256(source.encode()).hexdigest()[:16]}>"
        linecache.cache[name] = (len(source), None, source.splitlines(True), name)
        namespace = {"__name__": "quadflow.blocks.general.fcn_generated", "math": math, "kernel": kernel}
        exec(compile(source, name, "exec"), namespace)  # noqa: S102 - text written from a checked tree only
        _KERNELS[key] = namespace["fcn_output"]
    return _KERNELS[key]


@register(category="math")
class Fcn(KernelBlock):
    """y = f(u): one expression of the input (Simulink's Fcn): ``u``, ``u(1)``/``u[1]`` (1-based elements; ``u`` of a
    vector is its first),
    numbers, pi, e, + - * / ^, comparisons, && || !, and sin cos tan asin acos atan atan2 sinh cosh tanh exp
    log (natural) ln log10 sqrt abs fabs floor ceil hypot pow power rem min max sgn. Never evaluated as code:
    parsed and checked node by node (blocks/general/fcn.py)."""

    params = (Param("expression", "str", default="u", doc="the expression of u, in Simulink's syntax"),)
    inputs = (Port("in", shape="any"),)
    outputs = (Port("out"),)

    def configure(self):
        self._body, self._max_index = parse_expression(self.expression)

    def output_shapes(self, input_shapes):
        shape = input_shapes[0]
        if shape == "any":
            shape = ()
        width = 1
        for k in shape:
            width *= k
        if len(shape) > 1:
            raise ParameterError(f"Fcn takes a scalar or a vector input, got shape {tuple(shape)}")
        if self._max_index > width:
            raise ParameterError(f"parameter 'expression': u({self._max_index}) in {self.expression!r} is past the "
                                 f"input's {width} element{'s' if width > 1 else ''}")
        self.kernels = Kernels(output=fcn_kernel(self._body, shape != ()))
        return [()]

    def kernel_state(self) -> KernelState:
        return KernelState(())
