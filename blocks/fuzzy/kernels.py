"""The fuzzy evaluation as kernels (docs/kernels.md): membership functions, rule strengths and the exact
centroid of a Mamdani system with min implication and max aggregation (the paper's supervisor), on a FIS
flattened once into ``F = (D, Z)`` (:func:`flatten`): D one tuple of floats, Z tuples of zeros whose lengths
are the sizes the kernels need at translation time (MF slots, strengths, slots per output, outputs). blocks/fuzzy/inference.py's Evaluator calls
these kernels for the strengths of every method and for the exact centroid, so the compiled engine and the
interpreted one run the same code.

D = header (the counts and the offsets below) + inputs (lo, hi) + used input MFs (input, kind, 4 params) +
negated MF slots + rules (connection, weight, first index, count) + their MF slots + outputs (mid, first
term, term count, first slot, slot count) + consequent slots (first rule, count) + their rules + terms
(sign, first slot, count, first piece, count) + their slots + pieces (x0, x1, y0, y1, area, moment, min y,
max y). Strength index n_rules is 0.0 (a rule list's padding); MF slot 0 is 1.0 and slot 1 is 0.0.
"""
from __future__ import annotations

import math

from quadflow.blocks.core.kernel import kernel

MF_KINDS = ("trimf", "trapmf", "gaussmf", "gauss2mf", "gbellmf", "sigmf", "dsigmf", "psigmf", "smf", "zmf", "pimf")
(N_IN, N_USED, N_NEG, N_RULES, AND_PROD, OR_PROBOR, N_OUT, O_IN, O_USED, O_NEG, O_RULES, O_RIDX, O_OUTS,
 O_SLOTS, O_SLOTRULES, O_TERMS, O_TERMSLOTS, O_PIECES) = range(18)
HEADER = 18

#: The largest flattened FIS (the floats of D plus those of Z) the compiled tier is given. Every working array of
#: the kernels is sized from Z, so no size overflows one; but the C translator's cost grows with the square of
#: F's size (4,000 floats: 7 s and 0.6 GB; 13,000: 4 GB) and the arrays live on the C stack. A larger FIS is
#: evaluated by the same kernels in Python (its block runs interpreted; ``--engine compiled`` names it).
KERNEL_MAX_FLOATS = 4096


def compiled_size(F) -> int:
    """The floats of a flattened FIS, the measure KERNEL_MAX_FLOATS bounds."""
    return len(F[0]) + sum(len(z) for z in F[1])


@kernel
def sig(a, c, x):
    """1 / (1 + exp(-a (x - c))) without overflow."""
    z = a * (x - c)
    if z >= 0.0:
        return 1.0 / (1.0 + math.exp(-z))
    e = math.exp(z)
    return e / (1.0 + e)


@kernel
def smf(a, b, x):
    if a >= b:  # MATLAB: a step at the midpoint
        return 1.0 if x >= (a + b) / 2 else 0.0
    if x <= a:
        return 0.0
    if x >= b:
        return 1.0
    if x <= (a + b) / 2:
        t = (x - a) / (b - a)
        return 2.0 * t * t
    t = (b - x) / (b - a)
    return 1.0 - 2.0 * t * t


@kernel
def zmf(a, b, x):
    if a >= b:
        return 1.0 if x <= (a + b) / 2 else 0.0
    if x <= a:
        return 1.0
    if x >= b:
        return 0.0
    if x <= (a + b) / 2:
        t = (x - a) / (b - a)
        return 1.0 - 2.0 * t * t
    t = (b - x) / (b - a)
    return 2.0 * t * t


@kernel
def gauss(s, c, x):
    d = (x - c) / s
    return math.exp(-0.5 * d * d)


@kernel
def mf_value(kind, a, b, c, d, x):
    """The membership degree at x of MF_KINDS[kind] with MATLAB's parameters (a, b, c, d)."""
    if kind == 0.0:                       # trimf a b c
        if x <= a or x >= c:
            return 1.0 if x == b else 0.0
        if x < b:
            return (x - a) / (b - a)
        if x > b:
            return (c - x) / (c - b)
        return 1.0
    if kind == 1.0:                       # trapmf a b c d
        if x < a or x > d:
            return 0.0
        y1 = 1.0 if x >= b else (x - a) / (b - a)
        y2 = 1.0 if x <= c else (d - x) / (d - c)
        return y1 if y1 < y2 else y2
    if kind == 2.0:                       # gaussmf sigma c
        return gauss(a, b, x)
    if kind == 3.0:                       # gauss2mf s1 c1 s2 c2
        return (gauss(a, b, x) if x < b else 1.0) * (gauss(c, d, x) if x > d else 1.0)
    if kind == 4.0:                       # gbellmf a b c
        t = ((x - c) / a) * ((x - c) / a)
        if t == 0.0:
            return 0.5 if b == 0.0 else (0.0 if b < 0.0 else 1.0)
        if b * math.log(t) > 709.0:
            return 0.0
        return 1.0 / (1.0 + math.pow(t, b))
    if kind == 5.0:                       # sigmf a c
        return sig(a, b, x)
    if kind == 6.0:                       # dsigmf a1 c1 a2 c2
        return abs(sig(a, b, x) - sig(c, d, x))
    if kind == 7.0:                       # psigmf
        return sig(a, b, x) * sig(c, d, x)
    if kind == 8.0:
        return smf(a, b, x)
    if kind == 9.0:
        return zmf(a, b, x)
    return smf(a, b, x) * zmf(c, d, x)    # pimf


@kernel
def fis_strengths(F, x):
    """(the firing strength of every rule, then 0.0; the inputs clipped to their ranges)."""
    return strengths(F[0], F[1], x)


@kernel
def strengths(D, Z, x):
    """fis_strengths on F's parts (passed by reference in C: D is never copied). Every working array is sized
    from Z, the sizes the FIS needs (flatten): no FIS can index past one."""
    n_used = int(D[N_USED])
    n_neg = int(D[N_NEG])
    n_rules = int(D[N_RULES])
    xc = list(x)
    o = int(D[O_IN])
    for i in range(len(x)):
        v = x[i]
        lo = D[o + 2 * i]
        hi = D[o + 2 * i + 1]
        if v < lo:
            v = lo
        elif v > hi:
            v = hi
        xc[i] = v
    mu = [0.0] * len(Z[0])
    mu[0] = 1.0
    mu[1] = 0.0
    o = int(D[O_USED])
    for k in range(n_used):
        e = o + 6 * k
        mu[2 + k] = mf_value(D[e + 1], D[e + 2], D[e + 3], D[e + 4], D[e + 5], xc[int(D[e])])
    o = int(D[O_NEG])
    for k in range(n_neg):
        mu[2 + n_used + k] = 1.0 - mu[int(D[o + k])]
    s = [0.0] * len(Z[1])
    o = int(D[O_RULES])
    oi = int(D[O_RIDX])
    for r in range(n_rules):
        e = o + 4 * r
        first = oi + int(D[e + 2])
        count = int(D[e + 3])
        if D[e] == 1.0:                   # AND
            acc = mu[int(D[first])]
            if D[AND_PROD] != 0.0:
                acc = 1.0 * acc
                for q in range(1, count):
                    acc = acc * mu[int(D[first + q])]
            else:
                for q in range(1, count):
                    acc = min(acc, mu[int(D[first + q])])
        else:                             # OR
            if D[OR_PROBOR] != 0.0:
                acc = 0.0
                for q in range(count):
                    v = mu[int(D[first + q])]
                    acc = acc + v - acc * v
            else:
                acc = mu[int(D[first])]
                for q in range(1, count):
                    acc = max(acc, mu[int(D[first + q])])
        if D[e + 1] != 1.0:
            acc *= D[e + 1]
        s[r] = acc
    s[n_rules] = 0.0
    return (tuple(s), tuple(xc))


@kernel
def clipped_integrals(D, first, count, h):
    """(area, first moment) of min(h, f) for f given as ``count`` pieces from piece ``first``."""
    A = 0.0
    M = 0.0
    o = int(D[O_PIECES])
    for k in range(first, first + count):
        e = o + 8 * k
        x0, x1, y0, y1, a, m, ylo, yhi = D[e], D[e + 1], D[e + 2], D[e + 3], D[e + 4], D[e + 5], D[e + 6], D[e + 7]
        if yhi <= h:
            A += a
            M += m
        elif ylo >= h:
            L = x1 - x0
            A += h * L
            M += 0.5 * h * L * (x0 + x1)
        else:
            xc = x0 + (h - y0) * (x1 - x0) / (y1 - y0)
            L1 = xc - x0
            L2 = x1 - xc
            if y0 < h:  # rising through h: a sloped part on [x0, xc], flat at h on [xc, x1]
                A += 0.5 * (y0 + h) * L1 + h * L2
                M += L1 * (y0 * (2.0 * x0 + xc) + h * (x0 + 2.0 * xc)) / 6.0 + 0.5 * h * L2 * (xc + x1)
            else:
                A += h * L1 + 0.5 * (h + y1) * L2
                M += 0.5 * h * L1 * (x0 + xc) + L2 * (h * (2.0 * xc + x1) + y1 * (xc + 2.0 * x1)) / 6.0
    return (A, M)


@kernel
def fis_output_centroid(F, s, j):
    """Output j's exact centroid from the strengths s (inclusion-exclusion over the clipped output MFs)."""
    return output_centroid(F[0], F[1], s, j)


@kernel
def output_centroid(D, Z, s, j):
    """fis_output_centroid on F's parts (D not copied in C; h sized from Z)."""
    oo = int(D[O_OUTS]) + 5 * j
    mid = D[oo]
    n_slots = int(D[oo + 4])
    h = [0.0] * len(Z[2])
    top = 0.0
    for q in range(n_slots):
        e = int(D[O_SLOTS]) + 2 * (int(D[oo + 3]) + q)
        first = int(D[O_SLOTRULES]) + int(D[e])
        hq = s[int(D[first])]
        for r in range(1, int(D[e + 1])):
            hq = max(hq, s[int(D[first + r])])
        h[q] = hq
        top = hq if q == 0 else max(top, hq)
    if n_slots == 0 or top <= 0.0:
        return mid
    A = 0.0
    M = 0.0
    for k in range(int(D[oo + 2])):
        e = int(D[O_TERMS]) + 5 * (int(D[oo + 1]) + k)
        first = int(D[O_TERMSLOTS]) + int(D[e + 1])
        hs = h[int(D[first])]
        for q in range(1, int(D[e + 2])):
            hs = min(hs, h[int(D[first + q])])
        if hs > 0.0:
            a, m = clipped_integrals(D, int(D[e + 3]), int(D[e + 4]), hs)
            if int(D[e + 2]) == 1:
                A += a
                M += m
            else:
                A += D[e] * a
                M += D[e] * m
    return M / A if A > 1e-300 else mid


@kernel
def fis_exact_centroids(F, x):
    """Every output's exact centroid for the inputs x."""
    s, xc = fis_strengths(F, x)
    y = [0.0] * len(F[1][3])
    for j in range(len(y)):
        y[j] = fis_output_centroid(F, s, j)
    return tuple(y)


def flatten(fis, slot_of, rule_slots, outputs) -> tuple:
    """F for the kernels from an Evaluator's compiled form: ``slot_of`` the used (input, MF) pairs and negated
    ones in MF-slot order, ``rule_slots`` per rule (connection, weight, MF slots), ``outputs`` per output
    (mid, consequent slots as rule lists, terms as (sign, slots, pieces))."""
    used, negated = slot_of
    sections = {k: [] for k in ("in", "used", "neg", "rules", "ridx", "outs", "slots", "slotrules", "terms",
                                "termslots", "pieces")}
    for v in fis.inputs:
        sections["in"] += [v.range[0], v.range[1]]
    for i, k in used:
        m = fis.inputs[i].mfs[k - 1]
        p = list(m.params) + [0.0] * (4 - len(m.params))
        sections["used"] += [float(i), float(MF_KINDS.index(m.type))] + p
    sections["neg"] += [float(j) for j in negated]
    for conn, weight, idx in rule_slots:
        sections["rules"] += [1.0 if conn == 1 else 2.0, weight, float(len(sections["ridx"])), float(len(idx))]
        sections["ridx"] += [float(j) for j in idx]
    max_slots = 1
    for mid, slots, terms in outputs:
        sections["outs"] += [mid, float(len(sections["terms"]) // 5), float(len(terms)),
                             float(len(sections["slots"]) // 2), float(len(slots))]
        max_slots = max(max_slots, len(slots))
        for rules in slots:
            sections["slots"] += [float(len(sections["slotrules"])), float(len(rules))]
            sections["slotrules"] += [float(r) for r in rules]
        for sign, S, pieces in terms:
            sections["terms"] += [sign, float(len(sections["termslots"])), float(len(S)),
                                  float(len(sections["pieces"]) // 8), float(len(pieces))]
            sections["termslots"] += [float(j) for j in S]
            for pc in pieces:
                sections["pieces"] += [float(v) for v in pc]
    order = ("in", "used", "neg", "rules", "ridx", "outs", "slots", "slotrules", "terms", "termslots", "pieces")
    offsets, pos = [], HEADER
    for key in order:
        offsets.append(float(pos))
        pos += len(sections[key])
    header = [float(len(fis.inputs)), float(len(used)), float(len(negated)), float(len(rule_slots)),
              1.0 if fis.and_method == "prod" else 0.0, 1.0 if fis.or_method == "probor" else 0.0,
              float(len(outputs))] + offsets
    D = tuple(header + [v for key in order for v in sections[key]]) + (0.0,)
    Z = ((0.0,) * (2 + len(used) + len(negated)), (0.0,) * (len(rule_slots) + 1), (0.0,) * max_slots,
         (0.0,) * len(outputs))
    return (D, Z)
