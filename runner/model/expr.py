"""A small, safe evaluator for parameter expressions.

Python's ``ast`` module parses the text; this module walks the tree and allows only numbers, names of the
workspace, arithmetic, comparison, boolean logic, conditional expressions, lists, indexing and calls of the
whitelisted functions below. No attribute access, no lambdas, no comprehensions, no ``eval``.

Integer and decimal literals are exact rationals (``1/350`` is exactly one three-hundred-and-fiftieth), so that
sample times stay exact; any function call or float operand turns the result into a float.

Limits (quadflow.limits), checked on every intermediate value, before it is computed where computing it would
already be the harm: the text's length and the syntax tree's depth; the digits of every exact number (the
result of every operator, not only ``**``); the total element count of every array (zeros, ones, eye, diag,
linspace, array, broadcasting, ``@``); the exponent of ``**``. A float result that overflows from finite
operands, and any NaN, is refused rather than passed on.
"""
from __future__ import annotations

import ast
import math
from fractions import Fraction
from functools import lru_cache
from typing import Any, Mapping

import numpy as np

from quadflow.blocks.core import limits
from quadflow.blocks.core.errors import ExpressionError

_BITS_PER_DIGIT = math.log2(10)


def _deg(x):
    return np.degrees(x) if isinstance(x, np.ndarray) else math.degrees(float(x))


def _rad(x):
    return np.radians(x) if isinstance(x, np.ndarray) else math.radians(float(x))


def _elements(n: int, what: str = "array") -> int:
    """``n`` if an array of n elements may be built; else the limit's error."""
    if n > limits.get("max_array_elements"):
        raise ExpressionError(limits.exceeded("max_array_elements", f"{what} size {n:,} elements is too large"))
    return n


def _sized(n) -> int:
    n = int(n)
    if n < 0:
        raise ExpressionError(f"array size must not be negative, got {n}")
    return _elements(n)


def _shape(*dims):
    shape = tuple(int(d) for d in dims)
    if any(d < 0 for d in shape):
        raise ExpressionError(f"array size must not be negative, got {shape}")
    _elements(math.prod(shape))
    return shape


def _count(v: Any) -> int:
    """Elements of a (nested) list of numbers and arrays, counted without building it."""
    if isinstance(v, list):
        n = 0
        for x in v:
            n += _count(x)
            _elements(n)
        return n
    return int(np.size(v)) if isinstance(v, np.ndarray) else 1


def _array(v: Any) -> np.ndarray:
    _elements(_count(v))
    return np.array(exact_to_float(v), dtype=float)


def _diag(v) -> np.ndarray:
    a = np.asarray(v, dtype=float)
    if a.ndim == 1:
        _elements(a.size * a.size, "diag")
    return np.diag(a)


def _matmul_shape(sa: tuple, sb: tuple) -> tuple | None:
    """The shape of a @ b (None when numpy will refuse it at once, for a wrong inner dimension)."""
    if not sa or not sb:
        return None
    a2 = sa if len(sa) > 1 else (1,) + sa
    b2 = sb if len(sb) > 1 else sb + (1,)
    out = tuple(np.broadcast_shapes(a2[:-2], b2[:-2])) + (a2[-2], b2[-1])
    if len(sa) == 1:
        out = out[:-2] + out[-1:]
    if len(sb) == 1:
        out = out[:-1]
    return out


def _dot(a, b) -> Any:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    shape = _matmul_shape(a.shape, b.shape) if a.ndim <= 2 and b.ndim <= 2 else None
    if shape is not None:
        _elements(math.prod(shape), "dot")
    return np.dot(a, b)


def _elementwise(fn):
    def wrapped(*args):
        if any(isinstance(a, (np.ndarray, list)) for a in args):
            return getattr(np, fn.__name__)(*[np.asarray(a, dtype=float) for a in args])
        return fn(*[float(a) for a in args])
    return wrapped


FUNCTIONS: dict[str, Any] = {
    **{name: _elementwise(getattr(math, name)) for name in
       ("sin", "cos", "tan", "sqrt", "exp", "log10", "floor", "ceil")},
    "asin": _elementwise(math.asin), "acos": _elementwise(math.acos), "atan": _elementwise(math.atan),
    "atan2": lambda y, x: math.atan2(float(y), float(x)),
    "sinh": math.sinh, "cosh": math.cosh, "tanh": math.tanh,
    "log": lambda x, base=None: math.log(float(x)) if base is None else math.log(float(x), float(base)),
    "hypot": lambda *a: math.hypot(*map(float, a)),
    "abs": lambda x: np.abs(x) if isinstance(x, np.ndarray) else abs(x),
    "min": lambda *a: min(a[0]) if len(a) == 1 else min(a),
    "max": lambda *a: max(a[0]) if len(a) == 1 else max(a),
    "round": lambda x, n=0: round(float(x), int(n)),
    "sign": lambda x: float(np.sign(float(x))),
    "deg": _deg, "rad": _rad,
    "float": float, "int": lambda x: int(x),
    "array": _array,
    "zeros": lambda *d: np.zeros(_shape(*d)), "ones": lambda *d: np.ones(_shape(*d)),
    "eye": lambda n: np.eye(_shape(n, n)[0]), "diag": _diag,
    "linspace": lambda a, b, n: np.linspace(float(a), float(b), _sized(n)),
    "len": len, "sum": lambda v: float(np.sum(np.asarray(v, dtype=float))),
    "transpose": lambda m: np.asarray(m, dtype=float).T,
    "dot": _dot,
    "fraction": lambda a, b=1: Fraction(a) / Fraction(b),
}

CONSTANTS: dict[str, Any] = {"pi": math.pi, "e": math.e, "inf": math.inf, "true": True, "false": False,
                             "True": True, "False": False}

_BINOPS = {ast.Add: lambda a, b: a + b, ast.Sub: lambda a, b: a - b, ast.Mult: lambda a, b: a * b,
           ast.Div: lambda a, b: a / b, ast.FloorDiv: lambda a, b: a // b, ast.Mod: lambda a, b: a % b,
           ast.Pow: None, ast.MatMult: lambda a, b: np.asarray(a, dtype=float) @ np.asarray(b, dtype=float)}
_CMPOPS = {ast.Eq: lambda a, b: a == b, ast.NotEq: lambda a, b: a != b, ast.Lt: lambda a, b: a < b,
           ast.LtE: lambda a, b: a <= b, ast.Gt: lambda a, b: a > b, ast.GtE: lambda a, b: a >= b}

_FORBIDDEN_HINT = {
    ast.Attribute: "attribute access is not allowed",
    ast.Lambda: "lambda is not allowed",
    ast.ListComp: "comprehensions are not allowed", ast.GeneratorExp: "comprehensions are not allowed",
    ast.DictComp: "comprehensions are not allowed", ast.SetComp: "comprehensions are not allowed",
    ast.NamedExpr: "assignment is not allowed", ast.Starred: "star expressions are not allowed",
    ast.Await: "await is not allowed", ast.Yield: "yield is not allowed",
    ast.JoinedStr: "f-strings are not allowed",
}


@lru_cache(maxsize=4096)
def _exact_float(value: float) -> Fraction:
    """The rational a float literal was written as (0.1 is 1/10, not the double nearest it); diagrams repeat
    their literals, and parsing repr() is the slow part."""
    return Fraction(repr(value))


@lru_cache(maxsize=4096)
def _exact_int(value: int) -> Fraction:
    return Fraction(value)


def _literal(text_value: Any) -> Any:
    if isinstance(text_value, bool):
        return text_value
    if isinstance(text_value, int):
        return _exact_int(text_value)
    if isinstance(text_value, float):
        return _exact_float(text_value) if math.isfinite(text_value) else text_value
    if isinstance(text_value, complex):
        raise ExpressionError("complex numbers are not allowed")
    return text_value  # strings


def exact_to_float(value: Any) -> Any:
    """Turn exact rationals into floats (recursively in lists), for handing values to blocks; an exact number
    beyond the range of a float is refused (a block would otherwise overflow on it)."""
    if isinstance(value, Fraction):
        n, d = value.numerator, value.denominator
        if abs(n) >= d << 1024:            # |n / d| >= 2**1024, exactly, without building another Fraction
            raise ExpressionError("the value is too large for a float")
        return n if d == 1 else float(value)
    if isinstance(value, list):
        return [exact_to_float(v) for v in value]
    if isinstance(value, tuple):
        return tuple(exact_to_float(v) for v in value)
    return value


class Evaluator:
    """Evaluates expression strings against a workspace of names (read-only during evaluation)."""

    def __init__(self, names: Mapping[str, Any] | None = None):
        self.names = dict(names or {})

    def evaluate(self, text: str) -> Any:
        """The value of ``text``; raises ExpressionError naming what is wrong."""
        if not isinstance(text, str):
            raise ExpressionError(f"expected an expression string, got {text!r}")
        if len(text) > limits.get("max_expression_chars"):
            raise ExpressionError(limits.exceeded("max_expression_chars",
                                                  f"an expression of {len(text):,} characters is too long"))
        try:
            tree = _parse(text.strip())
        except SyntaxError as exc:
            raise ExpressionError(f"invalid expression {text!r}: {exc.msg}") from None
        except (ValueError, RecursionError, MemoryError):     # a NUL byte; nesting too deep for the parser
            raise ExpressionError(f"invalid expression {text[:60]!r}...: it cannot be parsed "
                                  f"({limits.exceeded('max_expression_depth', 'nested too deeply or not text')})"
                                  ) from None
        _check_depth(tree.body, text)
        try:
            with np.errstate(all="ignore"):       # non-finite results are refused by _checked, not warned about
                return self._eval(tree.body)
        except ExpressionError as exc:
            if text not in exc.message:
                exc.message = f"in {text!r}: {exc.message}"
                exc.args = (exc.message,)
            raise
        except ZeroDivisionError:
            raise ExpressionError(f"in {text!r}: division by zero") from None
        except (TypeError, ValueError, OverflowError, IndexError, KeyError) as exc:
            raise ExpressionError(f"in {text!r}: {exc}") from None

    def _eval(self, node: ast.AST) -> Any:
        if isinstance(node, ast.Constant):
            if isinstance(node.value, float) and not math.isfinite(node.value):   # 1e999: Python reads inf
                raise ExpressionError("a number overflows the range of a float (write inf for infinity)")
            if isinstance(node.value, (bool, int, float, str)):
                return _literal(node.value)
            raise ExpressionError(f"constant {node.value!r} is not allowed")
        if isinstance(node, ast.Name):
            if node.id.startswith("__"):
                raise ExpressionError(f"name {node.id!r} is not allowed")
            if node.id in self.names:
                return self.names[node.id]
            if node.id in CONSTANTS:
                return CONSTANTS[node.id]
            if node.id in FUNCTIONS:
                raise ExpressionError(f"'{node.id}' is a function: call it as {node.id}(...)")
            known = sorted(self.names)
            hint = f" (defined so far: {', '.join(known)})" if known else ""
            raise ExpressionError(f"unknown name '{node.id}'{hint}")
        if isinstance(node, ast.BinOp):
            op = type(node.op)
            if op not in _BINOPS:
                raise ExpressionError(f"operator {op.__name__} is not allowed")
            a, b = self._eval(node.left), self._eval(node.right)
            a, b = _arith(a), _arith(b)
            _check_result_size(op, a, b)
            if op is ast.Pow:
                return _checked(_power(a, b), a, b)
            if op is ast.Div and isinstance(a, Fraction) and isinstance(b, Fraction) and b == 0:
                raise ExpressionError("division by zero")
            return _checked(_BINOPS[op](a, b), a, b)
        if isinstance(node, ast.UnaryOp):
            v = self._eval(node.operand)
            if isinstance(node.op, ast.USub):
                return _checked(-_arith(v))
            if isinstance(node.op, ast.UAdd):
                return _checked(+_arith(v))
            if isinstance(node.op, ast.Not):
                return not v
            raise ExpressionError("bitwise operators are not allowed")
        if isinstance(node, ast.Compare):
            left = self._eval(node.left)
            for op, comp in zip(node.ops, node.comparators):
                if type(op) not in _CMPOPS:
                    raise ExpressionError(f"comparison {type(op).__name__} is not allowed")
                right = self._eval(comp)
                if isinstance(left, (list, np.ndarray)) or isinstance(right, (list, np.ndarray)):
                    raise ExpressionError("arrays cannot be compared (a comparison gives one truth value)")
                if not _CMPOPS[type(op)](left, right):
                    return False
                left = right
            return True
        if isinstance(node, ast.BoolOp):
            values = [self._eval(v) for v in node.values]
            return all(values) if isinstance(node.op, ast.And) else any(values)
        if isinstance(node, ast.IfExp):
            return self._eval(node.body) if self._eval(node.test) else self._eval(node.orelse)
        if isinstance(node, (ast.List, ast.Tuple)):
            return [self._eval(e) for e in node.elts]
        if isinstance(node, ast.Subscript):
            seq = self._eval(node.value)
            index = self._eval(node.slice)
            if isinstance(index, Fraction) and index.denominator == 1:
                index = int(index)
            if not isinstance(index, int) or isinstance(index, bool):
                raise ExpressionError("an index must be an integer")
            if not isinstance(seq, (list, np.ndarray)):
                raise ExpressionError(f"cannot index {type(seq).__name__}")
            return seq[index]
        if isinstance(node, ast.Call):
            if not isinstance(node.func, ast.Name):
                raise ExpressionError("only calls of whitelisted functions by name are allowed "
                                      f"({', '.join(sorted(FUNCTIONS))})")
            name = node.func.id
            if name not in FUNCTIONS:
                raise ExpressionError(f"function '{name}' is not allowed (allowed: {', '.join(sorted(FUNCTIONS))})")
            if node.keywords:
                raise ExpressionError(f"keyword arguments are not allowed in a call of '{name}'")
            args = [_arith(self._eval(a)) for a in node.args]
            args = [float(a) if isinstance(a, Fraction) and name not in ("fraction", "int", "len") else a
                    for a in args]
            if name == "fraction":
                return _checked(FUNCTIONS[name](*[Fraction(a) for a in args]), *args)
            return _checked(FUNCTIONS[name](*args), *args)
        for kind, why in _FORBIDDEN_HINT.items():
            if isinstance(node, kind):
                raise ExpressionError(why)
        raise ExpressionError(f"{type(node).__name__} is not allowed in an expression")


def _arith(v: Any) -> Any:
    """Lists take part in arithmetic as float arrays; strings never do."""
    if isinstance(v, str):
        raise ExpressionError(f"the string {v!r} cannot be used in arithmetic")
    if isinstance(v, list):
        return _array(v)
    return v


@lru_cache(maxsize=4096)
def _parse(text: str) -> ast.Expression:
    """The parsed expression, kept: a study's or an ensemble's every run evaluates the same texts again (the
    evaluator only reads the tree; the limits are checked on each evaluation, they may change)."""
    return ast.parse(text, mode="eval")


def _check_depth(tree: ast.AST, text: str) -> None:
    """Refuse an expression nested deeper than max_expression_depth (walked without recursion)."""
    limit = limits.get("max_expression_depth")
    stack = [(tree, 1)]
    while stack:
        node, depth = stack.pop()
        if depth > limit:
            raise ExpressionError(limits.exceeded("max_expression_depth",
                                                  f"the expression {text[:40]!r}... is nested too deeply"))
        stack.extend((child, depth + 1) for child in ast.iter_child_nodes(node))


def _check_digits(v: Fraction | int) -> None:
    bits = max(abs(v.numerator).bit_length(), v.denominator.bit_length()) if isinstance(v, Fraction) else \
        abs(v).bit_length()
    if bits > limits.get("max_rational_digits") * _BITS_PER_DIGIT:
        raise ExpressionError(limits.exceeded("max_rational_digits",
                                              f"an exact number grew to about {int(bits / _BITS_PER_DIGIT):,} "
                                              f"digits"))


def _finite(v: Any) -> bool:
    if isinstance(v, np.ndarray):
        return v.dtype.kind not in "fc" or bool(np.isfinite(v).all())
    return not isinstance(v, float) or math.isfinite(v)


def _checked(r: Any, *operands: Any) -> Any:
    """An intermediate result, refused if it is too big an exact number, a NaN, or an overflow."""
    if isinstance(r, bool):
        return r
    if isinstance(r, (Fraction, int)):
        _check_digits(r)
    elif isinstance(r, (float, np.ndarray)):
        if isinstance(r, np.ndarray):
            _elements(r.size)
        if not _finite(r):
            if np.isnan(r).any():
                raise ExpressionError("the result is not a number (NaN)")
            if all(_finite(o) for o in operands):
                raise ExpressionError("the result overflows the range of a float")
    return r


def _check_result_size(op: type, a: Any, b: Any) -> None:
    """Refuse an operation whose array result would exceed max_array_elements, before computing it."""
    if not (isinstance(a, np.ndarray) or isinstance(b, np.ndarray)):
        return
    sa, sb = np.shape(a), np.shape(b)
    shape = _matmul_shape(sa, sb) if op is ast.MatMult else np.broadcast_shapes(sa, sb)
    if shape is not None:
        _elements(math.prod(shape), "the result's")


def _power(a: Any, b: Any) -> Any:
    if isinstance(b, (Fraction, int, float)) and abs(float(b)) > limits.get("max_power_exponent"):
        raise ExpressionError(limits.exceeded("max_power_exponent",
                                              f"exponent {float(b):g} is larger than {limits.get('max_power_exponent')}"))
    if isinstance(a, Fraction) and isinstance(b, Fraction):
        if b.denominator == 1:
            if a == 0 and b < 0:
                raise ExpressionError("division by zero")
            bits = max(abs(a.numerator).bit_length(), a.denominator.bit_length()) * abs(int(b))
            if bits > limits.get("max_rational_digits") * _BITS_PER_DIGIT:
                raise ExpressionError(limits.exceeded("max_rational_digits",
                                                      f"the power would have about {int(bits / _BITS_PER_DIGIT):,} "
                                                      f"digits"))
            return a ** int(b)
        return float(a) ** float(b)
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.power(np.asarray(a, dtype=float), np.asarray(b, dtype=float))
    return float(a) ** float(b)


def evaluate_value(value: Any, evaluator: Evaluator) -> Any:
    """Evaluate a YAML value: strings are expressions, lists are evaluated element-wise, numbers are exact."""
    if isinstance(value, str):
        return evaluator.evaluate(value)
    if isinstance(value, bool):
        return value
    if isinstance(value, float) and value != value:
        raise ExpressionError("NaN is not a value (write a number)")
    if isinstance(value, (int, float)):
        return _literal(value)
    if isinstance(value, list):
        return [evaluate_value(v, evaluator) for v in value]
    if isinstance(value, dict):
        return {k: evaluate_value(v, evaluator) for k, v in value.items()}
    if value is None:
        return None
    raise ExpressionError(f"cannot evaluate {value!r}")


def expression_text(value: Any, strings: str = "literal") -> str:
    """A value as an expression that evaluates back to exactly it (as a study or an ensemble hands a run's
    values to the diagram, like --set): numbers exactly (floats by repr, Fractions as p/q), lists element by
    element; a string as a string literal (``strings="literal"``) or as expression text already
    (``strings="expression"``). NaN and other objects are refused."""
    if isinstance(value, (bool, np.bool_)):
        return "True" if value else "False"
    if isinstance(value, Fraction):
        return str(value.numerator) if value.denominator == 1 else f"{value.numerator}/{value.denominator}"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        v = float(value)
        if math.isnan(v):
            raise ExpressionError("NaN cannot be a parameter value")
        return repr(v) if math.isfinite(v) else ("inf" if v > 0 else "-inf")
    if isinstance(value, str):
        return value if strings == "expression" else repr(value)
    if isinstance(value, (list, tuple, np.ndarray)):
        return "[" + ", ".join(expression_text(v, strings) for v in list(value)) + "]"
    raise ExpressionError(f"cannot pass {value!r} to a diagram")
