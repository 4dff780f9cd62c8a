"""Linearization of a diagram between chosen signals at an operating point, as a python-control StateSpace.

Continuous (``ts=None``): x' = A x + B u, y = C x + D u from the Jacobians of the continuous states'
derivatives and of the outputs. Discrete (``ts=T``): the exact sampled map of the diagram over one period T
(the inputs held over the period, the outputs sampled at its start, as Simulink's linearizer does for a
discrete linearization): every continuous state and every discrete state the blocks keep (unit delays, holds,
discrete filters, the PID blocks' sampled states, the motors' held commands) is a state of the model, so the
diagram's zero-order holds, delays and multi-rate schedule are in A, B, C, D exactly. Jacobians are central
differences (docs/analysis.md explains the step and why a linear diagram comes out exact to rounding).
"""
from __future__ import annotations

import warnings
from fractions import Fraction
from pathlib import Path
from typing import Any, Callable

import control
import numpy as np

from quadflow.blocks.core.errors import QuadflowError
from quadflow.blocks.general.math_ops import Gain

from ..plan.compiler import Plan, compile_diagram
from ..model.diagram import FlatDiagram, LeafBlock, load_diagram
from ..model.yamlio import base_of
from .operating_point import OperatingPoint, PlanEvaluator, hyperperiod, operating_point_at
from .signals import AnalysisError, resolve_all, seconds

#: relative perturbation of the central differences: eps**(1/3) balances truncation (h^2) and rounding (eps/h)
DELTA = float(np.finfo(float).eps) ** (1.0 / 3.0)

#: The least ts |lambda| (the fastest continuous mode's motion in one sample) of a sampled linearization. The
#: sampled map is I + A ts + ...: its Jacobian's rounding error is about eps**(2/3) = 4e-11 absolute, so at
#: ts |lambda| = 1e-8 the model keeps about 3 significant digits of A ts, and at 1e-16 exp(A ts) rounds to I.
MIN_RESOLUTION = 1e-8
RESOLUTION_WHY = ("the sampled model exp(A ts) would keep fewer than 3 significant digits of A ts above the "
                  "Jacobian's rounding, about eps^(2/3) = 4e-11")


# ------------------------------------------------------------------------------------------ the plan
def analysis_plan(diagram: str | Path | FlatDiagram | Plan, overrides: dict[str, str] | None = None,
                  quantizers_as_gain: bool = True) -> Plan:
    """Load and compile a diagram for analysis (quantizers as unit gains, see :func:`smoothed`)."""
    if isinstance(diagram, Plan):
        return diagram
    flat = diagram if isinstance(diagram, FlatDiagram) else load_diagram(diagram, overrides)
    return compile_diagram(smoothed(flat) if quantizers_as_gain else flat)


def smoothed(flat: FlatDiagram) -> FlatDiagram:
    """The diagram with its quantizers linearized as a unit gain (Simulink's default, the large-signal case):
    every Quantizer block becomes a unit Gain at the same rate and the motors' throttle quantizer is switched
    off (``quantum: 0``). Changes ``flat`` in place and returns it."""
    for name, lb in list(flat.blocks.items()):
        kind = lb.block.type_name
        if kind == "Quantizer":
            flat.blocks[name] = LeafBlock(name, Gain(name, gain=1.0, sample_time=lb.block.sample_time),
                                          lb.where, lb.params)
        elif kind == "Motor" and getattr(lb.block, "quantum", 0.0):
            flat.blocks[name] = _rebuilt(lb, quantum=0.0)
    return flat


def _rebuilt(lb: LeafBlock, **changes) -> LeafBlock:
    params = {**lb.params, **changes}
    try:
        block = type(lb.block)(lb.name, base_dir=base_of(lb.where.file), **params)
    except QuadflowError as exc:
        raise exc.located(file=lb.where.file, line=lb.where.line, block=lb.name)
    return LeafBlock(lb.name, block, lb.where, params)


def operating_point(plan: Plan, at: Any = None) -> OperatingPoint:
    """``at``: an OperatingPoint, a trim JSON file, a time (simulation snapshot) or None (the initial state)."""
    if isinstance(at, OperatingPoint):
        return at
    if isinstance(at, Path) or (isinstance(at, str) and (at.endswith(".json") or Path(at).exists())):
        return OperatingPoint.load(at, plan)
    try:
        return operating_point_at(plan, plan.solver.start if at is None else seconds(at, "operating point time"))
    except AnalysisError as exc:
        exc.field = "at"          # (a loops file names its line)
        raise


# ------------------------------------------------------------------------------------------ Jacobians
def central_jacobian(f: Callable[[np.ndarray], np.ndarray], v0: np.ndarray, delta: float = DELTA,
                     rtol: float = 1e-4, shrink: int = 8) -> np.ndarray:
    """df/dv at v0 by central differences.

    Column j starts from the step h = delta * max(|v0_j|, 1) and is checked against the step h/10: when the
    two estimates agree to ``rtol`` the larger step's is kept (least rounding error); otherwise the step
    shrinks tenfold until they do (a state whose natural scale is far below 1, such as a filter's covariance,
    needs a smaller step than a position)."""
    f0 = f(v0)
    cols = []

    def diff(j, h):
        hi, lo = v0.copy(), v0.copy()
        hi[j] += h
        lo[j] -= h
        return (f(hi) - f(lo)) / (hi[j] - lo[j])

    for j in range(v0.size):
        h = delta * max(abs(v0[j]), 1.0)
        d = diff(j, h)
        for _ in range(shrink):
            d2 = diff(j, h / 10)
            scale = max(np.max(np.abs(d)), np.max(np.abs(d2)))
            if not np.all(np.isfinite(d)) or np.max(np.abs(d - d2)) > rtol * scale:
                d, h = d2, h / 10
            else:
                break
        cols.append(d)
    return np.column_stack(cols) if cols else np.zeros((f0.size, 0))


class _Problem:
    """The evaluator at an operating point with the analysis inputs, outputs and openings set up."""

    def __init__(self, plan: Plan, at: Any, inputs, outputs, openings, ts,
                 resolution: tuple[float, str] = (MIN_RESOLUTION, RESOLUTION_WHY)):
        self.plan = plan
        self.inputs = resolve_all(plan, inputs, "input")
        self.outputs = resolve_all(plan, outputs, "output")
        self.openings = resolve_all(plan, openings, "opening")
        if not self.inputs or not self.outputs:
            raise AnalysisError("give at least one input and one output signal", file=plan.diagram.file)
        self.op = operating_point(plan, at)
        self.t0 = Fraction(self.op.time)
        self.ev = ev = PlanEvaluator(plan)
        self.base = ev.load(self.op)
        self.m = sum(s.size for s in self.inputs)
        self.ts = None if ts is None else seconds(ts, "sample time")
        if self.ts is not None:
            self._check_period()
            self._check_resolution(resolution)
        # the openings hold the value the source produces at the operating point
        snap = ev.snapshot()
        ev.held = {}
        ev.set_offsets(self.inputs, np.zeros(self.m), self.base)
        ev.outputs(self.t0, every_rate=self.ts is None)
        held = {s.slot: ev.produced(s.slot) for s in self.openings}
        ev.restore(snap)
        ev.held = held
        ev.refresh()
        if self.ts is not None:
            ev.discover_discrete_states(self.t0, self.ts, self.inputs, self.base)
        else:
            self._check_continuous()
        self.snap = ev.snapshot()
        self.nc = ev.n
        self.z0 = ev.discrete_vector()

    def _check_period(self):
        plan, ts = self.plan, self.ts
        h = hyperperiod(plan)
        if ts <= 0:
            raise AnalysisError("the sample time must be positive", file=plan.diagram.file)
        if h is not None and (ts / h).denominator != 1:
            raise AnalysisError(f"sample time {ts} s is not a multiple of the diagram's rates (their common period "
                                f"is {h} s = {float(h):g} s): the sampled model would not be time-invariant",
                                file=plan.diagram.file)
        for r in plan.groups:
            if ((self.t0 - r.offset) / r.period).denominator != 1:
                raise AnalysisError(f"the operating point's time {float(self.t0):g} s is not a sample hit of the "
                                    f"{r} rate; choose a time on the common period {h} s", file=plan.diagram.file)

    def fastest_mode(self) -> float:
        """The largest |eigenvalue| (rad/s) of d(x')/dx at the operating point: the continuous states' Jacobian
        with the diagram's loops closed as built, its inputs and discrete outputs held (0 without states)."""
        ev = self.ev
        if not ev.n:
            return 0.0
        snap = ev.snapshot()
        ev.outputs(self.t0)
        t = float(self.t0)
        J = central_jacobian(lambda x: ev.derivatives(t, x), np.array(self.op.x, dtype=float))
        ev.restore(snap)
        if not np.all(np.isfinite(J)):
            return 0.0
        return float(np.max(np.abs(np.linalg.eigvals(J))))

    def _check_resolution(self, resolution: tuple[float, str]):
        """Refuse a sample time whose ts |lambda| is below ``resolution`` (the least value, why it is needed)."""
        resolution, why = resolution
        w = self.fastest_mode()
        if w > 0 and float(self.ts) * w < resolution:
            err = AnalysisError(
                f"sample time {float(self.ts):g} s is too short for this diagram: its fastest mode at the operating "
                f"point (|lambda| = {w:.3g} rad/s) moves ts |lambda| = {float(self.ts) * w:.2g} per sample, below "
                f"{resolution:g} ({why}); use a sample time of at least {resolution / w:.3g} s",
                file=self.plan.diagram.file)
            err.field = "ts"
            raise err

    def _check_continuous(self):
        plan = self.plan
        held = [plan.blocks[i].name for i in self.ev.active if plan.blocks[i].block.has_update
                and not getattr(plan.blocks[i].block, "update_is_bookkeeping", False)]
        if held:
            h = hyperperiod(plan)
            raise AnalysisError(f"blocks {', '.join(held[:4])}{' ...' if len(held) > 4 else ''} keep discrete "
                                f"states: linearize at a sample time (--ts, a multiple of {h} s)"
                                if h else f"blocks {', '.join(held[:4])} keep discrete states (updated at every "
                                f"major step): linearize at a sample time (--ts)", file=plan.diagram.file)

    def split(self, v):
        nz = self.z0.size
        return v[:self.nc], v[self.nc:self.nc + nz], v[self.nc + nz:]

    def evaluate(self, v: np.ndarray) -> np.ndarray:
        """[next state (discrete) or state derivative (continuous); outputs] at v = [x; z; u]."""
        ev = self.ev
        x, z, u = self.split(v)
        ev.restore(self.snap)
        ev.x = x.copy()
        if z.size:
            ev.set_discrete_vector(z)
        ev.set_offsets(self.inputs, u, self.base)
        if self.ts is None:
            ev.outputs(self.t0, every_rate=True)
            y = ev.read(self.outputs)
            return np.concatenate([ev.derivatives(float(self.t0), ev.x), y])
        times = ev.major_times(self.t0, self.t0 + self.ts)
        y = None
        for k in range(len(times) - 1):
            mask = ev.hits(times[k])
            ev.outputs(times[k], mask)
            if k == 0:
                y = ev.read(self.outputs)
            ev.updates(times[k], mask)
            ev.integrate(times[k], times[k + 1])
        return np.concatenate([ev.x, ev.discrete_vector(), y])

    def point(self) -> np.ndarray:
        return np.concatenate([self.op.x, self.z0, np.zeros(self.m)])


def linearize(diagram: str | Path | FlatDiagram | Plan, inputs, outputs, at: Any = None, ts: Any = None,
              openings=(), overrides: dict[str, str] | None = None, quantizers_as_gain: bool = True,
              delta: float = DELTA, resolution: tuple[float, str] = (MIN_RESOLUTION, RESOLUTION_WHY)
              ) -> control.StateSpace:
    """A, B, C, D from ``inputs`` (signals, an offset added to each) to ``outputs`` (signals as their blocks
    produce them) at the operating point ``at`` (see :func:`operating_point`); ``openings`` are signals held at
    their operating values (loop breaks). ``ts`` None: continuous; a period: the sampled model (module doc),
    refused when ts times the fastest mode's |lambda| is below ``resolution`` (the value, and why).
    Returns a python-control StateSpace with named states, inputs and outputs (dt = ts, or 0)."""
    plan = analysis_plan(diagram, overrides, quantizers_as_gain)
    prob = _Problem(plan, at, inputs, outputs, openings, ts, resolution)
    v0 = prob.point()
    J = central_jacobian(prob.evaluate, v0, delta)
    n = prob.nc + prob.z0.size
    A, B, C, D = J[:n, :n], J[:n, n:], J[n:, :n], J[n:, n:]
    names = prob.ev.state_names() + prob.ev.discrete_names()
    counted = set(plan.error_states)           # zero-crossing modes are no states of the linear model
    keep = [k for k in _relevant_states(A, B, C, prob.nc) if k >= prob.nc or k in counted]
    A, B, C = A[np.ix_(keep, keep)], B[keep], C[:, keep]
    names = [names[k] for k in keep]
    in_names = [nm for s in prob.inputs for nm in s.names()]
    out_names = [nm for s in prob.outputs for nm in s.names()]
    dt = float(prob.ts) if prob.ts is not None else 0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sys = control.ss(A, B, C, D, dt, states=_unique(names), inputs=_unique(in_names),
                         outputs=_unique(out_names))
    return sys


def _unique(names: list[str]) -> list[str]:
    """Names python-control accepts ('.' is its subsystem separator: block paths are written with '/')."""
    seen: dict[str, int] = {}
    out = []
    for nm in (n.replace(".", "/") for n in names):
        k = seen.get(nm, 0)
        seen[nm] = k + 1
        out.append(nm if not k else f"{nm}#{k}")
    return out


def _relevant_states(A, B, C, nc: int) -> list[int]:
    """Drop discovered discrete states that cannot matter: nothing reads them (zero column of A and C: a value
    recomputed before it is used) or nothing drives them (zero row of A and B: a value redrawn or reset each
    period). Exact zeros only: such a state leaves every evaluation bit for bit unchanged. Continuous states
    are always kept."""
    keep = list(range(A.shape[0]))
    changed = True
    while changed:
        changed = False
        for j in list(keep):
            if j < nc:
                continue
            others = [k for k in keep if k != j]
            dead_col = not np.any(A[np.ix_(others, [j])]) and not np.any(C[:, j])
            dead_row = not np.any(A[np.ix_([j], others)]) and not np.any(B[j])
            if dead_col or dead_row:
                keep.remove(j)
                changed = True
    return keep
