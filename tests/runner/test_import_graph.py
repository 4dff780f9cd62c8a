"""The import graph of runner/, blocks/ and fmu/, read from the source with ast: every import counts, at module
level, inside functions and under ``if TYPE_CHECKING`` alike. No module imports itself through others, and each
runner/ package imports only the packages below it (the table mirrors the "May import" line of each package's
``__init__`` docstring; docs/architecture.md draws it)."""
from __future__ import annotations

import ast
import re
from pathlib import Path

import networkx as nx
import pytest

ROOT = Path(__file__).resolve().parents[2]
TREES = ("runner", "blocks", "fmu")

#: what each part of runner/ may import of runner/ (quadflow.blocks is open to all of them, quadflow.fmu to none)
ALLOWED = {
    "model": set(),
    "plan": {"model"},
    "results": {"model", "plan"},
    "interpreted": {"model", "plan", "results"},
    "compiled": {"model", "plan", "results"},
    "drawing": {"model", "plan"},
    "run": {"model", "plan", "results", "interpreted", "compiled"},
    "studies": {"model", "plan", "results", "run"},
    "analysis": {"model", "plan", "results", "interpreted", "run"},
    "paper": {"model", "plan", "results", "run", "studies"},
    "view": {"model", "plan", "results", "drawing", "run", "studies"},
    "simulink": {"model", "plan", "results", "run"},
    "api": {"model", "plan", "results", "interpreted", "compiled", "run", "studies", "analysis", "view", "simulink"},
    "cli": {"model", "plan", "results", "interpreted", "compiled", "run", "drawing", "studies", "analysis",
            "paper", "view", "simulink", "api"},
}
PACKAGES = sorted(p for p in ALLOWED if (ROOT / "runner" / p / "__init__.py").is_file())


def _modules() -> dict[str, Path]:
    out = {}
    for tree in TREES:
        for path in sorted((ROOT / tree).rglob("*.py")):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(["quadflow"] + parts)] = path
    return out


def _known(name: str, modules: dict) -> str | None:
    """The longest module of the graph that ``name`` is or lies in."""
    while name and name not in modules:
        name = name.rpartition(".")[0]
    return name if name and name != "quadflow" else None


def import_graph() -> nx.DiGraph:
    modules = _modules()
    graph = nx.DiGraph()
    graph.add_nodes_from(modules)
    for name, path in modules.items():
        package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    base = ".".join(package[:len(package) - node.level + 1] + ([node.module] if node.module else []))
                # `from pkg import mod` is an edge to the module; `from mod import name` to the module
                targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base for a in node.names]
            else:
                continue
            for target in targets:
                found = _known(target, modules)
                if found and found != name:
                    graph.add_edge(name, found, line=node.lineno)
    return graph


def _part(module: str) -> str | None:
    """The runner/ part a module belongs to: a package (model, plan, ...) or a top module (api, cli)."""
    parts = module.split(".")
    return parts[2] if len(parts) > 2 and parts[1] == "runner" else None


def test_no_module_imports_itself_through_others():
    graph = import_graph()
    cycles = [sorted(c) for c in nx.strongly_connected_components(graph) if len(c) > 1]
    assert not cycles, cycles


def test_each_runner_package_imports_only_what_it_may():
    graph = import_graph()
    wrong = []
    for a, b, data in graph.edges(data=True):
        pa, pb = _part(a), _part(b)
        if pa is None or pa == pb:
            continue
        if b.startswith("quadflow.fmu") or (pb is not None and pb not in ALLOWED.get(pa, set())):
            wrong.append(f"{a} imports {b} (line {data['line']})")
    assert not wrong, "\n".join(wrong)


def test_the_allowed_imports_point_one_way():
    table = nx.DiGraph([(a, b) for a, bs in ALLOWED.items() for b in bs])
    assert nx.is_directed_acyclic_graph(table)


def test_every_runner_module_lies_in_a_package_or_is_the_top():
    top = {p.stem for p in (ROOT / "runner").glob("*.py")} - {"__init__"}
    assert top == {"api", "cli"}
    assert {p.name for p in (ROOT / "runner").iterdir() if (p / "__init__.py").is_file()} == set(PACKAGES)


@pytest.mark.parametrize("package", PACKAGES)
def test_the_package_docstring_says_what_it_may_import(package):
    doc = ast.get_docstring(ast.parse((ROOT / "runner" / package / "__init__.py").read_text()))
    assert doc and "May import:" in doc, package
    said = set(re.findall(r"runner\.(\w+)", doc.split("May import:", 1)[1]))
    assert said == ALLOWED[package]
