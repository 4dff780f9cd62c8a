"""The SVG line plots of runner/results/svgplot.py, read back from the file with xml.etree: points where the
axes box and the 5 % margins put them (worked out here by hand), 1-2-5 ticks and their exact labels, the
legend's texts and corner, steps, gaps, per-column decimation, colours (checked against matplotlib's own
tables), dashes, equal axes, and a well-formed file that holds no 'nan'."""
from __future__ import annotations

import ast
import math
import re
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from quadflow.runner.results import svgplot
from quadflow.runner.results.svgplot import MINUS, nice_ticks, svg_figure, tick_labels

SVG = "{http://www.w3.org/2000/svg}"
LW = 1.5 * 110 / 72         # matplotlib's 1.5 pt line at 110 dpi, in px
ROUND = 0.06                # coordinates are written with one decimal


def line(x, y, label="", **kw):
    return {"x": np.asarray(x, float), "y": np.asarray(y, float), "label": label, **kw}


def draw(tmp_path, lines, **kw) -> ET.Element:
    path = svg_figure(tmp_path / "f.svg", lines, **kw)
    assert path == tmp_path / "f.svg"
    return ET.parse(path).getroot()


def of_class(root, cls):
    return [e for e in root.iter() if e.get("class") == cls]


def axes_box(root):
    (r,) = of_class(root, "qf-axes")
    return tuple(float(r.get(k)) for k in ("x", "y", "width", "height"))


def pieces(d: str) -> list[np.ndarray]:
    """The subpaths of path data 'Mx,y x,y ...Mx,y ...' as (n, 2) arrays."""
    return [np.array([[float(v) for v in p.split(",")] for p in sub.split()]) for sub in d.split("M") if sub]


def line_paths(root):
    return [pieces(e.get("d")) for e in of_class(root, "qf-line")]


def ticks(root, axis):
    """[(position in px, label)] of the x or y tick labels."""
    (g,) = of_class(root, f"qf-{axis}ticks")
    return [(float(t.get("x" if axis == "x" else "y")), t.text) for t in g]


def to_data(pts, box, xlim, ylim):
    """Pixels back to data through the axes box and the view limits."""
    bx, by, bw, bh = box
    x = xlim[0] + (pts[:, 0] - bx) / bw * (xlim[1] - xlim[0])
    y = ylim[1] - (pts[:, 1] - by) / bh * (ylim[1] - ylim[0])
    return np.column_stack([x, y])


# ------------------------------------------------------------------------------------------------ geometry


def test_y_equals_x_lies_on_the_axes_diagonal(tmp_path):
    root = draw(tmp_path, [line(np.arange(11), np.arange(11), "y = x")])
    bx, by, bw, bh = axes_box(root)
    (pts,), = line_paths(root)
    # data 0..10 with a 5 % margin: the view is -0.5..10.5 on both axes, 11 units
    v = np.arange(11)
    want = np.column_stack([bx + (v + 0.5) / 11 * bw, by + bh - (v + 0.5) / 11 * bh])
    assert pts.shape == (11, 2)
    assert np.abs(pts - want).max() <= ROUND            # one decimal written
    # on the box's diagonal: from (bx, by+bh) to (bx+bw, by), 0.5/11 of the way in at each end
    t = (pts[:, 0] - bx) / bw
    assert np.abs(pts[:, 1] - (by + bh - t * bh)).max() <= 0.1


def test_viewbox_is_size_times_dpi_and_the_file_is_well_formed(tmp_path):
    root = draw(tmp_path, [line([0, 1], [0, 1], "a")], size=(5, 3), dpi=100)
    assert root.tag == SVG + "svg" and root.get("version") == "1.1"
    assert root.get("viewBox") == "0 0 500 300"
    bg = root.find(SVG + "rect")
    assert bg.get("fill") == "#ffffff" and (bg.get("width"), bg.get("height")) == ("500", "300")
    assert draw(tmp_path, [line([0, 1], [0, 1])]).get("viewBox") == "0 0 880 495"


def test_the_axes_box_leaves_room_for_the_texts_and_fits_the_figure(tmp_path):
    root = draw(tmp_path, [line([0, 62], [-3, 3], "a")], title="T", xlabel="time (s)", ylabel="m")
    bx, by, bw, bh = axes_box(root)
    assert 40 < bx and 30 < by and bx + bw < 880 and by + bh < 495 - 40
    (title,) = of_class(root, "qf-title")
    (xl,) = of_class(root, "qf-xlabel")
    (yl,) = of_class(root, "qf-ylabel")
    assert (title.text, xl.text, yl.text) == ("T", "time (s)", "m")
    assert float(title.get("y")) < by and float(xl.get("y")) > by + bh and float(yl.get("x")) < bx
    assert "rotate(-90" in yl.get("transform")


# ------------------------------------------------------------------------------------------------ ticks


@pytest.mark.parametrize("lo, hi, labels, offset", [
    (0, 1, ["0.0", "0.2", "0.4", "0.6", "0.8", "1.0"], ""),
    (0, 62, ["0", "10", "20", "30", "40", "50", "60"], ""),
    (0, 10, ["0", "2", "4", "6", "8", "10"], ""),
    (0, 5e-6, ["0", "1", "2", "3", "4", "5"], "1e−6"),
    (0, 2e-5, ["0.0", "0.5", "1.0", "1.5", "2.0"], "1e−5"),
    (0, 1e-3, ["0.0000", "0.0002", "0.0004", "0.0006", "0.0008", "0.0010"], ""),
    (-3, -1, ["−3.0", "−2.5", "−2.0", "−1.5", "−1.0"], ""),
    (-0.5, 0.5, ["−0.4", "−0.2", "0.0", "0.2", "0.4"], ""),
    (-250, 100, ["−250", "−200", "−150", "−100", "−50", "0", "50", "100"], ""),
    (0, 1e7, ["0.0", "0.2", "0.4", "0.6", "0.8", "1.0"], "1e7"),
    (1e6, 1e6 + 5, ["0", "1", "2", "3", "4", "5"], "+1e6"),
    (1, 1, ["0.96", "0.98", "1.00", "1.02", "1.04"], ""),           # a constant: 1 +- 5 %, then the margin
    (0, 0, ["−0.04", "−0.02", "0.00", "0.02", "0.04"], ""),
    # view 5.1..24.9: steps of 2 give 10 ticks, of 5 only 3: steps of 2.5
    (6, 24, ["7.5", "10.0", "12.5", "15.0", "17.5", "20.0", "22.5"], ""),
])
def test_tick_labels_of_a_data_range(tmp_path, lo, hi, labels, offset):
    root = draw(tmp_path, [line([0, 1], [lo, hi], "a")])
    assert [s for _, s in ticks(root, "y")] == labels
    offs = of_class(root, "qf-yoffset")
    assert (offs[0].text if offs else "") == offset
    # the same range along x
    root = draw(tmp_path, [line([lo, hi], [0, 1], "a")])
    assert [s for _, s in ticks(root, "x")] == labels
    offs = of_class(root, "qf-xoffset")
    assert (offs[0].text if offs else "") == offset


def test_tick_positions_follow_the_view(tmp_path):
    root = draw(tmp_path, [line(np.arange(11), np.arange(11))])
    bx, by, bw, bh = axes_box(root)
    for px, s in ticks(root, "x"):
        assert abs(px - (bx + (float(s) + 0.5) / 11 * bw)) <= 0.006
    for py, s in ticks(root, "y"):          # a label's y is its baseline: 0.36 em below the tick
        assert abs(py - 0.36 * 10 * 110 / 72 - (by + bh - (float(s) + 0.5) / 11 * bh)) <= 0.011


def _value(label: str, offset_text: str) -> float:
    """A tick's value from its label and the axis' offset text ('1e-6', '+1e6', '1e-6 +1e6')."""
    scale, shift = 1.0, 0.0
    for part in offset_text.replace(MINUS, "-").split():
        if part[0] in "+-":
            shift = float(part)
        else:
            scale = float(part)
    return float(label.replace(MINUS, "-")) * scale + shift


@pytest.mark.parametrize("seed", range(6))
def test_ticks_are_4_to_9_nice_numbers_covering_the_view(seed):
    rng = np.random.default_rng(seed)
    for _ in range(300):
        mag = 10.0 ** rng.uniform(-9, 9)
        lo = rng.uniform(-1, 1) * mag * rng.choice([1, 1e3])
        hi = lo + mag * rng.uniform(0.05, 1)
        ns, q = nice_ticks(lo, hi)
        assert 4 <= len(ns) <= 9, (lo, hi, ns)
        steps = set(np.diff(ns))
        assert len(steps) == 1 and steps.pop() in (1, 2, 5, 25), (lo, hi, ns)
        step = (ns[1] - ns[0]) * 10.0 ** q
        vals = [n * 10.0 ** q for n in ns]
        tol = 1e-9 * max(abs(lo), abs(hi))
        assert lo - tol <= vals[0] < lo + step and hi - step < vals[-1] <= hi + tol, (lo, hi, vals)
        labels, offset = tick_labels(ns, q)
        assert len(set(labels)) == len(labels)
        for label, v in zip(labels, vals):
            assert len(label) <= 10, (label, lo, hi)         # no float noise: 0.1, not 0.1000000000001
            assert math.isclose(_value(label, offset), v, rel_tol=1e-9, abs_tol=step * 1e-6), (label, offset, v)


# ------------------------------------------------------------------------------------------------ legend


def test_legend_texts_are_the_labels_in_order_escaped(tmp_path):
    labels = ['<a & b>', 'say "hi" \'now\'', "temp (°C)", "all gaps", "plant.position[0] (m)"]
    lines = [line([0, 1], [0, 1], labels[0]), line([0, 1], [1, 0], labels[1]), line([0, 1], [2, 3], labels[2]),
             line([0, 1], [np.nan, np.nan], labels[3]), line([0, 1], [3, 3], labels[4])]
    root = draw(tmp_path, lines)
    (legend,) = of_class(root, "qf-legend")
    assert [t.text for t in legend.iter(SVG + "text")] == labels
    raw = (tmp_path / "f.svg").read_text(encoding="utf-8")
    assert "&lt;a &amp; b&gt;" in raw and "°C" in raw
    assert len(of_class(root, "qf-line")) == 4           # the line with no finite point draws nothing
    # each sample has its line's colour: the tab10 cycle
    samples = [p.get("stroke") for p in legend.iter(SVG + "path")]
    assert samples == ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd"]


def test_unnamed_lines_stay_out_of_the_legend(tmp_path):
    root = draw(tmp_path, [line([0, 1], [0, 1], ""), line([0, 1], [1, 0], "_hidden"), line([0, 1], [1, 1], "b")])
    (legend,) = of_class(root, "qf-legend")
    assert [t.text for t in legend.iter(SVG + "text")] == ["b"]
    assert not of_class(draw(tmp_path, [line([0, 1], [0, 1])]), "qf-legend")


def _legend_rect(root):
    (legend,) = of_class(root, "qf-legend")
    r = legend.find(SVG + "rect")
    return legend.get("data-corner"), [float(r.get(k)) for k in ("x", "y", "width", "height")]


@pytest.mark.parametrize("lines, corner", [
    ([line([0, 10], [0, 10], "y = x")], "upper left"),           # crosses the upper right and lower left
    ([line([0, 10], [10, 0], "y = -x")], "upper right"),         # the upper left and lower right
    # along the top, and along the bottom's left half: the lower right is the free one
    ([line([0, 10], [9, 9], "top"), line([0, 5], [5, 5], "low")], "lower right"),
])
def test_the_legend_sits_in_a_corner_the_data_leaves_free(tmp_path, lines, corner):
    root = draw(tmp_path, lines)
    got, (x, y, w, h) = _legend_rect(root)
    bx, by, bw, bh = axes_box(root)
    assert got == corner
    assert (x < bx + bw / 2) == ("left" in corner) and (y < by + bh / 2) == ("upper" in corner)
    assert bx < x and x + w < bx + bw and by < y and y + h < by + bh


# ------------------------------------------------------------------------------------------------ shapes


def test_steps_draw_horizontal_then_vertical(tmp_path):
    root = draw(tmp_path, [line([0, 1, 2, 3], [0, 1, 0, 2], "held", steps=True)])
    (pts,), = line_paths(root)
    # view: x -0.15..3.15, y -0.1..2.1
    got = to_data(pts, axes_box(root), (-0.15, 3.15), (-0.1, 2.1))
    want = [(0, 0), (1, 0), (1, 1), (2, 1), (2, 0), (3, 0), (3, 2)]
    assert np.abs(got - np.array(want, float)).max() < 0.01
    seg = np.diff(pts, axis=0)
    assert np.all(seg[0::2, 1] == 0) and np.all(seg[1::2, 0] == 0)       # horizontal, then vertical


def test_non_finite_values_break_the_line(tmp_path):
    y = [0, 1, np.nan, 3, 4, np.inf, -np.inf, 7, 8, np.nan]
    root = draw(tmp_path, [line(np.arange(10), y, "gappy")])
    (subs,) = line_paths(root)
    # view: x -0.4..8.4 (x = 9 has no y), y -0.4..8.4
    got = [to_data(p, axes_box(root), (-0.4, 8.4), (-0.4, 8.4)) for p in subs]
    assert [np.round(g).tolist() for g in got] == [[[0, 0], [1, 1]], [[3, 3], [4, 4]], [[7, 7], [8, 8]]]
    raw = (tmp_path / "f.svg").read_text()
    assert "nan" not in raw.lower() and "inf" not in raw.lower()


def test_a_steps_line_with_a_gap_holds_until_the_gap(tmp_path):
    root = draw(tmp_path, [line([0, 1, 2, 3], [0, 1, np.nan, 2], "s", steps=True)])
    (subs,) = line_paths(root)
    got = [np.round(to_data(p, axes_box(root), (-0.15, 3.15), (-0.1, 2.1)), 2).tolist() for p in subs]
    assert got == [[[0, 0], [1, 0], [1, 1], [2, 1]], [[3, 2]]]


def test_no_data_gives_a_valid_empty_axes(tmp_path):
    for lines in ([], [line([], [], "empty")], [line([0, 1], [np.nan, np.nan], "nothing")]):
        root = draw(tmp_path, lines, title="empty")
        assert axes_box(root)[2] > 100
        assert not of_class(root, "qf-line")
        assert [s for _, s in ticks(root, "x")] == ["0.0", "0.2", "0.4", "0.6", "0.8", "1.0"]
        assert [s for _, s in ticks(root, "y")] == ["0.0", "0.2", "0.4", "0.6", "0.8", "1.0"]


def test_texts_are_escaped_and_stay_well_formed(tmp_path):
    root = draw(tmp_path, [line([0, 1], [0, 1], "x\x01 < y")], title='a & "b" <c>', xlabel="t > 0 & °",
                ylabel="'q'")
    (title,) = of_class(root, "qf-title")
    assert title.text == 'a & "b" <c>'
    assert of_class(root, "qf-xlabel")[0].text == "t > 0 & °" and of_class(root, "qf-ylabel")[0].text == "'q'"
    assert [t.text for t in of_class(root, "qf-legend")[0].iter(SVG + "text")] == ["x < y"]   # \x01: not XML


def test_x_and_y_of_different_lengths_are_refused(tmp_path):
    with pytest.raises(ValueError, match="'bad'"):
        svg_figure(tmp_path / "f.svg", [line([0, 1, 2], [0, 1], "bad")])


# ------------------------------------------------------------------------------------------------ large data


def _columns(root, x, y, xlim, ylim):
    """The hand mapping of every sample to its pixel column and row."""
    bx, by, bw, bh = axes_box(root)
    px = bx + (x - xlim[0]) / (xlim[1] - xlim[0]) * bw
    py = by + (ylim[1] - y) / (ylim[1] - ylim[0]) * bh
    return np.floor(px - bx).astype(int), px, py


def test_a_one_sample_spike_in_100000_stays_in_the_path(tmp_path):
    n = 100_000
    x = np.linspace(0, 100, n)
    y = np.zeros(n)
    y[54_321], y[77_777] = 1.0, -1.0
    root = draw(tmp_path, [line(x, y, "spiky")])
    (pts,), = line_paths(root)
    assert len(pts) < 4 * 880 and len(pts) < n / 20
    bx, by, bw, bh = axes_box(root)
    # view: x -5..105, y -1.1..1.1
    top, bottom = by + bh * 0.1 / 2.2, by + bh * 2.1 / 2.2
    up = pts[np.argmin(pts[:, 1])]
    down = pts[np.argmax(pts[:, 1])]
    assert abs(up[1] - top) <= ROUND and abs(down[1] - bottom) <= ROUND
    assert abs(up[0] - (bx + (x[54_321] + 5) / 110 * bw)) <= ROUND
    assert abs(down[0] - (bx + (x[77_777] + 5) / 110 * bw)) <= ROUND
    # the spike rises and falls within its column: zero on both sides of it
    i = int(np.argmin(pts[:, 1]))
    assert abs(pts[i - 1, 1] - (by + bh / 2)) <= ROUND and abs(pts[i + 1, 1] - (by + bh / 2)) <= ROUND


def test_decimation_keeps_each_columns_min_and_max_in_order(tmp_path):
    n = 70_000
    rng = np.random.default_rng(7)
    x = np.sort(rng.uniform(0, 1, n))
    x[0], x[-1] = 0.0, 1.0
    y = np.cumsum(rng.standard_normal(n))
    root = draw(tmp_path, [line(x, y, "walk")])
    (pts,), = line_paths(root)
    ylim = (y.min() - 0.05 * np.ptp(y), y.max() + 0.05 * np.ptp(y))
    col, px, py = _columns(root, x, y, (-0.05, 1.05), ylim)
    assert len(pts) <= 4 * (col.max() + 1)
    assert np.all(np.diff(pts[:, 0]) >= 0)                 # in order along x
    bx = axes_box(root)[0]
    for c in np.unique(col):
        # the samples well inside the column (the box is written rounded to 0.01 px) span no more than the
        # path's points in it do
        inside = (col == c) & (px - bx > c + 0.02) & (px - bx < c + 0.98)
        mine = pts[(pts[:, 0] - bx > c - 0.1) & (pts[:, 0] - bx < c + 1.1), 1]
        if inside.any():
            assert mine.min() <= py[inside].min() + ROUND and mine.max() >= py[inside].max() - ROUND, c
    # the first and last samples are kept
    assert np.abs(pts[0] - [px[0], py[0]]).max() <= ROUND and np.abs(pts[-1] - [px[-1], py[-1]]).max() <= ROUND


def test_a_long_steps_line_stays_horizontal_and_vertical_and_keeps_its_extremes(tmp_path):
    n = 100_000
    rng = np.random.default_rng(5)
    x = np.arange(n) * 1e-3
    y = np.repeat(rng.integers(-20, 20, n // 50), 50).astype(float)       # a value held for 50 samples
    y[61_234] = 40.0                                                        # held for one sample only
    root = draw(tmp_path, [line(x, y, "held", steps=True)])
    (pts,), = line_paths(root)
    assert len(pts) < 8 * 880
    seg = np.diff(pts, axis=0)
    assert np.all((seg[:, 0] == 0) | (seg[:, 1] == 0))
    bx, by, bw, bh = axes_box(root)
    # view: y -20..40 widened by 3 each side
    assert abs(pts[:, 1].min() - (by + bh * 3 / 66)) <= ROUND
    assert abs(pts[:, 1].max() - (by + bh * 63 / 66)) <= ROUND


def test_a_path_that_turns_back_is_thinned_within_a_pixel(tmp_path):
    th = np.linspace(0, 2 * np.pi, 100_000)
    root = draw(tmp_path, [line(np.cos(th), np.sin(th), "circle")], equal_axes=True)
    (pts,), = line_paths(root)
    assert 100 < len(pts) < 20_000
    bx, by, bw, bh = axes_box(root)
    cx, cy = bx + bw / 2, by + bh / 2
    r = np.hypot(pts[:, 0] - cx, pts[:, 1] - cy)
    # the radius: 1 unit, whose pixels the y view (-1.1..1.1) gives
    assert np.abs(r - bh / 2.2).max() < 1.0


def test_the_flagship_size_figure_is_small(tmp_path):
    t = np.linspace(0, 62, 62_000)
    rng = np.random.default_rng(3)
    lines = [line(t, np.sin(t * (k + 1) / 5) + 0.05 * rng.standard_normal(t.size), f"s{k}", steps=k == 2)
             for k in range(5)]
    path = svg_figure(tmp_path / "big.svg", lines, title="flight", xlabel="time (s)", ylabel="m")
    assert path.stat().st_size < 200_000
    ET.parse(path)


# ------------------------------------------------------------------------------------------------ colours


def _stroke(tmp_path, color):
    root = draw(tmp_path, [line([0, 1], [0, 1], "c", color=color)])
    (p,) = of_class(root, "qf-line")
    return p.get("stroke"), p.get("stroke-opacity")


@pytest.mark.parametrize("color, want", [
    ("C0", "#1f77b4"), ("C1", "#ff7f0e"), ("C9", "#17becf"), ("tab:blue", "#1f77b4"), ("tab:olive", "#bcbd22"),
    ("tab:gray", "#7f7f7f"), ("b", "#0000ff"), ("g", "#008000"), ("r", "#ff0000"),
    ("c", "#00bfbf"), ("m", "#bf00bf"), ("y", "#bfbf00"), ("k", "#000000"), ("w", "#ffffff"),
    ("#abc", "#aabbcc"), ("#A1B2C3", "#a1b2c3"), ("red", "#ff0000"), ("rebeccapurple", "#663399"),
    ("DarkSlateGray", "#2f4f4f"), ("lightgoldenrodyellow", "#fafad2"), ("0.5", "#808080"),
])
def test_colour_forms(tmp_path, color, want):
    assert _stroke(tmp_path, color) == (want, None)


def test_colours_with_alpha(tmp_path):
    assert _stroke(tmp_path, "#ff000080") == ("#ff0000", "0.502")
    assert _stroke(tmp_path, "#f008") == ("#ff0000", "0.533")


def test_every_named_colour_matches_matplotlibs_tables():
    from matplotlib import colors as mc
    names = {**mc.CSS4_COLORS, **mc.TABLEAU_COLORS, **{k: mc.to_hex(v) for k, v in mc.BASE_COLORS.items()},
             **{f"C{i}": mc.to_hex(f"C{i}") for i in range(10)}}
    assert len(names) == 148 + 10 + 8 + 10
    wrong = {k: (svgplot.parse_color(k)[0], v.lower()) for k, v in names.items()
             if svgplot.parse_color(k)[0] != v.lower()}
    assert not wrong


def test_lines_without_a_colour_take_the_tab10_cycle_in_order(tmp_path):
    lines = [line([0, 1], [i, i + 1], f"l{i}", color="k" if i == 1 else None) for i in range(12)]
    root = draw(tmp_path, lines)
    got = [p.get("stroke") for p in of_class(root, "qf-line")]
    tab10 = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22",
             "#17becf"]
    # an explicit colour does not advance the cycle (as matplotlib's), which wraps after ten
    assert got == [tab10[0], "#000000"] + tab10[1:] + [tab10[0]]


@pytest.mark.parametrize("bad", ["notacolor", "C10", "#12", "#ggg", "tab:nothing", "xkcd:sky blue", "1.5", ""])
def test_an_unknown_colour_is_refused_by_name(tmp_path, bad):
    with pytest.raises(ValueError) as err:
        svg_figure(tmp_path / "f.svg", [line([0, 1], [0, 1], "x", color=bad)])
    msg = str(err.value)
    assert repr(bad) in msg and "'C0'" in msg and "#rrggbb" in msg and "CSS" in msg
    assert not (tmp_path / "f.svg").exists()


# ------------------------------------------------------------------------------------------------ dashes


@pytest.mark.parametrize("style, pattern", [
    (None, None), ("-", None), ("solid", None),
    ("--", (3.7, 1.6)), ("dashed", (3.7, 1.6)), (":", (1.0, 1.65)), ("dotted", (1.0, 1.65)),
    ("-.", (6.4, 1.6, 1.0, 1.6)), ("dashdot", (6.4, 1.6, 1.0, 1.6)),
])
def test_line_styles_are_matplotlibs_dashes_scaled_by_the_line_width(tmp_path, style, pattern):
    root = draw(tmp_path, [line([0, 1], [0, 1], "s", linestyle=style)])
    (p,) = of_class(root, "qf-line")
    dash = p.get("stroke-dasharray")
    if pattern is None:
        assert dash is None
    else:
        assert [float(v) for v in dash.split(",")] == pytest.approx([v * LW for v in pattern], abs=0.006)
    (sample,) = [e for e in of_class(root, "qf-legend")[0].iter(SVG + "path")]
    assert sample.get("stroke-dasharray") == dash


@pytest.mark.parametrize("bad", ["dashdotdot", "o", "--.", 3])
def test_an_unknown_line_style_is_refused_by_name(tmp_path, bad):
    with pytest.raises(ValueError, match=re.escape(repr(bad))) as err:
        svg_figure(tmp_path / "f.svg", [line([0, 1], [0, 1], "x", linestyle=bad)])
    assert "'--'" in str(err.value)


# ------------------------------------------------------------------------------------------------ equal axes


def _scale(root, axis):
    """Pixels per unit along an axis, from two tick labels' positions and values."""
    (p0, s0), (p1, s1) = ticks(root, axis)[:2]
    return abs(p1 - p0) / abs(float(s1.replace(MINUS, "-")) - float(s0.replace(MINUS, "-")))


@pytest.mark.parametrize("x, y, size", [([0, 10], [0, 1], (8, 4.5)), ([0, 1], [0, 10], (8, 4.5)),
                                        ([0, 3], [0, 2], (4, 6))])
def test_equal_axes_give_one_scale(tmp_path, x, y, size):
    root = draw(tmp_path, [line(x, y, "a")], equal_axes=True, size=size)
    sx, sy = _scale(root, "x"), _scale(root, "y")
    assert sx == pytest.approx(sy, rel=2e-3)
    plain = draw(tmp_path, [line(x, y, "a")], size=size)
    assert _scale(plain, "x") != pytest.approx(_scale(plain, "y"), rel=0.05)
    # the line still spans its data: (x0, y0) to (x1, y1) is as long in px along each axis as its units say
    (pts,), = line_paths(root)
    assert abs(pts[1, 0] - pts[0, 0]) == pytest.approx((x[1] - x[0]) * sx, abs=0.2)
    assert abs(pts[1, 1] - pts[0, 1]) == pytest.approx((y[1] - y[0]) * sy, abs=0.2)


# ------------------------------------------------------------------------------------------------ imports


def test_the_writer_needs_only_numpy_and_the_standard_library():
    src = Path(svgplot.__file__).read_text()
    tops = set()
    for node in ast.walk(ast.parse(src)):
        if isinstance(node, ast.Import):
            tops |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and not node.level:
            tops.add(node.module.split(".")[0])
    assert tops - set(sys.stdlib_module_names) == {"numpy"}
    code = ("import sys, numpy as np; from quadflow.runner.results.svgplot import svg_figure; "
            "svg_figure(sys.argv[1], [{'x': np.arange(3.0), 'y': np.arange(3.0), 'label': 'a'}]); "
            "assert 'matplotlib' not in sys.modules")
    with tempfile.TemporaryDirectory() as d:
        subprocess.run([sys.executable, "-c", code, str(Path(d) / "a.svg")], check=True)


def test_the_same_figure_is_the_same_bytes_in_any_folder(tmp_path):
    # a run's results are reproducible: nothing of the output path (e.g. a temporary folder) enters the file
    x = np.linspace(0.0, 3.0, 500)
    lines = [{"x": x, "y": np.sin(x), "label": "sin"}, {"x": x, "y": np.cos(x), "label": "cos", "steps": True}]
    (tmp_path / "a").mkdir()
    a = svg_figure(tmp_path / "a" / "fig.svg", lines, title="t")
    b = svg_figure(tmp_path / "other.svg", lines, title="t")
    assert a.read_bytes() == b.read_bytes()
