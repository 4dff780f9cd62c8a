"""`quadflow sweep` and ``quadflow.sweep``: the short form of a study: a diagram over a grid of parameter values.

In Python, ``quadflow.sweep(diagram, kp=[1, 2, 4], ki=[0.1, 0.5])`` runs the full factorial of the named
parameters' values (here 6 runs) and returns a pandas DataFrame, one row per run: the parameter values, the
run's status and the diagram's metrics (its ``metrics:``, else the final value of each scalar logged signal).
On the command line:

``--grid NAME=EXPR[,EXPR...]`` gives one factor: each comma-separated expression (commas inside brackets and
calls do not separate) is a level; a single expression whose value is a list or an array gives its elements
as the levels (``kp=linspace(1,4,3)`` is three levels, ``wind=[[0,0,0],[1,0,0]]`` two vector levels). ``--set``
fixes other parameters, ``--samples`` with ``--seed-factor NAME`` repeats each cell with drawn seeds. Both are
a study (runner/studies/study): its executor is chosen by the sweep's size (a few seconds of runs in this process,
more on a local Dask cluster), and the command line writes the study's folder, table, summaries and plots."""
from __future__ import annotations

import contextlib
import tempfile
from pathlib import Path
from typing import Any

from quadflow.blocks.core.errors import ExpressionError, QuadflowError

from .study_cli import add_run_options, run_and_report


def split_top_level(text: str) -> list[str]:
    """Split at commas that are not inside brackets, parentheses or quotes."""
    items, depth, quote, start = [], 0, "", 0
    for i, ch in enumerate(text):
        if quote:
            if ch == quote:
                quote = ""
        elif ch in "'\"":
            quote = ch
        elif ch in "([{":
            depth += 1
        elif ch in ")]}":
            depth -= 1
        elif ch == "," and depth == 0:
            items.append(text[start:i])
            start = i + 1
    items.append(text[start:])
    return [s.strip() for s in items]


def parse_grid(items: list[str]) -> dict[str, list[str] | str]:
    """``--grid`` arguments as a study's factors: {name: [expr, ...]} or {name: "expr"} (levels from its value)."""
    grid: dict[str, list[str] | str] = {}
    for item in items:
        name, sep, values = item.partition("=")
        name = name.strip()
        if not sep or not name or not values.strip():
            raise QuadflowError(f"--grid expects NAME=EXPR[,EXPR...] (e.g. kp=1,2,4 or kp=linspace(1,4,3)), "
                                f"got {item!r}")
        if name in grid:
            raise QuadflowError(f"--grid {name}: given twice")
        exprs = split_top_level(values)
        if any(not e for e in exprs):
            raise QuadflowError(f"--grid {name}: an empty value in {values!r}")
        for e in exprs:
            try:
                _evaluator()().evaluate(e)
            except ExpressionError as exc:
                raise QuadflowError(f"--grid {name}: {exc.message}") from None
        grid[name] = exprs if len(exprs) > 1 else exprs[0]
    if not grid:
        raise QuadflowError("sweep needs at least one --grid NAME=EXPR[,EXPR...]")
    return grid


def parse_fixed(items: list[str]) -> dict[str, str]:
    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name.strip() or not value.strip():
            raise QuadflowError(f"--set expects NAME=EXPR, got {item!r}")
        try:
            _evaluator()().evaluate(value.strip())
        except ExpressionError as exc:
            raise QuadflowError(f"--set {name.strip()}: {exc.message}") from None
        out[name.strip()] = value.strip()
    return out


def sweep_study(file: str | Path, grid: dict, fixed: dict | None = None, stop: float | None = None,
                samples: int = 1, seed_factor: str | None = None, seed: int = 0) -> dict:
    """The study mapping a sweep stands for."""
    factors: dict = dict(grid)
    if seed_factor:
        if seed_factor in factors:
            raise QuadflowError(f"--seed-factor {seed_factor}: it is a --grid factor already")
        factors[seed_factor] = {"seed": True}
    elif samples > 1:
        raise QuadflowError("--samples needs --seed-factor NAME (the diagram parameter that seeds its noise)")
    study: dict = {"study": f"{Path(file).stem}-sweep", "diagram": str(Path(file).resolve()), "factors": factors,
                   "samples": samples, "seed": seed}
    if fixed:
        study["set"] = dict(fixed)
    if stop is not None:
        study["stop"] = stop
    return study


def sweep(diagram: Any, grid: dict | None = None, /, *, out: str | Path | None = None, stop: Any = None,
          fixed: dict | None = None, metrics: list | None = None, samples: int = 1, seed_factor: str | None = None,
          draw_seed: int = 0, executor: str = "auto", workers: int | None = None, scheduler: str | None = None,
          security: Any = None, engine: str | None = None, progress: bool = False, plots: bool = False,
          overwrite: bool = False, log: Any = None, **levels: Any):
    """Run ``diagram`` (a path, YAML text, a dict or a quadflow.Diagram) for every combination of the given
    parameter values and return the table (a pandas DataFrame, one row per run: run_id, sample, the
    parameters, status, error, wall_s, tier, worker, session, the metrics).

    The parameters are keyword arguments (``kp=[1, 2, 4]``; a single number is one level; a string is an
    expression, whose elements are the levels when it is not in a list: ``kp="linspace(1, 4, 3)"``) or, for names that are also this function's own, the ``grid`` mapping.
    ``fixed``: parameters set for every run; ``stop``: the stop time of every run; ``metrics``: the metric
    names (of the diagram's ``metrics:``) or specs to tabulate; ``samples`` with ``seed_factor``: runs per
    grid cell with seeds drawn from ``draw_seed`` (a diagram parameter named ``seed`` is a keyword like any
    other). ``out``: the study folder to write (results, summaries, plots with
    ``plots``); without it the study runs in a temporary folder removed afterwards. ``executor``,
    ``workers``, ``scheduler``, ``security``, ``engine``, ``progress`` and ``log`` are quadflow.study's. A
    diagram given as text, a dict or a Diagram is written to a temporary file first (so the files it names
    must be given by absolute path)."""
    from ..run.simulate import diagram_source
    from .study import study
    factors = {**(grid or {}), **levels}
    if not factors:
        raise QuadflowError("sweep needs at least one parameter and its values, e.g. sweep(diagram, kp=[1, 2])")
    overlap = set(grid or {}) & set(levels)
    if overlap:
        raise QuadflowError(f"sweep: '{sorted(overlap)[0]}' is given twice (in grid and as a keyword)")
    with contextlib.ExitStack() as stack:
        path, text = diagram_source(diagram)
        if text is not None:
            scratch = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="quadflow-sweep-")))
            name = "diagram.yaml"
            if isinstance(diagram, (dict,)) or hasattr(diagram, "to_dict"):
                src = diagram if isinstance(diagram, dict) else diagram.to_dict()
                if isinstance(src.get("diagram"), str) and src["diagram"].isidentifier():
                    name = f"{src['diagram']}.yaml"
            path = scratch / name
            path.write_text(text)
        spec = sweep_study(path, {k: _levels(k, v) for k, v in factors.items()},
                           {k: _expression(k, v) for k, v in (fixed or {}).items()}, stop, samples, seed_factor,
                           draw_seed)
        if metrics is not None:
            spec["metrics"] = list(metrics)
        folder = out
        if folder is None:
            folder = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="quadflow-sweep-"))) / "study"
        table = study(spec, folder, executor=executor, workers=workers, scheduler=scheduler, security=security,
                      engine=engine, progress=progress, plots=plots, overwrite=overwrite, log=log)
        if out is None:
            table.attrs["folder"] = None        # the temporary folder is gone with this call
    return table


def _levels(name: str, values: Any) -> list | str:
    """A parameter's values as a study's grid levels (numbers stay numbers, strings are expressions)."""
    import numpy as np
    if isinstance(values, np.ndarray):
        values = values.tolist()
    if isinstance(values, str):
        return values               # one expression: its value's elements are the levels (as after --grid)
    if isinstance(values, (range, tuple)):
        values = list(values)
    if not isinstance(values, list):
        values = [values]
    if not values:
        raise QuadflowError(f"sweep: {name}: expected at least one value, got an empty list")
    return [_expression(name, v) for v in values]


def _expression(name: str, v: Any) -> Any:
    import numpy as np
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, bool) or v is None or not isinstance(v, (int, float, str, list)):
        raise QuadflowError(f"sweep: {name}: expected numbers, lists of numbers or expressions, got {v!r}")
    return v


def add_parser(sub) -> None:
    p = sub.add_parser("sweep", help="run a diagram over a grid of parameter values (a study's short form)",
                       description="Run FILE for every combination of the --grid values on a local Dask cluster "
                                   "(or --scheduler) and write the study folder: results.parquet/.csv with "
                                   "each run's parameters, status and metrics, summaries and plots.")
    p.add_argument("file", help="the diagram (.yaml)")
    p.add_argument("--grid", action="append", default=[], metavar="NAME=EXPR[,EXPR...]",
                   help="the levels of one parameter (repeat for a product grid); one expression whose value "
                        "is a list gives its elements, e.g. kp=linspace(1,4,3)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=EXPR", help="fix a parameter for every run")
    p.add_argument("--stop", type=float, help="stop time for every run (s)")
    p.add_argument("--samples", type=int, default=1, help="runs per grid cell, with seeds drawn for "
                   "--seed-factor")
    p.add_argument("--seed-factor", metavar="NAME", help="the diagram parameter that gets a drawn seed per sample")
    p.add_argument("--seed", type=int, default=0, help="the sweep's seed (the drawn seeds derive from it)")
    add_run_options(p)
    p.set_defaults(func=_cmd)


def _cmd(args) -> int:
    study = sweep_study(args.file, parse_grid(args.grid), parse_fixed(args.set), args.stop, args.samples,
                        args.seed_factor, args.seed)
    return run_and_report(study, args)


def _evaluator():
    """runner.model.expr.Evaluator, imported when an expression is evaluated (so that --help stays quick)."""
    from ..model.expr import Evaluator
    return Evaluator
