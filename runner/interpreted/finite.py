"""NaN and infinity detection in every signal, logged or not, at every major step.

The engine's generated output functions end with the expression built here: the sum of every signal the step
computed (an array contributes the sum of its elements), times zero. That is 0.0 when every value is finite and
NaN as soon as one is NaN or infinite (0 * inf is NaN), so one C-level sum per step tells whether to look
closer; only then does ``first_nonfinite`` walk the signals in execution order to name the first block whose
output is not finite (its inputs were all finite, so it produced the value). A sum of finite values that
overflows (values near 1e308) gives a false alarm that ``first_nonfinite`` clears, and the run goes on.

Continuous states are checked after every integration step by the engine itself (their sum, the same way).
"""
from __future__ import annotations

import math
from typing import Any, Iterable, Sequence

import numpy as np


def flag_lines(slots: Iterable[int], shapes: Sequence[tuple], indent: str = "        ") -> list[str]:
    """The last lines of a generated output function, over its signal names ``s<i>``: return True when one of
    ``slots`` may hold a NaN or an infinity (always False when every one is finite).

    One ``math.fsum`` over every scalar and every element of every vector (unpacked with ``*``; a numpy array
    through ``tolist()``, faster than iterating it) is the cheapest check Python offers: fsum reads numpy
    scalars as doubles without numpy arithmetic and returns NaN or an infinity for one; it raises for
    inf - inf or an overflowing sum, which is a flag too (first_nonfinite then clears a false one)."""
    terms = []
    for i in slots:
        shape = shapes[i]
        if shape == ():
            terms.append(f"s{i}")
        elif len(shape) == 1:
            terms.append(f"*(s{i}.tolist() if s{i}.__class__ is ND else s{i})")
        else:
            terms.append(f"ANYSUM(s{i})")
    if not terms:
        return [f"{indent}return False"]
    return [f"{indent}try:",
            f"{indent}    return not isfinite(fsum(({', '.join(terms)},)))",
            f"{indent}except (ValueError, OverflowError, TypeError):     # inf - inf, an overflow, a non-number",
            f"{indent}    return True"]


def any_sum(value: Any) -> float:
    """The sum of the elements of a signal value: a numpy array, or a (nested) tuple or list of numbers."""
    if value.__class__ is np.ndarray:
        return sum(value.ravel().tolist())
    try:
        return float(np.sum(np.asarray(value, dtype=float)))
    except (TypeError, ValueError):
        return 0.0             # not numbers (a block's own data): nothing to check


NAMES = {"ANYSUM": any_sum, "ND": np.ndarray, "fsum": math.fsum, "isfinite": math.isfinite,
         "ValueError": ValueError, "OverflowError": OverflowError, "TypeError": TypeError}   # for flag_lines


def is_finite(value: Any) -> bool:
    """Whether a signal value (a number, an array or a list of numbers) is finite everywhere."""
    if isinstance(value, (float, int)):
        return math.isfinite(value)
    try:
        return bool(np.isfinite(np.asarray(value, dtype=float)).all())
    except (TypeError, ValueError):
        return True            # not a number (a block's own data): nothing to check


def first_nonfinite(plan, values: Sequence[Any]) -> tuple[int, int] | None:
    """(block index in execution order, slot) of the first output that is NaN or infinite, or None."""
    for k, pb in enumerate(plan.blocks):
        for slot in pb.outputs:
            if not is_finite(values[slot]):
                return k, slot
    return None
