"""The supervisor study's statistics (runner/paper/inference.py) on hand-made tables, against closed forms and
direct scipy/statsmodels calls."""
from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from quadflow.runner.paper import inference


def table_of(diffs: dict[str, list[float]], base: float = 1.0, level=0) -> pd.DataFrame:
    """Two controllers, the reference at ``base`` everywhere, the arm at base + d for each mission's seeds."""
    rows = []
    for mission, ds in diffs.items():
        for seed, d in enumerate(ds):
            rows.append({"mission": mission, "level": level, "seed": seed, "controller": "ref", "x": base})
            rows.append({"mission": mission, "level": level, "seed": seed, "controller": "arm", "x": base + d})
    return pd.DataFrame(rows)


def test_sixteen_identical_pairs_of_twenty_are_not_five_missions_of_evidence():
    # 5 missions x 4 seeds; only one mission's four flights differ, by nearly the same amount
    diffs = {"m1": [0.10, 0.12, 0.09, 0.11], "m2": [0.0] * 4, "m3": [0.0] * 4, "m4": [0.0] * 4, "m5": [0.0] * 4}
    pairs = inference.paired(table_of(diffs), "x", "ref", "arm")
    assert len(pairs) == 20 and int((pairs["d"] == 0).sum()) == 16
    flights = inference.flights_t(pairs)
    assert flights["p"] == pytest.approx(stats.ttest_1samp(pairs["d"], 0.0).pvalue, rel=1e-12)
    assert flights["p"] < 0.05                       # over flights, the 16 zeros look like evidence
    unit = inference.missions_as_unit(pairs)
    # mission means [a, 0, 0, 0, 0]: mean a/5, sd a/sqrt(5), se a/5, so t = 1 on 4 degrees of freedom whatever a;
    # the t(4) cdf in closed form: F(t) = 1/2 + (t/sqrt(4+t^2)) (3/4) (1 - t^2/(3 (4+t^2)))
    x = 1.0 / math.sqrt(5.0)
    p_t1 = 2.0 * (1.0 - (0.5 + x * 0.75 * (1.0 - 1.0 / 15.0)))
    assert unit["n"] == 5 and unit["flights"] == 20
    assert unit["p"] == pytest.approx(p_t1, rel=1e-9)
    assert unit["mean"] == pytest.approx(0.105 / 5)
    half = stats.t.ppf(0.975, 4) * (0.105 / 5)
    assert (unit["low"], unit["high"]) == pytest.approx((0.021 - half, 0.021 + half), rel=1e-9)
    assert unit["relative_pct"] == pytest.approx(100 * 0.021 / 1.0)


def test_equivalence_is_two_one_sided_t_tests_against_the_margin():
    diffs = {f"m{i}": [d] for i, d in enumerate([0.002, -0.001, 0.0015, 0.0005, -0.0005, 0.001])}
    pairs = inference.paired(table_of(diffs), "x", "ref", "arm")
    margin = 0.005
    unit = inference.missions_as_unit(pairs, margin=margin)
    d = pairs.groupby("mission")["d"].mean().to_numpy()
    n, m, se = len(d), d.mean(), d.std(ddof=1) / math.sqrt(len(d))
    p_low = stats.t.sf((m + margin) / se, n - 1)          # H0: mean <= -margin
    p_high = stats.t.cdf((m - margin) / se, n - 1)        # H0: mean >= +margin
    assert unit["p_tost"] == pytest.approx(max(p_low, p_high), rel=1e-9)
    assert inference.verdict(unit["mean"], 1.0, unit["p_tost"], -1) == "equivalent"
    wide = inference.missions_as_unit(pairs, margin=0.0005)
    assert wide["p_tost"] > 0.05
    assert inference.verdict(wide["mean"], 1.0, wide["p_tost"], -1) == "inconclusive"


def test_a_quarter_against_three_quarters_is_exact_mcnemar_p_one_half():
    # four twins: the reference's one event coincides with one of the arm's three; two discordant, both the arm's
    rows = []
    for seed, (r, a) in enumerate([(1, 1), (0, 1), (0, 1), (0, 0)]):
        rows += [{"mission": "m", "level": 1, "seed": seed, "controller": "ref", "crashed": r},
                 {"mission": "m", "level": 1, "seed": seed, "controller": "arm", "crashed": a}]
    res = inference.mcnemar_exact(inference.paired(pd.DataFrame(rows), "crashed", "ref", "arm"))
    assert (res["ref_share"], res["arm_share"]) == (0.25, 0.75)
    assert (res["ref_only"], res["arm_only"]) == (0, 2)
    assert res["p"] == pytest.approx(2 * 0.5 ** 2)                # exact binomial: 2 P(X <= 0 | n=2, 1/2)
    assert res["p"] == pytest.approx(stats.binomtest(0, 2, 0.5).pvalue)
    ci = stats.binomtest(3, 4).proportion_ci(confidence_level=0.95, method="exact")   # Clopper-Pearson
    assert (res["arm_low"], res["arm_high"]) == pytest.approx((ci.low, ci.high))
    assert res["ref_low"] == pytest.approx(stats.beta.ppf(0.025, 1, 4))       # k = 1 of 4: Beta(k, n - k + 1)
    # the t-interval on the shares that this replaces would call the same table far more certain
    assert stats.ttest_1samp([0, 1, 1, 0], 0).pvalue < res["p"]


def test_holm_and_benjamini_hochberg_by_hand():
    p = [0.01, 0.04, 0.03]
    # Holm: sorted 0.01 x 3, 0.03 x 2, 0.04 x 1, made monotone: 0.03, 0.06, 0.06
    assert inference.adjust(p, "holm") == pytest.approx([0.03, 0.06, 0.06])
    # BH: 0.01 x 3/1, 0.03 x 3/2, 0.04 x 3/3, made monotone from the top: 0.03, 0.04, 0.04
    assert inference.adjust(p, "fdr_bh") == pytest.approx([0.03, 0.04, 0.04])
    out = inference.adjust([0.01, math.nan, 0.02], "holm")
    assert math.isnan(out[1]) and out[[0, 2]] == pytest.approx([0.02, 0.02])


def test_mixed_model_on_a_balanced_table_is_the_one_way_random_effects_anova():
    rng = np.random.default_rng(4)
    g, k = 6, 5
    effects = rng.normal(0.0, 0.3, g)
    diffs = {f"m{i}": list(0.2 + effects[i] + rng.normal(0.0, 0.1, k)) for i in range(g)}
    pairs = inference.paired(table_of(diffs), "x", "ref", "arm")
    fit = inference.mixed_model(pairs)
    d = pairs.pivot(index="mission", columns="seed", values="d").to_numpy()
    grand = d.mean()
    msb = k * np.sum((d.mean(axis=1) - grand) ** 2) / (g - 1)
    msw = np.sum((d - d.mean(axis=1, keepdims=True)) ** 2) / (g * (k - 1))
    assert msb > msw                                  # the between-mission component is positive
    se = math.sqrt(msb / (g * k))                     # REML = ANOVA for a balanced design: Var(mean) = MSB / N
    z = stats.norm.ppf(0.975)
    assert fit["mean"] == pytest.approx(grand, rel=1e-6)
    assert (fit["low"], fit["high"]) == pytest.approx((grand - z * se, grand + z * se), rel=1e-4)
    assert fit["var_residual"] == pytest.approx(msw, rel=1e-4)
    assert fit["var_mission"] == pytest.approx((msb - msw) / k, rel=1e-3)
    assert not fit["error"]


def test_verdicts_follow_the_adjusted_p_and_the_sense():
    assert inference.verdict(-0.3, 0.01, math.nan, -1) == "better"
    assert inference.verdict(-0.3, 0.01, math.nan, +1) == "worse"
    assert inference.verdict(-0.3, 0.2, math.nan, -1) == "inconclusive"
    assert inference.verdict(0.0, 0.2, 0.01, -1) == "equivalent"


def test_segments_follow_from_the_cumulative_rms():
    # a signal's RMS over three equal thirds (by hand) against the RMS over the first one, two and three thirds
    x = np.concatenate([np.full(100, 1.0), np.full(100, 3.0), np.full(100, 2.0)])
    cum = [math.sqrt(np.mean(x[: 100 * k] ** 2)) for k in (1, 2, 3)]
    t = pd.DataFrame([{"c1": cum[0], "c2": cum[1], "c3": cum[2]}])
    seg = inference.segments_from_cumulative(t, ["c1", "c2", "c3"])
    assert seg.loc[0, ["seg1", "seg2", "seg3"]].tolist() == pytest.approx([1.0, 3.0, 2.0])
    assert inference.combined(seg, ["seg1", "seg2", "seg3"])[0] == pytest.approx(cum[2])


def test_the_oracle_is_never_worse_than_the_best_fixed_arm_on_any_segment():
    rng = np.random.default_rng(11)
    arms = ["a", "b", "c"]
    rows = []
    for mission in ("m1", "m2"):
        for level in (1, 2):
            for seed in range(4):
                for arm in arms + ["supervisor"]:
                    rows.append({"mission": mission, "level": level, "seed": seed, "controller": arm,
                                 **{f"seg{k}": rng.uniform(0.01, 0.05) for k in (1, 2, 3)}})
    t = pd.DataFrame(rows)
    t.loc[(t["controller"] == "b") & (t["seed"] == 3) & (t["mission"] == "m1"), "seg2"] = math.nan   # a crash
    segs = ["seg1", "seg2", "seg3"]
    choices, flights = inference.oracle(t, arms, segs)
    assert len(choices) == 2 * 2 * 3
    for _, r in choices.iterrows():
        cell = t[(t["mission"] == r["mission"]) & (t["level"] == r["level"]) & t["controller"].isin(arms)]
        wide = cell.pivot(index="seed", columns="controller", values=segs)
        complete = wide.dropna()[r["segment"]]                 # the seeds every arm flew to the end
        by_hand = complete.mean(axis=0)
        assert r["arm"] == by_hand.idxmin() and r["mean"] == pytest.approx(by_hand.min())
        for a in arms:                                  # never worse than any fixed arm on this segment
            assert r["mean"] <= by_hand[a] + 1e-15
        mine = flights[(flights["mission"] == r["mission"]) & (flights["level"] == r["level"])]
        assert mine[r["segment"]].mean() == pytest.approx(by_hand.min())
    # the oracle's flight is its segments combined
    assert flights["combined"].to_numpy() == pytest.approx(np.sqrt((flights[segs] ** 2).mean(axis=1)).to_numpy())
