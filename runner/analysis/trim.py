"""Trim: an operating point where chosen derivatives vanish and chosen outputs take given values.

The unknowns are the continuous states (less the fixed ones), the discrete states the blocks keep (when the
diagram has any) and offsets added to the adjusted input signals. The residuals are the state derivatives
(less the ones left free, e.g. the position of a climb), one period's change of every discrete state (a
periodic steady state of the sampled diagram) and output minus target. scipy.optimize.least_squares (trust
region reflective, so a residual count below the unknown count is fine: the step closest to the start is
taken) solves them; a result whose residual is not below ``tol`` raises TrimError.
"""
from __future__ import annotations

import re
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import least_squares

from ..plan.compiler import Plan
from ..model.diagram import FlatDiagram
from .linearize import analysis_plan, operating_point
from .operating_point import OperatingPoint, PlanEvaluator, hyperperiod
from .signals import AnalysisError, resolve_all

_STATE = re.compile(r"^\s*(?P<block>[^\[\]\s]+?)(\.x)?\s*(\[\s*(?P<a>\d+)\s*(:\s*(?P<b>\d+)\s*)?\])?\s*$")


class TrimError(AnalysisError):
    """The solver found no operating point meeting the conditions (the run failed, not the input)."""


def state_indices(plan: Plan, specs) -> list[int]:
    """Continuous-state indices for ``block`` (all its states), ``block.x[i]`` or ``block.x[i:j]``."""
    by_name = {plan.blocks[i].name: plan.blocks[i] for i in plan.stateful}
    out: list[int] = []
    for spec in [specs] if isinstance(specs, str) else (specs or []):
        m = _STATE.match(str(spec))
        pb = by_name.get(m.group("block")) if m else None
        if pb is None:
            raise AnalysisError(f"state '{spec}': expected BLOCK, BLOCK.x[i] or BLOCK.x[i:j] with BLOCK one of "
                                f"{', '.join(by_name) or '(no block has continuous states)'}", file=plan.diagram.file)
        n = pb.block.num_states
        a = int(m.group("a")) if m.group("a") is not None else 0
        b = int(m.group("b")) if m.group("b") is not None else (a + 1 if m.group("a") is not None else n)
        if not 0 <= a < b <= n:
            raise AnalysisError(f"state '{spec}': {pb.name} has states 0 to {n - 1}", file=plan.diagram.file)
        out.extend(pb.state_offset + k for k in range(a, b))
    return sorted(set(out))


def trim(diagram: str | Path | FlatDiagram | Plan, inputs: dict[str, Any] | list[str] = (),
         outputs: dict[str, Any] | None = None, fix: list[str] = (), free_derivatives: list[str] = (),
         at: Any = None, overrides: dict[str, str] | None = None, tol: float = 1e-8,
         quantizers_as_gain: bool = True) -> OperatingPoint:
    """Find an operating point (module doc). ``inputs``: the signals to adjust, as {signal: initial value or
    None}; ``outputs``: {signal: target}; ``fix``: states held at their start values (``block`` or
    ``block.x[i:j]``); ``free_derivatives``: states whose derivative need not vanish; ``at``: the starting point
    (default: the diagram's initial state). Returns the OperatingPoint (``info`` holds the residuals)."""
    plan = analysis_plan(diagram, overrides, quantizers_as_gain)
    if not isinstance(inputs, dict):
        inputs = {s: None for s in inputs}
    outputs = dict(outputs or {})
    ins = resolve_all(plan, list(inputs), "input")
    outs = resolve_all(plan, list(outputs), "output")
    targets = np.concatenate([np.broadcast_to(np.asarray(outputs[s.label], dtype=float).reshape(-1), (s.size,))
                              for s in outs]) if outs else np.zeros(0)
    op0 = operating_point(plan, at)
    ev = PlanEvaluator(plan)
    reference = ev.start_floats()
    base = ev.load(op0)
    t0 = Fraction(op0.time)
    period = hyperperiod(plan)
    if period is not None:
        ev.discover_discrete_states(t0, period, ins, base)
    snap = ev.snapshot()
    # initial input offsets: the guess minus what the signal carries at the start
    ev.outputs(t0, every_rate=True)
    u0 = []
    for s in ins:
        produced = np.asarray(ev.produced(s.slot), dtype=float).reshape(-1)[list(s.components)]
        guess = inputs[s.label]
        u0.extend(np.zeros(s.size) if guess is None else np.broadcast_to(np.asarray(guess, float), (s.size,))
                  - produced)
    ev.restore(snap)
    fixed = set(state_indices(plan, fix))
    free_d = set(state_indices(plan, free_derivatives))
    xs = [k for k in range(ev.n) if k not in fixed]
    ds = [k for k in range(ev.n) if k not in free_d]
    x_start = op0.x.copy()
    z_start = ev.discrete_vector()
    nz = z_start.size
    scale_x = np.maximum(np.abs(x_start), 1.0)

    def unpack(v):
        x = x_start.copy()
        x[xs] = v[:len(xs)]
        return x, v[len(xs):len(xs) + nz], v[len(xs) + nz:]

    def load(x, z, u):
        """The evaluator at the start, with states x, discrete states z and input offsets u."""
        ev.restore(snap)
        ev.x = x.copy()
        if nz:
            ev.set_discrete_vector(z)
        ev.set_offsets(ins, u, base)

    def residual(v):
        x, z, u = unpack(v)
        load(x, z, u)
        ev.outputs(t0, every_rate=period is None)
        y = ev.read(outs)
        d = ev.derivatives(float(t0), ev.x)[ds] / scale_x[ds]
        parts = [d, y - targets]
        if nz:
            load(x, z, u)
            ev.advance(t0, t0 + period)
            parts.append(ev.discrete_vector() - z)
        return np.concatenate(parts)

    v0 = np.concatenate([x_start[xs], z_start, np.asarray(u0, dtype=float)])
    if v0.size == 0:
        raise AnalysisError("nothing to adjust: every state is fixed and no input is given", file=plan.diagram.file)
    sol = least_squares(residual, v0, method="trf", x_scale="jac", xtol=1e-15, ftol=1e-15, gtol=1e-15,
                        max_nfev=200 * (v0.size + 1))
    r = residual(sol.x)
    worst = float(np.max(np.abs(r))) if r.size else 0.0
    x, z, u = unpack(sol.x)
    load(x, z, u)
    ev.outputs(t0, every_rate=period is None)
    offsets = dict(op0.offsets)
    k = 0
    values = {}
    for s in ins:
        off = offsets.get(s.label)
        extra = u[k:k + s.size]
        offsets[s.label] = (np.asarray(off, dtype=float).reshape(-1) + extra if off is not None else extra).tolist() \
            if s.size > 1 else float((off or 0.0) + extra[0])
        seen = np.asarray(ev.values[s.slot], dtype=float).reshape(-1)[list(s.components)]
        values[s.label] = seen.tolist() if s.size > 1 else float(seen[0])
        k += s.size
    info = {"source": "trim", "max_residual": worst, "residual_norm": float(np.linalg.norm(r)),
            "iterations": int(sol.nfev), "inputs": values,
            "outputs": {s.label: ev.read([s]).tolist() if s.size > 1 else float(ev.read([s])[0]) for s in outs}}
    op = ev.capture(t0, offsets, reference, info)
    if not worst <= tol:
        raise TrimError(f"trim did not converge: largest residual {worst:.3g} (tolerance {tol:g}) after "
                        f"{sol.nfev} evaluations; fix more states, adjust other inputs or start closer "
                        f"(--at)", file=plan.diagram.file)
    return op


def describe(op: OperatingPoint, plan: Plan) -> list[str]:
    """Lines for the command line: inputs, outputs and the states of each block at the operating point."""
    lines = [f"operating point at t = {float(op.time):g} s (largest residual {op.info.get('max_residual', 0):.2e})"]
    for label, v in op.info.get("inputs", {}).items():
        lines.append(f"  input  {label:<28} {_fmt(v)}")
    for label, v in op.info.get("outputs", {}).items():
        lines.append(f"  output {label:<28} {_fmt(v)}")
    for i in plan.stateful:
        pb = plan.blocks[i]
        vals = op.x[pb.state_offset:pb.state_offset + pb.block.num_states]
        lines.append(f"  state  {pb.name:<28} {_fmt(vals.tolist())}")
    return lines


def _fmt(v) -> str:
    if isinstance(v, list):
        return "[" + ", ".join(f"{x:.6g}" for x in v) + "]"
    return f"{v:.6g}"


__all__ = ["trim", "TrimError", "state_indices", "describe"]
