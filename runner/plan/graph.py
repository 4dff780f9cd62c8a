"""The feedthrough graph of a flat diagram: execution order and algebraic-loop reports (networkx)."""
from __future__ import annotations

from pathlib import Path

import networkx as nx

from quadflow.blocks.core.errors import CompileError


def feedthrough_graph(names: list[str], edges: list[tuple[str, str, str, str]]) -> nx.DiGraph:
    """Nodes are block names; an edge src -> dst for each wire into a direct-feedthrough input.

    ``edges`` holds (src_block, src_port, dst_block, dst_port) for those wires only."""
    g = nx.DiGraph()
    g.add_nodes_from(names)
    for src, sport, dst, dport in edges:
        if g.has_edge(src, dst):
            g[src][dst]["ports"].append((sport, dport))
        else:
            g.add_edge(src, dst, ports=[(sport, dport)])
    return g


def execution_order(g: nx.DiGraph, yaml_order: dict[str, int], where: dict, wires: dict | None = None) -> list[str]:
    """A topological order of the feedthrough graph, ties broken by YAML order (so it is deterministic).

    Raises CompileError listing every block and port of each algebraic loop, with the YAML line of each block
    and of each wire's own connection (``wires``: (dst block, dst port) -> (source, Where of the connection))."""
    loops = [c for c in nx.strongly_connected_components(g) if len(c) > 1 or g.has_edge(next(iter(c)),
                                                                                     next(iter(c)))]
    if loops:
        first = min(loops, key=lambda c: min(yaml_order[n] for n in c))
        at = where[min(first, key=yaml_order.get)]
        raise CompileError(describe_loops(g, loops, yaml_order, where, wires or {}), file=at.file, line=at.line)
    return list(nx.lexicographical_topological_sort(g, key=lambda n: yaml_order[n]))


def _stable_cycle(sub: nx.DiGraph, yaml_order: dict[str, int]) -> list[str]:
    """The shortest cycle through the block first in the YAML, the same on every run (ties: YAML order of the
    successors, then the graph's own insertion order, which follows the YAML)."""
    start = min(sub.nodes, key=yaml_order.get)
    best: list[str] | None = None
    for succ in sorted(sub.successors(start), key=yaml_order.get):
        if succ == start:
            return [start]
        path = nx.shortest_path(sub, succ, start)
        if best is None or len(path) < len(best):
            best = path
    return [start] + (best or [start])[:-1]


def describe_loops(g: nx.DiGraph, loops, yaml_order: dict[str, int], where: dict, wires: dict | None = None) -> str:
    wires = wires or {}
    parts = []
    for comp in sorted(loops, key=lambda c: min(yaml_order[n] for n in c)):
        sub = g.subgraph(comp)
        cycle = _stable_cycle(sub, yaml_order)
        steps = []
        for i, node in enumerate(cycle):
            nxt = cycle[(i + 1) % len(cycle)]
            sport, dport = sorted(sub[node][nxt]["ports"])[0]
            w = wires[(nxt, dport)][1] if (nxt, dport) in wires else where[nxt]
            steps.append(f"{node}.{sport} -> {nxt}.{dport} ({Path(w.file).name}:{w.line})")
        members = ", ".join(f"{n} (line {where[n].line})" for n in sorted(comp, key=yaml_order.get))
        parts.append(f"algebraic loop through {len(comp)} block(s): {members}; wires: " + "; ".join(steps))
    return ("; ".join(parts) + ". Break the loop with a UnitDelay, Memory, Integrator or a sampled block.")
