"""MATLAB expressions, as Simulink's block dialogs hold them, turned into quadflow's safe expressions
(runner/model/expr.py): ``[1 2; 3 4]`` -> ``[[1, 2], [3, 4]]``, ``a^2`` -> ``a**2``, ``.*`` ``./`` ``.^``
element-wise, ``~=`` -> ``!=``, ``&&`` ``||`` ``~`` -> ``and or not``, ``'text'`` -> a string, ``x(2)`` (a
workspace variable) -> ``x[1]``, ``a:b`` and ``a:s:b`` ranges of numbers, ``deg2rad`` -> ``rad``, ``Inf`` ->
``inf``, ``eps``. Nothing is evaluated here; what has no quadflow form (a struct field, a complex number, an
unknown function, a cell array) is refused with the reason, and the block keeps it as the reason it was not
translated."""
from __future__ import annotations

import re
from fractions import Fraction

from quadflow.runner.model.expr import FUNCTIONS


class MatlabExprError(ValueError):
    """A MATLAB expression with no quadflow form."""


_TOK = re.compile(r"""
    (?P<ws>[ \t]+|\.\.\.[^\n]*\n)
  | (?P<num>(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?(?P<imag>[ij](?![A-Za-z0-9_]))?)
  | (?P<name>[A-Za-z_][A-Za-z0-9_]*)
  | (?P<str>'(?:[^']|'')*'|"(?:[^"]|"")*")
  | (?P<op>\.\*|\./|\.\^|\.'|==|~=|!=|<=|>=|&&|\|\||[-+*/^<>~&|()\[\],;:'\n=.{}@])
""", re.X)

#: MATLAB functions with a quadflow function of the same meaning
_FUNCS = {name: name for name in ("sin", "cos", "tan", "asin", "acos", "atan", "atan2", "sinh", "cosh", "tanh",
                                  "sqrt", "exp", "log", "log10", "abs", "floor", "ceil", "round", "min", "max",
                                  "hypot", "sign", "diag", "eye", "linspace", "sum", "transpose")}
_FUNCS.update({"deg2rad": "rad", "rad2deg": "deg", "double": "float", "single": "float", "zeros": "zeros",
               "ones": "ones"})
_CONSTS = {"pi": "pi", "Inf": "inf", "inf": "inf", "true": "true", "false": "false",
           "eps": "2.220446049250313e-16"}


def _tokens(text: str) -> list[tuple[str, str, bool]]:
    """(kind, text, space_before) tokens."""
    out, pos, space = [], 0, False
    text = text.strip()
    while pos < len(text):
        m = _TOK.match(text, pos)
        if m is None:
            raise MatlabExprError(f"cannot read {text[pos:pos + 12]!r}")
        pos = m.end()
        kind = m.lastgroup if m.lastgroup != "imag" else "num"
        if kind == "ws":
            space = True
            continue
        if kind == "num" and m.group("imag"):
            raise MatlabExprError(f"a complex number {m.group(0)!r}")
        out.append((kind, m.group(0), space))
        space = False
    return out


class _Conv:
    def __init__(self, text: str, variables: set):
        self.toks = _tokens(text)
        self.i = 0
        self.variables = variables
        self.names: set = set()

    def peek(self, k: int = 0):
        j = self.i + k
        return self.toks[j] if j < len(self.toks) else ("end", "", False)

    def take(self):
        t = self.peek()
        self.i += 1
        return t

    def expect(self, text: str):
        t = self.take()
        if t[1] != text:
            raise MatlabExprError(f"expected {text!r}, found {t[1] or 'the end'!r}")

    # expression grammar, lowest precedence first
    def expr(self, in_bracket=False) -> str:
        return self.oror(in_bracket)

    def _binary(self, sub, ops: dict, in_bracket):
        left = sub(in_bracket)
        while self.peek()[1] in ops and not self._element_break(in_bracket):
            op = self.take()[1]
            right = sub(in_bracket)
            left = f"{left} {ops[op]} {right}"
        return left

    def _element_break(self, in_bracket) -> bool:
        """Inside [ ], ``a -b`` is two elements: a +/- with space before and none after starts a new one."""
        if not in_bracket:
            return False
        kind, text, space = self.peek()
        nxt = self.peek(1)
        return text in ("+", "-") and space and not nxt[2]

    def oror(self, b):
        return self._binary(self.andand, {"||": "or", "|": "or"}, b)

    def andand(self, b):
        return self._binary(self.compare, {"&&": "and", "&": "and"}, b)

    def compare(self, b):
        return self._binary(self.range_, {"==": "==", "~=": "!=", "!=": "!=", "<": "<", "<=": "<=", ">": ">",
                                          ">=": ">="}, b)

    def range_(self, b):
        start = self.additive(b)
        if self.peek()[1] != ":":
            return start
        self.take()
        second = self.additive(b)
        if self.peek()[1] == ":":
            self.take()
            step, stop = second, self.additive(b)
        else:
            step, stop = "1", second
        try:
            a, s, z = Fraction(start), Fraction(step), Fraction(stop)
        except ValueError:
            raise MatlabExprError(f"a range {start}:{step}:{stop} over names (only numbers)") from None
        if s == 0:
            raise MatlabExprError("a range with step 0")
        vals, v = [], a
        while (v <= z) if s > 0 else (v >= z):
            vals.append(v)
            v += s
            if len(vals) > 100000:
                raise MatlabExprError("a range of over 100000 elements")
        return "[" + ", ".join(_num(x) for x in vals) + "]"

    def additive(self, b):
        return self._binary(self.multiplicative, {"+": "+", "-": "-"}, b)

    def multiplicative(self, b):
        return self._binary(self.unary, {"*": "*", "/": "/", ".*": "*", "./": "/"}, b)

    def unary(self, b):
        t = self.peek()[1]
        if t in ("-", "+"):
            self.take()
            return f"{t}{self.unary(b)}"
        if t in ("~", "!"):
            self.take()
            return f"not {self.unary(b)}"
        return self.power(b)

    def power(self, b):
        base = self.postfix(b)
        if self.peek()[1] in ("^", ".^"):
            self.take()
            t = self.peek()[1]
            if t in ("-", "+"):
                self.take()
                return f"{base} ** ({t}{self.postfix(b)})"
            return f"{base} ** {self.postfix(b)}"
        return base

    def postfix(self, b):
        kind, text, space = self.peek()
        vector_literal = text == "["
        value = self.primary(b)
        while self.peek()[1] in ("'", ".'") and not self.peek()[2]:
            self.take()
            if not (vector_literal and not value.startswith("[[")):
                raise MatlabExprError("a transpose (') of anything but a row of numbers")
        return value

    def primary(self, b) -> str:
        kind, text, _ = self.take()
        if kind == "num":
            return text
        if kind == "str":
            body = text[1:-1].replace("''", "'") if text[0] == "'" else text[1:-1].replace('""', '"')
            return repr(body)
        if text == "(":
            inner = self.expr()
            self.expect(")")
            return f"({inner})"
        if text == "[":
            return self.matrix()
        if kind == "name":
            if self.peek()[1] == "." and self.peek(1)[0] == "name":
                raise MatlabExprError(f"a struct field ({text}.{self.peek(1)[1]})")
            if self.peek()[1] == "(" and not self.peek()[2] or self.peek()[1] == "(" and text in _FUNCS:
                return self.call(text)
            if text in self.variables:
                self.names.add(text)
                return text
            if text in _CONSTS:
                return _CONSTS[text]
            if text in _FUNCS:
                raise MatlabExprError(f"the function {text} without arguments")
            self.names.add(text)             # a name the workspace does not define (yet): kept, reported
            return text
        raise MatlabExprError(f"unexpected {text or 'end'!r}")

    def args(self) -> list[str]:
        self.expect("(")
        out = []
        if self.peek()[1] == ")":
            self.take()
            return out
        while True:
            if self.peek()[1] == ":":
                raise MatlabExprError("a ':' index (all elements)")
            out.append(self.expr())
            t = self.take()[1]
            if t == ")":
                return out
            if t != ",":
                raise MatlabExprError(f"expected ',' or ')' in the arguments, found {t or 'the end'!r}")

    def call(self, name: str) -> str:
        args = self.args()
        if name in self.variables or (name not in _FUNCS and name not in FUNCTIONS):
            if name not in self.variables:
                raise MatlabExprError(f"an unknown function or variable {name}(...)")
            self.names.add(name)             # indexing a workspace variable, 1-based
            return name + "".join(f"[{_minus_one(a)}]" for a in args)
        fn = _FUNCS.get(name, name)
        if fn in ("zeros", "ones"):
            if len(args) == 2 and "1" in (args[0].strip(), args[1].strip()):
                args = [args[1] if args[0].strip() == "1" else args[0]]
            elif len(args) == 1:
                args = [args[0], args[0]]
        if fn == "eye" and len(args) != 1:
            raise MatlabExprError("eye(m, n) of two sizes")
        return f"{fn}({', '.join(args)})"

    def matrix(self) -> str:
        rows, row = [], []
        while True:
            t = self.peek()
            if t[1] == "]":
                self.take()
                break
            if t[0] == "end":
                raise MatlabExprError("an unclosed '['")
            if t[1] in (";", "\n"):
                self.take()
                rows.append(row)
                row = []
                continue
            if t[1] == ",":
                self.take()
                continue
            row.append(self.expr(in_bracket=True))
            nxt = self.peek()
            if nxt[1] not in (",", ";", "\n", "]") and not nxt[2] and not self._element_break(True):
                raise MatlabExprError(f"unexpected {nxt[1]!r} in a matrix")
        if row or not rows:
            rows.append(row)
        rows = [r for r in rows if r]
        flat = []
        for r in rows:                        # an element that is itself a list (a range) is spliced in a row
            items = []
            for e in r:
                if e.startswith("[") and e.endswith("]") and not e.startswith("[[") and _balanced(e):
                    items.extend(x for x in split_top(e[1:-1]) if x)
                else:
                    items.append(e)
            flat.append(items)
        if not flat:
            return "[]"
        if len(flat) == 1:
            return "[" + ", ".join(flat[0]) + "]"
        return "[" + ", ".join("[" + ", ".join(r) + "]" for r in flat) + "]"


def _balanced(e: str) -> bool:
    depth = 0
    for i, ch in enumerate(e):
        depth += ch == "["
        depth -= ch == "]"
        if depth == 0 and i != len(e) - 1:
            return False
    return True


def split_top(s: str, opening: str = "([", closing: str = ")]") -> list[str]:
    """``s`` split at the commas outside brackets, each item stripped (empty items kept)."""
    out, depth, cur = [], 0, ""
    for ch in s:
        if ch in opening:
            depth += 1
        elif ch in closing:
            depth -= 1
        if ch == "," and depth == 0:
            out.append(cur.strip())
            cur = ""
        else:
            cur += ch
    out.append(cur.strip())
    return out


def _num(x: Fraction) -> str:
    if x.denominator == 1:
        return str(x.numerator)
    return repr(float(x))


def _minus_one(a: str) -> str:
    try:
        return str(int(a) - 1)
    except ValueError:
        return f"({a}) - 1"


def translate(text: str, variables: set | frozenset = frozenset()) -> tuple[str, set]:
    """The quadflow expression for a MATLAB expression, and the names it uses that are not constants or functions
    (the workspace variables it needs). Raises MatlabExprError with the reason when there is no quadflow form."""
    text = (text or "").strip()
    if not text:
        raise MatlabExprError("an empty value")
    c = _Conv(text, set(variables))
    out = c.expr()
    while c.peek()[1] in (";", "\n"):      # a trailing ';'
        c.take()
    if c.peek()[0] != "end":
        raise MatlabExprError(f"unexpected {c.peek()[1]!r} after {out!r}")
    return out, c.names


_NUMBER = re.compile(r"^[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?$")


def literal(expr: str):
    """The YAML literal for a translated expression made of numbers only (a number, or nested lists of numbers),
    else None (it stays an expression)."""
    expr = expr.strip()
    if _NUMBER.match(expr):
        v = float(expr)
        return int(v) if v.is_integer() and "e" not in expr.lower() and "." not in expr and abs(v) < 2**53 else v
    if expr in ("inf", "-inf"):
        return float(expr)
    if expr.startswith("[") and expr.endswith("]") and _balanced(expr):
        inner = expr[1:-1].strip()
        if not inner:
            return []
        items = [literal(x) for x in split_top(inner)]
        if any(i is None for i in items):
            return None
        return items
    return None
