"""A layered (Sugiyama-style) left-to-right layout of a block diagram, with orthogonal wire routing.

Each level of the hierarchy is laid out on its own, innermost first, so that an opened subsystem is one node
of its parent, sized to its contents, whose ports sit where its inports and outports are drawn inside it:

1. layers: feedback wires are found by a depth-first search from the sources (in YAML order) and left out;
   the rest is layered by longest path (networkx's topological order), sources moved next to their first
   reader, the subsystem's inports first and outports last; a wire spanning several layers gets a slot in each
   layer it passes, so that it never crosses a block;
2. order in each layer: barycentre sweeps, keeping the order with the fewest crossings;
3. heights: for each layer, the exact least-squares placement of the blocks at the heights their wires ask
   for, under the no-overlap constraints (pool-adjacent-violators), swept left to right and back;
4. wires: horizontal at the ports, vertical on tracks of their own in the gaps between layers (the gaps widen
   to hold them); a feedback wire leaves right, runs back along a lane of its own below (or above) every block,
   and enters its reader from the left, so that it stays inside the picture.

Why not grandalf or graphviz: the routing here knows ports on block sides, shares a track among the branches
of one signal, and keeps feedback inside the picture; grandalf would give only node positions and spline
control points (a new dependency for the easy half), graphviz is a system binary. Geometry is in points
(1/72 inch); y grows downwards."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import networkx as nx

PITCH = 11.0        # port spacing
PAD = 5.0           # inside a block, around its text
NODE_GAP = 12.0     # between blocks of one layer
COL_GAP = 20.0      # least gap between layers
TRACK = 5.0         # between vertical wires in a gap
LANE = 7.0          # between feedback lanes
SLOT = 6.0          # height of the slot a passing wire takes in a layer
HEADER = 16.0       # title band of an opened subsystem
FRAME_PAD = 8.0


@dataclass
class Node:
    """A block, a closed subsystem, an opened subsystem (``child``), the inports/outports of the level, or the
    slot of a passing wire (``dummy``)."""

    id: str
    title: str = ""
    subtitle: str = ""
    inputs: list[str] = field(default_factory=list)
    outputs: list[str] = field(default_factory=list)
    kind: str = "block"              # block | subsystem | frame | inport | outport | dummy
    fill: str = "#ffffff"
    child: "Graph | None" = None
    w: float = 0.0
    h: float = 0.0
    x: float = 0.0
    y: float = 0.0
    in_off: list[float] = field(default_factory=list)
    out_off: list[float] = field(default_factory=list)
    layer: int = 0
    placed: "Picture | None" = None


@dataclass
class Edge:
    src: str
    sport: int
    dst: str
    dport: int


@dataclass
class Graph:
    nodes: list[Node]
    edges: list[Edge]
    title: str = ""


@dataclass
class Label:
    text: str
    x: float
    y: float
    ha: str = "center"
    size: float = 7.0
    bold: bool = False
    color: str = "#222222"
    w: float = 0.0
    h: float = 0.0

    def box(self) -> tuple[float, float, float, float]:
        x0 = self.x - (self.w / 2 if self.ha == "center" else (self.w if self.ha == "right" else 0.0))
        return (x0, self.y - self.h / 2, x0 + self.w, self.y + self.h / 2)


@dataclass
class Box:
    kind: str
    x: float
    y: float
    w: float
    h: float
    fill: str


@dataclass
class Picture:
    """What a level (or the whole diagram) draws, in points, relative to its top-left corner."""

    w: float = 0.0
    h: float = 0.0
    boxes: list[Box] = field(default_factory=list)
    labels: list[Label] = field(default_factory=list)
    wires: list[list[tuple[float, float]]] = field(default_factory=list)
    dots: list[tuple[float, float]] = field(default_factory=list)
    in_y: list[float] = field(default_factory=list)
    out_y: list[float] = field(default_factory=list)
    in_x: float = 0.0            # where the inports' markers start, and the outports' end
    out_x: float = 0.0

    def shifted(self, dx: float, dy: float) -> "Picture":
        return Picture(self.w, self.h,
                       [Box(b.kind, b.x + dx, b.y + dy, b.w, b.h, b.fill) for b in self.boxes],
                       [Label(lb.text, lb.x + dx, lb.y + dy, lb.ha, lb.size, lb.bold, lb.color, lb.w, lb.h)
                        for lb in self.labels],
                       [[(x + dx, y + dy) for x, y in w] for w in self.wires],
                       [(x + dx, y + dy) for x, y in self.dots], self.in_y, self.out_y, self.in_x, self.out_x)

    def extend(self, other: "Picture") -> None:
        self.boxes += other.boxes
        self.labels += other.labels
        self.wires += other.wires
        self.dots += other.dots


Measure = Callable[[str, float, bool], tuple[float, float]]   # text, size, bold -> (width, height)


# ----------------------------------------------------------------------------------------------- node sizes

def _size(n: Node, measure: Measure, fs: float) -> None:
    if n.kind == "dummy":
        n.w, n.h, n.in_off, n.out_off = 0.0, SLOT, [SLOT / 2], [SLOT / 2]
        return
    if n.kind == "frame":
        pic = layout(n.child, measure, fs)
        n.placed = pic
        tw = measure(n.title, fs, True)[0]
        n.w = max(pic.w, tw + 2 * PAD) + 2 * FRAME_PAD
        n.h = pic.h + HEADER + FRAME_PAD
        n.in_off = [HEADER + y for y in pic.in_y]
        n.out_off = [HEADER + y for y in pic.out_y]
        return
    if n.kind in ("inport", "outport"):
        names = n.outputs if n.kind == "inport" else n.inputs
        n.w = max((measure(t, fs, False)[0] for t in names), default=0.0) + 12.0
        n.h = max(len(names), 1) * PITCH
        offs = [(i + 0.5) * PITCH for i in range(len(names))]
        n.out_off, n.in_off = (offs, []) if n.kind == "inport" else ([], offs)
        return
    nin, nout = len(n.inputs), len(n.outputs)
    win = max((measure(t, fs, False)[0] for t in n.inputs), default=0.0)
    wout = max((measure(t, fs, False)[0] for t in n.outputs), default=0.0)
    lines = n.subtitle.split("\n") if n.subtitle else []
    wmid = max([measure(n.title, fs, True)[0]] + [measure(t, fs - 0.5, False)[0] for t in lines])
    n.w = PAD + win + (6.0 if nin else 0.0) + wmid + (6.0 if nout else 0.0) + wout + PAD
    n.h = max(nin, nout, 1 + len(lines)) * PITCH + 4.0
    n.in_off = [(i + 0.5) * n.h / nin for i in range(nin)]
    n.out_off = [(i + 0.5) * n.h / nout for i in range(nout)]


# ---------------------------------------------------------------------------------------------- layering

def _layers(g: Graph) -> tuple[dict[str, int], list[Edge], list[Edge]]:
    """Layer of each node; the forward edges and the feedback edges."""
    ids = [n.id for n in g.nodes]
    rank = {i: k for k, i in enumerate(ids)}
    succ: dict[str, list[str]] = {i: [] for i in ids}
    for e in g.edges:
        succ[e.src].append(e.dst)
    back: set[tuple[str, str]] = set()
    state: dict[str, int] = {}
    preds_of = {i: 0 for i in ids}
    for e in g.edges:
        preds_of[e.dst] += 1
    roots = sorted(ids, key=lambda i: (i != "in", preds_of[i] > 0, rank[i]))
    for root in roots:                       # iterative DFS; an edge to a node on the stack is feedback
        if root in state:
            continue
        stack = [(root, iter(sorted(set(succ[root]), key=rank.get)))]
        state[root] = 1
        while stack:
            node, it = stack[-1]
            nxt = next(it, None)
            if nxt is None:
                state[node] = 2
                stack.pop()
            elif state.get(nxt) == 1:
                back.add((node, nxt))
            elif nxt not in state:
                state[nxt] = 1
                stack.append((nxt, iter(sorted(set(succ[nxt]), key=rank.get))))
    dag = nx.DiGraph()
    dag.add_nodes_from(ids)
    dag.add_edges_from((e.src, e.dst) for e in g.edges if (e.src, e.dst) not in back and e.src != e.dst)
    layer: dict[str, int] = {}
    for n in nx.topological_sort(dag):
        layer[n] = 1 + max((layer[p] for p in dag.predecessors(n)), default=-1)
    for n in reversed(list(nx.topological_sort(dag))):      # a source sits just before its first reader
        if n != "in" and dag.in_degree(n) == 0 and dag.out_degree(n):
            layer[n] = min(layer[s] for s in dag.successors(n)) - 1
    others = [v for k, v in layer.items() if k not in ("in", "out")]
    if "in" in layer:
        layer["in"] = min(others, default=1) - 1
    low = min(layer.values(), default=0)
    layer = {k: v - low for k, v in layer.items()}
    if "out" in layer:
        layer["out"] = max((v for k, v in layer.items() if k != "out"), default=-1) + 1
    forward = [e for e in g.edges if layer[e.dst] > layer[e.src]]
    feedback = [e for e in g.edges if layer[e.dst] <= layer[e.src]]
    return layer, forward, feedback


def _crossings(order: list[list[str]], links: list[tuple[str, float, str, float]], pos: dict) -> int:
    by_gap: dict[int, list[tuple[float, float]]] = {}
    for a, pa, b, pb in links:
        by_gap.setdefault(pos[a][0], []).append((pos[a][1] + pa, pos[b][1] + pb))
    total = 0
    for segs in by_gap.values():
        segs.sort()
        for i in range(len(segs)):
            for j in range(i + 1, len(segs)):
                if segs[i][0] < segs[j][0] and segs[i][1] > segs[j][1]:
                    total += 1
    return total


def _order(layers: list[list[str]], links: list[tuple[str, float, str, float]]) -> list[list[str]]:
    """Barycentre sweeps over the layer lists; ``links`` are (a, port fraction, b, port fraction), a left of b."""
    def positions(order):
        return {n: (k, i) for k, layer in enumerate(order) for i, n in enumerate(layer)}

    best = [list(layer) for layer in layers]
    best_c = _crossings(best, links, positions(best))
    order = [list(layer) for layer in layers]
    for sweep in range(8):
        pos = positions(order)
        down = sweep % 2 == 0
        rng = range(1, len(order)) if down else range(len(order) - 2, -1, -1)
        for k in rng:
            bary = {}
            for n in order[k]:
                if down:
                    ps = [pos[a][1] + pa for a, pa, b, _ in links if b == n and pos[a][0] == k - 1]
                else:
                    ps = [pos[b][1] + pb for a, _, b, pb in links if a == n and pos[b][0] == k + 1]
                bary[n] = sum(ps) / len(ps) if ps else pos[n][1]
            order[k].sort(key=lambda n: bary[n])
            pos = positions(order)
        c = _crossings(order, links, pos)
        if c < best_c:
            best, best_c = [list(layer) for layer in order], c
    return best


def _isotonic(targets: list[float]) -> list[float]:
    """The non-decreasing sequence nearest to ``targets`` in least squares (pool adjacent violators)."""
    blocks: list[list[float]] = []           # [mean, count]
    for t in targets:
        blocks.append([t, 1.0])
        while len(blocks) > 1 and blocks[-2][0] > blocks[-1][0]:
            m2, c2 = blocks.pop()
            m1, c1 = blocks.pop()
            blocks.append([(m1 * c1 + m2 * c2) / (c1 + c2), c1 + c2])
    out: list[float] = []
    for m, c in blocks:
        out += [m] * int(c)
    return out


def _place_layer(nodes: list[Node], desired: dict[str, float]) -> None:
    """Tops of the nodes of one layer (in order) nearest to ``desired`` without overlapping."""
    offsets, acc = [], 0.0
    for n in nodes:
        offsets.append(acc)
        acc += n.h + (NODE_GAP if n.kind != "dummy" else 4.0)
    z = _isotonic([desired.get(n.id, n.y) - off for n, off in zip(nodes, offsets)])
    for n, zi, off in zip(nodes, z, offsets):
        n.y = zi + off


# ---------------------------------------------------------------------------------------------- the layout

def layout(g: Graph, measure: Measure, fs: float = 7.0) -> Picture:
    """Lay out one level (its opened subsystems first); returns its picture at the origin."""
    for n in g.nodes:
        _size(n, measure, fs)
    byid = {n.id: n for n in g.nodes}
    layer, forward, feedback = _layers(g)
    for n in g.nodes:
        n.layer = layer[n.id]
    nlayers = max(layer.values(), default=0) + 1
    # chains through one slot per crossed layer
    chains: list[tuple[Edge, list[str]]] = []
    for e in forward:
        chain = [e.src]
        for k in range(layer[e.src] + 1, layer[e.dst]):
            d = Node(id=f"~{e.src}.{e.sport}>{k}", kind="dummy", layer=k)
            if d.id not in byid:        # branches of one signal share the slot
                _size(d, measure, fs)
                byid[d.id] = d
            chain.append(d.id)
        chain.append(e.dst)
        chains.append((e, chain))
    layers: list[list[str]] = [[] for _ in range(nlayers)]
    for n in list(g.nodes) + [d for d in byid.values() if d.kind == "dummy"]:
        layers[n.layer].append(n.id)

    def frac(nid, k, out):
        n = byid[nid]
        offs = n.out_off if out else n.in_off
        return (offs[k] / n.h) if n.kind != "dummy" and offs else 0.5

    links = []
    for e, chain in chains:
        for i in range(len(chain) - 1):
            a, b = chain[i], chain[i + 1]
            links.append((a, frac(a, e.sport, True) if i == 0 else 0.5, b,
                          frac(b, e.dport, False) if i == len(chain) - 2 else 0.5))
    layers = _order(layers, list(dict.fromkeys(links)))
    # heights: stack, then sweeps of least-squares placement
    for lay in layers:
        y = 0.0
        for nid in lay:
            byid[nid].y = y
            y += byid[nid].h + NODE_GAP

    def port_y(nid, k, out):
        n = byid[nid]
        return n.y + (n.out_off[k] if out else n.in_off[k]) if n.kind != "dummy" else n.y + SLOT / 2

    def off(nid, k, out):
        n = byid[nid]
        return (n.out_off[k] if out else n.in_off[k]) if n.kind != "dummy" else SLOT / 2

    for sweep in range(6):
        down = sweep % 2 == 0
        rng = range(1, nlayers) if down else range(nlayers - 2, -1, -1)
        for k in rng:
            want: dict[str, list[float]] = {}
            for e, chain in chains:
                for i in range(len(chain) - 1):
                    a, b = chain[i], chain[i + 1]
                    ka = e.sport if i == 0 else 0
                    kb = e.dport if i == len(chain) - 2 else 0
                    if down and byid[b].layer == k:
                        want.setdefault(b, []).append(port_y(a, ka, True) - off(b, kb, False))
                    if not down and byid[a].layer == k:
                        want.setdefault(a, []).append(port_y(b, kb, False) - off(a, ka, True))
            _place_layer([byid[n] for n in layers[k]], {n: sum(v) / len(v) for n, v in want.items()})
    top = min((byid[n].y for lay in layers for n in lay), default=0.0)
    for n in byid.values():
        n.y -= top
    return _route(g, byid, layers, chains, feedback, measure, fs)


def _route(g, byid, layers, chains, feedback, measure, fs) -> Picture:
    nl = len(layers)
    col_w = [max((byid[n].w for n in lay), default=0.0) for lay in layers]
    bottom = max((n.y + n.h for n in byid.values()), default=0.0)
    # feedback nets: one lane each, below (or above) everything, outermost for the longest
    nets: dict[tuple[str, int], list[Edge]] = {}
    for e in feedback:
        nets.setdefault((e.src, e.sport), []).append(e)

    def py(nid, k, out):
        n = byid[nid]
        return n.y + (n.out_off[k] if out else n.in_off[k]) if n.kind != "dummy" else n.y + SLOT / 2

    mid = bottom / 2
    fb = []
    for key, es in nets.items():
        ys = [py(key[0], key[1], True)] + [py(e.dst, e.dport, False) for e in es]
        span = byid[key[0]].layer - min(byid[e.dst].layer for e in es)
        fb.append((key, es, sum(ys) / len(ys) >= mid, span))
    below = sorted([f for f in fb if f[2]], key=lambda f: f[3])
    above = sorted([f for f in fb if not f[2]], key=lambda f: f[3])
    shift = LANE * (len(above) + 1) if above else 0.0
    for n in byid.values():
        n.y += shift
    lane_y = {f[0]: LANE * (len(above) - i) for i, f in enumerate(above)}
    lane_y.update({f[0]: bottom + shift + LANE * (i + 1) for i, f in enumerate(below)})
    # vertical segments per gap (gap k lies right of layer k; -1 is the left margin): net -> interval
    gaps: dict[int, dict[tuple, list[float]]] = {k: {} for k in range(-1, nl)}

    sides: dict[int, dict[tuple, tuple[list, list]]] = {k: {} for k in range(-1, nl)}

    def need(gap, net, y0, y1, left=True, right=True):
        if abs(y0 - y1) < 1e-6:
            return
        lr = sides[gap].setdefault(net, ([], []))
        if left:
            lr[0].append(y0)
        if right:
            lr[1].append(y1)
        lo, hi = min(y0, y1), max(y0, y1)
        cur = gaps[gap].get(net)
        gaps[gap][net] = [min(lo, cur[0]), max(hi, cur[1])] if cur else [lo, hi]

    for e, chain in chains:
        net = (e.src, e.sport)
        for i in range(len(chain) - 1):
            a, b = chain[i], chain[i + 1]
            need(byid[a].layer, net, py(a, e.sport if i == 0 else 0, True),
                 py(b, e.dport if i == len(chain) - 2 else 0, False))
    for key, es, _b, _s in fb:
        need(byid[key[0]].layer, key, py(key[0], key[1], True), lane_y[key], right=False)
        for e in es:
            need(byid[e.dst].layer - 1, key, lane_y[key], py(e.dst, e.dport, False), left=False)
    track: dict[tuple[int, tuple], int] = {}
    ntracks = {gap: _tracks(ivs, sides[gap], track, gap) for gap, ivs in gaps.items()}
    gap_w = {k: (COL_GAP if 0 <= k < nl - 1 else 10.0) + TRACK * ntracks[k] for k in ntracks}
    col_x = []
    x = gap_w[-1]
    for k in range(nl):
        col_x.append(x)
        x += col_w[k] + gap_w[k]
    width = x
    for n in byid.values():
        n.x = col_x[n.layer] + (col_w[n.layer] - n.w) / 2

    def tx(gap, net):
        left = col_x[gap] + col_w[gap] if gap >= 0 else 0.0
        base = COL_GAP / 2 if 0 <= gap < nl - 1 else 5.0
        return left + base + TRACK * track[(gap, net)]

    def col_right(nid):
        return col_x[byid[nid].layer] + col_w[byid[nid].layer]

    def col_left(nid):
        return col_x[byid[nid].layer]

    pic = Picture()
    for e, chain in chains:
        net = (e.src, e.sport)
        src = byid[e.src]
        pts = [(src.x + src.w, py(e.src, e.sport, True))]
        for i in range(len(chain) - 1):
            a, b = chain[i], chain[i + 1]
            ya = py(a, e.sport if i == 0 else 0, True)
            yb = py(b, e.dport if i == len(chain) - 2 else 0, False)
            if abs(ya - yb) >= 1e-6:
                x_t = tx(byid[a].layer, net)
                pts += [(x_t, ya), (x_t, yb)]
            pts.append((col_left(b), yb))
            if i < len(chain) - 2:
                pts.append((col_right(b), yb))
        dst = byid[e.dst]
        pts.append((dst.x, py(e.dst, e.dport, False)))
        pic.wires.append(_simplify(pts))
    for key, es, _b, _s in fb:
        src = byid[key[0]]
        y0, yl = py(key[0], key[1], True), lane_y[key]
        x0 = tx(src.layer, key)
        for e in es:
            dst = byid[e.dst]
            y1 = py(e.dst, e.dport, False)
            x1 = tx(dst.layer - 1, key)
            pic.wires.append(_simplify([(src.x + src.w, y0), (col_right(key[0]), y0), (x0, y0), (x0, yl),
                                        (x1, yl), (x1, y1), (col_left(e.dst), y1), (dst.x, y1)]))
    height = max([n.y + n.h for n in byid.values()] + list(lane_y.values()) + [0.0]) + 6.0
    pic.w, pic.h = width, height
    _dots(pic)
    for n in g.nodes:
        _draw_node(pic, n, measure, fs)
        if n.kind == "inport":
            pic.in_y, pic.in_x = [n.y + o for o in n.out_off], n.x
        elif n.kind == "outport":
            pic.out_y, pic.out_x = [n.y + o for o in n.in_off], n.x + n.w
    return pic


def _tracks(ivs: dict[tuple, list[float]], sides: dict[tuple, tuple[list, list]], track: dict, gap: int) -> int:
    """Vertical tracks of one gap: nets whose vertical spans overlap get different tracks, and a net that
    leaves the left column at the height where another enters the right column gets the track to its left (so
    their horizontal pieces do not overlap). Fills ``track`` and returns the number of tracks."""
    nets = sorted(ivs, key=lambda n: ivs[n][0])
    before = nx.DiGraph()
    before.add_nodes_from(nets)
    wanted = []
    for a in nets:
        for b in nets:
            gaps = [abs(ya - yb) for ya in sides[a][0] for yb in sides[b][1]]
            if a != b and gaps and min(gaps) < 4.0:
                wanted.append((min(gaps), a, b))  # a's left piece ends before b's right piece begins
    for _d, a, b in sorted(wanted):              # the closest pairs first; a constraint closing a cycle is left
        if not nx.has_path(before, b, a):
            before.add_edge(a, b)
    rank = {n: i for i, n in enumerate(nets)}
    used: list[list[tuple[float, float]]] = []
    for net in nx.lexicographical_topological_sort(before, key=rank.get):
        lo, hi = ivs[net]
        t = max((track[(gap, p)] + 1 for p in before.predecessors(net)), default=0)
        while t < len(used) and any(lo < b + 3.0 and a < hi + 3.0 for a, b in used[t]):
            t += 1
        if t == len(used):
            used.append([])
        used[t].append((lo, hi))
        track[(gap, net)] = t
    return len(used)


def _simplify(pts: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """Drop repeated and collinear points of an orthogonal polyline."""
    out: list[tuple[float, float]] = []
    for p in pts:
        if out and abs(out[-1][0] - p[0]) < 1e-6 and abs(out[-1][1] - p[1]) < 1e-6:
            continue
        if len(out) >= 2:
            (ax, ay), (bx, by) = out[-2], out[-1]
            if (abs(ax - bx) < 1e-6 and abs(bx - p[0]) < 1e-6) or (abs(ay - by) < 1e-6 and abs(by - p[1]) < 1e-6):
                out[-1] = p
                continue
        out.append(p)
    return out


def _dots(pic: Picture) -> None:
    """A dot where one signal branches: a point shared by two wires from one start, after which they part."""
    by_start: dict[tuple, list[list[tuple[float, float]]]] = {}
    for w in pic.wires:
        by_start.setdefault((round(w[0][0], 3), round(w[0][1], 3)), []).append(w)
    for ws in by_start.values():
        for i in range(len(ws)):
            for j in range(i + 1, len(ws)):
                k = 0
                a, b = ws[i], ws[j]
                while k + 1 < min(len(a), len(b)) and a[k + 1] == b[k + 1]:
                    k += 1
                # they share a[0..k]; they part on segment k: the branch point is where they stop overlapping
                p = _part(a, b, k)
                if p is not None and p not in pic.dots:
                    pic.dots.append(p)


def _part(a, b, k):
    if k + 1 >= len(a) or k + 1 >= len(b):
        return None
    (x0, y0), (ax, ay), (bx, by) = a[k], a[k + 1], b[k + 1]
    if abs(ay - y0) < 1e-6 and abs(by - y0) < 1e-6:          # both go on horizontally: part at the nearer end
        return (min(ax, bx, key=lambda v: abs(v - x0)), y0)
    if abs(ax - x0) < 1e-6 and abs(bx - x0) < 1e-6:          # both vertical
        if (ay - y0) * (by - y0) > 0:
            return (x0, min(ay, by, key=lambda v: abs(v - y0)))
    return (x0, y0) if k > 0 else None


def _label(pic: Picture, measure: Measure, text: str, x: float, y: float, ha: str, size: float,
           bold: bool = False, color: str = "#222222") -> None:
    if not text:
        return
    w, h = measure(text, size, bold)
    pic.labels.append(Label(text, x, y, ha, size, bold, color, w, h))


def _draw_node(pic: Picture, n: Node, measure: Measure, fs: float) -> None:
    if n.kind == "dummy":
        return
    if n.kind == "frame":
        pic.boxes.append(Box("frame", n.x, n.y, n.w, n.h, n.fill))
        _label(pic, measure, n.title, n.x + PAD, n.y + HEADER / 2, "left", fs, True, "#3b2d6b")
        inner = n.placed.shifted(n.x + FRAME_PAD, n.y + HEADER)
        pic.extend(inner)
        for y in n.in_off:          # from the frame's edge to the inport's marker inside
            pic.wires.append([(n.x, n.y + y), (inner.in_x + n.x + FRAME_PAD, n.y + y)])
        for y in n.out_off:
            pic.wires.append([(inner.out_x + n.x + FRAME_PAD, n.y + y), (n.x + n.w, n.y + y)])
        return
    if n.kind in ("inport", "outport"):
        names = n.outputs if n.kind == "inport" else n.inputs
        offs = n.out_off if n.kind == "inport" else n.in_off
        for t, o in zip(names, offs):
            if n.kind == "inport":
                pic.boxes.append(Box("port_in", n.x, n.y + o - 3.0, 5.0, 6.0, "#555555"))
                _label(pic, measure, t, n.x + n.w - 2.0, n.y + o, "right", fs, False, "#1f4e79")
            else:
                pic.boxes.append(Box("port_out", n.x + n.w - 5.0, n.y + o - 3.0, 5.0, 6.0, "#555555"))
                _label(pic, measure, t, n.x + 2.0, n.y + o, "left", fs, False, "#1f4e79")
        return
    pic.boxes.append(Box(n.kind, n.x, n.y, n.w, n.h, n.fill))
    for t, o in zip(n.inputs, n.in_off):
        _label(pic, measure, t, n.x + PAD, n.y + o, "left", fs, False, "#1f4e79")
    for t, o in zip(n.outputs, n.out_off):
        _label(pic, measure, t, n.x + n.w - PAD, n.y + o, "right", fs, False, "#7a3b00")
    win = max((measure(t, fs, False)[0] for t in n.inputs), default=0.0) + (6.0 if n.inputs else 0.0)
    wout = max((measure(t, fs, False)[0] for t in n.outputs), default=0.0) + (6.0 if n.outputs else 0.0)
    cx = n.x + PAD + win + (n.w - 2 * PAD - win - wout) / 2
    lines = [n.title] + (n.subtitle.split("\n") if n.subtitle else [])
    top = n.y + n.h / 2 - 4.5 * (len(lines) - 1)
    for i, t in enumerate(lines):
        _label(pic, measure, t, cx, top + 9.0 * i, "center", fs if i == 0 else fs - 0.5, i == 0,
               "#222222" if i == 0 else "#555555")
