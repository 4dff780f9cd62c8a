"""Which workspace parameters an exported diagram's FMU can offer, and how each one reaches the C plan.

A block turns the diagram's parameters into its kernels' values (P, the initial discrete state D and the
initial continuous state X) in Python, at load time; the FMU has no Python. So a parameter is offered when
its effect on the plan is affine: the export loads the diagram again with the parameter moved twice (each
element of a vector on its own), and keeps it when

* the plan keeps its structure (the same blocks, kernels, rates, shapes and sizes; a sample time, a mode
  string or a size is structure), and
* every value of P, D and X it moves is ``a * value + b``, checked at the two probes (parameters that move the
  same value together are checked at a joint probe: they must add up).

The FMU then sets ``P[j] = b + sum(a_i * value_i)`` when a value differs from its start (at the start the values
are the plan's own, bit for bit). A parameter that moves only P is ``tunable`` (it may change between
communication steps, and in Model Exchange at events); one that moves an initial state is ``fixed`` (it is read
when initialization ends). The ``fmu:`` section of a diagram chooses which parameters to offer::

    fmu:
      parameters: all            # the default: every parameter that can be offered (the others are listed)
      parameters: none           # no parameters
      parameters: [kp, kd]       # these (an error names any that cannot be offered, and why)
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from quadflow.blocks.core.errors import FMUError, QuadflowError
from quadflow.blocks.core.kernel import ROLES

from .plan_source import ExportPlan, flat_values

REL = 1e-9


@dataclass
class Parameter:
    name: str
    shape: tuple
    start: tuple                 # flat start values
    variability: str = "tunable"
    first: int = 0               # index of its first element among all offered elements
    unit: str | None = None      # the unit of the block parameter(s) it is used as


@dataclass
class Effect:
    """One value of the plan's P (or initial D, X) as ``b + sum(a * element)`` of offered parameter elements."""
    array: str                   # "P", "D" or "X"
    index: int
    terms: list = field(default_factory=list)     # (element index, a)
    b: float = 0.0


@dataclass
class Bound:
    """A block parameter's declared bound, on ``b + a * element``: the FMU checks it when it applies values."""
    element: int
    a: float
    b: float
    op: str                      # ">", ">=" or "<="
    limit: float
    what: str                    # e.g. "block quad's mass"


@dataclass
class Offer:
    parameters: list[Parameter]
    effects: list[Effect]
    excluded: dict[str, str]     # parameter -> why it is not offered
    bounds: list[Bound] = field(default_factory=list)

    @property
    def starts(self) -> list[float]:
        return [v for p in self.parameters for v in p.start]


def structure(ep: ExportPlan) -> tuple:
    """Everything of a plan that the C text and the FMU's layout depend on, except the values."""
    out = [tuple(g.period for g in ep.plan.groups), tuple((g.offset for g in ep.plan.groups)),
           ep.plan.solver.method, ep.plan.solver.step, ep.base]
    for pb, st in zip(ep.plan.blocks, ep.states):
        ks = pb.block.kernels
        kern = tuple(getattr(f, "__qualname__", None) for f in (getattr(ks, r) for r in ROLES))
        consts = tuple(repr(w[1]) if w[0] == "const" else w[1] for w in pb.inputs)
        out.append((pb.name, type(pb.block).__name__, pb.group, repr(pb.rate), consts,
                    tuple(ep.plan.slots[s].shape for s in pb.outputs), kern, ks.work, ks.inputs.__repr__(),
                    len(flat_values(st.P)), len(flat_values(st.d)), pb.block.num_states,
                    tuple(pb.block.zero_crossing_directions)))
    return tuple(out)


def values(ep: ExportPlan) -> dict[str, np.ndarray]:
    P = [v for st in ep.states for v in flat_values(st.P)]
    D = [v for st in ep.states for v in flat_values(st.d)]
    return {"P": np.array(P, dtype=float), "D": np.array(D, dtype=float), "X": np.array(ep.x0, dtype=float)}


def _numeric(value) -> np.ndarray | None:
    if isinstance(value, (str, bool)) or value is None:
        return None
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return None
    return a if np.all(np.isfinite(a)) else None


def _text(a: np.ndarray) -> str:
    return repr(float(a)) if a.ndim == 0 else repr(a.tolist())


def _where(ep: ExportPlan, array: str, j: int) -> str:
    """The block whose P/D value (or state) j is, for messages."""
    off = 0
    for pb, st in zip(ep.plan.blocks, ep.states):
        n = {"P": len(flat_values(st.P)), "D": len(flat_values(st.d)), "X": pb.block.num_states}[array]
        if off <= j < off + n:
            return f"block {pb.name}"
        off += n
    return "the plan"


def _special_p(ep: ExportPlan) -> tuple[set, set]:
    """P indices of the FMU inputs (the importer sets them) and of constant blocks (read once, at init)."""
    from .plan_source import FMUInput
    inputs, const, off = set(), set(), 0
    for pb, st in zip(ep.plan.blocks, ep.states):
        n = len(flat_values(st.P))
        if isinstance(pb.block, FMUInput):
            inputs |= set(range(off, off + n))
        elif pb.group == -2:
            const |= set(range(off, off + n))
        off += n
    return inputs, const


def offer(ep: ExportPlan, build: Callable[[dict], ExportPlan], choice: Any = "all",
          prefix: str = "", overrides: dict | None = None) -> Offer:
    """The parameters to offer. ``build(overrides)`` makes the export plan with those overrides (on top of
    ``overrides``); ``choice`` is 'all', 'none' or a list of names; ``prefix`` is the exported subsystem's."""
    params = {k: v for k, v in ep.diagram.parameters.items() if "." not in k}
    if choice in (None, "all"):
        names, strict = list(params), False
    elif choice == "none" or choice == []:
        names, strict = [], True
    elif isinstance(choice, (list, tuple)) and all(isinstance(n, str) for n in choice):
        names, strict = list(choice), True
        unknown = [n for n in names if n not in params]
        if unknown:
            raise FMUError(f"fmu parameters: {', '.join(unknown)} not a parameter of {ep.diagram.name} (its "
                           f"parameters: {', '.join(params) or 'none'})", file=ep.diagram.file)
    else:
        raise FMUError(f"fmu parameters: expected all, none or a list of parameter names, got {choice!r}",
                       file=ep.diagram.file)
    base_key, base_vals = structure(ep), values(ep)
    inputs_p, const_p = _special_p(ep)
    excluded: dict[str, str] = {}
    found: list[tuple[Parameter, list[dict]]] = []         # per parameter: per element {(array, j): a}

    def probe(extra: dict) -> dict[str, np.ndarray] | str:
        try:
            other = build({**(overrides or {}), **extra})
        except QuadflowError as exc:
            return f"the diagram does not load with other values ({exc.message})"
        if structure(other) != base_key:
            return "it changes the plan's structure (a rate, size, mode or block choice)"
        out = values(other)
        out["leaves"] = {n: lb.params for n, lb in other.diagram.blocks.items()}
        return out

    for name in names:
        a0 = _numeric(params[name])
        if a0 is None:
            excluded[name] = "not a number or a list of numbers"
            continue
        flat0 = a0.reshape(-1)
        elements, why, bounds_e, units = [], None, [], set()
        for e in range(flat0.size):
            scale = abs(flat0[e]) if flat0[e] != 0.0 else 1.0
            deltas = (1e-3 * scale, 2.7e-3 * scale)      # upwards: a value's sign is often checked
            results = []
            for dlt in deltas:
                moved = flat0.copy()
                moved[e] += dlt
                r = probe({prefix + name: _text(moved.reshape(a0.shape))})
                if isinstance(r, str):
                    why = r
                    break
                results.append(r)
            if why:
                break
            deps = {}
            b_e, u_e = _bounds(ep, results, deltas, flat0[e])
            bounds_e.append(b_e)
            units |= u_e
            for arr, v0 in base_vals.items():
                v1, v2 = results[0][arr], results[1][arr]
                for j in np.nonzero((v1 != v0) | (v2 != v0))[0]:
                    if arr == "P" and int(j) in inputs_p:
                        continue            # an inport's start value: the importer's, not the plan's
                    a = (v1[j] - v0[j]) / deltas[0]
                    pred = v0[j] + a * deltas[1]
                    if abs(pred - v2[j]) > REL * max(abs(v2[j]), abs(v0[j]), 1e-300) + 1e-15:
                        why = f"{_where(ep, arr, int(j))} depends on it nonlinearly"
                        break
                    deps[(arr, int(j))] = _snap(a)
                if why:
                    break
            if why:
                break
            elements.append(deps)
        if why is None and not any(elements):
            why = "it does not reach any block of the exported plan"
        if why:
            excluded[name] = why
            continue
        moves_state = any(arr != "P" or j in const_p for deps in elements for arr, j in deps)
        found.append((Parameter(name, tuple(a0.shape), tuple(float(v) for v in flat0),
                                "fixed" if moves_state else "tunable", unit=next(iter(units)) if len(units) == 1
                                else None), elements, bounds_e))
    # values moved by more than one parameter: they must add up (a joint probe)
    shared: dict = {}
    for k, (_p, elements, _b) in enumerate(found):
        for deps in elements:
            for key in deps:
                shared.setdefault(key, set()).add(k)
    joint = {k for ks in shared.values() if len(ks) > 1 for k in ks}
    if joint:
        extra, moved_by = {}, {}
        for k in joint:
            p = found[k][0]
            flat = np.array(p.start) + np.array([1e-3 * (abs(v) if v != 0.0 else 1.0) for v in p.start])
            extra[prefix + p.name] = _text(flat.reshape(p.shape) if p.shape else flat[0])
            moved_by[k] = flat - np.array(p.start)
        r = probe(extra)
        bad = set()
        for key, ks in shared.items():
            if len(ks) < 2:
                continue
            arr, j = key
            pred = base_vals[arr][j] + sum(found[k][1][e].get(key, 0.0) * moved_by[k][e]
                                           for k in ks for e in range(len(found[k][1])))
            if isinstance(r, str) or abs(pred - r[arr][j]) > REL * max(abs(pred), 1e-300) + 1e-15:
                bad |= ks
        for k in bad:
            others = sorted({found[o][0].name for key, ks in shared.items() if k in ks for o in ks} - {found[k][0].name})
            excluded[found[k][0].name] = f"it acts together with {', '.join(others)} (not additively)"
        found = [f for k, f in enumerate(found) if k not in bad]
    if strict and excluded:
        first = next(iter(excluded))
        raise FMUError(f"fmu parameters: '{first}' cannot be an FMU parameter: {excluded[first]}; the FMU's C "
                       f"only applies parameters that move the plan's values affinely", file=ep.diagram.file)
    parameters, effects, index, bounds = [], {}, 0, []
    for p, elements, bounds_e in found:
        p.first = index
        parameters.append(p)
        for e, bs in enumerate(bounds_e):
            bounds += [Bound(index + e, *b) for b in bs]
        for e, deps in enumerate(elements):
            for key, a in deps.items():
                effects.setdefault(key, []).append((index + e, a))
        index += len(elements)
    starts = [v for p in parameters for v in p.start]
    out = []
    for (arr, j), terms in sorted(effects.items()):
        b = base_vals[arr][j] - sum(a * starts[i] for i, a in terms)
        if abs(b) <= 1e-12 * max(abs(base_vals[arr][j]), 1e-300):
            b = 0.0                   # a value that is the parameter (or a multiple): computed exactly
        out.append(Effect(arr, j, terms, float(b)))
    return Offer(parameters, out, excluded, bounds)


def _snap(a: float) -> float:
    """A slope measured by finite differences, as the integer it is when it is one (1 for a parameter used as
    is): so the C computes such a value exactly."""
    r = round(a)
    return float(r) if r != 0 and abs(a - r) <= 1e-9 * abs(r) else float(a)


def _bounds(ep: ExportPlan, results: list, deltas: tuple, p0: float) -> tuple[list[tuple], set]:
    """The declared bounds (Param minimum/maximum) of the block parameters one parameter element moves, as
    (a, b, op, limit, what) on ``b + a * element``; and the units of those it is used as (a = 1, b = 0)."""
    out, units = [], set()
    for name, lb in ep.diagram.blocks.items():
        declared = {p.name: p for p in lb.block.all_params()}
        for key, v0 in lb.params.items():
            p = declared.get(key)
            if p is None or not isinstance(v0, (int, float)) or isinstance(v0, bool):
                continue
            v1 = results[0]["leaves"].get(name, {}).get(key, v0)
            if not isinstance(v1, (int, float)) or v1 == v0:
                continue
            a = _snap((v1 - v0) / deltas[0])
            b = v0 - a * p0
            if abs(b) <= 1e-12 * max(1.0, abs(p0)):
                b = 0.0                             # e.g. the block's parameter is the workspace parameter
            if (a, b) == (1.0, 0.0) and p.unit:
                units.add(p.unit)
            what = f"parameter {key} of block {name}"
            if p.minimum is not None:
                out.append((a, b, ">" if p.exclusive_minimum else ">=", float(p.minimum), what))
            if p.maximum is not None:
                out.append((a, b, "<=", float(p.maximum), what))
    return out, units
