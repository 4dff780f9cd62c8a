"""Checks made before the first step (by ``check``, and so by ``run``): every name a diagram gives for an
output, and the sections that are only used after the simulation (metrics, plots), so that a run never fails
after it has simulated because of something that could have been seen in the YAML."""
from __future__ import annotations

import math
from fractions import Fraction
from typing import Any

from quadflow.blocks.core import limits
from quadflow.blocks.core.errors import DiagramError, ParameterError

def validate_plan(plan) -> None:
    """Every check that needs the compiled plan (the logged signals and their shapes): metrics and plots."""
    from .metrics import validate_metrics
    from .plots import validate_plots
    d = plan.diagram
    shapes = {label: plan.slots[slot].shape for label, slot in plan.log_slots}
    span = (float(plan.solver.start), float(plan.solver.stop))
    check_time_grid(plan)
    try:
        validate_plots(d.plots, shapes, d.file)
        validate_metrics(d.extra.get("metrics"), shapes, d.file, d.metric_lines, span)
    except DiagramError as exc:
        raise _with_suggestion(exc, shapes) from None


def _with_suggestion(exc, shapes: dict) -> Exception:
    """A metrics or plots error naming an unknown kind, key or signal, with the nearest valid names added."""
    import re

    from .metrics import COMMON_KEYS, KIND_KEYS, KINDS
    from .plots import PLOT_KEYS
    from ..model.suggest import did_you_mean
    msg = exc.message
    tries = [(r"unknown kind '([^']*)'", KINDS),
             (r"(\w+) takes no '([^']*)'", None),
             (r"unknown key '([^']*)' \(a plot takes", sorted(PLOT_KEYS)),
             (r"signal '([^']*)' is not logged", sorted(shapes))]
    for pattern, names in tries:
        m = re.search(pattern, msg)
        if not m:
            continue
        if names is None:                  # a key the metric kind does not take
            word, names = m.group(2), sorted(COMMON_KEYS | KIND_KEYS.get(m.group(1), set()))
        else:
            word = m.group(1)
        hint = did_you_mean(word, names)
        if hint and "did you mean" not in msg:
            exc.message = msg + hint
            exc.args = (exc.message,)
        break
    return exc


def check_solver_values(diagram, stop: Any = None) -> None:
    """Every number of the solver section (and --stop) fits a float: a stop of 10**400 or a step of 1e-400 is
    refused here, with its line, instead of overflowing inside the compiler."""
    _check_solver_names(diagram)
    values = dict(diagram.solver)
    if stop is not None:
        values["--stop"] = stop
    for key, v in values.items():
        if isinstance(v, bool) or not isinstance(v, (int, float, Fraction)):
            continue
        try:
            f = float(v)
        except OverflowError:
            f = math.inf
        if not math.isfinite(f) or (f == 0.0 and v != 0):
            what = key if key == "--stop" else f"solver.{key}"
            raise ParameterError(f"{what}: {'too large' if f else 'too small'} for a float time in seconds",
                                 file=None if key == "--stop" else diagram.file,
                                 line=None if key == "--stop" else diagram.solver_where.get(key))


def _check_solver_names(diagram) -> None:
    """An unknown solver setting or method gets the nearest valid names, with its line."""
    import re

    from ..plan.compiler import _solver
    from ..plan.solvers import ALIASES, SOLVERS
    from ..model.suggest import did_you_mean
    method = diagram.solver.get("method")
    if method is not None:
        names = list(SOLVERS) + list(ALIASES)
        if str(method).lower() not in names:
            raise ParameterError(f"solver.method: unknown method '{method}'{did_you_mean(str(method), names)} "
                                 f"(methods: {', '.join(names)})", file=diagram.file,
                                 line=diagram.solver_where.get("method"))
    try:
        _solver(diagram, None)
    except ParameterError as exc:
        m = re.match(r"solver\.(\w+): unknown solver setting; expected one of (.*)$", exc.message)
        if m:
            exc.message += did_you_mean(m.group(1), m.group(2).split(", "))
            exc.args = (exc.message,)
            raise exc from None
        # any other problem of the section is the compiler's to report, in its order


def check_time_grid(plan) -> None:
    """The run's schedule can be counted and its times told apart: the last tick of the common time base fits
    the scheduler's integer counter, and every step and period is above the float resolution at the stop time."""
    sv, d = plan.solver, plan.diagram
    last = sv.stop / plan.base
    if last > limits.get("max_schedule_ticks"):
        raise ParameterError(limits.exceeded(
            "max_schedule_ticks", f"the run needs {float(last):.3g} ticks of its time base {plan.base} s "
                                  f"(stop {float(sv.stop):g} s over the common base of its step and sample times)"),
            file=d.file, line=d.solver_where.get("stop"))
    periods = [("solver.step", sv.step, d.solver_where.get("step"))] + [
        (f"sample time {g.period}", g.period, None) for g in plan.groups] + [
        ("log.interval", sv.log_interval, d.solver_where.get("log_interval"))]
    t_end = float(sv.stop)
    for what, p, line in periods:
        if p and float(t_end - float(p)) == t_end:
            raise ParameterError(f"{what}: {float(p):g} s is below the float resolution at the stop time "
                                 f"{t_end:g} s (steps there would not advance time)", file=d.file, line=line)
