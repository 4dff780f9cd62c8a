"""The compiled tier: a plan whose blocks are all kernels runs as C (runner/compiled/cgen.py), built with the system C
compiler and cached (runner/compiled/ccompile.py), driven from Python in chunks of major steps through ctypes.

Both tiers give the same numbers (tests/runner/test_tiers.py compares every diagram bit for bit): the C does the
interpreted tier's floating-point operations in the same order, and random blocks read the same rows, drawn in
numpy by their NoiseStream and handed to the C code in buffers.
"""
from __future__ import annotations

import ctypes
import math
import struct
import threading
import time as _time

import numpy as np
from quadflow.blocks.core.errors import QuadflowError, SimulationError

from . import ccompile, cgen
from .cloops import schedule_constants
from .ctranslate.cvalues import CodegenError
from ..plan.compiler import Plan, is_kernel_block
from ..results.interrupts import interrupted_message
from ..results.results import Results

NOISE_ROWS = 4096
CHUNK_STEPS = 20000


class NotCompilable(QuadflowError):
    """The plan has blocks without kernels (or another feature the compiled tier lacks); ``blocks`` names them."""

    def __init__(self, message: str, blocks: list[str] | None = None):
        super().__init__(message)
        self.blocks = blocks or []


_P = ctypes.c_void_p       # the model's array pointers: set from an array's address (an int), the cheapest way


class QfModel(ctypes.Structure):
    _fields_ = [(n, _P) for n in ("S", "X", "D", "P", "Y", "K", "XA", "XB", "Z0", "Z1", "log")] + [
        ("log_cap", ctypes.c_int64), ("log_rows", ctypes.c_int64), ("ev", _P), ("ev_cap", ctypes.c_int64),
        ("ev_rows", ctypes.c_int64), ("noise", _P), ("noise_pos", _P), ("noise_len", _P),
        ("sched", _P), ("solv", _P)] + [(n, ctypes.c_int64) for n in (
            "k", "iforced", "at_forced", "steps", "rejected", "need")] + [
        (n, ctypes.c_double) for n in ("t", "h", "t_fail")]

#: the model's float arrays that live in one workspace per run (in this order)
WORKSPACE = ("S", "D", "P", "X", "Y", "K", "XA", "XB", "Z0", "Z1", "solv")


def _bits(values) -> bytes:
    """Floats as their bytes: equal means bit for bit equal (-0.0 is not 0.0, a NaN equals only itself)."""
    return struct.pack(f"{len(values)}d", *values)


def tunable_names(plan: Plan, tunable=None) -> set | bool:
    """The block names (or subsystem prefixes ending in '.') whose parameters stay run-time values: the
    diagram's own (``tunable_blocks``, True for all) and ``tunable``'s."""
    declared = getattr(plan.diagram, "tunable_blocks", None)
    if tunable is True or declared is True:
        return True
    out = set(declared or ())
    if tunable is not None:
        out |= {tunable} if isinstance(tunable, str) else set(tunable)
    return out


def constant_blocks(plan: Plan, tunable=None) -> frozenset:
    """The indices of the blocks whose parameters P are compiled in as constants: every block not named
    tunable (by itself or by a subsystem prefix)."""
    names = tunable_names(plan, tunable)
    if names is True:
        return frozenset()
    prefixes = tuple(n for n in names if n.endswith("."))
    return frozenset(i for i, pb in enumerate(plan.blocks)
                     if pb.name not in names and not pb.name.startswith(prefixes))


def python_only_blocks(plan: Plan) -> list[str]:
    """Names of the blocks that keep a plan interpreted (an FMU, a user's Python block, ...)."""
    return [pb.name for pb in plan.blocks if not is_kernel_block(pb.block)]


def check_compilable(plan: Plan) -> None:
    bad = python_only_blocks(plan)
    if bad:
        kinds = sorted({plan.block(b).block.type_name for b in bad})
        raise NotCompilable(f"the compiled engine needs every block to have kernels; "
                            f"{len(bad)} block(s) are Python-only: {', '.join(bad[:10])}"
                            f"{', ...' if len(bad) > 10 else ''} ({', '.join(kinds)})", bad)
    if plan.te_blocks:
        raise NotCompilable("blocks that announce time events (" + ", ".join(plan.blocks[i].name for i in plan.te_blocks)
                            + ") need the interpreted engine")
    last = int(plan.solver.stop / plan.base)
    if last * plan.base.numerator >= 2 ** 53 or plan.base.denominator >= 2 ** 62:   # int64 ticks, exact times
        raise NotCompilable(f"the time base {plan.base} s is too fine for the compiled engine's tick arithmetic")


def run_schedule(plan: Plan) -> tuple[list[int], float]:
    """The run's tick schedule (the first and last tick, the step and log periods, the time base, then the first
    hit, offset and period of each rate group) and initial step."""
    sv, base = plan.solver, plan.base
    k0, k1 = int(sv.start / base), int(sv.stop / base)
    step = 0 if sv.table.adaptive else int(sv.step / base)
    log = int(sv.log_interval / base) if sv.log_interval else 0
    sched = [k0, k1, step, log, base.numerator, base.denominator]
    for g in plan.groups:
        p, off = int(g.period / base), int(g.offset / base)
        sched += [off + max(0, -(-(k0 - off) // p)) * p, off, p]
    span = float(sv.stop - sv.start)
    return sched, min(sv.max_step, float(plan.diagram.solver.get("initial_step", span * 1e-4)))


def generate_c(plan: Plan, states=None, constants=None, sched=None) -> "cgen.CPlan":
    """The C a run of ``plan`` compiles: the blocks of ``constants`` (default: constant_blocks(plan), as a run
    has them) with their parameters as literals, the schedule ``sched`` (default: run_schedule's) folded in.
    ``quadflow build --emit-c`` writes this, so the file is the code a run executes."""
    states = plan.start_blocks() if states is None else states
    constants = constant_blocks(plan) if constants is None else constants
    sched = run_schedule(plan)[0] if sched is None else sched
    return cgen.generate(plan, states, constants, schedule_constants(sched, len(plan.groups)))


class CompiledSimulation:
    """A plan as a compiled C library; ``run()`` returns :class:`Results` like runner.interpreted.engine.Simulation."""

    tier = "compiled"
    engine_note: str | None = None

    def __init__(self, plan: Plan, compiler: ccompile.Compiler | None = None, tunable=None):
        """``tunable``: names of blocks (hierarchical, or a subsystem's prefix ending in '.') whose parameters
        stay run-time values, besides those the diagram declares (``plan.diagram.tunable_blocks``: its
        ``tunable:`` list and the parameters given as overrides); True: every block's. The others' P is
        compiled in as constants (see tunable_blocks)."""
        check_compilable(plan)
        self.plan = plan
        self.compiler = compiler or ccompile.find_compiler()
        if self.compiler is None:
            raise NotCompilable("no C compiler found (install gcc or clang, `pip install ziglang`, or set "
                                "QUADFLOW_CC)")
        self.constants = constant_blocks(plan, tunable)
        self._log_lock = threading.Lock()
        self._build(self.plan.start_blocks())

    def _build(self, states) -> None:
        """Generate, compile (or find cached) and load the plan's C for ``self.constants``."""
        started = _time.perf_counter()
        try:
            self.cplan = generate_c(self.plan, states, self.constants, self._schedule()[0])
        except CodegenError as exc:         # a kernel outside the translatable subset: auto runs it interpreted
            raise NotCompilable(str(exc)) from None
        self._known = {i: _bits(kt.floats) for i, kt in self.cplan.layout.p_known.items()}
        self.codegen_s = _time.perf_counter() - started
        t0 = _time.perf_counter()
        self.library_path, self.cached = ccompile.build(self.cplan.source, self.compiler)
        self.compile_s = _time.perf_counter() - t0
        self.lib = ccompile.load(self.library_path)
        self.lib.qf_run.restype = ctypes.c_int
        self.lib.qf_run.argtypes = [ctypes.POINTER(QfModel), ctypes.c_int64]
        self.lib.qf_init.argtypes = [ctypes.POINTER(QfModel)]
        self.lib.qf_init.restype = ctypes.c_int
        self._events: list = []
        self.time_events: list = []        # (the compiled tier refuses blocks with time events)

    def describe(self) -> dict:
        """What run.json records about the tier."""
        return {"tier": "compiled", "compiler": self.compiler.describe(), "library": self.library_path.name,
                "from_cache": self.cached, "codegen_s": round(self.codegen_s, 4), "compile_s": round(self.compile_s, 4)}

    @property
    def events(self) -> list:
        return self._events


    # ------------------------------------------------------------------------------------ one run
    def run(self, progress: bool = False, store=None) -> Results:
        """Run to the stop time; ``store`` as for runner.interpreted.engine.Simulation.run (the rows stream into it a
        C buffer at a time)."""
        plan = self.plan
        results = Results.empty(plan, store)
        results.extra["engine"] = self.describe()
        self._events = []
        started = _time.perf_counter()
        try:
            states = self.plan.start_blocks()
            self._run(results, states)
        except KeyboardInterrupt as exc:      # Ctrl-C, or SIGTERM on the command line (runner/results/interrupts.py)
            results.finish("interrupted", SimulationError(interrupted_message(exc), time=results.last_time()),
                           results.last_time())
        except SimulationError as exc:
            results.finish("failed", exc, exc.time)
        finally:
            plan.finish_blocks()
        results.wall_time = _time.perf_counter() - started
        return results

    def _check_constants(self, states) -> None:
        """A block whose P was compiled in but differs in this run (its parameters set after the compile, by a
        caller that did not declare them tunable): the plan is built again with that block's P at run time, so
        that a run never computes with stale constants."""
        changed = [i for i, bits in self._known.items()
                   if _bits(cgen.flatten(states[i].P) if states[i].P != () else ()) != bits]
        if changed:
            self.constants = frozenset(self.constants) - set(changed)
            self._build(states)

    def _arrays(self, states):
        """The run's float arrays, views of one zeroed workspace (see WORKSPACE), with P, D and X filled."""
        self._check_constants(states)
        plan, lay = self.plan, self.cplan.layout
        n = plan.num_states
        stages = plan.solver.table.stages
        sizes = {"S": lay.n_s, "D": lay.n_d, "P": lay.n_p, "X": n + 1, "Y": n, "K": stages * n, "XA": n, "XB": n,
                 "Z0": lay.nz, "Z1": lay.nz, "solv": 6}
        work = np.zeros(sum(max(sizes[k], 1) for k in WORKSPACE))
        a, at, addr = {"work": work}, 0, {}
        base = work.ctypes.data
        for key in WORKSPACE:
            size = max(sizes[key], 1)
            a[key], addr[key] = work[at:at + size], base + 8 * at
            at += size
        a["addr"] = addr
        for i, st in enumerate(states):
            for key, value, (off, size) in (("D", st.d, lay.d_off[i]), ("P", st.P, lay.p_off[i])):
                if size:
                    flat = cgen.flatten(value)
                    if len(flat) != size:
                        raise SimulationError(f"the block's {key} changed size between runs ({size} -> {len(flat)})",
                                              block=plan.blocks[i].name)
                    a[key][off:off + size] = flat
        a["X"][:n] = plan.initial_state()
        return a

    def _schedule(self) -> tuple[list[int], float]:
        """The run's tick schedule and initial step (run_schedule), computed once."""
        if getattr(self, "_sched", None) is None:
            self._sched = run_schedule(self.plan)
        return self._sched

    def _run(self, results: Results, states) -> None:
        # the log buffer is kept between runs (its pages already mapped: about 0.01 us a logged row less on
        # bench/pid_loop.yaml); a run made while another holds it (a second thread) gets its own
        held = self._log_lock.acquire(blocking=False)
        try:
            self._run_locked(results, states, held)
        finally:
            if held:
                self._log_lock.release()

    def _run_locked(self, results: Results, states, keep_log: bool) -> None:
        plan = self.plan
        sv = plan.solver
        sched, initial_h = self._schedule()
        if schedule_constants(sched, len(plan.groups)) != self.cplan.layout.sched_known:
            self._build(states)
        a = self._arrays(states)
        lay = self.cplan.layout
        base = plan.base
        k0, k1 = sched[0], sched[1]
        a["solv"][:] = [sv.rtol, sv.atol, sv.max_step, initial_h, -1.0 / (sv.table.order + 1), sv.zero_crossing_tol]
        streams = [states[i].noise for i in lay.noise]
        nb = max(len(streams), 1)
        ints = np.zeros(len(sched) + 2 * nb, dtype=np.int64)    # the schedule, then noise_pos and noise_len
        ints[:len(sched)] = sched
        a["noise_pos"], a["noise_len"] = ints[len(sched):len(sched) + nb], ints[len(sched) + nb:]
        # written by the C code before it is read: no need to zero them
        shape = (results.chunk_rows, lay.log_width)               # the log buffer: one chunk of rows
        log = getattr(self, "_log", None) if keep_log else None
        a["log"] = log if log is not None and log.shape == shape else np.empty(shape)
        if keep_log:
            self._log = a["log"]
        ev_cap = cgen.MAX_EVENTS_PER_STEP + 256 if plan.zc_blocks else 1
        a["ev"] = np.empty((ev_cap, 1 + lay.nz))
        bufs = [np.empty((NOISE_ROWS, s.width)) for s in streams]
        noise_ptrs = (_P * nb)(*[b.ctypes.data for b in bufs])
        m = QfModel()
        for key, at in a["addr"].items():
            setattr(m, key, at)
        m.log, m.ev = a["log"].ctypes.data, a["ev"].ctypes.data
        m.sched = at = ints.ctypes.data
        m.noise = ctypes.addressof(noise_ptrs)
        m.noise_pos, m.noise_len = at + 8 * len(sched), at + 8 * (len(sched) + nb)
        m.log_cap, m.ev_cap = results.chunk_rows, ev_cap
        m.k, m.at_forced, m.t, m.h = k0, 1, (float(k0) * base.numerator) / base.denominator, initial_h
        self._keep = (a, ints, bufs, noise_ptrs, m)         # the C code holds pointers into these
        ref = ctypes.byref(m)
        rc = self.lib.qf_init(ref)
        if rc == cgen.RC["nonfinite_signal"]:
            self._signal_failed(m)
        chunk = results.open_chunk()
        try:
            self._loop(results, chunk, a, m, ref, bufs, streams)
        finally:
            self._warnings(results, a["S"])

    def _loop(self, results: Results, chunk: list, a, m, ref, bufs, streams) -> None:
        plan, sv, base = self.plan, self.plan.solver, self.plan.base
        k1 = self._schedule()[0][1]
        while True:
            rc = self.lib.qf_run(ref, CHUNK_STEPS)
            self._drain(results, chunk, a, m)
            if rc == cgen.RC["done"]:
                break
            if rc == cgen.RC["noise"]:
                j = m.need
                bufs[j][:] = streams[j].take(NOISE_ROWS)
                a["noise_pos"][j] = 0
                a["noise_len"][j] = NOISE_ROWS
            elif rc == cgen.RC["nonfinite"]:
                bad = self._nonfinite_block(a["X"])
                raise SimulationError(f"a continuous state became NaN or infinite{' in ' + bad if bad else ''}",
                                      time=m.t_fail, block=bad)
            elif rc == cgen.RC["nonfinite_signal"]:
                self._signal_failed(m)
            elif rc == cgen.RC["chatter"]:
                raise SimulationError("more than 1000 zero crossings in one step (chattering)", time=m.t_fail)
            elif rc == cgen.RC["run_failed"]:      # a block failed the run (blocks/general/run_control.py)
                pb = plan.blocks[m.need]
                raise pb.block.failure(pb.name, pb.where, m.t_fail)
            elif rc == cgen.RC["run_stopped"]:     # a block ended the run after this step's row
                pb = plan.blocks[m.need]
                results.extra.setdefault("notes", []).append(pb.block.stopped_note(pb.name, m.t_fail))
                self.steps, self.rejected = m.steps, m.rejected
                results.finish("completed", None, m.t_fail)
                return
        self.steps, self.rejected = m.steps, m.rejected
        t_end = m.t if sv.table.adaptive else (float(k1) * base.numerator) / base.denominator
        results.finish("completed", None, t_end)

    def _warnings(self, results: Results, S) -> None:
        """The notes of the blocks whose action is a warning and that asked (their first time and count, kept
        in S by qf_run_control): as the interpreted tier's, in execution order."""
        for i, at in self.cplan.layout.warn_off.items():
            if S[at + 1]:
                pb = self.plan.blocks[i]
                results.extra.setdefault("notes", []).append(
                    pb.block.warning_note(pb.name, float(S[at]), int(S[at + 1])))

    def _drain(self, results: Results, chunk: list, a, m) -> None:
        """Hand the rows logged in C to the Results' store (through its chunk), the events to self.events."""
        rows = m.log_rows
        if rows:
            buf = a["log"][:rows]
            results.chunk_time[:rows] = buf[:, 0]
            col = 1
            for arr, (_label, s) in zip(chunk, self.plan.log_slots):
                size = self.cplan.layout.s_size[s]
                arr[:rows] = buf[:, col:col + size].reshape((rows,) + arr.shape[1:])
                col += size
            results.flush(rows)
            m.log_rows = 0
        if m.ev_rows:
            for row in a["ev"][:m.ev_rows]:
                self._events.append((float(row[0]), [q for q, f in enumerate(row[1:]) if f]))
            m.ev_rows = 0

    def _signal_failed(self, m) -> None:
        """A signal became NaN or infinite at m.t_fail: the element at offset m.need of S names it (as
        runner/interpreted/engine.py's check does)."""
        lay = self.cplan.layout
        slot = next(s for s, off in lay.s_off.items() if off <= m.need < off + lay.s_size[s])
        pb = next(pb for pb in self.plan.blocks if slot in pb.outputs)
        raise SimulationError(f"signal {self.plan.slots[slot].label} became NaN or infinite", time=m.t_fail,
                              block=pb.name, file=pb.where.file, line=pb.where.line)

    def _nonfinite_block(self, X) -> str | None:
        for pb in self.plan.blocks:
            n = pb.block.num_states
            if n and not all(math.isfinite(v) for v in X[pb.state_offset:pb.state_offset + n]):
                return pb.name
        return None
