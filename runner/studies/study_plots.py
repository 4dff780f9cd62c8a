"""A study's plots, written beside its table: box plots of each metric per level of each categorical factor,
scatter plots of each metric against each continuous random factor, and a heat map of each metric's mean over
the first two grid factors that have several levels."""
from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pandas as pd

from ..results.plots import file_figure           # figures outside pyplot: the user's backend stays as it was
from .study_spec import StudySpec
from .study_summary import categorical

MAX_METRICS = 12


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("_") or "metric"


def _grid(n: int):
    cols = min(n, 3)
    rows = math.ceil(n / cols)
    fig = file_figure((4.2 * cols, 3.4 * rows))
    axes = fig.subplots(rows, cols, squeeze=False)
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    return fig, list(axes.flat[:n])


def plot_study(table: pd.DataFrame, spec: StudySpec, metrics: list[str], folder: Path) -> list[Path]:
    folder = Path(folder)
    ok = table[table["status"] == "completed"]
    metrics = metrics[:MAX_METRICS]
    written: list[Path] = []
    if ok.empty or not metrics:
        return written

    def save(fig, name: str) -> None:
        fig.tight_layout()
        path = folder / name
        fig.savefig(path, dpi=110)
        written.append(path)

    cats = categorical(spec)
    for m in metrics:
        if not cats:
            break
        fig, axes = _grid(len(cats))
        for ax, name in zip(axes, cats):
            labels = [lv.label for f in spec.factors if f.name == name for lv in f.levels]
            data = [ok.loc[ok[name] == lab, m].dropna().to_numpy(dtype=float) for lab in labels]
            ax.boxplot([d if len(d) else [np.nan] for d in data], tick_labels=[_label(x) for x in labels])
            ax.set_xlabel(name)
            ax.set_ylabel(m)
            ax.tick_params(axis="x", labelrotation=30 if len(labels) > 4 else 0)
            ax.grid(alpha=0.3)
        fig.suptitle(f"{spec.name}: {m} per level")
        save(fig, f"box_{_safe(m)}.png")
    for f in spec.factors:
        if f.kind not in ("uniform", "normal", "lognormal", "integers"):
            continue
        fig, axes = _grid(len(metrics))
        for ax, m in zip(axes, metrics):
            ax.scatter(ok[f.name], ok[m], s=12, alpha=0.7)
            ax.set_xlabel(f.name)
            ax.set_ylabel(m)
            ax.grid(alpha=0.3)
        fig.suptitle(f"{spec.name}: metrics against {f.name}")
        save(fig, f"scatter_{_safe(f.name)}.png")
    two = [f for f in spec.factors if not f.random and len(f.levels) > 1][:2]
    if len(two) == 2:
        fx, fy = two
        xs, ys = [lv.label for lv in fx.levels], [lv.label for lv in fy.levels]
        for m in metrics:
            means = ok.groupby([fy.name, fx.name])[m].mean()
            grid = np.array([[means.get((y, x), np.nan) for x in xs] for y in ys], dtype=float)
            fig = file_figure((1.2 * len(xs) + 3, 0.6 * len(ys) + 2.5))
            ax = fig.subplots()
            im = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis")
            ax.set_xticks(range(len(xs)), [_label(x) for x in xs])
            ax.set_yticks(range(len(ys)), [_label(y) for y in ys])
            ax.set_xlabel(fx.name)
            ax.set_ylabel(fy.name)
            if grid.size <= 200:
                lo, hi = np.nanmin(grid), np.nanmax(grid)
                for (i, j), v in np.ndenumerate(grid):
                    if np.isfinite(v):
                        bright = hi > lo and (v - lo) / (hi - lo) > 0.5       # viridis is light at the top
                        ax.text(j, i, f"{v:.3g}", ha="center", va="center", fontsize=8,
                                color="k" if bright else "w")
            fig.colorbar(im, ax=ax, label=f"mean {m}")
            ax.set_title(f"{spec.name}: mean {m}")
            save(fig, f"heatmap_{_safe(m)}.png")
    return written


def _label(x) -> str:
    return f"{x:.4g}" if isinstance(x, float) else str(x)
