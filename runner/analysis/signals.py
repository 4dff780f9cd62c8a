"""Signals named by the analysis commands: ``block.port`` or one component ``block.port[i]`` of a compiled plan."""
from __future__ import annotations

import re
from dataclasses import dataclass

from quadflow.blocks.core.errors import QuadflowError

from ..plan.compiler import Plan
from ..model.suggest import did_you_mean

_SPEC = re.compile(r"^\s*(?P<name>[^\[\]\s]+)\.(?P<port>[A-Za-z_][A-Za-z0-9_]*)\s*(\[\s*(?P<index>\d+)\s*\])?\s*$")


class AnalysisError(QuadflowError):
    """Trim, linearization, frequency analysis or tuning cannot be done as asked (names what was expected)."""


@dataclass(frozen=True)
class Signal:
    """One analysis point: a plan slot and the components of it used (all of a vector, or one)."""

    label: str              # as given, e.g. 'plant.euler[1]'
    slot: int
    components: tuple       # flat indices into the slot's value
    shape: tuple            # the slot's shape

    @property
    def size(self) -> int:
        return len(self.components)

    def names(self) -> list[str]:
        """One name per channel: the label itself for a scalar or one component, else label[i]."""
        if self.shape in ((), (1,)) or self.label.endswith("]"):
            return [self.label]
        return [f"{self.label}[{i}]" for i in self.components]


def resolve(plan: Plan, spec: str, what: str = "signal") -> Signal:
    """The Signal for ``block.port`` or ``block.port[i]``; AnalysisError names the diagram and the choices.

    A signal is named as the connections name it: ``in.omega`` (a subsystem's inport run on its own) is the
    output of its Inport block, and any block with a single output may be named without its port. A scalar and a
    one-element vector are one signal: ``[0]`` picks the scalar itself."""
    m = _SPEC.match(str(spec))
    if not m:
        raise AnalysisError(f"{what} '{spec}': expected block.port or block.port[i]", file=plan.diagram.file)
    name, port, index = m.group("name"), m.group("port"), m.group("index")
    slot = next((s for s in plan.slots if s.block == name and s.port == port), None)
    if slot is None:                       # 'in.omega', 'gain' + '.k'...: a whole block name with one output
        whole = f"{name}.{port}"
        outs = [s for s in plan.slots if s.block == whole]
        if len(outs) == 1:
            slot = outs[0]
    if slot is None:
        labels = [s.label for s in plan.slots if s.block in plan.diagram.blocks]
        labels += [s.block for s in plan.slots if s.block.startswith("in.") and s.block in plan.diagram.blocks]
        hint = did_you_mean(f"{name}.{port}", labels)
        raise AnalysisError(f"{what} '{spec}': no such block output in the diagram{hint}", file=plan.diagram.file)
    size = 1
    for n in slot.shape:
        size *= n
    if index is None:
        comps = tuple(range(size))
    else:
        i = int(index)
        if i >= size:
            raise AnalysisError(f"{what} '{spec}': {slot.label} has {size} component{'s' if size > 1 else ''} "
                                f"({'only [0]' if size == 1 else f'0 to {size - 1}'})", file=plan.diagram.file)
        comps = (i,)
    return Signal(str(spec).strip(), slot.index, comps, tuple(slot.shape))


def resolve_all(plan: Plan, specs, what: str) -> list[Signal]:
    if isinstance(specs, str):
        specs = [specs]
    return [resolve(plan, s, what) for s in specs or []]


def seconds(value, what: str = "time"):
    """A time in seconds from a number or an expression such as '1/50' (the safe evaluator), exact."""
    from fractions import Fraction

    from quadflow.blocks.core.base import exact_time
    from quadflow.blocks.core.errors import ExpressionError

    from ..model.expr import Evaluator
    if isinstance(value, str):
        try:
            return _bounded(Fraction(value.strip()), what, value)
        except (ValueError, ZeroDivisionError):
            pass
        try:
            value = Evaluator({}).evaluate(value)
        except ExpressionError as exc:
            raise AnalysisError(f"{what}: expected a number of seconds, got {value!r} ({exc.message})") from None
    try:
        return _bounded(exact_time(value, what), what, value)
    except QuadflowError as exc:
        raise AnalysisError(exc.message) from None


def _bounded(t, what: str, given):
    """A time whose magnitude a double holds (1e999 is not a time: refused, as -1e999 is)."""
    if abs(t) > 1e300:
        raise AnalysisError(f"{what}: expected a finite number of seconds, got {given!r}")
    return t
