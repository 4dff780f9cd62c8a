"""The diagram on the page: every level of the hierarchy laid out by runner/drawing (the layout ``quadflow draw``
uses, one level at a time with its subsystems closed) and written as SVG that the page's script makes
navigable: a subsystem opens its own level, a block tells its type, parameters and YAML line, a wire names the
signal it carries and, when that signal is logged, plots it."""
from __future__ import annotations

from dataclasses import dataclass, field
from html import escape

from ..drawing.draw import level_graph
from ..drawing.layout import layout
from ..drawing.render import EDGE, MARGIN, measure
from ..plan.compiler import Plan

FONT = "DejaVu Sans, Verdana, Arial, sans-serif"


@dataclass
class Level:
    """One level: its path (``""`` the top, ``ctrl.position`` a subsystem), its title, its SVG."""

    path: str
    title: str
    svg: str
    subsystems: list[str] = field(default_factory=list)


def levels(plan: Plan) -> tuple[list[Level], dict[str, dict]]:
    """Every level of ``plan``'s hierarchy (the top first, then depth first) and the blocks' details by
    hierarchical name (type, parameters, file and line; a subsystem's title)."""
    d = plan.diagram
    logged: dict[tuple[str, str], list[str]] = {}
    for label, src, _where in d.logs:
        logged.setdefault(tuple(src), []).append(label)
    info: dict[str, dict] = {}
    for name, lb in d.blocks.items():
        info[name] = {"kind": "block", "type": lb.block.type_name,
                      "params": {k: _short(v) for k, v in lb.params.items()},
                      "where": f"{lb.where.file}:{lb.where.line}" if lb.where.line else lb.where.file}
    out: list[Level] = []

    def walk(level, prefix: str, title: str):
        out.append(_level(plan, level, prefix, title, logged, info))
        for local, sub in level.subs.items():
            walk(sub, prefix + local + ".", sub.title)

    walk(d.tree, "", d.name)
    return out, info


def _short(v) -> str:
    text = repr(v) if not isinstance(v, str) else v
    return text if len(text) <= 120 else text[:117] + "..."


def _source_of(plan: Plan, level, prefix: str, node: str, port: str, kind: str):
    """The leaf output (block, port) that drives the input ``port`` of ``node`` in this level (kind: the
    node's kind), or None."""
    drivers = plan.diagram.drivers
    if kind == "block":
        found = drivers.get((level.leaves[node], port))
        return tuple(found[0]) if found else None
    if kind == "subsystem":
        sub = level.subs[node]
        for (leaf, lport), (ep, _w) in sub.drivers.items():
            if ep.kind == "inport" and ep.name == port:
                found = drivers.get((leaf, lport))
                if found:
                    return tuple(found[0])
                if leaf in plan.diagram.blocks:
                    return None
        return None
    if kind == "outport":
        ep = level.out_src.get(port)
        if ep is not None and ep.kind == "leaf":
            return ep.name, ep.port
    return None


def _level(plan: Plan, level, prefix: str, title: str, logged: dict, info: dict) -> Level:
    graph = level_graph(level, prefix, 1, plan)
    pic = layout(graph, measure)
    byid = {n.id: n for n in graph.nodes}
    ends: dict[tuple, dict] = {}
    for e in graph.edges:
        s, t = byid[e.src], byid[e.dst]
        start = (round(s.x + s.w, 2), round(s.y + s.out_off[e.sport], 2))
        end = (round(t.x, 2), round(t.y + t.in_off[e.dport], 2))
        src = _source_of(plan, level, prefix, t.id, t.inputs[e.dport], t.kind)
        name = f"{prefix}{s.id}.{s.outputs[e.sport]}" if s.kind != "inport" else f"{prefix}in.{s.outputs[e.sport]}"
        labels = logged.get(src, []) if src else []
        if s.kind == "subsystem":                   # a subsystem's outport logged under its own name
            labels = labels or [lab for lab in logged.get((f"{prefix}{s.id}", s.outputs[e.sport]), [])]
        ends[(start, end)] = {"name": name, "source": ".".join(src) if src else "", "signal": labels[0] if
                              labels else ""}
    dx = dy = MARGIN
    w, h = pic.w + 2 * MARGIN, pic.h + 2 * MARGIN
    parts = [f'<svg xmlns="http://www.w3.org/2000/svg" class="qf-svg" viewBox="0 0 {w:.1f} {h:.1f}" '
             f'width="{w * 1.5:.0f}" height="{h * 1.5:.0f}" font-family="{FONT}">']
    for b in sorted(pic.boxes, key=lambda b: b.kind != "frame"):
        x, y = b.x + dx, b.y + dy
        if b.kind in ("port_in", "port_out"):
            parts.append(f'<polygon points="{x:.1f},{y:.1f} {x + b.w:.1f},{y + b.h / 2:.1f} {x:.1f},{y + b.h:.1f}" '
                         f'fill="{b.fill}"/>')
        elif b.kind != "frame":
            lw = 1.4 if b.kind == "subsystem" else 0.8
            parts.append(f'<rect x="{x:.1f}" y="{y:.1f}" width="{b.w:.1f}" height="{b.h:.1f}" rx="2.5" '
                         f'fill="{b.fill}" stroke="{EDGE.get(b.kind, "#333333")}" stroke-width="{lw}"/>')
    for lb in pic.labels:
        anchor = {"left": "start", "right": "end"}.get(lb.ha, "middle")
        weight = ' font-weight="bold"' if lb.bold else ""
        parts.append(f'<text x="{lb.x + dx:.1f}" y="{lb.y + dy:.1f}" font-size="{lb.size}" text-anchor="{anchor}" '
                     f'dominant-baseline="central" fill="{lb.color}"{weight}>{escape(lb.text)}</text>')
    for x, y in pic.dots:
        parts.append(f'<circle cx="{x + dx:.1f}" cy="{y + dy:.1f}" r="1.4" fill="#4a4a4a"/>')
    for wire in pic.wires:
        key = ((round(wire[0][0], 2), round(wire[0][1], 2)), (round(wire[-1][0], 2), round(wire[-1][1], 2)))
        meta = ends.get(key, {"name": "", "source": "", "signal": ""})
        pts = " ".join(f"{x + dx:.1f},{y + dy:.1f}" for x, y in wire)
        (x0, y0), (x1, y1) = wire[-2], wire[-1]
        arrow = ""
        if x1 > x0 and abs(y1 - y0) < 1e-6:
            X, Y = x1 + dx, y1 + dy
            arrow = f'<polygon points="{X:.1f},{Y:.1f} {X - 4:.1f},{Y - 2:.1f} {X - 4:.1f},{Y + 2:.1f}" fill="#4a4a4a"/>'
        cls = "qf-wire logged" if meta["signal"] else "qf-wire"
        parts.append(f'<g class="{cls}" data-wire="{escape(meta["name"])}" data-source="{escape(meta["source"])}" '
                     f'data-signal="{escape(meta["signal"])}"><polyline points="{pts}" fill="none" '
                     f'stroke="#4a4a4a" stroke-width="0.7"/><polyline class="qf-hit" points="{pts}" fill="none" '
                     f'stroke="transparent" stroke-width="6"/>{arrow}</g>')
    subs = []
    for n in graph.nodes:
        if n.kind not in ("block", "subsystem"):
            continue
        full = prefix + n.id
        x, y = n.x + dx, n.y + dy
        if n.kind == "subsystem":
            subs.append(full)
            info[full] = {"kind": "subsystem", "type": "subsystem", "title": level.subs[n.id].title,
                          "inputs": list(n.inputs), "outputs": list(n.outputs)}
        parts.append(f'<rect class="qf-block" data-block="{escape(full)}" data-kind="{n.kind}"'
                     + (f' data-open="{escape(full)}"' if n.kind == "subsystem" else "")
                     + f' x="{x:.1f}" y="{y:.1f}" width="{n.w:.1f}" height="{n.h:.1f}" fill="transparent"/>')
    parts.append("</svg>")
    return Level(prefix[:-1], title, "".join(parts), subs)
