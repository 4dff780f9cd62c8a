"""The `quadflow` command: a thin layer over runner.api. Errors go to stderr with a non-zero exit and no
traceback unless --debug."""
from __future__ import annotations

import argparse
import importlib
import json
import os
import sys
import tempfile
import time
from pathlib import Path

from quadflow.blocks.core import limits
from quadflow.blocks.core.errors import QuadflowError, SimulationError


def parse_overrides(pairs):
    """runner.api.parse_overrides, imported when a command runs (so that --help stays quick)."""
    from .api import parse_overrides as parse
    return parse(pairs)


EXIT_USER_ERROR = 2
EXIT_RUN_FAILED = 1
EXIT_INTERNAL = 3


def _compile(args, stop=None, notes: bool = True):
    """Compile the diagram of ``args``; print unit warnings (and, with ``notes``, defaulted settings)."""
    from .api import compile
    from .plan.notices import log_notes, solver_notes, unit_warnings
    plan = compile(Path(args.file), parse_overrides(args.set), stop=stop,
                   strict_units=getattr(args, "strict_units", False),
                   allow_imports_outside=getattr(args, "allow_imports_outside", False))
    for line in unit_warnings(plan):
        print(f"warning: {line} (--strict-units makes this an error)", file=sys.stderr)
    if notes:
        for line in solver_notes(plan, stop_given=stop is not None) + log_notes(plan):
            print(f"note: {line}", file=sys.stderr)
    return plan


def cmd_run(args) -> int:
    from .api import make_simulation
    from .results.exports import FILES, parse_formats
    from .results.interrupts import deferred_signals, stop_signals
    from .results.results import check_output_size
    from .results.rundir import RunFolder, file_stem
    from .results.store import OutputError
    plan = _compile(args, stop=args.stop)
    try:
        formats = parse_formats(args.format)
    except QuadflowError as exc:            # the nearest format names, as for every unknown name
        import re

        from .results.exports import ALIASES, WRITERS
        from .model.suggest import did_you_mean
        m = re.search(r"unknown format '([^']*)'", exc.message)
        if m:
            exc.message += did_you_mean(m.group(1), list(WRITERS) + list(ALIASES))
            exc.args = (exc.message,)
        raise
    plots = args.plot if args.plot is not None else bool(args.out)     # with --out, plots unless --no-plot
    check_output_size(plan, Path(args.out) if args.out else None, formats)
    folder = RunFolder(args.out).open() if args.out else None     # checked and locked before the first step
    scratch = tempfile.TemporaryDirectory(prefix="quadflow-") if folder is None else None
    res = None
    caught = None
    live = None
    try:
        with stop_signals():              # SIGTERM stops the run as Ctrl-C does: what was logged is kept
            sim = make_simulation(plan, args.engine)
            if sim.engine_note:
                print(f"note: {sim.engine_note}", file=sys.stderr)
            started = time.perf_counter()
            # the signals stream to disk in chunks: into the results folder's signals.h5, or a scratch file
            store = folder.path(FILES["hdf5"]) if folder is not None else Path(scratch.name) / FILES["hdf5"]
            if args.view:                 # the page, written now and rewritten as the rows reach the store
                from .view.live import start_run_page
                live = start_run_page(args.view, args.out, plan, store)
                print(f"page: {live.page} (rewritten while the run goes)", file=sys.stderr)
            res = sim.run(progress=not args.no_progress and sys.stderr.isatty(), store=store)
        with deferred_signals() as caught:    # the run is over: its results are written whole
            wall = time.perf_counter() - started
            span = float(plan.solver.stop - plan.solver.start)
            simulated = (res.stopped_at or 0.0) - float(plan.solver.start)
            res.extra["realtime_factor"] = round(simulated / wall, 2) if wall > 0 else None
            res.extra["zero_crossing_events"] = len(sim.events)
            res.extra["time_events"] = len(sim.time_events)
            print(f"{plan.diagram.name}: {res.status}, {simulated:g} of {span:g} s simulated in {wall:.3f} s "
                  f"({res.extra['realtime_factor']}x real time, {sim.tier}), {res.rows} rows of "
                  f"{len(res.labels)} signals")
            for note in res.extra.get("notes", ()):     # a block that ended the run, a warning
                print(f"note: {note}", file=sys.stderr)
            for line in _metric_lines(res):
                print(line)
            if folder is not None and isinstance(res.error, OutputError):   # a full disk: keep the old folder
                print(f"nothing written to {folder.target}/: its signals could not be kept, the folder is as "
                      f"it was")
            elif folder is not None and not res.rows:   # failed before its first logged row: --out is as it was
                print(f"nothing written to {folder.target}/: the run {res.status} before its first logged row")
            elif folder is not None:
                names = res.write_into(folder, plots=plots, formats=formats)
                try:
                    target = folder.commit()
                except OSError as exc:
                    kept = folder.keep_staging()
                    print(f"error: --out {folder.target}: the results could not be moved into place "
                          f"({exc.strerror or exc}); the folder is as it was"
                          + (f", the results are in {kept}" if kept else ""), file=sys.stderr)
                    return EXIT_RUN_FAILED
                print(f"wrote {len(names)} files to {target}/ ({', '.join(names[:6])}"
                      f"{', ...' if len(names) > 6 else ''})")
            elif plots:
                from .results.plots import draw_plots
                where = Path(f"{file_stem(plan.diagram.name)}_plots")
                where.mkdir(parents=True, exist_ok=True)
                figures = draw_plots(res, where) if res.rows else []
                print(f"wrote {len(figures)} plot{'s' if len(figures) > 1 else ''} to {where}/" if figures else
                      "note: no plots to write (declare 'plots:' or add a Scope block)", file=sys.stdout)
    finally:
        if live is not None:
            from .view.live import finish_run_page
            print(finish_run_page(live, folder, res), file=sys.stderr)
        if res is not None:
            res.store.close()
        if folder is not None and not folder.committed:
            folder.abort()
        if scratch is not None:
            scratch.cleanup()
    if caught is not None and caught.signal is not None:
        print("interrupted after the results were written", file=sys.stderr)
        return 130
    if res.error is not None:
        print(f"error: {res.error}", file=sys.stderr)
        return EXIT_RUN_FAILED
    for failure in res.failures:
        print(f"error: {failure['error']}", file=sys.stderr)
    return EXIT_RUN_FAILED if res.failures else 0


def _metric_lines(res) -> list[str]:
    """The diagram's metrics (metrics: section), printed after a run; a metric that fails is reported as a
    failure of the run, not as a crash."""
    try:
        table = res.metrics
    except QuadflowError as exc:
        if not any(f["output"] == "metrics" for f in res.failures):
            res.failures.append({"output": "metrics", "error": f"metrics not computed: {exc}"})
        return []
    width = max((len(k) for k in table), default=0)
    return [f"  {k:<{width}}  {v:.6g}" if isinstance(v, float) else f"  {k:<{width}}  {v}" for k, v in table.items()]


def cmd_build(args) -> int:
    """Generate the compiled tier's C for a diagram (and build the library unless --no-compile)."""
    from .compiled.ctier import NotCompilable, check_compilable, generate_c
    plan = _compile(args, stop=args.stop, notes=False)
    try:
        check_compilable(plan)
    except NotCompilable as exc:
        raise QuadflowError(exc.message) from None
    from .compiled import ccompile
    from .results.rundir import file_stem
    source = generate_c(plan).source     # the run's C: constants and schedule compiled in as a run has them
    if args.emit_c:
        out = Path(args.emit_c)
        out.mkdir(parents=True, exist_ok=True)
        path = out / f"{file_stem(plan.diagram.name)}.c"
        path.write_text(source)
        print(f"wrote {path} ({len(source.splitlines())} lines of C)")
    if not args.no_compile:
        lib, cached = ccompile.build(source)
        print(f"{'cached' if cached else 'built'} {lib}")
    return 0


def cmd_check(args) -> int:
    from .results.rundir import check_output_folder
    plan = _compile(args)
    if args.out:
        check_output_folder(args.out)
    d = plan.diagram
    print(f"{d.name}: {len(plan.blocks)} blocks, {sum(len(pb.inputs) for pb in plan.blocks)} inputs, "
          f"{plan.num_states} continuous states, solver {plan.solver.method}"
          f"{'' if plan.solver.table.adaptive else f' step {plan.solver.step} s'}, stop {float(plan.solver.stop):g} s")
    print(f"time base: {plan.base} s per tick; rates: "
          + (", ".join(str(g) for g in plan.groups) or "continuous only"))
    print("execution order:")
    for i, pb in enumerate(plan.blocks):
        extra = f", {pb.block.num_states} states" if pb.block.num_states else ""
        print(f"  {i + 1:3d}. {pb.name} ({pb.block.type_name}; {pb.rate}{extra})")
    if plan.rate_notes:
        print("rate crossings:")
        for note in plan.rate_notes:
            print(f"  {note}")
    print("algebraic loops: none")
    print("ok")
    return 0


def cmd_draw(args) -> int:
    from .drawing.draw import draw
    out = Path(args.out) if args.out else Path(args.file).with_suffix(".png")
    if out.suffix.lower() not in (".png", ".svg", ".pdf"):
        raise QuadflowError(f"--out: expected a .png, .svg or .pdf file name, got {out}")
    plan = _compile(args, notes=False)
    drawn = draw(plan, out, depth=args.depth, page=args.page)
    w, h = drawn.inches
    fit = f", scaled to fit {args.page} (text {7 * drawn.font_scale:.1f} pt)" if drawn.font_scale < 1 else ""
    print(f"wrote {out} (depth {args.depth}, {w:.1f} x {h:.1f} in{fit})")
    return 0


def cmd_view(args) -> int:
    from .api import view
    out = view(args.paths, args.out, open=args.open)
    print(f"wrote {out} ({out.stat().st_size / 1e6:.1f} MB): open it in a browser, no server needed")
    return 0


def cmd_blocks(args) -> int:
    from quadflow.blocks import LIBRARIES, library_of

    from .model.library import library
    from .results.schema import register_imports
    reg = library()
    if args.diagram:
        register_imports(Path(args.diagram))       # its imports: blocks are listed with the library
    order = {lib: i for i, lib in enumerate(LIBRARIES)}

    def lib(n):
        return library_of(reg[n])

    names = sorted(reg, key=lambda n: (order.get(lib(n), len(order)), reg[n].category, n))
    if args.name:
        names = [n for n in names if n in args.name]
        missing = set(args.name) - set(names)
        if missing:
            from .model.library import block_class
            block_class(sorted(missing)[0])
    library_name = category = None
    for n in names:
        cls = reg[n]
        if not args.name and lib(n) != library_name:
            library_name, category = lib(n), None
            print(f"\n# {LIBRARIES.get(library_name, 'User and plug-in blocks')} ({library_name})")
        if not args.name and cls.category != category:
            category = cls.category
            print(f"\n## {category or 'other'}")
        print(f"{n}: {cls.summary()}")
        for p in cls.all_params():
            print(f"    param  {p.describe()}")
        ports = _class_ports(cls)
        for kind, plist in (("in", ports[0]), ("out", ports[1])):
            for p in plist:
                ft = "" if kind == "out" else ("" if p.feedthrough else ", no feedthrough")
                print(f"    {kind:<5}  {p.describe()}{ft}")
        if ports[2]:
            print(f"    ports  {ports[2]}")
    return 0


def _class_ports(cls):
    """Ports of a block type: from an instance built with defaults when possible (ports can depend on params)."""
    try:
        inst = cls(name="doc")
        return inst.inputs, inst.outputs, "" if cls.inputs == inst.inputs else "(depend on parameters; shown for defaults)"
    except Exception:
        return cls.inputs, cls.outputs, "(depend on parameters)"


def cmd_import(args) -> int:
    from .api import import_simulink
    result = import_simulink(args.model, args.out, params=args.params, maps=args.map, map_file=args.map_file)
    print(result.summary)
    return 0


def cmd_schema(args) -> int:
    from .results.schema import diagram_schema
    text = json.dumps(diagram_schema(args.diagram), indent=2)
    if args.out:
        Path(args.out).write_text(text + "\n")
        print(f"wrote {args.out}")
    else:
        print(text)
    return 0


def cmd_fis(args) -> int:
    from quadflow.blocks.fuzzy.fis_format import read_fis

    from .paper import fis_tools
    fis = read_fis(args.file)
    names = [v.name for v in fis.inputs]
    try:
        if args.fis_command == "eval":
            values = fis_tools.fis_eval(fis, fis_tools.parse_values(args.values, args.at, names))
            for k, v in values.items():
                print(f"{k} = {v:.6g}")
            return 0
        out = Path(args.out) if args.out else Path(args.file).with_name(
            f"{Path(args.file).stem}_{args.output}_{'_'.join(args.inputs)}.png")
        if out.suffix.lower() not in (".png", ".svg", ".pdf"):
            raise QuadflowError(f"--out: expected a .png, .svg or .pdf file name, got {out}")
        held = fis_tools.parse_values([], args.at, names)
        fis_tools.fis_surface(fis, inputs=tuple(args.inputs), output=args.output, out_png=out, fixed=held,
                              points=args.points)
    except QuadflowError as exc:
        raise exc.located(file=args.file)
    print(f"wrote {out}")
    return 0


def _number(text: str) -> float:
    """An argparse type: a finite number (argparse turns the ValueError into a usage error, exit 2)."""
    value = float(text)
    if value != value or value in (float("inf"), float("-inf")):
        raise ValueError(text)
    return value


class _PipeSafe:
    """Standard output that treats a closed reader (``quadflow blocks | head``) as the end of the output, not
    as an error: the command goes on (a run still writes its results) and what it prints is discarded."""

    def __init__(self, stream):
        self._stream = stream
        self._closed = False

    def write(self, text: str) -> int:
        if not self._closed:
            try:
                return self._stream.write(text)
            except BrokenPipeError:
                self._close()
        return len(text)

    def flush(self) -> None:
        if not self._closed:
            try:
                self._stream.flush()
            except BrokenPipeError:
                self._close()

    def _close(self) -> None:
        self._closed = True
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, self._stream.fileno())      # so that the flush at exit finds a reader
            os.close(devnull)
        except (OSError, ValueError, AttributeError):
            pass

    def __getattr__(self, name):
        return getattr(self._stream, name)


def _version() -> str:
    from importlib import metadata
    try:
        return metadata.version("quadflow")
    except metadata.PackageNotFoundError:
        return "0+unknown"


class _VersionAction(argparse.Action):
    """--version, reading the installed version only when asked (importlib.metadata is slow to import)."""

    def __call__(self, parser, namespace, values, option_string=None):
        print(f"quadflow {_version()}")
        parser.exit()


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="quadflow", description="Simulink-like block diagrams in YAML: run, check, "
                                "draw and document them.")
    p.add_argument("--debug", action="store_true", help="show Python tracebacks on errors")
    p.add_argument("--version", action=_VersionAction, nargs=0, help="show the version and exit")
    p.add_argument("--limit", action="append", default=[], metavar="NAME=N",
                   help="raise (or lower) one resource limit on inputs for this command, e.g. "
                   "--limit max_file_bytes=100000000; the limits and their defaults are in the README")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    def diagram_args(sp):
        sp.add_argument("file", help="the diagram (.yaml)")
        sp.add_argument("--set", action="append", metavar="NAME=EXPR", default=[],
                        help="override a parameter (repeatable; NAME may be sub.name for a subsystem's)")
        sp.add_argument("--allow-imports-outside", action="store_true",
                        help="let the diagram's imports: name Python files outside its folder tree (an import "
                        "runs that file's code)")
        sp.add_argument("--strict-units", action="store_true",
                        help="a wire between ports of different units is an error (default: a warning)")

    r = sub.add_parser("run", help="simulate a diagram", description="Simulate a diagram and print a summary; "
                       "with --out write signals (npz, csv), plots (png), metrics and run.json.")
    diagram_args(r)
    r.add_argument("--stop", type=_number, help="stop time in seconds (overrides the solver section)")
    r.add_argument("--out", metavar="DIR", help="write results into DIR (whole: an earlier run there is replaced "
                   "as a whole; see the README's results section)")
    r.add_argument("--format", action="append", metavar="LIST", default=[],
                   help="signal files to write with --out besides signals.h5 (always written: the run's "
                   "own store): a comma-separated list of npz, csv, mat (MATLAB, scipy.io.loadmat), parquet "
                   "(signals and metrics tables); default npz,csv; repeatable")
    r.add_argument("--plot", action=argparse.BooleanOptionalAction, default=None,
                   help="write the diagram's plots and Scope figures: into --out DIR (the default there), or "
                        "without --out into ./<diagram>_plots/; --no-plot writes none")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    r.add_argument("--view", nargs="?", const=True, default=None, metavar="PAGE",
                   help="write the workbench page (as quadflow view) when the run starts and rewrite it every few "
                        "seconds as the rows stream, and at the end; PAGE defaults to DIR.html beside --out DIR "
                        "(or DIAGRAM.html here)")
    r.add_argument("--engine", choices=("auto", "compiled", "interpreted"), default="auto",
                   help="auto (default): compiled C when every block has kernels and a C compiler is found, "
                        "else interpreted (with a note saying why); compiled: fail if it cannot be; "
                        "interpreted: Python only")
    r.set_defaults(func=cmd_run)

    bd = sub.add_parser("build", help="generate (and compile) a diagram's C for the compiled engine",
                        description="Generate the C the compiled engine runs for a diagram; --emit-c DIR "
                                    "writes it; the library goes into the cache (QUADFLOW_CACHE).")
    diagram_args(bd)
    bd.add_argument("--stop", type=_number, help="stop time in seconds (overrides the solver section)")
    bd.add_argument("--emit-c", metavar="DIR", help="write the generated C into DIR")
    bd.add_argument("--no-compile", action="store_true", help="only generate the C")
    bd.set_defaults(func=cmd_build)

    c = sub.add_parser("check", help="validate a diagram; print order, rates and rate crossings")
    diagram_args(c)
    c.add_argument("--out", metavar="DIR", help="also check that a run may write its results into DIR")
    c.set_defaults(func=cmd_check)

    d = sub.add_parser("draw", help="draw a diagram (PNG, SVG or PDF)",
                       description="Draw a diagram left to right by signal flow: blocks with their name, type, rate "
                       "and port names; subsystems as boxes (opened to --depth); feedback wires along lanes "
                       "below or above the blocks.")
    diagram_args(d)
    d.add_argument("--out", metavar="FILE", help="output .png, .svg or .pdf (default: FILE.png beside the diagram)")
    d.add_argument("--depth", type=int, default=1, metavar="N",
                   help="levels drawn: 1 the top level with subsystems closed (default), 2 opens the top level's "
                        "subsystems, and so on")
    d.add_argument("--page", choices=("A4", "A3", "letter"), metavar="SIZE",
                   help="scale a larger picture down to fit a landscape page (A4, A3 or letter)")
    d.set_defaults(func=cmd_draw)

    v = sub.add_parser("view", help="write a browser page of results, runs compared, a study or a diagram",
                       description="Write one self-contained HTML page (every script inline: it opens from the "
                       "file, offline, no server) of PATH: a results folder (the diagram to open subsystem by "
                       "subsystem, every logged signal on linked plots with two cursors), several results folders "
                       "(overlaid, their differences, metrics and run records side by side), a study folder (its "
                       "table, its metrics against its parameters) or a diagram.")
    v.add_argument("paths", nargs="+", metavar="PATH", help="a results folder, several to compare, a study folder "
                   "or a diagram (.yaml)")
    v.add_argument("--out", metavar="FILE", help="the page (default: the first folder's or the diagram's name "
                   "with .html, beside it)")
    v.add_argument("--open", action="store_true", help="open the page in the browser once written")
    v.set_defaults(func=cmd_view)

    im = sub.add_parser("import", help="import a Simulink model (.slx or .mdl) as quadflow diagrams",
                        description="Read a Simulink model without MATLAB and write it as a quadflow diagram (a file "
                        "per subsystem) and import-report.md into --out. What cannot be translated becomes a "
                        "Placeholder block that 'quadflow check' refuses, naming its Simulink path.")
    im.add_argument("model", help="the .slx or .mdl file")
    im.add_argument("--out", required=True, metavar="DIR", help="the folder written (created if needed)")
    im.add_argument("--params", action="append", default=[], metavar="FILE.mat",
                    help="a .mat file (v5 or v7.3) whose variables join the model workspace (repeatable)")
    im.add_argument("--map", action="append", default=[], metavar="NAME=Type",
                    help="substitute a quadflow block (or a .yaml subsystem) for the S-Function, library block or "
                         "block named NAME, Simulink's port k its k-th port (repeatable)")
    im.add_argument("--map-file", metavar="FILE", help="a YAML file of substitutions: [{match, type, inputs, "
                    "outputs, parameters}]")
    im.set_defaults(func=cmd_import)

    b = sub.add_parser("blocks", help="list block types with their ports and parameters")
    b.add_argument("name", nargs="*", help="only these block types")
    b.add_argument("--diagram", metavar="FILE", help="also the block types of FILE's imports: (its Python files)")
    b.set_defaults(func=cmd_blocks)

    s = sub.add_parser("schema", help="write the JSON Schema of the diagram format (for editors)",
                       description="Write the JSON Schema (draft-07) of the diagram format: every block type "
                       "with its parameters (types, bounds, units, choices). With --diagram, the schema of that "
                       "file: its imports: blocks, its workspace parameters and its subsystems' parameters. "
                       "Editors that speak yaml-language-server read it from a first line "
                       "'# yaml-language-server: $schema=PATH' (see the README).")
    s.add_argument("--out", metavar="FILE", help="write to FILE instead of standard output")
    s.add_argument("--diagram", metavar="FILE", help="the schema of this diagram (with its imports: blocks)")
    s.set_defaults(func=cmd_schema)

    f = sub.add_parser("fis", help="evaluate or draw a MATLAB .fis fuzzy inference system")
    fsub = f.add_subparsers(dest="fis_command", metavar="ACTION", required=True)
    fe = fsub.add_parser("eval", help="print the outputs for given inputs",
                         description="Print the outputs of a FIS (.fis or .yaml) for one set of inputs, given in "
                         "input order, by name with --at, or both (values outside a range are clipped).")
    fe.add_argument("file")
    fe.add_argument("values", nargs="*", help="numbers for the first inputs, in the FIS's input order")
    fe.add_argument("--at", action="append", default=[], metavar="NAME=VALUE", help="an input by name (repeatable)")
    fs = fsub.add_parser("surface", help="draw an output over one or two inputs (PNG, SVG or PDF)",
                         description="Draw one output of a FIS against one input (a curve) or two (a surface); "
                         "the other inputs are held at --at values, or at the middle of their range.")
    fs.add_argument("file")
    fs.add_argument("--inputs", nargs="+", required=True, metavar="X", help="one or two input names")
    fs.add_argument("--output", required=True, help="the output drawn")
    fs.add_argument("--at", action="append", default=[], metavar="NAME=VALUE",
                    help="hold another input at this value (repeatable)")
    fs.add_argument("--points", type=int, default=41, help="grid points per input axis (default 41)")
    fs.add_argument("--out", metavar="FILE", help=".png, .svg or .pdf (default: beside the FIS)")
    f.set_defaults(func=cmd_fis)
    _extend(sub)
    return p


class _Parser(argparse.ArgumentParser):
    """argparse's parser, whose errors about an unknown command, choice or option name the nearest valid ones
    (runner/model/suggest.py, as every other unknown name); exit code 2 as before."""

    def error(self, message: str):
        import re

        from .model.suggest import did_you_mean
        m = re.search(r"invalid choice: '([^']*)' \(choose from (.*)\)", message)
        if m:
            choices = [c.strip().strip("'") for c in m.group(2).split(",")]
            message += did_you_mean(m.group(1), choices)
        m = re.match(r"unrecognized arguments: (\S+)", message)
        if m and m.group(1).startswith("-"):
            options = [o for a in self._actions for o in a.option_strings if o.startswith("--")]
            argv = getattr(self, "_argv", None) or []
            for a in self._actions:            # and the chosen subcommand's (the first command word given)
                if isinstance(a, argparse._SubParsersAction):
                    chosen = next((w for w in argv if w in a.choices), None)
                    if chosen is not None:
                        options += [o for x in a.choices[chosen]._actions for o in x.option_strings
                                    if o.startswith("--")]
            message += did_you_mean(m.group(1).split("=")[0], sorted(set(options)))
        super().error(message)

    def parse_args(self, args=None, namespace=None):
        self._argv = list(sys.argv[1:] if args is None else args)
        return super().parse_args(args, namespace)


def _extend(sub) -> None:
    """Commands from other modules (reproduce, fmu, sweep, study, analysis) register themselves here."""
    for mod in ("quadflow.runner.paper.reproduce", "quadflow.fmu.cli", "quadflow.runner.studies.sweep",
                "quadflow.runner.studies.study_cli", "quadflow.runner.analysis.cli"):
        module = importlib.import_module(mod)    # a command module that fails to import is a bug: say so
        module.add_parser(sub)


def main(argv: list[str] | None = None) -> int:
    import signal
    import threading
    stdout = sys.stdout
    sys.stdout = _PipeSafe(stdout)
    sigint = signal.getsignal(signal.SIGINT) if threading.current_thread() is threading.main_thread() else None
    try:
        return _main(argv)
    finally:
        sys.stdout.flush()
        sys.stdout = stdout
        if sigint is not None:
            signal.signal(signal.SIGINT, sigint)


def _main(argv: list[str] | None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "command", None):
        parser.print_help()
        return EXIT_USER_ERROR
    if getattr(args, "view", None) and args.command in ("study", "sweep"):
        from .view.live import start_study_page      # the study's live page (the studies package draws none)
        args.view_hook = start_study_page
    try:
        try:
            chosen = dict(limits.parse(item) for item in args.limit)
        except ValueError as exc:
            raise QuadflowError(str(exc)) from None
        with limits.override(**chosen):
            return args.func(args)
    except QuadflowError as exc:
        if args.debug:
            raise
        print("error: " + " ".join(str(exc).split()), file=sys.stderr)        # one line, whatever the message
        return EXIT_RUN_FAILED if isinstance(exc, SimulationError) else EXIT_USER_ERROR
    except OSError as exc:          # a file named on the command line that cannot be written or read
        if args.debug:
            raise
        where = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
        print(f"error: {where}{exc.strerror or exc}", file=sys.stderr)
        return EXIT_USER_ERROR
    except KeyboardInterrupt:
        import signal
        import threading
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, signal.SIG_IGN)  # a second Ctrl-C now would print a traceback
        print("interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # a bug in quadflow itself
        if args.debug:
            raise
        print(f"internal error: {type(exc).__name__}: {exc} (run again with --debug for the traceback)",
              file=sys.stderr)
        return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())
