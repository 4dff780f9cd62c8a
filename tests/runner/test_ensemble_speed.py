"""What the ensemble's and the compiled tier's speed-ups must not change: an ensemble's flagship flight is bit
for bit the interpreted tier's flight (the C of the ensemble's library, its random rows refilled by the count
a run reads), and the compiled tier's non-finite signal check, which reads only the signals a major step
wrote, stops a multi-rate run at the same step, with the same block, as the interpreted tier's check of
every signal."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import quadflow
from quadflow.runner.compiled import ccompile
from quadflow.runner.run.ensemble import ensemble

pytestmark = [pytest.mark.skipif(ccompile.find_compiler() is None, reason="no C compiler"),
              pytest.mark.single_tier]

FLAGSHIP = Path(__file__).resolve().parents[2] / "diagrams" / "hybrid_flight.yaml"


def test_an_ensemble_flight_of_the_flagship_is_the_interpreted_flight_bit_for_bit():
    # 6.5 s (the windows of the solo run's metrics start at 6 s): take-off and the first leg, the controller's
    # and the supervisor's rates; each random block's buffer is refilled with the rows left (the IMU's 2276
    # rows at 350 Hz: three of its stream's chunks of 1024)
    labels = [label for label, _ in quadflow.compile(FLAGSHIP).log_slots]
    e = ensemble(FLAGSHIP, seeds=[3, 8], outputs=labels, stop=6.5, metrics=["mode_switches", "config_switches"])
    assert list(e.table["status"]) == ["completed", "completed"]
    for k, seed in enumerate((3, 8)):
        ref = quadflow.simulate(FLAGSHIP, {"seed": str(seed)}, stop=6.5, engine="interpreted", plots=False)
        assert ref.status == "completed"
        assert np.array_equal(e.time, ref.time)
        for label in labels:
            assert np.array_equal(e.signals[label][k], ref[label]), (seed, label)
    assert not np.array_equal(e.signals["plant.position"][0], e.signals["plant.position"][1])


NOISY = """\
diagram: noisy
parameters: {seed: 1}
solver: {method: rk4, step: 0.0005, stop: 5}
blocks:
  noise: {type: RandomNumber, mean: 0, variance: 1, seed: seed, sample_time: 0.0005}
  slow: {type: RandomNumber, mean: 0, variance: 1, seed: seed + 1, sample_time: 0.0015}
  sum: {type: Sum, signs: "++"}
  lag: {type: TransferFunction, num: [1], den: [0.1, 1]}
connections: [noise.out -> sum.in1, slow.out -> sum.in2, sum.out -> lag.in]
log: {signals: [noise.out, slow.out, lag.out], interval: 0.0005}
"""


def test_random_rows_refilled_many_times_are_the_solo_runs_rows(tmp_path):
    # 10,001 rows of one block (three refills of 4096 and the 1809 left), 3,334 of the other
    path = tmp_path / "noisy.yaml"
    path.write_text(NOISY)
    e = ensemble(path, seeds=[4, 5], outputs=["noise.out", "slow.out", "lag.out"])
    for k, seed in enumerate((4, 5)):
        ref = quadflow.simulate(path, {"seed": str(seed)}, engine="compiled", plots=False)
        for label in ("noise.out", "slow.out", "lag.out"):
            assert np.array_equal(e.signals[label][k], ref[label]), (seed, label)
    assert len(e.time) == 10001


MULTIRATE = """\
diagram: multirate
parameters: {g_slow: 1.0, g_fast: 1.0}
solver: {method: rk4, step: 0.01, stop: 3}
blocks:
  clock: {type: Clock}
  lag: {type: TransferFunction, num: [1], den: [0.5, 1]}
  fast: {type: Gain, gain: g_fast, sample_time: 0.02}
  slow: {type: Gain, gain: g_slow, sample_time: 0.07}
  plant: {type: Gain, gain: 1.0}
connections: [clock.out -> lag.in, clock.out -> fast.in, clock.out -> slow.in, lag.out -> plant.in]
log: [lag.out, fast.out]
"""


@pytest.mark.parametrize("over, block, when", [
    ({"g_slow": "1e308"}, "slow", 1.82),      # the slow group's first hit past t = 1.797...: 26 x 0.07
    ({"g_fast": "1e308"}, "fast", 1.8),       # a fast hit where the slow group does not hit
    ({"g_slow": "1e308", "g_fast": "1e308"}, "fast", 1.8),
    ({}, None, None),
])
def test_a_signal_that_overflows_stops_the_run_at_the_same_step_in_both_tiers(tmp_path, over, block, when):
    path = tmp_path / "multirate.yaml"
    path.write_text(MULTIRATE)
    runs = {engine: quadflow.simulate(path, over, engine=engine, raise_on_error=False, plots=False)
            for engine in ("interpreted", "compiled")}
    i, c = runs["interpreted"], runs["compiled"]
    assert i.status == c.status == ("completed" if block is None else "failed")
    assert np.array_equal(i.time, c.time)
    for label in i.labels:
        assert np.array_equal(i[label], c[label]), label
    if block is not None:
        assert c.error.block == i.error.block == block
        assert c.error.time == i.error.time == pytest.approx(when)
        assert str(c.error) == str(i.error)
        e = ensemble(path, {"g_slow": [over.get("g_slow", "1.0"), "1.0"],
                            "g_fast": [over.get("g_fast", "1.0"), "1.0"]})
        assert list(e.table["status"]) == ["failed", "completed"]
        assert e.table["error"][0] == str(c.error) and e.table["t_end"][0] == c.error.time


def test_the_collector_is_left_as_it_was(tmp_path):
    # the runs' collections leave out the set-up's objects (gc.freeze); after, nothing stays frozen, and a
    # caller's own frozen objects stay frozen
    import gc
    path = tmp_path / "multirate.yaml"
    path.write_text(MULTIRATE)
    assert gc.get_freeze_count() == 0
    ensemble(path, runs=3)
    assert gc.get_freeze_count() == 0 and gc.isenabled()
    gc.freeze()
    try:
        held = gc.get_freeze_count()
        ensemble(path, runs=3)
        assert gc.get_freeze_count() > 0.9 * held       # not unfrozen (a frozen object freed leaves the count)
    finally:
        gc.unfreeze()
