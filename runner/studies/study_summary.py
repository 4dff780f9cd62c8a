"""Summaries of a study's table: per metric and factor level, and paired differences with a confidence interval.

``summary.csv``: for every categorical factor (grid, levels, choice) and level, and for all runs together
(factor ``(all)``): the number of runs, how many did not complete, and the mean, standard deviation (n - 1),
minimum, 5/25/50/75/95 % quantiles and maximum of each metric over the completed runs.

``paired.csv``: for each paired factor, each level against the reference level (the study's
``summary.reference``, else the first level): the differences level - reference of runs that match in every
other grid factor and in the sample (so in their draws and seeds), over all such pairs and within each level of
the ``summary.by`` factors: n, mean, standard deviation, the Student-t confidence interval of the mean
difference and the two-sided p-value of the paired t-test."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from .study_spec import StudySpec

QUANTILES = (0.05, 0.25, 0.5, 0.75, 0.95)


def categorical(spec: StudySpec) -> list[str]:
    return [f.name for f in spec.factors if f.kind in ("grid", "levels", "choice") and len(f.levels) > 1]


def _stats(values: np.ndarray) -> dict:
    v = values[np.isfinite(values)]
    out = {"n": int(len(v)), "mean": float(np.mean(v)) if len(v) else math.nan,
           "std": float(np.std(v, ddof=1)) if len(v) > 1 else math.nan,
           "min": float(np.min(v)) if len(v) else math.nan}
    for q in QUANTILES:
        out[f"q{int(round(q * 100)):02d}"] = float(np.quantile(v, q)) if len(v) else math.nan
    out["max"] = float(np.max(v)) if len(v) else math.nan
    return out


def level_summary(table: pd.DataFrame, spec: StudySpec, metrics: list[str]) -> pd.DataFrame:
    rows = []
    groups: list[tuple[str, object, pd.DataFrame]] = [("(all)", "(all)", table)]
    for name in categorical(spec):
        labels = [lv.label for f in spec.factors if f.name == name for lv in f.levels]
        for label in labels:
            groups.append((name, label, table[table[name] == label]))
    for factor, level, part in groups:
        ok = part[part["status"] == "completed"]
        for m in metrics:
            rows.append({"factor": factor, "level": level, "metric": m, "runs": len(part),
                         "not_completed": int((part["status"] != "completed").sum()),
                         **_stats(ok[m].to_numpy(dtype=float))})
    return pd.DataFrame(rows)


def paired_ci(d: np.ndarray, confidence: float) -> dict:
    """Mean of paired differences with its Student-t interval and the paired t-test's two-sided p-value."""
    d = d[np.isfinite(d)]
    n = len(d)
    out = {"n": n, "mean_diff": float(np.mean(d)) if n else math.nan,
           "std_diff": float(np.std(d, ddof=1)) if n > 1 else math.nan,
           "ci_low": math.nan, "ci_high": math.nan, "p_value": math.nan}
    if n > 1:
        from scipy import stats          # here: a study without paired factors does not pay its import
        se = out["std_diff"] / math.sqrt(n)
        half = float(stats.t.ppf(0.5 + confidence / 2, n - 1)) * se
        out.update(ci_low=out["mean_diff"] - half, ci_high=out["mean_diff"] + half)
        if se > 0:
            out["p_value"] = float(2 * stats.t.sf(abs(out["mean_diff"]) / se, n - 1))
        else:
            out["p_value"] = 1.0 if out["mean_diff"] == 0 else 0.0
    return out


def paired_differences(table: pd.DataFrame, spec: StudySpec, metrics: list[str]) -> pd.DataFrame:
    conf = spec.summary["confidence"]
    grid = [f for f in spec.factors if not f.random]
    rows = []
    for name in spec.paired:
        factor = next(f for f in grid if f.name == name)
        labels = [lv.label for lv in factor.levels]
        ref = spec.summary["reference"].get(name, labels[0])
        keys = ["sample"] + [f.name for f in grid if f.name != name]
        ok = table[table["status"] == "completed"]
        base = ok[ok[name] == ref].set_index(keys)
        for label in labels:
            if label == ref:
                continue
            other = ok[ok[name] == label].set_index(keys)
            both = other.join(base.add_suffix("__ref"), how="inner")
            for by in [None] + [b for b in spec.summary["by"] if b != name]:
                parts = [("(all)", both)] if by is None else [
                    (lv, both[both.index.get_level_values(by) == lv]) for lv in
                    [x.label for f in grid if f.name == by for x in f.levels]]
                for by_level, part in parts:
                    for m in metrics:
                        d = part[m].to_numpy(dtype=float) - part[m + "__ref"].to_numpy(dtype=float)
                        rows.append({"factor": name, "level": label, "reference": ref, "by": by or "(all)",
                                     "by_level": by_level, "metric": m, "confidence": conf,
                                     **paired_ci(d, conf)})
    return pd.DataFrame(rows)


def write_summaries(table: pd.DataFrame, spec: StudySpec, metrics: list[str], folder: Path) -> list[Path]:
    written = []
    summary = level_summary(table, spec, metrics)
    path = Path(folder) / "summary.csv"
    summary.to_csv(path, index=False)
    written.append(path)
    if spec.paired:
        paired = paired_differences(table, spec, metrics)
        path = Path(folder) / "paired.csv"
        paired.to_csv(path, index=False)
        written.append(path)
    return written
