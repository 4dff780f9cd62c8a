"""The independent check of a linearization: the frequency response measured by simulating the diagram itself.

The diagram is run by the engine (not by the analysis evaluator) with an excitation added to one signal: a
sum of sines on the bins of an N-sample window of period T (a periodic multisine, Schroeder phases, held over
each period T as the discrete linearization assumes). After one window of settling, the logged signals'
Fourier coefficients at those bins over the next windows give the response at each frequency, free of
leakage. Signals to be opened are held from the excitation's start at the value they carry then, exactly as
the linearization holds them at its operating point (the run reaches that point by simulating the closed
diagram up to the start). The loop gain at a break point is measured in closed loop: with d added to the
signal and y what its block produces, L = -Y / (Y + D).
"""
from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np

from quadflow.blocks.core.base import Block, Port, discrete

from ..plan.compiler import compile_diagram
from ..model.diagram import FlatDiagram, LeafBlock, Where, load_diagram
from ..interpreted.engine import Simulation
from .linearize import smoothed
from .signals import AnalysisError, resolve, seconds

_INJECT = "_analysis_inject"
_SOURCE = "_analysis_excitation"


class _Multisine(Block):
    """sum_k a_k sin(w_k (t - t0) + phi_k) from t0 on (0 before), at its discrete sample time."""

    outputs = (Port("out"),)
    default_sample_time = None

    def __init__(self, name, period, w, a, phi, t0):
        super().__init__(name)
        self.sample_time = discrete(period)
        self._w, self._a, self._phi, self._t0 = np.asarray(w), np.asarray(a), np.asarray(phi), float(t0)

    def output(self, t):
        if t < self._t0 - 1e-12:
            return 0.0
        return float(np.sum(self._a * np.sin(self._w * (t - self._t0) + self._phi)))


class _Inject(Block):
    """out = in + d on the chosen components (in any shape)."""

    default_sample_time = None

    def __init__(self, name, shape, components):
        super().__init__(name)
        self.inputs = (Port("in", shape="any"), Port("d"))
        self.outputs = (Port("out", shape="any"),)
        self._shape, self._comps = tuple(shape), list(components)

    def output_shapes(self, input_shapes):
        return [self._shape]

    def output(self, t, u, d):
        if self._shape == ():
            return u + d
        v = np.array(u, dtype=float).reshape(-1)
        v[self._comps] += d
        return v.reshape(self._shape)


class _TrackHold(Block):
    """Passes its input until t0, then holds the value it had at t0 (a loop opened at the operating point)."""

    default_sample_time = None

    def __init__(self, name, t0):
        super().__init__(name)
        self.inputs = (Port("in", shape="any"),)
        self.outputs = (Port("out", shape="any"),)
        self._t0 = float(t0)

    def start(self):
        self._held = None

    def output(self, t, u):
        return u if self._held is None else self._held

    def update(self, t, u):
        if self._held is None and t >= self._t0 - 1e-12:
            self._held = copy.deepcopy(u)


@dataclass
class SweptSine:
    """Measured responses: ``frequencies`` (rad/s), ``excitation`` D and ``responses`` {signal: Y} (complex)."""

    frequencies: np.ndarray
    excitation: np.ndarray
    responses: dict

    def ratio(self, signal: str) -> np.ndarray:
        """Y / D: the closed-loop response from the excitation to ``signal``."""
        return self.responses[signal] / self.excitation

    def loop_gain(self, signal: str) -> np.ndarray:
        """L = -Y / (Y + D) for the signal the excitation was added to (its block's own output)."""
        y = self.responses[signal]
        return -y / (y + self.excitation)


def _redirect(flat: FlatDiagram, src: tuple, new: tuple, skip: set) -> None:
    for dst, (s, w) in list(flat.drivers.items()):
        if s == src and dst[0] not in skip:
            flat.drivers[dst] = (new, w)


def swept_sine(diagram: str | Path, inject: str, measure: list[str], frequencies, period: Any,
               amplitude: float, start: Any, windows: int = 1, samples: int = 1024, settle: int = 1, open=(),
               overrides: dict[str, str] | None = None, quantizers_as_gain: bool = True) -> SweptSine:
    """Measure the responses of ``measure`` to a multisine added to ``inject`` (module doc).

    ``frequencies`` (rad/s) are moved to the nearest bins of the ``samples``-long window of ``period`` s
    (duplicates dropped; each must lie strictly between 0 and Nyquist); ``amplitude`` is the excitation's peak
    bound (each sine gets amplitude / sqrt(count)); the excitation starts at ``start`` s and the run lasts one
    ``settle`` windows of settling plus ``windows``
    measured windows, run twice (with and without the excitation: their difference has no transient of the
    start, nor drift of an opened loop). ``open``: signals held from ``start`` on."""
    flat = load_diagram(diagram, overrides)
    if quantizers_as_gain:
        smoothed(flat)
    plan0 = compile_diagram(copy.copy(flat))
    ts = seconds(period, "period")
    t0 = seconds(start, "start")
    window = samples * ts
    bins = sorted({max(1, int(round(float(w) * float(window) / (2 * math.pi)))) for w in np.atleast_1d(frequencies)})
    bins = [k for k in bins if k < samples // 2]
    if not bins:
        raise AnalysisError("no frequency lies below Nyquist", file=flat.file)
    w = 2 * math.pi * np.array(bins) / float(window)
    count = len(bins)
    phases = -math.pi * np.arange(count) * (np.arange(count) + 1) / count      # Schroeder: low crest factor
    amps = np.full(count, amplitude / math.sqrt(count))
    sig = resolve(plan0, inject, "input")
    src = (plan0.slots[sig.slot].block, plan0.slots[sig.slot].port)
    where = Where(flat.file, None)
    flat.blocks = dict(flat.blocks)
    flat.drivers = dict(flat.drivers)
    hold_of: dict[tuple, str] = {}
    for j, label in enumerate(open):
        s = resolve(plan0, label, "opening")
        osrc = (plan0.slots[s.slot].block, plan0.slots[s.slot].port)
        if osrc in hold_of:
            continue
        name = hold_of[osrc] = f"_analysis_hold{j}"
        flat.blocks[name] = LeafBlock(name, _TrackHold(name, t0), where, {})
        _redirect(flat, osrc, (name, "out"), {name})
        flat.drivers[(name, "in")] = (osrc, where)
    # an opened signal's readers see the held value plus the excitation
    base = (hold_of[src], "out") if src in hold_of else src
    flat.blocks[_SOURCE] = LeafBlock(_SOURCE, _Multisine(_SOURCE, ts, w, amps, phases, t0), where, {})
    flat.blocks[_INJECT] = LeafBlock(_INJECT, _Inject(_INJECT, sig.shape, sig.components), where, {})
    _redirect(flat, base, (_INJECT, "out"), {_INJECT})
    flat.drivers[(_INJECT, "in")] = (base, where)
    flat.drivers[(_INJECT, "d")] = ((_SOURCE, "out"), where)
    labels = list(dict.fromkeys(list(measure)))
    outs = [resolve(plan0, m, "output") for m in labels]
    flat.logs = [(f"{_SOURCE}.out", (_SOURCE, "out"), where)] + \
        [(m, (plan0.slots[o.slot].block, plan0.slots[o.slot].port), where) for m, o in zip(labels, outs)]
    flat.logs = list({lab: (lab, s, wh) for lab, s, wh in flat.logs}.values())
    stop = t0 + (windows + settle) * window
    flat.solver = dict(flat.solver, log_interval=ts, stop=stop)
    flat.plots = []
    first = t0 + settle * window
    runs = []
    for scale in (1.0, 0.0):         # with the excitation, and without: the difference is free of transients
        flat.blocks[_SOURCE].block._a = amps * scale
        res = Simulation(compile_diagram(flat, stop=stop)).run()
        if res.error is not None:
            raise res.error
        idx = np.array([int(round(float((first - Fraction(plan0.solver.start)) / ts))) + n
                        for n in range(windows * samples)])
        times = res.time[idx]
        if np.max(np.abs(times - (float(first) + float(ts) * np.arange(idx.size)))) > 1e-9:
            raise AnalysisError("the log does not fall on the excitation's samples", file=flat.file)
        runs.append({m: np.asarray(res[m][idx], dtype=float).reshape(idx.size, -1)
                     for m in [f"{_SOURCE}.out"] + labels})
    basis = np.exp(-1j * np.outer(w, times - float(t0)))
    d = basis @ runs[0][f"{_SOURCE}.out"][:, 0]
    responses = {}
    for m, o in zip(labels, outs):
        x = runs[0][m][:, list(o.components)[0]] - runs[1][m][:, list(o.components)[0]]
        responses[m] = basis @ x
    return SweptSine(w, d, responses)
