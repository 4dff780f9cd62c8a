"""What the two file forms of a fuzzy inference system share (MATLAB ``.fis`` text, fis_format.py, and the
inline YAML mapping, fis_yaml.py): the methods' defaults per FIS type, the MATLAB rule line read and written,
numbers written so that they read back exactly, the check of magnitudes a defuzzifier can sum, and error messages
that never repeat a file's own text."""
from __future__ import annotations

import re

from quadflow.blocks.fuzzy.system import FISError, Rule, Variable

_DEFAULTS = {"mamdani": ("min", "max", "min", "max", "centroid"),
             "sugeno": ("prod", "probor", "prod", "sum", "wtaver")}
_METHOD_KEYS = ("and_method", "or_method", "imp_method", "agg_method", "defuzz_method")

_RULE = re.compile(r"^([^,]*),([^(]*)\(([^)]*)\)\s*:\s*(\S+)$")

_NAME_LIKE = re.compile(r"^[\w .<>\-]{0,60}$")
MAX_MAGNITUDE = 1e300


def _safe(msg: str) -> str:
    """A message with every quoted part that does not look like a name replaced, so that nothing of an
    arbitrary file's text is repeated."""
    return re.sub(r"'([^']*)'", lambda m: m.group(0) if _NAME_LIKE.match(m.group(1)) else "'...'", msg)


def _check_magnitudes(v: Variable) -> None:
    """A variable whose range or MF parameters are so large that defuzzifying it overflows a double."""
    lo, hi = v.range
    if max(abs(lo), abs(hi)) > MAX_MAGNITUDE or not abs(hi - lo) < float("inf"):
        raise FISError(f"variable '{v.name}': range overflows (values beyond +-{MAX_MAGNITUDE:g} cannot be "
                       f"defuzzified in double precision)")
    for m in v.mfs:
        if any(abs(x) > MAX_MAGNITUDE for x in m.params):
            raise FISError(f"variable '{v.name}' MF '{m.name}': parameters beyond +-{MAX_MAGNITUDE:g} overflow")


def _complained(exc: FISError) -> str | None:
    """The value an error message from check_methods complains about."""
    m = re.search(r"got '([^']*)'$", exc.message)
    return m.group(1) if m else None


def _int_index(tok: str) -> int:
    try:
        x = float(tok)
    except ValueError:
        raise FISError("bad number in a rule") from None
    if not abs(x) < 2 ** 31 or x != int(x):
        raise FISError("an MF index must be an integer (of a few digits)")
    return int(x)


def _rule_line(text: str, n_in: int, n_out: int) -> Rule:
    m = _RULE.match(text)
    if not m:
        raise FISError("expected 'in1 ... inN, out1 ... outM (weight) : connection'")
    ante = [_int_index(t) for t in m.group(1).split()]
    cons = [_int_index(t) for t in m.group(2).split()]
    try:
        weight = float(m.group(3))
        conn = float(m.group(4))
    except ValueError:
        raise FISError("bad number in weight or connection") from None
    if conn not in (1.0, 2.0):
        raise FISError("connection must be 1 (AND) or 2 (OR)")
    if len(ante) != n_in or len(cons) != n_out:
        raise FISError(f"expected {n_in} input and {n_out} output indices, got {len(ante)} and {len(cons)}")
    return Rule(tuple(ante), tuple(cons), weight, int(conn))


def _num(x: float) -> str:
    """A float written so that it reads back exactly (integers without a decimal point)."""
    if x == int(x) and abs(x) < 1e15:
        return str(int(x))
    return repr(float(x))


def _rule_text_matlab(r: Rule) -> str:
    return (f"{' '.join(map(str, r.antecedent))}, {' '.join(map(str, r.consequent))} "
            f"({_num(r.weight)}) : {r.connection}")
