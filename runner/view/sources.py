"""What a workbench page shows, read from disk: a results folder (run.json, signals.h5, metrics.json), a study
folder (study.json, results.parquet, the kept signals), or a diagram file. Whatever cannot be read (a truncated
signals file, a diagram moved since the run, a study with no finished run) becomes a note the page shows,
never a traceback; only a path that is none of these is an error."""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from quadflow.blocks.core.errors import QuadflowError

from ..model.outputs import RECORD
from ..plan.compiler import Plan

STUDY_RECORD = "study.json"
STUDY_TABLE = "results.parquet"
DIAGRAM_SUFFIXES = (".yaml", ".yml")


class ViewError(QuadflowError):
    """A path the workbench cannot show: missing, or neither a results folder, a study folder nor a diagram."""


@dataclass
class Run:
    """One run's signals and record. ``data`` maps each logged label to its array (rows, *shape)."""

    name: str
    folder: Path | None
    record: dict
    metrics: dict
    time: np.ndarray
    data: dict[str, np.ndarray]
    plan: Plan | None = None
    notes: list[str] = field(default_factory=list)

    @property
    def status(self) -> str:
        return str(self.record.get("status", "unknown"))

    @property
    def labels(self) -> list[str]:
        return list(self.data)


@dataclass
class Study:
    """A study folder: its record, its table (a pandas DataFrame), the factor and metric columns, and the kept
    signals of the runs that kept some (as Runs named ``run N``)."""

    name: str
    folder: Path
    record: dict
    table: Any
    factors: list[str]
    metrics: list[str]
    runs: dict[int, Run]
    plan: Plan | None = None
    notes: list[str] = field(default_factory=list)


@dataclass
class Sources:
    """Everything one page shows: runs (one, or several to compare), a study, and the diagram drawn."""

    runs: list[Run] = field(default_factory=list)
    study: Study | None = None
    plan: Plan | None = None
    diagram_file: str | None = None
    notes: list[str] = field(default_factory=list)

    @property
    def title(self) -> str:
        if self.study is not None:
            return f"study {self.study.name}"
        if self.runs:
            return " vs ".join(r.name for r in self.runs)
        return self.plan.diagram.name if self.plan is not None else "quadflow"


def kind_of(path: Path) -> str:
    """'run', 'study' or 'diagram'; a ViewError naming the path otherwise."""
    if not path.exists():
        raise ViewError(f"{path}: no such file or folder")
    if path.is_dir():
        if (path / RECORD).is_file():
            return "run"
        if (path / STUDY_RECORD).is_file():
            return "study"
        raise ViewError(f"{path}: not a results folder (no {RECORD}) nor a study folder (no {STUDY_RECORD})")
    if path.suffix.lower() in DIAGRAM_SUFFIXES:
        return "diagram"
    raise ViewError(f"{path}: not a results folder, a study folder or a diagram (.yaml)")


def read(paths: list[str | Path]) -> Sources:
    """The sources of a page: one diagram, one study folder, or one or more results folders."""
    if not paths:
        raise ViewError("view: give a results folder, several to compare, a study folder or a diagram")
    paths = [Path(p) for p in paths]
    kinds = [kind_of(p) for p in paths]
    if len(paths) > 1 and set(kinds) != {"run"}:
        odd = next(p for p, k in zip(paths, kinds) if k != "run")
        raise ViewError(f"{odd}: only results folders can be compared (give one study folder or one diagram "
                        f"on its own)")
    src = Sources()
    if kinds[0] == "diagram":
        src.plan, note = _compile(paths[0])
        src.diagram_file = str(paths[0])
        if note:
            raise ViewError(note)
        return src
    if kinds[0] == "study":
        src.study = read_study(paths[0])
        src.plan = src.study.plan
        src.notes += src.study.notes
        return src
    names = _run_names(paths)
    for path, name in zip(paths, names):
        src.runs.append(read_run(path, name))
    src.plan = next((r.plan for r in src.runs if r.plan is not None), None)
    src.diagram_file = next((r.record.get("file") for r in src.runs if r.plan is not None), None)
    return src


def _run_names(paths: list[Path]) -> list[str]:
    """Each folder's name; with as many parent folders as it takes to tell them apart."""
    parts = [p.resolve().parts for p in paths]
    for depth in range(1, max(len(p) for p in parts) + 1):
        names = ["/".join(p[-depth:]) for p in parts]
        if len(set(names)) == len(names):
            return names
    return [f"{n} ({i + 1})" for i, n in enumerate(names)]


def _compile(file: str | Path) -> tuple[Plan | None, str | None]:
    """The compiled diagram, or (None, why not)."""
    from ..run.simulate import compile as compile_diagram
    try:
        return compile_diagram(str(file)), None
    except QuadflowError as exc:
        return None, f"the diagram {file} cannot be loaded: {exc}"
    except OSError as exc:
        return None, f"the diagram {file} cannot be read: {exc.strerror or exc}"


def _read_json(path: Path, notes: list[str]) -> dict:
    try:
        value = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        notes.append(f"{path.name} cannot be read: {exc}")
        return {}
    if not isinstance(value, dict):
        notes.append(f"{path.name} does not hold a JSON object")
        return {}
    return value


def read_run(folder: Path, name: str) -> Run:
    """A results folder: its record, metrics and signals, and the diagram (from the record's ``file``) when it
    can still be loaded."""
    notes: list[str] = []
    record = _read_json(folder / RECORD, notes)
    metrics = _read_json(folder / "metrics.json", notes) if (folder / "metrics.json").is_file() else {}
    status = record.get("status", "unknown")
    if status != "completed":
        stop = (record.get("solver") or {}).get("stop")
        at = record.get("stopped_at")
        notes.append(f"{name}: the run is {status}" + (f", stopped at t = {at:g} s" if isinstance(at, (int, float))
                                                        else "") + (f" of {stop:g} s" if isinstance(stop, (int, float))
                                                                    else "")
                     + (f": {record['error']}" if record.get("error") else ""))
    for f in record.get("failures") or []:
        notes.append(f"{name}: {f.get('output', 'an output')} was not written: {f.get('error', '')}")
    time, data = np.zeros(0), {}
    h5 = folder / "signals.h5"
    if not h5.is_file():
        notes.append(f"{name}: no signals.h5 in {folder}: no signals to show")
    else:
        try:
            time, data = _read_h5(h5)
        except (OSError, KeyError, ValueError) as exc:
            notes.append(f"{name}: {h5} cannot be read ({exc}); its signals are not shown")
    if not len(time) and data:
        notes.append(f"{name}: the run logged no rows")
    plan = None
    file = record.get("file")
    if file:
        plan, why = _compile(file)
        if why:
            notes.append(f"{name}: {why}; units and the drawing are not shown")
        elif record.get("sha256") and plan.diagram.digest() != record["sha256"]:
            notes.append(f"{name}: the diagram's files changed since this run; the drawing is of the files as "
                         f"they are now")
    return Run(name, folder, record, metrics, time, data, plan, notes)


def _read_h5(path: Path) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    import h5py
    with h5py.File(path, "r") as f:
        labels = [str(x) for x in f.attrs["labels"]]
        time = np.asarray(f["time"][()], dtype=float)
        data = {lab: np.asarray(f[lab][()], dtype=float) for lab in labels}
    n = min([len(time)] + [len(a) for a in data.values()])       # a file cut short mid-write: the common rows
    return time[:n], {k: v[:n] for k, v in data.items()}


def read_study(folder: Path, plans: dict | None = None) -> Study:
    """A study folder: study.json, the table (results.parquet, or the parts of a study still running or
    interrupted) and the kept signals of each run. ``plans``: compiled diagrams by file, kept between calls
    (a page rewritten while the study goes compiles its diagram once)."""
    import pandas as pd
    notes: list[str] = []
    record = _read_json(folder / STUDY_RECORD, notes)
    table = None
    try:
        if (folder / STUDY_TABLE).is_file():
            table = pd.read_parquet(folder / STUDY_TABLE)
        else:
            parts = sorted((folder / "parts").glob("*.parquet")) if (folder / "parts").is_dir() else []
            if parts:
                table = pd.concat([pd.read_parquet(p) for p in parts], ignore_index=True).sort_values("run_id")
                notes.append(f"the study has no {STUDY_TABLE} yet: the rows of its {len(parts)} finished parts "
                             f"are shown")
    except (OSError, ValueError) as exc:
        notes.append(f"the study's table cannot be read: {exc}")
    if table is None:
        table = pd.DataFrame({"run_id": pd.Series([], dtype="int64")})
        notes.append(f"{folder}: the study has no finished run yet")
    design = record.get("design") or {}
    factors = [f["name"] for f in design.get("factors", []) if isinstance(f, dict) and f.get("name") in table]
    metrics = [m for m in record.get("metrics", []) if m in table]
    if "status" in table and len(table):
        bad = table[table["status"] != "completed"]
        if len(bad):
            notes.append(f"{len(bad)} of {len(table)} runs did not complete (their rows say why)")
    runs: dict[int, Run] = {}
    if "signals" in table:
        from ..studies.study_store import load_signals
        for rid, where in zip(table["run_id"], table["signals"]):
            if not isinstance(where, str) or not where:
                continue
            try:
                sig = load_signals(folder, int(rid))
            except (QuadflowError, OSError, KeyError, ValueError) as exc:
                notes.append(f"run {rid}: its kept signals cannot be read ({exc})")
                continue
            time = np.asarray(sig.pop("time", np.zeros(0)), dtype=float)
            if not len(time):
                continue
            data = {k: np.asarray(v, dtype=float)[:len(time)] for k, v in sig.items()}
            runs[int(rid)] = Run(f"run {int(rid)}", None, {}, {}, time, data)
    plan = None
    diagrams = list((record.get("diagrams") or {}))
    if diagrams:
        if plans is not None and diagrams[0] in plans:
            plan, why = plans[diagrams[0]]
        else:
            plan, why = _compile(diagrams[0])
            if plans is not None:
                plans[diagrams[0]] = (plan, why)
        if why:
            notes.append(f"{why}; units and the drawing are not shown")
    return Study(str(record.get("study") or folder.name), folder, record, table, factors, metrics, runs, plan,
                 notes)


def plain(value: Any) -> Any:
    """A JSON-ready value for the page (numpy scalars and arrays as Python, non-finite floats as text)."""
    if isinstance(value, np.ndarray):
        return [plain(v) for v in value.tolist()]
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (np.floating, float)):
        v = float(value)
        return v if math.isfinite(v) else str(v)
    if isinstance(value, dict):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if value is None or isinstance(value, (bool, int, str)):
        return value
    return str(value)
