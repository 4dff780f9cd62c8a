"""The import: a model file read (its size first, then its format), its workspace (``modelworkspace.mat`` and the
``.mat`` files given) and solver settings read, translated, and written into the output folder: the diagram,
one file per subsystem and ``import-report.md``. Nothing is written before the whole model has been read and
translated, and nothing outside the output folder."""
from __future__ import annotations

import os
import re
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from quadflow.blocks.core.errors import QuadflowError

from .matfile import read_mat
from .mdl import read_mdl
from .mexpr import MatlabExprError, literal, translate as mtranslate
from .report import report_markdown, summary_lines
from .slx import read_slx
from .source import SimulinkImportError, check_size
from .translate import Mapping, Translator, sanitise
from .tree import assign_paths, walk
from .write import system_yaml

#: Simulink's solvers -> quadflow's methods, and what is said when the match is not exact
FIXED = {"ode1": ("euler", ""), "ode2": ("heun", ""), "ode3": ("rk3", "Simulink's ode3 is Bogacki-Shampine, "
                                                                      "quadflow's rk3 Kutta's: both order 3"),
         "ode4": ("rk4", ""), "ode5": ("rk4", "no fixed-step Dormand-Prince here: rk4 (order 4)"),
         "ode8": ("rk4", "no fixed-step order-8 method here: rk4"),
         "ode14x": ("rk4", "an implicit solver in Simulink: rk4 here"),
         "FixedStepDiscrete": ("euler", "a discrete model: no continuous states to integrate"),
         "FixedStepAuto": ("rk4", "Simulink chooses the solver: rk4 here")}
VARIABLE = {"ode45": ("dopri5", ""), "ode23": ("bs23", ""),
            "VariableStepDiscrete": ("dopri5", "a discrete model: no continuous states to integrate")}


@dataclass
class ImportResult:
    """What ``import_simulink`` wrote and found."""
    diagram: Path                      # the top diagram's file
    files: list                        # every file written
    report: Path                       # import-report.md
    summary: str                       # the printed summary
    counts: dict                       # outcome -> number of blocks
    refused: list = field(default_factory=list)       # (Simulink path, what it is, reason)
    substituted: list = field(default_factory=list)   # Simulink paths
    undefined: dict = field(default_factory=dict)     # workspace name -> [where]
    renames: list = field(default_factory=list)       # (Simulink path, quadflow name)


def parse_map(items: list[str]) -> list[Mapping]:
    """``NAME=Type`` items (``--map``): NAME a block's name or path, an S-Function's name or a library block."""
    out = []
    for item in items:
        name, eq, qtype = item.partition("=")
        if not eq or not name.strip() or not qtype.strip():
            raise QuadflowError(f"--map {item!r}: expected NAME=Type (a block name, path or S-Function name = a "
                                f"quadflow block type or a .yaml subsystem)")
        out.append(Mapping(name.strip(), qtype.strip()))
    return out


def read_map_file(path: Path) -> list[Mapping]:
    """A mapping file: YAML, a list of {match, type, inputs, outputs, parameters}, or {NAME: Type} pairs."""
    from quadflow.runner.model.yamlio import load_yaml_file
    doc = load_yaml_file(path)
    out = []
    items = doc if isinstance(doc, list) else ([{"match": k, "type": v} for k, v in doc.items()]
                                               if isinstance(doc, dict) else None)
    if items is None:
        raise QuadflowError("a mapping file is a list of {match, type, inputs, outputs, parameters} or a mapping "
                            "NAME: Type", file=str(path))
    for i, it in enumerate(items):
        if not isinstance(it, dict) or "match" not in it or "type" not in it:
            raise QuadflowError(f"item {i + 1}: expected {{match: NAME, type: Type}} (and optionally inputs, "
                                f"outputs, parameters)", file=str(path))
        unknown = set(it) - {"match", "type", "inputs", "outputs", "parameters"}
        if unknown:
            raise QuadflowError(f"item {i + 1}: unknown key '{sorted(unknown)[0]}' (expected match, type, inputs, "
                                f"outputs, parameters)", file=str(path))
        for k in ("inputs", "outputs"):
            if k in it and not (isinstance(it[k], list) and all(isinstance(x, str) for x in it[k])):
                raise QuadflowError(f"item {i + 1}: '{k}' must be a list of port names, in Simulink's port order",
                                    file=str(path))
        t = str(it["type"])
        if t.endswith((".yaml", ".yml")) and not Path(t).is_absolute():
            t = str((path.parent / t).resolve())
        out.append(Mapping(str(it["match"]), t, it.get("inputs"), it.get("outputs"),
                           dict(it.get("parameters") or {})))
    return out


def _read(path: Path):
    check_size(path)
    suffix = path.suffix.lower()
    if suffix == ".slx":
        return read_slx(path)
    if suffix == ".mdl":
        return read_mdl(path)
    raise SimulinkImportError(f"expected a Simulink model (.slx or .mdl), got a '{suffix or 'no'}' file",
                              file=str(path))


def _number(text: str):
    try:
        expr, names = mtranslate(text)
    except MatlabExprError:
        return None, text
    if names:
        return None, expr
    v = literal(expr)
    return v, expr


def solver_settings(config: dict, workspace: dict) -> tuple[dict, list[str]]:
    """The diagram's ``solver:`` from Simulink's solver settings, and notes where they differ."""
    notes = []
    name = (config.get("Solver") or config.get("SolverName") or "ode45").strip()
    stype = (config.get("SolverType") or "").strip()
    fixed = stype.lower().startswith("fixed") if stype else (name in FIXED)
    table = FIXED if fixed else VARIABLE
    method, note = table.get(name, ("rk4" if fixed else "dopri5", ""))
    if name not in table:
        note = f"Simulink's {name} has no twin here: {method}"
    if note:
        notes.append(f"solver {name}: {note}")
    out: dict = {"method": method}
    start, _ = _number(config.get("StartTime", "0.0"))
    stop_v, stop_e = _number(config.get("StopTime", "10.0"))
    if start not in (None, 0, 0.0):
        out["start"] = start
    out["stop"] = stop_v if stop_v is not None else stop_e
    span = (stop_v - (start or 0)) if isinstance(stop_v, (int, float)) else None
    if fixed:
        step = (config.get("FixedStep") or "auto").strip()
        if step == "auto":
            if span is None or span == float("inf"):
                raise QuadflowError("the model's fixed step is 'auto' and its stop time is not a number: give the "
                                    "step in the model")
            out["step"] = span / 50
            notes.append(f"fixed step 'auto': (stop - start) / 50 = {span / 50:g} s, as Simulink computes it")
        else:
            v, e = _number(step)
            out["step"] = v if v is not None else e
    else:
        mx = (config.get("MaxStep") or "auto").strip()
        if mx != "auto":
            v, e = _number(mx)
            out["max_step"] = v if v is not None else e
        elif span is not None and span != float("inf"):
            out["max_step"] = span / 50
            notes.append(f"max step 'auto': (stop - start) / 50 = {span / 50:g} s, as Simulink computes it")
        for sl, q in (("RelTol", "rtol"), ("AbsTol", "atol"), ("InitialStep", "initial_step")):
            t = (config.get(sl) or "auto").strip()
            if t != "auto":
                v, e = _number(t)
                out[q] = v if v is not None else e
    return out, notes


def import_simulink(model: str | os.PathLike, out: str | os.PathLike, params: list | tuple = (),
                    maps: list | tuple = (), map_file: str | os.PathLike | None = None) -> ImportResult:
    """Import a Simulink model (.slx or .mdl) into ``out``: the diagram, a file per subsystem and
    import-report.md. ``params`` are .mat files whose variables join the model workspace (later ones win);
    ``maps`` are ``NAME=Type`` substitutions (or Mapping objects), ``map_file`` a YAML file of them."""
    path = Path(model)
    outdir = Path(out)
    sl = _read(path)
    assign_paths(sl.root, sl.name)
    workspace: dict = {}
    origin: dict = {}
    skipped: list = []
    if sl.workspace_mat is not None:
        try:
            vals, skip = read_mat(sl.workspace_mat, f"{path}: simulink/modelworkspace.mat")
            workspace.update(vals)
            origin.update({k: "model workspace" for k in vals})
            skipped += [f"modelworkspace.mat: {s}" for s in skip]
        except QuadflowError as e:
            sl.notes.append(f"the model workspace (simulink/modelworkspace.mat) could not be read: {e}")
    for p in params:
        p = Path(p)
        if not p.is_file():
            raise QuadflowError("--params: no such .mat file", file=str(p))
        vals, skip = read_mat(p, str(p))
        workspace.update(vals)
        origin.update({k: p.name for k in vals})
        skipped += [f"{p.name}: {s}" for s in skip]
    mappings = [m if isinstance(m, Mapping) else parse_map([m])[0] for m in maps]
    if map_file is not None:
        mappings += read_map_file(Path(map_file))
    for m in mappings:                     # the type must exist (its ports are read when it is used)
        if m.type.endswith((".yaml", ".yml")):
            src = Path(m.type).resolve()
            if not src.is_file():
                raise QuadflowError(f"--map {m.match}={m.type}: no such subsystem file")
            m.source = str(src)
            m.type = os.path.relpath(src, outdir.resolve())
        else:
            from quadflow.runner.model.library import block_class
            block_class(m.type)
    solver, solver_notes = solver_settings(sl.config, workspace)
    tr = Translator(sl, {sanitise(k): v for k, v in workspace.items()}, mappings)
    root = tr.run()
    for m in mappings:
        if not any(r.outcome == "substituted" and m.matches(b) for b in walk(sl.root) for r in tr.records
                   if r.path == b.path):
            tr.notes.append(f"--map {m.match}={m.type}: no block matched")
    header = [f"Imported from {path.name} by quadflow import (Simulink {sl.version or 'version not given'}, "
              f"{sl.fmt}, {sl.layout}).",
              "Each block's Simulink path is in the comment above it; import-report.md says what became of each."]
    texts: dict[str, str] = {}
    root_file = f"{root.diagram}.yaml"
    notes_by_param = {k: origin.get(k, "") for k in workspace}
    for so in tr.systems:
        if so.parent is None:
            params_out = {sanitise(k): v for k, v in workspace.items()}
            texts[root_file] = system_yaml(so, header, params_out, solver, notes_by_param)
        else:
            params_out = {}
            for k, v in so.mask.items():
                val = so.env.get(k, 0.0)
                params_out[k] = val
            for n in sorted(so.free):
                if n in so.env and n not in params_out:
                    params_out[n] = so.env[n]
            texts[so.file] = system_yaml(so, [f"A subsystem of {root_file} (imported from {path.name})."],
                                         params_out, None)
    counts = Counter(r.outcome for r in tr.records)
    refused = [(r.path, r.sl_type, r.detail) for r in tr.records if r.outcome == "refused"]
    md = report_markdown(sl, path, tr, solver, solver_notes + sl.notes, skipped, workspace, root_file, texts)
    summary = "\n".join(summary_lines(sl, path, tr, root_file, outdir, solver_notes))
    outdir.mkdir(parents=True, exist_ok=True)
    written = []
    for name, text in texts.items():
        target = outdir / name
        if target.resolve().parent != outdir.resolve() or not re.match(r"^[A-Za-z0-9_.-]+$", name):
            raise QuadflowError(f"refused to write {name!r} outside {outdir}")
        target.write_text(text)
        written.append(target)
    report = outdir / "import-report.md"
    report.write_text(md)
    written.append(report)
    return ImportResult(diagram=outdir / root_file, files=written, report=report, summary=summary,
                        counts=dict(counts), refused=refused,
                        substituted=[r.path for r in tr.records if r.outcome == "substituted"],
                        undefined=dict(tr.undefined), renames=list(tr.renames))
