"""Mutants of runner/studies/study_design.py that tests/runner/test_study.py leaves alive (bench/mutation.py,
docs/testing.md): the draws' edges, the integer and choice factors' probabilities (against scipy's chi-square
test), the independence of a factor's stream from the others, and the table types of the factors' columns."""
from __future__ import annotations

import math
import zlib
from fractions import Fraction

import numpy as np
import pytest
from scipy import stats

from quadflow.blocks.core.errors import DiagramError
from quadflow.runner.studies.study import _spec
from quadflow.runner.studies.study_design import _transform, column_kind, expand
from quadflow.runner.studies.study_spec import Factor, Level, load_study

LAG = """
diagram: lag
parameters: {tau: 1.0, gain: 1.0, seed: 0, sigma: 0.0}
solver: {method: rk4, step: 0.01, stop: 1}
blocks:
  src: {type: Step, time: 0, final: gain}
  lag: {type: TransferFunction, num: [1], den: [tau, 1]}
connections: [src.out -> lag.in]
log: [lag.out]
"""
TOP = np.nextafter(1.0, 0.0)       # the largest unit draw


@pytest.fixture
def lag(write):
    return write("lag.yaml", LAG)


def draws(lag, factors, n, sampling="random", seed=3):
    runs = expand(_spec({"diagram": str(lag), "factors": factors, "samples": n, "sampling": sampling,
                         "seed": seed}))
    return {name: [r.values[name] for r in runs] for name in factors}


def test_a_unit_draw_of_one_stays_inside_every_distribution():
    """u = 1 is read as the largest double below 1: finite normal and lognormal values (ppf(1) is inf), the top
    integer and the last choice even when the weights' cumulative sum ends a hair below 1 (ten 0.1s)."""
    one = np.array([1.0, 0.5])
    assert _transform(Factor("x", "normal", None, params=(1.0, 0.5)), one) == [stats.norm.ppf(TOP, 1.0, 0.5), 1.0]
    assert _transform(Factor("x", "lognormal", None, params=(0.0, 1.0)), one)[0] == \
        pytest.approx(math.exp(stats.norm.ppf(TOP)), rel=1e-15)
    assert _transform(Factor("x", "uniform", None, params=(2.0, 4.0)), one) == [2.0 + 2.0 * TOP, 3.0]
    assert _transform(Factor("k", "integers", None, params=(1, 6)), one) == [6, 4]
    ten = Factor("c", "choice", None, levels=[Level(i, {}) for i in range(10)], weights=[0.1] * 10)
    assert np.cumsum(np.full(10, 0.1))[-1] < 1.0            # the case the last level's bound is for
    assert _transform(ten, np.array([TOP, 0.0, 0.1])) == [9, 0, 1]


def test_integers_and_choices_have_their_probabilities(lag):
    """Random integers in [1, 6] uniform, a weighted choice in proportion: chi-square against the exact
    probabilities (p > 1e-4; a level with double or no mass fails by far)."""
    k = np.array(draws(lag, {"seed": {"integers": [1, 6]}}, 6000)["seed"])
    assert set(k) == {1, 2, 3, 4, 5, 6}
    assert stats.chisquare(np.bincount(k)[1:], np.full(6, 1000.0)).pvalue > 1e-4
    c = np.array(draws(lag, {"gain": {"choice": [1, 2, 3], "weights": [1, 2, 1]}}, 4000)["gain"])
    counts = [(c == v).sum() for v in (1, 2, 3)]
    assert stats.chisquare(counts, [1000.0, 2000.0, 1000.0]).pvalue > 1e-4
    u = np.array(draws(lag, {"gain": {"choice": [1, 2, 3, 4]}}, 4000)["gain"])
    assert stats.chisquare([(u == v).sum() for v in (1, 2, 3, 4)], np.full(4, 1000.0)).pvalue > 1e-4


def test_a_random_factor_keeps_its_draws_when_another_is_added(lag):
    """Random sampling keys each factor's stream by its name (the module's contract): adding a factor leaves
    the others' draws alone. The design samplings draw the continuous factors jointly, so there it changes."""
    alone = draws(lag, {"tau": {"uniform": [1, 2]}}, 16)
    both = draws(lag, {"tau": {"uniform": [1, 2]}, "gain": {"normal": [0, 1]}}, 16)
    assert both["tau"] == alone["tau"]
    lhs_alone = draws(lag, {"tau": {"uniform": [1, 2]}}, 16, "lhs")
    lhs_both = draws(lag, {"tau": {"uniform": [1, 2]}, "gain": {"normal": [0, 1]}}, 16, "lhs")
    assert lhs_both["tau"] != lhs_alone["tau"]
    for d in (lhs_alone, lhs_both):      # still one point in each sixteenth
        assert sorted(np.floor((np.array(d["tau"]) - 1) * 16).astype(int)) == list(range(16))
    seeds = draws(lag, {"seed": {"seed": True}, "tau": {"uniform": [1, 2]}}, 16, "lhs")["seed"]
    assert seeds == draws(lag, {"seed": {"seed": True}}, 16, "lhs")["seed"]     # seeds: their own stream


@pytest.mark.parametrize("factor, kind", [
    (Factor("a", "uniform", None, params=(0, 1)), "float"), (Factor("a", "normal", None), "float"),
    (Factor("a", "lognormal", None), "float"), (Factor("a", "integers", None), "int"),
    (Factor("a", "seed", None), "int"),
    (Factor("a", "grid", None, levels=[Level(1, {}), Level(2, {})]), "int"),
    (Factor("a", "grid", None, levels=[Level(True, {}), Level(False, {})]), "int"),     # the table shows 1, 0
    (Factor("a", "grid", None, levels=[Level(1, {}), Level(2.5, {})]), "float"),
    (Factor("a", "grid", None, levels=[Level(1, {}), Level(Fraction(1, 2), {})]), "float"),
    (Factor("a", "grid", None, levels=[Level(1, {}), Level([1, 2], {})]), "str"),
    (Factor("a", "choice", None, levels=[Level("slow", {}), Level(2, {})]), "str"),
])
def test_the_column_type_of_each_kind_of_factor(factor, kind):
    assert column_kind(factor) == kind


def test_random_draws_follow_the_documented_seed_scheme(lag):
    """The module's contract, which a resumed study relies on: each random factor draws from
    SeedSequence(seed, spawn_key=(stratum, crc32(name))), uniforms as low + (high - low) u, seeds as integers
    in [0, 2^31 - 1); a study without unpaired grid factors is stratum 0, as is one whose only grid factor has
    one level."""
    n, seed = 8, 11

    def stream(stratum, name):
        return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(stratum, zlib.crc32(name.encode()))))
    want_tau = list(1.0 + 2.0 * stream(0, "tau").random(n))
    want_seed = [int(v) for v in stream(0, "seed").integers(0, 2 ** 31 - 1, n)]
    for grid in ({}, {"gain": [5]}):
        got = draws(lag, {**grid, "tau": {"uniform": [1, 3]}, "seed": {"seed": True}}, n, seed=seed)
        assert got["tau"] == want_tau and got["seed"] == want_seed
    got = draws(lag, {"gain": [5, 6], "tau": {"uniform": [1, 3]}}, n, seed=seed)     # strata 0 and 1
    assert got["tau"][0::2] == want_tau and got["tau"][1::2] == list(1.0 + 2.0 * stream(1, "tau").random(n))


def test_a_study_variable_named_diagram_does_not_pick_diagrams(lag):
    """With one diagram, a factor may be called 'diagram' (a study variable that set: uses): every run still
    runs the one diagram."""
    runs = expand(_spec({"diagram": str(lag), "factors": {"diagram": [1, 2]}, "set": {"gain": "diagram"}}))
    assert [(r.diagram, r.overrides["gain"]) for r in runs] == [(str(lag), "1"), (str(lag), "2")]


def test_a_set_expression_that_fails_names_the_entry_the_run_and_the_line(lag, write):
    path = write("s.yaml", f"""
        diagram: {lag}
        factors: {{tau: [2, 0]}}
        set:
          sigma: 1 / tau
        """)
    with pytest.raises(DiagramError, match=r"set: 'sigma' \(run 1\): .*division by zero") as err:
        expand(load_study(path))
    assert str(err.value).startswith(f"{path}:4")


def test_a_scipy_that_names_the_generator_seed_draws_the_same(lag, monkeypatch):
    """scipy before 1.15 has LatinHypercube(d, seed=...) and no rng keyword: the design falls back to it and
    draws the same points."""
    from scipy.stats import qmc
    want = draws(lag, {"tau": {"uniform": [1, 2]}}, 16, "lhs")
    real = qmc.LatinHypercube

    class SeedOnly(real):
        def __init__(self, d, seed=None, **kw):
            if kw:
                raise TypeError(f"__init__() got an unexpected keyword argument {next(iter(kw))!r}")
            super().__init__(d, rng=seed)
    monkeypatch.setattr(qmc, "LatinHypercube", SeedOnly)
    assert draws(lag, {"tau": {"uniform": [1, 2]}}, 16, "lhs") == want


def test_a_draw_of_exactly_zero_stays_finite_in_the_normal_factors():
    """u = 0.0 is a possible draw (probability 2^-53): the inverse normal CDF would give -inf there; the
    factor's value is that of the least positive double instead, finite (scipy: about -38.5 sigma)."""
    import numpy as np
    from scipy import stats

    from quadflow.runner.studies.study_design import _transform
    from quadflow.runner.studies.study_spec import Factor
    for kind in ("normal", "lognormal"):
        f = Factor(name="x", kind=kind, line=None, params=(1.0, 2.0))
        v = _transform(f, np.array([0.0, 0.5]))
        z = stats.norm.ppf(np.nextafter(0.0, 1.0), loc=1.0, scale=2.0)
        assert np.isfinite(v).all() and v[0] == pytest.approx(z if kind == "normal" else np.exp(z))
