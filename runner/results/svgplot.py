"""Line plots written as standalone SVG 1.1 without matplotlib: ``svg_figure``.

The figure looks like a plain matplotlib line plot (white background, an axes box, 1-2-5 ticks, a light grid,
tick labels, title, axis labels, a legend in the corner the data crosses least), at a fraction of the cost:
no import beyond numpy, and long lines decimated per pixel column (the min and max of each column, in order,
so every extreme stays visible). Lengths are in pixels of the viewBox (``size`` in inches times ``dpi``); font
sizes and line widths follow matplotlib's defaults in points (1 pt = dpi/72 px)."""
from __future__ import annotations

import math
import re
import zlib
from pathlib import Path

import numpy as np

TAB10 = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd",
         "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf")
_TAB_NAMES = ("blue", "orange", "green", "red", "purple", "brown", "pink", "gray", "olive", "cyan")
_BASE = {"b": "#0000ff", "g": "#008000", "r": "#ff0000", "c": "#00bfbf", "m": "#bf00bf", "y": "#bfbf00",
         "k": "#000000", "w": "#ffffff"}
# the 148 CSS (matplotlib CSS4) colour names
_CSS = dict(zip(*[iter("""
aliceblue f0f8ff antiquewhite faebd7 aqua 00ffff aquamarine 7fffd4 azure f0ffff beige f5f5dc bisque ffe4c4
black 000000 blanchedalmond ffebcd blue 0000ff blueviolet 8a2be2 brown a52a2a burlywood deb887 cadetblue 5f9ea0
chartreuse 7fff00 chocolate d2691e coral ff7f50 cornflowerblue 6495ed cornsilk fff8dc crimson dc143c cyan 00ffff
darkblue 00008b darkcyan 008b8b darkgoldenrod b8860b darkgray a9a9a9 darkgreen 006400 darkgrey a9a9a9
darkkhaki bdb76b darkmagenta 8b008b darkolivegreen 556b2f darkorange ff8c00 darkorchid 9932cc darkred 8b0000
darksalmon e9967a darkseagreen 8fbc8f darkslateblue 483d8b darkslategray 2f4f4f darkslategrey 2f4f4f
darkturquoise 00ced1 darkviolet 9400d3 deeppink ff1493 deepskyblue 00bfff dimgray 696969 dimgrey 696969
dodgerblue 1e90ff firebrick b22222 floralwhite fffaf0 forestgreen 228b22 fuchsia ff00ff gainsboro dcdcdc
ghostwhite f8f8ff gold ffd700 goldenrod daa520 gray 808080 green 008000 greenyellow adff2f grey 808080
honeydew f0fff0 hotpink ff69b4 indianred cd5c5c indigo 4b0082 ivory fffff0 khaki f0e68c lavender e6e6fa
lavenderblush fff0f5 lawngreen 7cfc00 lemonchiffon fffacd lightblue add8e6 lightcoral f08080 lightcyan e0ffff
lightgoldenrodyellow fafad2 lightgray d3d3d3 lightgreen 90ee90 lightgrey d3d3d3 lightpink ffb6c1
lightsalmon ffa07a lightseagreen 20b2aa lightskyblue 87cefa lightslategray 778899 lightslategrey 778899
lightsteelblue b0c4de lightyellow ffffe0 lime 00ff00 limegreen 32cd32 linen faf0e6 magenta ff00ff maroon 800000
mediumaquamarine 66cdaa mediumblue 0000cd mediumorchid ba55d3 mediumpurple 9370db mediumseagreen 3cb371
mediumslateblue 7b68ee mediumspringgreen 00fa9a mediumturquoise 48d1cc mediumvioletred c71585
midnightblue 191970 mintcream f5fffa mistyrose ffe4e1 moccasin ffe4b5 navajowhite ffdead navy 000080
oldlace fdf5e6 olive 808000 olivedrab 6b8e23 orange ffa500 orangered ff4500 orchid da70d6 palegoldenrod eee8aa
palegreen 98fb98 paleturquoise afeeee palevioletred db7093 papayawhip ffefd5 peachpuff ffdab9 peru cd853f
pink ffc0cb plum dda0dd powderblue b0e0e6 purple 800080 rebeccapurple 663399 red ff0000 rosybrown bc8f8f
royalblue 4169e1 saddlebrown 8b4513 salmon fa8072 sandybrown f4a460 seagreen 2e8b57 seashell fff5ee
sienna a0522d silver c0c0c0 skyblue 87ceeb slateblue 6a5acd slategray 708090 slategrey 708090 snow fffafa
springgreen 00ff7f steelblue 4682b4 tan d2b48c teal 008080 thistle d8bfd8 tomato ff6347 turquoise 40e0d0
violet ee82ee wheat f5deb3 white ffffff whitesmoke f5f5f5 yellow ffff00 yellowgreen 9acd32
""".split())] * 2))
_COLOR_FORMS = ("'C0'..'C9', 'tab:blue' ... 'tab:cyan', one of the letters b g r c m y k w, '#rgb', '#rrggbb' "
                "(or with alpha '#rgba', '#rrggbbaa'), a grey level '0'..'1', a CSS colour name, or None")

# matplotlib's dash patterns, in line widths (lines.*_pattern, scaled by the line width)
_DASHES = {"-": None, "solid": None, "--": (3.7, 1.6), "dashed": (3.7, 1.6), ":": (1.0, 1.65),
           "dotted": (1.0, 1.65), "-.": (6.4, 1.6, 1.0, 1.6), "dashdot": (6.4, 1.6, 1.0, 1.6)}

MINUS = "\u2212"          # matplotlib's tick labels use the typographic minus
FONT = "DejaVu Sans, Bitstream Vera Sans, Arial, Helvetica, sans-serif"
_HUGE = 1e300             # larger magnitudes break the line (the limits' arithmetic would overflow)


def parse_color(color) -> tuple[str, float]:
    """('#rrggbb', alpha) of a matplotlib-style colour; ValueError naming the colour and the accepted forms."""
    if isinstance(color, (tuple, list)) and len(color) in (3, 4) and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and 0 <= v <= 1 for v in color):
        r, g, b = (round(float(v) * 255) for v in color[:3])
        return f"#{r:02x}{g:02x}{b:02x}", float(color[3]) if len(color) == 4 else 1.0
    if isinstance(color, str):
        c = color.strip()
        low = c.lower()
        if re.fullmatch(r"C\d", c):
            return TAB10[int(c[1])], 1.0
        if low.startswith("tab:") and low[4:] in _TAB_NAMES:
            return TAB10[_TAB_NAMES.index(low[4:])], 1.0
        if c in _BASE:
            return _BASE[c], 1.0
        if low in _CSS:
            return "#" + _CSS[low], 1.0
        if re.fullmatch(r"#[0-9a-fA-F]{3,4}", c):
            rgb = "#" + "".join(ch * 2 for ch in low[1:4])
            return rgb, (int(low[4] * 2, 16) / 255 if len(c) == 5 else 1.0)
        if re.fullmatch(r"#[0-9a-fA-F]{6}([0-9a-fA-F]{2})?", c):
            return low[:7], (int(low[7:9], 16) / 255 if len(c) == 9 else 1.0)
        if re.fullmatch(r"\d*\.?\d+", c) and 0.0 <= float(c) <= 1.0:
            v = round(float(c) * 255)
            return f"#{v:02x}{v:02x}{v:02x}", 1.0
    raise ValueError(f"unknown colour {color!r}: a colour is {_COLOR_FORMS}")


def dash_array(linestyle, linewidth: float) -> str | None:
    """The stroke-dasharray of a matplotlib line style at ``linewidth`` px (None: solid); ValueError if unknown."""
    key = "-" if linestyle is None else linestyle
    if not isinstance(key, str) or key not in _DASHES:
        raise ValueError(f"unknown line style {linestyle!r}: a line style is one of "
                         f"{', '.join(repr(k) for k in _DASHES)} or None")
    pattern = _DASHES[key]
    return None if pattern is None else ",".join(_n(v * linewidth) for v in pattern)


# ---------------------------------------------------------------------------------------------------- ticks


def limits(lo: float | None, hi: float | None) -> tuple[float, float]:
    """View limits of data spanning [lo, hi] (None: no data): a 5 % margin each side as matplotlib's, a constant
    widened by 5 % of its value first (0.05 about zero), no data (0, 1)."""
    if lo is None:
        return 0.0, 1.0
    if hi - lo <= 1e-12 * max(abs(lo), abs(hi)):
        c = 0.5 * (lo + hi)
        d = 0.05 * abs(c) if c != 0 else 0.05
        lo, hi = c - d, c + d
    m = 0.05 * (hi - lo)
    return lo - m, hi + m


def _pow10(n: int, q: int) -> float:
    """n * 10**q as the nearest float (division for q < 0: 3/10 is 0.3, 3*0.1 is not)."""
    return n * 10.0 ** q if q >= 0 else n / 10.0 ** -q


def nice_ticks(lo: float, hi: float) -> tuple[list[int], int]:
    """The ticks inside [lo, hi] as (integers N, exponent q): tick values N * 10**q, spaced by the smallest
    1, 2 or 5 x 10^k that leaves at most 9 ticks; 2.5 x 10^k where that leaves fewer than 4 (it can leave 3)."""
    span = hi - lo
    k0 = math.floor(math.log10(span / 9))

    def ticks(s: int, q: int):
        step = _pow10(s, q)
        return math.ceil(lo / step - 1e-9), math.floor(hi / step + 1e-9), s, q

    for k in range(k0 - 1, k0 + 3):
        for s in (1, 2, 5):
            i0, i1, s, q = ticks(s, k)
            if i1 - i0 + 1 <= 9:
                if i1 - i0 + 1 < 4 and s == 5:
                    i0, i1, s, q = ticks(25, k - 1)
                return [i * s for i in range(i0, i1 + 1)], q
    raise AssertionError("not reached: 10^(k0+2) > span / 0.09 leaves at most 1 tick")


def _decimal(n: int, p: int) -> str:
    """n * 10**p written exactly, with max(0, -p) decimals."""
    if p >= 0:
        return str(n * 10 ** p)
    digits = str(abs(n)).rjust(-p + 1, "0")
    return ("-" if n < 0 else "") + digits[:p] + "." + digits[p:]


def _sci(n: int, q: int) -> str:
    """n * 10**q in scientific notation with the digits n has, e.g. 1e6, 1.25e-7."""
    digits = str(abs(n)).rstrip("0") or "0"
    exp = len(str(abs(n))) - 1 + q
    mant = digits[0] + ("." + digits[1:] if len(digits) > 1 else "")
    return ("-" if n < 0 else "") + f"{mant}e{exp}"


def tick_labels(ns: list[int], q: int) -> tuple[list[str], str]:
    """(the labels of ticks N * 10**q, the axis' offset text). Labels share one number of decimals; an offset is
    subtracted when the ticks would need 6 or more digits each (1000000.5 ... -> 0.5 ... with '+1e6'), and a
    common power of ten is factored out when the labels' magnitude is below 1e-3 or at least 1e6 ('1e-6')."""
    if not ns:
        return [], ""
    offset = 0
    if max(abs(n) for n in ns) >= 10 ** 5:        # at most 9 ticks: they then all have one sign
        p = 10 ** len(str(ns[-1] - ns[0]))          # the least power of ten above the ticks' span
        offset = (ns[0] // p) * p
    rel = [n - offset for n in ns]
    big = max(abs(n) for n in rel)
    e = 0
    if big:
        oom = len(str(big)) - 1 + q
        if oom < -3 or oom >= 6:
            e = oom
    labels = [_decimal(n, q - e) for n in rel]
    labels = [MINUS + s[1:] if s.startswith("-") else s for s in labels]
    text = (f"1e{e}" if e else "") + ((" +" if offset > 0 else " ") + _sci(offset, q) if offset else "")
    return labels, text.strip().replace("-", MINUS)


# ---------------------------------------------------------------------------------------------------- text


_WIDE = {**dict.fromkeys("0123456789", 0.636), **dict.fromkeys(".,:;!|' ", 0.318), **dict.fromkeys("il", 0.278),
         **dict.fromkeys("ftjI()[]{}", 0.39), **dict.fromkeys("mwMW%", 0.95), **dict.fromkeys("<>=+~^", 0.838),
         "&": 0.78, "-": 0.361, MINUS: 0.838, "r": 0.41, "_": 0.5, "\u00b0": 0.5, "/": 0.337}


def text_width(text: str, font_px: float) -> float:
    """Estimated width in px of ``text`` in DejaVu Sans (matplotlib's font; other sans fonts are narrower)."""
    return font_px * sum(_WIDE.get(ch, 0.74 if ch.isupper() else 0.62) for ch in text)


_CONTROL = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\ufffe\uffff]")


def _esc(text) -> str:
    """XML text or attribute value: &, <, >, quotes escaped; characters XML 1.0 forbids dropped."""
    s = _CONTROL.sub("", str(text))
    return s.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;").replace('"', "&quot;") \
        .replace("'", "&#39;")


def _n(v: float) -> str:
    """A coordinate with at most 2 decimals, no trailing zeros."""
    s = f"{v:.2f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


# ---------------------------------------------------------------------------------------------------- lines


def _steps(x, y):
    """The corners of a steps-post line: (x0, y0), (x1, y0), (x1, y1), (x2, y1) ... (xn, yn)."""
    xs, ys = np.empty(2 * len(x) - 1), np.empty(2 * len(x) - 1)
    xs[0::2], xs[1::2] = x, x[1:]
    ys[0::2], ys[1::2] = y, y[:-1]
    return xs, ys


def _finite(x, y):
    """(None when every point is drawable, else the mask of those with finite x and y below 1e300; their bounds
    (xmin, xmax, ymin, ymax), None when there is none). Reductions only, when every point is drawable."""
    if not len(x):
        return None, None
    b = (x.min(), x.max(), y.min(), y.max())
    if all(abs(v) < _HUGE for v in b):              # False for a nan or an inf
        return None, tuple(float(v) for v in b)
    ok = (np.abs(x) < _HUGE) & (np.abs(y) < _HUGE)
    if not ok.any():
        return ok, None
    return ok, (float(x.min(where=ok, initial=np.inf)), float(x.max(where=ok, initial=-np.inf)),
                float(y.min(where=ok, initial=np.inf)), float(y.max(where=ok, initial=-np.inf)))


_INDEX = np.arange(0, dtype=np.int32)


def _index(n: int) -> np.ndarray:
    """0, 1, ... n-1 (int32), a view of one array kept for all lines: a fresh one a line costs its page faults."""
    global _INDEX
    if len(_INDEX) < n:
        _INDEX = np.arange(max(n, 2 * len(_INDEX)), dtype=np.int32)
    return _INDEX[:n]


def _pixels(x, y, ok, steps: bool, box, lim, decimate: bool):
    """(px, py, start) of one line in the viewBox: the drawable points only (``ok``: their mask, None for all),
    ``start`` True where a piece begins (a non-finite value breaks the line); steps-post drawn by their corners;
    decimated when ``decimate``. Few temporaries of the line's length: each costs page faults."""
    steps = steps and len(x) > 1
    if steps and ok is not None:
        # a gap ends a step's hold where the next sample's time is: expand first (rare, and costs a copy)
        x, y = _steps(x, y)
        ok = (np.abs(x) < _HUGE) & (np.abs(y) < _HUGE)
        steps = False
    (bx, by, bw, bh), (xlo, xhi, ylo, yhi) = box, lim
    piece = None
    if ok is not None:
        starts = ok.copy()
        starts[1:] &= ~ok[:-1]
        piece = np.cumsum(starts, dtype=np.int32)[ok]
        x, y = x[ok], y[ok]
    px = x - xlo
    px *= bw / (xhi - xlo)
    py = yhi - y
    py *= bh / (yhi - ylo)
    n = len(px)
    decimate = decimate and n > 2
    if decimate:
        rising = x[1:] >= x[:-1]
        if rising.all() or not (x[1:] > x[:-1]).any():
            # per pixel column of each piece: its first, last, min and max points, in their order
            col = px.astype(np.int32)                   # px >= 0: truncation is the floor
            change = col[1:] != col[:-1]
            if piece is not None:
                change |= piece[1:] != piece[:-1]
            first = np.flatnonzero(change) + 1
            counts = np.diff(first, prepend=0, append=n)
            first = np.concatenate(([0], first))
            keep = np.zeros(n, bool)
            keep[first] = True
            keep[first[1:] - 1] = True
            keep[-1] = True
            index = _index(n)
            for reduce in (np.minimum, np.maximum):
                hit = py == np.repeat(reduce.reduceat(py, first), counts)
                # the first hit of each column (a held value hits all through it)
                keep[np.minimum.reduceat(np.where(hit, index, n), first)] = True
            decimate = False
            px, py = px[keep], py[keep]
            piece = None if piece is None else piece[keep]
    px += bx
    py += by
    if decimate:
        # a path that turns back (y against x): drop consecutive points within one pixel cell (the shift is
        # under a line width)
        cx, cy = np.rint(px), np.rint(py)
        keep = np.ones(n, bool)
        keep[1:] = (cx[1:] != cx[:-1]) | (cy[1:] != cy[:-1])
        if piece is not None:
            ends = piece[1:] != piece[:-1]
            keep[1:] |= ends                         # each piece's first point
            keep[:-1] |= ends                        # and its last
        keep[-1] = True
        px, py = px[keep], py[keep]
        piece = None if piece is None else piece[keep]
    if steps:
        # the samples kept per column, then their corners: each column still spans its min to its max, and the
        # step from one column's last sample to the next column's first is drawn exactly
        px, py = _steps(px, py)
    start = np.zeros(len(px), bool)
    if len(px):
        start[0] = True
        if piece is not None:
            start[1:] = piece[1:] != piece[:-1]
    return px, py, start


def _path_data(px, py, start) -> str:
    """SVG path data 'Mx,y x,y ...Mx,y ...' with 1 decimal, written by numpy (no loop over the points): each
    point a row of fixed-width ASCII fields, the unused leading digits and '.0' removed at the end."""
    if not len(px):
        return ""
    tx = np.rint(np.clip(px, 0, 1e8) * 10).astype(np.int64)
    ty = np.rint(np.clip(py, 0, 1e8) * 10).astype(np.int64)
    new = start.copy()
    new[1:] |= (tx[1:] != tx[:-1]) | (ty[1:] != ty[:-1])
    tx, ty, start = tx[new], ty[new], start[new]
    cols = [np.where(start, ord("M"), ord(" "))]
    for t in (tx, ty):
        ip, frac = t // 10, t % 10
        nd = len(str(int(ip.max())))
        for j in range(nd - 1, -1, -1):
            p = 10 ** j
            cols.append(np.where((ip >= p) | (j == 0), 48 + (ip // p) % 10, 0))
        cols.append(np.where(frac != 0, ord("."), 0))
        cols.append(np.where(frac != 0, 48 + frac, 0))
        cols.append(np.full(len(t), ord(","), dtype=np.int64))
    cols.pop()                                    # no comma after y
    flat = np.stack(cols, axis=1).astype(np.uint8).ravel()
    return flat[flat != 0].tobytes().decode("ascii")


# ---------------------------------------------------------------------------------------------------- figure


def svg_figure(path, lines: list[dict], *, title: str = "", xlabel: str = "", ylabel: str = "",
               size=(8.0, 4.5), equal_axes: bool = False, dpi: float = 110) -> Path:
    """Write a line plot as a standalone SVG file at ``path``; returns the path.

    ``lines``: dicts ``{"x": array, "y": array (same length), "label": str, "color": str or None (the tab10
    cycle), "linestyle": '-', '--', ':', '-.' or their names, or None (solid), "steps": bool (steps-post: each
    value holds until the next sample)}``. ``size`` in inches: the viewBox is ``size * dpi`` pixels.
    ``equal_axes``: one unit is as many pixels along x as along y (the view widened along one axis). ValueError
    for a colour or line style it does not know (see ``parse_color``, ``dash_array``) or x and y of different
    shapes, before the file is touched."""
    pt = dpi / 72.0
    W, H = float(size[0]) * dpi, float(size[1]) * dpi
    lw = 1.5 * pt

    # the lines' data, colours and dashes (all checked before anything is written)
    items, cycle = [], 0
    for j, ln in enumerate(lines):
        x = np.asarray(ln.get("x", ()), dtype=float)
        y = np.asarray(ln.get("y", ()), dtype=float)
        if x.ndim != 1 or y.ndim != 1 or len(x) != len(y):
            raise ValueError(f"line {j} ({ln.get('label', '')!r}): x and y must be 1-D arrays of one length, "
                             f"got shapes {x.shape} and {y.shape}")
        color = ln.get("color")
        if color is None:
            hexc, alpha = TAB10[cycle % 10], 1.0
            cycle += 1
        else:
            hexc, alpha = parse_color(color)
        ok, bounds = _finite(x, y)
        label = ln.get("label")
        items.append({"x": x, "y": y, "ok": ok, "bounds": bounds, "label": "" if label is None else str(label),
                      "color": hexc, "alpha": alpha, "dash": dash_array(ln.get("linestyle"), lw),
                      "steps": bool(ln.get("steps", False))})

    bounds = [it["bounds"] for it in items if it["bounds"]]
    xlim0 = limits(min(b[0] for b in bounds), max(b[1] for b in bounds)) if bounds else limits(None, None)
    ylim0 = limits(min(b[2] for b in bounds), max(b[3] for b in bounds)) if bounds else limits(None, None)

    # layout: margins from the text that surrounds the axes; equal_axes widens a view, which changes the ticks
    # and so the margins: two passes settle it (the scales are made equal for the final box)
    fs_tick, fs_label, fs_title, fs_legend = 10 * pt, 10 * pt, 12 * pt, 8 * pt
    tick_len, tick_pad, pad = 3.5 * pt, 3.5 * pt, 4 * pt
    xlim, ylim = xlim0, ylim0
    for _ in range(3):
        xt, yt = nice_ticks(*xlim), nice_ticks(*ylim)
        xlab, xoff = tick_labels(*xt)
        ylab, yoff = tick_labels(*yt)
        left = pad + (fs_label * 1.2 + pad if ylabel else 0) + tick_len + tick_pad + \
            max([text_width(s, fs_tick) for s in ylab] or [0])
        bottom = pad + (fs_label * 1.2 + pad if xlabel or xoff else 0) + tick_len + tick_pad + fs_tick * 1.2
        top = pad + max(fs_title * 1.2 + 6 * pt if title else 0, fs_tick * 1.3 if yoff else 0, 2 * pt)
        right = pad + max(text_width(xlab[-1], fs_tick) / 2 if xlab else 0, 2 * pt)
        box = (left, top, max(W - left - right, 10.0), max(H - top - bottom, 10.0))
        if not equal_axes:
            break
        xlim, ylim = _equal(xlim0, ylim0, box)
    bx, by, bw, bh = box
    if equal_axes:
        xt, yt = nice_ticks(*xlim), nice_ticks(*ylim)
        xlab, xoff = tick_labels(*xt)
        ylab, yoff = tick_labels(*yt)
    lim = (*xlim, *ylim)

    out = [f'<?xml version="1.0" encoding="UTF-8"?>\n<svg xmlns="http://www.w3.org/2000/svg" version="1.1" '
           f'width="{_n(W)}" height="{_n(H)}" viewBox="0 0 {_n(W)} {_n(H)}" '
           f'font-family="{FONT}" font-size="{_n(fs_tick)}">\n']
    # an id of this figure's own, so that figures inlined in one page do not clip each other's lines; from what
    # the clip depends on, not the file's path, so that the same figure is the same bytes wherever it is written
    # (two figures that share the id share the clip rectangle too)
    clip = f"qf{zlib.crc32(repr((box, lim, title)).encode()):08x}"
    out.append(f'<rect width="{_n(W)}" height="{_n(H)}" fill="#ffffff"/>\n'
               f'<defs><clipPath id="{clip}"><rect x="{_n(bx)}" y="{_n(by)}" width="{_n(bw)}" height="{_n(bh)}"/>'
               f'</clipPath></defs>\n')

    def xpix(v):
        return bx + (v - xlim[0]) * bw / (xlim[1] - xlim[0])

    def ypix(v):
        return by + (ylim[1] - v) * bh / (ylim[1] - ylim[0])

    xs = [xpix(_pow10(n, xt[1])) for n in xt[0]]
    ys = [ypix(_pow10(n, yt[1])) for n in yt[0]]

    # grid under the lines
    grid = [f'M{_n(x)},{_n(by)}V{_n(by + bh)}' for x in xs] + [f'M{_n(bx)},{_n(y)}H{_n(bx + bw)}' for y in ys]
    out.append(f'<path class="qf-grid" d="{"".join(grid)}" fill="none" stroke="#b0b0b0" stroke-opacity="0.3" '
               f'stroke-width="{_n(0.8 * pt)}"/>\n')

    # the lines, decimated once they hold more points than 4 per pixel column
    pix = []
    out.append(f'<g clip-path="url(#{clip})" fill="none" stroke-width="{_n(lw)}" stroke-linejoin="round">\n')
    for it in items:
        n = len(it["x"]) * (2 if it["steps"] else 1)
        px, py, start = _pixels(it["x"], it["y"], it["ok"], it["steps"], box, lim, decimate=n > 4 * bw)
        pix.append((px, py))
        d = _path_data(px, py, start)
        if not d:
            continue
        style = f' stroke-dasharray="{it["dash"]}" stroke-linecap="butt"' if it["dash"] else \
            ' stroke-linecap="square"'
        alpha = f' stroke-opacity="{it["alpha"]:.3g}"' if it["alpha"] < 1 else ""
        out.append(f'<path class="qf-line" d="{d}" stroke="{it["color"]}"{alpha}{style}/>\n')
    out.append("</g>\n")

    # axes box, ticks, tick labels
    out.append(f'<rect class="qf-axes" x="{_n(bx)}" y="{_n(by)}" width="{_n(bw)}" height="{_n(bh)}" fill="none" '
               f'stroke="#000000" stroke-width="{_n(0.8 * pt)}" stroke-linecap="square"/>\n')
    marks = [f'M{_n(x)},{_n(by + bh)}v{_n(tick_len)}' for x in xs] + \
        [f'M{_n(bx)},{_n(y)}h{_n(-tick_len)}' for y in ys]
    out.append(f'<path class="qf-ticks" d="{"".join(marks)}" stroke="#000000" stroke-width="{_n(0.8 * pt)}"/>\n')
    ty = by + bh + tick_len + tick_pad + 0.76 * fs_tick
    out.append('<g class="qf-xticks" text-anchor="middle">')
    out.extend(f'<text x="{_n(x)}" y="{_n(ty)}">{_esc(s)}</text>' for x, s in zip(xs, xlab))
    out.append('</g>\n<g class="qf-yticks" text-anchor="end">')
    tx = bx - tick_len - tick_pad
    out.extend(f'<text x="{_n(tx)}" y="{_n(y + 0.36 * fs_tick)}">{_esc(s)}</text>' for y, s in zip(ys, ylab))
    out.append("</g>\n")
    if xoff:
        out.append(f'<text class="qf-xoffset" x="{_n(bx + bw)}" y="{_n(ty + fs_tick * 1.2 + pad)}" '
                   f'text-anchor="end">{_esc(xoff)}</text>\n')
    if yoff:
        out.append(f'<text class="qf-yoffset" x="{_n(bx)}" y="{_n(by - 0.4 * fs_tick)}">{_esc(yoff)}</text>\n')

    # title and axis labels
    if title:
        out.append(f'<text class="qf-title" x="{_n(bx + bw / 2)}" y="{_n(by - 6 * pt)}" text-anchor="middle" '
                   f'font-size="{_n(fs_title)}">{_esc(title)}</text>\n')
    if xlabel:
        out.append(f'<text class="qf-xlabel" x="{_n(bx + bw / 2)}" y="{_n(ty + fs_tick * 0.3 + pad + fs_label)}" '
                   f'text-anchor="middle" font-size="{_n(fs_label)}">{_esc(xlabel)}</text>\n')
    if ylabel:
        lx, ly = pad + 0.8 * fs_label, by + bh / 2
        out.append(f'<text class="qf-ylabel" x="{_n(lx)}" y="{_n(ly)}" text-anchor="middle" '
                   f'font-size="{_n(fs_label)}" transform="rotate(-90 {_n(lx)} {_n(ly)})">{_esc(ylabel)}</text>\n')

    out.append(_legend(items, pix, box, fs_legend, lw))
    out.append("</svg>\n")
    p = Path(path)
    p.write_text("".join(out), encoding="utf-8")
    return p


def _equal(xlim, ylim, box):
    """The views widened (about their centres) so that a unit is as many pixels along x as along y."""
    _, _, bw, bh = box
    sx, sy = bw / (xlim[1] - xlim[0]), bh / (ylim[1] - ylim[0])
    s = min(sx, sy)
    if sx > s:
        c, h = 0.5 * (xlim[0] + xlim[1]), 0.5 * bw / s
        xlim = (c - h, c + h)
    elif sy > s:
        c, h = 0.5 * (ylim[0] + ylim[1]), 0.5 * bh / s
        ylim = (c - h, c + h)
    return xlim, ylim


def legend_corner(pix, box, size, fs: float):
    """The corner ('upper right', 'upper left', 'lower left', 'lower right', first best in that order) whose
    legend box of ``size`` (w, h) px covers fewest of the lines' points (``pix``: (px, py) arrays); the
    segments of sparse lines are sampled between their points so that a line crossing a box counts. Returns
    (the corner, {corner: (x, y) of the box's top left})."""
    bx, by, bw, bh = box
    w, h = size
    m = 0.5 * fs              # matplotlib's borderaxespad: 0.5 em off the axes
    corners = {"upper right": (bx + bw - m - w, by + m), "upper left": (bx + m, by + m),
               "lower left": (bx + m, by + bh - m - h), "lower right": (bx + bw - m - w, by + bh - m - h)}
    counts = dict.fromkeys(corners, 0)
    for px, py in pix:
        if len(px) == 0:
            continue
        if 1 < len(px) < 2000:
            t = np.linspace(0, 1, 9)[:-1]
            px = np.r_[(px[:-1, None] + (px[1:] - px[:-1])[:, None] * t).ravel(), px[-1]]
            py = np.r_[(py[:-1, None] + (py[1:] - py[:-1])[:, None] * t).ravel(), py[-1]]
        for name, (x0, y0) in corners.items():
            counts[name] += int(np.count_nonzero((px >= x0) & (px <= x0 + w) & (py >= y0) & (py <= y0 + h)))
    return min(corners, key=lambda k: counts[k]), corners


def _legend(items, pix, box, fs, lw) -> str:
    """The legend group: a box in the least crowded corner with a sample of each named line's colour and
    dash, in the lines' order (labels that are empty or start with '_' are left out, as matplotlib does)."""
    shown = [(it, p) for it, p in zip(items, pix) if it["label"] and not it["label"].startswith("_")]
    if not shown:
        return ""
    pad, handle, gap, row = 0.4 * fs, 2.0 * fs, 0.8 * fs, 1.5 * fs
    w = 2 * pad + handle + gap + max(text_width(it["label"], fs) for it, _ in shown)
    h = 2 * pad + row * len(shown) - 0.5 * fs + 0.2 * fs
    corner, corners = legend_corner(pix, box, (w, h), fs)
    x0, y0 = corners[corner]
    out = [f'<g class="qf-legend" data-corner="{corner}" font-size="{_n(fs)}">'
           f'<rect x="{_n(x0)}" y="{_n(y0)}" width="{_n(w)}" height="{_n(h)}" rx="{_n(0.2 * fs)}" fill="#ffffff" '
           f'fill-opacity="0.8" stroke="#cccccc" stroke-width="1"/>']
    for i, (it, _) in enumerate(shown):
        cy = y0 + pad + 0.6 * fs + i * row
        dash = f' stroke-dasharray="{it["dash"]}"' if it["dash"] else ""
        alpha = f' stroke-opacity="{it["alpha"]:.3g}"' if it["alpha"] < 1 else ""
        out.append(f'<path d="M{_n(x0 + pad)},{_n(cy)}h{_n(handle)}" stroke="{it["color"]}" '
                   f'stroke-width="{_n(lw)}"{dash}{alpha}/>'
                   f'<text x="{_n(x0 + pad + handle + gap)}" y="{_n(cy + 0.36 * fs)}">{_esc(it["label"])}</text>')
    out.append("</g>\n")
    return "".join(out)
