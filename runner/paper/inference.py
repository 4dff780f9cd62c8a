"""Inference for a paired study of controllers: what a difference between two arms is, and how sure.

Every flight of one arm has a twin in the reference arm (same mission, level and seed). The tests here are the
ones the supervisor study reports, each from a well-kept library:

* :func:`paired` - the twins side by side: the reference's value, the arm's, and the difference arm - reference.
* :func:`missions_as_unit` - the mission is the unit: the mean difference of each mission (over its seeds and
  levels), then a one-sample t over the missions (scipy.stats.ttest_1samp), its interval, the equivalence test
  against a margin stated beforehand (two one-sided tests, statsmodels DescrStatsW.ttost_mean), and the effect
  relative to the reference's mean. Flights of one mission are not independent replicates of the claim "in
  indoor missions", so many identical flights cannot make a small effect significant.
* :func:`mixed_model` - the same question on every flight: statsmodels MixedLM of the difference on an
  intercept, the mission a random intercept and the (mission, level) cell a variance component nested in it,
  the seeds the residual.
* :func:`flights_t` - the paired t over flights (scipy.stats.ttest_1samp), used within one mission only.
* :func:`mcnemar_exact` - binary outcomes (a crash, a contact): the exact McNemar test on the discordant twins
  (statsmodels.stats.contingency_tables.mcnemar, exact=True), each share with its exact Clopper-Pearson
  interval; never a t-interval on shares.
* :func:`adjust` - Holm or Benjamini-Hochberg over a family of tests (statsmodels.stats.multitest).
* :func:`verdict` - 'better' or 'worse' only where the adjusted p is below alpha; 'equivalent' only where the
  two one-sided tests reject a difference beyond the stated margin; else 'inconclusive'.
"""
from __future__ import annotations

import math
import warnings

import numpy as np

KEYS = ("mission", "level", "seed")


def paired(table, metric: str, reference: str, arm: str, keys=KEYS, factor: str = "controller"):
    """The twins of ``arm`` and ``reference`` (a DataFrame: ``keys``, ``ref``, ``arm``, ``d`` = arm - ref);
    pairs with a missing value on either side are dropped."""
    import pandas as pd
    keys = [k for k in keys if k in table.columns]
    ref = table[table[factor] == reference].set_index(keys)[metric].rename("ref")
    other = table[table[factor] == arm].set_index(keys)[metric].rename("arm")
    both = pd.concat([ref, other], axis=1, join="inner").dropna().reset_index()
    both["d"] = both["arm"] - both["ref"]
    return both


def missions_as_unit(pairs, confidence: float = 0.95, margin: float | None = None) -> dict:
    """Mission means of the differences, then a t over missions: n (missions), mean, its interval, p, the TOST
    p against +-margin (NaN without one), and the relative effect (mean / mean of the reference, percent)."""
    per = pairs.groupby("mission")[["d", "ref"]].mean()
    d = per["d"].to_numpy(dtype=float)
    n = len(d)
    out = {"unit": "mission", "n": n, "flights": int(len(pairs)), "mean": float(np.mean(d)) if n else math.nan,
           "low": math.nan, "high": math.nan, "p": math.nan, "p_tost": math.nan, "margin": margin,
           "ref_mean": float(per["ref"].mean()) if n else math.nan}
    out["relative_pct"] = 100.0 * out["mean"] / out["ref_mean"] if n and out["ref_mean"] else math.nan
    if n < 2:
        return out
    return _one_sample_t(out, d, confidence, margin)


def _one_sample_t(out: dict, d, confidence: float, margin: float | None) -> dict:
    """``out`` with the t interval and p of the differences d (two or more) against 0 and the TOST p within
    +-margin (statsmodels, scipy); differences all equal leave no spread to test against."""
    from scipy import stats
    from statsmodels.stats.weightstats import DescrStatsW
    if float(np.std(d, ddof=1)) == 0.0:
        out.update(low=out["mean"], high=out["mean"], p=1.0 if out["mean"] == 0 else 0.0)
        if margin is not None:
            out["p_tost"] = 0.0 if abs(out["mean"]) < margin else 1.0
        return out
    ds = DescrStatsW(d)
    low, high = ds.tconfint_mean(alpha=1 - confidence)
    out.update(low=float(low), high=float(high), p=float(stats.ttest_1samp(d, 0.0).pvalue))
    if margin is not None:
        out["p_tost"] = float(ds.ttost_mean(-margin, margin)[0])
    return out


def flights_t(pairs, confidence: float = 0.95, margin: float | None = None) -> dict:
    """The paired t over flights (scipy): n, mean, interval, p, TOST p, relative effect. For the flights of
    one mission, where the seeds are the replicates."""
    d = pairs["d"].to_numpy(dtype=float)
    n = len(d)
    ref_mean = float(pairs["ref"].mean()) if n else math.nan
    out = {"unit": "flight", "n": n, "flights": n, "mean": float(np.mean(d)) if n else math.nan,
           "low": math.nan, "high": math.nan, "p": math.nan, "p_tost": math.nan, "margin": margin,
           "ref_mean": ref_mean}
    out["relative_pct"] = 100.0 * out["mean"] / ref_mean if n and ref_mean else math.nan
    if n < 2:
        return out
    return _one_sample_t(out, d, confidence, margin)


def mixed_model(pairs, confidence: float = 0.95) -> dict:
    """statsmodels MixedLM of d on an intercept: mission a random intercept, the (mission, level) cell a
    variance component in it (when there is more than one level), seeds the residual. Returns the intercept
    (the mean difference), its Wald interval and p, and the variance parts; ``error`` says why there is no fit
    (e.g. every difference zero: the model's likelihood has no maximum)."""
    from statsmodels.regression.mixed_linear_model import MixedLM
    out = {"mean": math.nan, "low": math.nan, "high": math.nan, "p": math.nan, "var_mission": math.nan,
           "var_residual": math.nan, "error": ""}
    d = pairs["d"].to_numpy(dtype=float)
    if len(d) < 3 or pairs["mission"].nunique() < 2 or float(np.std(d)) == 0.0:
        out["error"] = "too few flights, missions or no spread"
        return out
    data = pairs.assign(level=pairs["level"].astype(str)) if "level" in pairs else pairs
    vc = {"cell": "0 + C(level)"} if "level" in pairs and pairs["level"].nunique() > 1 else None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            model = MixedLM.from_formula("d ~ 1", data=data, groups="mission", re_formula="1", vc_formula=vc)
            fit = model.fit(reml=True, method=["lbfgs", "powell"])
        low, high = fit.conf_int(alpha=1 - confidence).iloc[0]
        out.update(mean=float(fit.fe_params.iloc[0]), low=float(low), high=float(high),
                   p=float(fit.pvalues.iloc[0]), var_mission=float(fit.cov_re.iloc[0, 0]),
                   var_residual=float(fit.scale))
    except (ValueError, IndexError, np.linalg.LinAlgError) as exc:
        out["error"] = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    return out


def mcnemar_exact(pairs) -> dict:
    """Binary twins (1 the event, 0 none): the shares of each arm, b = reference only, c = arm only, and the
    exact McNemar p (the binomial test of b against b + c, statsmodels)."""
    from statsmodels.stats.contingency_tables import mcnemar
    ref = (pairs["ref"].to_numpy(dtype=float) > 0.5).astype(int)
    arm = (pairs["arm"].to_numpy(dtype=float) > 0.5).astype(int)
    n = len(ref)
    b = int(np.sum((ref == 1) & (arm == 0)))
    c = int(np.sum((ref == 0) & (arm == 1)))
    both = int(np.sum((ref == 1) & (arm == 1)))
    table = [[both, b], [c, n - both - b - c]]
    p = float(mcnemar(table, exact=True).pvalue) if b + c else 1.0
    from statsmodels.stats.proportion import proportion_confint
    out = {"n": n, "ref_share": float(ref.mean()) if n else math.nan, "arm_share": float(arm.mean()) if n else math.nan,
           "mean": float(arm.mean() - ref.mean()) if n else math.nan, "ref_only": b, "arm_only": c, "p": p}
    for side, v in (("ref", ref), ("arm", arm)):         # each share's exact (Clopper-Pearson) 95 % interval
        lo, hi = proportion_confint(int(v.sum()), n, alpha=0.05, method="beta") if n else (math.nan, math.nan)
        out[f"{side}_low"], out[f"{side}_high"] = float(lo), float(hi)
    return out


def adjust(pvalues, method: str = "holm") -> np.ndarray:
    """Adjusted p-values over one family of tests (statsmodels multipletests; NaN entries stay NaN)."""
    from statsmodels.stats.multitest import multipletests
    p = np.asarray(pvalues, dtype=float)
    out = np.full(p.shape, math.nan)
    ok = np.isfinite(p)
    if ok.any():
        out[ok] = multipletests(p[ok], method=method)[1]
    return out


def verdict(mean: float, p_adjusted: float, p_tost: float, sense: int, alpha: float = 0.05) -> str:
    """For the arm against the reference: 'better'/'worse' where the adjusted p < alpha (``sense`` -1 when
    smaller is better, +1 when larger is), 'equivalent' where the TOST p < alpha, else 'inconclusive'."""
    if math.isfinite(p_adjusted) and p_adjusted < alpha and sense != 0 and mean != 0:
        return "better" if (mean < 0) == (sense < 0) else "worse"
    if math.isfinite(p_tost) and p_tost < alpha:
        return "equivalent"
    return "inconclusive"


def segments_from_cumulative(table, cumulative: list[str], prefix: str = "seg"):
    """The RMS over each of k equal segments of a window from the RMS over its first 1, 2, ..., k segments
    (``cumulative``, the last the whole window): segment j's mean square is j C_j^2 - (j - 1) C_(j-1)^2
    (clipped at 0: the segments share their boundary samples). Returns the table with columns seg1..segk."""
    out = table.copy()
    prev = 0.0
    for j, name in enumerate(cumulative, start=1):
        ms = j * out[name] ** 2 - (j - 1) * prev
        out[f"{prefix}{j}"] = np.sqrt(np.clip(ms, 0.0, None))
        prev = out[name] ** 2
    return out


def combined(table, segments: list[str]):
    """The flight's RMS over its equal-length segments: sqrt(mean_k seg_k^2) (a Series on the table's index)."""
    return np.sqrt((table[list(segments)] ** 2).mean(axis=1))


def oracle(table, arms: list[str], segments: list[str], factor: str = "controller", cell=("mission", "level")):
    """The oracle arm: in every mission segment (each ``cell`` and segment metric) the fixed arm of ``arms``
    whose mean over the seeds is lowest, chosen after the fact from the fixed arms' own flights (an upper bound
    no supervisor could beat by picking among them). Only seeds every arm flew to the end (no missing segment
    in any arm: no crash) count, the same seeds for every segment of the cell.

    Returns (choices, flights): choices has one row per cell and segment - the arm chosen, its mean and each
    arm's mean (columns ``mean_<arm>``); flights has one row per cell and seed with the oracle's segment values
    and their combination (``combined``, :func:`combined`), ready to pair with the other arms' flights."""
    import pandas as pd
    cell = [c for c in cell if c in table.columns]
    part = table[table[factor].isin(arms)]
    wide = part.pivot_table(index=cell + ["seed"], columns=factor, values=list(segments), aggfunc="first")
    rows, flights = [], []
    for key, block in wide.groupby(level=list(range(len(cell)))):
        key = key if isinstance(key, tuple) else (key,)
        per_seed = {}
        complete = block.reindex(columns=pd.MultiIndex.from_product([list(segments), arms])).dropna()
        if complete.empty:
            continue
        for seg in segments:
            vals = complete[seg]
            means = vals.mean(axis=0)
            best = str(means.idxmin())
            rows.append({**dict(zip(cell, key)), "segment": seg, "arm": best, "mean": float(means[best]),
                         **{f"mean_{a}": float(means[a]) for a in arms}})
            for idx, v in vals[best].items():
                per_seed.setdefault(idx[-1], {})[seg] = float(v)
        for seed, segs in per_seed.items():
            if len(segs) == len(segments):
                flights.append({**dict(zip(cell, key)), "seed": seed, **segs})
    choices = pd.DataFrame(rows)
    flights = pd.DataFrame(flights)
    if len(flights):
        flights["combined"] = combined(flights, segments)
    return choices, flights
