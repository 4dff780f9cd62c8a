"""Frequency response of a diagram's feedback loops: loop transfer, margins, closed-loop bandwidth, Bode figures.

A loop is named by the signal where it is broken (``break_at``, e.g. the pitch command of the tracking
controller): the loop transfer is L = -dy/du with u an offset added to that signal and y the value its block
produces while the signal is held (negative-feedback convention, so the closed loop is feedback(L, 1)).
Other loops may be opened at the same time (``open``: an attitude loop is analysed with the position loop
open). The closed-loop response is from ``reference`` (an offset on a signal, usually opened) to ``output``.
Everything numerical comes from python-control: the minimal realization (``minreal``), the gain, phase and
stability margins (``stability_margins`` on the frequency response over a dense grid up to Nyquist: the
polynomial method is unreliable for the 50-state sampled models of the flight loops), the bandwidth and
the Bode plots.
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import control
import numpy as np

from ..plan.compiler import Plan
from .linearize import linearize
from .signals import AnalysisError


@dataclass
class LoopSpec:
    """One loop to analyse (see the module doc)."""

    name: str
    break_at: str
    open: list = field(default_factory=list)
    reference: str | None = None
    output: str | None = None
    set: dict = field(default_factory=dict)      # parameter overrides for this loop (e.g. the mode)

    @classmethod
    def from_dict(cls, name: str, d: dict, file: str | None = None) -> "LoopSpec":
        known = {"break_at", "open", "reference", "output", "set"}
        bad = set(d) - known
        if bad or "break_at" not in d:
            raise AnalysisError(f"loop '{name}': expected break_at (and optionally open, reference, output); "
                                f"{'unknown ' + ', '.join(sorted(bad)) if bad else 'break_at is missing'}", file=file)
        opened = d.get("open") or []
        return cls(name, str(d["break_at"]), [opened] if isinstance(opened, str) else list(opened),
                   d.get("reference"), d.get("output"), {str(k): str(v) for k, v in (d.get("set") or {}).items()})


@dataclass
class LoopResult:
    name: str
    loop: control.StateSpace                 # L, minimal realization
    closed: control.StateSpace | None        # reference -> output, minimal realization
    gain_margin_db: float
    gain_reduction_margin_db: float | None   # a conditionally stable loop's margin below (negative dB)
    phase_margin_deg: float
    phase_crossover: float                   # rad/s (where the gain margin is read)
    gain_crossover: float                    # rad/s (where the phase margin is read)
    stability_margin: float                  # min |1 + L|
    delay_margin: float                      # s
    bandwidth: float | None                  # rad/s, closed loop -3 dB
    stable: bool                             # closed loop (feedback(L, 1)) stable
    max_pole: float                          # largest |z| (discrete) or largest real part (continuous)

    def summary(self) -> dict:
        def num(v):
            return None if v is None or not math.isfinite(v) else round(float(v), 6)
        return {"loop": self.name, "gain_margin_db": num(self.gain_margin_db),
                "gain_reduction_margin_db": num(self.gain_reduction_margin_db),
                "phase_margin_deg": num(self.phase_margin_deg), "gain_crossover_rad_s": num(self.gain_crossover),
                "phase_crossover_rad_s": num(self.phase_crossover), "stability_margin": num(self.stability_margin),
                "delay_margin_s": num(self.delay_margin), "bandwidth_rad_s": num(self.bandwidth),
                "bandwidth_hz": num(self.bandwidth / (2 * math.pi)) if self.bandwidth else None,
                "closed_loop_stable": self.stable, "max_closed_loop_pole": num(self.max_pole)}


def frequency_grid(sys, points: int = 3000, low: float | None = None) -> np.ndarray:
    """Log-spaced rad/s from ``low`` (default 0.01 rad/s) to Nyquist (discrete) or 1000 rad/s (continuous)."""
    high = math.pi / sys.dt if sys.dt else 1e3
    return np.logspace(math.log10(low or 1e-2), math.log10(high * (1 - 1e-9)), points)


def _minreal(sys):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            return control.minreal(sys, verbose=False)
        except (TypeError, ValueError, np.linalg.LinAlgError):
            return sys


def margins(L, omega: np.ndarray | None = None) -> dict:
    """Margins of L (SISO): the gain margin (dB) above the loop gain and, for a conditionally stable loop, the
    gain-reduction margin below it (negative dB, from a -180 deg crossing where |L| > 1), the smallest phase
    margin (deg), their frequencies, the stability margin min |1 + L| and the delay margin (s)."""
    if L.ninputs != 1 or L.noutputs != 1:
        raise AnalysisError("margins need a single-input single-output loop")
    w = frequency_grid(L) if omega is None else omega
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gms, pms, sms, wpcs, wgcs, wmss = control.stability_margins(control.frd(L, w), returnall=True)
    gms, pms, wpcs, wgcs = (np.atleast_1d(np.asarray(a, dtype=float)) for a in (gms, pms, wpcs, wgcs))
    up = [(g, f) for g, f in zip(gms, wpcs) if g > 1]
    down = [(g, f) for g, f in zip(gms, wpcs) if 0 < g < 1]
    gm, wpc = min(up) if up else (math.inf, math.nan)
    gm_low, wpc_low = max(down) if down else (0.0, math.nan)
    if pms.size:
        k = int(np.argmin(pms))
        pm, wgc = float(pms[k]), float(wgcs[k])
    else:
        pm, wgc = math.inf, math.nan
    sm = float(np.min(np.atleast_1d(sms))) if np.size(sms) else math.nan
    delay = math.radians(pm) / wgc if math.isfinite(pm) and wgc > 0 else math.inf
    return {"gm_db": 20 * math.log10(gm) if math.isfinite(gm) else math.inf, "wpc": float(wpc),
            "gm_low_db": 20 * math.log10(gm_low) if gm_low > 0 else None, "wpc_low": float(wpc_low),
            "pm_deg": pm, "wgc": wgc, "sm": sm, "delay": delay}


MARGINAL = 1e-6   #: |z| - 1 (per sample) or Re s (1/s) tolerated: the integrators of loops left open

#: The least ts |lambda| of a sampled loop analysis (|lambda| the diagram's fastest continuous mode at the
#: operating point): a pole within MARGINAL of the unit circle per sample counts as stable, i.e. an unstable
#: mode slower than MARGINAL / ts (1/s) is not seen; at ts |lambda| >= 100 MARGINAL that blind band is at most
#: 1 % of the fastest mode (a loop at ts = 1e-17 s was called stable with PM 6 deg for K = 10, unstable).
LOOP_RESOLUTION = (100 * MARGINAL, f"a closed-loop pole within {MARGINAL:g} of the unit circle per sample counts "
                                   f"as stable, so unstable modes slower than {MARGINAL:g} / ts would be called "
                                   f"stable")


def closed_loop_stable(L) -> tuple[bool, float]:
    """Is feedback(L, 1) stable? And its largest pole (|z| for discrete, real part for continuous).

    Poles on the stability boundary to within MARGINAL count as stable: a loop opened elsewhere leaves pure
    integrators (the position of a hovering vehicle whose position loop is open) that no gain of this loop
    moves, and rounding puts them a hair either side of the boundary. Gains that destabilise the loop move
    poles far outside."""
    poles = control.feedback(L, 1).poles()
    if L.dt:
        worst = float(np.max(np.abs(poles))) if poles.size else 0.0
        return worst < 1.0 + MARGINAL, worst
    worst = float(np.max(poles.real)) if poles.size else -math.inf
    return worst < MARGINAL, worst


def bandwidth(T) -> float | None:
    """The -3 dB bandwidth (rad/s) of a closed-loop SISO response: python-control's for a continuous model;
    for a sampled one (which control.bandwidth does not handle) the first frequency of the dense grid where
    |T| falls 3 dB below its low-frequency value, interpolated in log frequency. None when it never does."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if not T.dt:
            try:
                bw = float(control.bandwidth(T))
                return bw if math.isfinite(bw) else None
            except (ValueError, TypeError, np.linalg.LinAlgError):
                return None
        w = frequency_grid(T, 4000, 1e-3)
        mag = 20 * np.log10(np.maximum(np.abs(np.ravel(control.frequency_response(T, w).complex)), 1e-300))
    below = np.nonzero(mag < mag[0] - 3.0)[0]
    if not below.size:
        return None
    i = int(below[0])
    if i == 0:
        return float(w[0])
    x0, x1 = math.log(w[i - 1]), math.log(w[i])
    y0, y1, target = mag[i - 1], mag[i], mag[0] - 3.0
    return float(math.exp(x0 + (target - y0) * (x1 - x0) / (y1 - y0)))


def analyse_loop(plan: Plan, spec: LoopSpec, at: Any = None, ts: Any = None) -> LoopResult:
    """Linearize the loop and its closed-loop response at ``at`` and read margins, bandwidth and stability.

    Stability is judged on the full linearization closed (see :func:`closed_loop_stable`)."""
    opened = [spec.break_at] + [s for s in spec.open if s != spec.break_at]
    res = LOOP_RESOLUTION
    L_full = -linearize(plan, [spec.break_at], [spec.break_at], at=at, ts=ts, openings=opened, resolution=res)
    stable, worst = closed_loop_stable(L_full)
    L = _minreal(L_full)
    mg = margins(L)
    T = None
    bw = None
    if spec.reference and spec.output:
        T = _minreal(linearize(plan, [spec.reference], [spec.output], at=at, ts=ts, openings=spec.open,
                               resolution=res))
        bw = bandwidth(T)
    return LoopResult(spec.name, L, T, mg["gm_db"], mg["gm_low_db"], mg["pm_deg"], mg["wpc"], mg["wgc"], mg["sm"], mg["delay"],
                      bw, stable, worst)


def bode_figure(results: list[LoopResult], path: str | Path, title: str = "", closed: bool = True) -> Path:
    """Bode plots of the loop transfers (and closed loops) with their margins marked, written as PNG."""
    from ..results.plots import file_figure          # drawn outside pyplot: the user's backend stays as it was
    fig = file_figure((8, 6.5))
    ax_m, ax_p = fig.subplots(2, 1, sharex=True)
    for n, r in enumerate(results):
        w = frequency_grid(r.loop, 1500, 0.1)
        for sys, style, label in ((r.loop, "-", f"{r.name}: L"),
                                  (r.closed, "--", f"{r.name}: closed loop") if closed and r.closed else (None,) * 3):
            if sys is None:
                continue
            resp = control.frequency_response(sys, w)
            mag = np.abs(np.ravel(resp.complex))
            ph = np.degrees(np.unwrap(np.angle(np.ravel(resp.complex))))
            line, = ax_m.semilogx(w, 20 * np.log10(np.maximum(mag, 1e-300)), style, label=label)
            if style == "-" and math.isfinite(r.gain_crossover):   # the branch with the crossover's phase in (-360, 0]
                ph = ph - 360 * math.ceil(np.interp(r.gain_crossover, w, ph) / 360)
            ax_p.semilogx(w, ph, style, color=line.get_color())
        if math.isfinite(r.gain_crossover):
            ax_p.axvline(r.gain_crossover, color="0.6", lw=0.6)
            ax_p.annotate(f"PM {r.phase_margin_deg:.1f} deg", (r.gain_crossover, -180), fontsize=7,
                          xytext=(4, 8 + 11 * n), textcoords="offset points")
        if math.isfinite(r.phase_crossover) and math.isfinite(r.gain_margin_db):
            ax_m.annotate(f"GM {r.gain_margin_db:.1f} dB", (r.phase_crossover, -r.gain_margin_db), fontsize=7,
                          xytext=(4, -12 - 10 * n), textcoords="offset points")
    ax_m.axhline(0, color="k", lw=0.6)
    ax_p.axhline(-180, color="k", lw=0.6)
    nyq = [math.pi / r.loop.dt for r in results if r.loop.dt]
    for a in (ax_m, ax_p):
        for n in set(nyq):
            a.axvline(n, color="r", lw=0.6, ls=":")
        a.grid(True, which="both", alpha=0.3)
    ax_m.set_ylabel("magnitude (dB)")
    ax_p.set_ylabel("phase (deg)")
    ax_p.set_xlabel("frequency (rad/s)" + ("; red: Nyquist" if nyq else ""))
    ax_m.legend(fontsize=8)
    if title:
        ax_m.set_title(title, fontsize=10)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    return path
