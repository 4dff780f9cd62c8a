"""A tuning study read from YAML: the gains, the runs whose metrics make the cost, the loop constraints, the
Monte Carlo draws and the optimizer (the format is in docs/analysis.md).

Every gain is a name with a start value and bounds; a run or a loop sets its diagram's parameters from the
gains by expressions (``pitch.aero_kp: kp``, evaluated by the safe evaluator of runner/model/expr.py)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from quadflow.blocks.core.errors import ExpressionError

from ..model.expr import Evaluator, exact_to_float
from ..model.yamlio import line_of, load_yaml_file
from .frequency import LoopSpec
from .signals import AnalysisError

METHODS = ("Nelder-Mead", "Powell", "differential_evolution")


@dataclass
class Gain:
    name: str
    start: float
    lower: float
    upper: float


@dataclass
class Run:
    diagram: Path
    gains: dict            # parameter name -> expression of gain names
    set: dict              # fixed overrides (parameter -> expression)
    cost: list             # [{metric: name | kind/signal..., weight}]
    weight: float = 1.0
    stop: float | None = None


@dataclass
class LoopConstraint:
    diagram: Path
    gains: dict
    set: dict
    loop: LoopSpec
    ts: Any
    at: Any
    min_phase_margin_deg: float = 0.0
    min_gain_margin_db: float = 0.0


@dataclass
class Study:
    name: str
    file: str
    description: str
    gains: list[Gain]
    runs: list[Run]
    constraints: list[LoopConstraint]
    draws: list[dict] = field(default_factory=lambda: [{}])
    aggregate: str = "mean"
    method: str = "Nelder-Mead"
    max_evaluations: int = 60
    jobs: int = 1
    compare: dict = field(default_factory=dict)
    validate: list = field(default_factory=list)      # runs reported at the start and tuned gains only

    def overrides(self, mapping: dict, values: dict[str, float], fixed: dict, draw: dict | None = None) -> dict:
        """--set pairs of one diagram for gain values: the fixed ones, the draw's, then the gains'."""
        ev = Evaluator(values)
        out = {k: str(v) for k, v in fixed.items()}
        out.update({k: str(v) for k, v in (draw or {}).items()})
        for param, expr in mapping.items():
            try:
                v = exact_to_float(ev.evaluate(str(expr)))
            except ExpressionError as exc:
                raise AnalysisError(f"gains: {param}: {exc.message}", file=self.file) from None
            out[param] = repr(float(v))
        return out


def _err(msg: str, file: str, node=None) -> AnalysisError:
    return AnalysisError(msg, file=file, line=line_of(node) if node is not None else None)


def _mapping(doc, key: str, file: str, required: bool = False) -> dict:
    v = doc.get(key)
    if v is None:
        if required:
            raise _err(f"'{key}' is missing", file, doc)
        return {}
    if not isinstance(v, dict):
        raise _err(f"'{key}' must be a mapping", file, v)
    return dict(v)


def _number(v, what: str, file: str, node=None) -> float:
    try:
        out = float(v)
    except (TypeError, ValueError):
        raise _err(f"{what}: expected a number, got {v!r}", file, node) from None
    if not math.isfinite(out):
        raise _err(f"{what}: expected a finite number, got {v!r}", file, node)
    return out


def _draws(robust: dict, file: str) -> tuple[list[dict], str]:
    """Monte Carlo draws of parameter overrides: {draws, seed, vary: {param: {uniform|normal|choice}}}."""
    if not robust:
        return [{}], "mean"
    count = int(_number(robust.get("draws", 1), "robust.draws", file))
    rng = np.random.default_rng(int(_number(robust.get("seed", 0), "robust.seed", file)))
    vary = robust.get("vary") or {}
    agg = str(robust.get("aggregate", "mean"))
    if agg not in ("mean", "max"):
        raise _err(f"robust.aggregate: expected mean or max, got {agg!r}", file, robust)
    draws = []
    for _ in range(max(count, 1)):
        d = {}
        for param, spec in vary.items():
            if not isinstance(spec, dict) or len(spec) != 1:
                raise _err(f"robust.vary.{param}: expected one of {{uniform: [lo, hi]}}, {{normal: [mean, sd]}}, "
                           f"{{integers: [lo, hi]}}, {{choice: [...]}}", file, spec)
            (kind, args), = spec.items()
            if kind == "uniform":
                d[param] = repr(float(rng.uniform(float(args[0]), float(args[1]))))
            elif kind == "normal":
                d[param] = repr(float(rng.normal(float(args[0]), float(args[1]))))
            elif kind == "integers":
                d[param] = str(int(rng.integers(int(args[0]), int(args[1]) + 1)))
            elif kind == "choice":
                d[param] = str(args[int(rng.integers(len(args)))])
            else:
                raise _err(f"robust.vary.{param}: unknown distribution '{kind}'", file, spec)
        draws.append(d)
    return draws, agg


def load_study(path: str | Path) -> Study:
    """Read and check a study file; AnalysisError names the file, line and what was expected."""
    path = Path(path)
    file = str(path)
    if not path.exists():
        raise AnalysisError("study file not found", file=file)
    doc = load_yaml_file(path)
    if not isinstance(doc, dict):
        raise _err("a study is a mapping with gains, runs and (optionally) constraints", file)
    known = {"study", "description", "gains", "runs", "constraints", "robust", "optimizer", "compare", "validate"}
    unknown = [k for k in doc if k not in known]
    if unknown:
        raise _err(f"unknown key '{unknown[0]}' (expected {', '.join(sorted(known))})", file, doc)
    base = path.parent
    gains = []
    for name, spec in _mapping(doc, "gains", file, True).items():
        if not isinstance(spec, dict) or "start" not in spec or "bounds" not in spec:
            raise _err(f"gains.{name}: expected {{start: x, bounds: [lo, hi]}}", file, spec)
        lo, hi = (_number(b, f"gains.{name}.bounds", file, spec) for b in spec["bounds"])
        start = _number(spec["start"], f"gains.{name}.start", file, spec)
        if not lo <= start <= hi or not lo < hi:
            raise _err(f"gains.{name}: start {start:g} must lie within bounds [{lo:g}, {hi:g}]", file, spec)
        gains.append(Gain(str(name), start, lo, hi))
    runs = []
    for i, r in enumerate(doc.get("runs") or []):
        if not isinstance(r, dict) or "diagram" not in r or "cost" not in r:
            raise _err(f"runs[{i}]: expected {{diagram, gains, cost: [...]}}", file, r)
        costs = r["cost"]
        if not isinstance(costs, list) or not costs:
            raise _err(f"runs[{i}].cost: expected a list of {{metric: NAME, weight}} or metric specs", file, r)
        runs.append(Run(base / str(r["diagram"]), _mapping(r, "gains", file), _mapping(r, "set", file),
                        [dict(c) for c in costs], _number(r.get("weight", 1.0), f"runs[{i}].weight", file, r),
                        r.get("stop")))
    if not runs:
        raise _err("'runs' is missing or empty: the cost needs at least one run", file, doc)
    constraints = []
    for i, c in enumerate(doc.get("constraints") or []):
        if not isinstance(c, dict) or "diagram" not in c or "break_at" not in c:
            raise _err(f"constraints[{i}]: expected {{diagram, break_at, ts, at, min_phase_margin_deg, "
                       f"min_gain_margin_db}}", file, c)
        spec = LoopSpec.from_dict(f"constraint {i}", {k: c[k] for k in ("break_at", "open") if k in c}, file)
        constraints.append(LoopConstraint(
            base / str(c["diagram"]), _mapping(c, "gains", file), _mapping(c, "set", file), spec, c.get("ts"),
            c.get("at"), _number(c.get("min_phase_margin_deg", 0), "min_phase_margin_deg", file, c),
            _number(c.get("min_gain_margin_db", 0), "min_gain_margin_db", file, c)))
    validate = []
    for i, r in enumerate(doc.get("validate") or []):
        if not isinstance(r, dict) or "diagram" not in r:
            raise _err(f"validate[{i}]: expected {{diagram, gains, set, metrics: [names]}}", file, r)
        validate.append(Run(base / str(r["diagram"]), _mapping(r, "gains", file), _mapping(r, "set", file),
                            [{"metric": str(m)} for m in (r.get("metrics") or [])], 1.0, r.get("stop")))
    draws, agg = _draws(_mapping(doc, "robust", file), file)
    opt = _mapping(doc, "optimizer", file)
    method = str(opt.get("method", "Nelder-Mead"))
    if method not in METHODS:
        raise _err(f"optimizer.method: expected one of {', '.join(METHODS)}, got {method!r}", file, opt)
    return Study(str(doc.get("study", path.stem)), file, str(doc.get("description", "")), gains, runs,
                 constraints, draws, agg, method, int(_number(opt.get("max_evaluations", 60), "max_evaluations",
                                                              file, opt)),
                 int(_number(opt.get("jobs", 1), "optimizer.jobs", file, opt)), _mapping(doc, "compare", file),
                 validate)
