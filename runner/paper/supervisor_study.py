"""The supervisor study (issue 15): does the fuzzy supervisor make indoor flight better than a fixed (mode,
configuration) choice, and when?

The study file (``diagrams/studies/indoor_supervisor.yaml``: missions x disturbance levels x controllers x
paired seeds) runs on the study runner (``quadflow study``, runner/studies/study.py). This module turns its table into
the answer: for each metric, the paired differences fixed choice minus supervisor over flights that share
mission, level and seed, with Student-t 95 % confidence intervals (the study runner's ``paired_ci``), per
disturbance level and per mission; a conclusion stated from those intervals whichever way they fall; box plots
of the main metrics per level; and the switch timeline of typical flights. One command runs the study and
writes the report:

    python -m quadflow.runner.paper.supervisor_study diagrams/studies/indoor_supervisor.yaml --out results/indoor_supervisor
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from quadflow.blocks.core.errors import DiagramError, QuadflowError

from ..studies.study_summary import paired_ci

ROOT = Path(__file__).resolve().parents[2]
STUDIES = ROOT / "diagrams" / "studies"
#: metric -> (label, unit scale, +1 if larger is better, -1 if smaller is better, 0 neither)
METRICS = {"cross_track_m": ("cross-track RMS (cm)", 100.0, -1), "max_cross_track_m": ("cross-track max (cm)", 100.0, -1),
           "attitude_rms_deg": ("attitude RMS (deg)", 1.0, -1), "min_clearance_m": ("min clearance (cm)", 100.0, +1),
           "contact": ("contacts (share of flights)", 1.0, -1), "effort_pct": ("control effort (% differential)", 1.0, -1),
           "waypoint_max_miss_m": ("worst waypoint miss (cm)", 100.0, -1),
           "altitude_rms_error_m": ("altitude RMS error (cm)", 100.0, -1),
           "mode_switches": ("mode switches", 1.0, 0), "config_switches": ("configuration switches", 1.0, 0),
           "max_disturbance_pct": ("max disturbance (%)", 1.0, 0)}
KEY = ("cross_track_m", "max_cross_track_m", "attitude_rms_deg", "min_clearance_m", "contact", "effort_pct")


def read_results(folder: Path):
    """The study folder's table (results.parquet), with the diagram factor named ``mission``."""
    import pandas as pd
    table = pd.read_parquet(Path(folder) / "results.parquet")
    table = table[table["status"] == "completed"].rename(columns={"diagram": "mission"})
    return table


def context(study_file: str | Path) -> dict:
    """What the report needs from the study file: name, description, missions, controllers, reference."""
    from ..studies.study_spec import load_study
    spec = load_study(study_file)
    ctrl = next((f for f in spec.factors if f.name == "controller"), None)
    if ctrl is None or ctrl.kind != "levels" or "controller" not in spec.paired:
        raise DiagramError("study: a supervisor study needs a paired 'controller' factor of named levels",
                           file=spec.file)
    names = [lv.label for lv in ctrl.levels]
    reference = spec.summary.get("reference", {}).get("controller", names[0])
    return {"name": spec.name, "description": spec.description, "missions": [Path(d) for d in spec.diagrams],
            "controllers": names, "overrides": {lv.label: lv.overrides for lv in ctrl.levels},
            "reference": reference, "confidence": float(spec.summary.get("confidence", 0.95))}


# ----------------------------------------------------------------------------------------------- statistics
def paired_differences(table, metric: str, reference: str, by: tuple = ("level",), confidence: float = 0.95):
    """Per group of ``by`` and per controller: the differences controller - reference over flights that share
    mission, level and seed: n, mean and its confidence interval (DataFrame)."""
    import pandas as pd
    keys = ["mission", "level", "seed"]
    ref = table[table["controller"] == reference].set_index(keys)[metric]
    out = []
    for ctrl in [c for c in table["controller"].unique() if c != reference]:
        other = table[table["controller"] == ctrl].set_index(keys)[metric]
        diff = (other - ref).dropna().reset_index()
        groups = diff.groupby(list(by)) if by else [((), diff)]
        for g, part in groups:
            ci = paired_ci(part[metric].to_numpy(dtype=float), confidence)
            row = dict(zip(by, g if isinstance(g, tuple) else (g,)))
            row.update({"controller": ctrl, "n": ci["n"], "mean": ci["mean_diff"], "low": ci["ci_low"],
                        "high": ci["ci_high"], "p": ci["p_value"]})
            out.append(row)
    frame = pd.DataFrame(out)
    return frame.sort_values(list(by)).reset_index(drop=True) if by and len(frame) else frame


def verdict(low: float, high: float, sense: int) -> str:
    """'better' / 'worse' for the fixed choice against the supervisor if the interval excludes 0, else 'same'."""
    if not (math.isfinite(low) and math.isfinite(high)) or sense == 0 or (low <= 0.0 <= high):
        return "same"
    return "better" if (high < 0.0) == (sense < 0) else "worse"


# ----------------------------------------------------------------------------------------------- the report
def _fmt(v: float, scale: float = 1.0, digits: int = 2) -> str:
    return "-" if not math.isfinite(v) else f"{v * scale:.{digits}f}"


def means_table(table, metrics, controllers) -> list[str]:
    lines = ["| level | controller | " + " | ".join(METRICS[m][0] for m in metrics) + " |",
             "|---|---|" + "---|" * len(metrics)]
    for level, part in table.groupby("level"):
        for ctrl in controllers:
            p = part[part["controller"] == ctrl]
            lines.append(f"| {level} | {ctrl} | " + " | ".join(_fmt(p[m].mean(), METRICS[m][1]) for m in metrics) + " |")
    return lines


def differences_table(table, metric, reference, confidence, by=("level",)) -> tuple[list[str], Any]:
    label, scale, sense = METRICS[metric]
    diffs = paired_differences(table, metric, reference, by, confidence)
    head = " | ".join(by) if by else "all"
    lines = [f"| {head} | controller | n | {label}: fixed - {reference}, mean [{confidence:.0%} CI] | fixed is |",
             "|---|---|---|---|---|"]
    for _, r in diffs.iterrows():
        g = " | ".join(str(r[b]) for b in by) if by else "all"
        lines.append(f"| {g} | {r['controller']} | {r['n']} | {_fmt(r['mean'], scale)} "
                     f"[{_fmt(r['low'], scale)}, {_fmt(r['high'], scale)}] | "
                     f"{verdict(r['low'], r['high'], sense)} |")
    return lines, diffs


def conclusion(table, spec: dict) -> list[str]:
    """Sentences from the confidence intervals: where a fixed choice beats the supervisor, where it loses."""
    ref, conf = spec["reference"], spec["confidence"]
    lines = []
    for level in sorted(table["level"].unique()):
        part = table[table["level"] == level]
        better, worse = [], []
        for metric in KEY:
            label, scale, sense = METRICS[metric]
            d = paired_differences(part, metric, ref, (), conf)
            for _, r in d.iterrows():
                v = verdict(r["low"], r["high"], sense)
                text = f"{r['controller']} on {label} ({_fmt(r['mean'], scale)} [{_fmt(r['low'], scale)}, " \
                       f"{_fmt(r['high'], scale)}])"
                (better if v == "better" else worse if v == "worse" else []).append(text)
        sw = part[part["controller"] == ref]
        lines.append(f"- Level {level}: the supervisor switched the configuration {sw['config_switches'].mean():.1f} and "
                     f"the mode {sw['mode_switches'].mean():.1f} times a flight on average (max disturbance read "
                     f"{sw['max_disturbance_pct'].max():.1f} %). Fixed choices significantly better than it: "
                     + ("; ".join(better) if better else "none") + ". Significantly worse: "
                     + ("; ".join(worse) if worse else "none") + ".")
    return lines


def report(table, spec: dict, wall_s: float, out: Path, figures: bool = True, workers: str = "") -> Path:
    """Write study.md (conclusion, means, paired differences per level and per mission) and the box plots
    into ``out``; ``table`` is the study runner's table (:func:`read_results`), ``spec`` its :func:`context`."""
    out.mkdir(parents=True, exist_ok=True)
    ctrls = spec["controllers"]
    metrics = [m for m in METRICS if m in table.columns]
    levels = sorted(table["level"].unique())
    seeds = table["sample"].nunique()
    lines = [f"# Study {spec['name']}: does the supervisor make indoor flight better?", "",
             " ".join(str(spec["description"]).split()), "",
             f"{len(table)} flights ({table['mission'].nunique()} missions x {len(levels)} levels x {len(ctrls)} "
             f"controllers x {seeds} seeds each) in {wall_s:.0f} s of wall time (the study runner's run phase, {workers}). Paired: every controller flew the same "
             f"missions, levels and seeds; differences are fixed choice minus {spec['reference']} over those pairs, "
             f"with Student-t {spec['confidence']:.0%} confidence intervals; 'better'/'worse' only where the "
             f"interval excludes zero.", "", "## Conclusion", ""]
    lines += conclusion(table, spec)
    lines += ["", "## Means per level and controller", ""] + means_table(table, metrics, ctrls)
    for metric in KEY:
        lines += ["", f"## {METRICS[metric][0]}: paired differences per level", ""]
        lines += differences_table(table, metric, spec["reference"], spec["confidence"])[0]
    for metric in ("cross_track_m", "contact"):
        lines += ["", f"## {METRICS[metric][0]}: paired differences per mission (all levels)", ""]
        lines += differences_table(table, metric, spec["reference"], spec["confidence"], ("mission",))[0]
    if figures:
        boxplots(table, ctrls, out / "study_boxplots.png")
        lines += ["", "![box plots](study_boxplots.png)"]
    path = out / "study.md"
    path.write_text("\n".join(lines) + "\n")
    return path


# ----------------------------------------------------------------------------------------------- plots
def boxplots(table, controllers, png: Path, metrics=("cross_track_m", "attitude_rms_deg", "min_clearance_m")) -> Path:
    """One row per metric, one panel per disturbance level, one box per controller."""
    from ..results.plots import _pyplot
    plt = _pyplot()
    levels = sorted(table["level"].unique())
    fig, axes = plt.subplots(len(metrics), len(levels), figsize=(2.6 * len(levels) + 1, 2.6 * len(metrics)),
                             squeeze=False, sharey="row")
    for i, metric in enumerate(metrics):
        label, scale, _ = METRICS[metric]
        for j, level in enumerate(levels):
            ax = axes[i][j]
            part = table[table["level"] == level]
            data = [part[part["controller"] == c][metric].to_numpy() * scale for c in controllers]
            ax.boxplot(data, showfliers=True)
            ax.set_xticks(range(1, len(controllers) + 1), [c.replace("_", "\n") for c in controllers], fontsize=7)
            ax.grid(True, alpha=0.3)
            if i == 0:
                ax.set_title(f"level {level}", fontsize=9)
            if j == 0:
                ax.set_ylabel(label, fontsize=8)
    fig.suptitle("Supervisor against the fixed (mode, configuration) choices, per disturbance level", fontsize=10)
    fig.tight_layout()
    fig.savefig(png, dpi=100)
    plt.close(fig)
    return png


def switch_timeline(mission: Path, overrides: dict[str, str], png: Path, title: str) -> Path:
    """One supervised flight: the supervisor's mode and configuration, the disturbance it reads and the
    clearance to the nearest wall or ceiling, against time."""
    from ..run.simulate import simulate
    from ..results.plots import _pyplot
    res = simulate(mission, overrides)
    t = res.time
    plt = _pyplot()
    fig, axes = plt.subplots(3, 1, figsize=(8, 6), sharex=True)
    axes[0].step(t, res["vehicle.mode"], where="post", label="mode (1 Aerobatic)")
    axes[0].step(t, np.asarray(res["vehicle.config"]) + 0.02, where="post", label="configuration (1 X)")
    axes[0].set_yticks([0, 1])
    axes[0].legend(fontsize=8, loc="upper right")
    axes[1].plot(t, res["vehicle.disturbance"], label="disturbance read by the EKF (%)")
    axes[1].axhline(20.0, color="red", lw=0.8, ls="--", label="threshold 20 %")
    axes[1].legend(fontsize=8, loc="upper right")
    clear = np.asarray(res["vehicle.clearance"], dtype=float)
    axes[2].plot(t, np.where(np.isfinite(clear), clear, np.nan), label="clearance (m)")
    axes[2].plot(t, np.asarray(res["vehicle.position"])[:, 2], label="height (m)")
    axes[2].legend(fontsize=8, loc="upper right")
    axes[2].set_xlabel("time (s)")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(png, dpi=100)
    plt.close(fig)
    return png


def timelines(table, spec: dict, out: Path) -> list[str]:
    """The switch timelines of two typical supervised flights: the square and dash (where the supervisor acts:
    it has the only demands beyond 45 deg; else the first mission) at the middle level (2), and the wall pass
    (if studied) at the test-probe level (4), each with the study's first seed of that cell."""
    names = []
    sup = dict(spec["overrides"][spec["reference"]])
    levels = sorted(int(v) for v in table["level"].unique())

    def seed_of(mission: Path, level: int) -> str:      # the seed the study flew first in that cell
        cell = table[(table["mission"] == mission.stem) & (table["level"] == level)]
        return str(int(cell.sort_values("sample")["seed"].iloc[0]))
    first = next((m for m in spec["missions"] if m.stem == "square_dash"), spec["missions"][0])
    mid = 2 if 2 in levels else levels[0]
    seed = seed_of(first, mid)
    switch_timeline(first, {"level": str(mid), "seed": seed, **sup}, out / "switch_timeline.png",
                    f"{first.stem}, level {mid}, seed {seed}: the supervisor's choices")
    names.append("switch_timeline.png")
    wall = [m for m in spec["missions"] if m.stem == "wall_pass"]
    if wall and 4 in levels:
        seed = seed_of(wall[0], 4)
        switch_timeline(wall[0], {"level": "4", "seed": seed, **sup}, out / "switch_timeline_probe.png",
                        f"wall_pass, level 4 (test probe near the wall), seed {seed}")
        names.append("switch_timeline_probe.png")
    return names


def write_report(study_file: str | Path, folder: Path, figures: bool = True) -> Path:
    """The supervisor report of a finished study in ``folder``: study.md, its plots and the timelines."""
    import json
    table = read_results(folder)
    spec = context(study_file)
    sessions = json.loads((Path(folder) / "study.json").read_text())["sessions"]
    wall = sum(float(x.get("run_phase_s", 0.0)) for x in sessions)
    workers = ", ".join(f"{x['cluster']['workers']} workers" for x in sessions if x.get("cluster"))
    md = report(table, spec, wall, folder, figures, workers)
    if figures:
        pngs = timelines(table, spec, folder)
        with md.open("a") as fh:
            fh.write("\n## Switch timelines\n\n" + "\n".join(f"![{p}]({p})" for p in pngs) + "\n")
    return md


def run(study_file: str | Path, folder: Path, workers: int | None = None, progress: bool = False,
        figures: bool = True) -> Path:
    """Run the study on the study runner (replacing an earlier one in ``folder``) and write its report."""
    from ..studies.study import study
    study(study_file, folder, workers=workers, overwrite=True, progress=progress, plots=figures)
    return write_report(study_file, folder, figures)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m quadflow.runner.paper.supervisor_study",
                                description="Run a supervisor study file (default diagrams/studies/indoor_supervisor"
                                            ".yaml) on the study runner and write study.md (the paired comparison "
                                            "and its conclusion) with the plots; --report-only rewrites the report "
                                            "of a finished study.")
    p.add_argument("file", nargs="?", default=str(STUDIES / "indoor_supervisor.yaml"))
    p.add_argument("--out", default="results/indoor_supervisor", metavar="DIR")
    p.add_argument("--workers", "--jobs", type=int, default=None, help="worker processes (default: one per core)")
    p.add_argument("--report-only", action="store_true", help="only write the report of the study in --out")
    args = p.parse_args(argv)
    try:
        started = time.perf_counter()
        if args.report_only:
            md = write_report(args.file, Path(args.out))
        else:
            md = run(args.file, Path(args.out), args.workers, progress=sys.stderr.isatty())
    except (QuadflowError, FileNotFoundError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2 if isinstance(exc, (DiagramError, FileNotFoundError)) else 1
    print(f"wrote {md} in {time.perf_counter() - started:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
