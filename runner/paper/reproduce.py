"""`quadflow reproduce`: run every experiment of the paper and write one Markdown report with figures and metrics.

An experiment is a diagram (``diagrams/experiments/figNN_*.yaml``) with an ``experiment:`` section (or a file
with only ``experiment:`` (naming another ``diagram:``), ``description:`` and ``metrics:``)::

    experiment:
      figure: 20                     # the paper's figure number
      title: x-y path under wind
      runs: [{name: on, set: {drift: 1}}, {name: off, set: {drift: 0}}]   # default: one run named "run"
      panels:                        # one subplot each, laid out like the paper's figure
        - {run: on, title: "(a) with drift correction", x: plant.pos[0], signals: [plant.pos[1]], ...}
      derived: {drift_ratio: "off_cross_track / on_cross_track"}   # expressions over <run>_<metric>

The diagram's ``metrics:`` are computed for every run (named ``<run>_<metric>`` in the report). A
``kind: fis_surface`` experiment draws a supervisor surface instead of simulating (Figs. 21-23)."""
from __future__ import annotations

import json
import re
import time
from pathlib import Path
from typing import Any

from quadflow.blocks.core.errors import DiagramError, QuadflowError

from ..results.rundir import RunFolder, plain_file_name

REPORT = "report.md"

ROOT = Path(__file__).resolve().parents[2]
EXPERIMENTS = ROOT / "diagrams" / "experiments"


def _file_figure(figsize):
    """A Figure drawn outside pyplot (the user's matplotlib backend stays as it was)."""
    from ..results.plots import file_figure
    return file_figure(figsize)


def _series(res, sig: str):
    import numpy as np
    m = re.match(r"^(.*)\[(\d+)\]$", sig)
    if m:
        return np.asarray(res[m.group(1)], dtype=float)[:, int(m.group(2))]
    return np.asarray(res[sig], dtype=float)


def run_experiment(path: Path, out: Path, engine: str = "auto") -> dict[str, Any]:
    """Run one experiment file in the ``engine`` tier (auto: compiled where it can); write its figure into
    ``out``; return its report entry."""
    from ..run.simulate import compile, load, make_simulation
    from ..results.metrics import compute_metrics

    from ..model.diagram import _plain
    from ..model.yamlio import load_yaml_file
    doc = load_yaml_file(path)
    spec = _plain(doc.get("experiment")) if isinstance(doc, dict) else None
    if not isinstance(spec, dict):
        raise DiagramError("not an experiment: it has no 'experiment:' section", file=str(path))
    # An experiment may run another diagram (``diagram: ../hybrid_flight.yaml``) with its own runs and
    # metrics, instead of being a diagram itself.
    target = (path.parent / spec["diagram"]).resolve() if "diagram" in spec else path
    flat = load(target)
    if "metrics" in doc:
        flat.extra["metrics"] = _plain(doc["metrics"])
    flat.description = str(doc.get("description", flat.description))
    fig_no = spec.get("figure", "")
    try:
        png_name = plain_file_name(f"fig{fig_no}.png", "experiment: figure")
    except ValueError as exc:
        raise DiagramError(f"{exc} (the figure number names the figure's file)", file=str(path),
                           line=doc.get("experiment").key_line("figure")) from None
    entry: dict[str, Any] = {"file": str(path.relative_to(ROOT) if path.is_relative_to(ROOT) else path),
                             "figure": fig_no, "title": spec.get("title", flat.name),
                             "description": flat.description, "metrics": {}, "runs": []}
    started = time.perf_counter()
    if spec.get("kind") == "fis_surface":
        from . import fis_tools
        fis = (path.parent / spec["file"]).resolve()
        png = out / png_name
        fis_tools.fis_surface(fis, inputs=tuple(spec["inputs"]), output=spec["output"], out_png=png,
                              fixed=spec.get("fixed"))
        entry["png"] = png.name
        entry["wall_s"] = time.perf_counter() - started
        return entry
    runs = spec.get("runs") or [{"name": "run"}]
    results = {}
    for run in runs:
        name = run.get("name")
        if not isinstance(name, str) or not re.match(r"^[A-Za-z_]\w*$", name):
            raise DiagramError(f"experiment: run name {name!r} must be an identifier string (quote on/off/yes/no: "
                               f"YAML reads them as booleans)", file=str(path))
        overrides = {k: str(v) for k, v in (run.get("set") or {}).items()}
        plan = compile(target, overrides)
        if "metrics" in doc and not results:        # the experiment's own metrics, against its diagram's logs
            _validate_experiment_metrics(doc, plan, path)
        res = make_simulation(plan, engine).run()
        if res.error is not None:
            raise res.error
        results[name] = res
        entry["runs"].append({"name": name, "set": overrides, "wall_s": round(res.wall_time, 3),
                              "simulated_s": float(plan.solver.stop - plan.solver.start), **_tier(res)})
        if "metrics" in flat.extra:
            for k, v in compute_metrics(flat.extra["metrics"], res, str(path)).items():
                if isinstance(v, list):
                    continue
                entry["metrics"][k if len(runs) == 1 else f"{name}_{k}"] = v
    names = {k: v for k, v in entry["metrics"].items() if isinstance(v, (int, float))}
    for k, text in (spec.get("derived") or {}).items():
        try:
            entry["metrics"][k] = float(_evaluator()(names).evaluate(str(text)))
        except QuadflowError as exc:
            raise exc.located(file=str(path))
    entry["notes"] = [str(n) for n in spec.get("notes", [])]
    png = out / png_name
    _figure(spec, results, png)
    entry["png"] = png.name
    entry["wall_s"] = time.perf_counter() - started
    return entry


def _validate_experiment_metrics(doc, plan, path: Path) -> None:
    from ..model.diagram import _plain
    from ..results.metrics import validate_metrics
    from ..model.yamlio import entry_lines
    sec = doc["metrics"]
    lines = entry_lines(sec)
    shapes = {label: plan.slots[slot].shape for label, slot in plan.log_slots}
    validate_metrics(_plain(sec), shapes, str(path), lines,
                     (float(plan.solver.start), float(plan.solver.stop)))


FLAGSHIP = ROOT / "diagrams" / "hybrid_flight.yaml"


def run_flagship(out: Path, engine: str = "auto", progress: bool = False) -> dict[str, Any]:
    """The main job: the hybrid flight mission in the ``engine`` tier (auto: compiled where it can), its
    results folder (``hybrid_flight/``, its run.json naming the tier), plots (prefixed ``hybrid_flight_``) and
    metrics; ``progress``: the run's progress bar on stderr."""
    from ..run.simulate import compile, make_simulation
    from ..results.metrics import compute_metrics
    plan = compile(FLAGSHIP)
    res = make_simulation(plan, engine).run(progress=progress)
    if res.error is not None:
        raise res.error
    sub = out / "hybrid_flight"
    written = res.save(sub)
    pngs = []                     # the figures (the flagship's are SVG, a PNG diagram's PNG)
    for p in written:
        if p.suffix in (".png", ".svg"):
            name = f"hybrid_flight_{p.name}"
            (out / name).write_bytes(p.read_bytes())
            pngs.append(name)
    metrics = {k: v for k, v in compute_metrics(plan.diagram.extra["metrics"], res, plan.diagram.file).items()
               if not isinstance(v, list)}
    span = float(plan.solver.stop - plan.solver.start)
    metrics["realtime_factor"] = span / res.wall_time
    main = next((p for p in pngs if p.startswith("hybrid_flight_path_xy.")), pngs[0] if pngs else "")
    return {"file": str(FLAGSHIP.relative_to(ROOT)), "figure": "2 (the whole system)",
            "title": "the hybrid flight mission", "description": plan.diagram.description, "metrics": metrics,
            "runs": [{"name": "run", "wall_s": round(res.wall_time, 3), "simulated_s": span, **_tier(res)}],
            "png": main, "extra_png": [p for p in pngs if p != main], "notes": [], "wall_s": res.wall_time}


def _tier(res) -> dict[str, str]:
    """The tier a run ran in (and, for an ``auto`` run kept interpreted, why)."""
    engine = res.extra.get("engine") or {}
    return {"tier": str(engine.get("tier", "")), **({"tier_note": engine["note"]} if engine.get("note") else {})}


def _figure(spec: dict, results: dict, png: Path) -> None:
    panels = spec.get("panels") or []
    if not panels:
        raise DiagramError("experiment: 'panels' is empty")
    cols = int(spec.get("columns", len(panels) if spec.get("side_by_side") else 1))
    rows = -(-len(panels) // cols)
    fig = _file_figure((6.4 * cols, 3.4 * rows))
    axes = fig.subplots(rows, cols, squeeze=False)
    for ax, panel in zip(axes.flat, panels):
        res = results[panel.get("run", next(iter(results)))]
        x = _series(res, panel["x"]) if panel.get("x") else res.time
        xs = float(panel.get("xscale", 1.0))
        scale = float(panel.get("scale", 1.0))
        labels = panel.get("labels") or []
        colors = panel.get("colors") or []
        styles = panel.get("styles") or []
        for j, sig in enumerate(panel["signals"]):
            kw = {"label": labels[j] if j < len(labels) else sig}
            if j < len(colors):
                kw["color"] = colors[j]
            style = styles[j] if j < len(styles) else "-"
            xx = x * xs
            if style == "o":
                step = max(1, len(xx) // 150)
                ax.plot(xx[::step], _series(res, sig)[::step] * scale, "o", ms=3, mfc="none", **kw)
            else:
                ax.plot(xx, _series(res, sig) * scale, linestyle=style, **kw)
        if panel.get("planned"):
            import numpy as np
            pts = np.asarray(panel["planned"], dtype=float)
            ax.plot(pts[:, 0], pts[:, 1], "-", color=panel.get("planned_color", "red"), lw=1.5, label="planned")
        for t0, t1 in panel.get("shade", []):
            ax.axvspan(t0, t1, color="0.85", alpha=0.6, lw=0)
        ax.set_title(panel.get("title", ""), fontsize=10)
        ax.set_xlabel(panel.get("xlabel", "time (s)"))
        ax.set_ylabel(panel.get("ylabel", ""))
        if panel.get("equal_axes"):
            ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc=panel.get("legend", "best"))
    for ax in list(axes.flat)[len(panels):]:
        ax.set_axis_off()
    title = f"Fig. {spec.get('figure', '')}: {spec.get('title', '')}"
    fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    fig.savefig(png, dpi=110)


QUICK_STUDY = ROOT / "diagrams" / "studies" / "indoor_supervisor_quick.yaml"


def run_supervisor_study(out: Path, study_file: Path = QUICK_STUDY) -> dict[str, Any]:
    """The supervisor study's fast subset (runner/paper/supervisor_study.py): its table, conclusion and plots."""
    from . import supervisor_study
    started = time.perf_counter()
    folder = out / "study"
    md = supervisor_study.run(study_file, folder)
    pngs = []
    for png in sorted(folder.glob("*.png")):
        if png.name.startswith(("study_", "switch_")):
            (out / png.name).write_bytes(png.read_bytes())
            pngs.append(png.name)
    text = md.read_text().splitlines()
    conclusion = text[text.index("## Conclusion") + 2:text.index("## Means per level and controller") - 1]
    means = text[text.index("## Means per level and controller") + 2:]
    means = means[:next(i for i, line in enumerate(means) if not line.startswith("|"))]
    return {"file": str(study_file.relative_to(ROOT)), "figure": "-",
            "heading": "The paper's claim, tested: the supervisor against fixed choices (fast subset)",
            "title": "supervisor study", "description": " ".join(text[2].split()) + " " + " ".join(text[4].split()),
            "metrics": {}, "table": means, "runs": [], "png": pngs[0], "extra_png": pngs[1:],
            "notes": [c.lstrip("- ") for c in conclusion if c.strip()] + [
                f"The full study: python -m quadflow.runner.paper.supervisor_study --publish (README). This "
                f"subset's complete report: {folder.name}/study.md."], "wall_s": time.perf_counter() - started}


def reproduce(out: Path, figures: Path | None = None, only: list[str] | None = None, *, engine: str = "auto",
              progress: bool = False) -> Path:
    """Run every experiment under diagrams/experiments, and the supervisor study's fast subset; write
    report.md (and the PNGs) into ``out``. ``only`` keeps the experiments whose file name contains one of the
    words (``study``: the study). ``engine``: the tier of every run (auto: compiled where it can);
    ``progress``: a progress bar on stderr (the experiment being run, and the flagship run's own bar) once
    the work has taken a few seconds.

    ``out`` is written whole, like a run's results folder (runner/results/rundir.py): an earlier report there is
    replaced as a whole, and an interrupted reproduce leaves the earlier one in place."""
    files = sorted(EXPERIMENTS.glob("fig*.yaml"))
    if only:
        files = [f for f in files if any(o in f.name for o in only)]
    with_study = not only or "study" in only
    if not files and not with_study:
        raise DiagramError(f"no experiments found under {EXPERIMENTS}")
    from ..run.simulate import ENGINES
    if engine not in ENGINES:
        raise QuadflowError(f"--engine: expected one of {', '.join(ENGINES)}, got {engine!r}")
    jobs: list[tuple[str, Any]] = [] if only else [("hybrid_flight", lambda d: run_flagship(d, engine, progress))]
    jobs += [(f.stem, lambda d, f=f: run_experiment(f, d, engine)) for f in files]
    if with_study:
        jobs.append(("supervisor study", run_supervisor_study))
    with RunFolder(out, marker=REPORT) as folder:
        stage = folder.staging
        started = time.perf_counter()
        entries = []
        bar = _bar(len(jobs), progress)
        try:
            for name, job in jobs:
                if bar is not None:
                    bar.set_postfix_str(name, refresh=True)
                entries.append(job(stage))
                if bar is not None:
                    bar.update(1)
        finally:
            if bar is not None:
                bar.close()
        total = time.perf_counter() - started
        (stage / "metrics.json").write_text(json.dumps({e["file"]: e["metrics"] for e in entries}, indent=2,
                                                       default=float) + "\n")
        (stage / REPORT).write_text(_markdown(entries, total))
        if figures is not None:
            figures.mkdir(parents=True, exist_ok=True)
            for e in entries:
                for png in [e["png"]] + e.get("extra_png", []):
                    (figures / plain_file_name(png, "figure")).write_bytes((stage / png).read_bytes())
        target = folder.commit()
    return target / REPORT


def _bar(total: int, enabled: bool):
    """A progress bar on stderr over the report's jobs, shown once they have taken a few seconds."""
    if not enabled:
        return None
    import sys

    from tqdm import tqdm
    return tqdm(total=total, unit="job", desc="reproduce", file=sys.stderr, delay=2.0, dynamic_ncols=True,
                leave=False)


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, list):
        return ", ".join(_fmt(x) for x in v)
    return str(v)


def _markdown(entries: list[dict], total: float) -> str:
    lines = ["# quadflow: the paper's results, reproduced", "",
             f"All {len(entries)} experiments ran in {total:.1f} s. Each figure below is laid out like the paper's; "
             "the tables give the numbers the paper does not.", ""]
    for e in entries:
        heading = e.get("heading") or f"Fig. {e['figure']}: {e['title']}"
        lines += [f"## {heading}", "", e.get("description", ""), "",
                  f"![{heading}]({e['png']})", ""]
        lines += [f"![{p}]({p})" for p in e.get("extra_png", [])]
        tiers = sorted({r["tier"] for r in e.get("runs", []) if r.get("tier")})
        lines += ["", f"Diagram: `{e['file']}`" + (f" (the {' and '.join(tiers)} engine)" if tiers else ""), ""]
        if e.get("table"):
            lines += e["table"] + [""]
        if e["metrics"]:
            lines += ["| metric | value |", "|---|---|"]
            lines += [f"| {k} | {_fmt(v)} |" for k, v in e["metrics"].items()]
            lines.append("")
        for note in e.get("notes", []):
            lines += [f"> {note}", ""]
    return "\n".join(lines) + "\n"


def add_parser(sub) -> None:
    p = sub.add_parser("reproduce", help="run every experiment of the paper and write one report",
                       description="Run diagrams/experiments/fig*.yaml, write report.md with the figures and "
                                   "metrics into --out.")
    p.add_argument("--out", default="results/reproduce", metavar="DIR", help="report folder (default %(default)s)")
    p.add_argument("--figures", metavar="DIR", help="also copy the PNGs here (e.g. docs/figures)")
    p.add_argument("--only", nargs="*", metavar="NAME",
                   help="only experiments whose file name contains NAME ('study': the supervisor study's subset)")
    p.add_argument("--engine", choices=("auto", "compiled", "interpreted"), default="auto",
                   help="the engine tier of every run (default auto: compiled where it can)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (it shows on a terminal's stderr "
                   "only)")
    p.set_defaults(func=_cmd)


def _cmd(args) -> int:
    import sys
    started = time.perf_counter()
    report = reproduce(Path(args.out), Path(args.figures) if args.figures else None, args.only,
                       engine=args.engine, progress=not args.no_progress and sys.stderr.isatty())
    print(f"wrote {report} in {time.perf_counter() - started:.1f} s")
    return 0


def _evaluator():
    """runner.model.expr.Evaluator, imported when an expression is evaluated (so that --help stays quick)."""
    from ..model.expr import Evaluator
    return Evaluator
