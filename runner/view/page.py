"""The workbench page: one HTML file, every script and style inline (Bokeh's standalone output with its
JavaScript inline, ``bokeh.resources.INLINE``), that opens from a file with no server and no network.

What it holds:

- the diagram, every level of its hierarchy (runner/view/diagram.py), with breadcrumbs;
- the signals: a tree of every logged signal by its logged name and unit, and one plot per signal (a vector's
  elements as lines of it), all on one linked time axis (pan, zoom, reset), two cursors placed by clicking a
  plot with the values at both and their difference read out; signals from discrete blocks (modes,
  configurations) drawn as steps;
- several runs: overlaid in distinct colours with each run's name in the legend (steps drawn wider for the
  first runs so that equal values do not hide one another), a plot of each signal's difference against the
  first run (the baseline), the metrics side by side, and the run records (diagram hash, parameters, solver,
  versions) with the entries that differ first;
- a study: the table of runs (click a heading to sort, type to filter), each metric against each factor
  (scatter), box plots per level of a factor, a heat map of the mean over two factors; a row whose run kept
  signals opens them.

Long signals are thinned for display by their min/max envelope (runner/view/downsample.py) to keep the page's
data within ``DATA_BUDGET`` bytes; the page lists what was thinned."""
from __future__ import annotations

import json
import os
import tempfile
from html import escape
from pathlib import Path
from typing import Any

import numpy as np

from quadflow.blocks.core.errors import QuadflowError

from ..results.plots import _Sources
from .diagram import levels
from .downsample import envelope
from .sources import Run, Sources, ViewError, plain, read

MAX_POINTS = 10_000              # samples drawn of one series at most
MIN_POINTS = 400                 # ... and at least, however many series share the budget
DATA_BUDGET = 3_000_000          # bytes of signal data on the page (before Bokeh's compression)
MAX_STUDY_FIGURES = 48
MAX_TABLE_ROWS = 5_000           # rows of a study's table written into the page
DASHES = ("solid", "dashed", "dotted", "dotdash", "dashdot")


def colors(n: int) -> list[str]:
    """``n`` distinct colours: Category10, then Category20, then samples of Turbo."""
    from bokeh.palettes import Category10, Category20, Turbo256
    if n <= 10:
        return list(Category10[10][:max(n, 1)])
    if n <= 20:
        return list(Category20[20][:n])
    return [Turbo256[int(i)] for i in np.linspace(10, 245, n)]


def _elements(label: str, shape: tuple) -> list[str]:
    if not shape:
        return [label]
    return [f"{label}[{','.join(str(i) for i in np.unravel_index(k, shape))}]" for k in range(int(np.prod(shape)))]


class _Signals:
    """The logged signals of the page's runs: their order, shapes, units, kinds, and the series drawn."""

    def __init__(self, runs: list[Run], plan):
        self.runs = runs
        self.labels: list[str] = []
        self.shapes: dict[str, tuple] = {}
        for r in runs:
            for lab, arr in r.data.items():
                if lab not in self.shapes:
                    self.labels.append(lab)
                    self.shapes[lab] = tuple(arr.shape[1:])
        src = _Sources(plan) if plan is not None else None
        self.units = {lab: (src.unit(lab) if src else "") for lab in self.labels}
        self.discrete = {lab: (src.discrete(lab) if src else False) for lab in self.labels}
        self.max_points = self._share()

    def _bytes(self, mp: int) -> int:
        total = 0
        for r in self.runs:
            n = len(r.time)
            shared = False
            for lab, arr in r.data.items():
                m = int(np.prod(arr.shape[1:])) if arr.ndim > 1 else 1
                if n <= mp:
                    total += 4 * m * n
                    shared = True
                else:
                    total += 12 * m * mp
            total += 8 * n if shared else 0
        if len(self.runs) > 1:
            total *= 2                                          # the differences against the baseline
        return total

    def _share(self) -> int:
        mp = MAX_POINTS
        for _ in range(12):
            total = self._bytes(mp)
            if total <= DATA_BUDGET or mp <= MIN_POINTS:
                break
            mp = max(MIN_POINTS, int(mp * DATA_BUDGET / total * 0.95))
        return mp


def _series(t: np.ndarray, arr: np.ndarray, mp: int, prefix: str, store: dict, thinned: list, what: str):
    """Columns for ``arr``'s elements: into the shared source (``store['shared']``) when short enough, else
    one thinned source per element. Returns [(source key, x column, y column)] per element."""
    flat = arr.reshape(len(arr), -1) if arr.ndim > 1 else arr.reshape(len(arr), 1)
    out = []
    for j in range(flat.shape[1]):
        y = flat[:, j]
        col = f"{prefix}#{j}"
        if len(t) <= mp:
            with np.errstate(over="ignore"):         # beyond float32: drawn as infinite
                store["shared"][col] = y.astype(np.float32)
            out.append(("shared", "t", col))
        else:
            tt, yy = envelope(t, y, mp)
            store[col] = {"t": tt, "y": yy.astype(np.float32)}
            out.append((col, "t", "y"))
            if j == 0:
                thinned.append({"signal": what, "samples": int(len(t)), "drawn": int(len(tt))})
    return out


def build(src: Sources, live: dict | None = None) -> str:
    """The page's HTML for ``src``. ``live``: the page of a run or study still going (runner/view/live.py):
    ``progress`` (how far it is), ``written`` (when) and ``every`` (seconds between rewrites); the page says
    so and reloads itself that often (a box on the page turns that off)."""
    from bokeh.embed import file_html
    from bokeh.layouts import column
    from bokeh.resources import INLINE

    runs = src.runs if src.study is None else list(src.study.runs.values())
    sig = _Signals(runs, src.plan)
    manifest: dict[str, Any] = {"title": src.title, "runs": [], "signals": [], "notes": list(src.notes),
                                "thinned": [], "max_points": sig.max_points, "blocks": {}, "study": None,
                                "live": live}
    roots = []
    study_mode = src.study is not None
    keys = [r.name.split()[-1] for r in runs] if study_mode else [str(k) for k in range(len(runs))]
    palette = colors(len(runs))
    for r, key, color in zip(runs, keys, palette):
        manifest["runs"].append({"key": key, "name": r.name, "color": color, "status": r.status,
                                 "rows": int(len(r.time)), "folder": str(r.folder) if r.folder else ""})
        manifest["notes"] += [n for n in r.notes if n not in manifest["notes"]]
    if sig.labels:
        # the plots shown at first are the column's children; the others are held in its tags (in the page,
        # but laid out only once shown: BokehJS builds a view for every child, hidden or not)
        figs = _signal_figures(sig, runs, keys, palette, manifest, study_mode)
        roots.append(column([f for f in figs if f.visible], name="qf-plots", sizing_mode="stretch_width",
                            tags=[f for f in figs if not f.visible]))
    levels_html = ""
    if src.plan is not None:
        lv, info = levels(src.plan)
        manifest["blocks"] = info
        levels_html = "".join(
            f'<div class="qf-level" data-path="{escape(level.path)}" data-title="{escape(level.title)}"'
            f'{"" if not level.path else " hidden"}>{level.svg}</div>' for level in lv)
    study_html = ""
    if src.study is not None:
        study_html, figs = _study(src, manifest)
        if figs:
            from bokeh.layouts import gridplot
            grid = gridplot(figs, ncols=3, width=400, height=300, merge_tools=False)
            grid.name = "qf-study-plots"
            roots.append(grid)
    compare_html = _compare(src.runs) if not study_mode and len(src.runs) > 1 else ""
    names = [r.name for r in roots]
    body = _body(src, manifest, sig, levels_html, compare_html, study_html, names)
    if not roots:                                   # a page of a diagram alone still loads BokehJS
        from bokeh.models import Div
        roots.append(Div(text="", name="qf-empty"))
        body.append(ROOT + "qf-empty")
    template, variables = _template(body, manifest)
    from bokeh.core.validation import silence
    from bokeh.core.validation.warnings import EMPTY_LAYOUT
    silence(EMPTY_LAYOUT, True)                 # a study's column of plots is empty until a row is clicked
    try:
        return file_html(roots, INLINE, src.title, template=template, template_variables=variables)
    finally:
        silence(EMPTY_LAYOUT, False)


def _signal_figures(sig: _Signals, runs: list[Run], keys: list[str], palette: list[str], manifest: dict,
                    study_mode: bool) -> list:
    from bokeh.models import ColumnDataSource, CustomJS, Range1d, Span
    from bokeh.plotting import figure

    spans = [(float(r.time[0]), float(r.time[-1])) for r in runs if len(r.time)]
    t0 = min((a for a, _ in spans), default=0.0)
    t1 = max((b for _, b in spans), default=1.0)
    x_range = Range1d(t0, t1 if t1 > t0 else t0 + 1.0, name="qf-time")
    tap = CustomJS(code="if (window.qfTap) { window.qfTap(cb_obj.x); }")
    sources: list[dict] = []
    per_run: list[dict[str, list]] = []
    for k, r in enumerate(runs):
        store: dict[str, Any] = {"shared": {"t": r.time}}
        cols = {}
        for lab, arr in r.data.items():
            cols[lab] = _series(r.time, arr, sig.max_points, f"{lab}", store, manifest["thinned"],
                                f"{lab} ({r.name})")
        sources.append(store)
        per_run.append(cols)
    diffs: list[dict] = [{} for _ in runs]
    diff_cols: list[dict[str, list]] = [{} for _ in runs]
    if len(runs) > 1 and not study_mode:
        base = runs[0]
        for k in range(1, len(runs)):
            r = runs[k]
            store = {"shared": {"t": base.time}}
            for lab in sig.labels:
                if lab not in base.data or lab not in r.data or base.data[lab].shape[1:] != r.data[lab].shape[1:]:
                    continue
                d = _difference(base.time, base.data[lab], r.time, r.data[lab])
                diff_cols[k][lab] = _series(base.time, d, sig.max_points, f"d:{lab}", store, manifest["thinned"],
                                            f"{lab} ({r.name} minus {base.name})")
            diffs[k] = store
    cds: dict[tuple, Any] = {}

    def source_of(k: int, key: str, diff: bool):
        ident = (k, key, diff)
        if ident not in cds:
            store = (diffs if diff else sources)[k]
            data = store[key]
            name = f"src:{'d' if diff else 'r'}:{keys[k]}:{key}"
            cds[ident] = ColumnDataSource(data=data, name=name)
        return cds[ident]

    first_visible = _initial(sig, runs)
    figs = []
    many = len(runs) > 1
    for lab in sig.labels:
        unit = sig.units[lab]
        title = f"{lab}" + (f" ({unit})" if unit else "")
        visible = lab in first_visible and not study_mode        # a study's plots open with a row
        f = figure(name=f"sig:{lab}", height=230, sizing_mode="stretch_width", x_range=x_range, title=title,
                   y_range=_y_range([r.data[lab] for r in runs if lab in r.data]),
                   tools="xpan,xwheel_zoom,box_zoom,reset,save", active_scroll="xwheel_zoom",
                   x_axis_label="time (s)", y_axis_label=unit or None, visible=visible)
        elements = _elements(lab, sig.shapes[lab])
        entry = {"label": lab, "unit": unit, "shape": list(sig.shapes[lab]), "elements": elements,
                 "discrete": sig.discrete[lab], "figure": f"sig:{lab}", "diff": None, "series": []}
        for k, (r, key, color) in enumerate(zip(runs, keys, palette)):
            for j, (skey, xc, yc) in enumerate(per_run[k].get(lab, [])):
                legend = (f"{r.name}: " if many else "") + _element_legend(elements[j], unit)
                if many:
                    line_color, dash = color, DASHES[j % len(DASHES)]
                else:
                    line_color, dash = colors(len(elements))[j], "solid"
                name = f"r:{key}:{lab}:{j}"
                kw = dict(x=xc, y=yc, source=source_of(k, skey, False), line_color=line_color, line_dash=dash,
                          name=name)
                if not study_mode:
                    kw["legend_label"] = legend
                if sig.discrete[lab]:
                    width = 1.6 + (2.6 * (len(runs) - 1 - k) if many and not study_mode else 0)
                    ren = f.step(mode="after", line_width=width, line_alpha=0.85, **kw)
                else:
                    ren = f.line(line_width=1.4, **kw)
                if study_mode:
                    ren.visible = False
                entry["series"].append({"run": key, "element": elements[j], "renderer": name, "legend": legend,
                                        "color": line_color, "source": f"src:r:{key}:{skey}", "x": xc, "y": yc})
        for n, color in ((1, "#d62728"), (2, "#1f77b4")):
            f.add_layout(Span(location=None, dimension="height", line_color=color, line_dash="dashed",
                              line_width=1.2, name=f"c{n}:{lab}"))
        if f.legend:
            f.legend.location = "top_left"
            f.legend.click_policy = "hide"
            f.legend.label_text_font_size = "8pt"
            f.legend.background_fill_alpha = 0.6
        f.js_on_event("tap", tap)
        figs.append(f)
        if any(lab in dc for dc in diff_cols):
            g = figure(name=f"diff:{lab}", height=170, sizing_mode="stretch_width", x_range=x_range,
                       y_range=_y_range([store[c]["y"] if c != "shared" else store["shared"][y]
                                         for k in range(1, len(runs)) for store in [diffs[k]]
                                         for (c, _x, y) in diff_cols[k].get(lab, [])]),
                       title=f"{title}: difference against {runs[0].name}",
                       tools="xpan,xwheel_zoom,box_zoom,reset,save", active_scroll="xwheel_zoom",
                       x_axis_label="time (s)", visible=visible)
            for k in range(1, len(runs)):
                for j, (skey, xc, yc) in enumerate(diff_cols[k].get(lab, [])):
                    g.line(x=xc, y=yc, source=source_of(k, skey, True), line_color=palette[k], line_width=1.2,
                           line_dash=DASHES[j % len(DASHES)],
                           legend_label=f"{runs[k].name} minus {runs[0].name}: {_element_legend(elements[j], unit)}")
            for n, color in ((1, "#d62728"), (2, "#1f77b4")):
                g.add_layout(Span(location=None, dimension="height", line_color=color, line_dash="dashed",
                                  line_width=1.2, name=f"c{n}:diff:{lab}"))
            if g.legend:
                g.legend.location = "top_left"
                g.legend.click_policy = "hide"
                g.legend.label_text_font_size = "8pt"
                g.legend.background_fill_alpha = 0.6
            g.js_on_event("tap", tap)
            figs.append(g)
            entry["diff"] = f"diff:{lab}"
        manifest["signals"].append(entry)
    return figs


def _y_range(arrays: list[np.ndarray]):
    """A fixed y range holding every finite value with a margin (a hidden plot has no data range of its own)."""
    from bokeh.models import Range1d
    finite = [a[np.isfinite(a)] for a in (np.asarray(x, dtype=float).ravel() for x in arrays)]
    finite = [a for a in finite if a.size]
    if not finite:
        return Range1d(-1.0, 1.0)
    lo = float(min(a.min() for a in finite))
    hi = float(max(a.max() for a in finite))
    pad = (hi - lo) * 0.06 if hi > lo else max(abs(hi) * 0.1, 1.0)
    return Range1d(lo - pad, hi + pad)


def _element_legend(element: str, unit: str) -> str:
    return element + (f" ({unit})" if unit else "")


def _difference(t0: np.ndarray, y0: np.ndarray, t1: np.ndarray, y1: np.ndarray) -> np.ndarray:
    """y1 - y0 on t0's samples (y1 linearly interpolated; NaN outside t1's span)."""
    a0 = y0.reshape(len(y0), -1)
    a1 = y1.reshape(len(y1), -1)
    out = np.full(a0.shape, np.nan)
    if len(t1) and len(t0):
        inside = (t0 >= t1[0]) & (t0 <= t1[-1])
        for j in range(a0.shape[1]):
            out[inside, j] = np.interp(t0[inside], t1, a1[:, j]) - a0[inside, j]
    return out.reshape(y0.shape)


def _initial(sig: _Signals, runs: list[Run]) -> set[str]:
    """The signals plotted when the page opens: the diagram's declared plots' (when the runs logged them),
    else the first four."""
    wanted: list[str] = []
    plan = next((r.plan for r in runs if r.plan is not None), None)
    if plan is not None:
        for spec in plan.diagram.plots:
            for s in spec.get("signals", []):
                base = s.split("[")[0]
                if base in sig.shapes and base not in wanted:
                    wanted.append(base)
    return set(wanted[:6] or sig.labels[:4])


# ------------------------------------------------------------------------------------------------ runs compared
def _flat(d: Any, prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    if isinstance(d, dict):
        for k, v in d.items():
            out.update(_flat(v, f"{prefix}{k}." if not isinstance(v, dict) or not v else f"{prefix}{k}."))
        return out
    out[prefix[:-1]] = d
    return out


RECORD_KEYS = ("status", "diagram", "file", "sha256", "engine", "rows", "stopped_at", "wall_time_s", "error",
               "parameters", "solver", "seeds", "versions")


def _fmt(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, (list, dict)):
        return json.dumps(plain(v))
    return str(v)


def _compare(runs: list[Run]) -> str:
    names = [r.name for r in runs]
    head = "".join(f"<th>{escape(n)}</th>" for n in names)
    metrics: list[str] = []
    for r in runs:
        metrics += [m for m in r.metrics if m not in metrics]
    rows = []
    for m in metrics:
        vals = [r.metrics.get(m) for r in runs]
        cells = "".join(f"<td>{escape(_fmt(v))}</td>" for v in vals)
        base = vals[0]
        deltas = "".join(
            f"<td>{escape(_fmt(v - base)) if _number(v) and _number(base) else ''}</td>" for v in vals[1:])
        rows.append(f'<tr data-metric="{escape(m)}"><td>{escape(m)}</td>{cells}{deltas}</tr>')
    dhead = "".join(f"<th>{escape(n)} minus {escape(names[0])}</th>" for n in names[1:])
    metrics_html = (f'<table class="qf-table" id="qf-metrics"><thead><tr><th>metric</th>{head}{dhead}</tr></thead>'
                    f'<tbody>{"".join(rows)}</tbody></table>' if rows else "<p>No run has metrics.</p>")
    flats = []
    for r in runs:
        rec = {k: r.record[k] for k in RECORD_KEYS if k in r.record}
        flats.append(_flat(rec))
    keys: list[str] = []
    for fl in flats:
        keys += [k for k in fl if k not in keys]
    differ, same = [], []
    for k in keys:
        vals = [_fmt(fl.get(k)) if k in fl else "(absent)" for fl in flats]
        cells = "".join(f"<td>{escape(v)}</td>" for v in vals)
        row = f'<tr data-key="{escape(k)}" class="{"qf-differs" if len(set(vals)) > 1 else "qf-same"}">' \
              f'<td>{escape(k)}</td>{cells}</tr>'
        (differ if len(set(vals)) > 1 else same).append(row)
    record_html = (f'<p>{len(differ)} of {len(keys)} entries of the run records differ; '
                   f'<label><input type="checkbox" id="qf-show-same"> show the {len(same)} equal ones</label></p>'
                   f'<table class="qf-table" id="qf-records"><thead><tr><th>run.json</th>{head}</tr></thead>'
                   f'<tbody>{"".join(differ + same)}</tbody></table>')
    return (f'<section id="qf-compare"><h2>Runs compared</h2><p>Baseline: {escape(names[0])}. Each plot of a '
            f'signal is followed by its difference against the baseline.</p><h3>Metrics</h3>{metrics_html}'
            f'<h3>Run records</h3>{record_html}</section>')


def _number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


# ------------------------------------------------------------------------------------------------------ studies
def _study(src: Sources, manifest: dict) -> tuple[str, list]:
    st = src.study
    table = st.table
    cols = [c for c in table.columns if c != "signals"]
    head = "".join(f'<th data-col="{escape(c)}" title="click to sort">{escape(c)}</th>' for c in cols)
    rows = []
    shown = table.head(MAX_TABLE_ROWS)
    if len(table) > len(shown):
        manifest["notes"].append(f"the study table shows its first {len(shown):,} of {len(table):,} runs (the page "
                                 f"stays small; results.parquet holds them all); the plots use every run")
    for rec in shown.to_dict("records"):
        rid = int(rec["run_id"]) if "run_id" in rec else None
        has = rid in st.runs
        cells = "".join(f'<td data-v="{escape(_fmt(rec[c]))}">{escape(_fmt(rec[c]))}</td>' for c in cols)
        opens = ' class="qf-has-signals" title="click to plot its kept signals"' if has else ""
        rows.append(f'<tr data-run="{rid if rid is not None else ""}"{opens}>'
                    f'{cells}<td>{"signals" if has else ""}</td></tr>')
    manifest["study"] = {"name": st.name, "factors": st.factors, "metrics": st.metrics,
                         "rows": int(len(table)), "runs_with_signals": sorted(st.runs)}
    html = (f'<section id="qf-study"><h2>Study {escape(st.name)}: {len(table)} runs</h2>'
            f'<p>Factors: {escape(", ".join(st.factors) or "none")}; metrics: {escape(", ".join(st.metrics) or "none")}. '
            f'Click a heading to sort; filter with words or terms such as <code>tau&gt;1</code>, '
            f'<code>status=completed</code>. A run that kept signals opens them when its row is clicked.</p>'
            f'<input id="qf-filter" type="search" placeholder="filter rows" size="40"> '
            f'<span id="qf-count"></span>'
            f'<div class="qf-scroll"><table class="qf-table" id="qf-study-table"><thead><tr>{head}<th></th></tr>'
            f'</thead><tbody>{"".join(rows)}</tbody></table></div></section>')
    return html, _study_figures(st)


def _study_figures(st) -> list:
    import pandas as pd
    from bokeh.models import ColorBar, ColumnDataSource, HoverTool, LinearColorMapper
    from bokeh.palettes import Viridis256
    from bokeh.plotting import figure

    t = st.table
    if "status" in t:
        t = t[t["status"] == "completed"]
    figs = []
    if not len(t):
        return figs
    numeric = [f for f in st.factors if pd.api.types.is_numeric_dtype(t[f])]
    for m in st.metrics:
        if not pd.api.types.is_numeric_dtype(t[m]):
            continue
        for f in st.factors:
            levels = sorted(t[f].dropna().unique().tolist(), key=lambda v: (isinstance(v, str), v))
            if f in numeric:
                s = ColumnDataSource({"x": t[f].to_numpy(float), "y": t[m].to_numpy(float),
                                      "run": t["run_id"].to_numpy() if "run_id" in t else np.arange(len(t))})
                p = figure(title=f"{m} against {f}", x_axis_label=f, y_axis_label=m, name=f"scatter:{m}:{f}",
                           tools="pan,wheel_zoom,box_zoom,reset,save")
                p.scatter("x", "y", source=s, size=6, alpha=0.7)
                p.add_tools(HoverTool(tooltips=[("run", "@run"), (f, "@x"), (m, "@y")]))
                figs.append(p)
            if 1 < len(levels) <= 24:
                figs.append(_box(t, f, m, levels))
        grid = [f for f in st.factors if 1 < t[f].nunique() <= 30]
        if len(grid) >= 2:
            f1, f2 = grid[:2]
            g = t.groupby([f1, f2])[m].agg(["mean", "count"]).reset_index()
            xs = [_fmt(v) for v in sorted(t[f1].unique())]
            ys = [_fmt(v) for v in sorted(t[f2].unique())]
            mapper = LinearColorMapper(palette=Viridis256, low=float(g["mean"].min()), high=float(g["mean"].max()))
            s = ColumnDataSource({"x": [_fmt(v) for v in g[f1]], "y": [_fmt(v) for v in g[f2]],
                                  "mean": g["mean"].to_numpy(float), "n": g["count"].to_numpy()})
            p = figure(title=f"mean {m} over {f1} and {f2}", x_range=xs, y_range=ys, x_axis_label=f1,
                       y_axis_label=f2, name=f"heatmap:{m}", tools="hover,save",
                       tooltips=[(f1, "@x"), (f2, "@y"), (f"mean {m}", "@mean"), ("runs", "@n")])
            p.rect("x", "y", 1, 1, source=s, fill_color={"field": "mean", "transform": mapper}, line_color=None)
            p.add_layout(ColorBar(color_mapper=mapper, width=8), "right")
            figs.append(p)
        if len(figs) >= MAX_STUDY_FIGURES:
            break
    return figs[:MAX_STUDY_FIGURES]


def _box(t, f: str, m: str, levels: list):
    from bokeh.models import ColumnDataSource
    from bokeh.plotting import figure
    names = [_fmt(v) for v in levels]
    q = {k: [] for k in ("x", "q1", "q2", "q3", "lo", "hi", "n")}
    out_x, out_y = [], []
    for v, name in zip(levels, names):
        y = t.loc[t[f] == v, m].to_numpy(float)
        y = y[np.isfinite(y)]
        if not len(y):
            continue
        q1, q2, q3 = np.percentile(y, [25, 50, 75])
        iqr = q3 - q1
        inside = y[(y >= q1 - 1.5 * iqr) & (y <= q3 + 1.5 * iqr)]
        q["x"].append(name)
        q["q1"].append(q1)
        q["q2"].append(q2)
        q["q3"].append(q3)
        q["lo"].append(float(inside.min()))
        q["hi"].append(float(inside.max()))
        q["n"].append(int(len(y)))
        for o in y[(y < q1 - 1.5 * iqr) | (y > q3 + 1.5 * iqr)]:
            out_x.append(name)
            out_y.append(float(o))
    p = figure(title=f"{m} by {f}", x_range=names, x_axis_label=f, y_axis_label=m, name=f"box:{m}:{f}",
               tools="pan,wheel_zoom,box_zoom,reset,save,hover",
               tooltips=[(f, "@x"), ("median", "@q2"), ("quartiles", "@q1 .. @q3"), ("runs", "@n")])
    s = ColumnDataSource(q)
    p.segment("x", "lo", "x", "q1", source=s, line_color="#444444")
    p.segment("x", "q3", "x", "hi", source=s, line_color="#444444")
    p.vbar("x", 0.6, "q2", "q3", source=s, fill_color="#9ecae1", line_color="#444444")
    p.vbar("x", 0.6, "q1", "q2", source=s, fill_color="#c6dbef", line_color="#444444")
    if out_x:
        p.scatter(out_x, out_y, size=5, color="#d62728", alpha=0.7)
    return p


# ---------------------------------------------------------------------------------------------------- the page
def _tree(sig: _Signals) -> str:
    """Nested lists by the dotted parts of the logged names; a leaf is a signal (its elements below it)."""
    root: dict = {}
    for lab in sig.labels:
        node = root
        parts = lab.split(".")
        for p in parts[:-1]:
            node = node.setdefault(p, {})
        node.setdefault("\0leaves", []).append((parts[-1], lab))

    def emit(node: dict) -> str:
        out = []
        for key in [k for k in node if k != "\0leaves"]:
            out.append(f'<li class="qf-branch"><details open><summary>{escape(key)}</summary><ul>{emit(node[key])}'
                       f'</ul></details></li>')
        for short, lab in node.get("\0leaves", []):
            unit = sig.units[lab]
            shape = sig.shapes[lab]
            els = _elements(lab, shape)
            sub = "".join(f'<li class="qf-element" data-signal="{escape(lab)}" data-element="{escape(e)}">'
                          f'{escape(e[len(lab):])}</li>' for e in els) if shape else ""
            kind = " qf-step" if sig.discrete[lab] else ""
            out.append(f'<li class="qf-sig{kind}" data-signal="{escape(lab)}" data-unit="{escape(unit)}" '
                       f'title="{escape(lab)}"><label><input type="checkbox" data-signal="{escape(lab)}"> '
                       f'{escape(short)}</label> <span class="qf-unit">{escape(unit)}</span>'
                       f'{f" <span class=qf-shape>{escape(str(list(shape)))}</span>" if shape else ""}'
                       f'{f"<ul>{sub}</ul>" if sub else ""}</li>')
        return "".join(out)

    return f'<ul class="qf-tree">{emit(root)}</ul>'


ROOT = "\0root:"             # a place in the body where a Bokeh root is embedded


def _body(src: Sources, manifest: dict, sig: _Signals, levels_html: str, compare_html: str, study_html: str,
          roots: list[str]) -> list[str]:
    """The page's body as pieces of HTML and ``ROOT + name`` where a Bokeh root goes."""
    notes = "".join(f"<li>{escape(n)}</li>" for n in manifest["notes"])
    thinned = manifest["thinned"]
    thin_html = ""
    if thinned:
        items = "".join(f"<li>{escape(t['signal'])}: {t['samples']:,} samples drawn as {t['drawn']:,}</li>"
                        for t in thinned)
        thin_html = (f'<div id="qf-thinned" class="qf-note"><b>Downsampled for display:</b> {len(thinned)} '
                     f'series longer than {sig.max_points:,} samples are drawn as their min/max envelope (each '
                     f'bucket of consecutive samples keeps its lowest and highest one, so no spike is lost); the '
                     f'cursors read the drawn samples.<details><summary>which</summary><ul>{items}</ul></details>'
                     f'</div>')
    runs = "".join(f'<span class="qf-run" data-run="{escape(r["key"])}" style="border-color:{r["color"]}">'
                   f'<i style="background:{r["color"]}"></i>{escape(r["name"])} ({escape(r["status"])}, '
                   f'{r["rows"]:,} rows)</span>' for r in manifest["runs"]) if src.study is None else ""
    diagram = ""
    if levels_html:
        diagram = (f'<section id="qf-diagram"><h2>Diagram</h2><nav id="qf-crumbs"></nav>'
                   f'<p class="qf-hint">Click a subsystem (violet) to open it; hover a block for its type, '
                   f'parameters and line; hover a wire for its signal, click a logged (blue) wire to plot it.</p>'
                   f'<div id="qf-levels">{levels_html}</div><div id="qf-tip" hidden></div></section>')
    signals: tuple = ()
    if sig.labels:
        signals = (f'<section id="qf-signals"><h2>Signals</h2><div class="qf-cols"><nav id="qf-tree-box">'
                   f'<p class="qf-hint">{len(sig.labels)} logged signals; tick to plot.</p>{_tree(sig)}</nav>'
                   f'<div id="qf-plot-box"><div id="qf-cursor-bar">Cursors: click a plot to place '
                   f'<label><input type="radio" name="qf-cur" value="0" checked> cursor 1</label> '
                   f'<label><input type="radio" name="qf-cur" value="1"> cursor 2</label> '
                   f'<button id="qf-cur-clear" type="button">clear</button> <span id="qf-cur-read"></span></div>'
                   f'<div id="qf-readout"></div>', ROOT + "qf-plots", '</div></div></section>')
    elif src.plan is not None and not src.runs and src.study is None:
        signals = ('<section id="qf-signals"><h2>Signals</h2><p>A diagram alone: run it (<code>quadflow run FILE '
                   '--out DIR</code>) and view DIR to see its signals.</p></section>',)
    study_plots = ('<section id="qf-study-plots-box"><h2>Metrics against parameters</h2>', ROOT + "qf-study-plots",
                   '</section>') if "qf-study-plots" in roots else ()
    title = escape(src.title)
    live = manifest.get("live")
    live_html = ""
    if live:
        live_html = (f'<div id="qf-live" class="qf-note"><b>In progress</b>: {escape(live["progress"])}. This page '
                     f'was written at <span id="qf-written">{escape(live["written"])}</span> and is rewritten every '
                     f'{live["every"]:g} s or so while the work goes, and once more at the end; a reload shows the '
                     f'latest rows. <label><input type="checkbox" id="qf-autoreload" checked> reload every '
                     f'{live["every"]:g} s</label></div>')
    return [f'<header><h1>{title}</h1>{live_html}<div id="qf-runs">{runs}</div>'
            f'{f"<ul id=qf-notes class=qf-note>{notes}</ul>" if notes else ""}{thin_html}</header>'
            f'{diagram}{study_html}', *study_plots, *signals, compare_html]


def _template(body: list[str], manifest: dict):
    """A Jinja template for bokeh.embed.file_html and its variables: the body's HTML pieces go in as
    variables (never read as Jinja), the Bokeh roots where the body names them."""
    from jinja2 import Template
    variables = {"qf_manifest": json.dumps(plain(manifest)).replace("</", "<\\/"), "qf_css": CSS, "qf_js": JS}
    parts = []
    for i, piece in enumerate(body):
        if piece.startswith(ROOT):
            parts.append("{{ embed(roots[%s]) }}" % json.dumps(piece[len(ROOT):]))
        else:
            variables[f"qf_part{i}"] = piece
            parts.append("{{ qf_part%d }}" % i)
    text = ("{% from macros import embed %}<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            "<title>{{ title | e }}</title><style>{{ qf_css }}</style>{{ bokeh_css if bokeh_css }}"
            "{{ bokeh_js if bokeh_js }}</head><body>" + "".join(parts)
            + '<script type="application/json" id="qf-manifest">{{ qf_manifest }}</script>'
            "{{ plot_script | indent(4) }}<script>{{ qf_js }}</script></body></html>")
    return Template(text), variables


def write(paths: list[str | Path] | str | Path, out: str | Path | None = None, open_browser: bool = False) -> Path:
    """Write the page of ``paths`` (one results folder, several to compare, a study folder or a diagram) to
    ``out`` (default: beside the first folder or the diagram, its name with .html: a results folder holds only
    what its run wrote); with ``open_browser``, open it. Returns the page's path, which Jupyter shows as the
    page inline."""
    if isinstance(paths, (str, Path)):
        paths = [paths]
    src = read(list(paths))
    first = Path(paths[0])
    if out is None:
        out = first.parent / f"{first.resolve().name}.html" if first.is_dir() else first.with_suffix(".html")
    out = Path(out)
    if out.suffix.lower() not in (".html", ".htm"):
        raise ViewError(f"--out: expected an .html file name, got {out}")
    if out.is_dir():
        raise ViewError(f"--out {out}: is a folder; give a file name ending in .html")
    html = build(src)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(html, encoding="utf-8")
    except OSError as exc:
        raise QuadflowError(f"--out {out}: cannot write ({exc.strerror or exc})") from None
    if open_browser:
        import webbrowser
        webbrowser.open(out.resolve().as_uri())
    return PagePath(out)


def write_atomic(page: Path, html: str) -> None:
    """Write ``html`` to ``page`` whole: a temporary file beside it, renamed over it."""
    page.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{page.name}.", suffix=".tmp", dir=page.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(html)
        os.chmod(tmp, 0o644)
        os.replace(tmp, page)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


HEIGHT = 900            # pixels of the IFrame; the page scrolls inside it


def iframe(html: str, height: int = HEIGHT) -> str:
    """``html`` (a whole page) as an IFrame element holding it."""
    return (f'<iframe srcdoc="{escape(html, quote=True)}" style="width:100%;height:{int(height)}px;'
            f'border:1px solid #ddd" sandbox="allow-scripts allow-same-origin allow-popups"></iframe>')


class PagePath(type(Path())):
    """The path of a written page (what ``quadflow.view`` returns); in Jupyter it shows the page inline."""

    def _repr_html_(self) -> str:
        try:
            html = self.read_text(encoding="utf-8")
        except OSError as exc:
            return f"<p>{escape(str(self))}: cannot be read ({escape(exc.strerror or str(exc))})</p>"
        return iframe(html)


CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;margin:0;padding:0 18px 40px;color:#222;
background:#fafafa}
h1{font-size:20px;margin:14px 0 6px}h2{font-size:16px;margin:18px 0 6px;border-bottom:1px solid #ddd}
h3{font-size:14px;margin:12px 0 4px}section{background:#fff;border:1px solid #e3e3e3;border-radius:4px;
padding:6px 12px 12px;margin-top:12px}
.qf-note{background:#fff8e1;border:1px solid #f0d48a;border-radius:4px;padding:6px 10px 6px 26px;font-size:13px}
div.qf-note{padding-left:10px}
.qf-run{display:inline-block;border-left:6px solid;padding:1px 8px;margin:2px 6px 2px 0;background:#fff;
font-size:13px}.qf-run i{display:none}
.qf-hint{color:#666;font-size:12px;margin:2px 0 6px}
#qf-crumbs{font-size:14px;margin:4px 0}#qf-crumbs a{color:#4b3a8c;cursor:pointer;text-decoration:underline}
#qf-levels{overflow:auto;max-height:75vh;border:1px solid #eee}
.qf-block{cursor:default}.qf-block[data-open]{cursor:pointer}.qf-block:hover{stroke:#e6550d;stroke-width:1.5}
.qf-wire.logged{cursor:pointer}.qf-wire.logged polyline:first-child{stroke:#1f4e9c}
.qf-wire:hover polyline:first-child{stroke:#e6550d;stroke-width:1.6}
#qf-tip{position:fixed;z-index:10;background:#fff;border:1px solid #999;border-radius:3px;padding:6px 8px;
font-size:12px;max-width:520px;box-shadow:0 2px 6px rgba(0,0,0,.2);pointer-events:none}
#qf-tip table{border-collapse:collapse}#qf-tip td{padding:0 6px 0 0;vertical-align:top}
.qf-cols{display:flex;gap:12px;align-items:flex-start}
#qf-tree-box{flex:0 0 290px;max-height:85vh;overflow:auto;font-size:13px;position:sticky;top:4px}
#qf-plot-box{flex:1 1 auto;min-width:0}
.qf-tree,.qf-tree ul{list-style:none;padding-left:12px;margin:0}.qf-tree summary{cursor:pointer;color:#444}
.qf-unit{color:#7a3b00;font-size:11px}.qf-shape{color:#888;font-size:11px}
.qf-element{color:#666;font-size:11px;cursor:pointer}.qf-step>label::after{content:" steps";color:#999;
font-size:10px}
#qf-cursor-bar{font-size:13px;margin:4px 0}#qf-readout table{font-size:12px}
.qf-table{border-collapse:collapse;font-size:12px}.qf-table th,.qf-table td{border:1px solid #ddd;padding:2px 6px;
text-align:left}.qf-table th{background:#f0f0f0;cursor:pointer;position:sticky;top:0}
.qf-table tr.qf-differs td{background:#fff3f0}.qf-table tr.qf-same{display:none}
.qf-table.show-same tr.qf-same{display:table-row}
#qf-study-table tr.qf-has-signals{cursor:pointer}#qf-study-table tr.qf-has-signals:hover td{background:#eef4ff}
#qf-study-table tr.qf-open td{background:#dbe9f6}.qf-scroll{max-height:50vh;overflow:auto}
"""

JS = r"""
(function () {
  "use strict";
  const M = JSON.parse(document.getElementById("qf-manifest").textContent);
  const byLabel = {};
  M.signals.forEach(function (s) { byLabel[s.label] = s; });
  let doc = null;
  const cur = [null, null];
  let which = 0;
  function model(name) { return doc ? doc.get_model_by_name(name) : null; }
  function fmt(v) {
    if (v === null || v === undefined || Number.isNaN(v)) { return ""; }
    const a = Math.abs(v);
    return (a !== 0 && (a < 1e-3 || a >= 1e5)) ? v.toExponential(4) : (+v.toPrecision(6)).toString();
  }
  // ------------------------------------------------------------------ the diagram
  const levels = Array.from(document.querySelectorAll(".qf-level"));
  const tip = document.getElementById("qf-tip");
  function openLevel(path) {
    levels.forEach(function (el) { el.hidden = el.dataset.path !== path; });
    const crumbs = document.getElementById("qf-crumbs");
    if (!crumbs) { return; }
    crumbs.textContent = "";
    const top = levels.length ? levels[0].dataset.title : "top";
    const parts = path ? path.split(".") : [];
    const trail = [["", top]];
    parts.forEach(function (p, i) { trail.push([parts.slice(0, i + 1).join("."), p]); });
    trail.forEach(function (c, i) {
      if (i) { crumbs.appendChild(document.createTextNode(" \u203a ")); }
      if (i === trail.length - 1) {
        const b = document.createElement("b"); b.textContent = c[1]; crumbs.appendChild(b);
      } else {
        const a = document.createElement("a"); a.textContent = c[1]; a.dataset.path = c[0];
        a.addEventListener("click", function () { openLevel(c[0]); });
        crumbs.appendChild(a);
      }
    });
    document.body.dataset.level = path;
  }
  function showTip(ev, html) {
    tip.innerHTML = html; tip.hidden = false;
    tip.style.left = Math.min(ev.clientX + 14, window.innerWidth - 540) + "px";
    tip.style.top = (ev.clientY + 14) + "px";
  }
  function esc(s) { const d = document.createElement("span"); d.textContent = String(s); return d.innerHTML; }
  function blockTip(name) {
    const b = M.blocks[name] || {};
    let h = "<b>" + esc(name) + "</b> " + esc(b.type || "") + "<br>";
    if (b.kind === "subsystem") {
      h += esc(b.title || "") + "<br>inputs: " + esc((b.inputs || []).join(", ")) +
           "<br>outputs: " + esc((b.outputs || []).join(", ")) + "<br><i>click to open</i>";
    } else {
      const rows = Object.keys(b.params || {}).map(function (k) {
        return "<tr><td>" + esc(k) + "</td><td>" + esc(b.params[k]) + "</td></tr>"; }).join("");
      h += (rows ? "<table>" + rows + "</table>" : "no parameters given") + "<br><small>" + esc(b.where || "") +
           "</small>";
    }
    return h;
  }
  document.querySelectorAll(".qf-block").forEach(function (el) {
    el.addEventListener("mousemove", function (ev) { showTip(ev, blockTip(el.dataset.block)); });
    el.addEventListener("mouseleave", function () { tip.hidden = true; });
    if (el.dataset.open) { el.addEventListener("click", function () { tip.hidden = true; openLevel(el.dataset.open); }); }
  });
  document.querySelectorAll(".qf-wire").forEach(function (el) {
    el.addEventListener("mousemove", function (ev) {
      const s = el.dataset.signal;
      const info = s && byLabel[s];
      showTip(ev, "<b>" + esc(el.dataset.wire) + "</b>" + (el.dataset.source ? " (from " + esc(el.dataset.source) + ")" : "") +
        "<br>" + (s ? "logged as <b>" + esc(s) + "</b>" + (info && info.unit ? " (" + esc(info.unit) + ")" : "") +
        (info ? "<br><i>click to plot</i>" : "<br>(no data on this page)") : "not logged"));
    });
    el.addEventListener("mouseleave", function () { tip.hidden = true; });
    el.addEventListener("click", function () {
      if (el.dataset.signal && byLabel[el.dataset.signal]) {
        showSignal(el.dataset.signal, true, true);
        const box = document.getElementById("qf-signals");
        if (box) { box.scrollIntoView({behavior: "smooth"}); }
      }
    });
  });
  if (levels.length) { openLevel(""); }
  // ------------------------------------------------------------------ the signals
  function showSignal(label, on, toTop) {
    const s = byLabel[label];
    const f = model(s ? s.figure : "");
    if (!f) { return false; }
    f.visible = on;
    const d = s.diff ? model(s.diff) : null;
    if (d) { d.visible = on; }
    if (on && !toTop) { place([f, d], false); }
    document.querySelectorAll('#qf-tree-box input[data-signal="' + CSS.escape(label) + '"]').forEach(function (c) {
      c.checked = on; });
    if (on && toTop) { place([f, d], true); }
    readout();
    return true;
  }
  window.qfShowSignal = showSignal;
  function place(figs, top) {        // into the column of plots (a plot not shown yet is held in its tags)
    const col = model("qf-plots");
    const add = figs.filter(function (x) { return x; });
    if (top) {
      col.children = add.concat(col.children.filter(function (c) { return add.indexOf(c) < 0; }));
    } else {
      const missing = add.filter(function (x) { return col.children.indexOf(x) < 0; });
      if (missing.length) { col.children = col.children.concat(missing); }
    }
  }
  document.querySelectorAll("#qf-tree-box input[data-signal]").forEach(function (c) {
    c.addEventListener("change", function () { showSignal(c.dataset.signal, c.checked, c.checked); });
  });
  document.querySelectorAll("#qf-tree-box .qf-element").forEach(function (el) {
    el.addEventListener("click", function () { showSignal(el.dataset.signal, true, true); });
  });
  function valueAt(series, t) {
    const src = model(series.source);
    if (!src) { return null; }
    const xs = src.data[series.x], ys = src.data[series.y];
    const n = xs.length;
    if (!n || t < xs[0] || t > xs[n - 1]) { return null; }
    let lo = 0, hi = n - 1;
    while (hi - lo > 1) { const mid = (lo + hi) >> 1; if (xs[mid] <= t) { lo = mid; } else { hi = mid; } }
    const s = byLabel[series.label];
    if (s && s.discrete) { return xs[hi] <= t ? ys[hi] : ys[lo]; }
    if (xs[hi] === xs[lo]) { return ys[lo]; }
    return ys[lo] + (ys[hi] - ys[lo]) * (t - xs[lo]) / (xs[hi] - xs[lo]);
  }
  function readout() {
    const box = document.getElementById("qf-readout");
    const bar = document.getElementById("qf-cur-read");
    if (!box || !doc) { return; }
    const t1 = cur[0], t2 = cur[1];
    bar.textContent = (t1 !== null ? "t1 = " + fmt(t1) + " s  " : "") + (t2 !== null ? "t2 = " + fmt(t2) + " s  " : "") +
      (t1 !== null && t2 !== null ? "\u0394t = " + fmt(t2 - t1) + " s" : "");
    if (t1 === null && t2 === null) { box.innerHTML = ""; return; }
    let rows = "";
    M.signals.forEach(function (s) {
      const f = model(s.figure);
      if (!f || !f.visible) { return; }
      s.series.forEach(function (se) {
        const r = model(se.renderer);
        if (r && !r.visible) { return; }
        se.label = s.label;
        const a = t1 !== null ? valueAt(se, t1) : null, b = t2 !== null ? valueAt(se, t2) : null;
        rows += "<tr><td><i style='display:inline-block;width:10px;height:10px;background:" + se.color + "'></i> " +
          esc(se.legend) + "</td><td>" + fmt(a) + "</td><td>" + fmt(b) + "</td><td>" +
          (a !== null && b !== null ? fmt(b - a) : "") + "</td></tr>";
      });
    });
    box.innerHTML = rows ? "<table class='qf-table'><thead><tr><th>signal</th><th>at t1</th><th>at t2</th>" +
      "<th>difference</th></tr></thead><tbody>" + rows + "</tbody></table>" : "";
  }
  function setCursor(n, x) {
    cur[n] = x;
    M.signals.forEach(function (s) {
      [model("c" + (n + 1) + ":" + s.label), s.diff ? model("c" + (n + 1) + ":" + s.diff) : null].forEach(
        function (sp) { if (sp) { sp.location = x; } });
    });
  }
  window.qfTap = function (x) {
    setCursor(which, x);
    which = 1 - which;
    const radio = document.querySelector('input[name="qf-cur"][value="' + which + '"]');
    if (radio) { radio.checked = true; }
    readout();
  };
  document.querySelectorAll('input[name="qf-cur"]').forEach(function (r) {
    r.addEventListener("change", function () { which = +r.value; }); });
  const clear = document.getElementById("qf-cur-clear");
  if (clear) { clear.addEventListener("click", function () { setCursor(0, null); setCursor(1, null); which = 0;
    const r0 = document.querySelector('input[name="qf-cur"][value="0"]'); if (r0) { r0.checked = true; } readout(); }); }
  // ------------------------------------------------------------------ runs compared
  const same = document.getElementById("qf-show-same");
  if (same) { same.addEventListener("change", function () {
    document.getElementById("qf-records").classList.toggle("show-same", same.checked); }); }
  // ------------------------------------------------------------------ the study
  const table = document.getElementById("qf-study-table");
  if (table) {
    const body = table.tBodies[0];
    const heads = Array.from(table.tHead.rows[0].cells);
    let sorted = {col: -1, dir: 1};
    heads.forEach(function (th, i) {
      th.addEventListener("click", function () {
        const dir = sorted.col === i ? -sorted.dir : 1;
        sorted = {col: i, dir: dir};
        const rows = Array.from(body.rows);
        rows.sort(function (a, b) {
          const x = a.cells[i] ? a.cells[i].dataset.v || "" : "", y = b.cells[i] ? b.cells[i].dataset.v || "" : "";
          const nx = parseFloat(x), ny = parseFloat(y);
          if (!Number.isNaN(nx) && !Number.isNaN(ny)) { return (nx - ny) * dir; }
          return x.localeCompare(y) * dir;
        });
        rows.forEach(function (r) { body.appendChild(r); });
        heads.forEach(function (h) { h.dataset.sorted = ""; });
        th.dataset.sorted = dir > 0 ? "up" : "down";
      });
    });
    const names = heads.map(function (h) { return h.dataset.col || ""; });
    const filter = document.getElementById("qf-filter");
    const count = document.getElementById("qf-count");
    function applyFilter() {
      const terms = filter.value.trim().split(/\s+/).filter(Boolean);
      let shown = 0;
      Array.from(body.rows).forEach(function (r) {
        const ok = terms.every(function (term) {
          const m = term.match(/^([A-Za-z_][\w.]*)(<=|>=|!=|=|<|>)(.*)$/);
          if (m && names.indexOf(m[1]) >= 0) {
            const cell = r.cells[names.indexOf(m[1])];
            const v = cell ? cell.dataset.v : "";
            const a = parseFloat(v), b = parseFloat(m[3]);
            const num = !Number.isNaN(a) && !Number.isNaN(b);
            switch (m[2]) {
              case "=": return num ? a === b : v === m[3];
              case "!=": return num ? a !== b : v !== m[3];
              case "<": return num && a < b;
              case ">": return num && a > b;
              case "<=": return num && a <= b;
              case ">=": return num && a >= b;
            }
          }
          return r.textContent.toLowerCase().indexOf(term.toLowerCase()) >= 0;
        });
        r.hidden = !ok;
        if (ok) { shown += 1; }
      });
      count.textContent = shown + " of " + body.rows.length + " runs";
    }
    filter.addEventListener("input", applyFilter);
    applyFilter();
    Array.from(body.rows).forEach(function (r) {
      if (!r.classList.contains("qf-has-signals")) { return; }
      r.addEventListener("click", function () { openRun(r.dataset.run, !r.classList.contains("qf-open")); });
    });
  }
  function openRun(key, on) {
    let any = false;
    M.signals.forEach(function (s) {
      s.series.forEach(function (se) {
        if (se.run !== String(key)) { return; }
        const r = model(se.renderer);
        if (r) { r.visible = on; any = true; }
      });
      const shown = s.series.some(function (se) { const r = model(se.renderer); return r && r.visible; });
      const f = model(s.figure);
      if (f) { f.visible = shown; if (shown) { place([f], false); } }
      document.querySelectorAll('#qf-tree-box input[data-signal="' + CSS.escape(s.label) + '"]').forEach(
        function (c) { c.checked = shown; });
    });
    document.querySelectorAll('#qf-study-table tr[data-run="' + key + '"]').forEach(function (r) {
      r.classList.toggle("qf-open", on); });
    readout();
    if (on && any) { document.getElementById("qf-signals").scrollIntoView({behavior: "smooth"}); }
    return any;
  }
  window.qfOpenRun = openRun;
  // ------------------------------------------------------------------ a page still being rewritten
  const auto = document.getElementById("qf-autoreload");
  if (M.live && auto) {
    let off = false;
    try { off = window.sessionStorage.getItem("qf-autoreload") === "off"; } catch (e) { off = false; }
    auto.checked = !off;
    auto.addEventListener("change", function () {
      try { window.sessionStorage.setItem("qf-autoreload", auto.checked ? "on" : "off"); } catch (e) { /* none */ }
    });
    setInterval(function () { if (auto.checked) { window.location.reload(); } }, 1000 * Math.max(1, M.live.every));
  }
  // ------------------------------------------------------------------ waiting for Bokeh
  function start() {
    const B = window.Bokeh;
    if (B && B.documents && B.documents.length) {
      doc = B.documents[0];
      M.signals.forEach(function (s) {
        const f = model(s.figure);
        document.querySelectorAll('#qf-tree-box input[data-signal="' + CSS.escape(s.label) + '"]').forEach(
          function (c) { c.checked = !!(f && f.visible); });
      });
      document.body.dataset.ready = "1";
      return;
    }
    setTimeout(start, 30);
  }
  start();
})();
"""
