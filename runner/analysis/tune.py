"""`quadflow tune STUDY.yaml`: gains optimised for a cost over runs and Monte Carlo draws, under loop-margin
constraints, by scipy.optimize.

Every run is made in the compiled tier where it can be (the engine's ``auto``). The cost of a set of gains is
the weighted sum of each run's metrics (the diagram's own ``metrics:`` by name,
or inline metric specs of runner/results/metrics.py), averaged (or the worst, ``robust.aggregate: max``) over the
draws. Each loop constraint linearizes its diagram at the gains: a closed loop that is not stable makes the
gains infeasible; a phase or gain margin below its minimum adds a penalty (10 times the cost per unit of
relative shortfall). The optimizer works on the gains scaled to [0, 1] within their bounds. The gains
returned are the best feasible ones evaluated, checked stable on the linearization; the start gains are
the fallback, and a study whose start is already unstable is refused.

Runs of one evaluation go through :func:`map_runs` (serial, or a process pool with ``optimizer.jobs``): the
one place to swap for the Dask study runner (runner/studies/study_exec.py).
"""
from __future__ import annotations

import math
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
from scipy import optimize

from quadflow.blocks.core.errors import QuadflowError

from ..run.simulate import compile as compile_plan
from ..run.simulate import make_simulation
from ..results.metrics import compute_metrics
from .frequency import analyse_loop
from .linearize import analysis_plan, linearize
from .rules import fit_double_integrator, simc_double_integrating
from .signals import AnalysisError
from .study import Study, load_study

INFEASIBLE = 1e9


class TuneError(AnalysisError):
    """The study cannot be tuned (its start is unstable, or every run failed)."""


def run_cost(task: tuple) -> dict:
    """One run of one evaluation (in a worker process): the weighted metric sum, or inf if the run failed."""
    path, overrides, costs, stop = task
    try:
        plan = compile_plan(path, overrides, stop)
        res = make_simulation(plan, "auto").run()
        if res.error is not None or res.rows == 0:
            return {"cost": math.inf, "error": str(res.error)}
        declared = {m["name"]: m for m in plan.diagram.extra.get("metrics", []) if isinstance(m, dict)}
        specs, weights = [], []
        for i, c in enumerate(costs):
            w = float(c.get("weight", 1.0))
            if "metric" in c:
                if c["metric"] not in declared:
                    return {"cost": math.inf, "error": f"metric '{c['metric']}' is not declared in {path}"}
                specs.append(dict(declared[c["metric"]], name=f"_c{i}"))
            else:
                specs.append(dict({k: v for k, v in c.items() if k != "weight"}, name=f"_c{i}"))
            weights.append(w)
        vals = compute_metrics(specs, res, plan.diagram.file)
        total = sum(w * float(vals[f"_c{i}"]) for i, w in enumerate(weights))
        return {"cost": total if math.isfinite(total) else math.inf,
                "metrics": {c.get("metric", c.get("name", f"term{i}")): float(vals[f"_c{i}"])
                            for i, c in enumerate(costs)}}
    except QuadflowError as exc:
        return {"cost": math.inf, "error": str(exc)}


def map_runs(fn: Callable[[tuple], dict], tasks: list[tuple], jobs: int = 1) -> list[dict]:
    """Run the tasks serially or in a process pool (the swap point for the Dask study runner)."""
    if jobs <= 1 or len(tasks) <= 1:
        return [fn(t) for t in tasks]
    with ProcessPoolExecutor(max_workers=min(jobs, len(tasks))) as pool:
        return list(pool.map(fn, tasks))


@dataclass
class Evaluation:
    gains: dict
    cost: float                 # the runs' aggregate
    objective: float            # cost plus margin penalties (INFEASIBLE when a constrained loop is unstable)
    loops: list = field(default_factory=list)
    runs: list = field(default_factory=list)

    @property
    def feasible(self) -> bool:
        return self.objective < INFEASIBLE and all(lp["closed_loop_stable"] for lp in self.loops)


class Tuner:
    """Evaluates gains for a study and optimises them (module doc)."""

    def __init__(self, study: Study, progress: Callable[[str], None] | None = None, bar=None):
        self.study = study
        self.cache: dict[tuple, Evaluation] = {}
        self.history: list[Evaluation] = []
        self.progress = progress
        self.bar = bar              # a tqdm bar counting the evaluations (None: none)

    # ----------------------------------------------------------------------------------- evaluation
    def evaluate(self, gains: dict[str, float]) -> Evaluation:
        key = tuple(round(gains[g.name], 12) for g in self.study.gains)
        if key in self.cache:
            return self.cache[key]
        st = self.study
        loops = [self.loop_margins(c, gains) for c in st.constraints]
        penalty = 0.0
        unstable = any(not lp["closed_loop_stable"] for lp in loops)
        for lp, c in zip(loops, st.constraints):
            for got, need in ((lp["phase_margin_deg"], c.min_phase_margin_deg),
                              (lp["gain_margin_db"], c.min_gain_margin_db)):
                if need > 0:
                    got = -math.inf if got is None else got
                    penalty += max(0.0, (need - got) / need)
        runs: list = []
        if unstable:
            cost, objective = math.inf, INFEASIBLE
        else:
            tasks = [(str(r.diagram), st.overrides(r.gains, gains, r.set, d), r.cost, r.stop)
                     for d in st.draws for r in st.runs]
            runs = map_runs(run_cost, tasks, st.jobs)
            per_draw = []
            for k in range(len(st.draws)):
                chunk = runs[k * len(st.runs):(k + 1) * len(st.runs)]
                per_draw.append(sum(r.weight * c["cost"] for r, c in zip(st.runs, chunk)))
            cost = float(np.mean(per_draw) if st.aggregate == "mean" else np.max(per_draw))
            objective = cost * (1.0 + 10.0 * penalty) if math.isfinite(cost) else INFEASIBLE
        ev = Evaluation(dict(gains), cost, objective, loops, runs)
        self.cache[key] = ev
        self.history.append(ev)
        if self.bar is not None:
            self.bar.update(1)
            self.bar.set_postfix_str(f"cost {cost:.4g}", refresh=False)
        if self.progress:
            self._say(f"{len(self.history):3d}  " + "  ".join(f"{k}={v:.4g}" for k, v in gains.items()) +
                          f"  cost={cost:.5g}" + "".join(f"  PM={lp['phase_margin_deg']:.1f}deg"
                                                         for lp in loops if lp['phase_margin_deg'] is not None) +
                          "".join(f"  ({r['error']})" for r in runs if r.get("error"))[:300] +
                          ("  (unstable loop)" if unstable else ""))
        return ev

    def _say(self, line: str) -> None:
        if self.bar is None:
            self.progress(line)
        else:
            with self.bar.external_write_mode():       # the bar clears itself while the line is written
                self.progress(line)

    def loop_margins(self, c, gains: dict) -> dict:
        plan = analysis_plan(c.diagram, self.study.overrides(c.gains, gains, c.set))
        try:
            res = analyse_loop(plan, c.loop, at=c.at, ts=c.ts)
        except QuadflowError as exc:
            return {"closed_loop_stable": False, "phase_margin_deg": None, "gain_margin_db": None,
                    "error": str(exc)}
        return res.summary()

    # ----------------------------------------------------------------------------------- optimisation
    def _gains(self, u: np.ndarray) -> dict[str, float]:
        return {g.name: g.lower + float(np.clip(v, 0, 1)) * (g.upper - g.lower) for g, v in zip(self.study.gains, u)}

    def optimise(self) -> dict:
        st = self.study
        start = {g.name: g.start for g in st.gains}
        first = self.evaluate(start)
        if not first.feasible:
            raise TuneError("the start gains give an unstable closed loop (on the linearization): start from "
                            "stabilising gains", file=st.file)
        u0 = np.array([(g.start - g.lower) / (g.upper - g.lower) for g in st.gains])

        def f(u):
            return self.evaluate(self._gains(u)).objective

        bounds = [(0.0, 1.0)] * len(st.gains)
        if st.method == "differential_evolution":
            optimize.differential_evolution(f, bounds, x0=u0, maxiter=max(1, st.max_evaluations // (15 * len(u0))),
                                            popsize=15, seed=0, polish=False, tol=1e-6)
        else:
            optimize.minimize(f, u0, method=st.method, bounds=bounds,
                              options={"maxfev": st.max_evaluations, "xatol": 1e-3, "fatol": 1e-4,
                                       "initial_simplex": _simplex(u0)} if st.method == "Nelder-Mead"
                              else {"maxfev": st.max_evaluations, "xtol": 1e-3, "ftol": 1e-4})
        feasible = [e for e in self.history if e.feasible]
        best = min(feasible, key=lambda e: e.objective)
        return {"start": first, "best": best}


def _simplex(u0: np.ndarray) -> np.ndarray:
    """A starting simplex of steps of 20 % of each gain's range (toward the interior)."""
    pts = [u0]
    for j in range(u0.size):
        p = u0.copy()
        p[j] = p[j] + 0.2 if p[j] + 0.2 <= 1.0 else p[j] - 0.2
        pts.append(p)
    return np.array(pts)


def simc_gains(study: Study) -> dict[str, float] | None:
    """The study's ``compare.simc`` gains: SIMC for a double-integrating plant fitted to a linearization."""
    spec = study.compare.get("simc")
    if not spec:
        return None
    base = Path(study.file).parent
    start = {g.name: g.start for g in study.gains}
    overrides = study.overrides(spec.get("gains_set", {}), start, spec.get("set", {}))
    G = linearize(base / spec["diagram"], [spec["input"]], [spec["output"]], at=spec.get("at"), ts=spec.get("ts"),
                  openings=[spec["input"]] + list(spec.get("open", [])), overrides=overrides)
    k, theta = fit_double_integrator(G, float(spec.get("w_low", 0.5)), float(spec.get("w_fit", 3.0)))
    rule = simc_double_integrating(k, theta, spec.get("tau_c"))
    names = spec.get("gains", {"kp": "kp", "ki": "ki", "kd": "kd"})
    out = dict(start)
    for rule_name, gain_name in names.items():
        out[gain_name] = rule[rule_name]
    out["_plant"] = {"k": k, "theta": theta}
    return out


def tune(path: str | Path, progress: Callable[[str], None] | None = None, bar: bool | None = None) -> dict:
    """Run a study: start, tuned and (when the study names them) hand and SIMC gains, each with its cost and
    loop margins. Returns a JSON-ready report. ``progress`` gets a line per evaluation; ``bar``: a progress
    bar of the evaluations on stderr, shown once they have taken a few seconds (default: when ``progress`` is
    given and stderr is a terminal, so that a quiet or redirected run stays as it was)."""
    import contextlib
    import sys
    study = load_study(path)
    if bar is None:
        bar = progress is not None and sys.stderr.isatty()
    with contextlib.ExitStack() as stack:
        shown = None
        if bar:
            from tqdm import tqdm
            shown = stack.enter_context(tqdm(total=_evaluations(study), unit="eval", desc="tune", file=sys.stderr,
                                             delay=2.0, dynamic_ncols=True, leave=False))
        tuner = Tuner(study, progress, shown)
        return _tuned(study, tuner)


def _evaluations(study: Study) -> int:
    """About how many evaluations a study makes (the bar's total): the optimizer's budget and the comparisons."""
    return study.max_evaluations + 1 + bool(study.compare.get("hand")) + bool(study.compare.get("simc"))


def _tuned(study: Study, tuner: Tuner) -> dict:
    out = tuner.optimise()
    report = {"study": study.name, "file": study.file, "description": study.description,
              "method": study.method, "evaluations": len(tuner.history), "draws": len(study.draws),
              "start": _entry(out["start"]), "tuned": _entry(out["best"])}
    hand = study.compare.get("hand")
    if hand:
        report["hand"] = _entry(tuner.evaluate({g.name: float(hand.get(g.name, g.start)) for g in study.gains}))
    simc = simc_gains(study)
    if simc:
        plant = simc.pop("_plant")
        report["simc"] = dict(_entry(tuner.evaluate(simc)), plant=plant)
    if study.validate:
        report["validate"] = validate(study, {"start": out["start"].gains, "tuned": out["best"].gains,
                                              **({"simc": report["simc"]["gains"]} if "simc" in report else {})})
    s, b = out["start"].cost, out["best"].cost
    report["improvement_pct"] = 100.0 * (s - b) / s if s and math.isfinite(s) else None
    return report


def validate(study: Study, gain_sets: dict[str, dict]) -> list[dict]:
    """The validation runs' metrics for each named set of gains (nominal draw)."""
    rows = []
    for r in study.validate:
        names = [c["metric"] for c in r.cost] or None
        row = {"diagram": str(r.diagram)}
        for label, gains in gain_sets.items():
            plan = compile_plan(str(r.diagram), study.overrides(r.gains, gains, r.set), r.stop)
            res = make_simulation(plan, "auto").run()
            table = compute_metrics(plan.diagram.extra.get("metrics", []), res, plan.diagram.file) if res.rows else {}
            row[label] = {k: v for k, v in table.items() if names is None or k in names}
            row[label]["status"] = res.status
        rows.append(row)
    return rows


def _entry(e: Evaluation) -> dict:
    return {"gains": {k: round(v, 6) for k, v in e.gains.items()},
            "cost": e.cost if math.isfinite(e.cost) else None,
            "feasible": e.feasible, "loops": e.loops,
            "metrics": [r.get("metrics", {}) for r in e.runs[:len(e.runs)]] if e.runs else []}


def report_lines(rep: dict) -> list[str]:
    """The tuning report as text lines (what the command prints)."""
    lines = [f"study {rep['study']}: {rep['method']}, {rep['evaluations']} evaluations over {rep['draws']} draw(s)"]
    for key in ("start", "hand", "simc", "tuned"):
        if key not in rep:
            continue
        e = rep[key]
        gains = ", ".join(f"{k} {v:.4g}" for k, v in e["gains"].items())
        loops = "; ".join(
            f"PM {lp['phase_margin_deg']:.1f} deg at {lp['gain_crossover_rad_s']:.3g} rad/s, GM "
            f"{lp['gain_margin_db']:.1f} dB" + ("" if lp["closed_loop_stable"] else " UNSTABLE")
            if lp.get("phase_margin_deg") is not None else "unstable" for lp in e["loops"])
        cost = "failed" if e["cost"] is None else f"{e['cost']:.5g}"
        lines.append(f"  {key:<6} cost {cost:<10} {gains}" + (f"  [{loops}]" if loops else ""))
    for row in rep.get("validate", []):
        lines.append(f"  validation {Path(row['diagram']).name}:")
        labels = [k for k in row if k != "diagram"]
        for m in row[labels[0]]:
            if m == "status":
                continue
            vals = "  ".join(f"{lab} {row[lab].get(m, float('nan')):.4g}" for lab in labels)
            lines.append(f"    {m:<28} {vals}")
    if rep.get("improvement_pct") is not None:
        lines.append(f"  cost improvement over the start: {rep['improvement_pct']:.1f} %")
    return lines
