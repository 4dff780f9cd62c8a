"""``quadflow draw``: a picture of a diagram people can read.

The diagram's hierarchy is drawn to a chosen depth: at depth 1 the top level, each subsystem one box with its
inports and outports; at depth 2 the top level's subsystems are opened (a frame holding their blocks, their
own subsystems closed), and so on. Blocks show their name, type and rate (colour: continuous blue, discrete
orange, constant grey; subsystems violet) and the names of their ports inside the box. Layout and routing:
runner/drawing/layout.py; drawing: runner/drawing/render.py (PNG, SVG or PDF by the file's extension)."""
from __future__ import annotations

import re
from pathlib import Path

from quadflow.blocks.core.errors import QuadflowError

from ..plan.compiler import Plan
from .layout import Edge, Graph, Node, Picture, layout
from .render import FORMATS, Drawn, measure, render

FILL = {"continuous": "#dbe9f6", "discrete": "#fde7c8", "constant": "#e8e8e8", "subsystem": "#e6e0f5"}
#: landscape pages less a 1 cm margin on each side, in points
PAGES = {"A4": (842.0 - 57.0, 595.0 - 57.0), "A3": (1191.0 - 57.0, 842.0 - 57.0),
         "letter": (792.0 - 57.0, 612.0 - 57.0)}


def _rate(pb) -> str:
    r = pb.rate
    if r.kind != "discrete":
        return ""
    hz = 1 / r.period
    return f"{float(hz):g} Hz" if hz.denominator == 1 else f"every {float(r.period):.3g} s"


def _leaf(local: str, pb) -> Node:
    blk = pb.block
    shown = [p.name for p, w in zip(blk.inputs, pb.inputs) if w[0] == "slot" or not p.optional]
    rate = _rate(pb)
    return Node(id=local, title=local, subtitle=blk.type_name + (f"\n{rate}" if rate else ""), inputs=shown,
                outputs=[p.name for p in blk.outputs], fill=FILL.get(pb.rate.kind, "#ffffff"))


def level_graph(level, prefix: str, depth: int, plan: Plan) -> Graph:
    """The nodes and wires of one level of the hierarchy (``level``: runner.model.diagram's _Level), with its
    subsystems opened while ``depth`` > 1."""
    pbs = {pb.name: pb for pb in plan.blocks}
    first = {}
    for k, name in enumerate(plan.diagram.blocks):         # YAML order of the level's children
        if name.startswith(prefix):
            first.setdefault(name[len(prefix):].split(".")[0], k)
    nodes: dict[str, Node] = {}
    if level.inports:
        nodes["in"] = Node(id="in", kind="inport", outputs=list(level.inports))
    for local in sorted(set(level.leaves) | set(level.subs), key=lambda n: first.get(n, len(first))):
        if local in level.leaves:
            nodes[local] = _leaf(local, pbs[level.leaves[local]])
            continue
        sub = level.subs[local]
        if depth > 1:
            nodes[local] = Node(id=local, kind="frame", title=f"{local}: {sub.title}", inputs=list(sub.inports),
                                outputs=list(sub.outports), fill=FILL["subsystem"],
                                child=level_graph(sub, prefix + local + ".", depth - 1, plan))
        else:
            nodes[local] = Node(id=local, kind="subsystem", title=local, subtitle=sub.title,
                                inputs=list(sub.inports), outputs=list(sub.outports), fill=FILL["subsystem"])
    if level.outports:
        nodes["out"] = Node(id="out", kind="outport", inputs=list(level.outports))

    def local_of(hier: str) -> str:
        return hier[len(prefix):].split(".")[0]

    def source(ep, dst_local):
        if ep.kind == "inport":
            return "in", ep.name
        loc = local_of(ep.name)
        if loc in level.leaves:
            return loc, ep.port
        if loc == dst_local:
            return None                                     # a wire inside that subsystem
        sub = level.subs[loc]
        for o, e2 in sub.out_src.items():
            if e2 is not None and e2.kind == "leaf" and (e2.name, e2.port) == (ep.name, ep.port):
                return loc, o
        return None

    wires = []
    for (leaf, port), (ep, _where) in level.drivers.items():
        loc = local_of(leaf)
        if loc in level.leaves:
            dst = (loc, port)
        else:
            inner = level.subs[loc].drivers.get((leaf, port))
            if inner is None or inner[0].kind != "inport":
                continue
            dst = (loc, inner[0].name)
        src = source(ep, loc)
        if src is not None:
            wires.append((src, dst))
    for o, ep in level.out_src.items():
        src = source(ep, None) if ep is not None else None
        if src is not None:
            wires.append((src, ("out", o)))
    edges = []
    for (s, sp), (d, dp) in dict.fromkeys(wires):
        if s in nodes and d in nodes and sp in nodes[s].outputs and dp in nodes[d].inputs:
            edges.append(Edge(s, nodes[s].outputs.index(sp), d, nodes[d].inputs.index(dp)))
    return Graph(list(nodes.values()), edges, title=level.title)


def diagram_picture(plan: Plan, depth: int = 1) -> Picture:
    """The laid-out picture of a compiled diagram at ``depth`` (1: the top level, subsystems closed)."""
    if depth < 1:
        raise QuadflowError(f"--depth: expected 1 or more, got {depth}")
    return layout(level_graph(plan.diagram.tree, "", depth, plan), measure)


def first_sentence(text: str, limit: int = 100) -> str:
    """The description's first sentence (not cut at 'Fig. 2' or 'Eq. 15'), up to a dash, at most ``limit``."""
    text = " ".join(text.split())
    m = re.search(r"(?<!\bFig)(?<!\bFigs)(?<!\bEq)(?<!\be\.g)(?<!\bi\.e)\.\s+(?=[A-Z])|\s+-\s+", text)
    first = text[:m.start()] if m else text.rstrip(".")
    return first if len(first) <= limit else first[:limit - 3].rstrip() + "..."


def draw(plan: Plan, out: str | Path, depth: int = 1, page: str | None = None) -> Drawn:
    """Write the diagram at ``depth`` as PNG, SVG or PDF (by ``out``'s extension); with ``page`` (A4, A3,
    letter) a picture larger than that landscape page is scaled down to fit it. Returns the geometry drawn."""
    out = Path(out)
    if out.suffix.lower() not in FORMATS:
        raise QuadflowError(f"--out: expected a {', '.join(FORMATS)} file name, got {out}")
    pic = diagram_picture(plan, depth)
    first = first_sentence(plan.diagram.description)
    title = f"{plan.diagram.name}: {first}" if first else plan.diagram.name
    scale = 1.0
    if page is not None:
        from .render import MARGIN, TITLE_H
        if page not in PAGES:
            raise QuadflowError(f"--page: expected one of {', '.join(PAGES)}, got {page!r}")
        pw, ph = PAGES[page]
        scale = min(1.0, pw / (pic.w + 2 * MARGIN), ph / (pic.h + 2 * MARGIN + TITLE_H))
    return render(pic, title, out, scale)
