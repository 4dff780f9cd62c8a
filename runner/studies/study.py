"""`quadflow.study(...)`: run a study file's runs on Dask and return the results table as a pandas DataFrame.

The study folder (``out``) holds ``results.parquet`` (one row per run: run_id, sample, the factor values,
status, error, wall time, worker, session, the metrics), ``signals/`` (the kept signals by run id),
``summary.csv`` and ``paired.csv`` (runner/studies/study_summary), the plots (runner/studies/study_plots) and ``study.json``
(the study file's hash, the diagrams' hashes, versions, and each session's cluster and counts)."""
from __future__ import annotations

import contextlib
import datetime as _dt
import inspect
import json
import os
import re
import secrets
import shutil
import signal
import stat
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import pandas as pd

from quadflow.blocks.core.errors import DiagramError, QuadflowError

from .study_design import Run, column_kind, expand
from .study_exec import PROBE_RUNS, UNMEASURED, Batcher, Choice, Executor, Progress, choose_executor, small_reason
from .study_spec import StudySpec, load_study, study_from_mapping
from .study_store import FINISHED, MANIFEST, RESULTS, ResultStore, StoreError, read_json, schema

RECORD = "study.json"
MARKER = ".quadflow-study"           # holds the folder's random token, also in study.json and store.json
LOCK = ".quadflow-study.lock"        # flock'ed by the one study using the folder
WRITTEN = {RECORD, MARKER, LOCK, MANIFEST, RESULTS, "results.csv", "summary.csv", "paired.csv", "parts", "signals",
           "study.md", "crash_by_mission.csv", "oracle_choices.csv"} | {
              f"inference_{t}.csv" for t in ("primary", "oracle", "per_level", "per_mission", "secondary", "frame")}
# study.md and its tables: runner/paper/supervisor_study's report
PLOT_PREFIXES = ("box_", "scatter_", "heatmap_", "study_", "switch_timeline")   # the plots, and the report's
STUDY_PACKAGES = ("dask", "distributed", "pyarrow", "pandas", "h5py")


class StudyInterrupted(KeyboardInterrupt):
    """Ctrl-C (or SIGTERM, ``signum``) during a study: what was finished is in the folder (``done`` of ``total``
    runs); the others, a run cut short among them, are not done and ``--resume`` makes them."""

    def __init__(self, folder: Path, done: int, total: int, signum: int = signal.SIGINT):
        try:
            name = signal.Signals(signum).name
        except ValueError:
            name = f"signal {signum}"
        super().__init__(f"interrupted ({name}): {done} of {total} runs finished and kept in {folder}")
        self.folder, self.done, self.total, self.signum = folder, done, total, int(signum)


@dataclass
class Prepared:
    """A study checked against its diagrams: the runs to make and the table's columns."""

    spec: StudySpec
    runs: list[Run]
    metrics: list[str]
    diagram_digests: dict[str, str]
    notices: list[str] = field(default_factory=list)


def prepare(spec: StudySpec) -> Prepared:
    """Check the study against its diagrams before any run: every factor and ``set:`` name is a parameter (or a
    variable that ``set:`` uses), the first run loads and compiles, the metrics and kept signals exist."""
    from ..run.simulate import compile, load, simulate
    from .study_worker import metric_names
    params: dict[str, set[str]] = {}
    digests = {}
    for d in spec.diagrams:
        flat = load(d)
        params[d] = set(flat.parameters)
        digests[d] = flat.digest()
    variables = _set_variables(spec)
    for name in _override_names(spec):
        missing = [d for d in spec.diagrams if name not in params[d] and name not in variables]
        if missing:
            import difflib
            near = difflib.get_close_matches(name, sorted(params[missing[0]]), n=3)
            hint = f"; did you mean {', '.join(near)}?" if near else ""
            raise DiagramError(f"'{name}' is not a parameter of {Path(missing[0]).name} (and no set: entry uses "
                               f"it){hint}", file=spec.file, line=_line_of_name(spec, name))
    runs = expand(spec)
    for r in runs:
        r.overrides = {k: v for k, v in r.overrides.items() if k in params[r.diagram]}
    taken = {"path", "overrides", "stop", "progress", "raise_on_error"} & set(spec.options)
    if taken:
        raise DiagramError(f"options: '{sorted(taken)[0]}' is set by the study itself (stop: is the study's "
                           f"stop time)", file=spec.file)
    try:
        inspect.signature(simulate).bind(None, None, **spec.options)
    except TypeError as exc:
        raise DiagramError(f"options: {exc} (options are passed to quadflow.simulate)", file=spec.file) from None
    metrics: list[str] = []
    for d in spec.diagrams:
        first = next(r for r in runs if r.diagram == d)
        plan = compile(d, first.overrides, stop=spec.stop)
        try:
            names = metric_names(plan, spec.metrics)
        except QuadflowError as exc:
            raise exc.located(file=spec.file)
        metrics += [m for m in names if m not in metrics]
        logged = [lab for lab, _ in plan.log_slots]
        for s in spec.keep["signals"]:
            if s not in logged:
                raise DiagramError(f"keep: '{s}' is not logged by {Path(d).name} (logged: {', '.join(logged)})",
                                   file=spec.file)
    return Prepared(spec, runs, metrics, digests, list(spec.notices))


def _override_names(spec: StudySpec) -> list[str]:
    """Every parameter name a run may override: set: entries, level overrides, and drawn factors' names."""
    names = list(spec.fixed)
    for f in spec.factors:
        keys = [k for lv in f.levels for k in lv.overrides] if f.levels else [f.name]
        names += [k for k in keys if k not in names]
    return names


def _set_variables(spec: StudySpec) -> set[str]:
    """Factor names used by a set: expression (a factor may be a study variable rather than a parameter)."""
    import ast
    used: set[str] = set()
    for v in spec.fixed.values():
        texts = v if isinstance(v, list) else [v]
        for t in texts:
            if isinstance(t, str):
                try:
                    used |= {n.id for n in ast.walk(ast.parse(t.strip(), mode="eval")) if isinstance(n, ast.Name)}
                except SyntaxError:
                    pass
    return used & {f.name for f in spec.factors}


def _line_of_name(spec: StudySpec, name: str) -> int | None:
    if name in spec.fixed_lines:
        return spec.fixed_lines[name]
    return next((f.line for f in spec.factors if f.name == name), None)


def study(source: str | Path | dict, out: str | Path | None = None, *, scheduler: str | None = None,
          workers: int | None = None, resume: bool = False, overwrite: bool = False, progress: bool = False,
          plots: bool = True, batch: int | None = None, log: Callable[[str], None] | None = None,
          on_progress: Callable[[Progress], None] | None = None, engine: str | None = None,
          security: Any = None, dashboard: bool = False, executor: str = "auto") -> pd.DataFrame:
    """Run a study (a study file's path, or its mapping) and return its results table.

    ``out``: the study folder (default ``results/<study name>``); ``executor``: where the runs go, ``auto``
    (by the study's size: runs that take a few seconds in all run in this process, more work on a local Dask
    cluster; see study_exec.choose_executor), ``serial`` (this process) or ``dask`` (a local cluster);
    ``workers``: the local cluster's worker processes (default one per core; 1 is this process);
    ``scheduler``: a Dask scheduler address to run on instead; ``security``: the scheduler's security (a file,
    see study_exec.load_security, or a distributed Security), needed with ``scheduler`` (a local cluster is
    secured by TLS with a certificate made for this study); ``dashboard``: serve the local cluster's dashboard
    on 127.0.0.1; ``resume``: continue a stopped study in ``out`` without repeating its finished runs;
    ``overwrite``: replace an earlier study in ``out``; ``engine``: auto, compiled or interpreted for every run
    (default: the study file's options, else auto: compiled where it can). ``log`` gets the lines worth
    telling (the executor chosen, notes). Ctrl-C or SIGTERM raise StudyInterrupted once what was finished is
    kept. The table's ``attrs["session"]`` holds this session's executor, its start-up time and the overhead
    per run beyond the runs' own time."""
    spec = _spec(source)
    if engine is not None:          # --engine: the tier of every run (as the study file's options: {engine: ...})
        spec.options["engine"] = engine
    choose_executor(1, None, executor=executor)         # refuses an unknown executor before any work
    prepared = prepare(spec)
    if security is not None and not scheduler:
        raise QuadflowError("--security is the security of a --scheduler; the local cluster makes its own")
    cluster = Executor(scheduler, 0, security=security, dashboard=dashboard)     # refuses an insecure scheduler
    folder = Path(out) if out is not None else Path("results") / spec.name
    place = StudyFolder(folder, prepared, resume, overwrite)
    try:
        return _study_in(place, prepared, cluster, workers, resume, progress, plots, batch, log, on_progress,
                         executor)
    finally:
        place.close()


def _study_in(place: "StudyFolder", prepared: Prepared, cluster: Executor, workers, resume, progress, plots,
              batch, log, on_progress, executor: str = "auto") -> pd.DataFrame:
    spec, folder, record = prepared.spec, place.folder, place.record
    say = log or (lambda _msg: None)
    factors = [(f.name, column_kind(f)) for f in spec.factors]
    store = ResultStore(folder, schema(factors, prepared.metrics), study=spec.digest, token=record["token"],
                        resume=resume)
    finished = store.finished_ids() if resume else set()
    todo = [r for r in prepared.runs if r.run_id not in finished]
    notices = prepared.notices
    choice = choose_executor(len(todo), None, scheduler=cluster.scheduler, workers=workers, executor=executor,
                             notices=notices)
    for n in notices:
        say(f"note: {n}")
    if resume:
        say(f"resuming: {len(finished)} of {len(prepared.runs)} runs already finished")
    by_id = {r.run_id: r for r in prepared.runs}
    session = len(record["sessions"]) + 1
    prog = Progress(total=len(prepared.runs), done=len(finished))
    bar = _bar(prog, progress)
    status = "error"
    stop = _Stop()
    info: dict[str, Any] = {"session": session, "started": _now(), "status": "running", "runs_to_make": len(todo)}
    record["sessions"].append(info)
    job = _job(spec)
    items = [(r.run_id, r.diagram, r.overrides) for r in todo]
    phases: list[dict] = []           # per executor used: runs, wall, the runs' own time, slots
    tiers: dict[str, int] = {}
    try:
        def on_rows(rows: list[dict]) -> None:
            for r in rows:
                run = by_id[r["run_id"]]
                r.update(run.values, sample=run.sample, session=session)
                if r.get("status") in FINISHED:
                    prog.done += 1
                    prog.failed += r["status"] != "completed"
                    if phases:
                        phases[-1]["runs"] += 1
                        phases[-1]["run_s"] += float(r.get("wall_s") or 0.0)
                    if r.get("tier"):
                        tiers[r["tier"]] = tiers.get(r["tier"], 0) + 1
            store.add(rows)
            if bar is not None:
                bar.n = prog.done
                bar.set_postfix(failed=prog.failed, refresh=False)
                bar.refresh()
            if on_progress is not None:
                on_progress(prog)

        run_started, cpu_started = time.perf_counter(), time.process_time()
        with stop:
            batcher = Batcher(1, fixed=batch)
            if choice.kind == "serial" and choice.reason == UNMEASURED:
                # auto: the first runs, made here, measure the run time; the rest go where it says
                items, choice = _serial_while_small(items, job, on_rows, batcher, phases, info, record, folder,
                                                    notices, say)
            if items:
                cluster.workers = choice.workers
                cluster.local = choice.kind == "local"
                say(choice.line())
                info["executor"] = {"kind": choice.kind, "workers": choice.workers, "reason": choice.reason}
                started = time.perf_counter()
                with cluster:
                    info["startup_s"] = round(time.perf_counter() - started, 4)
                    info["cluster"] = cluster.describe()
                    _write_record(folder, record)
                    if cluster.dashboard():
                        say(f"dashboard: {cluster.dashboard()}")
                    batcher.slots = cluster.slots()
                    phases.append({"kind": choice.kind, "runs": 0, "run_s": 0.0, "slots": cluster.slots(),
                                   "started": time.perf_counter()})
                    cluster.run(items, job, on_rows, batcher)
                    phases[-1]["wall_s"] = time.perf_counter() - phases[-1]["started"]
            info["run_phase_s"] = round(time.perf_counter() - run_started, 4)
            info["client_cpu_s"] = round(time.process_time() - cpu_started, 4)   # this process: client, store,
            #                                                                      and a local cluster's scheduler
        status = "completed"
    except KeyboardInterrupt:
        status = "interrupted"
    finally:
        if bar is not None:
            bar.close()
        with _Stop.deferred() as late:      # a second Ctrl-C or SIGTERM must not cut the record short
            store.compact()
            done = len(store.finished_ids())
            if status == "completed" and done < len(prepared.runs):
                status = "incomplete"      # a run that came back without a result: it is not done
            info.update(status=status, finished=_now(), runs_finished=done, runs_failed=prog.failed,
                        runs_not_made=len(prepared.runs) - done, tiers=tiers, phases=_phase_overheads(phases))
            record["status"] = status
            _write_record(folder, record)
    if status == "interrupted" or late:
        raise StudyInterrupted(folder, done, len(prepared.runs), late[0] if late and status != "interrupted"
                               else stop.signum)
    table = store.read().to_pandas()
    table.to_csv(folder / "results.csv", index=False)
    table.attrs.update(folder=str(folder), metrics=prepared.metrics, factors=[f.name for f in spec.factors],
                       session=info, total=len(prepared.runs))
    if len(table):
        from .study_summary import write_summaries
        write_summaries(table, spec, prepared.metrics, folder)
        if plots:
            from .study_plots import plot_study
            plot_study(table, spec, prepared.metrics, folder)
    return table


def _serial_while_small(items: list, job: dict, on_rows, batcher: Batcher, phases: list[dict], info: dict,
                        record: dict, folder: Path, notices: list[str], say) -> tuple[list, "Choice"]:
    """Make runs in this process while the work left is too little for a cluster (study_exec.choose_executor,
    judged from the runs made so far: the first run's time is left out once there are others, as it holds the
    compiled tier's one-time C build). Returns the runs not made and the executor for them."""
    serial = Executor(None, 1)
    info["executor"] = {"kind": "serial", "workers": 1, "reason": "measuring the run time"}
    info["cluster"] = serial.describe()
    info["startup_s"] = 0.0
    _write_record(folder, record)
    phases.append({"kind": "serial", "runs": 0, "run_s": 0.0, "slots": 1, "started": time.perf_counter()})
    times: list[float] = []
    said = False
    try:
        while items:
            serial.run(items[:1], job, lambda rows: (times.extend(float(r.get("wall_s") or 0.0) for r in rows),
                                                     on_rows(rows)), batcher)
            items = items[1:]
            if not items:
                break
            est = sum(times[1:]) / len(times[1:]) if len(times) > 1 else times[0]
            choice = choose_executor(len(items), est, notices=notices)
            if choice.kind != "serial":
                if len(times) >= PROBE_RUNS:
                    return items, choice
            elif not said and len(times) >= PROBE_RUNS:
                line = Choice("serial", 1, small_reason(len(items) + len(times), est)).line()
                say(line)
                info["executor"]["reason"] = line.split(" (", 1)[1][:-1]
                said = True
    finally:
        phases[-1]["wall_s"] = time.perf_counter() - phases[-1]["started"]
    if not said:
        est = sum(times[1:]) / len(times[1:]) if len(times) > 1 else times[0] if times else 0.0
        reason = small_reason(len(times), est) if len(times) > 1 else f"{len(times)} run to make"
        say(Choice("serial", 1, reason).line())
        info["executor"]["reason"] = reason
    return items, Choice("serial", 1, info["executor"]["reason"])


def _phase_overheads(phases: list[dict]) -> list[dict]:
    """Each executor's share of the session: its runs, its wall time, and the overhead per run: the worker
    time each run took beyond its own (``quadflow.simulate`` and its metrics, the row's wall_s): dispatch,
    transfer, storing the row, and the time workers waited for work."""
    out = []
    for p in phases:
        wall = p.get("wall_s", time.perf_counter() - p["started"])
        n = p["runs"]
        over = (p["slots"] * wall - p["run_s"]) / n if n else None
        out.append({"kind": p["kind"], "runs": n, "slots": p["slots"], "wall_s": round(wall, 4),
                    "runs_own_s": round(p["run_s"], 4),
                    "overhead_per_run_ms": None if over is None else round(1000 * over, 3)})
    return out


class _Stop:
    """While a study runs: SIGTERM raises KeyboardInterrupt as Ctrl-C does (the study keeps what is finished
    and records itself as interrupted); ``signum`` is the signal that stopped it (SIGINT by default)."""

    def __init__(self):
        self.signum = signal.SIGINT
        self._previous = None

    def _handler(self, signum, _frame):
        self.signum = signum
        raise KeyboardInterrupt

    def __enter__(self) -> "_Stop":
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGTERM, self._handler)
        return self

    def __exit__(self, *exc) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGTERM, self._previous)
            self._previous = None

    @staticmethod
    @contextlib.contextmanager
    def deferred():
        """Ctrl-C and SIGTERM wait until the block is done (the list it yields holds them), so that a record is
        never half written."""
        caught: list[int] = []
        if threading.current_thread() is not threading.main_thread():
            yield caught
            return
        previous = {n: signal.signal(n, lambda signum, _f: caught.append(signum))
                    for n in (signal.SIGINT, signal.SIGTERM)}
        try:
            yield caught
        finally:
            for n, h in previous.items():
                signal.signal(n, h)


def _spec(source: str | Path | dict) -> StudySpec:
    if isinstance(source, dict):
        import hashlib

        import yaml

        from ..model.yamlio import load_yaml_text
        text = yaml.safe_dump(source, sort_keys=False)
        return study_from_mapping(load_yaml_text(text, "<study>"), "<study>", Path.cwd(),
                                  hashlib.sha256(text.encode()).hexdigest())
    return load_study(source)


def _job(spec: StudySpec) -> dict:
    return {"stop": spec.stop, "metrics": spec.metrics, "keep": spec.keep, "options": spec.options}


class StudyFolder:
    """A study's folder, locked for the one study that uses it, with the record (study.json) to continue or a
    new one.

    A folder is continued (``resume``) or replaced (``overwrite``) only when it is provably one a study made:
    its marker file holds the random token that its study.json holds too; and it is replaced only when it holds
    nothing but the files a study writes. The current folder, its ancestors, the home folder and the root are
    never study folders."""

    def __init__(self, folder: Path, prepared: Prepared, resume: bool, overwrite: bool):
        if resume and overwrite:
            raise StudyFolderError("--resume and --overwrite exclude each other")
        self.given = Path(folder)
        self.folder = self._place(self.given)
        self._fd: int | None = None
        if self.folder.exists():
            if not self._ours_or_empty():
                raise StudyFolderError(f"{self.given} exists and is not a study folder: choose an empty or new "
                                       f"--out")
            if RECORD in self._entries():
                self._proven()          # before the lock file is made in it: a folder not ours is left untouched
        self.folder.mkdir(parents=True, exist_ok=True)
        self._lock()
        try:
            self.record = self._open(prepared, resume, overwrite)
        except BaseException:
            self.close()
            raise

    # ------------------------------------------------------------------------------------------- checks
    def _place(self, given: Path) -> Path:
        if str(given).strip() == "":
            raise StudyFolderError("--out: expected a folder name, got an empty string")
        folder = Path(os.path.abspath(given)).resolve()
        cwd = Path.cwd().resolve()
        try:
            home: Path | None = Path.home().resolve()
        except (RuntimeError, KeyError):
            home = None
        if folder == cwd or folder in cwd.parents or folder == home or folder.parent == folder:
            what = ("the current folder" if folder == cwd else "the home folder" if folder == home
                    else "the file system root" if folder.parent == folder else "a folder that holds the current one")
            raise StudyFolderError(f"--out {given}: is {what}; a study needs a folder of its own (a new or empty "
                                   f"one, such as {Path(given) / 'study'})")
        if folder.exists() and not folder.is_dir():
            raise StudyFolderError(f"--out {given}: exists and is not a folder")
        return folder

    def _entries(self) -> set[str]:
        try:
            return set(os.listdir(self.folder))
        except OSError as exc:
            raise StudyFolderError(f"--out {self.given}: cannot be read ({exc.strerror})") from None

    def _ours_or_empty(self) -> bool:
        entries = self._entries()
        return not entries - {LOCK, MARKER} or RECORD in entries

    def _foreign(self) -> list[str]:
        """Entries a study does not write (a user's files in a study folder, or in its parts/ and signals/)."""
        def written(name: str) -> bool:
            base = name[:-4] if name.endswith(".tmp") else name
            p = self.folder / name
            if base in ("parts", "signals"):
                return True
            if p.is_dir() and not p.is_symlink():
                return False
            return base in WRITTEN or (base.startswith(PLOT_PREFIXES) and base.endswith(".png"))
        foreign = [n for n in self._entries() if not written(n)]
        for sub, ext in (("parts", ".parquet"), ("signals", ".h5")):
            p = self.folder / sub
            if p.is_dir() and not p.is_symlink():
                foreign += [f"{sub}/{n}" for n in os.listdir(p)
                            if not re.match(rf"^\d{{6}}\{ext}(\.tmp)?$", n) or (p / n).is_dir()]
        return sorted(foreign)

    def _lock(self) -> None:
        from ..results.rundir import try_flock
        path = self.folder / LOCK
        try:
            fd = try_flock(path, 0o600, os.O_NOFOLLOW)
        except OSError as exc:
            raise StudyFolderError(f"{path}: cannot be opened as the study's lock ({exc.strerror})") from None
        if fd is None:
            raise StudyFolderError(f"--out {self.given}: another study is using this folder now (it holds "
                                   f"{LOCK}); wait for it to end, or choose another --out")
        self._fd = fd

    def close(self) -> None:
        if self._fd is not None:
            os.close(self._fd)          # the lock file stays: removing it would let a waiting study lock another
            self._fd = None

    # ------------------------------------------------------------------------------------------- opening
    def _open(self, prepared: Prepared, resume: bool, overwrite: bool) -> dict:
        entries = self._entries() - {LOCK}
        given = self.given
        if RECORD in entries:
            old = self._proven()
            if resume:
                spec = prepared.spec
                if old.get("sha256") != spec.digest or old.get("diagrams") != prepared.diagram_digests:
                    what = "study file" if old.get("sha256") != spec.digest else "diagram"
                    raise StudyFolderError(f"--resume: the {what} changed since {given} was started: its runs "
                                           f"would not be the same study (start a new folder, or --overwrite)")
                return old
            if not overwrite:
                raise StudyFolderError(f"{given} already holds a study: --resume to continue it, or --overwrite "
                                       f"to replace it")
            foreign = self._foreign()
            if foreign:
                raise StudyFolderError(f"--overwrite: {given} holds files a study does not write "
                                       f"({', '.join(foreign[:5])}{', ...' if len(foreign) > 5 else ''}): "
                                       f"nothing was deleted; move them away, or choose another --out")
            self._clear()
        elif resume:
            raise StudyFolderError(f"--resume: {given} holds no study ({RECORD} not found)")
        elif entries - {MARKER}:
            raise StudyFolderError(f"{given} exists and is not a study folder: choose an empty or new --out")
        return self._new(prepared)

    def _proven(self) -> dict:
        """The folder's study.json, when the folder is provably a study's (its marker holds study.json's token)."""
        try:
            record = read_json(self.folder / RECORD, "the study record")
        except StoreError as exc:
            raise StudyFolderError(exc.message) from None
        token = record.get("token")
        marker = self.folder / MARKER
        try:
            st = os.lstat(marker)
            held = marker.read_text(encoding="ascii").strip() if stat.S_ISREG(st.st_mode) and st.st_size < 200 else None
        except (OSError, UnicodeDecodeError):
            held = None
        if not isinstance(token, str) or len(token) < 32 or held != token:
            raise StudyFolderError(f"{self.given}: holds a {RECORD} but is not provably a quadflow study folder "
                                   f"(its {MARKER} token is missing or differs from the record's): nothing was "
                                   f"changed; remove the folder yourself, or choose another --out")
        sessions = record.get("sessions")
        if not isinstance(sessions, list) or not all(isinstance(x, dict) for x in sessions):
            raise StudyFolderError(f"{self.folder / RECORD}: not a study record (expected a list of sessions)")
        return record

    def _clear(self) -> None:
        """Remove what the earlier study wrote (only its files: _foreign() found no other)."""
        for name in self._entries() - {LOCK}:
            p = self.folder / name
            if p.is_dir() and not p.is_symlink():
                shutil.rmtree(p)
            else:
                p.unlink()

    def _new(self, prepared: Prepared) -> dict:
        spec = prepared.spec
        token = secrets.token_hex(16)
        marker = self.folder / MARKER
        if os.path.lexists(marker):
            marker.unlink()
        fd = os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY | os.O_NOFOLLOW, 0o644)
        with os.fdopen(fd, "w") as f:
            f.write(token + "\n")
        from ..results.results import versions
        vers = versions()
        from importlib import metadata
        for p in STUDY_PACKAGES:
            try:
                vers[p] = metadata.version(p)
            except metadata.PackageNotFoundError:
                vers[p] = "not installed"
        record = {"study": spec.name, "file": spec.file, "sha256": spec.digest, "token": token,
                  "diagrams": prepared.diagram_digests, "runs": len(prepared.runs), "design": _design(spec),
                  "metrics": prepared.metrics, "versions": vers, "status": "running", "sessions": []}
        _write_record(self.folder, record)
        return record


class StudyFolderError(QuadflowError):
    """The study folder cannot be used: not a study's, in use, or one that must never be replaced."""


def _design(spec: StudySpec) -> dict:
    factors = []
    for f in spec.factors:
        item: dict[str, Any] = {"name": f.name, "kind": f.kind}
        if f.levels:
            item["levels"] = [lv.label for lv in f.levels]
        if f.params:
            item["params"] = list(f.params)
        factors.append(item)
    return {"samples": spec.samples, "sampling": spec.sampling, "seed": spec.seed, "paired": spec.paired,
            "set": {k: str(v) for k, v in spec.fixed.items()}, "stop": None if spec.stop is None else str(spec.stop),
            "factors": factors, "options": {k: str(v) for k, v in spec.options.items()}}


def _write_record(folder: Path, record: dict) -> None:
    tmp = folder / (RECORD + ".tmp")
    if os.path.lexists(tmp):
        tmp.unlink()
    tmp.write_text(json.dumps(record, indent=2, default=str) + "\n")
    tmp.replace(folder / RECORD)


def _now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


def _bar(prog: Progress, enabled: bool):
    if not enabled:
        return None
    from tqdm import tqdm
    return tqdm(total=prog.total, initial=prog.done, unit="run", dynamic_ncols=True, leave=True)


__all__ = ["study", "prepare", "Prepared", "StudyInterrupted", "StudyFolder", "StudyFolderError"]
