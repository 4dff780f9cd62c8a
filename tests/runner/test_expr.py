"""The safe expression evaluator: exact rationals, whitelisted functions, nothing else."""
from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest

from quadflow.blocks.core.errors import ExpressionError
from quadflow.runner.model.expr import Evaluator


def ev(text, **names):
    return Evaluator(names).evaluate(text)


def test_rational_literals_are_exact():
    assert ev("1/350") == Fraction(1, 350)
    assert ev("0.001") == Fraction(1, 1000)
    assert ev("3 * Ts", Ts=Fraction(1, 350)) == Fraction(3, 350)
    assert ev("2**-3") == Fraction(1, 8)


def test_math_and_units():
    assert ev("deg(pi)") == pytest.approx(180.0)
    assert ev("rad(90)") == pytest.approx(math.pi / 2)
    assert ev("sqrt(2) * 2") == pytest.approx(2 * math.sqrt(2))
    assert ev("max(1, 3, 2)") == 3
    assert ev("k if k > 1 else -k", k=Fraction(2)) == 2
    assert ev("1 < 2 <= 2 and not false")


def test_lists_and_arrays():
    assert ev("[1, 2, k]", k=3) == [1, 2, 3]
    assert np.allclose(ev("eye(2) * 3"), 3 * np.eye(2))
    assert np.allclose(ev("diag([1, 2])"), np.diag([1, 2]))
    assert ev("[10, 20, 30][1]") == 20


@pytest.mark.parametrize("text,why", [
    ("__import__('os')", "not allowed"),
    ("().__class__", "attribute access"),
    ("k.real", "attribute access"),
    ("lambda: 1", "lambda"),
    ("[x for x in [1]]", "comprehensions"),
    ("open('/etc/passwd')", "function 'open' is not allowed"),
    ("eval('1')", "function 'eval' is not allowed"),
    ("(x := 1)", "assignment"),
    ("10 ** 10 ** 10", "larger than"),
    ("zeros(10**9)", "array size"),
    ("'a' + 1", "cannot be used in arithmetic"),
    ("1 +", "invalid expression"),
    ("nope", "unknown name 'nope'"),
    ("sin", "is a function"),
    ("f'{1}'", "not allowed"),
])
def test_refused(text, why):
    with pytest.raises(ExpressionError, match=why):
        ev(text, k=1)
