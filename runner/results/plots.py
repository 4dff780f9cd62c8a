"""Plots of logged signals: the diagram's ``plots:`` section, and one figure per Scope block.

A plot is ``{title, signals: [block.port, ...], file: name.png, ylabel, xlabel, labels: [...], colors: [...],
scale: 57.29 (e.g. rad to deg), x: block.port (plot against a signal instead of time; a list gives each
signal its own x), styles: [...]}``. A Scope draws its connected inputs in one figure with its ``title``,
``ylabel`` and ``labels``.

Legends name each line by the name it is logged and indexed under (``results["plant.position"]``) and the unit
of the port that drives it (``plant.position[0] (m)``), unless labels are given; a Scope's line is named after
the signal wired into it. A signal from a discrete block is drawn as steps (its value holds between samples);
the y label defaults to the signals' common unit.

Backends: the figures written to files are matplotlib Figures of their own, drawn by Agg without pyplot, so
that writing them never changes the user's backend; ``Results.plot`` draws with pyplot in whatever backend is
in use (a notebook's inline one, a desktop window), and picks Agg only when no backend was chosen and there is
no display to show a window on."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np


def _pyplot():
    """pyplot, in the backend already in use; Agg only when none was chosen and there is no display (a
    headless machine), never in place of one the user (or a notebook) chose."""
    import os
    import sys

    import matplotlib
    if "matplotlib.pyplot" not in sys.modules and not os.environ.get("MPLBACKEND") and _headless() \
            and matplotlib.rcParams._get_backend_or_none() is None:
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _headless() -> bool:
    import os
    import sys
    if sys.platform in ("win32", "darwin"):
        return False
    return not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def file_figure(figsize, dpi: float | None = None):
    """A Figure drawn by Agg, outside pyplot: no backend is chosen or changed, no window opens. ``dpi``: the
    resolution it will be saved at, so that its layout is measured with the renderer that draws it."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    fig = Figure(figsize=figsize, dpi=dpi)
    FigureCanvasAgg(fig)
    return fig


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "_", text).strip("_").lower() or "plot"


def _split(sig: str) -> tuple[str, int | None]:
    """'block.port[i]' -> ('block.port', i); 'block.port' -> ('block.port', None)."""
    m = re.match(r"^(.*)\[(\d+)\]$", sig)
    return (m.group(1), int(m.group(2))) if m else (sig, None)


def _component(results, sig: str):
    """'block.port' or 'block.port[i]' (one component of a vector signal)."""
    label, i = _split(sig)
    return results[label] if i is None else results[label][:, i]


class _Sources:
    """For a logged label: the block and port that drive it, the port's unit and whether it is discrete."""

    def __init__(self, plan):
        self.plan = plan
        self.slot_of = dict(plan.log_slots) if plan is not None else {}
        self.blocks = {pb.name: pb for pb in plan.blocks} if plan is not None else {}

    def source(self, label: str):
        slot = self.slot_of.get(label)
        if slot is None:
            return None
        s = self.plan.slots[slot]
        pb = self.blocks[s.block]
        return pb, pb.block.outputs[pb.block.output_index(s.port)]

    def unit(self, sig: str) -> str:
        src = self.source(_split(sig)[0])
        return src[1].unit if src else ""

    def discrete(self, sig: str) -> bool:
        src = self.source(_split(sig)[0])
        return bool(src) and src[0].rate.kind == "discrete"

    def legend(self, sig: str) -> str:
        label, i = _split(sig)
        src = self.source(label)
        if src is None:
            return sig
        _pb, port = src
        text = label + (f"[{i}]" if i is not None else "")
        return text + (f" ({port.unit})" if port.unit else "")


def figure_specs(results) -> list[dict]:
    """The declared plots, then one spec per Scope block with a connected input."""
    specs = [dict(s) for s in results.plan.diagram.plots]
    for pb in results.plan.blocks:
        if type(pb.block).__name__ != "Scope" or not getattr(pb.block, "log_inputs", False):
            continue
        sigs = [f"{pb.name}.{p.name}" for p, w in zip(pb.block.inputs, pb.inputs) if w[0] == "slot"]
        if not sigs:
            continue
        given = list(getattr(pb.block, "labels", None) or [])
        spec = {"title": pb.block.title or pb.name, "signals": sigs, "_scope": pb.name,
                "file": f"{_slug(pb.name)}.png"}
        if given:
            spec["labels"] = given
        if pb.block.ylabel:
            spec["ylabel"] = pb.block.ylabel
        specs.append(spec)
    return specs


def _is_color(value) -> bool:
    """Whether matplotlib reads ``value`` as a colour (imported here: a diagram without colours, or a run
    without plots, does not pay matplotlib's import)."""
    from matplotlib.colors import is_color_like
    return is_color_like(value)


PLOT_KEYS = {"title", "signals", "file", "ylabel", "xlabel", "labels", "colors", "styles", "scale", "xscale", "x",
             "size", "equal_axes"}
MAX_SIZE_INCHES = 100          # a figure of 100 x 100 inches at 110 dpi is 121 megapixels


def validate_plots(plots: list[dict], shapes: dict[str, tuple], file: str) -> None:
    """Check the ``plots:`` section before the first step: known keys, logged signals and x (components in
    range), lists of labels, colours and line styles matplotlib accepts, a sane figure size."""
    from quadflow.blocks.core.errors import DiagramError

    from .metrics import series_shape
    for n, spec in enumerate(plots):
        lines = spec.get("_lines", {})

        def fail(msg: str, key: str | None = None):
            raise DiagramError(f"plots: {msg}", file=file, line=lines.get(key, lines.get("")))

        for key in spec:
            if not key.startswith("_") and key not in PLOT_KEYS:
                fail(f"unknown key '{key}' (a plot takes {', '.join(sorted(PLOT_KEYS))})", key)
        sigs = spec["signals"]
        if not sigs:
            fail("'signals' is empty", "signals")
        xs = spec.get("x")
        if isinstance(xs, list) and len(xs) != len(sigs):
            fail(f"'x' names {len(xs)} signals for {len(sigs)} signals (give one x, or one per signal)", "x")
        for key, refs in (("signals", sigs), ("x", xs if isinstance(xs, list) else [xs] if xs else [])):
            for ref in refs:
                try:
                    shape = series_shape(ref, shapes)
                except ValueError as exc:
                    fail(f"{key}: {exc}", key)
                if key == "x" and shape != ():
                    fail(f"x: '{ref}' has shape {shape}; plot against one component ({ref}[i])", key)
        for key, ok, what in (("labels", lambda v: isinstance(v, str), "texts"),
                              ("colors", _is_color, "matplotlib colours"),
                              ("styles", lambda v: v in ("-", "--", "-.", ":", "o", "solid", "dashed",
                                                         "dashdot", "dotted", "none", "None", "", " "),
                               "line styles (-, --, -., :)")):
            if key in spec and not (isinstance(spec[key], list) and all(ok(v) for v in spec[key])):
                fail(f"'{key}' must be a list of {what}, got {spec[key]!r}", key)
        for key in ("scale", "xscale"):
            v = spec.get(key, 1.0)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v):
                fail(f"'{key}' must be a number, got {v!r}", key)
        if "size" in spec:
            size = spec["size"]
            if not (isinstance(size, list) and len(size) == 2 and all(
                    isinstance(v, (int, float)) and not isinstance(v, bool) and 0 < v <= MAX_SIZE_INCHES
                    for v in size)):
                fail(f"'size' must be [width, height] in inches, each in (0, {MAX_SIZE_INCHES}], got {size!r}",
                     "size")


def plot_files(specs: list[dict]) -> list[tuple[str, dict]]:
    """(file name, spec) of each figure: a declared plot's ``file:`` (checked by the loader to be a plain
    .png/.svg/.pdf name) as given, every other name (from the title, or a Scope's name) made unique with _2,
    _3 ... so that no figure overwrites another."""
    taken = {s["file"] for s in specs if s.get("file") and "_scope" not in s}
    out = []
    for i, spec in enumerate(specs):
        name = spec.get("file") if "_scope" not in spec else None
        if not name:
            given = spec.get("file") or f"{_slug(spec.get('title', f'plot {i + 1}'))}.png"
            stem, dot, suffix = given.rpartition(".")
            name, k = given, 2
            while name in taken:
                name, k = f"{stem}_{k}.{suffix}", k + 1
            taken.add(name)
        out.append((name, spec))
    return out


FILE_DPI = 110


def draw_plots(results, out: Path) -> list[Path]:
    """Write each declared plot and each Scope's figure into ``out``; returns the paths."""
    sources = _Sources(results.plan)
    return [draw_plot(results, spec, out / name, sources) for name, spec in plot_files(figure_specs(results))]


def draw_plot(results, spec: dict, path: Path, sources: "_Sources | None" = None) -> Path:
    """Draw one figure into ``path`` (PNG, SVG or PDF by its suffix). An SVG is written by quadflow's own writer
    (runner/results/svgplot.py: no matplotlib import, ~50x faster) unless the figure uses what only matplotlib
    draws (markers, a colour it alone names); PNG and PDF by matplotlib's Agg, outside pyplot."""
    if path.suffix.lower() == ".svg":
        data = figure_lines(results, spec, sources, default_title=path.stem)
        if _svg_drawable(data["lines"]):
            from .svgplot import svg_figure
            return svg_figure(path, data["lines"], title=data["title"], xlabel=data["xlabel"],
                              ylabel=data["ylabel"], size=data["size"], equal_axes=data["equal_axes"],
                              dpi=FILE_DPI)
    fig = draw_figure(results, spec, sources, default_title=path.stem, pyplot=False)
    # PNG: zlib level 3, not PIL's 6 (the same pixels, ~10% larger, ~10 ms less a figure)
    png = {"pil_kwargs": {"compress_level": 3}} if path.suffix.lower() == ".png" else {}
    fig.savefig(path, dpi=FILE_DPI, **png)
    return path


def _svg_drawable(lines: list[dict]) -> bool:
    """Whether the SVG writer draws each line's colour and style as matplotlib would (it draws lines, not
    markers: a style such as 'o' or 'none' is left to matplotlib)."""
    from .svgplot import dash_array, parse_color
    try:
        for line in lines:
            if line["color"] is not None:
                parse_color(line["color"])
            dash_array(line["linestyle"], 1.0)
    except ValueError:
        return False
    return True


def _scope_legend(results, sources: _Sources, scope: str, sig: str) -> str:
    """A Scope input is named after the signal that drives it."""
    port = sig.rpartition(".")[2]
    drv = results.plan.diagram.drivers.get((scope, port))
    if drv is None:
        return sig
    (src, sport), _w = drv
    unit = sources.unit(sig)
    return f"{src}.{sport}" + (f" ({unit})" if unit else "")


def figure_lines(results, spec: dict, sources: _Sources | None = None, default_title: str = "plot") -> dict:
    """What one figure of a plot spec draws, for either renderer: ``lines`` (each {x, y, label, color, linestyle,
    steps}: a discrete signal is drawn as steps, its value holding until the next sample), ``title``,
    ``xlabel``, ``ylabel``, ``size`` (inches) and ``equal_axes``."""
    sources = sources or _Sources(results.plan)
    labels = spec.get("labels") or []
    colors = spec.get("colors") or []
    styles = spec.get("styles") or []
    scale = float(spec.get("scale", 1.0))
    xsig = spec.get("x")
    xs = xsig if isinstance(xsig, list) else [xsig] * len(spec["signals"])   # one x per signal, or shared
    units = set()
    lines = []
    for j, sig in enumerate(spec["signals"]):
        xj = xs[j] if j < len(xs) else None
        x = _component(results, xj) * float(spec.get("xscale", 1.0)) if xj else results.time
        y = np.asarray(_component(results, sig), dtype=float) * scale
        units.add(sources.unit(sig))
        if j < len(labels):
            name = str(labels[j])
        elif "_scope" in spec:
            name = _scope_legend(results, sources, spec["_scope"], sig)
        else:
            name = sources.legend(sig)
        common = {"x": np.asarray(x, dtype=float), "color": colors[j] if j < len(colors) else None,
                  "linestyle": styles[j] if j < len(styles) else None,
                  "steps": bool(not xj and sources.discrete(sig))}
        if y.ndim == 1:
            lines.append(dict(common, y=y, label=name))
        else:
            lines += [dict(common, y=y[:, c], label=_component_name(name, c)) for c in range(y.shape[1])]
    unit = next(iter(units)) if len(units) == 1 else ""
    return {"lines": lines, "title": spec.get("title", default_title),
            "xlabel": spec.get("xlabel", "time (s)" if not xsig else sources.legend(str(xs[0]))),
            "ylabel": spec.get("ylabel", unit if scale == 1.0 else ""), "size": tuple(spec.get("size", (8, 4.5))),
            "equal_axes": bool(spec.get("equal_axes"))}


def draw_figure(results, spec: dict, sources: _Sources | None = None, default_title: str = "plot",
                pyplot: bool = True):
    """One figure of a plot spec (see the module docstring); returns the matplotlib Figure: a pyplot figure
    (shown by the backend in use), or with ``pyplot=False`` one of its own for writing to a file."""
    fig_data = figure_lines(results, spec, sources, default_title)
    size = fig_data["size"]
    if pyplot:
        fig, ax = _pyplot().subplots(figsize=size)
    else:
        fig = file_figure(size, dpi=FILE_DPI)    # the text measured for the layout is the text drawn (cached)
        ax = fig.add_subplot()
    for line in fig_data["lines"]:
        kw = {}
        if line["color"] is not None:
            kw["color"] = line["color"]
        if line["linestyle"] is not None:
            kw["linestyle"] = line["linestyle"]
        if line["steps"]:
            kw["drawstyle"] = "steps-post"
        ax.plot(line["x"], line["y"], label=line["label"], **kw)
    ax.set_title(fig_data["title"])
    ax.set_xlabel(fig_data["xlabel"])
    if fig_data["ylabel"]:
        ax.set_ylabel(fig_data["ylabel"])
    if fig_data["equal_axes"]:
        ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    if pyplot:
        fig.tight_layout()
    else:       # the same layout, with no layout engine left on the figure: savefig then draws it once, not twice
        from matplotlib.layout_engine import TightLayoutEngine
        TightLayoutEngine(rect=None).execute(fig)       # rect=None: as Figure.tight_layout (one pass)
    return fig


def _component_name(name: str, c: int) -> str:
    """'plant.position (m)' -> 'plant.position[0] (m)'."""
    m = re.match(r"^(.*?)( \([^()]*\))?$", name)
    return f"{m.group(1)}[{c}]{m.group(2) or ''}"
