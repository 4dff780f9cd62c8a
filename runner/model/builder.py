"""Write a diagram in Python: the same data as a YAML diagram, which it can save as YAML.

    import quadflow
    d = quadflow.Diagram("first_order", description="a first-order lag driven by a step")
    d.parameters(tau=0.5, Ts="1/350")                   # numbers, or expression strings (exact: "1/350")
    d.solver(method="rk4", step=0.001, stop=3)
    src = d.block("src", "Step", time=0)
    lag = d.block("lag", "TransferFunction", num=[1], den=["tau", 1])
    d.connect(src.out, lag.inp("in"))                    # or d.connect("src.out", "lag.in")
    d.log(src.out, lag.out)
    d.plot("Step response", [src.out, lag.out], ylabel="y")
    res = quadflow.simulate(d)                           # or d.to_dict(), d.to_yaml(), d.save("fo.yaml")

``to_dict()`` is exactly what ``yaml.safe_load`` gives for the equivalent file; values are written as given (an
expression stays a string, so ``tau`` in ``den: [tau, 1]`` is the workspace parameter).
"""
from __future__ import annotations

from fractions import Fraction
from pathlib import Path
from typing import Any

SECTIONS = ("diagram", "description", "imports", "parameters", "inports", "outports", "solver", "blocks",
            "connections", "log", "plots", "metrics")


class Signal(str):
    """A port reference ``block.port`` (a str, so it can be used wherever the YAML takes one)."""

    def __getitem__(self, i):           # lag.out[0]: one component, as plots and metrics take it
        if isinstance(i, int):
            return Signal(f"{self}[{i}]")
        return str.__getitem__(self, i)


class BlockRef:
    """A block of a Diagram: ``ref.out`` (any port name as an attribute) or ``ref.port("in")`` is its port."""

    def __init__(self, name: str):
        self.name = name

    def port(self, name: str) -> Signal:
        return Signal(f"{self.name}.{name}")

    inp = port                          # ``in`` is a Python keyword: lag.inp("in") or lag.port("in")

    def __getattr__(self, name: str) -> Signal:
        if name.startswith("_"):
            raise AttributeError(name)
        return self.port(name)

    def __str__(self) -> str:
        return self.name


def _value(v: Any) -> Any:
    """A Python value as the YAML value the diagram format takes."""
    import numpy as np
    if isinstance(v, Fraction):
        return v.numerator if v.denominator == 1 else f"{v.numerator}/{v.denominator}"
    if isinstance(v, BlockRef):
        return v.name
    if isinstance(v, Signal):
        return str(v)
    if isinstance(v, np.ndarray):
        return _value(v.tolist())
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, (list, tuple)):
        return [_value(x) for x in v]
    if isinstance(v, dict):
        return {str(k): _value(x) for k, x in v.items()}
    return v


class Diagram:
    """A diagram under construction; every method returns what it adds, so calls read like the YAML."""

    def __init__(self, name: str, description: str | None = None):
        self._data: dict[str, Any] = {"diagram": name}
        if description:
            self._data["description"] = description

    def _list(self, key: str) -> list:
        return self._data.setdefault(key, [])

    def imports(self, *files: str) -> "Diagram":
        self._list("imports").extend(str(f) for f in files)
        return self

    def parameters(self, **values: Any) -> "Diagram":
        """Workspace parameters, in order (each may use the earlier ones in an expression string)."""
        self._data.setdefault("parameters", {}).update({k: _value(v) for k, v in values.items()})
        return self

    def inports(self, *names: str) -> "Diagram":
        self._list("inports").extend(names)
        return self

    def outports(self, *names: str) -> "Diagram":
        self._list("outports").extend(names)
        return self

    def solver(self, **settings: Any) -> "Diagram":
        self._data["solver"] = {k: _value(v) for k, v in settings.items()}
        return self

    def block(self, name: str, type: str, **params: Any) -> BlockRef:  # noqa: A002 - the YAML's key
        """A block (or a subsystem: ``type`` a .yaml file) with its parameters."""
        blocks = self._data.setdefault("blocks", {})
        if name in blocks:
            raise ValueError(f"block '{name}' is already in the diagram")
        blocks[name] = {"type": type, **{k: _value(v) for k, v in params.items()}}
        return BlockRef(name)

    def connect(self, src: str, *dsts: str) -> "Diagram":
        """A wire from ``src`` to one or more destinations: ``"src.out -> dst.in, dst2.in"`` in the YAML."""
        if not dsts:
            raise ValueError("connect needs at least one destination")
        self._list("connections").append(f"{src} -> {', '.join(str(d) for d in dsts)}")
        return self

    def log(self, *signals: str) -> "Diagram":
        self._list("log").extend(str(s) for s in signals)
        return self

    def plot(self, title: str, signals: list, **keys: Any) -> "Diagram":
        self._list("plots").append({"title": title, "signals": [str(s) for s in signals],
                                    **{k: _value(v) for k, v in keys.items()}})
        return self

    def metric(self, name: str, kind: str, signal: str, **keys: Any) -> "Diagram":
        self._list("metrics").append({"name": name, "kind": kind, "signal": str(signal),
                                      **{k: _value(v) for k, v in keys.items()}})
        return self

    def to_dict(self) -> dict[str, Any]:
        """The diagram as YAML's data, sections in the usual order."""
        return {k: self._data[k] for k in SECTIONS if k in self._data}

    def to_yaml(self) -> str:
        import yaml
        return yaml.safe_dump(self.to_dict(), sort_keys=False, width=120, default_flow_style=None)

    def save(self, path: str | Path) -> Path:
        """Write the diagram as a YAML file (that ``quadflow run`` reads back to the same diagram)."""
        path = Path(path)
        path.write_text(self.to_yaml(), encoding="utf-8")
        return path
