"""A fuzzy inference engine (Mamdani and Sugeno) with MATLAB Fuzzy Logic Toolbox semantics.

A :class:`FIS` holds inputs and outputs (:class:`Variable`: a name, a range ``(lo, hi)`` and membership
functions :class:`MF`) and :class:`Rule` s in MATLAB's index form. ``fis.evaluator(method, points)`` compiles it
once into a callable ``ev(x1, ..., xn) -> (y1, ..., ym)`` on floats; ``fis.evaluate(values)`` is the
convenience form.

Membership functions (MATLAB names and parameter orders): trimf [a b c], trapmf [a b c d], gaussmf [sigma c],
gauss2mf [sigma1 c1 sigma2 c2], gbellmf [a b c], sigmf [a c], dsigmf [a1 c1 a2 c2], psigmf [a1 c1 a2 c2],
zmf [a b], smf [a b], pimf [a b c d]; Sugeno outputs: constant [c] and linear [p1 ... pn c]
(z = p1 x1 + ... + pn xn + c).

Rules: one index per input (1-based MF index; negative = NOT, i.e. 1 - mu; 0 = "don't care", which counts
as 1 under AND and 0 under OR), one index per output (0 = the rule does not act on that output; negative =
the complement of that output MF, Mamdani only), a weight in [0, 1] multiplying the firing strength, and the
connection 1 (AND) or 2 (OR). Methods: AND min|prod, OR max|probor, implication min|prod, aggregation
max|sum|probor, defuzzification centroid|bisector|mom|som|lom (Mamdani) or wtaver|wtsum (Sugeno).

Conventions, applied on every evaluation:

* **Inputs outside their range are clipped to the range** before fuzzification (and a Sugeno linear output
  uses the clipped value). A NaN input raises ValueError; no output is ever NaN.
* **If no rule fires** (all firing strengths are 0), or the aggregated output set is empty (zero area, e.g.
  clipped to nothing inside the range), **the output is the midpoint of its range** (MATLAB's convention).
* ``som`` / ``lom`` are the smallest / largest (signed) output value of maximum membership, as MATLAB's current
  documentation, Octave and scikit-fuzzy define them (old MATLAB releases used the smallest absolute value).
  ``mom`` is the mean of the set of maxima: its length-weighted mean where it has length, else the mean of
  its points.

Two methods for Mamdani systems:

* ``"exact"`` (default): the output MFs must be piecewise linear (trimf, trapmf), the aggregation max, the
  implication min or prod. The aggregated set is then piecewise linear and is handled as such (its
  breakpoints plus the intersections of clipped MFs), so centroid, bisector, mom, som and lom are computed
  exactly (to rounding), not sampled. The centroid with min implication uses max(a, b) = a + b - min(a, b):
  the minima of the output MFs are precomputed, so an evaluation only clips fixed polygons.
  Zero-width pieces (vertical edges of a = b shoulders) carry no area.
* ``"sampled"``: MATLAB's evalfis: the output range is sampled at ``points`` points (linspace, MATLAB's
  default 101), each MF is evaluated there, and the aggregate is defuzzified on that grid (centroid
  sum(mu x) / sum(mu), bisector as MATLAB's defuzz: the first grid point where the running sum reaches half,
  mom/som/lom over the grid points of maximum membership). Works with any MF and method.

Sugeno systems are exact in both methods (a weighted average or sum of the rule outputs).
"""
from __future__ import annotations

import math
from operator import itemgetter, mul
from typing import Callable

from .geometry import (_MAX_SUBSETS, _clip, _combine, _defuzz_pieces, _defuzz_samples, _integrals, _linspace,
                       _probor_seq, _trap_pieces)
from .kernels import KERNEL_MAX_FLOATS, compiled_size, fis_output_centroid, fis_strengths, flatten
from .membership import PIECEWISE_LINEAR, FISError, _compile_mf

#: the evaluation methods (see the module docstring)
METHODS = ("exact", "sampled")

# ------------------------------------------------------------------------------------------------ evaluator


class Evaluator:
    """A FIS compiled for fast evaluation: ``ev(x1, ..., xn)`` returns a tuple with one float per output."""

    def __init__(self, fis, method: str = "exact", points: int = 101):
        if method not in METHODS:
            raise FISError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
        if isinstance(points, bool) or int(points) != points or points < 2:
            raise FISError(f"points must be an integer >= 2, got {points!r}")
        self.fis, self.method, self.points = fis, method, int(points)
        self.input_names = tuple(v.name for v in fis.inputs)
        self.output_names = tuple(v.name for v in fis.outputs)
        self._compile_antecedents(fis)
        self._kernel_outputs = []
        if fis.type == "sugeno":
            self._compile_sugeno(fis)
            self._call = self._eval_sugeno
        elif method == "exact":
            self._compile_exact(fis)
            self._call = self._eval_exact
        else:
            self._compile_sampled(fis)
            self._call = self._eval_sampled
        self.F = flatten(fis, (self._used, self._negate), self._rule_slots, self._kernel_outputs)
        #: True when the whole evaluation is kernels and F is small enough for the compiled engine to run it
        self.is_kernel = len(self._kernel_outputs) == len(fis.outputs) and \
            compiled_size(self.F) <= KERNEL_MAX_FLOATS

    # ------------------------------------------------------------------ compilation
    def _compile_antecedents(self, fis) -> None:
        # mu is a flat list: [1.0, 0.0, <used input MFs>, <complements>]; rules index into it
        used = sorted({(i, abs(k)) for r in fis.rules for i, k in enumerate(r.antecedent) if k})
        negated = sorted({(i, -k) for r in fis.rules for i, k in enumerate(r.antecedent) if k < 0})
        slot = {key: 2 + n for n, key in enumerate(used)}
        nslot = {key: 2 + len(used) + n for n, key in enumerate(negated)}
        self._inputs = tuple(
            (v.range[0], v.range[1], tuple(_compile_mf(v.mfs[k - 1].type, v.mfs[k - 1].params)
                                           for (i2, k) in used if i2 == i))
            for i, v in enumerate(fis.inputs))
        self._negate = tuple(slot[key] for key in negated)
        self._used = used
        self._rule_slots = []
        and_fn = min if fis.and_method == "min" else math.prod
        or_fn = max if fis.or_method == "max" else _probor_seq
        ops, weighted = [], []
        for n, r in enumerate(fis.rules):
            idx = [slot[(i, k)] if k > 0 else nslot[(i, -k)] for i, k in enumerate(r.antecedent) if k]
            neutral = 0 if r.connection == 1 else 1  # 1.0 under AND, 0.0 under OR
            while len(idx) < 2:  # itemgetter then always returns a tuple
                idx.append(neutral)
            ops.append((itemgetter(*idx), and_fn if r.connection == 1 else or_fn))
            self._rule_slots.append((r.connection, r.weight, tuple(idx)))
            if r.weight != 1.0:
                weighted.append((n, r.weight))
        self._rule_ops = tuple(ops)
        self._weighted = tuple(weighted)
        self._nrules = len(fis.rules)

    def _consequent_slots(self, o: int) -> tuple:
        """For output o: the distinct consequent keys (mf index, negated) and the rules using each."""
        keys: dict = {}
        for n, r in enumerate(self.fis.rules):
            k = r.consequent[o]
            if k:
                keys.setdefault((abs(k), k < 0), []).append(n)
        return tuple(keys.items())

    def _rule_getter(self, rules: list) -> Callable:
        idx = list(rules)
        while len(idx) < 2:
            idx.append(self._nrules)  # the 0.0 appended to the strengths
        return itemgetter(*idx)

    def _compile_exact(self, fis) -> None:
        if fis.agg_method != "max":
            raise FISError(f"method 'exact' needs aggregation max (this FIS uses {fis.agg_method}); "
                           f"use method 'sampled'")
        self._outs = []
        for o, v in enumerate(fis.outputs):
            lo, hi = v.range
            slots = self._consequent_slots(o)
            bad = [v.mfs[k - 1].name for (k, _), _ in slots if v.mfs[k - 1].type not in PIECEWISE_LINEAR]
            if bad:
                raise FISError(f"method 'exact' needs piecewise-linear output MFs (trimf, trapmf); output "
                               f"'{v.name}' uses {', '.join(bad)}; use method 'sampled'")
            funcs = []
            for (k, neg), _ in slots:
                m = v.mfs[k - 1]
                F = _trap_pieces(m.type, m.params, lo, hi)
                funcs.append([(x0, x1, 1.0 - y0, 1.0 - y1) for x0, x1, y0, y1 in F] if neg else F)
            getters = tuple(self._rule_getter(rules) for _, rules in slots)
            subsets = None
            if fis.imp_method == "min" and fis.defuzz_method == "centroid":
                subsets = self._subsets(funcs)
            if subsets is not None:
                rules = [list(r) + [self._nrules] * (2 - len(r)) for _, r in slots]
                terms = [(1.0, (j,), pre) for j, pre in subsets[0]] + [(sign, S, pre) for sign, _g, pre, S in
                                                                       subsets[1]]
                self._kernel_outputs.append((0.5 * (lo + hi), rules, terms))
            self._outs.append((getters, tuple(funcs), subsets, 0.5 * (lo + hi)))
        self._outs = tuple(self._outs)

    @staticmethod
    def _subsets(funcs: list):
        """Inclusion-exclusion terms (sign, slots, precomputed pieces of the min of those MFs), or None if too many.

        Each piece carries (x0, x1, y0, y1, area, moment, min y, max y)."""
        terms = []
        stack = [((j,), funcs[j]) for j in range(len(funcs) - 1, -1, -1)]
        while stack:
            S, F = stack.pop()
            pieces = [(x0, x1, y0, y1) for x0, x1, y0, y1 in F if y0 > 0.0 or y1 > 0.0]
            if not pieces:
                continue  # identically 0, and so is every superset
            if len(terms) >= _MAX_SUBSETS:
                return None
            pre = tuple((x0, x1, y0, y1, *_integrals([(x0, x1, y0, y1)]), min(y0, y1), max(y0, y1))
                        for x0, x1, y0, y1 in pieces)
            terms.append((1.0 if len(S) % 2 else -1.0, S, pre))
            for j in range(len(funcs) - 1, S[-1], -1):
                stack.append((S + (j,), _combine(F, funcs[j], take_max=False)))
        singles = tuple((S[0], pre) for sign, S, pre in terms if len(S) == 1)
        multis = tuple((sign, itemgetter(*S), pre, S) for sign, S, pre in terms if len(S) > 1)
        return singles, multis

    def _compile_sampled(self, fis) -> None:
        self._outs = []
        for o, v in enumerate(fis.outputs):
            lo, hi = v.range
            xs = _linspace(lo, hi, self.points)
            slots = self._consequent_slots(o)
            cols = []
            for (k, neg), _ in slots:
                f = _compile_mf(v.mfs[k - 1].type, v.mfs[k - 1].params)
                cols.append(tuple(1.0 - f(x) if neg else f(x) for x in xs))
            if fis.agg_method == "max":
                per = tuple(self._rule_getter(rules) for _, rules in slots)
            else:  # sum/probor do not collapse rules with the same consequent: keep (slot, rule) pairs
                per = tuple((j, n) for j, (_, rules) in enumerate(slots) for n in rules)
            self._outs.append((tuple(xs), tuple(cols), per, 0.5 * (lo + hi)))
        self._outs = tuple(self._outs)

    def _compile_sugeno(self, fis) -> None:
        self._outs = []
        for o, v in enumerate(fis.outputs):
            terms = tuple((n, r.consequent[o] - 1) for n, r in enumerate(fis.rules) if r.consequent[o])
            coefs = tuple((0.0,) * len(fis.inputs) + m.params if m.type == "constant" else m.params
                          for m in v.mfs)
            self._outs.append((terms, coefs, 0.5 * (v.range[0] + v.range[1])))
        self._outs = tuple(self._outs)

    # ------------------------------------------------------------------ evaluation
    def __call__(self, *x: float) -> tuple:
        return self._call(x)

    def _strengths(self, x: tuple) -> tuple:
        if len(x) != len(self._inputs):
            raise ValueError(f"expected {len(self._inputs)} inputs ({', '.join(self.input_names)}), got {len(x)}")
        for k, v in enumerate(x):
            if v != v:
                raise ValueError(f"fuzzy input {self.input_names[k]!r} is NaN")
        return fis_strengths(self.F, tuple(float(v) for v in x))

    def _eval_exact(self, x: tuple) -> tuple:
        s, _ = self._strengths(x)
        prod_imp = self.fis.imp_method == "prod"
        method = self.fis.defuzz_method
        result = []
        for o, (getters, funcs, subsets, mid) in enumerate(self._outs):
            if subsets is not None:
                result.append(fis_output_centroid(self.F, s, o))
                continue
            h = [max(g(s)) for g in getters]
            if not h or max(h) <= 0.0:
                result.append(mid)
                continue
            agg = None
            for hj, F in zip(h, funcs):
                if hj <= 0.0:
                    continue
                G = [(x0, x1, hj * y0, hj * y1) for x0, x1, y0, y1 in F] if prod_imp else _clip(F, hj)
                agg = G if agg is None else _combine(agg, G, take_max=True)
            result.append(_defuzz_pieces(agg, method, mid))
        return tuple(result)

    def _eval_sampled(self, x: tuple) -> tuple:
        s, _ = self._strengths(x)
        imp_min = self.fis.imp_method == "min"
        agg_m = self.fis.agg_method
        method = self.fis.defuzz_method
        result = []
        for xs, cols, per, mid in self._outs:
            if agg_m == "max":
                pairs = [(max(g(s)), col) for g, col in zip(per, cols)]
            else:
                pairs = [(s[n], cols[j]) for j, n in per]
            agg = None
            for hj, col in pairs:
                if hj <= 0.0:
                    continue
                imp = [v if v < hj else hj for v in col] if imp_min else [v * hj for v in col]
                if agg is None:
                    agg = imp
                elif agg_m == "max":
                    agg = list(map(max, agg, imp))
                elif agg_m == "sum":
                    agg = [a + b for a, b in zip(agg, imp)]
                else:
                    agg = [a + b - a * b for a, b in zip(agg, imp)]
            result.append(mid if agg is None else _defuzz_samples(xs, agg, method, mid))
        return tuple(result)

    def _eval_sugeno(self, x: tuple) -> tuple:
        s, xc = self._strengths(x)
        wtaver = self.fis.defuzz_method == "wtaver"
        result = []
        for terms, coefs, mid in self._outs:
            z = [sum(map(mul, c, xc)) + c[-1] for c in coefs]
            den = num = 0.0
            for n, k in terms:
                w = s[n]
                den += w
                num += w * z[k]
            if den <= 0.0:
                result.append(mid)
            else:
                result.append(num / den if wtaver else num)
        return tuple(result)


__all__ = ["Evaluator", "METHODS"]
