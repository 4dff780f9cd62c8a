"""The fuzzy inference engine against hand-derived values, textbook MF formulas, grid sums and scikit-fuzzy."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from quadflow.blocks.fuzzy.system import FIS, MF, FISError, Rule, Variable

# ------------------------------------------------------------------------------------------------ helpers


def trap(x, a, b, c, d):
    """Textbook trapezoid (MATLAB trapmf): min(rising edge, falling edge), shoulders allowed, on numpy arrays."""
    x = np.asarray(x, dtype=float)
    up = np.where(x >= b, 1.0, np.where(x < a, 0.0, (x - a) / np.where(b > a, b - a, 1.0)))
    down = np.where(x <= c, 1.0, np.where(x > d, 0.0, (d - x) / np.where(d > c, d - c, 1.0)))
    return np.minimum(up, down)


def poly(vertices):
    """(area, first moment) of the piecewise-linear function through hand-listed vertices (x, y)."""
    area = moment = 0.0
    for (x0, y0), (x1, y1) in zip(vertices, vertices[1:]):
        L = x1 - x0
        area += (y0 + y1) / 2 * L
        moment += L / 6 * (y0 * (2 * x0 + x1) + y1 * (x0 + 2 * x1))
    return area, moment


def ramp_input(name):
    """x on [0, 10]: low = 1 - x/10, high = x/10."""
    return Variable(name, (0, 10), (MF("low", "trimf", (0, 0, 10)), MF("high", "trimf", (0, 10, 10))))


def ab_system(defuzz="centroid", **kw):
    """Two inputs, output y on [0, 10] with A = trapmf [0 0 2 6] and B = trapmf [4 8 10 10].

    R1: x1 low AND x2 low -> A, so wA = min(1 - x1/10, 1 - x2/10);  R2: x1 high OR x2 high -> B, so
    wB = max(x1/10, x2/10). A's falling edge (6 - y)/4 and B's rising edge (y - 4)/4 cross at y = 5, mu 0.25."""
    y = Variable("y", (0, 10), (MF("A", "trapmf", (0, 0, 2, 6)), MF("B", "trapmf", (4, 8, 10, 10))))
    rules = (Rule((1, 1), (1,), 1.0, 1), Rule((2, 2), (2,), 1.0, 2))
    return FIS("ab", (ramp_input("x1"), ramp_input("x2")), (y,), rules, defuzz_method=defuzz, **kw)


# The aggregated output set for several inputs, derived by hand (vertices between which it is linear):
AB_CASES = [
    # (x1, x2): wA = 1, wB = 0: A itself. Area 2 + 2 = 4, moment 2 + 20/3 = 26/3, centroid 13/6.
    ((0, 0), [(0, 1), (2, 1), (6, 0), (10, 0)], 13 / 6),
    # wA = 0, wB = 1: B itself. Area 4, moment 40/3 + 18 = 94/3, centroid 47/6.
    ((10, 10), [(0, 0), (4, 0), (8, 1), (10, 1)], 47 / 6),
    # wA = wB = 0.5: A clipped to 0.5 up to y = 4 (6 - 4y... (6 - y)/4 = 0.5), down to the A/B crossing
    # (5, 0.25), up to B = 0.5 at y = 6: symmetric about 5.
    ((5, 5), [(0, 0.5), (4, 0.5), (5, 0.25), (6, 0.5), (10, 0.5)], 5.0),
    # wA = min(0.8, 0.6) = 0.6 (A = 0.6 at y = 3.6), wB = max(0.2, 0.4) = 0.4 (B = 0.4 at y = 5.6).
    # Area 2.16 + 0.595 + 0.195 + 1.76 = 4.71; moment 3.888 + 2.501333 + 1.038 + 13.728 = 21.155333.
    ((2, 4), [(0, 0.6), (3.6, 0.6), (5, 0.25), (5.6, 0.4), (10, 0.4)], 21.155333333333333 / 4.71),
    # wA = min(0.2, 0.9) = 0.2, wB = 0.8: B's rising edge passes A's 0.2 plateau at y = 4.8 (before A falls at
    # 5.2), B = 0.8 at y = 7.2. Area 0.96 + 1.2 + 2.24 = 4.4; moment 2.304 + 7.488 + 19.264 = 29.056.
    ((8, 1), [(0, 0.2), (4.8, 0.2), (7.2, 0.8), (10, 0.8)], 29.056 / 4.4),
    # wA = 0.7 (A = 0.7 at y = 3.2), wB = 0.3 (B = 0.3 at y = 5.2); the edges cross at (5, 0.25) below 0.3.
    # Area 2.24 + 0.855 + 0.055 + 1.44 = 4.59; moment 3.584 + 3.4935 + 0.27683 + 11.4 = 18.75433.
    ((3, 3), [(0, 0.7), (3.2, 0.7), (5, 0.25), (5.2, 0.3), (10, 0.3)], None),
    # wA = min(0.3, 1) = 0.3 (A = 0.3 at y = 4.8), wB = 0.7 (B = 0.7 at y = 6.8); crossing (5, 0.25).
    ((7, 0), [(0, 0.3), (4.8, 0.3), (5, 0.25), (6.8, 0.7), (10, 0.7)], None),
    # outside the range: clipped to (0, 10): wA = min(1, 0) = 0, wB = max(0, 1) = 1: B, centroid 47/6.
    ((-5, 20), [(0, 0), (4, 0), (8, 1), (10, 1)], 47 / 6),
]


# ------------------------------------------------------------------------------------ membership functions

MF_POINTS = [-7.5, -2.0, -1.0, 0.0, 0.3, 1.0, 1.7, 2.0, 2.5, 3.0, 4.0, 6.0, 11.0]


def _s(x, a, b):  # textbook S-curve: 2((x-a)/(b-a))^2 up to the midpoint, then 1 - 2((x-b)/(b-a))^2
    if x <= a:
        return 0.0
    if x >= b:
        return 1.0
    m = (a + b) / 2
    return 2 * ((x - a) / (b - a)) ** 2 if x <= m else 1 - 2 * ((x - b) / (b - a)) ** 2


def _logistic(a, c, x):
    return 1 / (1 + math.exp(-a * (x - c)))


TEXTBOOK = {
    ("trimf", (-1, 1, 3)): lambda x: max(min((x + 1) / 2, (3 - x) / 2), 0.0),
    ("trapmf", (-2, 0, 2, 6)): lambda x: max(min((x + 2) / 2, 1.0, (6 - x) / 4), 0.0),
    ("gaussmf", (1.5, 2)): lambda x: math.exp(-(x - 2) ** 2 / (2 * 1.5 ** 2)),
    ("gauss2mf", (1, 0, 2, 3)): lambda x: ((math.exp(-x ** 2 / 2) if x < 0 else 1.0)
                                           * (math.exp(-(x - 3) ** 2 / 8) if x > 3 else 1.0)),
    ("gbellmf", (2, 3, 1)): lambda x: 1 / (1 + abs((x - 1) / 2) ** 6),
    ("sigmf", (2, 1)): lambda x: _logistic(2, 1, x),
    ("dsigmf", (5, 1, 3, 4)): lambda x: abs(_logistic(5, 1, x) - _logistic(3, 4, x)),
    ("psigmf", (2, 0, -3, 4)): lambda x: _logistic(2, 0, x) * _logistic(-3, 4, x),
    ("smf", (0, 4)): lambda x: _s(x, 0, 4),
    ("zmf", (0, 4)): lambda x: 1 - _s(x, 0, 4),
    ("pimf", (-2, 0, 2, 6)): lambda x: _s(x, -2, 0) * (1 - _s(x, 2, 6)),
}


@pytest.mark.parametrize("kind,params", list(TEXTBOOK))
def test_mf_matches_textbook_formula(kind, params):
    mf = MF("m", kind, params)
    for x in MF_POINTS:
        assert mf(x) == pytest.approx(TEXTBOOK[(kind, params)](x), abs=1e-15), (kind, x)


def test_mf_landmarks():
    assert MF("g", "gaussmf", (2, 5))(7) == pytest.approx(math.exp(-0.5), abs=1e-15)   # one sigma away
    assert MF("b", "gbellmf", (2, 4, 6))(8) == 0.5                                     # |x - c| = a
    assert MF("b", "gbellmf", (2, 4, 6))(6) == 1.0
    assert MF("s", "sigmf", (3, 2))(2) == 0.5
    assert MF("s", "smf", (0, 4))(2) == 0.5 and MF("z", "zmf", (0, 4))(2) == 0.5      # crossover at midpoint
    assert MF("p", "pimf", (0, 2, 4, 6))(3) == 1.0


def test_mf_matlab_edge_cases():
    # shoulders: trimf [0 0 1] is 1 at 0, trapmf [0 0 1 2] is 1 on [0, 1]; a degenerate triangle is 1 only at b
    assert MF("t", "trimf", (0, 0, 1))(0) == 1.0 and MF("t", "trimf", (0, 0, 1))(-1e-12) == 0.0
    assert MF("t", "trimf", (0, 1, 1))(1) == 1.0 and MF("t", "trimf", (0, 1, 1))(1.5) == 0.0
    assert MF("t", "trimf", (2, 2, 2))(2) == 1.0 and MF("t", "trimf", (2, 2, 2))(2.1) == 0.0
    assert MF("q", "trapmf", (0, 0, 1, 2))(0) == 1.0 and MF("q", "trapmf", (0, 0, 1, 2))(1.5) == 0.5
    # b > c: the rising and falling edges meet below 1 (MATLAB takes their minimum)
    assert MF("q", "trapmf", (0, 4, 2, 4))(2.5) == pytest.approx(min(2.5 / 4, 1.5 / 2))
    # smf/zmf with a >= b are steps at the midpoint (MATLAB)
    assert MF("s", "smf", (3, 1))(2) == 1.0 and MF("s", "smf", (3, 1))(1.9) == 0.0
    assert MF("z", "zmf", (3, 1))(2) == 1.0 and MF("z", "zmf", (3, 1))(2.1) == 0.0
    # no overflow far out
    assert MF("s", "sigmf", (50, 0))(-1e6) == 0.0 and MF("s", "sigmf", (50, 0))(1e6) == 1.0
    assert MF("b", "gbellmf", (1, 200, 0))(1e10) == 0.0


@pytest.mark.parametrize("kind,params,msg", [
    ("trimf", (3, 1, 2), "a <= b <= c"), ("trapmf", (0, 1), "takes 4"), ("gaussmf", (0, 1), "sigma"),
    ("gbellmf", (0, 1, 2), "a must not be 0"), ("cubicmf", (1, 2), "unknown type"),
    ("trimf", (0, float("nan"), 1), "finite")])
def test_bad_mf(kind, params, msg):
    with pytest.raises(FISError, match=msg):
        MF("m", kind, params)


# ----------------------------------------------------------------------------------- exact Mamdani outputs


@pytest.mark.parametrize("x,vertices,expected", AB_CASES)
def test_exact_centroid_hand_derived(x, vertices, expected):
    area, moment = poly(vertices)
    if expected is not None:
        assert moment / area == pytest.approx(expected, abs=1e-12)  # the hand arithmetic is consistent
    (y,) = ab_system().evaluate(x)
    assert y == pytest.approx(moment / area, abs=1e-9)


def test_exact_centroid_case_3_3_by_numbers():
    # written out: area 0.7*3.2 + (0.7+0.25)/2*1.8 + (0.25+0.3)/2*0.2 + 0.3*4.8 = 2.24+0.855+0.055+1.44 = 4.59
    area = 0.7 * 3.2 + (0.7 + 0.25) / 2 * 1.8 + (0.25 + 0.3) / 2 * 0.2 + 0.3 * 4.8
    moment = (0.7 * 3.2 ** 2 / 2 + 1.8 / 6 * (0.7 * (6.4 + 5) + 0.25 * (3.2 + 10))
              + 0.2 / 6 * (0.25 * (10 + 5.2) + 0.3 * (5 + 10.4)) + 0.3 * (10 ** 2 - 5.2 ** 2) / 2)
    assert area == pytest.approx(4.59)
    assert ab_system().evaluate((3, 3))[0] == pytest.approx(moment / area, abs=1e-9)


def _bisector_hand(vertices):
    """Half the area reached inside a linear piece: solve y0 t + s t^2 / 2 = rest for t (hand method)."""
    area, _ = poly(vertices)
    rest = area / 2
    for (x0, y0), (x1, y1) in zip(vertices, vertices[1:]):
        a = (y0 + y1) / 2 * (x1 - x0)
        if a >= rest:
            s = (y1 - y0) / (x1 - x0)
            t = rest / y0 if s == 0 else (-y0 + math.sqrt(y0 * y0 + 2 * s * rest)) / s
            return x0 + t
        rest -= a
    raise AssertionError


def test_exact_bisector_mom_som_lom_hand_derived():
    # (2, 4): aggregate (0,.6) (3.6,.6) (5,.25) (5.6,.4) (10,.4); half area 2.355, the plateau holds 2.16, the
    # remaining 0.195 lies on the falling piece mu = 0.6 - 0.25 t: 0.6 t - 0.125 t^2 = 0.195,
    # t = (0.6 - sqrt(0.36 - 0.0975)) / 0.25; maximum 0.6 on [0, 3.6].
    t = (0.6 - math.sqrt(0.36 - 0.0975)) / 0.25
    assert _bisector_hand(AB_CASES[3][1]) == pytest.approx(3.6 + t, abs=1e-12)
    cases = {(2, 4): {"bisector": 3.6 + t, "som": 0.0, "lom": 3.6, "mom": 1.8},
             # (8, 1): (0,.2) (4.8,.2) (7.2,.8) (10,.8): half area 2.2 = 0.96 + 1.2 + 0.8 t, t = 0.05;
             # maximum 0.8 on [7.2, 10]
             (8, 1): {"bisector": 7.25, "som": 7.2, "lom": 10.0, "mom": 8.6},
             # (5, 5): symmetric; maximum 0.5 on [0, 4] and [6, 10] -> mean of maximum 5
             (5, 5): {"bisector": 5.0, "som": 0.0, "lom": 10.0, "mom": 5.0}}
    for x, want in cases.items():
        for method, value in want.items():
            assert ab_system(method).evaluate(x)[0] == pytest.approx(value, abs=1e-9), (x, method)


def test_exact_plateau_weight_and_signed_som_lom():
    # one rule that always fires (all "don't care"), weight 0.5, output trimf [2 5 8] clipped at 0.5:
    # plateau [3.5, 6.5] -> centroid = bisector = mom = 5, som 3.5, lom 6.5
    y = Variable("y", (0, 10), (MF("c", "trimf", (2, 5, 8)),))
    for method, want in {"centroid": 5, "bisector": 5, "mom": 5, "som": 3.5, "lom": 6.5}.items():
        fis = FIS("p", (ramp_input("x"),), (y,), (Rule((0,), (1,), 0.5),), defuzz_method=method)
        assert fis.evaluate([3.0])[0] == pytest.approx(want, abs=1e-12), method
    # a plateau across 0 on [-10, 10]: som/lom are the signed smallest/largest, -4 and 4
    z = Variable("z", (-10, 10), (MF("c", "trapmf", (-6, -4, 4, 6)),))
    for method, want in {"som": -4.0, "lom": 4.0, "mom": 0.0}.items():
        fis = FIS("p", (ramp_input("x"),), (z,), (Rule((0,), (1,)),), defuzz_method=method)
        assert fis.evaluate([3.0])[0] == pytest.approx(want, abs=1e-12)


def test_negated_consequent_exact():
    # NOT on the output: 1 - trimf [0 10 10] = 1 - y/10 (a triangle falling from 1 at 0), centroid 10/3
    y = Variable("y", (0, 10), (MF("up", "trimf", (0, 10, 10)),))
    fis = FIS("n", (ramp_input("x"),), (y,), (Rule((0,), (-1,)),))
    assert fis.evaluate([1.0])[0] == pytest.approx(10 / 3, abs=1e-12)
    assert fis.evaluate([1.0], method="sampled")[0] == pytest.approx(
        sum((1 - v / 10) * v for v in np.linspace(0, 10, 101)) / sum(1 - v / 10 for v in np.linspace(0, 10, 101)))


def test_no_rule_fires_gives_midpoint():
    # only "x1 high AND x2 high": at (0, 0) nothing fires -> the midpoint of [0, 10]; also in sampled mode
    y = Variable("y", (0, 10), (MF("B", "trapmf", (4, 8, 10, 10)),))
    fis = FIS("none", (ramp_input("x1"), ramp_input("x2")), (y,), (Rule((2, 2), (1,)),))
    for method in ("exact", "sampled"):
        assert fis.evaluate((0, 0), method=method) == (5.0,)
    # an output MF entirely outside the range has no area: midpoint too
    z = Variable("z", (0, 10), (MF("out", "trimf", (20, 30, 40)),))
    fis = FIS("empty", (ramp_input("x"),), (z,), (Rule((0,), (1,)),))
    for method in ("exact", "sampled"):
        for d in ("centroid", "bisector", "mom"):
            f = FIS("empty", fis.inputs, fis.outputs, fis.rules, defuzz_method=d)
            assert f.evaluate([1.0], method=method) == (5.0,)


def test_inputs_clipped_and_never_nan():
    fis = ab_system()
    for x in [(-1e300, 1e300), (float("inf"), float("-inf")), (-3, 13), (1e9, -1e9)]:
        for method in ("exact", "sampled"):
            (y,) = fis.evaluate(x, method=method)
            clipped = tuple(min(max(v, 0.0), 10.0) for v in x)
            assert math.isfinite(y) and y == fis.evaluate(clipped, method=method)[0]
    with pytest.raises(ValueError, match="NaN"):
        fis.evaluate((float("nan"), 1.0))


# ---------------------------------------------------------------------------------------- sampled outputs


def _ab_grid_aggregate(x1, x2, n=101, imp="min", agg="max"):
    """The AB system's aggregate on MATLAB's grid, from the test's own formulas."""
    ys = np.linspace(0, 10, n)
    x1, x2 = min(max(x1, 0), 10), min(max(x2, 0), 10)
    wA = min(1 - x1 / 10, 1 - x2 / 10)
    wB = max(x1 / 10, x2 / 10)
    A, B = trap(ys, 0, 0, 2, 6), trap(ys, 4, 8, 10, 10)
    ia, ib = (np.minimum(wA, A), np.minimum(wB, B)) if imp == "min" else (wA * A, wB * B)
    mu = {"max": np.maximum(ia, ib), "sum": ia + ib, "probor": ia + ib - ia * ib}[agg]
    return ys, mu


GRID_INPUTS = [(0, 0), (10, 10), (2, 4), (8, 1), (3, 3), (7.3, 0.4), (1.11, 9.5), (5, 5)]


@pytest.mark.parametrize("x", GRID_INPUTS)
def test_sampled_centroid_is_the_grid_sum(x):
    ys, mu = _ab_grid_aggregate(*x)
    assert ab_system().evaluate(x, method="sampled")[0] == pytest.approx(
        float(np.sum(mu * ys) / np.sum(mu)), abs=1e-12)


@pytest.mark.parametrize("imp,agg", [("prod", "max"), ("min", "sum"), ("prod", "probor"), ("min", "probor")])
def test_sampled_other_operators(imp, agg):
    fis = ab_system(imp_method=imp, agg_method=agg)
    for x in GRID_INPUTS:
        ys, mu = _ab_grid_aggregate(*x, imp=imp, agg=agg)
        assert fis.evaluate(x, method="sampled")[0] == pytest.approx(float(np.sum(mu * ys) / np.sum(mu)),
                                                                     abs=1e-12)


def test_sampled_points_parameter():
    ys, mu = _ab_grid_aggregate(2, 4, n=1001)
    assert ab_system().evaluate((2, 4), method="sampled", points=1001)[0] == pytest.approx(
        float(np.sum(mu * ys) / np.sum(mu)), abs=1e-12)


@pytest.mark.parametrize("x", GRID_INPUTS)
def test_sampled_bisector_mom_som_lom_as_matlab_defuzz(x):
    ys, mu = _ab_grid_aggregate(*x)
    top = ys[mu == mu.max()]
    k = int(np.argmax(np.cumsum(mu) >= mu.sum() / 2))   # MATLAB: first point where the running sum reaches half
    want = {"bisector": ys[k], "mom": top.mean(), "som": top.min(), "lom": top.max()}
    for method, value in want.items():
        assert ab_system(method).evaluate(x, method="sampled")[0] == pytest.approx(float(value), abs=1e-12)


def test_exact_close_to_sampled_with_many_points():
    for x in GRID_INPUTS:
        exact = ab_system().evaluate(x)[0]
        assert ab_system().evaluate(x, method="sampled", points=20001)[0] == pytest.approx(exact, abs=2e-3)


# -------------------------------------------------------------- exact against dense numerical integration

# breakpoints on a 1/64 grid over [-3, 13] (beyond the range [0, 10] on both sides): ties, shoulders and
# zero-width MFs come up often
trapezoids = st.lists(st.integers(-192, 832).map(lambda k: k / 64), min_size=4, max_size=4).map(sorted)


@settings(max_examples=150, deadline=None)
@given(mfs=st.lists(trapezoids, min_size=1, max_size=3), levels=st.lists(st.floats(0, 1), min_size=3, max_size=3),
       imp=st.sampled_from(["min", "prod"]), flat=st.booleans())
# a level near the least doubles: the bisector's products underflowed to 0 and it divided by zero
@example(mfs=[[0.0, 0.015625, 0.015625, 0.015625]], levels=[2.493082028849916e-268, 0.0, 0.0], imp="prod",
         flat=False)
def test_exact_matches_dense_integration(mfs, levels, imp, flat):
    if flat:  # shoulders and points that coincide (vertical edges, shared breakpoints)
        mfs = [[p[0], p[0], p[2], p[2]] for p in mfs]
    # input j is u_j on [0, 1] with MF "id" = u, rule j: "u_j is id -> y is mf_j", so mf_j is cut at levels[j]
    ins = tuple(Variable(f"u{j}", (0, 1), (MF("id", "trimf", (0, 1, 1)),)) for j in range(len(mfs)))
    y = Variable("y", (0, 10), tuple(MF(f"m{j}", "trapmf", tuple(p)) for j, p in enumerate(mfs)))
    rules = tuple(Rule(tuple(1 if i == j else 0 for i in range(len(mfs))), (j + 1,)) for j in range(len(mfs)))
    # a dense grid that also holds every breakpoint and its two float neighbours, so that vertical edges
    # (shoulders, a = b) cost no area; what is left is the O(h^2) error at the crossings
    knots = [v for p in mfs for v in p if 0 <= v <= 10]
    extra = [w for v in knots for w in (v, np.nextafter(v, -np.inf), np.nextafter(v, np.inf))]
    ys = np.unique(np.clip(np.concatenate([np.linspace(0, 10, 200001), extra]), 0, 10))
    parts = [(np.minimum(h, trap(ys, *p)) if imp == "min" else h * trap(ys, *p)) for h, p in zip(levels, mfs)]
    mu = np.max(parts, axis=0)
    seg = (mu[1:] + mu[:-1]) / 2 * np.diff(ys)
    area = seg.sum()
    u = tuple(levels[:len(mfs)])
    got_c = FIS("d", ins, (y,), rules, imp_method=imp).evaluate(u)[0]
    got_b = FIS("d", ins, (y,), rules, imp_method=imp, defuzz_method="bisector").evaluate(u)[0]
    assert 0.0 <= got_c <= 10.0 and 0.0 <= got_b <= 10.0
    if area < 1e-9:  # too small to judge on the grid (empty sets give the midpoint, tested by hand above)
        return
    centroid = float(np.sum(seg * (ys[1:] + ys[:-1]) / 2) / area)
    assert got_c == pytest.approx(centroid, abs=1e-6 / area)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    k = int(np.searchsorted(cum, area / 2, side="left"))  # the leftmost point reaching half the area
    bisector = float(ys[k - 1] + (ys[k] - ys[k - 1]) * (area / 2 - cum[k - 1]) / (cum[k] - cum[k - 1]))
    if np.interp(bisector, ys, mu) > 1e-3:  # where the set is 0 around the half-area point it is ambiguous
        assert got_b == pytest.approx(bisector, abs=1e-4)


# ----------------------------------------------------------------------------- rules: NOT, weights, Sugeno


def sugeno_system(defuzz="wtaver"):
    """Sugeno: z1 constant 2, z2 linear x1 + 2 x2 + 3; AND prod, OR probor.

    R1: x1 low AND x2 NOT high -> z1;  R2 (weight 0.5): x1 high OR (x2 don't care) -> z2;
    R3: x1 high OR x2 high -> z2."""
    z = Variable("z", (0, 30), (MF("c", "constant", (2,)), MF("lin", "linear", (1, 2, 3))))
    rules = (Rule((1, -2), (1,)), Rule((2, 0), (2,), 0.5, 2), Rule((2, 2), (2,), 1.0, 2))
    return FIS("sg", (ramp_input("x1"), ramp_input("x2")), (z,), rules, type="sugeno", and_method="prod",
               or_method="probor", imp_method="prod", agg_method="sum", defuzz_method=defuzz)


def test_sugeno_hand_computed():
    # (4, 6): x1 low 0.6 / high 0.4, x2 low 0.4 / high 0.6.
    # w1 = 0.6 * (1 - 0.6) = 0.24; w2 = 0.5 * probor(0.4, don't care = 0) = 0.2; w3 = 0.4 + 0.6 - 0.24 = 0.76.
    # z1 = 2, z2 = 4 + 12 + 3 = 19. wtaver = (0.48 + 0.96 * 19) / 1.2 = 15.6, wtsum = 0.48 + 18.24 = 18.72.
    for method in ("exact", "sampled"):
        assert sugeno_system().evaluate((4, 6), method=method)[0] == pytest.approx(15.6, abs=1e-12)
        assert sugeno_system("wtsum").evaluate((4, 6), method=method)[0] == pytest.approx(18.72, abs=1e-12)
    # (12, -3) is clipped to (10, 0): w1 = 0, w2 = 0.5, w3 = 1; z2 uses the clipped inputs: 10 + 0 + 3 = 13
    assert sugeno_system().evaluate((12, -3))[0] == pytest.approx(13.0, abs=1e-12)


def test_and_prod_or_max_mamdani_strengths():
    # AND prod on the AB system at (2, 4): wA = 0.8 * 0.6 = 0.48 (instead of 0.6); wB = max(0.2, 0.4) = 0.4.
    # A cut at 0.48 ends its plateau at 6 - 4*0.48 = 4.08; B cut at 0.4 from 5.6; crossing (5, 0.25).
    vertices = [(0, 0.48), (4.08, 0.48), (5, 0.25), (5.6, 0.4), (10, 0.4)]
    area, moment = poly(vertices)
    assert ab_system(and_method="prod").evaluate((2, 4))[0] == pytest.approx(moment / area, abs=1e-9)


def test_evaluate_by_name_and_errors():
    fis = ab_system()
    assert fis.evaluate({"x2": 4, "x1": 2}) == fis.evaluate((2, 4))
    with pytest.raises(FISError, match="expected 2 input values"):
        fis.evaluate((1,))
    with pytest.raises(FISError, match="no value given"):
        fis.evaluate({"x1": 1})
    with pytest.raises(FISError, match="out of range"):
        FIS("bad", fis.inputs, fis.outputs, (Rule((3, 0), (1,)),))
    with pytest.raises(FISError, match="Sugeno"):
        FIS("bad", fis.inputs, (Variable("z", (0, 1), (MF("c", "constant", (1,)),)),), ())


def test_exact_method_needs_piecewise_linear_max():
    y = Variable("y", (0, 10), (MF("g", "gaussmf", (1, 5)),))
    fis = FIS("g", (ramp_input("x"),), (y,), (Rule((1,), (1,)),))
    with pytest.raises(FISError, match="piecewise-linear"):
        fis.evaluate([2.0])
    ys = np.linspace(0, 10, 101)
    mu = np.minimum(0.8, np.exp(-(ys - 5) ** 2 / 2))
    assert fis.evaluate([2.0], method="sampled")[0] == pytest.approx(float(np.sum(mu * ys) / np.sum(mu)), abs=1e-12)
    with pytest.raises(FISError, match="aggregation max"):
        ab_system(agg_method="sum").evaluate((1, 1))


# ------------------------------------------------------------------------------------------ scikit-fuzzy


def test_against_scikit_fuzzy():
    skf = pytest.importorskip("skfuzzy")
    from skfuzzy import control as ctrl

    grid = np.linspace(0, 10, 101)
    x1, x2 = ctrl.Antecedent(grid, "x1"), ctrl.Antecedent(grid, "x2")
    y = ctrl.Consequent(grid, "y")
    for v in (x1, x2):
        v["low"] = skf.trimf(grid, [0, 0, 10])
        v["high"] = skf.trimf(grid, [0, 10, 10])
    y["A"] = skf.trapmf(grid, [0, 0, 2, 6])
    y["B"] = skf.trapmf(grid, [4, 8, 10, 10])
    y.defuzzify_method = "centroid"
    sim = ctrl.ControlSystemSimulation(ctrl.ControlSystem([
        ctrl.Rule(x1["low"] & x2["low"], y["A"]), ctrl.Rule(x1["high"] | x2["high"], y["B"])]), cache=False)
    rng = np.random.default_rng(7)
    fis = ab_system()
    for _ in range(40):
        # inputs on a 0.25 grid: every kink of the aggregate (cuts at multiples of 0.025 and the crossings they
        # imply) then lies on skfuzzy's 0.1 grid or among the cut points it inserts, so its trapezoid-rule
        # centroid is exact for this piecewise-linear set
        a, b = (float(v) for v in rng.integers(0, 41, 2) / 4)
        sim.input["x1"], sim.input["x2"] = a, b
        sim.compute()
        ref = float(sim.output["y"])
        assert fis.evaluate((a, b))[0] == pytest.approx(ref, abs=1e-9)
        # MATLAB's sampled centroid sum(mu y)/sum(mu) weighs the end samples fully where the trapezoid rule
        # halves them: the two differ by less than one grid step (0.1)
        assert fis.evaluate((a, b), method="sampled")[0] == pytest.approx(ref, abs=0.1)
