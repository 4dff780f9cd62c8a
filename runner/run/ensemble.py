"""Ensembles: N runs of one compiled plan in one call (``quadflow.ensemble``), each run bit for bit the run that
``quadflow.simulate(source, {name: value, ..., seed_parameter: seed}, engine="compiled")`` makes alone.

How: the plan is compiled and its C library loaded once; one workspace (signals, states, parameters, the
solver's scratch), one log buffer and one ``qf_model`` are reused by every run. Per run only what differs is
written: the workspace is reset from the first run's template (one copy), then the blocks that depend on the
run's parameters are rebuilt and started, their parameters P, discrete states D and initial states X written
into it, and every random block is started again (its NoiseStream reseeded exactly as a solo run's start()
does). Nothing is translated or compiled again and no Results is built.

Which blocks depend on the varied parameters is found once, statically: the diagram is walked by the loader
itself (runner/model/diagram.py's ``_Loader``, subclassed here) and every expression's names are followed
through the levels' parameters and the values passed into subsystems (a superset: a block that names a
dependent parameter anywhere is rebuilt). Per run the same loader walks only the levels on the way to those
blocks and builds only them, with the run's parameters, so each block is built by the loader's own code.
A parameter that could change the plan itself (a block type or a file, the solver, an enabled subsystem's
control, a sample time) is refused before the first run; a rebuilt block whose shape differs (its P, d,
states, inputs) makes that run an error row.

A run that fails (a state or signal NaN or infinite, a block's start() raising, a parameter out of its
range) is a row with status ``failed`` (or ``error``) and the solo run's error text; the others go on.
"""
from __future__ import annotations

import ast
import ctypes
import gc
import math
import re
import threading
import time as _time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from quadflow.blocks.core.errors import QuadflowError, SimulationError

from ..model.diagram import ENABLE_KEYS, _Level, _Loader
from ..model.expr import expression_text
from ..model.yamlio import YMap, parse_cache
from ..plan.compiler import Plan
from .simulate import compile as compile_plan
from .simulate import diagram_source

_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_STATUS = ("completed", "failed", "error")


class NotTunable(QuadflowError):
    """A parameter an ensemble varies could change the plan itself (not only its data)."""


# ------------------------------------------------------------------------ the names a parameter value reads
def _names_in(value: Any) -> set[str]:
    """Every name an expression value could read (strings parsed; a string that does not parse: every word)."""
    out: set[str] = set()
    if isinstance(value, str):
        try:
            tree = ast.parse(value.strip(), mode="eval")
            out |= {n.id for n in ast.walk(tree) if isinstance(n, ast.Name)}
        except (SyntaxError, ValueError, RecursionError, MemoryError):
            out |= set(_NAME.findall(value))
    elif isinstance(value, dict):
        for v in value.values():
            out |= _names_in(v)
    elif isinstance(value, (list, tuple)):
        for v in value:
            out |= _names_in(v)
    return out


# ------------------------------------------------------------------------------------------ which blocks depend
class _DepLoader(_Loader):
    """The loader, recording which varied parameters each leaf block's values may depend on."""

    def __init__(self, overrides, allow_imports_outside, varied):
        super().__init__(overrides, allow_imports_outside)
        self.varied = set(varied)
        self.deps: dict[tuple[str, str], set] = {}        # (level prefix, parameter) -> varied names
        self.passed_deps: dict[str, dict[str, set]] = {}  # subsystem prefix -> {parameter: varied names}
        self.leaf_deps: dict[str, set] = {}
        self.refused: list[str] = []
        self.prefixes: list[str] = []

    def _of(self, value, prefix: str) -> set:
        out: set = set()
        for n in _names_in(value):
            out |= self.deps.get((prefix, n), set())
        return out

    def load_level(self, path, passed, prefix, stack, passed_where=None):
        self.prefixes.append(prefix)
        try:
            level, doc = super().load_level(path, passed, prefix, stack, passed_where)
        finally:
            self.prefixes.pop()
        if isinstance(doc, YMap) and isinstance(doc.get("blocks"), YMap):
            for local, entry in doc["blocks"].items():
                btype = entry.get("type") if isinstance(entry, YMap) else None
                if isinstance(btype, str) and self.deps.get((prefix, btype)):
                    self.refused.append(f"block {prefix}{local}'s type is the parameter '{btype}', which depends "
                                        f"on {', '.join(sorted(self.deps[(prefix, btype)]))}")
        return level, doc

    def _parameters(self, doc, file, passed, prefix, passed_where):
        sec = doc.get("parameters") or YMap()
        given = self.passed_deps.get(prefix, {})
        if isinstance(sec, YMap):
            for k, v in sec.items():
                full = f"{prefix}{k}"
                if full in self.overrides:
                    d = self._of(str(self.overrides[full]), prefix)
                elif k in passed:
                    d = set(given.get(k, set()))
                else:
                    d = self._of(v, prefix)
                if full in self.varied:
                    d.add(full)
                self.deps[(prefix, str(k))] = d
        names = super()._parameters(doc, file, passed, prefix, passed_where)
        for k, v in names.items():
            if isinstance(v, str) and self.deps.get((prefix, k)):
                self.refused.append(f"parameter {prefix}{k} is text ({v!r}: a block type or a file) and depends "
                                    f"on {', '.join(sorted(self.deps[(prefix, k)]))}")
        return names

    def _eval(self, value, ev, file, line, block, what, unit=""):
        if block is not None and self.prefixes:       # a value passed into a subsystem (or a leaf's: unused)
            self.passed_deps.setdefault(f"{block}.", {})[str(what)] = self._of(value, self.prefixes[-1])
        return _Loader._eval(value, ev, file, line, block, what, unit)

    def _leaf(self, hier, btype, values, entry, ev, where, base):
        self.leaf_deps[hier] = self._of(list(values.values()), self.prefixes[-1])
        return super()._leaf(hier, btype, values, entry, ev, where, base)

    def _enabled(self, local, hier, level, control, entry, ev, file, here):
        d = self._of(list(control.values()), self.prefixes[-1])
        if d:
            self.refused.append(f"subsystem {hier}'s enable or trigger settings depend on {', '.join(sorted(d))}")
        return super()._enabled(local, hier, level, control, entry, ev, file, here)


class _RunLoader(_Loader):
    """The loader building only the blocks ``wanted`` (and walking only the levels on the way to them)."""

    def __init__(self, overrides, allow_imports_outside, wanted: set, prefixes: set):
        super().__init__(overrides, allow_imports_outside)
        self.wanted, self.wanted_prefixes = wanted, prefixes

    def load_level(self, path, passed, prefix, stack, passed_where=None):
        if prefix and prefix not in self.wanted_prefixes:
            return _Level(inports={}, outports={}, out_src={}, drivers={}, logs=[]), None
        return super().load_level(path, passed, prefix, stack, passed_where)

    def _leaf(self, hier, btype, values, entry, ev, where, base):
        if hier in self.wanted:
            super()._leaf(hier, btype, values, entry, ev, where, base)

    def _enabled(self, *args, **kwargs):
        return []

    def _connect(self, *args, **kwargs):
        return None

    def _logs(self, *args, **kwargs):
        return None


# ------------------------------------------------------------------------------------------ the result
@dataclass
class EnsembleResult:
    """What :func:`ensemble` returns. ``table``: one row per run (``run``, the varied parameters, ``seed``,
    ``status`` completed/failed/error, ``error``, ``t_end`` the time reached, then the metrics: the diagram's
    ``metrics:`` (or those asked for), or ``final(label)`` of every scalar logged signal); ``signals``:
    {label: array of shape (runs, rows, *shape)} for the ``outputs`` asked for (NaN past a failed run's last
    logged row), on the common ``time`` (rows,)."""

    table: Any
    time: np.ndarray | None = None
    signals: dict = field(default_factory=dict)
    wall_s: float = 0.0
    setup_s: float = 0.0
    rebuilt: list = field(default_factory=list)       # the blocks rebuilt per run
    cpu_s: float = 0.0          # the process's CPU time after the set-up (every thread's; a shared machine's
    #                             load inflates wall_s, much less this)

    def __len__(self) -> int:
        return len(self.table)


class _LogView:
    """A run's logged rows as compute_metrics reads a Results: ``time`` and ``view[label]``."""

    def __init__(self, rows: np.ndarray, cols: dict):
        self.rows, self.cols = rows, cols
        self.time = rows[:, 0]

    def __getitem__(self, label: str) -> np.ndarray:
        col, size, shape = self.cols[label]
        return self.rows[:, col:col + size].reshape((len(self.rows),) + shape)


# ------------------------------------------------------------------------------------------ the driver
class _Driver:
    """One workspace, log buffer, noise buffers and qf_model, reused by every run of the plan."""

    def __init__(self, sim, states0: list, log_rows: int):
        from ..compiled import cgen
        from ..compiled.ctier import NOISE_ROWS, QfModel, _P
        self.sim, self.cgen = sim, cgen
        plan, lay = sim.plan, sim.cplan.layout
        sv = plan.solver
        a = sim._arrays(states0)
        sched, initial_h = sim._schedule()
        a["solv"][:] = [sv.rtol, sv.atol, sv.max_step, initial_h, -1.0 / (sv.table.order + 1), sv.zero_crossing_tol]
        self.a, self.work = a, a["work"]
        self.template = self.work.copy()
        self.noise_idx = list(lay.noise)
        nb = max(len(self.noise_idx), 1)
        self.nsched = len(sched)
        self.ints = np.zeros(len(sched) + 2 * nb, dtype=np.int64)
        self.ints[:len(sched)] = sched
        self.noise_pos = self.ints[len(sched):len(sched) + nb]
        self.noise_len = self.ints[len(sched) + nb:]
        self.log_cap = max(16, log_rows)
        self.log = np.empty((self.log_cap, lay.log_width))
        ev_cap = cgen.MAX_EVENTS_PER_STEP + 256 if plan.zc_blocks else 1
        self.ev = np.empty((ev_cap, 1 + lay.nz))
        self.bufs = [np.empty((NOISE_ROWS, states0[i].noise.width)) for i in self.noise_idx]   # then take()'s
        self.noise_rows = NOISE_ROWS
        # the rows each random block reads in a whole run: one per hit of its rate group before the stop, and the
        # one its position points at then (a run that stops early or gates the block reads fewer). A refill
        # asks its stream for no more than are left, so the last one draws up to the stream's next chunk instead
        # of NOISE_ROWS: the same rows are read, fewer drawn (the flagship: 12% fewer). 0: not known (a block
        # without a rate group)
        self.noise_need = [self._rows_read(plan, sched, i) for i in self.noise_idx]
        self.noise_given = [0] * len(self.noise_idx)
        self.noise_ptrs = (_P * nb)(*[b.ctypes.data for b in self.bufs])
        m = QfModel()
        for key, at in a["addr"].items():
            setattr(m, key, at)
        m.log, m.ev = self.log.ctypes.data, self.ev.ctypes.data
        m.sched = at = self.ints.ctypes.data
        m.noise = ctypes.addressof(self.noise_ptrs)
        m.noise_pos, m.noise_len = at + 8 * len(sched), at + 8 * (len(sched) + nb)
        m.log_cap, m.ev_cap = self.log_cap, ev_cap
        base = plan.base
        k0 = sched[0]
        m.k, m.at_forced, m.t, m.h = k0, 1, (float(k0) * base.numerator) / base.denominator, initial_h
        self.m_template = QfModel()
        ctypes.memmove(ctypes.addressof(self.m_template), ctypes.addressof(m), ctypes.sizeof(m))
        self.m, self.ref, self.msize = m, ctypes.byref(m), ctypes.sizeof(m)
        self.k1, self.adaptive, self.base = sched[1], sv.table.adaptive, base
        self.t_stop = (float(sched[1]) * base.numerator) / base.denominator     # a fixed-step run's end
        lib = sim.lib
        self.qf_init, self.qf_run = lib.qf_init, lib.qf_run
        self.rc = cgen.RC
        # what every run does first, with its addresses and codes looked up once (the per-run overhead)
        self.m_at, self.mt_at = ctypes.addressof(m), ctypes.addressof(self.m_template)
        self.noise_ints = self.ints[self.nsched:]
        self.rc_done, self.rc_noise, self.rc_nonfinite_signal = cgen.RC["done"], cgen.RC["noise"], \
            cgen.RC["nonfinite_signal"]

    @staticmethod
    def _rows_read(plan, sched: list, i: int) -> int:
        g = plan.blocks[i].group
        if g < 0:
            return 0
        first, period, k1 = sched[6 + 3 * g], sched[8 + 3 * g], sched[1]
        return max(0, -(-(k1 - first) // period)) + 1 if period > 0 else 0     # + 1: the row at the stop

    def run(self, streams: list, writes: list) -> tuple[int, str, float, list]:
        """One run: (status index, error text, time reached, [logged row blocks]). ``writes``: (array key,
        offset, values) written over the template; ``streams``: the random blocks' NoiseStreams."""
        m, RC = self.m, self.rc
        ctypes.memmove(self.m_at, self.mt_at, self.msize)
        np.copyto(self.work, self.template)
        given = self.noise_given
        if given:
            self.noise_ints.fill(0)
            given[:] = [0] * len(given)
        a = self.a
        for key, off, values in writes:
            a[key][off:off + len(values)] = values
        chunks: list = []
        done, noise, log, ref, qf_run = self.rc_done, self.rc_noise, self.log, self.ref, self.qf_run
        try:
            rc = self.qf_init(ref)
            if rc == self.rc_nonfinite_signal:
                self.sim._signal_failed(m)
            while True:
                rc = qf_run(ref, 1 << 62)
                rows = m.log_rows
                if rows:
                    chunks.append(log[:rows].copy() if rc != done or chunks else log[:rows])
                    m.log_rows = 0
                if rc == done:
                    break
                m.ev_rows = 0
                if rc == noise:
                    j = m.need
                    rows = self.noise_need[j] - given[j]
                    rows = self.noise_rows if rows <= 0 else min(rows, self.noise_rows)
                    held = self.bufs[j] = np.ascontiguousarray(streams[j].take(rows), dtype=float)
                    self.noise_ptrs[j] = held.ctypes.data       # read in place (no copy), held to the next refill
                    given[j] += rows
                    self.noise_pos[j] = 0
                    self.noise_len[j] = rows
                elif rc == RC["nonfinite"]:
                    bad = self.sim._nonfinite_block(a["X"])
                    raise SimulationError(f"a continuous state became NaN or infinite{' in ' + bad if bad else ''}",
                                          time=m.t_fail, block=bad)
                elif rc == RC["nonfinite_signal"]:
                    self.sim._signal_failed(m)
                elif rc == RC["chatter"]:
                    raise SimulationError("more than 1000 zero crossings in one step (chattering)", time=m.t_fail)
                elif rc == RC["run_failed"]:       # an Assertion (blocks/general/run_control.py)
                    pb = self.sim.plan.blocks[m.need]
                    raise pb.block.failure(pb.name, pb.where, m.t_fail)
                elif rc == RC["run_stopped"]:      # a Stop Simulation: the run completed at m.t_fail
                    return 0, "", m.t_fail, chunks
        except SimulationError as exc:
            return 1, str(exc), float(exc.time) if exc.time is not None else math.nan, chunks
        return 0, "", m.t if self.adaptive else self.t_stop, chunks


# ------------------------------------------------------------------------------------------ the ensemble
def _columns(parameters) -> dict[str, list]:
    if parameters is None:
        return {}
    if hasattr(parameters, "to_dict") and hasattr(parameters, "columns"):      # a pandas DataFrame
        return {str(c): list(parameters[c]) for c in parameters.columns}
    if not isinstance(parameters, dict):
        raise QuadflowError("ensemble: parameters is a DataFrame or a dict of equal-length arrays")
    return {str(k): list(v) if isinstance(v, (list, tuple, np.ndarray)) or hasattr(v, "__len__") and
            not isinstance(v, str) else [v] for k, v in parameters.items()}


def ensemble(source: Any, parameters: Any = None, seeds: Any = None, *, outputs: list[str] | None = None,
             metrics: list | None = None, overrides: dict[str, str] | None = None, seed_parameter: str = "seed",
             stop: Any = None, base: str | Path | None = None, allow_imports_outside: bool = False,
             every: int = 1, runs: int | None = None, threads: int = 1) -> EnsembleResult:
    """N runs of one compiled plan in one call; run k is bit for bit ``quadflow.simulate(source, overrides |
    {name: parameters[name][k], seed_parameter: seeds[k]}, engine="compiled")``.

    ``source``: a diagram (a path, YAML text, a dict, a Diagram) or a Plan made by ``quadflow.compile`` (runs
    then start from its file with ``overrides``). ``parameters``: a DataFrame or a dict of equal-length
    arrays (the diagram's parameters, ``kp`` or ``sub.kp``; values as numbers, lists or expression text).
    ``seeds``: an array (the values of the diagram parameter ``seed_parameter`` per run) or an int n (seeds
    0 .. n-1). ``outputs``: logged signals to keep, stacked (every ``every``-th row). ``metrics``: names of the
    diagram's metrics or metric specs (default: the diagram's, else the final value of each scalar logged
    signal). ``runs``: the number of runs when nothing varies (the same run repeated). Returns an
    :class:`EnsembleResult`; a failed run is a row, never an exception. ``threads``: runs shared among that
    many threads, each with its own workspace (the C code runs without the GIL; the Python between runs, the
    random draws and the metrics hold it, so two threads gain less than 2x)."""
    from ..compiled.ctier import CompiledSimulation, NotCompilable, check_compilable
    from ..results.metrics import compute_metrics, metric_specs
    started = _time.perf_counter()
    overrides = dict(overrides or {})
    cols = _columns(parameters)
    if seeds is not None:
        if isinstance(seeds, (int, np.integer)) and not isinstance(seeds, bool):
            seeds = list(range(int(seeds)))
        cols[seed_parameter] = list(seeds)
    lengths = {k: len(v) for k, v in cols.items()}
    if len(set(lengths.values())) > 1:
        raise QuadflowError(f"ensemble: parameters and seeds must have one length, got {lengths}")
    n_runs = next(iter(lengths.values()), 1 if runs is None else int(runs))
    if runs is not None and int(runs) != n_runs:
        raise QuadflowError(f"ensemble: runs={runs} but the parameters and seeds give {n_runs}")
    texts = {k: [expression_text(v, strings="expression") for v in vals] for k, vals in cols.items()}

    # --- the plan, its library, the first run's states
    if isinstance(source, Plan):
        plan = source
        src_path = Path(plan.diagram.file)
        src_text = plan.diagram.sources.get(plan.diagram.file)
        if src_text is None and not src_path.is_file():
            raise QuadflowError("ensemble: the plan's diagram is not a file; pass the diagram itself")
    else:
        plan = compile_plan(source, overrides, stop, allow_imports_outside=allow_imports_outside, base=base)
        src_path, src_text = diagram_source(source, base)
    try:
        check_compilable(plan)
    except NotCompilable as exc:
        raise QuadflowError(f"ensemble: the plan needs the compiled tier: {exc.message}") from None
    cache: dict = {}
    index = {pb.name: i for i, pb in enumerate(plan.blocks)}
    wanted: set = set()
    prefixes: set = set()
    with parse_cache(cache):
        if cols:
            first = dict(overrides, **{k: v[0] for k, v in texts.items()})
            dep = _DepLoader(first, allow_imports_outside, cols)
            if src_text is not None:
                dep.texts[src_path.resolve()] = src_text
            doc = dep.load_level(src_path, {}, "", ())[1]
            unused = set(first) - dep.used_overrides
            if unused:
                raise QuadflowError(f"ensemble: {sorted(unused)[0]}: no such parameter (parameters: "
                                    f"{', '.join(sorted(dep.parameters))})")
            for key in ("solver", "log"):
                sec = doc.get(key)
                d = dep._of(list(sec.values()) if isinstance(sec, YMap) else sec, "")
                if d:
                    dep.refused.append(f"the {key} section depends on {', '.join(sorted(d))}")
            for hier, d in dep.leaf_deps.items():
                if d and hier in index:
                    wanted.add(hier)
                elif d:
                    dep.refused.append(f"block {hier} depends on {', '.join(sorted(d))} but is not in the plan")
            if any(gi in [index[w] for w in wanted] or set(held) & {index[w] for w in wanted}
                   for gi, held in plan.enable_resets):
                dep.refused.append("an enabled subsystem that resets its states holds blocks that depend on them")
            if dep.refused:
                raise NotTunable("ensemble: these parameters could change the plan, not only its data: "
                                 + "; ".join(dep.refused))
            for w in wanted:
                parts = w.split(".")
                prefixes |= {".".join(parts[:j]) + "." for j in range(1, len(parts))}
        try:
            states0 = plan.start_blocks()
        except SimulationError:
            states0 = None
    try:        # the blocks rebuilt per run keep their parameters at run time; the others' are compiled in
        sim = CompiledSimulation(plan, tunable=sorted(wanted))
    except NotCompilable as exc:
        raise QuadflowError(f"ensemble: the plan needs the compiled tier: {exc.message}") from None
    lay = sim.cplan.layout
    rebuild = sorted((index[w] for w in wanted))
    restart = [i for i in lay.noise if i not in set(rebuild)]
    buffer_of = {i: j for j, i in enumerate(lay.noise)}      # a random block's noise buffer

    # --- what each run keeps
    specs, names = metric_specs(plan, metrics)
    col_of, at = {}, 1
    for label, s in plan.log_slots:
        col_of[label] = (at, lay.s_size[s], tuple(plan.slots[s].shape))
        at += lay.s_size[s]
    for label in outputs or []:
        if label not in col_of:
            raise QuadflowError(f"ensemble: outputs: '{label}' is not logged (logged: {', '.join(col_of)})")
    finals = np.array([col_of[nm[6:-1]][0] for nm in names] if not specs else [], dtype=np.intp)
    sv = plan.solver
    rows_hint = 4096
    if not sv.table.adaptive:
        span = sv.stop - sv.start
        interval = sv.log_interval or sv.step
        rows_hint = int(span / interval) + 2
    values = np.full((n_runs, len(names)), np.nan)
    status = np.zeros(n_runs, dtype=np.int8)
    errors = [""] * n_runs
    t_end = np.full(n_runs, np.nan)
    kept: dict[str, list] = {lab: [None] * n_runs for lab in outputs or []}
    if states0 is None:        # the base run's own start() fails: every run rebuilds that state anyway
        raise QuadflowError("ensemble: the diagram's blocks do not start with the base parameters")
    types0 = {i: _types(states0[i]) for i in rebuild}
    driver = _Driver(sim, states0, rows_hint)
    setup_s = _time.perf_counter() - started
    cpu0 = _time.process_time()

    # --- the runs (threads: each with its own driver; the C runs without the GIL)
    lock = threading.Lock()
    axis: list = [None]

    def one(k: int, driver: _Driver) -> None:
        writes, streams, new = [], [None] * len(lay.noise), {}
        try:
            if rebuild:
                run_over = dict(overrides, **{name: v[k] for name, v in texts.items()})
                loader = _RunLoader(run_over, allow_imports_outside, wanted, prefixes)
                if src_text is not None:
                    loader.texts[src_path.resolve()] = src_text
                loader.load_level(src_path, {}, "", ())
                for i in rebuild:
                    new[i] = _fit(plan, i, loader.blocks[plan.blocks[i].name].block)
            for i in restart:               # the plan's own block object: one thread at a time
                with lock:
                    streams[buffer_of[i]] = _start(plan, i, plan.blocks[i].block).noise
            for i, (blk, st) in new.items():
                writes += _writes(plan, lay, i, blk, st, states0[i], types0[i])
                if st.noise is not None:
                    streams[buffer_of[i]] = st.noise
            code, err, t, chunks = driver.run(streams, writes)
        except SimulationError as exc:
            code, err, t, chunks = 1, str(exc), (float(exc.time) if exc.time is not None else math.nan), []
        except QuadflowError as exc:
            code, err, t, chunks = 2, str(exc), math.nan, []
        finally:
            for blk, _st in new.values():
                try:
                    blk.finish()
                except Exception:
                    pass
        status[k], errors[k], t_end[k] = code, err, t
        if not chunks:
            return
        rows = chunks[0] if len(chunks) == 1 else np.concatenate(chunks)
        if code == 0:
            if specs:
                got = compute_metrics(specs, _LogView(rows, col_of), plan.diagram.file)
                values[k] = [_number(got.get(nm)) for nm in names]
            elif len(finals):
                values[k] = rows[-1, finals]
        if kept:
            with lock:
                if axis[0] is None or (code == 0 and len(rows[::every]) > len(axis[0])):
                    axis[0] = rows[::every, 0].copy()
            view = _LogView(rows, col_of)
            for lab in kept:
                kept[lab][k] = np.array(view[lab][::every])

    failures: list = []

    def share(start: int, driver: _Driver) -> None:
        try:
            for k in range(start, n_runs, n_threads):
                one(k, driver)
        except BaseException as exc:        # an error of this code (not of a run): raised after the join
            failures.append(exc)

    n_threads = max(1, min(int(threads or 1), n_runs))
    drivers = [driver] + [_Driver(sim, states0, rows_hint) for _ in range(n_threads - 1)]
    # the objects made so far (the plan, its blocks and library, the parsed diagram) live until the end: the
    # collector's passes during the runs leave them out (gc.freeze), so that a pass costs what the runs made,
    # not the whole heap (the flagship: 2.5 ms a flight of collections). Unfrozen after, unless the caller had
    # frozen objects of its own (then left as they are).
    frozen = gc.isenabled() and gc.get_freeze_count() == 0
    if frozen:
        gc.freeze()
    try:
        with parse_cache(cache):
            if n_threads == 1:
                share(0, driver)
            else:
                pool = [threading.Thread(target=share, args=(j, drivers[j]), daemon=True) for j in range(n_threads)]
                for th in pool:
                    th.start()
                for th in pool:
                    th.join()
    finally:
        if frozen:
            gc.unfreeze()
    if failures:
        raise failures[0]
    time_axis = axis[0]
    plan.finish_blocks()

    # --- the table and the stacked signals
    signals = {}
    n_rows = 0 if time_axis is None else len(time_axis)
    for lab, per_run in kept.items():
        shape = col_of[lab][2]
        out = np.full((n_runs, n_rows) + shape, np.nan)
        for k, arr in enumerate(per_run):
            if arr is not None:
                out[k, :len(arr)] = arr[:n_rows]
        signals[lab] = out
    data: dict[str, Any] = {"run": np.arange(n_runs)}
    for name, vals in cols.items():
        data[name] = vals
    data["status"] = [_STATUS[c] for c in status]
    data["error"] = errors
    data["t_end"] = t_end
    for j, nm in enumerate(names):
        data[nm] = values[:, j]
    try:
        import pandas as pd
        table = pd.DataFrame(data)
    except ImportError:                     # pandas is a dependency; a dict of arrays without it
        table = data
    return EnsembleResult(table, time_axis, signals, _time.perf_counter() - started, setup_s,
                          [plan.blocks[i].name for i in rebuild], _time.process_time() - cpu0)


def _number(v: Any) -> float:
    if isinstance(v, (bool, np.bool_, int, float, np.integer, np.floating)):
        return float(v)
    return math.nan


def _start(plan: Plan, i: int, blk):
    """Start block i for a run, as Plan.start_blocks does (its error text, at the start time)."""
    pb = plan.blocks[i]
    try:
        blk.start()
    except Exception as exc:
        msg = exc.message if isinstance(exc, QuadflowError) else f"{type(exc).__name__}: {exc}"
        raise SimulationError(f"start() failed: {msg}", time=float(plan.solver.start), block=pb.name,
                              file=pb.where.file, line=pb.where.line) from None
    return blk.kernel_run_state


def _fit(plan: Plan, i: int, blk):
    """A block rebuilt with a run's parameters, given what the compiler gives the plan's own (its resolved
    rate, its output shapes checked) and started: (block, KernelState); a QuadflowError if it would change
    the plan's shape."""
    pb = plan.blocks[i]
    old = pb.block
    why = None
    if type(blk) is not type(old):
        why = "its type"
    elif getattr(blk, "sample_time", None) != getattr(old, "sample_time", None):
        why = "its sample time"
    if why is None:
        blk.dt = old.dt
        blk.resolved_sample_time = getattr(old, "resolved_sample_time", pb.rate)
        shapes = [tuple(np.shape(w[1])) if w[0] == "const" and not isinstance(w[1], float) else
                  (() if w[0] == "const" else tuple(plan.slots[w[1]].shape)) for w in pb.inputs]
        try:
            outs = blk.output_shapes(shapes)
        except Exception:
            outs = None
        blk.rate_resolved(pb.rate)
        if outs is None or [tuple(o) if o != "any" else () for o in outs] != \
                [tuple(plan.slots[s].shape) for s in pb.outputs]:
            why = "its output shapes"
        elif (blk.num_states, blk.num_mode_states, tuple(blk.zero_crossing_directions)) != \
                (old.num_states, old.num_mode_states, tuple(old.zero_crossing_directions)):
            why = "its states"
        elif blk.kernels.work != old.kernels.work or not _same(blk.kernel_inputs(), old.kernel_inputs()):
            why = "its kernels' inputs"
    if why:
        raise QuadflowError(f"block {pb.name}: this run's parameters change {why}, which the compiled plan "
                            f"holds fixed (run it alone)")
    return blk, _start(plan, i, blk)


def _same(a, b) -> bool:
    """Equal values (nested tuples and lists, numpy arrays compared element by element)."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.shape(a) == np.shape(b) and bool(np.array_equal(a, b))
    if isinstance(a, (tuple, list)) and isinstance(b, (tuple, list)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    return type(a) is type(b) and a == b


def _types(st0) -> dict:
    """The types of a block's first-run P and d, for _writes (a value whose type cannot be had is left out:
    _writes then asks for it, raising what it raised)."""
    from ..compiled.ctranslate.cvalues import type_of
    out = {}
    for key, value in (("P", st0.P), ("D", st0.d)):
        try:
            out[key] = type_of(value)
        except Exception:
            pass
    return out


def _writes(plan: Plan, lay, i: int, blk, st, st0, types0: dict | None = None) -> list:
    """The (array, offset, values) a rebuilt block writes over the template: its P, its d, its initial states.
    ``types0``: _types(st0) (the same for every run: looked up once)."""
    from ..compiled import cgen
    from ..compiled.ctranslate.cvalues import type_of
    pb = plan.blocks[i]
    out = []
    for key, value, value0, (off, size) in (("P", st.P, st0.P, lay.p_off[i]), ("D", st.d, st0.d, lay.d_off[i])):
        if value0 == () and value == ():
            continue
        t0 = types0.get(key) if types0 is not None else None
        if type_of(value) != (type_of(value0) if t0 is None else t0):
            raise QuadflowError(f"block {pb.name}: this run's parameters change the layout of its {key} "
                                f"(run it alone)")
        if size:
            out.append((key, off, cgen.flatten(value)))
    if (st.noise is None) != (st0.noise is None) or (st.noise is not None and st.noise.width != st0.noise.width):
        raise QuadflowError(f"block {pb.name}: this run's parameters change its random draws' width (run it alone)")
    if blk.num_states:
        x0 = [float(v) for v in blk.initial_state()]
        if len(x0) != blk.num_states:
            raise SimulationError(f"initial_state has {len(x0)} values, expected {blk.num_states}",
                                  block=pb.name, time=float(plan.solver.start))
        out.append(("X", pb.state_offset, x0))
    return out
