"""Signals thinned for display, with their extremes kept.

A series longer than the page's share for it is cut into equal buckets of consecutive samples; each bucket
keeps its lowest and its highest sample, in time order, and the first and last samples are kept too. The line
drawn through them is the min/max envelope of the signal: a single-sample spike is the highest (or lowest)
sample of its bucket, so it is always drawn, whatever the zoom."""
from __future__ import annotations

import numpy as np


def envelope(t: np.ndarray, y: np.ndarray, max_points: int) -> tuple[np.ndarray, np.ndarray]:
    """(t, y) thinned to at most ``max_points`` samples (at least 4) by the min/max of equal buckets; returned
    as given when short enough. NaN samples (a gap) are kept as gaps: a bucket that holds one keeps a NaN."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    n = len(y)
    max_points = max(4, int(max_points))
    if n <= max_points:
        return t, y
    buckets = (max_points - 2) // 2
    size = -(-n // buckets)                      # ceil: every bucket but the last holds ``size`` samples
    buckets = -(-n // size)
    pad = buckets * size - n
    finite = np.isfinite(y)
    lo_v = np.where(finite, y, np.inf)
    hi_v = np.where(finite, y, -np.inf)
    if pad:
        lo_v = np.concatenate([lo_v, np.full(pad, np.inf)])
        hi_v = np.concatenate([hi_v, np.full(pad, -np.inf)])
    base = np.arange(buckets) * size
    lo = np.minimum(base + np.argmin(lo_v.reshape(buckets, size), axis=1), n - 1)
    hi = np.minimum(base + np.argmax(hi_v.reshape(buckets, size), axis=1), n - 1)
    gaps = np.flatnonzero(~finite)
    keep = np.unique(np.concatenate([[0, n - 1], lo, hi, _one_per_bucket(gaps, size)]))
    return t[keep], y[keep]


def _one_per_bucket(idx: np.ndarray, size: int) -> np.ndarray:
    """The first of ``idx`` in each bucket of ``size`` samples (one NaN per bucket keeps a gap visible)."""
    if not len(idx):
        return idx.astype(int)
    _, first = np.unique(idx // size, return_index=True)
    return idx[first]
