"""What a run should tell its user before it starts: settings taken by default, an empty log, and wires whose
port units differ (warnings, or an error under ``strict_units``)."""
from __future__ import annotations

from quadflow.blocks.core.errors import CompileError

from .compiler import Plan


def solver_notes(plan: Plan, stop_given: bool = False) -> list[str]:
    """One note for the solver settings the diagram left to their defaults (method, step, stop); ``stop_given``:
    the stop time came from the caller (``--stop``)."""
    given = plan.diagram.solver
    s = plan.solver
    taken = []
    if "method" not in given:
        taken.append(f"method {s.method}")
    if "step" not in given and not s.table.adaptive:
        taken.append(f"step {float(s.step):g} s")
    if "stop" not in given and not stop_given:
        taken.append(f"stop {float(s.stop):g} s")
    if not taken:
        return []
    what = "no 'solver:' section" if not given else "solver settings not given"
    return [f"{plan.diagram.file}: {what}: using {', '.join(taken)} (set them in 'solver: {{method, step, stop}}')"]


def log_notes(plan: Plan) -> list[str]:
    if plan.log_slots:
        return []
    return [f"{plan.diagram.file}: nothing is logged: add a 'log: [block.port, ...]' section or a Scope block "
            f"to record signals"]


def unit_warnings(plan: Plan) -> list[str]:
    return [f"{w.file}:{w.line}: {msg}" if w.line else f"{w.file}: {msg}" for msg, w in plan.unit_problems]


def check_units(plan: Plan, strict: bool) -> None:
    """Under ``strict``, the first unit mismatch is a CompileError (file, line of the wire)."""
    if strict and plan.unit_problems:
        msg, where = plan.unit_problems[0]
        more = len(plan.unit_problems) - 1
        raise CompileError(msg + (f" (and {more} more)" if more else ""), file=where.file, line=where.line)
