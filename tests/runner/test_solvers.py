"""Every solver of runner/plan/solvers.py against references that are not the code under test.

1. The Butcher tables against the order conditions of Runge-Kutta theory, in exact rational arithmetic: the
   row sums c_i = sum_j a_ij; order 1-4 written out (Hairer, Norsett, Wanner, *Solving ODEs I*, Table II.2.1);
   every order (5 and 6 too) from the rooted trees: for a tree t, sum_i b_i Phi_i(t) = 1 / gamma(t). Each
   method meets exactly its textbook order (all conditions of that order, not all of the next one), and an
   embedded pair's b_hat = b - b_err exactly the lower order that the step-size control uses
   (``ButcherTable.order``; the engines' exponent is -1 / (order + 1)).
2. The observed order through the real engine, in both tiers: y' = -y + sin t, y(0) = 1, whose solution is
   y = (sin t - cos t) / 2 + 3/2 e^(-t); the error at t = 3 for h = 1/10, 1/20, 1/40 must fall by 2^p per
   halving (log2 ratio within +-0.3 of p). The embedded pairs are run on the same fixed steps (``step`` makes
   every multiple of h a forced time the step lands on, ``initial_step: h`` and a tolerance of 1000 accept every
   step). The two tiers must log the same times and values bit for bit.
3. The embedded pairs' step-size control against scipy.integrate's RK45 (Dormand-Prince 5(4), the same
   coefficients as dopri5) and RK23 (Bogacki-Shampine 3(2), as bs23) on a damped mass-spring
   x'' = -4 x - 0.4 x', x(0) = 1, x'(0) = 0, over 10 s at the same rtol, atol, first step and max step. Both use
   the same error norm (the RMS over the states of the error estimate / (atol + rtol max(|y|, |y_new|))), the
   same exponent -1/(q+1) with the safety factor 0.9 and the same shrink after a rejection,
   max(0.2, 0.9 err^(-1/(q+1))). They differ in (read from runner/interpreted/engine.py, runner/compiled/cloops.py and scipy's
   scipy/integrate/_ivp/rk.py):
     - growth after an accepted step: quadflow clamps it at 5x, scipy at 10x (only matters while the step
       grows from a small first step);
     - scipy does not let the step grow in the step right after a rejection (factor = min(1, factor));
       quadflow does;
     - acceptance: quadflow err <= 1, scipy err < 1; quadflow accepts any step below 1e-14 max(1, |t|), where
       scipy fails with "step size too small" (neither happens here);
     - the first step: scipy estimates one (Hairer's algorithm) unless given; both get the same first_step
       here (quadflow's default, span * 1e-4, is given explicitly);
     - quadflow recomputes stage 1 (dopri5 and bs23 are FSAL; scipy reuses f(t_new, y_new)): same values.
   So the accepted steps may differ by a few and the rejected steps by a few (the band below); the error at the
   end must be within the tolerance-scaled bound and close to scipy's.
   The step counts are not in Results (Results.extra holds only the engine tier; run.json has no counts): they
   are the Simulation's ``steps`` and ``rejected`` (runner/interpreted/engine.py, runner/compiled/ctier.py, the C loop's m->steps
   and m->rejected). The cases reject steps, and the tiers must agree on the times, the states, the accepted
   and the rejected steps.
"""
from __future__ import annotations

import math
from fractions import Fraction as F
from functools import lru_cache

import numpy as np
import pytest
import yaml

import quadflow
from quadflow.runner.compiled import ccompile
from quadflow.runner.api import compile, make_simulation
from quadflow.runner.plan.solvers import ALIASES, SOLVERS, get_solver

HAVE_CC = ccompile.find_compiler() is not None
TIERS = ["interpreted", "compiled"] if HAVE_CC else ["interpreted"]

# the textbook order of each method's propagated solution, and of the embedded pairs' error-control solution
ORDER = {"euler": 1, "heun": 2, "midpoint": 2, "ralston": 2, "rk3": 3, "rk4": 4, "rk38": 4, "bs23": 3, "dopri5": 5}
EMBEDDED = {"bs23": 2, "dopri5": 4}


def test_every_solver_is_covered_here():
    assert set(SOLVERS) == set(ORDER), "a solver was added or removed: give it its textbook order here"
    assert {n for n, t in SOLVERS.items() if t.adaptive} == set(EMBEDDED)
    assert get_solver("ode45") is SOLVERS["dopri5"] and get_solver("ode23") is SOLVERS["bs23"]
    assert set(ALIASES.values()) <= set(SOLVERS)


# ------------------------------------------------------------------------------------------ order conditions
def matrix(table):
    s = table.stages
    A = [[F(0)] * s for _ in range(s)]
    for i, row in enumerate(table.a):
        assert len(row) <= i, f"{table.name}: row {i} of A is not strictly lower-triangular (explicit method)"
        for j, v in enumerate(row):
            A[i][j] = F(v)
    return A


def explicit_conditions(b, A, c, order):
    """The order conditions of orders 1..order (at most 4) written out: (name, lhs, rhs)."""
    s = len(b)
    Ac = [sum(A[i][j] * c[j] for j in range(s)) for i in range(s)]
    Ac2 = [sum(A[i][j] * c[j] ** 2 for j in range(s)) for i in range(s)]
    AAc = [sum(A[i][j] * Ac[j] for j in range(s)) for i in range(s)]
    conds = [("sum b = 1", sum(b), F(1))]
    if order >= 2:
        conds.append(("sum b c = 1/2", sum(b[i] * c[i] for i in range(s)), F(1, 2)))
    if order >= 3:
        conds.append(("sum b c^2 = 1/3", sum(b[i] * c[i] ** 2 for i in range(s)), F(1, 3)))
        conds.append(("sum b a c = 1/6", sum(b[i] * Ac[i] for i in range(s)), F(1, 6)))
    if order >= 4:
        conds.append(("sum b c^3 = 1/4", sum(b[i] * c[i] ** 3 for i in range(s)), F(1, 4)))
        conds.append(("sum b c a c = 1/8", sum(b[i] * c[i] * Ac[i] for i in range(s)), F(1, 8)))
        conds.append(("sum b a c^2 = 1/12", sum(b[i] * Ac2[i] for i in range(s)), F(1, 12)))
        conds.append(("sum b a a c = 1/24", sum(b[i] * AAc[i] for i in range(s)), F(1, 24)))
    return conds


@lru_cache(None)
def trees(n: int) -> tuple:
    """The rooted trees with n vertices, each as the sorted tuple of its root's subtrees."""
    if n == 1:
        return ((),)
    out = set()

    def forests(m, smallest):          # multisets of trees with m vertices in all, in non-decreasing order
        if m == 0:
            yield ()
            return
        for k in range(1, m + 1):
            for t in trees(k):
                if (k, t) < smallest:
                    continue
                for rest in forests(m - k, (k, t)):
                    yield ((k, t),) + rest

    for f in forests(n - 1, (0, ())):
        out.add(tuple(t for _, t in f))
    return tuple(sorted(out))


def size(t) -> int:
    return 1 + sum(size(u) for u in t)


def gamma(t) -> int:
    """The tree's density: gamma(t) = |t| times the product of its subtrees' densities."""
    return size(t) * math.prod(gamma(u) for u in t)


def stage_weights(t, A) -> list:
    """Phi_i(t): the product over the root's subtrees u of sum_j a_ij Phi_j(u) (1 for the one-vertex tree)."""
    s = len(A)
    out = [F(1)] * s
    for u in t:
        pu = stage_weights(u, A)
        inner = [sum(A[i][j] * pu[j] for j in range(s)) for i in range(s)]
        out = [o * v for o, v in zip(out, inner)]
    return out


def tree_conditions(b, A, order):
    """(tree, sum b Phi(t), 1/gamma(t)) for every rooted tree of exactly ``order`` vertices."""
    out = []
    for t in trees(order):
        phi = stage_weights(t, A)
        out.append((t, sum(bi * p for bi, p in zip(b, phi)), F(1, gamma(t))))
    return out


def meets(b, A, order) -> bool:
    return all(lhs == rhs for _, lhs, rhs in tree_conditions(b, A, order))


def test_the_rooted_trees_are_the_known_ones():
    # A000081: 1, 1, 2, 4, 9, 20 rooted trees with 1..6 vertices; the tree conditions of orders 1-4 are the
    # written-out ones (checked on rk4 and on a table of arbitrary numbers, where no condition holds by chance)
    assert [len(trees(n)) for n in range(1, 7)] == [1, 1, 2, 4, 9, 20]
    assert sorted(gamma(t) for t in trees(4)) == [4, 8, 12, 24]
    for A, b in [(matrix(SOLVERS["rk4"]), [F(x) for x in SOLVERS["rk4"].b]),
                 ([[F(0)] * 3, [F(2, 7), 0, 0], [F(-3, 5), F(11, 13), 0]], [F(1, 3), F(5, 17), F(2, 9)])]:
        c = [sum(row) for row in A]
        written = sorted(lhs for _, lhs, _ in explicit_conditions(b, A, c, 4))
        from_trees = sorted(lhs for n in range(1, 5) for _, lhs, _ in tree_conditions(b, A, n))
        assert written == from_trees


@pytest.mark.parametrize("name", list(ORDER))
def test_the_rows_sum_to_c(name):
    table = SOLVERS[name]
    A = matrix(table)
    assert len(table.c) == table.stages and table.c[0] == 0
    for i in range(table.stages):
        assert sum(A[i]) == F(table.c[i]), f"{name}: c_{i + 1} = {table.c[i]} but row {i + 1} of A sums to " \
                                           f"{sum(A[i])}"


@pytest.mark.parametrize("name", list(ORDER))
def test_the_weights_meet_exactly_the_textbook_order(name):
    table = SOLVERS[name]
    A = matrix(table)
    b = [F(x) for x in table.b]
    c = [sum(row) for row in A]        # (the row sums: test_the_rows_sum_to_c checks that they are table.c)
    p = ORDER[name]
    for what, lhs, rhs in explicit_conditions(b, A, c, min(p, 4)):
        assert lhs == rhs, f"{name}: {what} fails ({lhs})"
    for n in range(1, p + 1):
        for t, lhs, rhs in tree_conditions(b, A, n):
            assert lhs == rhs, f"{name}: order-{n} condition of tree {t} fails: {lhs} != {rhs}"
    assert not meets(b, A, p + 1), f"{name}: meets every order-{p + 1} condition (is its order {p}?)"
    if not table.adaptive:
        assert table.order == p


@pytest.mark.parametrize("name", list(EMBEDDED))
def test_the_embedded_solution_has_the_order_the_control_uses(name):
    table = SOLVERS[name]
    A = matrix(table)
    b = [F(x) for x in table.b]
    b_hat = [x - e for x, e in zip(b, table.b_err)]
    q = EMBEDDED[name]
    assert table.order == q, "the step-size control's exponent -1/(order+1) needs the error estimate's order"
    for n in range(1, q + 1):
        assert meets(b_hat, A, n), f"{name}: b_hat misses an order-{n} condition"
    assert not meets(b_hat, A, q + 1), f"{name}: b_hat has order above {q}: the error estimate would be wrong"
    # first same as last: the last stage is at c = 1 and its row is b (the pair's published form)
    assert table.c[-1] == 1 and list(A[-1][:-1]) == b[:-1] and b[-1] == 0


# ----------------------------------------------------------------------- observed order through the engine
ORDER_DIAGRAM = """
diagram: order
solver: {method: METHOD, step: H, initial_step: H, stop: 3, rtol: 1000, atol: 1000}
blocks:
  src: {type: Sine}
  sum: {type: Sum, signs: "+-"}
  y: {type: Integrator, initial: 1}
connections:
  - src.out -> sum.in1
  - y.out -> sum.in2
  - sum.out -> y.in
log: [y.out]
"""
T_END = 3.0
STEPS = ("1/10", "1/20", "1/40")


def y_exact(t):
    return (math.sin(t) - math.cos(t)) / 2 + 1.5 * math.exp(-t)


@pytest.mark.parametrize("name", list(ORDER))
def test_observed_order_in_both_tiers(name):
    p = ORDER[name]
    runs = {}
    for engine in TIERS:
        runs[engine] = []
        for h in STEPS:
            d = yaml.safe_load(ORDER_DIAGRAM.replace("METHOD", name).replace("H", h))
            res = quadflow.simulate(d, engine=engine)
            assert res.extra["engine"]["tier"] == engine
            assert res.time[-1] == T_END and len(res.time) == round(T_END / float(F(h))) + 1
            runs[engine].append(res)
        errs = [abs(r["y.out"][-1] - y_exact(T_END)) for r in runs[engine]]
        rates = [math.log2(errs[k] / errs[k + 1]) for k in range(len(errs) - 1)]
        assert all(abs(r - p) <= 0.3 for r in rates), f"{name} ({engine}): observed orders {rates}, expected {p}" \
                                                      f" (errors {errs})"
    if "compiled" in runs:
        for a, b in zip(runs["interpreted"], runs["compiled"]):
            assert np.array_equal(a.time, b.time) and np.array_equal(a["y.out"], b["y.out"]), \
                f"{name}: the tiers differ"


# --------------------------------------------------------------------- step-size control against scipy
MSD = """
diagram: msd
solver: {method: METHOD, stop: 10, rtol: RTOL, atol: ATOL, initial_step: 0.001, max_step: 1}
blocks:
  acc: {type: Sum, signs: "--"}
  v: {type: Integrator, initial: 0}
  x: {type: Integrator, initial: 1}
  kx: {type: Gain, gain: 4}
  cv: {type: Gain, gain: 0.4}
connections:
  - kx.out -> acc.in1
  - cv.out -> acc.in2
  - acc.out -> v.in
  - v.out -> x.in, cv.in
  - x.out -> kx.in
log: [x.out, v.out]
"""


def msd_exact(t):
    """x(t) of x'' + 0.4 x' + 4 x = 0, x(0) = 1, x'(0) = 0 (underdamped)."""
    wn, z = 2.0, 0.1
    wd = wn * math.sqrt(1 - z * z)
    return math.exp(-z * wn * t) * (math.cos(wd * t) + z * wn / wd * math.sin(wd * t))


def scipy_counts(method, rtol, atol):
    """(accepted, rejected, x(10)) of scipy's RK45 / RK23 on the same problem, first step and max step."""
    from scipy.integrate import RK23, RK45
    cls = RK45 if method == "dopri5" else RK23
    solver = cls(lambda t, y: np.array([y[1], -4.0 * y[0] - 0.4 * y[1]]), 0.0, np.array([1.0, 0.0]), 10.0,
                 rtol=rtol, atol=atol, first_step=0.001, max_step=1.0)
    accepted = 0
    while solver.status == "running":
        solver.step()
        accepted += 1
    assert solver.status == "finished"
    # every attempt costs n_stages evaluations (FSAL: stage 1 is the previous step's last), plus f(t0, y0)
    attempts, rest = divmod(solver.nfev - 1, solver.n_stages)
    assert rest == 0
    return accepted, attempts - accepted, float(solver.y[0])


@pytest.mark.parametrize("method,rtol,atol", [("dopri5", 1e-6, 1e-9), ("dopri5", 1e-8, 1e-10),
                                              ("bs23", 1e-3, 1e-6), ("bs23", 1e-6, 1e-9)])
def test_step_size_control_against_scipy_and_across_tiers(method, rtol, atol):
    d = yaml.safe_load(MSD.replace("METHOD", method).replace("RTOL", repr(rtol)).replace("ATOL", repr(atol)))
    runs = {}
    for engine in TIERS:
        sim = make_simulation(compile(d), engine)
        res = sim.run()
        assert res.status == "completed" and sim.tier == engine
        runs[engine] = (sim, res)
    sim, res = runs["interpreted"]
    acc, rej, x_end = scipy_counts(method, rtol, atol)
    assert rej > 0 and sim.rejected > 0, "the case must reject steps"
    if "compiled" in runs:
        csim, cres = runs["compiled"]
        assert (csim.steps, csim.rejected) == (sim.steps, sim.rejected), "the tiers take different steps"
        assert np.array_equal(res.time, cres.time), "the tiers step at different times"
        for label in ("x.out", "v.out"):
            assert np.array_equal(res[label], cres[label]), label
    # the band: the differences listed in the module's docstring move a few steps either way
    assert abs(sim.steps - acc) <= 2 + 0.02 * acc, (sim.steps, acc)
    assert abs(sim.rejected - rej) <= 3, (sim.rejected, rej)
    assert len(res.time) == sim.steps + 1 and res.time[-1] == 10.0     # every accepted step logged, the stop hit
    # the global error at the end: within a small multiple of the tolerance on this damped problem (scipy's is
    # too), and close to scipy's error (the same method and controller)
    err, err_scipy = abs(res["x.out"][-1] - msd_exact(10.0)), abs(x_end - msd_exact(10.0))
    bound = 3 * (rtol * 1.0 + atol)          # max |x| = 1
    assert err <= bound and err_scipy <= bound, (err, err_scipy, bound)
    assert err <= 1.5 * err_scipy + atol, (err, err_scipy)
