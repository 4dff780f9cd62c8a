"""The supervisor study's analysis (runner/paper/supervisor_study.py) on hand-made tables, and its study files."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from quadflow.runner.paper import supervisor_study as ss
from quadflow.runner.studies.study_spec import load_study

STUDIES = Path(__file__).resolve().parents[2] / "diagrams" / "studies"


def table(diffs: dict[str, list[float]], base: list[float], metric: str = "cross_track_m"):
    """Pairs on (mission, level, seed): the supervisor's values ``base``, each controller's base + diff."""
    rows = []
    for i, b in enumerate(base):
        key = {"mission": f"m{i % 2}", "level": i % 3, "seed": i, "sample": 0}
        rows.append({**key, "controller": "supervisor", metric: b})
        for ctrl, d in diffs.items():
            rows.append({**key, "controller": ctrl, metric: b + d[i]})
    return pd.DataFrame(rows)


def test_paired_differences_are_the_student_t_interval_of_the_pairs():
    d = [0.01, 0.03, 0.02, 0.04, 0.00, 0.02]
    t = table({"stable_x": d}, [0.05, 0.02, 0.08, 0.03, 0.04, 0.06])
    got = ss.paired_differences(t, "cross_track_m", "supervisor", (), 0.95).iloc[0]
    # by hand: mean, s / sqrt(n), t(0.975, n - 1)
    n, mean, sd = 6, np.mean(d), np.std(d, ddof=1)
    half = stats.t.ppf(0.975, n - 1) * sd / math.sqrt(n)
    assert got["n"] == n and got["mean"] == pytest.approx(mean)
    assert (got["low"], got["high"]) == pytest.approx((mean - half, mean + half))


def test_pairs_match_on_mission_level_and_seed():
    # the controller's row for seed 3 is missing: that pair drops out, the others stay paired
    t = table({"stable_x": [1.0, 2.0, 3.0, 4.0]}, [0.0, 0.0, 0.0, 0.0])
    t = t[~((t["controller"] == "stable_x") & (t["seed"] == 3))]
    got = ss.paired_differences(t, "cross_track_m", "supervisor", (), 0.95).iloc[0]
    assert got["n"] == 3 and got["mean"] == pytest.approx(2.0)


@pytest.mark.parametrize("low,high,sense,expected", [
    (-0.3, -0.1, -1, "better"),    # smaller is better and the fixed choice is smaller
    (0.1, 0.3, -1, "worse"),
    (-0.1, 0.2, -1, "same"),       # the interval holds zero
    (0.1, 0.3, +1, "better"),      # larger is better (clearance)
    (0.1, 0.3, 0, "same"),         # switches: neither
    (math.nan, math.nan, -1, "same"),
])
def test_verdict(low, high, sense, expected):
    assert ss.verdict(low, high, sense) == expected


def test_conclusion_states_both_directions():
    n = 8
    rng = np.random.default_rng(1)
    base = rng.uniform(0.02, 0.05, n)
    t = table({"stable_x": list(-0.01 + 0.001 * rng.standard_normal(n)),       # clearly smaller: better
               "aerobatic_x": list(0.02 + 0.001 * rng.standard_normal(n)),      # clearly larger: worse
               "stable_plus": list(0.01 * rng.standard_normal(n))}, list(base))  # noise: neither
    for m in ss.KEY:
        if m != "cross_track_m":
            t[m] = 0.0
    t["config_switches"] = 0.0
    t["mode_switches"] = 0.0
    t["max_disturbance_pct"] = 1.0
    t["level"] = 2
    text = " ".join(ss.conclusion(t, {"reference": "supervisor", "confidence": 0.95}))
    better = text[text.index("better than it:"):text.index("Significantly worse")]
    worse = text[text.index("Significantly worse"):]
    assert "stable_x on cross-track RMS" in better and "aerobatic_x" not in better
    assert "aerobatic_x on cross-track RMS" in worse and "stable_plus" not in text


@pytest.mark.parametrize("name,runs", [("indoor_supervisor.yaml", 500), ("indoor_supervisor_quick.yaml", 40)])
def test_study_files(name, runs):
    spec = load_study(STUDIES / name)
    cells = spec.samples
    for f in spec.factors:                  # the list of missions is the 'diagram' factor
        if f.kind in ("grid", "levels"):
            cells *= len(f.levels)
    assert cells == runs
    assert spec.paired == ["controller"]
    ctx = ss.context(STUDIES / name)
    assert ctx["controllers"] == ["supervisor", "stable_plus", "stable_x", "aerobatic_plus", "aerobatic_x"]
    assert ctx["reference"] == "supervisor"
    # every controller is one of the missions' controller indices (0 the supervisor, 1-4 fixed choices)
    assert [ctx["overrides"][c]["controller"] for c in ctx["controllers"]] == ["0", "1", "2", "3", "4"]
