"""TransportDelay, Derivative and DiscreteDerivative through the engine, against references derived here:

* Transport Delay: a delay that is a whole number of steps returns the stored input exactly; any other delay is
  numpy.interp of the logged input at t - delay; a delay longer than the run, and t - delay at or before the
  start, give the initial output; a full fixed buffer extrapolates from its two oldest samples (the formula
  worked by hand); the delay differential equation x' = -x(t - 1), x = 1 before 0, solved by hand on [0, 2];
* Derivative: the difference quotient of the last two major steps (numpy.diff), and an integrated derivative of
  a ramp whose RK4 stages are worked by hand (x(t_k) = t_k - h/6);
* Discrete Derivative: K (u[k] - u[k-1]) / Ts with the initial weighted input.

The autouse fixture of tests/conftest.py reruns each diagram in the compiled tier and requires the same bits.
"""
from __future__ import annotations


import numpy as np
import pytest

from quadflow import simulate
from quadflow.blocks.core.errors import ParameterError

H = 1.0 / 64


def _run(blocks, wires, log, stop, step=H, method="rk4"):
    solver = {"method": method, "stop": stop}
    if step is not None:
        solver["step"] = step
    res = simulate({"diagram": "delay_reference", "solver": solver, "blocks": blocks, "connections": wires,
                    "log": log})
    assert res.status == "completed"
    return res


SINE = {"type": "Sine", "amplitude": 1.5, "frequency": 2.3, "phase": 0.4, "bias": 0.2}


def test_transport_delay_whole_steps_exact_and_initial_until_the_delay():
    blocks = {"s": SINE, "td": {"type": "TransportDelay", "delay": 0.25, "initial": -0.7, "buffer_size": 64}}
    res = _run(blocks, ["s.out -> td.in"], ["s.out", "td.out"], stop=2.0)
    t, u, y = res.time, res["s.out"], res["td.out"]
    k = 16                                            # 0.25 s = 16 steps of 1/64 s
    assert t[k] == 0.25
    assert np.all(y[:k + 1] == -0.7)                  # t - delay <= 0 (the start) gives the initial output
    np.testing.assert_array_equal(y[k + 1:], u[1:-k])


def test_transport_delay_between_samples_is_linear_interpolation():
    blocks = {"s": SINE, "td": {"type": "TransportDelay", "delay": 0.3, "initial": 0.5, "buffer_size": 64}}
    res = _run(blocks, ["s.out -> td.in"], ["s.out", "td.out"], stop=2.0)
    t, u, y = res.time, res["s.out"], res["td.out"]
    after = t > 0.3
    np.testing.assert_allclose(y[after], np.interp(t[after] - 0.3, t, u), rtol=0, atol=1e-14)
    assert np.all(y[~after] == 0.5)
    # and that is close to the delayed sine itself (the interpolation's error h^2/8 max|u''|)
    exact = 1.5 * np.sin(2.3 * (t[after] - 0.3) + 0.4) + 0.2
    assert np.max(np.abs(y[after] - exact)) < H ** 2 / 8 * 1.5 * 2.3 ** 2 * 1.001


def test_transport_delay_longer_than_the_run_and_a_small_buffer():
    blocks = {"s": SINE,
              "long": {"type": "TransportDelay", "delay": 5.0, "initial": 3.25, "buffer_size": 8},
              "default": {"type": "TransportDelay"}}
    res = _run(blocks, ["s.out -> long.in", "s.out -> default.in"], ["long.out", "default.out"], stop=3.0)
    assert np.all(res["long.out"] == 3.25)            # the buffer wrapped many times; the delay never elapsed
    # Simulink's defaults: delay 1 s, initial output 0
    t, y = res.time, res["default.out"]
    assert np.all(y[t <= 1.0] == 0.0)
    np.testing.assert_array_equal(y[t > 1.0], res_sine(t[t > 1.0] - 1.0, res))


def res_sine(tm, res):
    """The logged sine at the logged times tm (all on the step grid)."""
    idx = np.searchsorted(res.time, tm)
    assert np.all(res.time[idx] == tm)
    return res["s.out"][idx] if "s.out" in res.labels else 1.5 * np.sin(2.3 * res.time[idx] + 0.4) + 0.2


def test_transport_delay_fixed_buffer_extrapolates_from_its_two_oldest_samples():
    # 8 samples held, the delay needs 16 steps back: at step k the oldest two are k-8 and k-7 and t - delay is
    # t_{k-16}: f1 = (t_{k-7} - t_{k-16}) / h = 9, y = 9 u_{k-8} - 8 u_{k-7}
    blocks = {"s": SINE, "td": {"type": "TransportDelay", "delay": 0.25, "buffer_size": 8, "fixed_buffer": True}}
    res = _run(blocks, ["s.out -> td.in"], ["s.out", "td.out"], stop=1.0)
    u, y = res["s.out"], res["td.out"]
    k = np.arange(17, len(u))
    np.testing.assert_allclose(y[k], 9.0 * u[k - 8] - 8.0 * u[k - 7], rtol=0, atol=1e-13)


def test_transport_delay_buffer_too_small_stops_the_run_naming_the_block():
    # by default a buffer that cannot reach t - delay is an error, never a silent extrapolation: the output is
    # NaN from the first step whose t - delay is past the start but older than the 8 samples held (k = 17)
    blocks = {"s": SINE, "td": {"type": "TransportDelay", "delay": 0.25, "buffer_size": 8}}
    res = simulate({"diagram": "delay_reference", "solver": {"method": "rk4", "step": H, "stop": 1.0},
                    "blocks": blocks, "connections": ["s.out -> td.in"], "log": ["td.out"]}, raise_on_error=False)
    assert res.status == "failed" and res.error.block == "td" and "NaN" in str(res.error)
    assert res.error.time == 17 * H


def test_transport_delay_vector_with_one_delay_per_element():
    blocks = {"s": SINE, "c": {"type": "Clock"}, "mux": {"type": "Mux", "inputs": 2},
              "td": {"type": "TransportDelay", "delay": [0.25, 0.5], "initial": [1.0, -1.0], "buffer_size": 64}}
    res = _run(blocks, ["s.out -> mux.in1", "c.out -> mux.in2", "mux.out -> td.in"], ["mux.out", "td.out"], 2.0)
    t, u, y = res.time, res["mux.out"], res["td.out"]
    for j, (delay, init) in enumerate(((0.25, 1.0), (0.5, -1.0))):
        k = int(delay / H)
        assert np.all(y[:k + 1, j] == init)
        np.testing.assert_array_equal(y[k + 1:, j], u[1:-k, j])
    np.testing.assert_array_equal(y[33:, 1], t[33:] - 0.5)


def test_transport_delay_in_a_delay_differential_equation():
    """x' = -x(t - 1), x = 1 for t <= 0: x = 1 - t on [0, 1], t^2/2 - 2 t + 3/2 on [1, 2] (by steps). RK4 is
    exact on these polynomials and the buffer's linear interpolation of the linear piece is exact."""
    blocks = {"x": {"type": "Integrator", "initial": 1.0},
              "td": {"type": "TransportDelay", "delay": 1.0, "initial": 1.0, "buffer_size": 200},
              "neg": {"type": "Gain", "gain": -1.0}}
    res = _run(blocks, ["x.out -> td.in", "td.out -> neg.in", "neg.out -> x.in"], ["x.out"], stop=2.0)
    t, x = res.time, res["x.out"]
    want = np.where(t <= 1.0, 1.0 - t, t ** 2 / 2 - 2 * t + 1.5)
    np.testing.assert_allclose(x, want, rtol=0, atol=1e-13)


def test_transport_delay_with_a_variable_step_solver():
    blocks = {"s": SINE, "td": {"type": "TransportDelay", "delay": 0.37, "initial": 0.0}}
    res = _run(blocks, ["s.out -> td.in"], ["s.out", "td.out"], stop=3.0, step=None, method="rk45")
    t, u, y = res.time, res["s.out"], res["td.out"]
    assert len(np.unique(np.round(np.diff(t), 12))) > 3          # the steps did vary
    after = t > 0.37
    np.testing.assert_allclose(y[after], np.interp(t[after] - 0.37, t, u), rtol=0, atol=1e-14)
    assert np.all(y[~after] == 0.0)


def test_derivative_is_the_difference_quotient_of_the_last_two_major_steps():
    blocks = {"s": SINE, "d": {"type": "Derivative"}, "d0": {"type": "Derivative", "initial": 4.5}}
    res = _run(blocks, ["s.out -> d.in", "s.out -> d0.in"], ["s.out", "d.out", "d0.out"], stop=2.0)
    t, u = res.time, res["s.out"]
    assert res["d.out"][0] == 0.0 and res["d0.out"][0] == 4.5
    np.testing.assert_array_equal(res["d.out"][1:], np.diff(u) / np.diff(t))
    np.testing.assert_array_equal(res["d0.out"][1:], res["d.out"][1:])
    # close to the true derivative (the one-sided difference's error h/2 max|u''|)
    exact = 1.5 * 2.3 * np.cos(2.3 * t[1:] + 0.4)
    assert np.max(np.abs(res["d.out"][1:] - exact)) < H / 2 * 1.5 * 2.3 ** 2 * 1.01


def test_derivative_at_solver_stages_integrated_by_hand():
    # u = t: the first step's stages see 0 (no past major step at t0), 1, 1, 1; every later stage sees 1:
    # x(t_k) = 5 h / 6 + (k - 1) h = t_k - h / 6
    h = 0.125
    blocks = {"r": {"type": "Ramp"}, "d": {"type": "Derivative"}, "x": {"type": "Integrator"}}
    res = _run(blocks, ["r.out -> d.in", "d.out -> x.in"], ["x.out", "d.out"], stop=2.0, step=h)
    t, x = res.time, res["x.out"]
    np.testing.assert_allclose(x[1:], t[1:] - h / 6, rtol=0, atol=1e-14)
    assert np.all(res["d.out"][1:] == 1.0)


def test_derivative_vector():
    blocks = {"s": SINE, "c": {"type": "Clock"}, "mux": {"type": "Mux", "inputs": 2},
              "d": {"type": "Derivative", "initial": [1.0, 2.0]}}
    res = _run(blocks, ["s.out -> mux.in1", "c.out -> mux.in2", "mux.out -> d.in"], ["mux.out", "d.out"], 1.0)
    u, y = res["mux.out"], res["d.out"]
    np.testing.assert_array_equal(y[0], [1.0, 2.0])
    np.testing.assert_array_equal(y[1:], np.diff(u, axis=0) / np.diff(res.time)[:, None])


def test_discrete_derivative_matches_its_difference_equation():
    ts = 0.1
    blocks = {"s": dict(SINE, sample_time=ts),
              "dd": {"type": "DiscreteDerivative", "gain": 2.5, "sample_time": ts},
              "dd0": {"type": "DiscreteDerivative", "initial": 1.25, "sample_time": ts}}
    res = _run(blocks, ["s.out -> dd.in", "s.out -> dd0.in"], ["s.out", "dd.out", "dd0.out"], stop=2.0, step=ts)
    u = res["s.out"]
    w = 2.5 * u / ts
    np.testing.assert_allclose(res["dd.out"], np.concatenate([[w[0]], np.diff(w)]), rtol=1e-15, atol=1e-15)
    w0 = u / ts
    np.testing.assert_allclose(res["dd0.out"], np.concatenate([[w0[0] - 1.25], np.diff(w0)]), rtol=1e-15,
                               atol=1e-15)
    # K (u[k] - u[k-1]) / Ts, as Simulink documents it
    np.testing.assert_allclose(res["dd.out"][1:], 2.5 * np.diff(u) / ts, rtol=1e-12, atol=1e-13)


def test_discrete_derivative_at_a_slower_rate_holds_between_hits():
    blocks = {"s": dict(SINE, sample_time=0.25), "dd": {"type": "DiscreteDerivative", "sample_time": 0.25}}
    res = _run(blocks, ["s.out -> dd.in"], ["s.out", "dd.out"], stop=2.0, step=0.125)
    t, u, y = res.time, res["s.out"], res["dd.out"]
    hits = np.flatnonzero(np.isclose(t / 0.25, np.round(t / 0.25)))
    np.testing.assert_allclose(y[hits][1:], np.diff(u[hits] / 0.25), rtol=1e-15, atol=1e-14)
    np.testing.assert_array_equal(y[hits[:-1] + 1], y[hits[:-1]])


@pytest.mark.parametrize("block, match", [
    ({"type": "TransportDelay", "delay": -0.1}, "'delay': expected a finite time >= 0"),
    ({"type": "TransportDelay", "delay": "inf"}, "'delay'"),
    ({"type": "TransportDelay", "delay": [[1, 2]]}, "'delay': expected a number or a vector"),
    ({"type": "TransportDelay", "buffer_size": 1}, "'buffer_size': must be >= 2"),
    ({"type": "TransportDelay", "initial": "x"}, "'initial'"),
    ({"type": "Derivative", "initial": [[1.0]]}, "'initial': expected a number or a vector"),
    ({"type": "DiscreteDerivative", "gain": "k"}, "'gain'"),
])
def test_delay_bad_parameters_name_the_parameter(block, match):
    with pytest.raises(ParameterError, match=match):
        simulate({"diagram": "bad", "solver": {"method": "rk4", "step": 0.1, "stop": 0.1},
                  "blocks": {"c": {"type": "Constant", "value": 1.0}, "b": block},
                  "connections": ["c.out -> b.in"], "log": []})


def test_delay_vector_parameter_of_the_wrong_length():
    with pytest.raises(Exception, match="vector parameter must have the input's length"):
        simulate({"diagram": "bad", "solver": {"method": "rk4", "step": 0.1, "stop": 0.1},
                  "blocks": {"c": {"type": "Constant", "value": [1.0, 2.0, 3.0]},
                             "b": {"type": "TransportDelay", "delay": [0.1, 0.2]}},
                  "connections": ["c.out -> b.in"], "log": []})
