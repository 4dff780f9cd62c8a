"""One run of a diagram, the core of the Python API (runner/api.py): a source loaded (a path, YAML text or a
dict), compiled and checked, the tier chosen, simulated, and its results folder written."""
from __future__ import annotations

from pathlib import Path
from typing import Any

from quadflow.blocks.core.errors import QuadflowError

from ..plan.compiler import Plan, compile_diagram
from ..model.diagram import FlatDiagram, load_diagram
from ..plan.notices import check_units
from ..results.results import Results
from ..results.validate import check_solver_values, validate_plan

ENGINES = ("auto", "compiled", "interpreted")


def parse_overrides(pairs: list[str] | None) -> dict[str, str]:
    """``["kp=2", "sub.ki=0.5"]`` (the command line's --set) as {name: expression}."""
    out = {}
    for item in pairs or []:
        name, sep, value = item.partition("=")
        if not sep or not name.strip() or not value.strip():
            raise QuadflowError(f"--set expects name=value, got {item!r}")
        out[name.strip()] = value.strip()
    return out


Source = "str | Path | dict"


def diagram_source(source: Any, base: str | Path | None = None) -> tuple[Path, str | None]:
    """What a diagram source is: (the file, None) for a path, or (the name it stands for, its YAML text) for
    YAML text or a dict. A ``str`` is a path when it is one line ending in .yaml/.yml, else YAML text. Relative
    subsystem files and imports of text or a dict are looked up in ``base`` (default: the current folder).
    (A one-line str naming an existing file is a path too, so that it gets the file's own error.)"""
    if isinstance(source, Path):
        return source, None
    if isinstance(source, dict):
        import yaml
        try:
            text = yaml.safe_dump(_plain_data(source), sort_keys=False, width=120)
        except yaml.YAMLError as exc:
            raise QuadflowError(f"the diagram dict holds a value YAML cannot write: {exc}") from None
        return Path(base or Path.cwd()) / "<dict>.yaml", text
    if isinstance(source, str):
        one_line = "\n" not in source.strip()
        if one_line and (source.strip().lower().endswith((".yaml", ".yml")) or Path(source.strip()).is_file()):
            return Path(source.strip()), None
        from quadflow.blocks.core import limits
        if len(source) > limits.get("max_file_bytes"):
            raise QuadflowError(limits.exceeded("max_file_bytes", "the diagram text is too long"))
        return Path(base or Path.cwd()) / "<text>.yaml", source
    if hasattr(source, "to_dict"):            # a quadflow.Diagram built in Python
        return diagram_source(source.to_dict(), base)
    raise QuadflowError(f"a diagram is a path, YAML text or a dict, got {type(source).__name__}")


def _plain_data(v: Any) -> Any:
    """A dict of the diagram format with numpy values and exact fractions turned into YAML's plain values."""
    from fractions import Fraction

    import numpy as np
    if isinstance(v, dict):
        return {str(k): _plain_data(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain_data(x) for x in v]
    if isinstance(v, np.ndarray):
        return _plain_data(v.tolist())
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, Fraction):
        return f"{v.numerator}/{v.denominator}" if v.denominator != 1 else v.numerator
    return v


def load(source: Any, overrides: dict[str, str] | None = None, allow_imports_outside: bool = False,
         base: str | Path | None = None) -> FlatDiagram:
    """Load and flatten a diagram: a path, YAML text or a dict (see diagram_source); ``overrides`` are
    ``--set`` name=expression pairs."""
    path, text = diagram_source(source, base)
    return load_diagram(path, overrides, allow_imports_outside, text=text)


def compile(source: Any, overrides: dict[str, str] | None = None, stop: Any = None,  # noqa: A001
            allow_imports_outside: bool = False, strict_units: bool = False,
            base: str | Path | None = None) -> Plan:
    """Load and compile a diagram (a path, YAML text or a dict) into a checked, ordered plan; everything a run
    uses after its last step (metrics, plots) is checked here too, so that a run never fails late on what the
    YAML already showed. Wires whose port units differ are listed in ``plan.unit_problems``; with
    ``strict_units`` the first is a CompileError."""
    diagram = load(source, overrides, allow_imports_outside, base)
    check_solver_values(diagram, stop)
    plan = compile_diagram(diagram, stop=stop)
    check_units(plan, strict_units)
    validate_plan(plan)
    return plan


def make_simulation(plan: Plan, engine: str = "auto"):
    """The runnable form of ``plan`` in the chosen tier: ``interpreted`` (runner.interpreted.engine.Simulation), ``compiled``
    (runner.compiled.ctier.CompiledSimulation; a QuadflowError naming the blocks without kernels if it cannot be), or
    ``auto`` (compiled when every block has kernels and a C compiler is there, else interpreted). The result's
    ``engine_note`` says why an ``auto`` run stayed interpreted (None otherwise)."""
    if engine not in ENGINES:
        raise QuadflowError(f"--engine: expected one of {', '.join(ENGINES)}, got {engine!r}")
    note = None
    if engine != "interpreted":
        from ..compiled.ctier import CompiledSimulation, NotCompilable
        try:
            return CompiledSimulation(plan)
        except NotCompilable as exc:
            if engine == "compiled":
                raise QuadflowError(f"--engine compiled: {exc.message}") from None
            note = f"running interpreted: {exc.message}"
    from ..interpreted.engine import Simulation       # imported only when this tier runs
    sim = Simulation(plan)
    sim.engine_note = note
    return sim


def simulate(source: Any, overrides: dict[str, str] | None = None, stop: Any = None,
             progress: bool = False, raise_on_error: bool = True, *, base: str | Path | None = None,
             out: str | Path | None = None, formats: Any = None, plots: bool = True,
             allow_imports_outside: bool = False, engine: str = "auto") -> Results:
    """Run a diagram (a path, YAML text or a dict; relative files of text or a dict are found in ``base``) to
    its stop time and return its Results.

    With ``out``, the signals stream to that results folder's signals.h5 while the run goes (memory stays
    bounded whatever the run's length) and the folder is written whole at the end (``formats``: the other
    signal files, default npz and csv; ``plots``: the diagram's figures); the returned Results read from it.
    ``engine`` is the tier (see :func:`make_simulation`; ``auto`` by default, as on the command line). A run
    that fails midway still returns what it logged when ``raise_on_error`` is False (``results.status`` and
    ``results.error`` say why); otherwise the SimulationError is raised, with the partial results attached as
    ``err.results``."""
    from ..results.exports import FILES, parse_formats
    from ..results.rundir import RunFolder
    from ..results.results import check_output_size
    from ..results.store import HDF5Store, OutputError
    plan = compile(source, overrides, stop, allow_imports_outside=allow_imports_outside, base=base)
    formats = parse_formats(formats) if out is not None else formats
    check_output_size(plan, None if out is None else Path(out), formats)
    sim = make_simulation(plan, engine)
    if out is None:
        res = sim.run(progress=progress)
    else:
        with RunFolder(out) as folder:
            res = sim.run(progress=progress, store=folder.path(FILES["hdf5"]))
            if isinstance(res.error, OutputError):      # signals not kept (a full disk): out stays as it was
                if raise_on_error:
                    raise res.error
                return res
            res.extra["zero_crossing_events"] = len(sim.events)
            res.write_into(folder, plots=plots, formats=formats)
            target = folder.commit()
        res.store.close()
        res.store = HDF5Store.open(target / FILES["hdf5"])
    res.extra["zero_crossing_events"] = len(sim.events)
    res.events = [(t, sim.plan.crossing_blocks(fired)) for t, fired in sim.events]
    res.extra["time_events"] = len(sim.time_events)
    res.time_events = list(sim.time_events)      # (time, names of the blocks whose time event was handled)
    if raise_on_error and res.error is not None:
        res.error.results = res
        raise res.error
    return res
