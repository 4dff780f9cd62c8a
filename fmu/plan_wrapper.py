"""The C of an exported plan: the compiled engine's plan (runner/compiled/cgen.py, unchanged: ``qf_plan.h``) and, around
it, the tables the FMU backend reads (``qf_tables.h``: sizes, start values, the schedule's rate groups in ticks,
the variable table), the parameters' effects (``qf_params.h``) and the one translation unit that includes them
with the backend (templates/qf_plan_model.h) and the FMI glue (templates/qf_fmi2_glue.h or qf_fmi3_glue.h).

The entry points of the plan that the backend uses are the compiled tier's own (``qf_init``, ``qf_run`` one
major step at a time, ``qf_outputs``, ``qf_updates``, ``qf_derivatives``, ``qf_zero_crossings``, ``qf_events``
and the schedule helpers ``qf_next_tick``, ``qf_mask``, ``qf_after``, ``qf_time``, ``qf_crossed``); nothing here
changes the plan's C, so the FMU computes what the compiled engine computes.

User text (the description, variable and parameter names, the bounds' block names) reaches this C only
through runner/compiled/ctext.py: comments and string literals of a fixed alphabet, never a printf format; the model
identifier is a checked C identifier.
"""
from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

from quadflow.runner.compiled.ctranslate.cvalues import c_float
from quadflow.runner.compiled import cgen
from quadflow.runner.compiled.ctext import c_comment_text, c_string_literal, is_c_identifier

from .model_description import Variable
from .plan_source import ExportPlan
from .tunable import Offer

KIND_CODES = {"time": "QF_K_TIME", "input": "QF_K_INPUT", "output": "QF_K_OUTPUT", "param": "QF_K_PARAM",
              "state": "QF_K_STATE", "der": "QF_K_DER", "zc": "QF_K_ZC"}


def _caus_code(v: Variable) -> str:
    if v.causality == "parameter":
        return "QF_C_TUNABLE" if v.variability == "tunable" else "QF_C_FIXED"
    return {"independent": "QF_C_INDEPENDENT", "input": "QF_C_INPUT", "output": "QF_C_OUTPUT"}.get(
        v.causality, "QF_C_LOCAL")


def variables(ep: ExportPlan, offer: Offer, me: bool) -> list[Variable]:
    """The FMU's variables (arrays whole; model_description.scalarize splits them for FMI 2)."""
    from .structure import dependencies
    out_deps, der_deps = dependencies(ep)
    state_names = {}
    for i in ep.plan.stateful:
        pb = ep.plan.blocks[i]
        n = pb.block.num_states
        for k in range(n):
            state_names[pb.state_offset + k] = f"{pb.name}.x" if n == 1 else f"{pb.name}.x[{k}]"

    def named(deps):
        return tuple(sorted((state_names[d] for d in deps if isinstance(d, int) and me),)) + \
            tuple(sorted(d for d in deps if isinstance(d, str)))
    V = [Variable("time", "time", 0, (), "independent", "continuous", description="simulation time, s")]
    names = {"time"}

    def add(v: Variable):
        if v.name in names:
            raise_conflict(ep, v.name)
        names.add(v.name)
        V.append(v)
    for p in ep.inputs:
        add(Variable(p.name, "input", p.offset, p.shape, "input", "continuous", start=p.start,
                     description=f"inport {p.name}", unit=_input_unit(ep, p.name)))
    plan = ep.plan
    group_of_slot = {s: pb.group for pb in plan.blocks for s in pb.outputs}
    by_label = {(s.block, s.port): s.index for s in plan.slots}
    for p, (_name, ((src, port), _w)) in zip(ep.outputs, ep.diagram.outports.items()):
        discrete = group_of_slot[by_label[(src, port)]] >= 0
        add(Variable(p.name, "output", p.offset, p.shape, "output", "discrete" if discrete else "continuous",
                     initial="calculated", description=f"outport {p.name} (from {src}.{port})",
                     depends=named(out_deps[p.name]), unit=_port_unit(ep, src, port, "outputs")))
    for p in offer.parameters:
        add(Variable(p.name, "param", p.first, p.shape, "parameter", p.variability, initial="exact",
                     start=p.start, description=f"workspace parameter {p.name} ({p.variability})", unit=p.unit))
    if me:
        for i in plan.stateful:
            pb = plan.blocks[i]
            n = pb.block.num_states
            for k in range(n):
                add(Variable(state_names[pb.state_offset + k], "state", pb.state_offset + k, (), "local",
                             "continuous", initial="calculated", description=f"continuous state {k} of block {pb.name}"))
        for v in [v for v in V if v.kind == "state"]:
            add(Variable(f"der({v.name})", "der", v.offset, (), "local", "continuous", initial="calculated",
                         derivative=v.name, description=f"time derivative of {v.name}",
                         depends=named(der_deps[v.offset])))
        pos = 0
        for i in plan.zc_blocks:
            pb = plan.blocks[i]
            for q in range(len(pb.block.zero_crossing_directions)):
                add(Variable(f"{pb.name}.zc[{q}]", "zc", pos, (), "local", "continuous",
                             description=f"event indicator {q} of block {pb.name} (a zero-crossing function)"))
                pos += 1
    return V


def _port_unit(ep: ExportPlan, block: str, port: str, side: str) -> str | None:
    ports = getattr(ep.diagram.blocks[block].block, side)
    return next((p.unit for p in ports if p.name == port and p.unit), None)


def _input_unit(ep: ExportPlan, name: str) -> str | None:
    """An inport's unit: that of the (first) block input it drives that declares one."""
    for (dst, port), ((src, _sport), _w) in ep.diagram.drivers.items():
        if src == f"in.{name}":
            unit = _port_unit(ep, dst, port, "inputs")
            if unit:
                return unit
    return None


def raise_conflict(ep: ExportPlan, name: str):
    from quadflow.blocks.core.errors import FMUError
    raise FMUError(f"cannot export {ep.diagram.name}: '{name}' would name two FMU variables (an inport, outport "
                   f"or parameter of the same name); rename one, or leave the parameter out with an "
                   f"'fmu: {{parameters: [...]}}' section", file=ep.diagram.file)


def _array(ctype: str, name: str, values: list, fmt=str) -> str:
    vals = [fmt(v) for v in values] or ["0"]
    lines = [", ".join(vals[k:k + 8]) for k in range(0, len(vals), 8)]
    return f"static const {ctype} {name}[{len(vals)}] = {{\n    " + ",\n    ".join(lines) + "\n};"


def _cf(v: float) -> str:
    return c_float(float(v), "an FMU start value")


@dataclass
class Sources:
    plan_h: str
    tables_h: str
    params_h: str


def generate(ep: ExportPlan, offer: Offer, V: list[Variable], cs: bool, me: bool) -> Sources:
    """The generated headers of the FMU (fmi-version independent but for V's value references)."""
    cp = ep.generate()
    lay = cp.layout
    plan = ep.plan
    sv = plan.solver
    n = plan.num_states
    base = Fraction(1, ep.base.denominator)            # the tick is 1/D (it divides the diagram's base)
    p_start = [v for st in ep.states for v in (cgen.flatten(st.P) if st.P != () else [])]
    d_start = [v for st in ep.states for v in (cgen.flatten(st.d) if st.d != () else [])]
    span = float(sv.stop - sv.start)
    initial_h = min(sv.max_step, float(plan.diagram.solver.get("initial_step", span * 1e-4)))
    groups = []
    for g in plan.groups:
        groups += [int(g.offset / base), int(g.period / base)]
    has_jumps = any(pb.block.kernels.jump is not None for pb in plan.blocks)
    ev_cap = cgen.MAX_EVENTS_PER_STEP + 256 if plan.zc_blocks else 1
    h = ["/* The tables of the exported plan (fmu/plan_wrapper.py); generated, do not edit */",
         "#ifndef QF_TABLES_H", "#define QF_TABLES_H", "",
         "/* where a variable lives, and its causality (and variability) */",
         "enum { QF_K_TIME, QF_K_INPUT, QF_K_OUTPUT, QF_K_PARAM, QF_K_STATE, QF_K_DER, QF_K_ZC };",
         "enum { QF_C_INDEPENDENT, QF_C_INPUT, QF_C_OUTPUT, QF_C_TUNABLE, QF_C_FIXED, QF_C_LOCAL };", ""]
    defs = {"QF_NS": max(lay.n_s, 1), "QF_NXA": max(n, 1), "QF_ND": max(lay.n_d, 1), "QF_NP": max(lay.n_p, 1),
            "QF_NK": max(sv.table.stages * n, 1), "QF_NZA": max(lay.nz, 1), "QF_NZ": lay.nz,
            "QF_LOGW": lay.log_width, "QF_EVCAP": ev_cap, "QF_NG": len(plan.groups),
            "QF_NPV": len(offer.starts), "QF_NPVA": max(len(offer.starts), 1), "QF_NSTATES": n,
            "QF_NZ_FMU": lay.nz if me else 0, "QF_NV": len(V), "QF_HAS_CS": int(cs), "QF_HAS_ME": int(me),
            "QF_HAS_JUMPS": int(has_jumps),
            "QF_HAS_MAJOR_UPDATES": int(any(pb.group == -1 and pb.block.kernels.update is not None
                                            for pb in plan.blocks)), "QF_ADAPTIVE": int(sv.table.adaptive),
            "QF_STEP_TICKS": 0 if sv.table.adaptive else int(sv.step / base),
            "QF_BASE_DEN": f"((int64_t){base.denominator})"}
    h += [f"#define {k} {v}" for k, v in defs.items()]
    h += ["", _array("double", "QF_P_START", p_start, _cf), _array("double", "QF_D_START", d_start, _cf),
          _array("double", "QF_X_START", ep.x0, _cf), _array("double", "QF_PV_START", offer.starts, _cf),
          _array("int64_t", "QF_GROUPS", groups),
          _array("double", "QF_SOLV", [sv.rtol, sv.atol, sv.max_step, initial_h, -1.0 / (sv.table.order + 1),
                                          sv.zero_crossing_tol], _cf),
          "/* the variables by value reference: where each lives, how many values, causality, name */",
          _array("int", "QF_VKIND", [KIND_CODES[v.kind] for v in V]),
          _array("int", "QF_VOFF", [v.offset for v in V]),
          _array("int", "QF_VLEN", [v.size for v in V]),
          _array("int", "QF_VCAUS", [_caus_code(v) for v in V]),
          _array("char *const", "QF_VNAME", [v.name for v in V], c_string_literal),
          "", "#endif", ""]
    prm = ["/* The parameters' effects on the plan's values (fmu/tunable.py): P, and at initialization the initial",
           "   discrete and continuous states; a value keeps its start (bit for bit) while its parameters do */",
           "static void qf_apply_params(Model *M, int init) {",
           "    const double *pv = M->pv;", "    (void)pv; (void)init;"]
    for eff in offer.effects:
        cond = " || ".join(f"pv[{i}] != QF_PV_START[{i}]" for i, _a in eff.terms)
        expr = " + ".join([_cf(eff.b)] + [f"{_cf(a)} * pv[{i}]" for i, a in eff.terms])
        target = {"P": "M->P", "D": "M->D", "X": "M->X"}[eff.array]
        start = {"P": "QF_P_START", "D": "QF_D_START", "X": "QF_X_START"}[eff.array]
        line = f"{target}[{eff.index}] = ({cond}) ? {expr} : {start}[{eff.index}];"
        prm.append(f"    {line}" if eff.array == "P" else f"    if (init) {line}")
    prm += ["}", "",
            "/* the block parameters' declared bounds, on the values the parameters give them */",
            "static int qf_check_bounds(Model *M) {", "    const double *pv = M->pv;", "    (void)pv;"]
    names = {i: (p.name, p.shape) for p in offer.parameters for i in range(p.first, p.first + len(p.start))}
    for bd in offer.bounds:
        pname, shape = names[bd.element]
        first = next(p.first for p in offer.parameters if p.name == pname)
        label = pname if not shape else f"{pname}[{bd.element - first}]"
        value = f"{_cf(bd.b)} + {_cf(bd.a)} * pv[{bd.element}]" if (bd.a, bd.b) != (1.0, 0.0) else f"pv[{bd.element}]"
        same = (bd.a, bd.b) == (1.0, 0.0)
        if bd.op not in (">", ">=", "<", "<="):
            raise ValueError(f"bound operator {bd.op!r}")
        msg = ("parameter '%s' = %g: must be %s %g (%s)" if same else
               "parameter '%s' = %g gives %s = %g, which must be %s %g")
        lit, op, what = c_string_literal(label), c_string_literal(bd.op), c_string_literal(bd.what)
        args = (f"{lit}, pv[{bd.element}], {op}, {_cf(bd.limit)}, {what}" if same else
                f"{lit}, pv[{bd.element}], {what}, v, {op}, {_cf(bd.limit)}")
        prm += ["    {", f"        double v = {value};",
                f"        if (!(v {bd.op} {_cf(bd.limit)})) {{",
                f'            qf_log(M, QF_ERROR, "{msg}", {args});', "            return 0;", "        }",
                "        (void)v;", "    }"]
    prm += ["    return 1;", "}", ""]
    return Sources(cp.source, "\n".join(h), "\n".join(prm))


def main_c(identifier: str, fmi_version: str, guid: str, title: str) -> str:
    """The FMU's one translation unit; ``title`` (user text) only as comment text of the fixed alphabet."""
    if not is_c_identifier(identifier):
        raise ValueError(f"model identifier {identifier!r} is not a C identifier")
    v = fmi_version[0]
    return "\n".join([
        f"/* {c_comment_text(title, 400)}: an FMI {fmi_version} FMU written by `quadflow fmu export`. Build: compile this file alone as a",
        f" * shared library against the FMI {fmi_version} headers, e.g.",
        f" *   cc -shared -fPIC -O2 -std=c99 -ffp-contract=off -I<fmi headers> -I. {identifier}.c -o {identifier}.so -lm",
        " * (-ffp-contract=off keeps the arithmetic equal to quadflow's: no fused multiply-add). */",
        f"#if defined(FMI_VERSION) && FMI_VERSION != {v}",
        f"#error this is an FMI {fmi_version} FMU: build it with FMI_VERSION {v} (or leave FMI_VERSION undefined)",
        "#endif",
        f'#define QF_GUID {c_string_literal(guid)}',
        f'#define QF_MODEL_NAME "{identifier}"',
        '#include "qf_plan.h"', '#include "qf_tables.h"', '#include "qf_plan_model.h"', '#include "qf_params.h"',
        f'#include "qf_fmi{v}_glue.h"', ""])
