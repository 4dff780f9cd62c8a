"""The workbench in Jupyter: an object whose ``_repr_html_`` is the page in an IFrame (``srcdoc``: the page
itself, every script inline, so it needs neither a server nor a file the notebook's server can reach), as
``Results.view()`` and ``quadflow.view(...)`` return."""
from __future__ import annotations

from pathlib import Path

from .page import HEIGHT, build, iframe, write_atomic
from .sources import Run, Sources


class Workbench:
    """A workbench page: ``html`` (the whole page), shown inline by Jupyter; ``save(path)`` writes it."""

    def __init__(self, html: str, title: str, height: int = HEIGHT):
        self.html = html
        self.title = title
        self.height = height

    def _repr_html_(self) -> str:
        return iframe(self.html, self.height)

    def save(self, path: str | Path) -> Path:
        path = Path(path)
        write_atomic(path, self.html)
        return path

    def __repr__(self) -> str:
        return f"<quadflow workbench page: {self.title}, {len(self.html):,} bytes>"


def of_results(results, name: str | None = None) -> Workbench:
    """The page of a Results: of its results folder when it was read from one (its record, metrics and
    diagram as ``quadflow view`` shows them), else of the signals in memory."""
    from .sources import RECORD, read_run
    store_path = getattr(results.store, "path", None)
    folder = Path(store_path).parent if store_path is not None else None
    if folder is not None and (folder / RECORD).is_file():
        run = read_run(folder, name or folder.name)
    else:
        plan = results.plan
        try:
            record = results.record()
        except Exception:  # noqa: BLE001 - a record that cannot be made is only not shown
            record = {"status": results.status}
        try:
            metrics = dict(results.metrics)
        except Exception:  # noqa: BLE001 - a metric that fails is a note, as on the command line
            metrics = {}
        label = name or (plan.diagram.name if plan is not None else "run")
        notes = []
        if results.status != "completed":
            notes.append(f"{label}: the run is {results.status}"
                         + (f", stopped at t = {results.stopped_at:g} s" if results.stopped_at is not None else "")
                         + (f": {results.error}" if results.error is not None else ""))
        run = Run(label, None, record, metrics, results.time, {lab: results[lab] for lab in results.labels}, plan,
                  notes)
    src = Sources(runs=[run], plan=run.plan or results.plan)
    return Workbench(build(src), src.title)
