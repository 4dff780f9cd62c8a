"""The compiled tier's code: the whole plan as one C file (runner/compiled/ctier.py builds and runs it).

The C mirrors runner/interpreted/pygen.py and runner/interpreted/engine.py operation for operation, so that both tiers compute the same
floating-point numbers: the same schedule on integer ticks (hits of rate group g at ticks ``first + j period``),
the same major-step order (outputs in execution order, the log, jumps then updates per block, then the solver),
the same Butcher-table arithmetic (coefficients printed as Python prints them, operations in Python's order),
the same step-size control and zero-crossing bisection. Kernels are translated by runner/compiled/ctranslate/translate.py.

Memory (one ``qf_model`` per run, all arrays owned by Python): S signals (each block's outputs, then its work,
contiguous), X continuous states, D discrete states, P parameters, the log buffer, the event buffer and one
buffer of random rows per random block. Of a run's values only the parameters of the blocks compiled with
constant P (``generate``'s ``constants``: those nobody declared tunable, runner/compiled/ctier.py) are in the C
text; the others, initial states, times and tolerances are data, so a sweep of tunable parameters or a new stop
time reuses the compiled library. The entry points
(``qf_init``, ``qf_run``, ``qf_outputs``, ``qf_updates``, ``qf_derivatives``, ``qf_zero_crossings``) are those an FMU
wrapper needs too: docs/kernels.md describes them.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from fractions import Fraction

from quadflow.blocks.core.kernel import signature
from quadflow.runner.compiled.ctranslate.cvalues import (INT, SCALAR, Tup, c_float, flat_size, flatten, known,
                                                         type_of)
from quadflow.runner.compiled.ctranslate.translate import _Translator

from .ctext import c_comment_text
from ..model.building import gc_paused
from ..plan.compiler import Plan, reset_layout

#: grows when the C interface (qf_model, return codes) changes: part of the cache key
ABI = 3
RC = {"done": 0, "chunk": 1, "log_full": 2, "noise": 3, "nonfinite": 4, "chatter": 5, "events_full": 6,
      "nonfinite_signal": 7, "run_stopped": 8, "run_failed": 9}
MAX_EVENTS_PER_STEP = 1000
FUNC_LINES = 400       # generated functions are split into parts of about this many lines (no size limits)
#: a plan with at most this many continuous states, whose minor outputs and derivatives each fit one part, has
#: its solver stage inlined whole (QF_HOT) with the stage state and derivatives in local arrays: the compiler
#: then keeps them in registers instead of storing and reloading them between stages (measured on
#: bench/pid_loop.yaml: 0.083 -> 0.073 us a step). Larger plans keep calls and the model's scratch arrays.
HOT_STATES = 64
HOT_DEFINE = """#if defined(__GNUC__) || defined(__clang__)
#define QF_HOT static inline __attribute__((always_inline))
#else
#define QF_HOT static inline
#endif"""
#: a hot plan is small: GCC compiles it at -O3 (complete unrolling of the kernels' short loops, scalar
#: replacement of their arrays; no change to the arithmetic: no fast-math, no contraction). bench/pid_loop.yaml:
#: 0.092 -> 0.077 us a step (bench/bench_constants.py's harness, CPU time)
HOT_OPTIMIZE = """#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC optimize ("O3")
#endif"""

MODEL_STRUCT = """\
typedef struct {
    double *S, *X, *D;              /* signals, continuous states, discrete states */
    const double *P;                /* parameters */
    double *Y, *K, *XA, *XB, *Z0, *Z1;  /* scratch: stage state, stage derivatives, saved states, zc values */
    double *log; int64_t log_cap, log_rows;
    double *ev; int64_t ev_cap, ev_rows;
    double **noise; int64_t *noise_pos, *noise_len;
    const int64_t *sched;           /* k0 k1 step log num den, then first offset period per rate group */
    const double *solv;             /* rtol atol max_step initial_step error_exponent zero_crossing_tol */
    int64_t k, iforced, at_forced, steps, rejected, need;
    double t, h, t_fail;
} qf_model;
"""


@dataclass
class Layout:
    """Where everything lives in the model's arrays (computed from the plan; ctier.py fills the arrays)."""
    s_off: dict = field(default_factory=dict)       # slot index -> offset in S
    s_size: dict = field(default_factory=dict)
    w_off: dict = field(default_factory=dict)       # block index -> offset of its work in S
    d_off: dict = field(default_factory=dict)       # block index -> (offset, size) in D
    p_off: dict = field(default_factory=dict)       # block index -> (offset, size) in P
    p_known: dict = field(default_factory=dict)     # block index -> its P compiled in (a Known type)
    sched_known: dict = field(default_factory=dict)  # schedule index -> the value compiled in
    noise: list = field(default_factory=list)       # block indices of random blocks, buffer order
    n_s: int = 0
    n_d: int = 0
    n_p: int = 0
    nz: int = 0
    log_width: int = 0
    control: list = field(default_factory=list)     # indices of the blocks that may end the run (stops_run)
    warn_off: dict = field(default_factory=dict)    # block index -> offset in S of [first time, count] of its
    #                                                 warnings (a "warn" block of blocks/general/run_control.py)


@dataclass
class CPlan:
    source: str
    layout: Layout
    states: list            # per block: the KernelState used for the types (P, d)


def _fmt(c: Fraction) -> str:
    return repr(float(c))


class _Writer:
    def __init__(self):
        self.lines: list[str] = []

    def add(self, text: str):
        self.lines.append(text)


@gc_paused
def generate(plan: Plan, states: list, constants=(), schedule: dict | None = None) -> CPlan:
    """C for ``plan``; ``states[i]`` is block i's KernelState (for the types of P and d). The blocks whose
    indices are in ``constants`` have their parameters P compiled in: their kernels are translated for these
    values (runner/compiled/ctranslate/cvalues.Known), so the C compiler folds them and the tests they decide
    are gone; ``layout.p_known`` records the values (a run whose P differs must not use this C). Their P is
    still in the model's array, where a run-time index reads it. ``schedule``: the schedule's structural
    entries compiled in (runner/compiled/cloops.schedule_constants; ``layout.sched_known``), None to read the
    whole schedule at run time (the FMU export's tick grid changes at run time)."""
    pbs = plan.blocks
    n = plan.num_states
    lay = Layout()
    for i, pb in enumerate(pbs):          # each block's outputs, then its work, contiguous
        for s in pb.outputs:
            size = flat_size_of(plan.slots[s].shape)
            lay.s_off[s], lay.s_size[s] = lay.n_s, size
            lay.n_s += size
        if pb.block.kernels.work:
            lay.w_off[i] = lay.n_s
            lay.n_s += pb.block.kernels.work
        st = states[i]
        dn = len(flatten(st.d)) if st.d != () else 0
        lay.d_off[i] = (lay.n_d, dn)
        lay.n_d += dn
        pn = len(flatten(st.P)) if st.P != () else 0
        lay.p_off[i] = (lay.n_p, pn)
        if pn and i in constants:
            kt = known(type_of(st.P, f"block {pb.name}: P"), flatten(st.P))
            if kt is not None:
                lay.p_known[i] = kt
        lay.n_p += pn
        if st.noise is not None:
            lay.noise.append(i)
    lay.control = [i for i, pb in enumerate(pbs) if getattr(pb.block, "stops_run", False)]
    for i in lay.control:               # after every signal and work: zeroed at a run's start, never logged
        if pbs[i].block.stop_action == "warn":
            lay.warn_off[i] = lay.n_s
            lay.n_s += 2
    lay.nz = sum(len(pbs[i].block.zero_crossing_directions) for i in plan.zc_blocks)
    lay.log_width = 1 + sum(lay.s_size[s] for _, s in plan.log_slots)
    lay.sched_known = dict(schedule or {})
    tr = _Translator()
    consts: list[str] = []
    body = _Writer()
    calls = _Calls(plan, states, lay, tr, consts)

    # ------------------------------------------------------------------ major step: outputs, updates
    def emit_split(name, sig, items, prologue, ret=None, qual="static"):
        """Function ``name`` doing ``items`` (lists of lines), split into parts of bounded size."""
        parts, cur, size = [], [], 0
        for it in items:
            cur.extend(it)
            size += len(it)
            if size >= FUNC_LINES:
                parts.append(cur)
                cur, size = [], 0
        if cur or not parts:
            parts.append(cur)
        for k, part in enumerate(parts):
            body.add(f"{qual} {'int' if ret else 'void'} {name}_{k}({sig})\n{{")
            for line in prologue:
                body.add(line)
            if ret:
                body.add("    int moved = 0;")
            for line in part:
                body.add(line)
            if ret:
                body.add("    return moved;")
            body.add("}")
        args = ", ".join(a.split()[-1].lstrip("*") for a in sig.split(", "))
        body.add(f"{qual} {'int' if ret else 'void'} {name}({sig})\n{{")
        if ret:
            body.add("    int moved = 0;")
            for k in range(len(parts)):
                body.add(f"    moved |= {name}_{k}({args});")
            body.add("    return moved;")
        else:
            for k in range(len(parts)):
                body.add(f"    {name}_{k}({args});")
        body.add("}")

    pro = ["    double *restrict S = m->S; const double *restrict P = m->P; double *restrict D = m->D;",
           "    (void)S; (void)P; (void)D;"]

    def guard(pb, line_list):
        if pb.group >= 0:
            return [f"    if (mask & {1 << pb.group}LL) {{"] + ["    " + x for x in line_list] + ["    }"]
        return line_list

    outs = []
    for i, pb in enumerate(pbs):
        if pb.group == -2 or not (pb.outputs or pb.block.kernels.work):
            continue
        outs.append(guard(pb, calls.output(i, "m->X") + calls.resets(i)))
    emit_split("qf_outputs", "qf_model *m, double t, int64_t mask", outs, pro)
    consts_out = [calls.output(i, "m->X") for i, pb in enumerate(pbs) if pb.group == -2 and pb.outputs]
    emit_split("qf_constants", "qf_model *m, double t", consts_out, pro)
    ups = []
    for i, pb in enumerate(pbs):
        ks = pb.block.kernels
        part = []
        if ks.jump is not None:
            part += calls.jump(i)
        if ks.update is not None and (pb.group >= 0 or pb.group == -1):
            part += guard(pb, calls.update(i))
        if part:
            ups.append(calls.gated(i, part))
    emit_split("qf_updates", "qf_model *m, double t, int64_t mask", ups, pro, ret=True)

    # ------------------------------------------------------------------ minor steps: derivatives, zero crossings
    minor = [calls.output(i, "y") for i in plan.minor if pbs[i].outputs]
    ders = [calls.derivative(i) for i in plan.stateful]
    hot = is_hot(plan, minor, ders)
    qual = "QF_HOT" if hot else "static"
    emit_split("qf_minor_outputs", "qf_model *m, double t, const double *y", minor, pro, qual=qual)
    emit_split("qf_state_derivatives", "qf_model *m, double t, const double *y, double *dy", ders, pro, qual=qual)
    body.add(f"{qual} void qf_derivatives(qf_model *m, double t, const double *y, double *dy, int reuse)\n{{")
    body.add("    if (!reuse) qf_minor_outputs(m, t, y);")
    body.add("    qf_state_derivatives(m, t, y, dy);")
    body.add("}")
    zcs, evs, pos = [], [], 0
    for i in plan.zc_blocks:
        zcs.append(calls.zero_crossings(i, pos))
        evs.append(calls.events(i, pos))
        pos += len(pbs[i].block.zero_crossing_directions)
    emit_split("qf_zc_values", "qf_model *m, double t, const double *y, double *z", zcs, pro)
    body.add("static void qf_zero_crossings(qf_model *m, double t, const double *y, double *z)\n{")
    if zcs:
        body.add("    qf_minor_outputs(m, t, y);")
    body.add("    qf_zc_values(m, t, y, z);")
    body.add("}")
    emit_split("qf_events", "qf_model *m, double t, const int *fired, double *y", evs, pro)
    dirs = [d for i in plan.zc_blocks for d in pbs[i].block.zero_crossing_directions]
    body.add(f"static const int QF_DIRS[{max(len(dirs), 1)}] = {{{', '.join(map(str, dirs)) or '0'}}};")

    # ------------------------------------------------------------------ logging and the noise check
    body.add("static void qf_log_row(qf_model *m, double t)\n{")
    body.add(f"    double *row = m->log + m->log_rows * {lay.log_width};")
    body.add("    row[0] = t;")
    col = 1
    for _label, s in plan.log_slots:
        for k in range(lay.s_size[s]):
            body.add(f"    row[{col}] = m->S[{lay.s_off[s] + k}];")
            col += 1
    body.add("    m->log_rows++;")
    body.add("}")
    body.add("static int qf_noise_short(qf_model *m, int64_t mask)\n{")
    body.add("    (void)m; (void)mask;")
    for j, i in enumerate(lay.noise):
        g = pbs[i].group
        test = f"(mask & {1 << g}LL) && " if g >= 0 else ""
        body.add(f"    if ({test}m->noise_pos[{j}] >= m->noise_len[{j}]) {{ m->need = {j}; return 1; }}")
    body.add("    return 0;")
    body.add("}")
    _signal_check(body, plan, lay, by_mask=schedule is not None)
    _run_control(body, plan, lay)

    text = "\n".join([f"/* quadflow compiled plan: {c_comment_text(plan.diagram.name)} ({len(pbs)} blocks, {n} states); "
                      f"generated by runner/compiled/cgen.py, do not edit */",
                      HOT_OPTIMIZE if hot else "", "#include <stdint.h>", "#include <string.h>", tr_prelude(),
                      HOT_DEFINE, MODEL_STRUCT,
                      _kernels_c(tr.order, hot), "\n".join(consts), "\n".join(body.lines),
                      _solver_c(plan, lay, hot), _loops_c(plan, lay)]) + "\n"
    return CPlan(text, lay, states)


def _kernels_c(functions, hot: bool) -> str:
    """The translated kernels' C. In a hot plan they are ``static inline``: GCC then inlines the helpers a kernel
    calls (a quaternion's rotation matrix into the plant's derivatives, say), so the arrays they return stay in
    registers instead of going through memory (stores that the caller's wider loads could not forward from).
    The arithmetic is the same (inlining moves no operation across another: no contraction, no reordering);
    the flagship's compiled flight (diagrams/hybrid_flight.yaml): about 12% less time, 7% fewer instructions."""
    code = "\n".join(f.code for f in functions)
    if not hot:
        return code
    return "\n".join("static inline " + line[len("static "):]
                     if line.startswith(("static void qf_", "static double qf_", "static long qf_", "static int qf_"))
                     else line for line in code.split("\n"))


def is_hot(plan: Plan, minor: list, ders: list) -> bool:
    """Whether the plan's solver stage is inlined with its scratch in local arrays (see HOT_STATES)."""
    return (0 < plan.num_states <= HOT_STATES and not plan.solver.table.adaptive
            and sum(map(len, minor)) < FUNC_LINES and sum(map(len, ders)) < FUNC_LINES)


def signal_ranges(plan: Plan, lay: Layout) -> list[tuple[int, int]]:
    """The (start, end) ranges of S that hold signals (not the blocks' work), adjacent ones merged."""
    ranges: list[list[int]] = []
    for s in (s for pb in plan.blocks for s in pb.outputs):
        a, b = lay.s_off[s], lay.s_off[s] + lay.s_size[s]
        if ranges and ranges[-1][1] == a:
            ranges[-1][1] = b
        elif b > a:
            ranges.append([a, b])
    return [(a, b) for a, b in ranges]


def _signal_check(body: _Writer, plan: Plan, lay: Layout, by_mask: bool = False) -> None:
    """``qf_nonfinite_signal(m)``: the offset in S of the first signal element (in execution order) that is NaN
    or infinite, or -1: the C twin of the interpreted tier's check (runner/interpreted/finite.py) after every major step's
    outputs. The test is exact (the exponent bits all set), so there are no false alarms to clear; one pass
    of integer ORs over the signals (vectorised by the compiler), and a second pass only when one is set.

    ``by_mask`` (the compiled tier's own runs, where nothing but the plan's code writes S during a run): the
    first pass reads only the signals this major step wrote, those of the blocks without a rate group (and
    any an event or a solver stage writes) and those of the rate groups that hit (the step's mask); the first
    check of a run (``m->steps == 0``: the constants, the start) reads them all. The others hold values an
    earlier check found finite, so when the first pass finds one set, the second pass over all signals in
    execution order finds the same first element as a check of them all would."""
    ranges = signal_ranges(plan, lay)
    flat = ", ".join(f"{a}, {b}" for a, b in ranges) or "0, 0"
    body.add(f"static const int64_t QF_SIGNALS[{2 * max(len(ranges), 1)}] = {{{flat}}};")
    if by_mask:
        body.add("static int64_t qf_mask(const qf_model *m, int64_t k);")
    body.add("static int64_t qf_nonfinite_signal(const qf_model *m)\n{")
    body.add("    const double *S = m->S; const uint64_t E = 0x7ff0000000000000ULL; uint64_t bad = 0, u;")
    scan_all = (f"    for (int r = 0; r < {2 * len(ranges)}; r += 2)     /* memcpy: a double's bits, aliasing-safe */\n"
                "        for (int64_t q = QF_SIGNALS[r]; q < QF_SIGNALS[r + 1]; q++) { memcpy(&u, S + q, 8); "
                "bad |= (u & E) + (1ULL << 52); }")
    if by_mask and ranges:
        classes = _written_by_step(plan, lay)
        body.add("    if (m->steps == 0) {")
        body.add("    " + scan_all.replace("\n", "\n    "))
        body.add("    } else {")
        body.add("        int64_t mask = m->at_forced ? qf_mask(m, m->k) : 0; (void)mask;")
        for g, rs in classes:
            ind = "        "
            if g is not None:
                body.add(f"        if (mask & {1 << g}LL) {{")
                ind = "            "
            for a, b in rs:
                body.add(f"{ind}for (int q = {a}; q < {b}; q++) {{ memcpy(&u, S + q, 8); bad |= (u & E) + (1ULL << 52); }}")
            if g is not None:
                body.add("        }")
        body.add("    }")
    else:
        body.add(scan_all)
    body.add("    if (!(bad >> 63)) return -1;")
    body.add(f"    for (int r = 0; r < {2 * len(ranges)}; r += 2)")
    body.add("        for (int64_t q = QF_SIGNALS[r]; q < QF_SIGNALS[r + 1]; q++) { memcpy(&u, S + q, 8); "
             "if ((u & E) == E) return q; }")
    body.add("    return -1;")
    body.add("}")


def _written_by_step(plan: Plan, lay: Layout) -> list:
    """The signals a major step may write, as [(rate group, or None for every step, [(start, end) in S])]: a
    block of a rate group writes its outputs when the group hits; one without (continuous, inherited), one a
    solver stage evaluates and, in a plan whose events evaluate blocks, those blocks, at every step; the
    constants (group -2) only at the start. A range may hold other signals too (it spans a class's signals
    within one run of adjacent signals, never a block's work): reading a signal that no block wrote this step
    again is exact, its value was found finite before."""
    pbs = plan.blocks
    always = {i for i, pb in enumerate(pbs) if pb.group < 0 and pb.group != -2} | set(plan.minor)
    if any(plan.enable_gates.get(i) is not None for i in plan.zc_blocks):
        for i in plan.zc_blocks:
            always |= set(plan.enable_gates.get(i) or ())
    elems: dict = {}
    for i, pb in enumerate(pbs):
        if pb.group == -2 and i not in always:
            continue
        key = None if i in always else pb.group
        for s in pb.outputs:
            elems.setdefault(key, []).append((lay.s_off[s], lay.s_off[s] + lay.s_size[s]))
    runs = signal_ranges(plan, lay)
    out = []
    for key in sorted(elems, key=lambda g: -1 if g is None else g):
        rs = []
        for a, b in runs:
            inside = [(x, y) for x, y in elems[key] if a <= x and y <= b and y > x]
            if inside:
                rs.append((min(x for x, _ in inside), max(y for _, y in inside)))
        if rs:
            out.append((key, rs))
    return out


def _run_control(body: _Writer, plan: Plan, lay: Layout) -> None:
    """``qf_run_control(m, t)``, when the plan has blocks that may end the run (blocks/general/run_control.py):
    after a major step's outputs, every "warn" block whose output is not 0.0 counts the step in S (its first
    time, its count); of the others, the first in execution order whose output is not 0.0 gives 1 + its index
    for "stop" (the loop logs the row, then returns), -(1 + its index) for "fail" (the loop returns before the
    row); 0 when none asks. The C twin of runner/interpreted/engine.py's _run_control."""
    if not lay.control:
        return
    body.add("static int64_t qf_run_control(qf_model *m, double t)\n{")
    body.add("    double *S = m->S; int64_t r = 0; (void)t;")
    for i in lay.control:
        pb = plan.blocks[i]
        at = lay.s_off[pb.outputs[0]]
        action = pb.block.stop_action
        if action == "warn":
            w = lay.warn_off[i]
            body.add(f"    if (S[{at}] != 0.0) {{ if (S[{w + 1}] == 0.0) S[{w}] = t; S[{w + 1}] += 1.0; }}")
        else:
            body.add(f"    if (r == 0 && S[{at}] != 0.0) r = {'' if action == 'stop' else '-'}{i + 1}LL;")
    body.add("    return r;")
    body.add("}")


def tr_prelude() -> str:
    from quadflow.runner.compiled.ctranslate.cvalues import PRELUDE
    return PRELUDE


def flat_size_of(shape) -> int:
    size = 1
    for d in shape:
        size *= d
    return size


class _Calls:
    """The C call of each block's kernels, with its arguments placed in the model's arrays."""

    def __init__(self, plan, states, lay, tr, consts):
        self.plan, self.states, self.lay, self.tr, self.consts = plan, states, lay, tr, consts

    def _const(self, value) -> tuple[str, object]:
        flat = flatten(value)
        if type_of(value) == SCALAR:
            return c_float(flat[0], "constant input"), SCALAR
        name = f"qf_c{len(self.consts)}"
        self.consts.append(f"static const double {name}[{len(flat)}] = "
                           f"{{{', '.join(c_float(v, 'constant input') for v in flat)}}};")
        return name, type_of(value)

    def _inputs(self, i) -> tuple[list, list]:
        pb = self.plan.blocks[i]
        texts, types = [], []
        for entry in pb.block.kernel_inputs():
            if entry[0] == "pack":
                elems = []
                for j in entry[1]:
                    w = pb.inputs[j]
                    if w[0] == "slot":
                        off, size = self.lay.s_off[w[1]], self.lay.s_size[w[1]]
                        e = [f"S[{off + q}]" for q in range(size)]
                        scalar = self.plan.slots[w[1]].shape == ()
                    else:
                        e = [c_float(v, "constant input") for v in flatten(w[1])]
                        scalar = type_of(w[1]) == SCALAR
                    elems += e * (entry[2] or 1) if scalar else e
                texts.append(f"(const double[{len(elems)}]){{{', '.join(elems)}}}")
                types.append(Tup((SCALAR,) * len(elems)))
                continue
            kind, v = entry
            w = pb.inputs[v] if kind == "port" else ("const", v)
            if w[0] == "slot":
                off, size = self.lay.s_off[w[1]], self.lay.s_size[w[1]]
                if self.plan.slots[w[1]].shape == ():
                    texts.append(f"S[{off}]")
                    types.append(SCALAR)
                else:
                    texts.append(f"(S + {off})")
                    types.append(Tup((SCALAR,) * size))
            else:
                t, ty = self._const(w[1])
                texts.append(t)
                types.append(ty)
        return texts, types

    def call(self, i, role, xptr="m->X", extra=None) -> tuple[str, object, object]:
        """(C call text without the out argument, the kernel's CFunction, its return type)."""
        pb = self.plan.blocks[i]
        f = getattr(pb.block.kernels, role)
        specials, nin = signature(f)
        st = self.states[i]
        ins, in_types = self._inputs(i)
        if nin == 0:            # a kernel that reads none of the block's inputs
            ins, in_types = [], []
        elif nin != len(ins):
            raise TypeError(f"block {pb.name}: its {role} kernel takes {nin} inputs, the block gives {len(ins)}")
        args, types = [], []
        for s in specials:
            if s == "P":
                args.append(f"(P + {self.lay.p_off[i][0]})")
                types.append(self.lay.p_known.get(i) or type_of(st.P, f"block {pb.name}: P"))
            elif s == "t":
                args.append("t")
                types.append(SCALAR)
            elif s == "x":
                args.append(f"({xptr} + {pb.state_offset})")
                types.append(Tup((SCALAR,) * pb.block.num_states))
            elif s == "d":
                args.append(f"(D + {self.lay.d_off[i][0]})")
                types.append(type_of(st.d, f"block {pb.name}: d"))
            elif s == "w":
                args.append(f"(S + {self.lay.w_off[i]})")
                types.append(Tup((SCALAR,) * pb.block.kernels.work))
            elif s == "noise":
                j = self.lay.noise.index(i)
                width = st.noise.width
                args.append(f"(m->noise[{j}] + m->noise_pos[{j}] * {width})")
                types.append(Tup((SCALAR,) * width))
            elif s == "index":
                args.append(str(extra))
                types.append(INT)
            elif s == "major":          # a major step reads the model's state, a stage or an event its own
                args.append("1.0" if xptr == "m->X" else "0.0")
                types.append(SCALAR)
        cf = self.tr.function(f, tuple(types) + tuple(in_types))
        return f"{cf.c_name}({', '.join(args + ins)}", cf, cf.ret_type

    def _check(self, i, role, ret, want: int):
        if flat_size(ret) != want:
            pb = self.plan.blocks[i]
            raise TypeError(f"block {pb.name}: its {role} kernel returns {flat_size(ret)} values, "
                            f"{want} expected")

    def resets(self, i, at_event: int | None = None) -> list[str]:
        """For an enable gate whose subsystem resets its states: the lines that reset them at the major step the
        gate rises (the gate's d[0] is the previous step's value, the rest the initial states). ``at_event``
        (the gate's fired index): at its event instead, where the gate's new mode rises (as pycalls.Calls.resets
        with ``rising``), on the stage state y, and d[0] set so that the next major step does not reset again."""
        if i not in dict(self.plan.enable_resets):
            return []
        xs, ds = reset_layout(self.plan, i, self.states)
        goff = self.lay.d_off[i][0]
        if at_event is None:
            test, x = f"S[{self.lay.s_off[self.plan.blocks[i].outputs[0]]}] > 0.0", "m->X"
        else:
            test, x = f"fired[{at_event}] && y[{self.plan.blocks[i].state_offset}] > 0.5", "y"
        lines = [f"    if ({test} && D[{goff}] <= 0.0) {{"]
        for _j, off, n, at in xs:
            lines += [f"        {x}[{off + k}] = D[{goff + at + k}];" for k in range(n)]
        for j, n, at in ds:
            lines.append(f"        memcpy(D + {self.lay.d_off[j][0]}, D + {goff + at}, {n} * sizeof(double));")
        return lines + ([] if at_event is None else [f"        D[{goff}] = 1.0;"]) + ["    }"]

    def enabled(self, i) -> str | None:
        """The C test that block i's enable gates all read above 0 (None: not in an enabled subsystem)."""
        gates = self.plan.enabled_by.get(i)
        return " && ".join(f"S[{self.lay.s_off[g]}] > 0.0" for g in gates) if gates else None

    def gated(self, i, lines: list[str], otherwise: list[str] | None = None) -> list[str]:
        cond = self.enabled(i)
        if cond is None or not lines:
            return lines
        out = [f"    if ({cond}) {{"] + ["    " + x for x in lines] + ["    }"]
        if otherwise:
            out += ["    else {"] + ["    " + x for x in otherwise] + ["    }"]
        return out

    def output(self, i, xptr) -> list[str]:
        return self.gated(i, self._output(i, xptr))

    def _output(self, i, xptr) -> list[str]:
        pb = self.plan.blocks[i]
        text, cf, ret = self.call(i, "output", xptr)
        first = self.lay.s_off[pb.outputs[0]] if pb.outputs else self.lay.w_off[i]
        total = sum(self.lay.s_size[s] for s in pb.outputs) + pb.block.kernels.work
        self._check(i, "output", ret, total)
        if ret == SCALAR:
            return [f"    S[{first}] = {text});"]
        reads_own = any(w[0] == "slot" and w[1] in pb.outputs for w in pb.inputs)
        if reads_own:          # the block reads its own output: through a temporary (no aliasing)
            return [f"    {{ double tmp[{total}]; {text}, tmp); memcpy(S + {first}, tmp, sizeof tmp); }}"]
        return [f"    {text}, S + {first});"]

    def derivative(self, i) -> list[str]:
        pb = self.plan.blocks[i]
        text, cf, ret = self.call(i, "derivative", "y")
        self._check(i, "derivative", ret, pb.block.num_states)
        frozen = [f"    dy[{pb.state_offset + k}] = 0.0;" for k in range(pb.block.num_states)]
        if ret == SCALAR:
            return self.gated(i, [f"    dy[{pb.state_offset}] = {text});"], frozen)
        return self.gated(i, [f"    {text}, dy + {pb.state_offset});"], frozen)

    def update(self, i) -> list[str]:
        off, size = self.lay.d_off[i]
        text, cf, ret = self.call(i, "update", "m->X")
        self._check(i, "update", ret, size)
        lines = [f"    {{ double tmp[{size}]; {text}, tmp); memcpy(D + {off}, tmp, sizeof tmp); }}"]
        if self.states[i].noise is not None:
            lines.append(f"    m->noise_pos[{self.lay.noise.index(i)}]++;")
        return lines

    def jump(self, i) -> list[str]:
        pb = self.plan.blocks[i]
        nx, o = pb.block.num_states, pb.state_offset
        text, cf, ret = self.call(i, "jump", "m->X")
        self._check(i, "jump", ret, nx)
        return [f"    {{ double tmp[{nx}]; {text}, tmp);",
                f"      if (memcmp(tmp, m->X + {o}, sizeof tmp) != 0) {{",
                f"        for (int q = 0; q < {nx}; q++) if (tmp[q] != m->X[{o} + q]) moved = 1;",
                f"        memcpy(m->X + {o}, tmp, sizeof tmp); }} }}"]

    def zero_crossings(self, i, pos) -> list[str]:
        pb = self.plan.blocks[i]
        text, cf, ret = self.call(i, "zero_crossings", "y")
        nzb = len(pb.block.zero_crossing_directions)
        self._check(i, "zero_crossings", ret, nzb)
        if ret == SCALAR:
            return [f"    z[{pos}] = {text});"]
        return [f"    {text}, z + {pos});"]

    def events(self, i, pos) -> list[str]:
        pb = self.plan.blocks[i]
        lines = []
        gate = self.plan.enable_gates.get(i)
        if gate is not None:            # the subsystem's outputs at the crossing, before it switches
            minor = set(self.plan.minor)
            first = [x for j in self.plan.minor if self.plan.blocks[j].outputs for x in self.output(j, "y")]
            first += [x for j in gate if j not in minor for x in self.output(j, "y")]
            for j in self.plan.trigger_updates.get(i, ()):     # a triggered subsystem's updates at its edge
                first += self.gated(j, self.update(j))
            lines.append(f"    if (fired[{pos}]) {{")
            lines += ["    " + x for x in first]
            lines.append("    }")
        for q in range(len(pb.block.zero_crossing_directions)):
            text, cf, ret = self.call(i, "on_zero_crossing", "y", extra=q)
            self._check(i, "on_zero_crossing", ret, pb.block.num_states)
            lines.append(f"    if (fired[{pos + q}]) {{ double tmp[{pb.block.num_states}]; {text}, tmp); "
                         f"memcpy(y + {pb.state_offset}, tmp, sizeof tmp); }}")
            lines += self.resets(i, at_event=pos + q)
        return lines


def _combo(weights, k: str) -> str:
    return " + ".join(f"{_fmt(w)} * K[{j} * NX + {k}]" for j, w in enumerate(weights) if w != 0)


def _solver_c(plan: Plan, lay: Layout, hot: bool) -> str:
    """One Runge-Kutta step X -> out from the Butcher table, in pygen.py's arithmetic (and the error norm)."""
    table = plan.solver.table
    n = plan.num_states
    qual = "QF_HOT" if hot else "static"
    out = [f"#define NX {max(n, 1)}", f"#define NSTAGES {table.stages}", f"#define NZ {max(lay.nz, 1)}",
           f"{qual} void qf_stage_sum(const double *x, double h, const double *K, int st, double *y)\n{{"]
    out.append("    switch (st) {")
    for st in range(table.stages):
        combo = _combo(table.a[st], "q")
        out.append(f"    case {st}: for (int q = 0; q < {n}; q++) y[q] = "
                   + (f"x[q] + h * ({combo});" if combo else "x[q];") + " break;")
    out.append("    }")
    out.append("}")
    out.append("/* one step of size h from (t, x) into xn (which may be x itself); reuse: stage 0's minor signals "
               "are those of (t, x) */")
    out.append(f"{qual} void qf_step(qf_model *m, double t, double h, const double *x, double *xn, int reuse)\n{{")
    out.append("    double K[NSTAGES * NX], y[NX];" if hot else "    double *K = m->K, *y = m->Y;")
    for st in range(table.stages):
        tt = f"t + {_fmt(table.c[st])} * h" if table.c[st] != 0 else "t"
        out.append(f"    qf_stage_sum(x, h, K, {st}, y);")
        out.append(f"    qf_derivatives(m, {tt}, y, K + {st} * NX, {'reuse' if st == 0 else '0'});")
    combo = _combo(table.b, "q")
    out.append(f"    for (int q = 0; q < {n}; q++) xn[q] = x[q] + h * ({combo or '0.0'});")
    out.append("}")
    if table.adaptive:
        ec = _combo(table.b_err, "q") or "0.0"
        out.append("static double qf_step_err(qf_model *m, double t, double h, const double *x, double *xn)\n{")
        out.append("    qf_step(m, t, h, x, xn, 0);")
        out.append("    double *K = m->K; double e = 0.0; double atol = m->solv[1], rtol = m->solv[0];")
        counted = plan.error_states
        out.append(f"    for (int q = 0; q < {n}; q++) {{")
        if len(counted) < n:          # zero-crossing modes left out of the norm
            counted_set = set(counted)
            mask = ", ".join("1" if q in counted_set else "0" for q in range(n))
            out.append(f"        static const unsigned char counted[{n}] = {{{mask}}};")
            out.append("        if (!counted[q]) continue;")
        out.append(f"        double qq = h * ({ec}) / (atol + rtol * qf_max2(fabs(x[q]), fabs(xn[q])));")
        out.append("        e += qq * qq;")
        out.append("    }")
        out.append(f"    return pow(e / {max(len(counted), 1)}, 0.5);")
        out.append("}")
    return "\n".join(out)


def _loops_c(plan: Plan, lay: Layout) -> str:
    from .cloops import loops_c
    return loops_c(plan, lay, RC, MAX_EVENTS_PER_STEP, lay.sched_known or None)
