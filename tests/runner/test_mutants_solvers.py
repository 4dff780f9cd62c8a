"""Mutants of runner/plan/solvers.py that tests/runner/test_solvers.py leaves alive (bench/mutation.py, docs/testing.md)."""
from __future__ import annotations

import dataclasses

import pytest

from quadflow.blocks.core.errors import ParameterError
from quadflow.runner.plan.solvers import SOLVERS, get_solver


def test_the_tables_are_immutable_shared_constants():
    """Every plan shares the module's tables: a table must refuse assignment (a frozen dataclass) and be
    hashable, as the dataclass rules make a frozen one with eq."""
    rk4 = get_solver("rk4")
    with pytest.raises(dataclasses.FrozenInstanceError):
        rk4.order = 1
    assert {rk4: 1}[SOLVERS["rk4"]] == 1


def test_names_are_case_insensitive_and_unknown_ones_name_the_choices():
    assert get_solver("RK4") is SOLVERS["rk4"] and get_solver("Dp45") is SOLVERS["dopri5"]
    with pytest.raises(ParameterError, match="unknown method 'rk5'; expected one of euler, heun.*ode45"):
        get_solver("rk5")
