"""Piecewise-linear geometry of fuzzy sets: clipping, max-combination, integrals, bisector and maxima, and the
defuzzification of a piecewise-linear or sampled aggregate (used by the exact and sampled evaluators)."""
from __future__ import annotations

import math
from operator import mul

# ------------------------------------------------------------------------------- piecewise-linear geometry
# A piecewise-linear function on [lo, hi] is a list of pieces (x0, x1, y0, y1), contiguous, x0 < x1, linear
# between the one-sided limits y0 = f(x0+) and y1 = f(x1-); jumps sit between pieces.


def _trap_pieces(kind: str, p: tuple, lo: float, hi: float) -> list:
    """The pieces of a trimf/trapmf on [lo, hi], with exact vertex values (MATLAB's definitions)."""
    a, b, c, d = (p[0], p[1], p[1], p[2]) if kind == "trimf" else p
    cuts = {lo, hi}
    cuts.update(v for v in (a, b, c, d) if lo < v < hi)
    if b > c and b > a and d > c:  # rise and fall cross below 1
        xs = (a * (d - c) + d * (b - a)) / ((d - c) + (b - a))
        if lo < xs < hi:
            cuts.add(xs)
    xs_sorted = sorted(cuts)

    def rise(x, m):  # one-sided value at x of the rising side, on the piece whose midpoint is m
        if m <= a:
            return 0.0
        if m >= b:
            return 1.0
        return (x - a) / (b - a)

    def fall(x, m):
        if m <= c:
            return 1.0
        if m >= d:
            return 0.0
        return (d - x) / (d - c)

    out = []
    for x0, x1 in zip(xs_sorted, xs_sorted[1:]):
        m = 0.5 * (x0 + x1)
        if rise(m, m) <= fall(m, m):
            out.append((x0, x1, rise(x0, m), rise(x1, m)))
        else:
            out.append((x0, x1, fall(x0, m), fall(x1, m)))
    return out


def _at(x0: float, x1: float, y0: float, y1: float, x: float) -> float:
    if x == x0:
        return y0
    if x == x1:
        return y1
    return y0 + (y1 - y0) * (x - x0) / (x1 - x0)


def _combine(F: list, G: list, take_max: bool) -> list:
    """The pointwise max (or min) of two piecewise-linear functions on the same [lo, hi], with the crossings."""
    out = []
    i = j = 0
    fx0, fx1, fy0, fy1 = F[0]
    gx0, gx1, gy0, gy1 = G[0]
    x = fx0
    while True:
        xe = fx1 if fx1 < gx1 else gx1
        fa, fb = _at(fx0, fx1, fy0, fy1, x), _at(fx0, fx1, fy0, fy1, xe)
        ga, gb = _at(gx0, gx1, gy0, gy1, x), _at(gx0, gx1, gy0, gy1, xe)
        d0, d1 = fa - ga, fb - gb
        if not take_max:
            d0, d1 = -d0, -d1
        split = False
        if d0 * d1 < 0.0:
            xc = x + (xe - x) * d0 / (d0 - d1)
            if x < xc < xe:
                yc = fa + (fb - fa) * (xc - x) / (xe - x)
                out.append((x, xc, fa if d0 > 0 else ga, yc))
                out.append((xc, xe, yc, fb if d1 > 0 else gb))
                split = True
        if not split:
            out.append((x, xe, fa, fb) if d0 + d1 >= 0.0 else (x, xe, ga, gb))
        if xe == fx1:
            i += 1
            if i == len(F):
                break
            fx0, fx1, fy0, fy1 = F[i]
        if xe == gx1:
            j += 1
            if j == len(G):
                break
            gx0, gx1, gy0, gy1 = G[j]
        x = xe
    return out


def _clip(F: list, h: float) -> list:
    """min(h, F) as pieces."""
    out = []
    for x0, x1, y0, y1 in F:
        if y0 <= h and y1 <= h:
            out.append((x0, x1, y0, y1))
        elif y0 >= h and y1 >= h:
            out.append((x0, x1, h, h))
        else:
            xc = x0 + (h - y0) * (x1 - x0) / (y1 - y0)
            if y0 < h:
                out.append((x0, xc, y0, h))
                out.append((xc, x1, h, h))
            else:
                out.append((x0, xc, h, h))
                out.append((xc, x1, h, y1))
    return out


def _integrals(F: list) -> tuple:
    """(area, first moment) of a piecewise-linear function."""
    A = M = 0.0
    for x0, x1, y0, y1 in F:
        L = x1 - x0
        A += 0.5 * (y0 + y1) * L
        M += L * (y0 * (2.0 * x0 + x1) + y1 * (x0 + 2.0 * x1)) / 6.0
    return A, M


def _bisector(F: list, A: float) -> float:
    """The leftmost x splitting the area of F into two halves."""
    rest = 0.5 * A
    for x0, x1, y0, y1 in F:
        L = x1 - x0
        a = 0.5 * (y0 + y1) * L
        if a <= 0.0:
            continue
        if a >= rest:
            s = (y1 - y0) / L
            # area from x0 to x0 + t is y0 t + s t^2 / 2; the root in the stable form
            den = y0 + math.sqrt(max(y0 * y0 + 2.0 * s * rest, 0.0))
            if not den > 0.0:
                # the products underflowed (levels near the least doubles): the same root, with y0, s and rest
                # divided by the segment's peak (the root does not change when all three are scaled alike)
                k = max(y0, y1)
                y0, s, rest = y0 / k, s / k, rest / k
                den = y0 + math.sqrt(max(y0 * y0 + 2.0 * s * rest, 0.0))
            t = 2.0 * rest / den
            return min(x0 + t, x1)
        rest -= a
    return F[-1][1]


def _maxima(F: list, method: str, mid: float) -> float:
    """mom, som or lom of a piecewise-linear function (mid if it is 0 everywhere)."""
    ymax = max(max(y0, y1) for _, _, y0, y1 in F)
    if ymax <= 0.0:
        return mid
    tol = 1e-12 * ymax
    spans, points = [], []
    for x0, x1, y0, y1 in F:
        top0, top1 = ymax - y0 <= tol, ymax - y1 <= tol
        if top0 and top1:
            spans.append((x0, x1))
        elif top0:
            points.append(x0)
        elif top1:
            points.append(x1)
    xs = [x for s in spans for x in s] + points
    if method == "som":
        return min(xs)
    if method == "lom":
        return max(xs)
    length = sum(x1 - x0 for x0, x1 in spans)
    if length > 0.0:
        return sum((x1 - x0) * 0.5 * (x0 + x1) for x0, x1 in spans) / length
    pts = sorted(set(points))
    return sum(pts) / len(pts)


def _linspace(lo: float, hi: float, n: int) -> list:
    step = (hi - lo) / (n - 1)
    xs = [lo + k * step for k in range(n)]
    xs[-1] = hi
    return xs


def _probor_seq(vals) -> float:
    r = 0.0
    for v in vals:
        r = r + v - r * v
    return r


_MAX_SUBSETS = 256


def _defuzz_pieces(F: list | None, method: str, mid: float) -> float:
    if F is None:
        return mid
    if method in ("centroid", "bisector"):
        A, M = _integrals(F)
        if A <= 1e-300:
            return mid
        return M / A if method == "centroid" else _bisector(F, A)
    return _maxima(F, method, mid)


def _defuzz_samples(xs: tuple, mu: list, method: str, mid: float) -> float:
    """MATLAB's defuzz on a grid."""
    if method == "centroid":
        total = sum(mu)
        return sum(map(mul, mu, xs)) / total if total > 0.0 else mid
    if method == "bisector":
        total = sum(mu)
        if total <= 0.0:
            return mid
        run = 0.0
        for x, m in zip(xs, mu):
            run += m
            if run >= 0.5 * total:
                return x
        return xs[-1]
    top = max(mu)
    if top <= 0.0:
        return mid
    at = [x for x, m in zip(xs, mu) if m == top]
    if method == "som":
        return at[0]
    if method == "lom":
        return at[-1]
    return sum(at) / len(at)
