"""The structure of a fuzzy inference system: membership functions, variables, rules, the FIS and its checks.

The semantics of evaluating one are in ``inference.py`` (the module that compiles a FIS into an evaluator);
reading and writing ``.fis`` and YAML forms are in ``fis_format.py``; the error and the membership functions'
kinds, which the evaluator uses too, in ``membership.py``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Mapping, Sequence

from .membership import MF_PARAMS, SUGENO_MF, FISError, _compile_mf

# ------------------------------------------------------------------------------------- membership functions


@dataclass(frozen=True)
class MF:
    """A membership function: a name, a MATLAB type name and its parameters (MATLAB order)."""

    name: str
    type: str
    params: tuple

    def __post_init__(self):
        if self.type not in MF_PARAMS:
            raise FISError(f"MF '{self.name}': unknown type {self.type!r} (known: {', '.join(MF_PARAMS)})")
        try:
            params = tuple(float(v) for v in self.params)
        except (TypeError, ValueError):
            raise FISError(f"MF '{self.name}': parameters must be numbers, got {self.params!r}") from None
        if not all(math.isfinite(v) for v in params):
            raise FISError(f"MF '{self.name}': parameters must be finite, got {list(params)}")
        object.__setattr__(self, "params", params)
        n = MF_PARAMS[self.type]
        if n is not None and len(params) != n:
            raise FISError(f"MF '{self.name}': {self.type} takes {n} parameters, got {len(params)}")
        problem = _mf_problem(self.type, params)
        if problem:
            raise FISError(f"MF '{self.name}': {self.type} {list(params)}: {problem}")

    def __call__(self, x: float) -> float:
        """The membership degree at x (not for constant/linear Sugeno outputs)."""
        return _compile_mf(self.type, self.params)(float(x))


def _mf_problem(kind: str, p: tuple) -> str | None:
    if kind == "trimf" and not p[0] <= p[1] <= p[2]:
        return "needs a <= b <= c"
    if kind == "trapmf" and not (p[0] <= p[1] and p[2] <= p[3]):
        return "needs a <= b and c <= d"
    if kind == "gaussmf" and p[0] == 0:
        return "sigma must not be 0"
    if kind == "gauss2mf" and (p[0] == 0 or p[2] == 0):
        return "sigma1 and sigma2 must not be 0"
    if kind == "gbellmf" and p[0] == 0:
        return "a must not be 0"
    if kind == "linear" and len(p) < 1:
        return "needs at least the constant term"
    return None


# ---------------------------------------------------------------------------------------- variables, rules


@dataclass(frozen=True)
class Variable:
    """An input or output: a name, its universe (lo, hi) and its MFs in order (MF index 1 is mfs[0])."""

    name: str
    range: tuple
    mfs: tuple

    def __post_init__(self):
        try:
            lo, hi = (float(v) for v in self.range)
        except (TypeError, ValueError):
            raise FISError(f"variable '{self.name}': range must be two numbers [lo hi], "
                           f"got {self.range!r}") from None
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise FISError(f"variable '{self.name}': range must be finite with lo < hi, got [{lo:g} {hi:g}]")
        object.__setattr__(self, "range", (lo, hi))
        object.__setattr__(self, "mfs", tuple(self.mfs))
        names = [m.name for m in self.mfs]
        dup = _first_duplicate(names)
        if dup is not None:
            raise FISError(f"variable '{self.name}': two MFs are named '{dup}'")

    def mf_index(self, name: str) -> int:
        """The 1-based index of the MF called ``name``."""
        for k, m in enumerate(self.mfs, 1):
            if m.name == name:
                return k
        raise FISError(f"variable '{self.name}' has no MF '{name}' (its MFs: "
                       f"{', '.join(m.name for m in self.mfs) or 'none'})")


@dataclass(frozen=True)
class Rule:
    """A rule in MATLAB's index form: antecedent (one per input), consequent (one per output), weight, connection
    (1 AND, 2 OR)."""

    antecedent: tuple
    consequent: tuple
    weight: float = 1.0
    connection: int = 1

    def __post_init__(self):
        for what in ("antecedent", "consequent"):
            vals = getattr(self, what)
            try:
                ints = tuple(int(v) for v in vals)
            except (TypeError, ValueError):
                raise FISError(f"rule {what} must be integers, got {vals!r}") from None
            if any(float(v) != i for v, i in zip(vals, ints)):
                raise FISError(f"rule {what} must be integers, got {list(vals)}")
            object.__setattr__(self, what, ints)
        w = float(self.weight)
        if not 0.0 <= w <= 1.0:
            raise FISError(f"rule weight must be in [0, 1], got {self.weight!r}")
        object.__setattr__(self, "weight", w)
        if self.connection not in (1, 2):
            raise FISError(f"rule connection must be 1 (AND) or 2 (OR), got {self.connection!r}")
        object.__setattr__(self, "connection", int(self.connection))


def check_rule(rule: Rule, inputs: Sequence[Variable], outputs: Sequence[Variable], fis_type: str) -> None:
    """Raise FISError if ``rule`` does not fit the inputs/outputs (counts, index ranges)."""
    if len(rule.antecedent) != len(inputs):
        raise FISError(f"rule has {len(rule.antecedent)} input indices, the system has {len(inputs)} inputs")
    if len(rule.consequent) != len(outputs):
        raise FISError(f"rule has {len(rule.consequent)} output indices, the system has {len(outputs)} outputs")
    for what, idx, vars_ in (("input", rule.antecedent, inputs), ("output", rule.consequent, outputs)):
        for k, (i, v) in enumerate(zip(idx, vars_), 1):
            if abs(i) > len(v.mfs):
                raise FISError(f"rule {what} {k} ('{v.name}'): MF index {i} out of range "
                               f"(it has {len(v.mfs)} MFs; 0 = don't care, negative = NOT)")
            if what == "output" and i < 0 and fis_type == "sugeno":
                raise FISError(f"rule output {k} ('{v.name}'): a Sugeno consequent cannot be negated")
    if not any(rule.consequent):
        raise FISError("rule acts on no output (all output indices are 0)")


# --------------------------------------------------------------------------------------------------- FIS

FIS_TYPES = ("mamdani", "sugeno")
AND_METHODS = ("min", "prod")
OR_METHODS = ("max", "probor")
IMP_METHODS = ("min", "prod")
AGG_METHODS = ("max", "sum", "probor")
MAMDANI_DEFUZZ = ("centroid", "bisector", "mom", "som", "lom")
SUGENO_DEFUZZ = ("wtaver", "wtsum")


@dataclass(frozen=True)
class FIS:
    """A fuzzy inference system; see the module docstring for the semantics."""

    name: str
    inputs: tuple
    outputs: tuple
    rules: tuple
    type: str = "mamdani"
    and_method: str = "min"
    or_method: str = "max"
    imp_method: str = "min"
    agg_method: str = "max"
    defuzz_method: str = "centroid"
    _cache: dict = field(default_factory=dict, init=False, repr=False, compare=False, hash=False)

    def __post_init__(self):
        for name in ("inputs", "outputs", "rules"):
            object.__setattr__(self, name, tuple(getattr(self, name)))
        check_methods(self.type, self.and_method, self.or_method, self.imp_method, self.agg_method,
                      self.defuzz_method)
        if not self.inputs:
            raise FISError("a FIS needs at least one input")
        if not self.outputs:
            raise FISError("a FIS needs at least one output")
        names = [v.name for v in self.inputs + self.outputs]
        dup = _first_duplicate(names)
        if dup is not None:
            raise FISError(f"two variables are named '{dup}'")
        for role, vars_ in (("input", self.inputs), ("output", self.outputs)):
            for v in vars_:
                for m in v.mfs:
                    check_mf_role(v.name, m, role, self.type, len(self.inputs))
        for k, r in enumerate(self.rules, 1):
            try:
                check_rule(r, self.inputs, self.outputs, self.type)
            except FISError as exc:
                raise FISError(f"rule {k}: {exc.message}") from None

    def evaluator(self, method: str = "exact", points: int = 101) -> "Evaluator":  # noqa: F821
        """The compiled evaluator for ``method`` (exact|sampled) and ``points`` samples (cached)."""
        from .inference import Evaluator

        key = (method, int(points))
        ev = self._cache.get(key)
        if ev is None:
            ev = self._cache[key] = Evaluator(self, method, points)
        return ev

    def evaluate(self, values: Sequence[float] | Mapping[str, float], method: str = "exact",
                 points: int = 101) -> tuple:
        """The outputs for one set of inputs (a sequence in input order, or a mapping name -> value)."""
        if isinstance(values, Mapping):
            missing = [v.name for v in self.inputs if v.name not in values]
            if missing:
                raise FISError(f"no value given for input(s) {', '.join(missing)}")
            extra = [k for k in values if k not in {v.name for v in self.inputs}]
            if extra:
                raise FISError(f"unknown input(s) {', '.join(map(str, extra))}")
            values = [values[v.name] for v in self.inputs]
        values = [float(v) for v in values]
        if len(values) != len(self.inputs):
            raise FISError(f"expected {len(self.inputs)} input values, got {len(values)}")
        return self.evaluator(method, points)(*values)


def check_methods(fis_type, and_m, or_m, imp, agg, defuzz) -> None:
    """Raise FISError naming the first unknown method."""
    if fis_type not in FIS_TYPES:
        raise FISError(f"FIS type must be one of {', '.join(FIS_TYPES)}, got {fis_type!r}")
    for what, value, allowed in (("AND method", and_m, AND_METHODS), ("OR method", or_m, OR_METHODS),
                                 ("implication method", imp, IMP_METHODS),
                                 ("aggregation method", agg, AGG_METHODS),
                                 ("defuzzification method", defuzz,
                                  MAMDANI_DEFUZZ if fis_type == "mamdani" else SUGENO_DEFUZZ)):
        if value not in allowed:
            raise FISError(f"{what} must be one of {', '.join(allowed)} for a {fis_type} FIS, got {value!r}")


def check_mf_role(var: str, m: MF, role: str, fis_type: str, n_inputs: int) -> None:
    """Raise FISError if MF ``m`` of variable ``var`` does not suit its role (input/output) and the FIS type."""
    if role == "input" or fis_type == "mamdani":
        if m.type in SUGENO_MF:
            raise FISError(f"{role} '{var}' MF '{m.name}': {m.type} is a Sugeno output MF"
                           + ("" if role == "input" else ", this FIS is Mamdani"))
        return
    if m.type not in SUGENO_MF:
        raise FISError(f"output '{var}' MF '{m.name}': a Sugeno output MF is constant or linear, got {m.type}")
    if m.type == "linear" and len(m.params) != n_inputs + 1:
        raise FISError(f"output '{var}' MF '{m.name}': linear takes {n_inputs + 1} parameters "
                       f"(one per input, then the constant), got {len(m.params)}")


def mf_values(mf: MF, xs: Sequence[float]) -> list:
    """The MF evaluated at each x (for plots and tables)."""
    f = _compile_mf(mf.type, mf.params)
    return [f(float(x)) for x in xs]


def _first_duplicate(names: Sequence[str]) -> str | None:
    """The first name that occurs twice (linear in the count: .fis files may hold many MFs)."""
    seen: set[str] = set()
    for n in names:
        if n in seen:
            return n
        seen.add(n)
    return None
