"""Study files without a cluster: parsing and its errors, the design (grid, draws, LHS/Sobol, pairing), the
summaries against scipy, the store's parts, the worker's caches, and --resume's refusals."""
from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from quadflow.blocks.core.errors import QuadflowError
from quadflow.runner.model.expr import Evaluator
from quadflow.runner.studies.study import _spec, prepare, study
from quadflow.runner.studies.study_design import expand
from quadflow.runner.studies.study_spec import expression_text, load_study
from quadflow.runner.studies.study_summary import level_summary, paired_ci, paired_differences

LAG = """
diagram: lag
parameters: {tau: 1.0, gain: 1.0, seed: 0, sigma: 0.0}
solver: {method: rk4, step: 0.01, stop: 1}
blocks:
  src: {type: Step, time: 0, final: gain}
  noise: {type: RandomNumber, mean: 0, variance: sigma**2, seed: seed, sample_time: 0.1}
  sum: {type: Sum, signs: "++"}
  lag: {type: TransferFunction, num: [1], den: [tau, 1]}
connections: [src.out -> sum.in1, noise.out -> sum.in2, sum.out -> lag.in]
log: [lag.out]
metrics:
  - {name: y_end, kind: final, signal: lag.out}
"""


@pytest.fixture
def lag(write):
    return write("lag.yaml", LAG)


def spec_of(lag, **study):
    return _spec({"diagram": str(lag), **study})


# ----------------------------------------------------------------------------------------------- parsing
@pytest.mark.parametrize("text, message", [
    ("diagram: lag.yaml\nfactor: {tau: [1]}\n", "unknown study key 'factor' (did you mean 'factors'?)"),
    ("diagram: lag.yaml\nfactors: {tau: {uniforn: [0, 1]}}\n", "did you mean 'uniform'?"),
    ("diagram: lag.yaml\nfactors: {tau: {uniform: [2, 1]}}\n", "low < high"),
    ("diagram: lag.yaml\nfactors: {tau: {normal: [1, 0]}}\n", "standard deviation must be positive"),
    ("diagram: lag.yaml\nfactors: {tau: [1, 2]}\nsamples: 3\n", "would repeat identical runs"),
    ("diagram: lag.yaml\nfactors: {tau: {uniform: [1, 2]}}\npaired: [tau]\n", "'tau' is not a grid factor"),
    ("diagram: lag.yaml\nfactors: {tau: [1]}\nkeep: {signals: [lag.out], every: 0}\n", "keep.every"),
    ("diagram: lag.yaml\nfactors: {tau: [1, 1/0]}\n", "division by zero"),
    ("diagram: nope.yaml\n", "diagram not found"),
    ("diagram: lag.yaml\nsampling: halton\n", "sampling: expected one of random, lhs, sobol"),
])
def test_study_file_errors_name_file_and_line(lag, write, text, message):
    path = write("s.yaml", text)
    with pytest.raises(QuadflowError) as err:
        load_study(path)
    assert message in str(err.value)
    assert str(err.value).startswith(f"{path}:")


@pytest.mark.parametrize("study_keys, message", [
    ({"factors": {"tua": [1, 2]}}, "'tua' is not a parameter of lag.yaml (and no set: entry uses it); did you "
                                   "mean tau?"),
    ({"factors": {"tau": [1]}, "keep": ["lag.in"]}, "keep: 'lag.in' is not logged"),
    ({"factors": {"tau": [1]}, "metrics": ["y_max"]}, "the diagram declares no metric 'y_max'"),
    ({"factors": {"tau": [1]}, "options": {"engin": "x"}}, "options: got an unexpected keyword argument"),
    ({"factors": {"tau": [1]}, "options": {"stop": 3}}, "options: .stop. is set by the study itself"),
])
def test_study_checked_against_the_diagram(lag, study_keys, message):
    with pytest.raises(QuadflowError, match=message.replace("(", r"\(").replace(")", r"\)")):
        prepare(spec_of(lag, **study_keys))


def test_expression_text_round_trips_exactly():
    """Exact values stay exact; a float's text is its shortest repr, which the evaluator reads as that decimal,
    and that decimal rounds back to the very same float when the diagram hands it to a block."""
    from quadflow.runner.model.expr import exact_to_float
    for value in (Fraction(1, 350), -3, True, "plant_fmu.yaml", [1, [Fraction(5, 2), Fraction(1, 3)]], math.inf):
        assert Evaluator().evaluate(expression_text(value)) == value
    for value in (0.1, 1e-300, float(np.float64(2) / 3), 1234.5678e10, -0.0):
        assert exact_to_float(Evaluator().evaluate(expression_text(value))) == value


# ----------------------------------------------------------------------------------------------- design
def test_grid_named_levels_and_set_expressions(lag):
    spec = spec_of(lag, factors={"tau": "linspace(1, 2, 3)",
                                 "shape": {"levels": {"slow": {"gain": 1}, "fast": {"gain": "2/3"}}}},
                   set={"sigma": "0.1 * tau"})
    runs = prepare(spec).runs
    assert len(runs) == 6
    assert [(r.values["tau"], r.values["shape"]) for r in runs] == [
        (1.0, "slow"), (1.0, "fast"), (1.5, "slow"), (1.5, "fast"), (2.0, "slow"), (2.0, "fast")]
    assert runs[1].overrides == {"tau": "1.0", "gain": "2/3", "sigma": repr(0.1 * 1.0)}
    assert "shape" not in runs[0].overrides          # a factor of named levels sets its levels' parameters


def test_study_variable_used_by_set_is_not_passed_to_the_diagram(lag):
    spec = spec_of(lag, factors={"intensity": [0, 2]}, set={"sigma": "0.5 * intensity"})
    runs = prepare(spec).runs
    assert [r.overrides for r in runs] == [{"sigma": "0"}, {"sigma": "1"}]      # exact: 0.5 * 2 is 1
    assert [r.values["intensity"] for r in runs] == [0, 2]


def test_paired_factor_shares_draws_unpaired_do_not(lag):
    spec = spec_of(lag, factors={"tau": [1, 2], "gain": [1, 3], "sigma": {"uniform": [0, 1]},
                                 "seed": {"seed": True}}, samples=4, seed=5, paired=["tau"])
    runs = expand(spec)
    assert len(runs) == 16 and [r.sample for r in runs] == [s for s in range(4) for _ in range(4)]
    by = {(r.sample, r.values["tau"], r.values["gain"]): r.values for r in runs}
    for s in range(4):
        for g in (1, 3):
            assert by[(s, 1, g)]["seed"] == by[(s, 2, g)]["seed"]
            assert by[(s, 1, g)]["sigma"] == by[(s, 2, g)]["sigma"]
        assert by[(s, 1, 1)]["seed"] != by[(s, 1, 3)]["seed"]
    assert len({v["seed"] for v in by.values()}) == 8
    again = expand(spec_of(lag, factors={"tau": [1, 2], "gain": [1, 3], "sigma": {"uniform": [0, 1]},
                                         "seed": {"seed": True}}, samples=4, seed=5, paired=["tau"]))
    assert [r.values for r in again] == [r.values for r in runs]          # reproducible from the seed
    other = expand(spec_of(lag, factors={"tau": [1, 2], "gain": [1, 3], "sigma": {"uniform": [0, 1]},
                                         "seed": {"seed": True}}, samples=4, seed=6, paired=["tau"]))
    assert [r.values["seed"] for r in other] != [r.values["seed"] for r in runs]


def _draws(lag, factor: dict, n: int, sampling: str = "random", name: str = "sigma") -> np.ndarray:
    spec = spec_of(lag, factors={name: factor}, samples=n, sampling=sampling, seed=3)
    return np.array([r.values[name] for r in expand(spec)])


def test_latin_hypercube_and_sobol_are_stratified(lag):
    """Each of n equal-probability strata holds exactly one of n LHS points (and of 2^k Sobol points)."""
    for sampling, n in (("lhs", 50), ("sobol", 32)):
        u = _draws(lag, {"uniform": [2, 4]}, n, sampling)
        assert sorted(np.floor((u - 2) / 2 * n).astype(int)) == list(range(n))
        z = _draws(lag, {"normal": [1, 0.5]}, n, sampling)
        assert sorted(np.floor(stats.norm.cdf(z, 1, 0.5) * n).astype(int)) == list(range(n))
    w = _draws(lag, {"choice": [1, 2], "weights": [1, 4]}, 100, "lhs", name="gain")
    assert (w == 1).sum() == 20 and (w == 2).sum() == 80


def test_random_draws_follow_their_distributions(lag):
    n = 2000
    for factor, cdf in (({"uniform": [2, 4]}, stats.uniform(2, 2).cdf),
                        ({"normal": [1, 0.5]}, stats.norm(1, 0.5).cdf),
                        ({"lognormal": [0.1, 0.3]}, stats.lognorm(0.3, scale=math.exp(0.1)).cdf)):
        assert stats.kstest(_draws(lag, factor, n), cdf).pvalue > 1e-3
    k = _draws(lag, {"integers": [1, 6]}, 600, name="seed")
    assert set(k) == {1, 2, 3, 4, 5, 6}
    seeds = _draws(lag, {"seed": True}, 100, name="seed")
    assert seeds.min() >= 0 and seeds.max() < 2 ** 31 - 1 and len(set(seeds)) == 100


# ----------------------------------------------------------------------------------------------- summaries
def test_paired_interval_matches_scipy():
    rng = np.random.default_rng(1)
    a = rng.normal(1.0, 0.3, 25)
    b = a + rng.normal(0.2, 0.1, 25)
    out = paired_ci(b - a, 0.9)
    ref = stats.ttest_rel(b, a)
    ci = ref.confidence_interval(0.9)
    assert out["n"] == 25 and math.isclose(out["mean_diff"], float(np.mean(b - a)), rel_tol=1e-12)
    assert math.isclose(out["ci_low"], ci.low, rel_tol=1e-10) and math.isclose(out["ci_high"], ci.high,
                                                                               rel_tol=1e-10)
    assert math.isclose(out["p_value"], ref.pvalue, rel_tol=1e-8)


def test_summaries_of_a_study(lag, tmp_path):
    table = study({"diagram": str(lag), "factors": {"tau": [0.5, 2], "sigma": {"uniform": [0, 0.2]},
                                                     "seed": {"seed": True}},
                   "samples": 5, "paired": ["tau"], "seed": 2, "summary": {"reference": {"tau": 2}}},
                  tmp_path / "s", workers=1)
    spec = _spec({"diagram": str(lag), "factors": {"tau": [0.5, 2], "sigma": {"uniform": [0, 0.2]},
                                                    "seed": {"seed": True}},
                  "samples": 5, "paired": ["tau"], "seed": 2, "summary": {"reference": {"tau": 2}}})
    s = level_summary(table, spec, ["y_end"])
    fast = table.loc[table["tau"] == 0.5, "y_end"].to_numpy()
    row = s[(s["factor"] == "tau") & (s["level"] == 0.5)].iloc[0]
    assert row["n"] == 5 and math.isclose(row["mean"], fast.mean()) and math.isclose(row["std"], fast.std(ddof=1))
    assert math.isclose(row["q95"], np.quantile(fast, 0.95)) and row["not_completed"] == 0
    p = paired_differences(table, spec, ["y_end"]).iloc[0]
    slow = table[table["tau"] == 2].set_index("sample")["y_end"]
    d = table[table["tau"] == 0.5].set_index("sample")["y_end"] - slow
    assert p["level"] == 0.5 and p["reference"] == 2 and p["n"] == 5
    assert math.isclose(p["mean_diff"], d.mean())
    ci = stats.ttest_rel(table[table["tau"] == 0.5].sort_values("sample")["y_end"],
                         table[table["tau"] == 2].sort_values("sample")["y_end"]).confidence_interval(0.95)
    assert math.isclose(p["ci_low"], ci.low) and math.isclose(p["ci_high"], ci.high)
    written = pd.read_csv(tmp_path / "s" / "paired.csv")
    assert math.isclose(written["mean_diff"].iloc[0], d.mean())
    for name in ("box_y_end.png", "scatter_sigma.png"):
        assert (tmp_path / "s" / name).stat().st_size > 1000


# ----------------------------------------------------------------------------------------------- folder and store
def test_folder_rules_and_resume_refusals(lag, write, tmp_path):
    path = write("s.yaml", f"diagram: {lag}\nfactors: {{tau: [1, 2]}}\n")
    out = tmp_path / "out"
    study(path, out, workers=1)
    with pytest.raises(QuadflowError, match="already holds a study"):
        study(path, out, workers=1)
    write("s.yaml", f"diagram: {lag}\nfactors: {{tau: [1, 3]}}\n")
    with pytest.raises(QuadflowError, match="the study file changed"):
        study(path, out, workers=1, resume=True)
    assert len(study(path, out, workers=1, overwrite=True)) == 2
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("mine")
    with pytest.raises(QuadflowError, match="is not a study folder"):
        study(path, tmp_path / "other", workers=1)
    with pytest.raises(QuadflowError, match="holds no study"):
        study(path, tmp_path / "new", workers=1, resume=True)


def test_kept_signals_survive_a_resume(lag, tmp_path):
    """Signal parts of a second session never reuse the first session's file names."""
    from quadflow.runner.studies.study_store import load_signals
    spec = {"diagram": str(lag), "factors": {"tau": [0.5, 1, 2, 4]}, "keep": ["lag.out"]}
    with pytest.raises(KeyboardInterrupt):
        study(spec, tmp_path / "s", workers=1, on_progress=lambda p: _stop_at(p, 2))
    table = study(spec, tmp_path / "s", workers=1, resume=True)
    assert list(table["session"]) == [1, 1, 2, 2]
    first, second = (set(table.loc[table["session"] == n, "signals"]) for n in (1, 2))
    assert first and second and not first & second
    assert all((tmp_path / "s" / name).is_file() for name in first | second)
    for rid, tau in enumerate((0.5, 1, 2, 4)):
        y = load_signals(tmp_path / "s", rid)["lag.out"]
        assert abs(y[-1] - (1 - math.exp(-1 / tau))) < 1e-6


def _stop_at(progress, n):
    if progress.done >= n:
        raise KeyboardInterrupt


def test_store_parts_are_whole_and_last_row_wins(tmp_path):
    from quadflow.runner.studies.study_store import ResultStore, schema
    store = ResultStore(tmp_path, schema([("tau", "float")], ["y"]), flush_every_s=1e9)
    store.add([{"run_id": 2, "sample": 0, "tau": 1.0, "status": "completed", "y": 1.0},
               {"run_id": 0, "sample": 0, "tau": 2.0, "status": "interrupted", "y": 9.0}])
    store.flush()
    store.add([{"run_id": 1, "sample": 0, "tau": 3.0, "status": "failed", "error": "NaN", "y": None}])
    store.flush()
    (tmp_path / "parts" / "000009.parquet.tmp").write_bytes(b"half a file")     # a write cut short
    table = store.read().to_pandas()
    assert list(table["run_id"]) == [1, 2] and math.isnan(table["y"].iloc[0])   # interrupted runs are not kept
    assert store.finished_ids() == {1, 2}
    store.compact()
    assert not list((tmp_path / "parts").glob("*.parquet"))
    assert list(ResultStore(tmp_path, store.schema, resume=True).read().column("run_id").to_pylist()) == [1, 2]


def test_store_writes_the_first_finished_runs_at_once_then_buffers(tmp_path):
    """A study's first finished runs are on disk as soon as they come (one can see it works, and a Ctrl-C
    right after keeps them); later rows wait for the flush interval."""
    from quadflow.runner.studies.study_store import ResultStore, schema
    store = ResultStore(tmp_path, schema([("tau", "float")], ["y"]), flush_every_s=1e9)
    store.add([{"run_id": 0, "sample": 0, "tau": 1.0, "status": "completed", "y": 1.0}])
    assert len(list((tmp_path / "parts").glob("*.parquet"))) == 1
    store.add([{"run_id": 1, "sample": 0, "tau": 2.0, "status": "completed", "y": 2.0}])
    assert len(list((tmp_path / "parts").glob("*.parquet"))) == 1 and store.finished_ids() == {0}


def test_worker_caches_parse_once_and_reparse_an_edited_file(write):
    from quadflow.runner.interpreted import engine
    from quadflow.runner.api import compile as compile_plan
    from quadflow.runner.model.yamlio import load_yaml_file, parse_cache
    path = write("lag.yaml", LAG)
    store: dict = {}
    with parse_cache(store):
        a, b = load_yaml_file(path), load_yaml_file(path)
        assert a is b and len(store) == 1
        path.write_text(LAG.replace("tau: 1.0", "tau: 2.0"))
        c = load_yaml_file(path)
        assert c is not a and c["parameters"]["tau"] == 2.0 and len(store) == 2
    assert load_yaml_file(path) is not load_yaml_file(path)           # outside the context: no cache
    before = engine._compiled.cache_info()
    sims = [engine.Simulation(compile_plan(path, {"gain": str(g)})) for g in (1, 2, 3)]
    after = engine._compiled.cache_info()
    assert after.hits - before.hits >= 2 and after.misses - before.misses <= 1
    assert [float(s.run()["lag.out"][-1]) for s in sims] == pytest.approx([g * (1 - math.exp(-0.5)) for g in
                                                                            (1, 2, 3)], abs=1e-6)


def test_several_diagrams_are_a_factor(lag, write, tmp_path):
    """'diagram: [a, b]' runs both; each run's metrics are its own diagram's (here: different gains)."""
    other = write("lag2.yaml", LAG.replace("gain: 1.0", "gain: 3.0"))
    table = study({"diagram": [str(lag), str(other)], "factors": {"tau": [1, 2]},
                   "summary": {"by": ["diagram"]}}, tmp_path / "s", workers=1, plots=False)
    assert list(zip(table["diagram"], table["tau"])) == [("lag", 1), ("lag", 2), ("lag2", 1), ("lag2", 2)]
    for _, r in table.iterrows():
        gain = 3.0 if r["diagram"] == "lag2" else 1.0
        assert abs(r["y_end"] - gain * (1 - math.exp(-1 / r["tau"]))) < 1e-6


def test_sobol_notice_for_a_sample_count_not_a_power_of_two(lag):
    spec = spec_of(lag, factors={"sigma": {"uniform": [0, 1]}}, samples=10, sampling="sobol")
    notes = prepare(spec).notices
    assert any("sobol" in n and "power of 2" in n for n in notes)


def test_unreachable_scheduler_is_a_clear_error(tmp_path):
    from quadflow.runner.studies.study_exec import Executor, write_security
    security = write_security(tmp_path / "tls")
    with pytest.raises(QuadflowError, match=r"--scheduler tls://127.0.0.1:1: cannot connect \(Timed out"):
        with Executor("tls://127.0.0.1:1", connect_timeout=1, security=security):
            pass
    with pytest.raises(QuadflowError, match="a 'nonsense://' address is not encrypted"):
        with Executor("nonsense://x", connect_timeout=1, security=security):
            pass


def test_study_command_line(lag, write, tmp_path, capsys):
    from quadflow.runner.cli import main
    bad = write("bad.yaml", f"diagram: {lag}\nfactors:\n  tau: {{uniform: [1]}}\n")
    assert main(["study", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{bad}:3:" in err and "expected a list of 2 numbers" in err
    good = write("good.yaml", f"diagram: {lag}\nfactors: {{tau: [0.5, 1]}}\n")
    assert main(["study", str(good), "--out", str(tmp_path / "o"), "--workers", "1"]) == 0
    out = capsys.readouterr().out
    assert "2 runs, 2 completed, 0 failed" in out and "y_end" in out and "results.parquet" in out
    assert main(["study", str(good), "--out", str(tmp_path / "o"), "--resume", "--workers", "1"]) == 0
    assert "resuming: 2 of 2 runs already finished" in capsys.readouterr().err


def test_dry_run_prints_the_design_and_runs_nothing(lag, write, tmp_path, capsys):
    from quadflow.runner.cli import main
    path = write("s.yaml", f"diagram: {lag}\nfactors: {{tau: [1, 2], seed: {{seed: true}}}}\nsamples: 3\n")
    assert main(["study", str(path), "--dry-run", "--out", str(tmp_path / "o")]) == 0
    out = capsys.readouterr().out
    assert "6 runs (3 sample(s) x 2 cell(s))" in out and "run 0: tau=1 seed=" in out and "1 more" in out
    assert not (tmp_path / "o").exists()
