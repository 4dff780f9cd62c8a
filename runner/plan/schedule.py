"""The run's schedule of major steps, computed a window at a time: never for the whole run.

The scheduler counts integer ticks of the plan's common time base. A major step happens at the start and stop
ticks, at every fixed step, at every hit of a discrete rate group (its offset plus a multiple of its period) and
at every log tick; each step carries a hit mask (bit g: group g hits) and a log flag. ``window`` returns the next
ticks from a given one, so that the engine holds at most one window (and a 10^9-step run starts at once and runs
in constant memory); ``patterns`` finds the hit patterns the step code is generated for from one period of the
whole pattern (the least common multiple of every period), not from the run.
"""
from __future__ import annotations

import math
from typing import Iterator

import numpy as np

MAX_PATTERN_TICKS = 2_000_000     # a hyperperiod longer than this is scanned window by window instead


def _progression(first: int, period: int, lo: int, hi: int) -> np.ndarray:
    """The ticks first + j * period (j >= 0) within [lo, hi]."""
    start = first + max(0, -(-(lo - first) // period)) * period
    if start > hi:
        return np.zeros(0, dtype=np.int64)
    return np.arange(start, hi + 1, period, dtype=np.int64)


class Schedule:
    """The major steps of one run (fixed step, or the forced ticks of a variable-step run)."""

    def __init__(self, plan):
        sv, base = plan.solver, plan.base
        self.k0 = int(sv.start / base)
        self.k1 = int(sv.stop / base)
        self.num, self.den = base.numerator, base.denominator
        self.step = None if sv.table.adaptive else int(sv.step / base)
        self.groups = []
        for g in plan.groups:
            p, off = int(g.period / base), int(g.offset / base)
            self.groups.append((off + max(0, -(-(self.k0 - off) // p)) * p, p))    # (first hit >= k0, period)
        self.log_every = int(sv.log_interval / base) if sv.log_interval else None
        periods = [p for p in [self.step, self.log_every] + [p for _, p in self.groups] if p]
        self.min_period = min(periods) if periods else None
        self.hyperperiod = math.lcm(*periods) if periods else None

    def window(self, k_from: int, max_ticks: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(ticks, times in s, hit masks, log flags) of the first ``max_ticks`` ticks from ``k_from`` on."""
        span = self.min_period * max_ticks if self.min_period else self.k1 - k_from
        k_to = min(self.k1, k_from + span)
        parts = [np.array([k for k in (self.k0, self.k1) if k_from <= k <= k_to], dtype=np.int64)]
        if self.step:
            parts.append(_progression(self.k0, self.step, k_from, k_to))
        group_ticks = [_progression(first, p, k_from, k_to) for first, p in self.groups]
        log_ticks = _progression(self.k0, self.log_every, k_from, k_to) if self.log_every else None
        ticks = np.unique(np.concatenate(parts + group_ticks + ([log_ticks] if log_ticks is not None else []))
                          )[:max_ticks]
        end = ticks[-1]
        masks = np.zeros(len(ticks), dtype=np.int64)
        for bit, gt in enumerate(group_ticks):
            masks[np.searchsorted(ticks, gt[gt <= end])] |= 1 << bit
        if log_ticks is None:
            logmask = np.ones(len(ticks), dtype=bool)
        else:
            logmask = np.zeros(len(ticks), dtype=bool)
            logmask[np.searchsorted(ticks, log_ticks[log_ticks <= end])] = True
        if int(end) * self.num < 2 ** 53:
            times = (ticks.astype(np.float64) * self.num) / self.den    # correctly rounded k*num/den
        else:
            times = np.array([int(k) * self.num / self.den for k in ticks])
        return ticks, times, masks, logmask

    def windows(self, size: int) -> Iterator[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, bool]]:
        """Consecutive windows that overlap by one tick (a window's last tick is the next one's first, so that
        the step from it can be taken); the flag says whether the window ends the run."""
        k = self.k0
        while True:
            ticks, times, masks, logmask = self.window(k, size)
            final = int(ticks[-1]) == self.k1
            yield ticks, times, masks, logmask, final
            if final:
                return
            k = int(ticks[-1])

    def patterns(self) -> list[int]:
        """Every key 2 * mask + log flag that occurs in the run, from one hyperperiod after the start and one
        before the stop (the pattern repeats with the hyperperiod in between)."""
        keys: set[int] = set()
        spans = []
        if self.hyperperiod and self.hyperperiod // self.min_period <= MAX_PATTERN_TICKS:
            spans = [(self.k0, min(self.k1, self.k0 + self.hyperperiod)),
                     (max(self.k0, self.k1 - self.hyperperiod), self.k1)]
        else:
            spans = [(self.k0, self.k1)]                      # scanned a window at a time
        for lo, hi in spans:
            k = lo
            while True:
                ticks, _t, masks, logmask = self.window(k, 1 << 16)
                inside = ticks <= hi
                keys.update((2 * masks[inside] + logmask[inside]).tolist())
                if int(ticks[-1]) >= hi:
                    break
                k = int(ticks[-1]) + 1
        return sorted(keys)


class Cursor:
    """The forced ticks of a variable-step run, read a window at a time: ``t``, ``mask`` and ``log`` of the
    current tick, ``next_t`` of the one after, ``last`` at the stop tick, ``advance()`` to move on."""

    def __init__(self, schedule: Schedule, size: int = 1 << 14):
        self.schedule, self.size = schedule, size
        self._load(schedule.k0)

    def _load(self, k: int) -> None:
        ticks, times, masks, logmask = self.schedule.window(k, self.size)
        self._times, self._masks, self._logs = times.tolist(), masks.tolist(), logmask.tolist()
        self._final = int(ticks[-1]) == self.schedule.k1
        self._end_tick = int(ticks[-1])
        self.i = 0

    @property
    def t(self) -> float:
        return self._times[self.i]

    @property
    def mask(self) -> int:
        return self._masks[self.i]

    @property
    def log(self) -> bool:
        return self._logs[self.i]

    @property
    def last(self) -> bool:
        return self._final and self.i == len(self._times) - 1

    @property
    def next_t(self) -> float:
        return self._times[self.i + 1]

    def advance(self) -> None:
        self.i += 1
        if not self._final and self.i == len(self._times) - 1:
            self._load(self._end_tick)        # the window's last tick is the next window's first
