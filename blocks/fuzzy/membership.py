"""The error of fuzzy inference systems and the kinds of membership functions: their parameter counts, the
Sugeno output kinds, the piecewise-linear kinds (the exact centroid needs them), and one MF evaluated at a float.
Both the structure of a FIS (system.py) and its evaluator (inference.py) build on these."""
from __future__ import annotations

from typing import Callable

from quadflow.blocks.core.errors import QuadflowError


class FISError(QuadflowError):
    """A fuzzy inference system is malformed (bad MF, rule, method or count); file/line set when read from a file."""


# ------------------------------------------------------------------------------------- membership functions

#: number of parameters of each MF type; "linear" takes one per input plus a constant (checked by the FIS)
MF_PARAMS = {"trimf": 3, "trapmf": 4, "gaussmf": 2, "gauss2mf": 4, "gbellmf": 3, "sigmf": 2, "dsigmf": 4,
             "psigmf": 4, "zmf": 2, "smf": 2, "pimf": 4, "constant": 1, "linear": None}
SUGENO_MF = ("constant", "linear")
PIECEWISE_LINEAR = ("trimf", "trapmf")


def _compile_mf(kind: str, p: tuple) -> Callable[[float], float]:
    """A function evaluating one MF of the input universe at a float (the kernel mf_value)."""
    from .kernels import MF_KINDS, mf_value
    if kind not in MF_KINDS:
        raise FISError(f"MF type {kind!r} cannot be evaluated on a universe")
    code = float(MF_KINDS.index(kind))
    a, b, c, d = (tuple(float(v) for v in p) + (0.0, 0.0, 0.0, 0.0))[:4]
    return lambda x: mf_value(code, a, b, c, d, x)
