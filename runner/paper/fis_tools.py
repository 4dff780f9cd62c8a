"""Fuzzy inference tools behind ``quadflow fis``: evaluate a FIS file, draw its output surfaces (paper Figs. 21-23)."""
from __future__ import annotations

import math
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from quadflow.blocks.fuzzy.fis_format import read_fis
from quadflow.blocks.fuzzy.system import FIS, FISError

from ..model.suggest import did_you_mean


def _fis(path: str | Path | FIS) -> FIS:
    return path if isinstance(path, FIS) else read_fis(path)


def _known(kind: str, name: str, names: list[str], where: str | None) -> None:
    if name not in names:
        raise FISError(f"unknown {kind} {name!r}{did_you_mean(name, names)} ({kind}s: {', '.join(names)})",
                       file=where)


def parse_values(texts: Sequence[str], at: Sequence[str] = (), names: Sequence[str] = ()) -> dict[str, float]:
    """Command-line input values: positional numbers in the FIS's input order, then ``name=value`` pairs
    (``--at``); each must be a finite number. Returns {input name: value}."""
    out: dict[str, float] = {}

    def number(text: str, what: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise FISError(f"{what}: {text!r} is not a number") from None
        if not math.isfinite(v):
            raise FISError(f"{what}: expected a finite number, got {text!r}")
        return v

    if len(texts) > len(names):
        raise FISError(f"{len(texts)} values given for {len(names)} inputs ({', '.join(names)})")
    for name, text in zip(names, texts):
        out[name] = number(text, f"input {name!r}")
    for item in at:
        name, sep, text = item.partition("=")
        name = name.strip()
        if not sep or not name or not text.strip():
            raise FISError(f"--at expects name=value, got {item!r}")
        _known("input", name, list(names), None)
        if name in out:
            raise FISError(f"input {name!r} is given twice")
        out[name] = number(text.strip(), f"--at {name}")
    return out


def fis_eval(path: str | Path | FIS, values: Sequence[float] | Mapping[str, float], method: str = "exact",
             points: int = 101) -> dict:
    """Evaluate a FIS (.fis or .yaml file, or a FIS) once.

    ``values``: one number per input in the FIS's input order, or a mapping input name -> value (inputs outside
    their range are clipped). Returns {output name: value} in output order. ``method`` is exact|sampled,
    ``points`` the samples of the sampled method. Raises FISError on a bad file or a wrong number of values."""
    fis = _fis(path)
    where = str(path) if not isinstance(path, FIS) else None
    if isinstance(values, Mapping):
        names = [v.name for v in fis.inputs]
        for n in values:
            _known("input", n, names, where)
        missing = [n for n in names if n not in values]
        if missing:
            raise FISError(f"no value for input{'s' if len(missing) > 1 else ''} {', '.join(missing)} (give "
                           f"every input: {', '.join(names)})", file=where)
        values = [float(values[n]) for n in names]
    try:
        out = fis.evaluate(values, method=method, points=points)
    except FISError as exc:
        raise exc.located(file=where)
    except ValueError as exc:  # a NaN input
        raise FISError(str(exc), file=where) from None
    return {v.name: y for v, y in zip(fis.outputs, out)}


def surface_values(path: str | Path | FIS, inputs: Sequence[str], output: str,
                   fixed: Mapping[str, float] | None = None, points: int = 41, method: str = "exact",
                   samples: int = 101):
    """The grid of one output over one or two inputs, the others held at ``fixed`` (default: the middle of
    their range, as MATLAB's surfview does): (axes, Z, held values by input name). Z[j][i] is at
    (axes[0][i], axes[1][j]) for two inputs, Z[i] at axes[0][i] for one."""
    fis = _fis(path)
    names = [v.name for v in fis.inputs]
    outs = [v.name for v in fis.outputs]
    where = str(path) if not isinstance(path, FIS) else None
    inputs = list(inputs)
    if len(inputs) not in (1, 2) or len(set(inputs)) != len(inputs):
        raise FISError(f"give one or two different inputs to draw against, got {inputs}", file=where)
    for n in inputs + list(fixed or {}):
        _known("input", n, names, where)
    for n in inputs:
        if n in (fixed or {}):
            raise FISError(f"input {n!r} is drawn against: it cannot also be held (--at)", file=where)
    _known("output", output, outs, where)
    if int(points) < 2:
        raise FISError(f"points must be >= 2, got {points}", file=where)
    ev = fis.evaluator(method, samples)
    k_out = outs.index(output)
    base = [0.5 * (v.range[0] + v.range[1]) for v in fis.inputs]
    for n, x in (fixed or {}).items():
        base[names.index(n)] = float(x)
    axes = [np.linspace(*fis.inputs[names.index(n)].range, int(points)) for n in inputs]

    def value(assign: dict) -> float:
        x = list(base)
        for n, v in assign.items():
            x[names.index(n)] = float(v)
        return ev(*x)[k_out]

    if len(inputs) == 2:
        Z = np.array([[value({inputs[0]: x, inputs[1]: y}) for x in axes[0]] for y in axes[1]])
    else:
        Z = np.array([value({inputs[0]: x}) for x in axes[0]])
    return axes, Z, {n: base[i] for i, n in enumerate(names) if n not in inputs}


def fis_surface(path: str | Path | FIS, inputs: Sequence[str], output: str, out_png: str | Path,
                fixed: Mapping[str, float] | None = None, points: int = 41, method: str = "exact",
                samples: int = 101) -> Path:
    """Draw one output of a FIS against one or two inputs and write it (PNG, SVG or PDF by the file's
    extension); returns the file's path.

    ``inputs``: two input names (a 3-D surface, like MATLAB's surfview and the paper's Figs. 21-22) or one (a
    curve, like Fig. 23). ``output``: the output name. ``fixed``: values of the other inputs (default: the
    midpoint of each range). ``points``: grid points per input axis. ``method``/``samples``: the
    defuzzification method (exact|sampled) and the samples of the sampled method."""
    axes, Z, held = surface_values(path, inputs, output, fixed, points, method, samples)
    fis = _fis(path)
    inputs = list(inputs)

    from ..results.plots import file_figure          # drawn outside pyplot: the user's backend stays as it was

    others = [f"{n} = {v:g}" for n, v in held.items()]
    title = f"{fis.name}: {output}" + (f" ({', '.join(others)})" if others else "")
    if len(inputs) == 2:
        X, Y = np.meshgrid(axes[0], axes[1])
        fig = file_figure((7, 5.5))
        ax = fig.add_subplot(projection="3d")
        surf = ax.plot_surface(X, Y, Z, cmap="viridis", linewidth=0, antialiased=True)
        ax.set_zlabel(output)
        ax.set_ylabel(inputs[1])
        ax.set_ylim(axes[1][0], axes[1][-1])
        fig.colorbar(surf, ax=ax, shrink=0.6, pad=0.1)
    else:
        fig = file_figure((7, 4.5))
        ax = fig.subplots()
        ax.plot(axes[0], Z)
        ax.set_ylabel(output)
        ax.grid(True, alpha=0.3)
    ax.set_xlabel(inputs[0])
    ax.set_xlim(axes[0][0], axes[0][-1])
    ax.set_title(title)
    out_png = Path(out_png)
    out_png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png, dpi=110, bbox_inches="tight")
    return out_png
