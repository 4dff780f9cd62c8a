"""`quadflow study FILE`: the command line over runner/studies/study (the Python API tests use too)."""
from __future__ import annotations

import sys
import time
from pathlib import Path

EXIT_RUN_FAILED = 1
EXIT_INTERRUPTED = 130


def add_run_options(p) -> None:
    """Options shared by `study` and `sweep`."""
    p.add_argument("--out", metavar="DIR", help="the study folder (default: results/NAME)")
    p.add_argument("--scheduler", metavar="tls://HOST:PORT",
                   help="a running Dask scheduler, with TLS (default: a local cluster of --workers processes, "
                        "secured by a certificate made for the study)")
    p.add_argument("--security", metavar="FILE",
                   help="the --scheduler's security file (YAML: tls_ca_file, tls_client_cert, tls_client_key; "
                        "or a Dask configuration with distributed.comm.tls)")
    p.add_argument("--dashboard", action="store_true",
                   help="serve the local cluster's Dask dashboard on 127.0.0.1 (other local users can read it)")
    p.add_argument("--executor", choices=("auto", "serial", "dask"), default="auto",
                   help="where the runs go: auto (default: by the study's size, runs that take a few seconds in "
                        "all in this process, more on a local Dask cluster), serial (this process) or dask (a "
                        "local Dask cluster); --scheduler uses its own cluster")
    p.add_argument("--workers", "--jobs", type=int, dest="workers", metavar="N",
                   help="local worker processes (default: one per core; never more than cores or runs; 1 runs "
                        "in this process)")
    p.add_argument("--batch", type=int, metavar="N", help="runs per task (default: adapted to the run time)")
    p.add_argument("--resume", action="store_true", help="continue a stopped study in --out without repeating "
                   "its finished runs")
    p.add_argument("--overwrite", action="store_true", help="replace an earlier study in --out")
    p.add_argument("--no-plots", action="store_true", help="write no plots")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--engine", choices=("auto", "compiled", "interpreted"),
                   help="the engine tier of every run (default: the study file's options, else auto: compiled "
                        "where it can)")
    p.add_argument("--dry-run", action="store_true", help="check the study and print its design and first runs; "
                   "run nothing")
    p.add_argument("--view", nargs="?", const=True, default=None, metavar="PAGE",
                   help="write the workbench page of the study (as quadflow view) when it starts, rewrite it every "
                        "few seconds as runs finish, and at the end; PAGE defaults to DIR.html beside the study "
                        "folder")


def add_parser(sub) -> None:
    p = sub.add_parser("study", help="run a study file (grid, Monte Carlo, paired designs) on Dask",
                       description="Run the runs of a study file (factors, draws, samples, metrics; see "
                                   "docs/studies.md) on a local Dask cluster or --scheduler, streaming the "
                                   "results to DIR/results.parquet, with summaries and plots.")
    p.add_argument("file", help="the study file (.yaml)")
    add_run_options(p)
    p.set_defaults(func=cmd_study)


def cmd_study(args) -> int:
    return run_and_report(args.file, args)


def run_and_report(source, args) -> int:
    from .study import StudyInterrupted, study
    if args.dry_run:
        print(design_lines(source))
        return 0
    started = time.perf_counter()
    live = None
    if getattr(args, "view_hook", None):   # --view: the page, written now and rewritten as the runs finish
        live = args.view_hook(args.view, source, args.out)
        print(f"page: {live.page} (rewritten while the study goes)", file=sys.stderr)
    try:
        table = study(source, args.out, scheduler=args.scheduler, workers=args.workers, resume=args.resume,
                      overwrite=args.overwrite, progress=not args.no_progress and sys.stderr.isatty(),
                      plots=not args.no_plots, batch=args.batch, log=lambda m: print(m, file=sys.stderr),
                      engine=getattr(args, "engine", None), security=args.security, dashboard=args.dashboard,
                      executor=args.executor, on_progress=live.progress if live is not None else None)
    except StudyInterrupted as exc:
        print(f"{exc}; continue with --resume", file=sys.stderr)
        return 128 + exc.signum if exc.signum > 0 else EXIT_INTERRUPTED
    finally:
        if live is not None:
            print(live.finish_study(), file=sys.stderr)
    print(report(table, time.perf_counter() - started))
    missing = table.attrs.get("total", len(table)) > len(table)
    return EXIT_RUN_FAILED if missing or (table["status"] != "completed").any() else 0


def executor_lines(session: dict) -> list[str]:
    """Where the session's runs went, the cluster's start-up and the overhead per run beyond the runs' own
    time (the worker time a run took besides quadflow.simulate and its metrics: dispatch, transfer, storing)."""
    lines = []
    for p in session.get("phases") or []:
        if not p.get("runs"):
            continue
        where = ("in this process" if p["kind"] == "serial" else
                 f"on Dask ({'local cluster' if p['kind'] == 'local' else 'the --scheduler cluster'}, "
                 f"{p['slots']} worker thread{'s' if p['slots'] != 1 else ''}"
                 f"{', start-up %.1f s' % session['startup_s'] if session.get('startup_s') else ''})")
        lines.append(f"  {p['runs']} runs {where}: overhead {p['overhead_per_run_ms']:.2f} ms a run beyond the "
                     f"runs' own {1000 * p['runs_own_s'] / p['runs']:.3g} ms")
    return lines


def design_lines(source) -> str:
    """What --dry-run prints: the factors, the number of runs, the first runs' overrides."""
    from .study import _spec, prepare
    prepared = prepare(_spec(source))
    spec = prepared.spec
    lines = [f"{spec.name}: {len(prepared.runs)} runs ({spec.samples} sample(s) x "
             f"{len(prepared.runs) // spec.samples} cell(s)), sampling {spec.sampling}, seed {spec.seed}"
             + (f", paired on {', '.join(spec.paired)}" if spec.paired else "")]
    for f in spec.factors:
        what = (", ".join(map(str, [lv.label for lv in f.levels])) if f.levels and not f.random
                else f"{f.kind} {list(f.params) if f.params else ''}".strip())
        lines.append(f"  {f.name}: {what}")
    lines.append(f"metrics: {', '.join(prepared.metrics)}")
    for note in prepared.notices:
        lines.append(f"note: {note}")
    for r in prepared.runs[:5]:
        sets = " ".join(f"{k}={v}" for k, v in r.overrides.items())
        lines.append(f"  run {r.run_id}: {sets}")
    if len(prepared.runs) > 5:
        lines.append(f"  ... {len(prepared.runs) - 5} more")
    return "\n".join(lines)


def report(table, wall: float) -> str:
    """The lines printed after a study: counts, each metric's spread, the paired differences, what was written."""
    import pandas as pd
    folder = Path(table.attrs["folder"])
    n = len(table)
    total = table.attrs.get("total", n)
    bad = table[table["status"] != "completed"]
    lines = [f"{n if n == total else f'{n} of {total}'} runs, {n - len(bad)} completed, {len(bad)} failed, in "
             f"{wall:.1f} s ({60 * n / wall if wall > 0 else 0:.0f} runs/min including start-up)"]
    lines += executor_lines(table.attrs.get("session") or {})
    if n < total:
        lines.append(f"  {total - n} runs not made: continue with --resume")
    for _, r in bad.head(5).iterrows():
        lines.append(f"  run {r['run_id']}: {r['status']}: {r['error']}")
    summary_path = folder / "summary.csv"
    if summary_path.exists():
        s = pd.read_csv(summary_path)
        s = s[s["factor"] == "(all)"]
        if len(s):
            w = max(len("metric"), *(len(m) for m in s["metric"]))
            lines.append(f"  {'metric':<{w}}  {'mean':>10} {'std':>10} {'q05':>10} {'median':>10} {'q95':>10}")
            for _, r in s.iterrows():
                lines.append(f"  {r['metric']:<{w}}  " + " ".join(f"{r[k]:>10.4g}" for k in
                                                               ("mean", "std", "q05", "q50", "q95")))
    paired_path = folder / "paired.csv"
    if paired_path.exists():
        p = pd.read_csv(paired_path)
        p = p[p["by"] == "(all)"]
        if len(p):
            lines.append(f"paired differences (level - reference, {100 * p['confidence'].iloc[0]:g} % CI):")
            for _, r in p.iterrows():
                lines.append(f"  {r['factor']} {r['level']} - {r['reference']}: {r['metric']} "
                             f"{r['mean_diff']:+.4g} [{r['ci_low']:.4g}, {r['ci_high']:.4g}], "
                             f"p = {r['p_value']:.3g}, n = {r['n']}")
    files = sorted(x.name for x in folder.iterdir() if x.is_file() and not x.name.endswith(".tmp")
                   and not x.name.startswith("."))
    lines.append(f"wrote {folder}/ ({', '.join(files)})")
    return "\n".join(lines)
