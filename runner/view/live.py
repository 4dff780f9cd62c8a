"""The workbench page of a run or a study while it goes (``quadflow run --view``, ``quadflow study --view``).

The page is written when the run starts, rewritten every few seconds from what has reached the disk (a run's
signals.h5 in its staging folder, a study's table parts) and once more at the end from the finished folder.
Each rewrite goes to a temporary file beside the page that is then renamed over it, so a browser's reload always
reads a whole page; while the run goes the page says so, when it was written, and reloads itself.

The page lives beside the results folder (``DIR.html``), never inside it: a results folder holds only what
its run wrote (anything else would make the next run into it refuse to replace it), and a run's files are in
its staging folder until the end anyway. Rewrites are spaced so that building the page takes at most a fifth
of the time (at least ``INTERVAL`` seconds apart)."""
from __future__ import annotations

import os
import threading
import time
from datetime import datetime
from pathlib import Path
from typing import Callable

from quadflow.blocks.core.errors import QuadflowError

from .page import write_atomic
from .sources import Run, Sources, ViewError, read_study

INTERVAL = 3.0                      # seconds between rewrites at least
SHARE = 0.2                         # ... and at most this share of the time spent building pages


def page_beside(folder: str | Path) -> Path:
    """Where the page of a results or study folder goes: beside it, the folder's name with .html."""
    folder = Path(os.path.abspath(folder))
    return folder.parent / f"{folder.name}.html"


def _clock() -> str:
    return datetime.now().astimezone().strftime("%Y-%m-%d %H:%M:%S")


class LivePage:
    """A page rewritten by a background thread from ``snapshot()`` (the Sources and a line saying how far the
    work is) until ``finish``. ``start`` writes the first page before returning."""

    def __init__(self, page: str | Path, snapshot: Callable[[], tuple[Sources, str]],
                 interval: float = INTERVAL):
        self.page = Path(page)
        if self.page.suffix.lower() not in (".html", ".htm"):
            raise ViewError(f"--view: expected an .html file name, got {self.page}")
        if self.page.is_dir():
            raise ViewError(f"--view {self.page}: is a folder; give a file name ending in .html")
        self.snapshot = snapshot
        self.interval = interval
        self.writes = 0
        self.error: str | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._lock = threading.Lock()

    def write_now(self) -> None:
        """Build the page from the current snapshot and write it (what goes wrong becomes ``error``, the
        run goes on)."""
        from .page import build
        with self._lock:
            try:
                src, progress = self.snapshot()
                html = build(src, live={"progress": progress, "written": _clock(), "every": self.interval})
                write_atomic(self.page, html)
                self.writes += 1
                self.error = None
            except (QuadflowError, OSError, ValueError, KeyError, RuntimeError) as exc:
                self.error = f"the page {self.page} could not be written: {exc}"

    def start(self) -> "LivePage":
        self.write_now()
        if self.error and not self.page.exists():
            raise QuadflowError(self.error)
        self._thread = threading.Thread(target=self._loop, name="quadflow-live-page", daemon=True)
        self._thread.start()
        return self

    def _loop(self) -> None:
        wait = self.interval
        while not self._stop.wait(wait):
            began = time.perf_counter()
            self.write_now()
            took = time.perf_counter() - began
            wait = max(self.interval, took / SHARE - took)

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
            self._thread = None

    def finish(self, paths: list[Path] | None = None, final: Callable[[], Sources] | None = None) -> Path:
        """Stop rewriting and write the final page: of the finished folders ``paths`` (as ``quadflow view``
        writes it), else of ``final()``'s Sources; the page no longer says it is in progress."""
        from .page import build
        from .sources import read
        self.stop()
        with self._lock:
            src = read(paths) if paths else (final() if final is not None else self.snapshot()[0])
            write_atomic(self.page, build(src))
            self.writes += 1
        return self.page


# ------------------------------------------------------------------------------------------------ a run
def run_snapshot(plan, store: Path, name: str) -> Callable[[], tuple[Sources, str]]:
    """The snapshot of a run streaming its signals into ``store`` (an HDF5 file being written): the rows that
    reached the file so far, drawn with the diagram ``plan``."""
    import numpy as np

    from .sources import _read_h5
    stop = float(plan.solver.stop)
    start = float(plan.solver.start)
    record = {"status": "running", "solver": {"stop": stop}}

    def snapshot() -> tuple[Sources, str]:
        time_, data, notes = np.zeros(0), {}, []
        if store.is_file():
            try:
                time_, data = _read_h5(store)
            except (OSError, KeyError, ValueError, RuntimeError):
                notes.append(f"{name}: no rows have reached {store.name} yet")
        reached = float(time_[-1]) if len(time_) else start
        run = Run(name, None, dict(record), {}, time_, data, plan, notes)
        src = Sources(runs=[run], plan=plan)
        share = (reached - start) / (stop - start) if stop > start else 0.0
        return src, (f"the run is in progress: {len(time_):,} rows written, t = {reached:g} of {stop:g} s "
                     f"({100 * share:.0f} %)")
    snapshot.record = record            # type: ignore[attr-defined]
    return snapshot


# ---------------------------------------------------------------------------------------------- a study
def study_snapshot(folder: Path, total: Callable[[], int | None] | None = None
                   ) -> Callable[[], tuple[Sources, str]]:
    """The snapshot of a study writing into ``folder``: the rows of its finished parts."""
    plan_cache: dict = {}

    def snapshot() -> tuple[Sources, str]:
        if not (folder / "study.json").is_file():
            return Sources(notes=[f"{folder}: the study is starting; no run has finished yet"]), \
                "the study is starting"
        st = read_study(folder, plan_cache)
        done = len(st.table)
        n = total() if total is not None else None
        src = Sources(study=st, plan=st.plan, notes=list(st.notes))
        return src, (f"the study is in progress: {done:,}" + (f" of {n:,}" if n else "") + " runs finished")
    return snapshot


def start_run_page(view, out, plan, store: Path) -> LivePage:
    """The live page of a run (``quadflow run --view [PAGE]``): PAGE, else DIR.html beside ``out``, else the
    diagram's name with .html in the current folder; written before the first step."""
    from ..results.rundir import file_stem
    if isinstance(view, (str, Path)) and view is not True:
        page = Path(view)
    elif out:
        page = page_beside(out)
    else:
        page = Path(f"{file_stem(plan.diagram.name)}.html")
    name = Path(os.path.abspath(out)).name if out else plan.diagram.name
    live = LivePage(page, run_snapshot(plan, Path(store), name))
    live.record = live.snapshot.record          # the run's status, set at the end
    return live.start()


def finish_run_page(live: LivePage, folder, res) -> str:
    """Write the run's final page: of its results folder once it is in place, else of the rows it logged (a run
    without --out, or one whose folder was not written); the line saying where it is."""
    try:
        if folder is not None and folder.committed:
            live.finish([folder.target])
        else:
            if res is not None:
                live.record.update(status=res.status, stopped_at=res.stopped_at,
                                   error=str(res.error) if res.error is not None else None)
            else:
                live.record.update(status="failed", error="the run stopped before its first step")
            live.finish(final=lambda: _final_run(live))
    except (QuadflowError, OSError) as exc:
        return f"note: the page {live.page} was not finished: {exc}"
    return f"page: {live.page}"


def _final_run(live: LivePage) -> Sources:
    src, _ = live.snapshot()
    run = src.runs[0]
    rec = live.record
    if rec.get("status") != "completed":
        at = rec.get("stopped_at")
        run.notes.append(f"{run.name}: the run is {rec.get('status')}"
                         + (f", stopped at t = {at:g} s" if isinstance(at, (int, float)) else "")
                         + (f": {rec['error']}" if rec.get("error") else ""))
    if not len(run.time):
        run.notes.append(f"{run.name}: no rows were logged")
    return src


def start_study_page(view, source, out) -> LivePage:
    """The live page of a study (``quadflow study --view [PAGE]``): PAGE, else DIR.html beside the study
    folder (``out``, default results/NAME); written before the first run. Its ``progress`` is the study's
    ``on_progress``: it keeps the number of runs for the page."""
    from ..studies.study import _spec
    folder = Path(out) if out is not None else Path("results") / _spec(source).name
    folder = Path(os.path.abspath(folder))
    page = Path(view) if isinstance(view, (str, Path)) and view is not True else page_beside(folder)
    counts: dict[str, int] = {}
    live = LivePage(page, study_snapshot(folder, lambda: counts.get("total")))
    live.folder = folder

    def progress(prog) -> None:
        counts["total"] = int(prog.total)
    live.progress = progress
    live.finish_study = lambda: finish_study_page(live)
    return live.start()


def finish_study_page(live: LivePage) -> str:
    """Write the study's final page from its folder (the table as the study left it: whole, or the parts of
    one interrupted); the line saying where it is."""
    try:
        if (live.folder / "study.json").is_file():
            live.finish([live.folder])
        else:
            live.finish()
    except (QuadflowError, OSError) as exc:
        return f"note: the page {live.page} was not finished: {exc}"
    return f"page: {live.page}"
