"""Chirp, RepeatingSequence, CounterFreeRunning and CounterLimited through the engine, against scipy.signal.chirp
(the linear chirp), numpy.interp of the folded time (the repeating sequence, its jumps written here) and the
counts worked by hand. The autouse fixture of tests/conftest.py reruns each diagram in the compiled tier and
requires the same bits.
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from quadflow import simulate
from quadflow.blocks.core.errors import ParameterError


def _run(blocks, log, stop, step, wires=()):
    res = simulate({"diagram": "source_reference", "solver": {"method": "rk4", "step": step, "stop": stop},
                    "blocks": blocks, "connections": list(wires), "log": log})
    assert res.status == "completed"
    return res


def test_chirp_is_scipys_linear_chirp():
    blocks = {"ch": {"type": "Chirp", "initial_frequency": 0.5, "target_time": 4.0, "target_frequency": 3.0},
              "default": {"type": "Chirp"}}
    res = _run(blocks, ["ch.out", "default.out"], stop=8.0, step=1e-3)
    t = res.time
    # scipy: cos(2 pi (f0 t + (f1 - f0) t^2 / (2 t1)) + phi), phi = -90 degrees makes it the sine
    np.testing.assert_allclose(res["ch.out"], signal.chirp(t, f0=0.5, t1=4.0, f1=3.0, method="linear", phi=-90),
                               rtol=0, atol=1e-12)
    np.testing.assert_allclose(res["default.out"], signal.chirp(t, f0=0.1, t1=100.0, f1=1.0, method="linear",
                                                                phi=-90), rtol=0, atol=1e-12)
    # the instantaneous frequency at the target time is the target frequency (from the zero crossings' spacing)
    y = res["ch.out"]
    up = np.flatnonzero((y[:-1] < 0) & (y[1:] >= 0))
    crossings = t[up] - y[up] * (t[up + 1] - t[up]) / (y[up + 1] - y[up])
    k = np.argmin(np.abs(crossings - 4.0))
    assert abs(1.0 / (crossings[k + 1] - crossings[k]) - (0.5 + 2.5 * (crossings[k] + crossings[k + 1]) / 8)) < 1e-3


def repeating_reference(t, times, values):
    """The table at t folded into [t0, t_last): linear between points, the later value at a repeated time."""
    times, values = np.asarray(times, float), np.asarray(values, float)
    period = times[-1] - times[0]
    tau = times[0] + np.mod(t - times[0], period)
    i = np.clip(np.searchsorted(times, tau, side="right") - 1, 0, len(times) - 2)
    t1, t2 = times[i], times[i + 1]
    return values[i] + (tau - t1) * (values[i + 1] - values[i]) / (t2 - t1)


def test_repeating_sequence_sawtooth_triangle_and_jump():
    blocks = {"saw": {"type": "RepeatingSequence", "times": [0.0, 2.0], "values": [0.0, 2.0]},      # the default
              "default": {"type": "RepeatingSequence"},
              "tri": {"type": "RepeatingSequence", "times": [0.0, 0.5, 1.5], "values": [-1.0, 2.0, -1.0]},
              "square": {"type": "RepeatingSequence", "times": [0.0, 1.0, 1.0, 2.0], "values": [1.0, 1.0, -1.0, -1.0]},
              "late": {"type": "RepeatingSequence", "times": [1.0, 1.5, 3.0], "values": [4.0, 0.0, 2.0]}}
    res = _run(blocks, ["saw.out", "default.out", "tri.out", "square.out", "late.out"], stop=7.0, step=1.0 / 16)
    t = res.time
    np.testing.assert_allclose(res["saw.out"], repeating_reference(t, [0, 2], [0, 2]), rtol=0, atol=1e-15)
    np.testing.assert_array_equal(res["default.out"], res["saw.out"])
    np.testing.assert_allclose(res["tri.out"], repeating_reference(t, [0, 0.5, 1.5], [-1, 2, -1]), rtol=0,
                               atol=1e-14)
    np.testing.assert_allclose(res["late.out"], repeating_reference(t, [1, 1.5, 3], [4, 0, 2]), rtol=0, atol=1e-14)
    # the square wave: 1 on [2k, 2k + 1), -1 on [2k + 1, 2k + 2); the jump's own instant takes the later value
    want = np.where(np.mod(t, 2.0) < 1.0, 1.0, -1.0)
    np.testing.assert_array_equal(res["square.out"], want)
    assert res["square.out"][16] == -1.0 and res["square.out"][32] == 1.0 and res["saw.out"][32] == 0.0


def test_repeating_sequence_wraps_at_a_period_that_is_not_a_binary_fraction():
    # period 0.3 s: t = k 0.3 in floating point may fold to just below the period's end; it counts as the start
    blocks = {"saw": {"type": "RepeatingSequence", "times": [0.0, 0.3], "values": [0.0, 3.0]}}
    res = _run(blocks, ["saw.out"], stop=3.0, step=0.05)
    t, y = res.time, res["saw.out"]
    at_wrap = np.abs(t / 0.3 - np.round(t / 0.3)) < 1e-9
    assert at_wrap.sum() == 11
    np.testing.assert_array_equal(y[at_wrap], 0.0)
    np.testing.assert_allclose(y[~at_wrap], 10.0 * np.mod(t[~at_wrap], 0.3), rtol=0, atol=1e-9)


def test_counters_count_the_sample_hits():
    blocks = {"free": {"type": "CounterFreeRunning", "bits": 3}, "limited": {"type": "CounterLimited"},
              "zero": {"type": "CounterLimited", "upper_limit": 0},
              "slow": {"type": "CounterLimited", "upper_limit": 2, "sample_time": 0.5},
              "default": {"type": "CounterFreeRunning"}}
    res = _run(blocks, ["free.out", "limited.out", "zero.out", "slow.out", "default.out"], stop=5.0, step=0.25)
    k = np.arange(len(res.time))
    np.testing.assert_array_equal(res["free.out"], k % 8)
    np.testing.assert_array_equal(res["limited.out"], k % 8)          # Simulink's default upper limit 7: 0..7
    np.testing.assert_array_equal(res["zero.out"], 0.0)
    np.testing.assert_array_equal(res["slow.out"], (k // 2) % 3)      # held between its hits
    np.testing.assert_array_equal(res["default.out"], k)              # 16 bits: no wrap in 21 hits


def test_free_running_counter_wraps_after_its_bits():
    res = _run({"c": {"type": "CounterFreeRunning", "bits": 1}}, ["c.out"], stop=1.0, step=0.125)
    np.testing.assert_array_equal(res["c.out"], [0, 1, 0, 1, 0, 1, 0, 1, 0])


@pytest.mark.parametrize("block, match", [
    ({"type": "Chirp", "target_time": 0.0}, "'target_time': must be > 0"),
    ({"type": "RepeatingSequence", "times": [0.0], "values": [1.0]}, "'times': expected at least two"),
    ({"type": "RepeatingSequence", "times": [0.0, 1.0], "values": [1.0]}, "'values': expected 2 values"),
    ({"type": "RepeatingSequence", "times": [0.0, 2.0, 1.0], "values": [1, 2, 3]}, "'times': must not decrease"),
    ({"type": "RepeatingSequence", "times": [1.0, 1.0], "values": [1, 2]}, "'times': the last time must be after"),
    ({"type": "RepeatingSequence", "times": [0, 1, 1, 1, 2], "values": [1, 2, 3, 4, 5]}, "'times': a time may repeat"),
    ({"type": "CounterFreeRunning", "bits": 0}, "'bits': must be >= 1"),
    ({"type": "CounterLimited", "upper_limit": -1}, "'upper_limit': must be >= 0"),
    ({"type": "CounterLimited", "upper_limit": 2.5}, "'upper_limit': expected an integer"),
])
def test_source_bad_parameters_name_the_parameter(block, match):
    with pytest.raises(ParameterError, match=match):
        simulate({"diagram": "bad", "solver": {"method": "rk4", "step": 0.1, "stop": 0.1},
                  "blocks": {"b": block}, "connections": [], "log": []})
