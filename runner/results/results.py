"""Simulation results: logged signals as numpy arrays, the run's status, and writing them to a results folder.

A results folder (``Results.save``, ``quadflow run --out``) is written whole or not at all (runner/results/rundir.py):
the signal files of the chosen formats, the metrics, the plots, and ``run.json`` last. A failure after the
simulation (a plot, a metric, a full disk while writing one format) never discards the signals already
written: the failure is recorded in ``run.json`` (``failures``) and the run's status is ``failed``.
"""
from __future__ import annotations

import functools
import json
import math
import platform
import shutil
import sys
from fractions import Fraction
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterator

import numpy as np

from quadflow.blocks.core import limits
from quadflow.blocks.core.errors import QuadflowError, SimulationError

from .exports import DEFAULT_FORMATS, FILES, WRITERS
from .rundir import MARKER, RECORD, RunFolder
from .store import HDF5Store, MemoryStore, OutputError, write_hdf5

if TYPE_CHECKING:
    from ..plan.compiler import Plan

PACKAGES = ("numpy", "scipy", "networkx", "pyyaml", "fmpy", "matplotlib", "h5py", "pyarrow", "quadflow")
CHUNK_BYTES = 4 << 20          # the signal writers read this much of the run at a time


class Results:
    """Time and logged signals of one run. ``results["block.port"]`` is an array of shape (rows, *shape).

    The signals live in a store (runner/results/store.py): in memory, or in the HDF5 file of a results folder, read on
    demand. The engine fills them through a fixed-size chunk: ``open_chunk`` gives the arrays it logs rows
    into, ``flush(rows)`` hands the first ``rows`` of the chunk to the store."""

    def __init__(self, labels: list[str], shapes: list[tuple], plan: "Plan | None" = None, store: Any = None):
        self.labels = labels
        self.shapes = [tuple(s) for s in shapes]
        self.plan = plan
        width = self.row_bytes = row_bytes(self.shapes)
        self.chunk_rows = max(256, min(1 << 16, CHUNK_BYTES // width))
        if store is None or isinstance(store, (str, Path)):
            store = MemoryStore(labels, self.shapes) if store is None else HDF5Store(
                store, labels, self.shapes, self.chunk_rows, attrs=_store_attrs(plan))
        self.store = store
        self.chunk_time = np.zeros(0)
        self._chunk: list[np.ndarray] = []
        self.status = "not run"
        self.error: SimulationError | None = None
        self.stopped_at: float | None = None
        self.wall_time = 0.0
        self.extra: dict[str, Any] = {}
        self.failures: list[dict[str, str]] = []     # outputs that could not be written, after the run
        self.events: list = []
        self._metrics: dict[str, Any] | None = None

    @classmethod
    def empty(cls, plan: "Plan", store: Any = None) -> "Results":
        labels = [lab for lab, _ in plan.log_slots]
        shapes = [plan.slots[s].shape for _, s in plan.log_slots]
        return cls(labels, shapes, plan, store)

    # --------------------------------------------------------------------------- filled by the engine
    def open_chunk(self) -> list[np.ndarray]:
        """The chunk's signal arrays (chunk_rows rows each) for the engine to log into; ``chunk_time`` its times."""
        self.chunk_time = np.empty(self.chunk_rows)      # only rows the engine wrote are ever read (flush)
        self._chunk = [np.empty((self.chunk_rows,) + s) for s in self.shapes]
        return self._chunk

    def flush(self, rows: int) -> None:
        """Hand the chunk's first ``rows`` rows to the store; OutputError past ``max_output_bytes``."""
        if rows:
            limit = limits.get("max_output_bytes")
            if (self.store.rows + rows) * self.row_bytes > limit:
                raise OutputError(limits.exceeded("max_output_bytes", f"the logged signals outgrow {limit:,} "
                                                  f"bytes ({self.row_bytes} a row): the run stopped; log "
                                                  f"fewer signals or set 'log: {{interval: ...}}'"),
                                  time=self.store.last_time())
            self.store.append(self.chunk_time[:rows], [a[:rows] for a in self._chunk])

    def finish(self, status: str, error: SimulationError | None, t: float | None) -> None:
        self.status = status
        self.error = error
        self.stopped_at = t
        if isinstance(self.store, HDF5Store):
            self.store.flush()

    def last_time(self) -> float | None:
        return self.store.last_time()

    # --------------------------------------------------------------------------- reading
    @property
    def rows(self) -> int:
        return self.store.rows

    @property
    def time(self) -> np.ndarray:
        return self.store.time()

    @property
    def arrays(self) -> list[np.ndarray]:
        return [self.store.signal(k) for k in range(len(self.labels))]

    @property
    def ok(self) -> bool:
        return self.status == "completed" and not self.failures

    def __getitem__(self, label: str) -> np.ndarray:
        try:
            k = self.labels.index(label)
        except ValueError:
            raise KeyError(f"signal '{label}' was not logged (logged: {', '.join(self.labels)})") from None
        return self.store.signal(k)

    def __contains__(self, label: str) -> bool:
        return label in self.labels

    def signals(self) -> dict[str, np.ndarray]:
        return dict(zip(self.labels, self.arrays))

    def at(self, label: str, t: float) -> Any:
        """The logged value at the last logged time <= t."""
        k = int(np.searchsorted(self.time, t, side="right")) - 1
        return self[label][max(k, 0)]

    def chunks(self, rows: int | None = None) -> Iterator[tuple[np.ndarray, list[np.ndarray]]]:
        """(time, [signal arrays]) over consecutive blocks of rows: what the file writers stream from."""
        rows = rows or self.chunk_rows
        for a in range(0, self.rows, rows):
            yield self.store.read(a, min(self.rows, a + rows))
        if self.rows == 0:
            yield self.store.read(0, 0)

    def to_dataframe(self, signals: list[str] | None = None):
        """A pandas DataFrame indexed by time (s), one column per scalar signal and per component of a vector
        (``block.port[i]``), of ``signals`` (default: every logged signal)."""
        import pandas as pd

        from .exports import column_names
        labels = list(signals) if signals is not None else list(self.labels)
        cols: dict[str, np.ndarray] = {}
        for lab, name in zip(labels, labels):
            a = self[lab]
            shape = self.shapes[self.labels.index(lab)]
            if shape == ():
                cols[name] = a
            else:
                for j, col in enumerate(column_names([lab], [shape])):
                    cols[col] = a.reshape(len(a), -1)[:, j]
        return pd.DataFrame(cols, index=pd.Index(self.time, name="time"))

    def plot(self, signals: list[str] | str | None = None, ax=None, name: str | None = None, **spec):
        """Plot logged signals (``block.port`` or ``block.port[i]``; default: every logged signal) against
        time, with the legends and units of the diagram's plots; returns the matplotlib Axes. ``spec`` takes
        the keys of a ``plots:`` entry (title, ylabel, labels, colors, styles, scale, x). Onto a given ``ax``
        (to overlay runs) the lines take the axes' next colours (unless ``colors`` are given) and their legend
        starts with the run's ``name`` (default: the diagram's name). The user's matplotlib backend is never
        changed."""
        from .plots import draw_figure
        sigs = [signals] if isinstance(signals, str) else list(signals or self.labels)
        for sig in sigs:
            from .metrics import series_shape
            try:
                series_shape(sig, dict(zip(self.labels, self.shapes)))
            except ValueError as exc:
                raise KeyError(str(exc)) from None
        run = name or (self.plan.diagram.name if self.plan else "run")
        title = spec.pop("title", run)
        if ax is None:
            return draw_figure(self, {"title": title, "signals": sigs, **spec}).axes[0]
        src = draw_figure(self, {"title": title, "signals": sigs, **spec}, pyplot=False).axes[0]
        given = bool(spec.get("colors"))
        for line in src.get_lines():              # drawn apart (no pyplot figure): move the lines onto ``ax``
            kw = {"color": line.get_color()} if given else {}
            ax.plot(*line.get_data(), label=f"{run}: {line.get_label()}", linestyle=line.get_linestyle(),
                    drawstyle=line.get_drawstyle(), **kw)
        ax.set_xlabel(src.get_xlabel())
        ax.set_ylabel(src.get_ylabel())
        ax.set_title(src.get_title() if not ax.get_title() or ax.get_title() == src.get_title() else ax.get_title())
        ax.legend(fontsize=8)
        return ax

    def view(self, out: str | Path | None = None, name: str | None = None):
        """The workbench page of this run (as ``quadflow view`` writes it: the diagram, every logged signal,
        cursors): an object Jupyter shows inline (an IFrame holding the page); with ``out``, the page is also
        written there (an .html file). ``name``: the run's name on the page."""
        import importlib
        # the workbench (runner/view) reads results, so it sits above this package: it is looked up by name
        # when a page is asked for, never imported by this module
        page = importlib.import_module("quadflow.runner.view.notebook").of_results(self, name)
        if out is not None:
            page.save(out)
        return page

    def _repr_html_(self) -> str:
        """A summary for Jupyter: status, time span, the signals with their final values, the metrics."""
        from html import escape
        name = self.plan.diagram.name if self.plan is not None else "run"
        span = f"{self.time[0]:g} to {self.time[-1]:g} s" if self.rows else "no rows"
        head = (f"<b>{escape(name)}</b>: {escape(self.status)}, {self.rows} rows ({span})"
                + (f"<br><span style='color:#b00'>{escape(str(self.error))}</span>" if self.error else ""))
        rows = []
        for lab, shape in zip(self.labels, self.shapes):
            last = self[lab][-1] if self.rows else None
            value = "" if last is None else (f"{float(last):.6g}" if shape == () else
                                             escape(np.array2string(np.asarray(last), precision=4)))
            rows.append(f"<tr><td>{escape(lab)}</td><td>{escape(str(shape or 'scalar'))}</td><td>{value}</td></tr>")
        table = ("<table><tr><th>signal</th><th>shape</th><th>final value</th></tr>" + "".join(rows) + "</table>")
        try:
            metrics = self.metrics
        except QuadflowError as exc:
            metrics = {"(not computed)": str(exc)}
        mrows = "".join(f"<tr><td>{escape(k)}</td><td>{escape(f'{v:.6g}' if isinstance(v, float) else str(v))}"
                        f"</td></tr>" for k, v in metrics.items())
        return head + table + (f"<table><tr><th>metric</th><th>value</th></tr>{mrows}</table>" if mrows else "")

    @property
    def metrics(self) -> dict[str, Any]:
        """The diagram's ``metrics:`` evaluated on this run ({} when it declares none or logged nothing)."""
        if self._metrics is None:
            specs = self.plan.diagram.extra.get("metrics") if self.plan is not None else None
            if not specs or not self.rows:
                self._metrics = {}
            else:
                from .metrics import compute_metrics
                self._metrics = compute_metrics(specs, self, self.plan.diagram.file)
        return self._metrics

    # --------------------------------------------------------------------------- writing
    def record(self) -> dict:
        """What run.json holds: diagram hash, parameters after overrides, solver, seeds, versions, status."""
        plan = self.plan
        status = self.status if self.status != "completed" or not self.failures else "failed"
        error = str(self.error) if self.error else (self.failures[0]["error"] if self.failures else None)
        rec: dict[str, Any] = {"status": status, "simulation": self.status, "stopped_at": self.stopped_at,
                               "error": error, "failures": self.failures,
                               "wall_time_s": round(self.wall_time, 6), "rows": self.rows}
        if plan is not None:
            d = plan.diagram
            rec.update(diagram=d.name, file=d.file, files=sorted(set(d.files)), sha256=d.digest(),
                       parameters=dict(d.parameters), solver=plan.solver.describe(),
                       seeds={lb.name: lb.block.seed for lb in d.blocks.values()
                              if getattr(lb.block, "seed", None) is not None},
                       blocks={lb.name: {"type": lb.block.type_name, **lb.params} for lb in d.blocks.values()})
        rec["versions"] = versions()
        rec.update(self.extra)
        return _jsonable(rec)

    def save(self, out: str | Path, plots: bool = True, formats: tuple[str, ...] | list[str] | None = None,
             ) -> list[Path]:
        """Write the signals (``formats``, default npz and csv), metrics, plots (PNG) and run.json into the
        folder ``out``, whole: an earlier run there is replaced as a whole (see runner/results/rundir.py)."""
        with RunFolder(out) as folder:
            names = self.write_into(folder, plots=plots, formats=formats)
            target = folder.commit()
        return [target / n for n in names]

    def write_into(self, folder: RunFolder, plots: bool = True,
                   formats: tuple[str, ...] | list[str] | None = None) -> list[str]:
        """Write every output into an open RunFolder's staging folder, run.json last; returns the file names.

        Each output is written on its own: one that fails is removed and recorded in ``failures``."""
        written: list[str] = []
        store = FILES["hdf5"]                     # every results folder holds its signals as HDF5
        if isinstance(self.store, HDF5Store) and self.store.path == folder.path(store):
            self.store.flush()                    # streamed there during the run: the store is the export
            written.append(store)
        else:
            self._output(folder, store, written, lambda p: write_hdf5(self, p))
        for fmt in formats or DEFAULT_FORMATS:
            if fmt == "hdf5":
                continue
            name = FILES[fmt]
            self._output(folder, name, written, lambda p, fmt=fmt: WRITERS[fmt](self, p))
        if self.plan is not None and self.plan.diagram.extra.get("metrics") and self.rows and \
                not any(f["output"] == "metrics" for f in self.failures):
            def metrics_json(p: Path):
                p.write_text(json.dumps(_jsonable(self.metrics), indent=2) + "\n")
            self._output(folder, "metrics.json", written, metrics_json)
            if "parquet" in (formats or ()) and "metrics.json" in written:
                from .exports import write_metrics_parquet
                self._output(folder, "metrics.parquet", written, lambda p: write_metrics_parquet(self.metrics, p))
        if plots and self.plan is not None and self.rows:          # declared plots and Scope figures
            from .plots import _Sources, draw_plot, figure_specs, plot_files
            sources = _Sources(self.plan)
            for name, spec in plot_files(figure_specs(self)):
                self._output(folder, name, written, lambda p, spec=spec: draw_plot(self, spec, p, sources))
        path = folder.path(RECORD)
        try:
            rec = self.record()
            rec["outputs"] = written + [RECORD, MARKER]      # the marker: written by the commit
            rec["folder_id"] = folder.folder_id
            path.write_text(json.dumps(rec, indent=2) + "\n")
        except OSError as exc:
            raise QuadflowError(f"--out {folder.target}: cannot write {RECORD} ({exc.strerror or exc}); "
                                f"nothing was written, the folder is as it was") from None
        written.append(RECORD)
        return written

    def _output(self, folder: RunFolder, name: str, written: list[str], write) -> None:
        path = folder.path(name)
        try:
            write(path)
            written.append(name)
        except (QuadflowError, OSError, ValueError, TypeError, KeyError, IndexError, ImportError,
                MemoryError, RuntimeError) as exc:
            path.unlink(missing_ok=True)
            msg = exc.message if isinstance(exc, QuadflowError) else (
                exc.strerror if isinstance(exc, OSError) and exc.strerror else f"{type(exc).__name__}: {exc}")
            self.failures.append({"output": name, "error": f"{name} not written: {msg}"})


def row_bytes(shapes) -> int:
    """Bytes of one logged row as float64: the time and every element of the signals of these shapes."""
    return 8 * (1 + sum(math.prod(s) for s in shapes))


#: bytes a results folder holds per byte of logged float64 signals, by format (CSV's text is about 2.5x)
FORMAT_BYTES = {"hdf5": 1.0, "npz": 1.0, "csv": 2.5, "mat": 1.0, "parquet": 1.0}


def expected_rows(plan: "Plan") -> int:
    """At least how many rows the run logs: one a log interval, else one a fixed step, or for a variable step
    one a ``max_step`` (the solver may take more)."""
    sv = plan.solver
    if sv.log_interval:
        every = float(sv.log_interval)
    elif sv.table.adaptive:
        every = sv.max_step
    else:
        every = float(sv.step)
    return int(min(float(sv.stop - sv.start) / every, 1e18)) + 1


def check_output_size(plan: "Plan", out: Path | None = None, formats: Any = None) -> None:
    """Refuse, before the first step, a run whose logged signals would outgrow ``max_output_bytes`` or, with a
    results folder ``out``, the free space of its disk (the limit is enforced during the run as well)."""
    if not plan.log_slots:
        return
    rows = expected_rows(plan)
    width = row_bytes([plan.slots[s].shape for _, s in plan.log_slots])
    total = rows * width
    limit = limits.get("max_output_bytes")
    if total > limit:
        raise QuadflowError(limits.exceeded("max_output_bytes", f"the run would log at least {rows:,} rows of "
                                            f"{width} bytes ({total / 2 ** 30:.3g} GiB); log fewer signals, set "
                                            f"'log: {{interval: ...}}' or shorten the run"),
                            file=plan.diagram.file)
    if out is None:
        return
    need = total * sum(FORMAT_BYTES.get(f, 1.0) for f in {"hdf5", *(formats or DEFAULT_FORMATS)})
    parent = Path(out).absolute()
    while not parent.exists():
        parent = parent.parent
    try:
        free = shutil.disk_usage(parent).free
    except OSError:
        return
    if need > free:
        raise QuadflowError(f"--out {out}: the run's files need about {need / 2 ** 20:,.0f} MiB and {parent} "
                            f"has {free / 2 ** 20:,.0f} MiB free; free some space, log less or choose another "
                            f"disk", file=plan.diagram.file)


def _store_attrs(plan) -> dict[str, str]:
    """Attributes of a run's signals.h5: what made it."""
    attrs = {"quadflow": versions()["quadflow"]}
    if plan is not None:
        attrs.update(diagram=plan.diagram.name, file=plan.diagram.file)
    return attrs


def versions() -> dict[str, str]:
    """The interpreter's, the platform's and the packages' versions (a copy: callers may add to it)."""
    return dict(_versions())


@functools.lru_cache(maxsize=1)
def _versions() -> dict[str, str]:
    # once a process: each lookup scans sys.path's distributions (~1 ms a package), and a run records it twice
    out = {"python": sys.version.split()[0], "platform": platform.platform()}
    for p in PACKAGES:
        try:
            out[p] = metadata.version(p)
        except metadata.PackageNotFoundError:
            out[p] = "not installed"
    return out


def _jsonable(v: Any) -> Any:
    """A value JSON can hold exactly: an exact number that does not fit a float (or a non-finite float) is
    written as text (``"1/3"`` stays a float, ``10**400`` and ``1e-400`` as a fraction are text)."""
    if isinstance(v, bool) or v is None or isinstance(v, str):
        return v
    if isinstance(v, Fraction):
        if v.denominator == 1:
            return _jsonable(v.numerator)
        try:
            f = float(v)
        except OverflowError:
            return f"{v.numerator}/{v.denominator}"
        return f if f != 0.0 and math.isfinite(f) else f"{v.numerator}/{v.denominator}"
    if isinstance(v, (int, np.integer)):
        v = int(v)
        return v if abs(v) <= 2 ** 53 else str(v)     # JSON readers hold numbers as doubles
    if isinstance(v, (float, np.floating)):
        v = float(v)
        return v if math.isfinite(v) else str(v)
    if isinstance(v, np.ndarray):
        return _jsonable(v.tolist())
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    return str(v)
