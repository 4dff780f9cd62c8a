"""Render a laid-out diagram (runner/drawing/layout.py's Picture) with matplotlib as PNG, SVG or PDF, and report the
geometry that was drawn (text extents, wires, blocks, in pixels of the PNG) so that tests can check it."""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

from .layout import Picture

FORMATS = (".png", ".svg", ".pdf")
MARGIN = 14.0
TITLE_H = 22.0
PNG_DPI = 150
EDGE = {"block": "#333333", "subsystem": "#4b3a8c", "frame": "#8a7cc0"}


@dataclass
class Drawn:
    """What was drawn, in pixels of the PNG (origin top-left): the picture's size, every text's extent,
    every wire's points and every block's rectangle."""

    width: float
    height: float
    texts: list[tuple[str, tuple[float, float, float, float]]] = field(default_factory=list)
    wires: list[list[tuple[float, float]]] = field(default_factory=list)
    blocks: list[tuple[str, tuple[float, float, float, float]]] = field(default_factory=list)
    inches: tuple[float, float] = (0.0, 0.0)
    font_scale: float = 1.0


@lru_cache(maxsize=4096)
def measure(text: str, size: float, bold: bool = False) -> tuple[float, float]:
    """Width and height of a text in points, as matplotlib's Agg renderer lays it out."""
    from matplotlib.font_manager import FontProperties
    r = _renderer()
    w, h, _d = r.get_text_width_height_descent(text, FontProperties(size=size, weight="bold" if bold else "normal"),
                                               ismath=False)
    return w / 10.0, max(h / 10.0, size)


@lru_cache(maxsize=1)
def _renderer():
    from matplotlib.backends.backend_agg import RendererAgg
    return RendererAgg(10, 10, 720)          # 10 pixels a point: sub-point precision


def file_figure(figsize):
    """A matplotlib Figure drawn by Agg, outside pyplot: writing it chooses no backend and changes none (the
    user's, in a notebook or a GUI, stays as it was), and no window opens."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    fig = Figure(figsize=figsize)
    FigureCanvasAgg(fig)
    return fig


def render(pic: Picture, title: str, out: Path, scale: float = 1.0) -> Drawn:
    """Draw ``pic`` (points) with a title into ``out`` (.png/.svg/.pdf), ``scale`` times its natural size."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Circle, FancyBboxPatch, Polygon, Rectangle

    width, height = pic.w + 2 * MARGIN, pic.h + 2 * MARGIN + TITLE_H
    fig = file_figure((width * scale / 72, height * scale / 72))
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_xlim(0, width)
    ax.set_ylim(height, 0)
    ax.set_axis_off()
    dx, dy = MARGIN, MARGIN + TITLE_H
    texts = [ax.text(width / 2, MARGIN + TITLE_H / 2 - 4, title, ha="center", va="center", fontsize=9 * scale,
                     weight="bold", color="#222222")]
    for b in sorted(pic.boxes, key=lambda b: b.kind != "frame"):
        x, y = b.x + dx, b.y + dy
        if b.kind == "frame":
            ax.add_patch(Rectangle((x, y), b.w, b.h, fc="#f8f6fd", ec=EDGE["frame"], lw=0.9 * scale, zorder=0))
        elif b.kind in ("port_in", "port_out"):
            ax.add_patch(Polygon([(x, y), (x + b.w, y + b.h / 2), (x, y + b.h)], closed=True, fc=b.fill,
                                 ec="none", zorder=3))
        else:
            ax.add_patch(FancyBboxPatch((x, y), b.w, b.h, boxstyle="round,pad=0,rounding_size=2.5", fc=b.fill,
                                        ec=EDGE.get(b.kind, "#333333"),
                                        lw=(1.4 if b.kind == "subsystem" else 0.8) * scale, zorder=2))
    for w in pic.wires:
        pts = [(x + dx, y + dy) for x, y in w]
        ax.add_line(Line2D([p[0] for p in pts], [p[1] for p in pts], color="#4a4a4a", lw=0.7 * scale,
                           solid_joinstyle="miter", zorder=1))
        (x0, y0), (x1, y1) = pts[-2], pts[-1]
        if x1 > x0 and abs(y1 - y0) < 1e-6:            # an arrowhead where the wire enters its port
            ax.add_patch(Polygon([(x1, y1), (x1 - 4, y1 - 2), (x1 - 4, y1 + 2)], closed=True, fc="#4a4a4a",
                                 ec="none", zorder=3))
    for x, y in pic.dots:
        ax.add_patch(Circle((x + dx, y + dy), 1.4, fc="#4a4a4a", ec="none", zorder=3))
    for lb in pic.labels:
        texts.append(ax.text(lb.x + dx, lb.y + dy, lb.text, ha=lb.ha, va="center_baseline",
                             fontsize=lb.size * scale, weight="bold" if lb.bold else "normal", color=lb.color,
                             zorder=4))
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=PNG_DPI)
    return _geometry(fig, ax, texts, pic, dx, dy, scale)


def _geometry(fig, ax, texts, pic: Picture, dx: float, dy: float, scale: float) -> Drawn:
    fig.set_dpi(PNG_DPI)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    H = fig.get_size_inches()[1] * PNG_DPI
    tr = ax.transData

    def px(x, y):
        X, Y = tr.transform((x, y))
        return float(X), float(H - Y)

    drawn = Drawn(width=fig.get_size_inches()[0] * PNG_DPI, height=H, inches=tuple(fig.get_size_inches()),
                  font_scale=scale)
    for t in texts:
        bb = t.get_window_extent(renderer)
        drawn.texts.append((t.get_text(), (bb.x0, H - bb.y1, bb.x1, H - bb.y0)))
    for w in pic.wires:
        drawn.wires.append([px(x + dx, y + dy) for x, y in w])
    for b in pic.boxes:
        if b.kind in ("block", "subsystem"):
            x0, y0 = px(b.x + dx, b.y + dy)
            x1, y1 = px(b.x + b.w + dx, b.y + b.h + dy)
            drawn.blocks.append((b.kind, (x0, y0, x1, y1)))
    return drawn
