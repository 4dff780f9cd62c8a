"""A study's runs: the grid's cells times the samples, with the random draws of each.

Runs are ordered sample by sample (every cell of sample 0, then of sample 1, ...), so that a study stopped early
holds a balanced part of the design. Draws come from the study's seed through numpy's SeedSequence, one stream
per stratum: a stratum is a combination of levels of the grid factors that are *not* paired, so the runs that
differ only in a paired factor share their draws and seeds (a paired comparison). A random factor's stream is
keyed by its name, so adding a factor does not change the others' draws; Latin hypercube and Sobol designs
draw the continuous factors jointly (scipy.stats.qmc)."""
from __future__ import annotations

import itertools
import warnings
import zlib
from dataclasses import dataclass
from typing import Any

import numpy as np

from quadflow.blocks.core.errors import DiagramError, ExpressionError

from ..model.expr import Evaluator, evaluate_value
from .study_spec import Factor, StudySpec, expression_text, table_value

SEED_RANGE = 2 ** 31 - 1


@dataclass
class Run:
    run_id: int
    sample: int
    diagram: str
    values: dict[str, Any]          # factor name -> the table's value
    overrides: dict[str, str]       # parameter -> expression text (factors and set:)


def _stream(seed: int, *key: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=key))


def _name_key(name: str) -> int:
    return zlib.crc32(name.encode())


def _qmc(kind: str, d: int, rng: np.random.Generator, n: int, notices: list[str]) -> np.ndarray:
    from scipy.stats import qmc         # here, not at the top: a grid study does not pay scipy.stats' import
    cls = qmc.LatinHypercube if kind == "lhs" else qmc.Sobol
    try:
        engine = cls(d, rng=rng)
    except TypeError:                   # scipy before 1.15 names it seed
        engine = cls(d, seed=rng)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        u = engine.random(n)
    for w in caught:
        note = f"sobol: {w.message}"
        if note not in notices:
            notices.append(note)
    return u


def _transform(f: Factor, u: np.ndarray) -> list:
    """Unit-interval samples to the factor's values (inverse CDF)."""
    a, b = f.params if f.params else (0.0, 0.0)
    u = np.clip(u, 0.0, np.nextafter(1.0, 0.0))
    if f.kind == "uniform":
        return [float(x) for x in a + (b - a) * u]
    if f.kind in ("normal", "lognormal"):      # u = 0 (p = 2^-53 a draw) would be -inf: the least double instead
        from scipy import stats
        z = stats.norm.ppf(np.maximum(u, np.nextafter(0.0, 1.0)), loc=a, scale=b)
        return [float(x) for x in (z if f.kind == "normal" else np.exp(z))]
    if f.kind == "integers":
        return [int(x) for x in np.minimum(a + np.floor(u * (b - a + 1)), b)]
    # choice: level indices
    weights = np.asarray(f.weights if f.weights else [1.0] * len(f.levels))
    edges = np.cumsum(weights / weights.sum())
    return [int(min(np.searchsorted(edges, x, side="right"), len(f.levels) - 1)) for x in u]


def stratum_draws(spec: StudySpec, stratum: int, notices: list[str]) -> dict[str, list]:
    """The draws of every random factor for one stratum: name -> one value per sample (choice: level index)."""
    n = spec.samples
    out: dict[str, list] = {}
    continuous = [f for f in spec.draws if f.continuous]
    if spec.sampling != "random" and continuous:
        u = _qmc(spec.sampling, len(continuous), _stream(spec.seed, stratum), n, notices)
        for j, f in enumerate(continuous):
            out[f.name] = _transform(f, u[:, j])
    for f in spec.draws:
        rng = _stream(spec.seed, stratum, _name_key(f.name))
        if f.kind == "seed":
            out[f.name] = [int(x) for x in rng.integers(0, SEED_RANGE, size=n)]
        elif f.name not in out:
            out[f.name] = _transform(f, rng.random(n))
    return out


def expand(spec: StudySpec) -> list[Run]:
    """Every run of the study, in run-id order."""
    grid = spec.grid
    unpaired = [i for i, f in enumerate(grid) if f.name not in spec.paired]
    sizes = [len(grid[i].levels) for i in unpaired]
    cells = list(itertools.product(*(range(len(f.levels)) for f in grid)))
    draws: dict[int, dict[str, list]] = {}
    runs: list[Run] = []
    fixed_ev = _fixed_evaluator(spec)
    for s in range(spec.samples):
        for cell in cells:
            stratum = int(np.ravel_multi_index([cell[i] for i in unpaired], sizes)) if unpaired else 0
            if stratum not in draws:
                draws[stratum] = stratum_draws(spec, stratum, spec.notices)
            values: dict[str, Any] = {}
            scope: dict[str, Any] = {}
            overrides: dict[str, str] = {}
            diagram = spec.diagrams[0]
            for f, k in zip(grid, cell):
                level = f.levels[k]
                values[f.name], scope[f.name] = level.label, level.value
                overrides.update(level.overrides)
                if f.name == "diagram" and len(spec.diagrams) > 1:
                    diagram = spec.diagrams[k]
            for f in spec.draws:
                v = draws[stratum][f.name][s]
                if f.kind == "choice":
                    level = f.levels[v]
                    values[f.name], scope[f.name] = level.label, level.value
                    overrides.update(level.overrides)
                else:
                    values[f.name] = scope[f.name] = v
                    overrides[f.name] = expression_text(v)
            overrides.update(fixed_ev(scope, len(runs)))
            runs.append(Run(len(runs), s, diagram, values, overrides))
    return runs


def _fixed_evaluator(spec: StudySpec):
    """set: entries as expression texts, evaluated with the run's factor values in scope."""
    items = list(spec.fixed.items())

    def evaluate(scope: dict[str, Any], run_id: int) -> dict[str, str]:
        names = dict(scope)
        out = {}
        for k, v in items:
            try:
                value = evaluate_value(v, Evaluator(names))
                out[k] = expression_text(value)
            except ExpressionError as exc:
                raise DiagramError(f"set: '{k}' (run {run_id}): {exc.message}", file=spec.file,
                                   line=spec.fixed_lines.get(k)) from None
            names[k] = value
        return out

    return evaluate


def factor_columns(spec: StudySpec) -> list[str]:
    return [f.name for f in spec.factors]


def column_kind(f: Factor) -> str:
    """The table type of a factor's column: 'int', 'float' or 'str'."""
    if f.kind in ("uniform", "normal", "lognormal"):
        return "float"
    if f.kind in ("integers", "seed"):
        return "int"
    labels = [table_value(lv.label) for lv in f.levels]
    if all(isinstance(x, int) and not isinstance(x, bool) for x in labels):
        return "int"
    if all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in labels):
        return "float"
    return "str"
