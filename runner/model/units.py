"""Units: the declared unit of each port, compared across every wire, and the hint for a unit written into an
expression.

A unit is text such as ``m/s^2``, ``N m``, ``rad/s``, ``kg m^2``, ``N/(rad/s)^2`` or ``rad/s/sqrt(Hz)``: names
multiplied by a space or ``*``, divided by ``/``, raised by ``^`` (or ``**``), grouped by parentheses, and
``sqrt(...)``. Each known name has a dimension (powers of m, kg, s, A, K, rad) and a scale to SI, so that ``m/s``
and ``m s^-1`` are the same unit, while ``deg`` and ``rad`` (same dimension, another scale) or ``m/s`` and ``N``
(another dimension) are not. A port without a unit (``""``) is not checked: generic blocks (Gain, Sum, Mux)
carry whatever they are fed.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from fractions import Fraction

BASES = ("m", "kg", "s", "A", "K", "rad")


def _dim(**powers) -> tuple:
    return tuple(Fraction(powers.get(b, 0)) for b in BASES)


#: name -> (dimension, scale to SI)
UNITS: dict[str, tuple[tuple, float]] = {
    "m": (_dim(m=1), 1.0), "mm": (_dim(m=1), 1e-3), "cm": (_dim(m=1), 1e-2), "km": (_dim(m=1), 1e3),
    "s": (_dim(s=1), 1.0), "ms": (_dim(s=1), 1e-3), "us": (_dim(s=1), 1e-6), "min": (_dim(s=1), 60.0),
    "h": (_dim(s=1), 3600.0),
    "kg": (_dim(kg=1), 1.0), "g": (_dim(kg=1), 1e-3),
    "N": (_dim(kg=1, m=1, s=-2), 1.0), "J": (_dim(kg=1, m=2, s=-2), 1.0), "W": (_dim(kg=1, m=2, s=-3), 1.0),
    "Pa": (_dim(kg=1, m=-1, s=-2), 1.0), "Hz": (_dim(s=-1), 1.0), "kHz": (_dim(s=-1), 1e3),
    "A": (_dim(A=1), 1.0), "V": (_dim(kg=1, m=2, s=-3, A=-1), 1.0), "K": (_dim(K=1), 1.0),
    "rad": (_dim(rad=1), 1.0), "deg": (_dim(rad=1), math.pi / 180), "rev": (_dim(rad=1), 2 * math.pi),
    "RPM": (_dim(rad=1, s=-1), 2 * math.pi / 60), "rpm": (_dim(rad=1, s=-1), 2 * math.pi / 60),
    "%": (_dim(), 0.01), "1": (_dim(), 1.0),
}
_TOKEN = re.compile(r"\s*(sqrt\(|\*\*|[A-Za-z%]+|\d+(?:\.\d*)?|[-+]?\d+|[()*/^])")


@dataclass(frozen=True)
class Unit:
    dim: tuple
    scale: float

    def __mul__(self, o: "Unit") -> "Unit":
        return Unit(tuple(a + b for a, b in zip(self.dim, o.dim)), self.scale * o.scale)

    def __truediv__(self, o: "Unit") -> "Unit":
        return Unit(tuple(a - b for a, b in zip(self.dim, o.dim)), self.scale / o.scale)

    def __pow__(self, k: Fraction) -> "Unit":
        return Unit(tuple(a * k for a in self.dim), self.scale ** float(k))

    def same_as(self, o: "Unit") -> bool:
        return self.dim == o.dim and math.isclose(self.scale, o.scale, rel_tol=1e-12)


class UnitSyntaxError(ValueError):
    pass


def parse_unit(text: str) -> Unit:
    """The dimension and SI scale of a unit text; raises UnitSyntaxError for an unknown name or bad syntax."""
    tokens = _TOKEN.findall(text.replace("·", " "))
    if "".join(tokens).replace(" ", "") != re.sub(r"\s+", "", text.replace("·", "")):
        raise UnitSyntaxError(f"cannot read unit {text!r}")
    pos = 0

    def peek():
        return tokens[pos] if pos < len(tokens) else None

    def take():
        nonlocal pos
        pos += 1
        return tokens[pos - 1]

    def atom() -> Unit:
        t = take() if peek() is not None else None
        if t is None:
            raise UnitSyntaxError(f"cannot read unit {text!r}")
        if t == "(":
            u = product()
            if take() != ")":
                raise UnitSyntaxError(f"unbalanced parentheses in unit {text!r}")
        elif t == "sqrt(":
            u = product() ** Fraction(1, 2)
            if take() != ")":
                raise UnitSyntaxError(f"unbalanced parentheses in unit {text!r}")
        elif t in UNITS:
            u = Unit(*UNITS[t])
        elif re.fullmatch(r"\d+(\.\d*)?", t):
            u = Unit(_dim(), float(t))
        else:
            raise UnitSyntaxError(f"unknown unit {t!r} in {text!r}")
        if peek() in ("^", "**"):
            take()
            sign = -1 if peek() == "-" else 1
            if peek() in ("-", "+"):
                take()
            exp = take() if peek() is not None else ""
            if not re.fullmatch(r"[-+]?\d+", exp):
                raise UnitSyntaxError(f"bad exponent in unit {text!r}")
            u = u ** (sign * Fraction(int(exp)))
        return u

    def product() -> Unit:
        u = atom()
        while peek() is not None and peek() != ")":
            if peek() == "/":
                take()
                u = u / atom()
            elif peek() == "*":
                take()
                u = u * atom()
            else:
                u = u * atom()
        return u

    u = product()
    if pos != len(tokens):
        raise UnitSyntaxError(f"cannot read unit {text!r}")
    return u


def same_unit(a: str, b: str) -> bool:
    """True when two unit texts are one unit (``m/s`` and ``m s^-1``); unreadable texts must match exactly."""
    if a.strip() == b.strip():
        return True
    try:
        return parse_unit(a).same_as(parse_unit(b))
    except UnitSyntaxError:
        return False


def wire_unit_problems(plan) -> list[tuple[str, object]]:
    """Every wire whose source port and destination port both declare units that differ:
    [(message, Where of the wire)]."""
    index = {pb.name: pb for pb in plan.blocks}
    out = []
    for pb in plan.blocks:
        for port, wire in zip(pb.block.inputs, pb.inputs):
            if wire[0] != "slot" or not port.unit:
                continue
            slot = plan.slots[wire[1]]
            src = index[slot.block].block
            sport = src.outputs[src.output_index(slot.port)]
            if sport.unit and not same_unit(sport.unit, port.unit):
                drv = plan.diagram.drivers.get((pb.name, port.name))
                where = drv[1] if drv else pb.where
                out.append((f"unit mismatch: {slot.label} is in {sport.unit} but {pb.name}.{port.name} expects "
                            f"{port.unit}", where))
    return out


_UNIT_IN_EXPR = re.compile(r"(?<![\w.])(\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?\s*([A-Za-z%][A-Za-z0-9^/%]*)")


def unit_in_expression(text: str, unit: str = "") -> str | None:
    """If an expression has a number followed by a unit (``500ms``, ``10 deg``), a message saying that units are
    not written in expressions, with the value in the parameter's unit when it can be converted."""
    m = _UNIT_IN_EXPR.search(text)
    if not m:
        return None
    number, written = m.group(1), m.group(2)
    if written not in UNITS:
        return None
    msg = (f"units are not written in expressions ({m.group(0).strip()!r}): write the number in the "
           f"parameter's unit")
    if unit:
        try:
            have, want = parse_unit(written), parse_unit(unit)
        except UnitSyntaxError:
            return msg + f" ({unit})"
        if have.dim == want.dim:
            value = float(number) * have.scale / want.scale
            extra = f" or rad({number})" if written == "deg" and unit == "rad" else ""
            return msg + f", {unit}: {value:g}{extra}"
        return msg + f" ({unit})"
    return msg
