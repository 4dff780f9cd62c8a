"""Bias, UnaryMinus, TrigonometricFunction, Sqrt, DotProduct, ZeroPole and DiscreteZeroPole through the engine,
against numpy (the element-wise functions, the dot product) and scipy.signal (the zero-pole-gain systems: the
step response of the continuous one, lfilter for the discrete one). The autouse fixture of tests/conftest.py
reruns each diagram in the compiled tier and requires the same bits.
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from quadflow import simulate
from quadflow.blocks.core.errors import ParameterError

DT = 1.0 / 32


def _run(blocks, wires, log, stop, step=DT, raise_on_error=True):
    res = simulate({"diagram": "math_reference", "solver": {"method": "rk4", "step": step, "stop": stop},
                    "blocks": blocks, "connections": wires, "log": log}, raise_on_error=raise_on_error)
    if raise_on_error:
        assert res.status == "completed"
    return res


def _sine(amplitude=1.0, bias=0.0, frequency=1.7, phase=0.3):
    return {"type": "Sine", "amplitude": amplitude, "bias": bias, "frequency": frequency, "phase": phase,
            "sample_time": DT}


def test_bias_and_unary_minus():
    blocks = {"s": _sine(2.0), "c": {"type": "Clock"}, "mux": {"type": "Mux", "inputs": 2},
              "b": {"type": "Bias", "bias": -0.75}, "bv": {"type": "Bias", "bias": [1.0, -2.0]},
              "b0": {"type": "Bias"}, "m": {"type": "UnaryMinus"}, "mv": {"type": "UnaryMinus"}}
    wires = ["s.out -> mux.in1", "c.out -> mux.in2", "s.out -> b.in", "mux.out -> bv.in", "s.out -> b0.in",
             "s.out -> m.in", "mux.out -> mv.in"]
    res = _run(blocks, wires, ["s.out", "mux.out", "b.out", "bv.out", "b0.out", "m.out", "mv.out"], stop=2.0)
    u, v = res["s.out"], res["mux.out"]
    np.testing.assert_array_equal(res["b.out"], u - 0.75)
    np.testing.assert_array_equal(res["bv.out"], v + np.array([1.0, -2.0]))
    np.testing.assert_array_equal(res["b0.out"], u)
    np.testing.assert_array_equal(res["m.out"], -u)
    np.testing.assert_array_equal(res["mv.out"], -v)


TRIG = {"sin": np.sin, "cos": np.cos, "tan": np.tan, "asin": np.arcsin, "acos": np.arccos, "atan": np.arctan,
        "sinh": np.sinh, "cosh": np.cosh, "tanh": np.tanh, "asinh": np.arcsinh, "acosh": np.arccosh,
        "atanh": np.arctanh}


@pytest.mark.parametrize("vector", [False, True])
def test_trigonometric_functions_against_numpy(vector):
    # inputs inside every domain: |u| < 0.95 for asin, acos and atanh, u >= 1.05 for acosh
    blocks = {"s": _sine(0.95), "big": _sine(0.9, 1.95, 2.3), "c": {"type": "Constant", "value": 0.5},
              "cb": {"type": "Constant", "value": 1.25},
              "mux": {"type": "Mux", "inputs": 2}, "muxb": {"type": "Mux", "inputs": 2},
              "atan2": {"type": "TrigonometricFunction", "function": "atan2"}}
    wires = ["s.out -> mux.in1", "c.out -> mux.in2", "big.out -> muxb.in1", "cb.out -> muxb.in2"]
    src = "mux" if vector else "s"
    for name in TRIG:
        blocks[name] = {"type": "TrigonometricFunction", "function": name}
        wires.append(f"{'big' if name == 'acosh' and not vector else ('muxb' if name == 'acosh' else src)}.out "
                     f"-> {name}.in")
    blocks["default"] = {"type": "TrigonometricFunction"}
    wires += [f"{src}.out -> default.in", f"{src}.out -> atan2.in1", "big.out -> atan2.in2"]
    if vector:
        wires[-1] = "muxb.out -> atan2.in2"
    res = _run(blocks, wires, ["s.out", "big.out", "mux.out", "muxb.out", "default.out", "atan2.out"]
               + [f"{n}.out" for n in TRIG], stop=3.0)
    u = res[f"{src}.out"]
    ub = res["muxb.out"] if vector else res["big.out"]
    for name, f in TRIG.items():
        x = ub if name == "acosh" else u
        np.testing.assert_allclose(res[f"{name}.out"], f(x), rtol=1e-15, atol=1e-300, err_msg=name)
    np.testing.assert_allclose(res["default.out"], np.sin(u), rtol=1e-15, atol=1e-300)     # Simulink's default
    np.testing.assert_allclose(res["atan2.out"], np.arctan2(u, ub), rtol=1e-15, atol=1e-300)


def test_sqrt_functions():
    blocks = {"s": _sine(2.0), "pos": _sine(1.0, 1.5),
              "sqrt": {"type": "Sqrt"}, "signed": {"type": "Sqrt", "function": "signedSqrt"},
              "rsqrt": {"type": "Sqrt", "function": "rSqrt"}}
    res = _run(blocks, ["pos.out -> sqrt.in", "s.out -> signed.in", "pos.out -> rsqrt.in"],
               ["s.out", "pos.out", "sqrt.out", "signed.out", "rsqrt.out"], stop=3.0)
    u, p = res["s.out"], res["pos.out"]
    np.testing.assert_array_equal(res["sqrt.out"], np.sqrt(p))
    np.testing.assert_array_equal(res["signed.out"], np.sign(u) * np.sqrt(np.abs(u)))
    np.testing.assert_allclose(res["rsqrt.out"], 1.0 / np.sqrt(p), rtol=1e-15)
    assert np.any(u < 0) and np.any(u > 0)


def test_scalar_outside_the_domain_stops_the_run():
    blocks = {"c": {"type": "Constant", "value": 0.5}, "f": {"type": "TrigonometricFunction", "function": "acosh"}}
    res = _run(blocks, ["c.out -> f.in"], ["f.out"], stop=0.5, raise_on_error=False)
    assert res.status == "failed" and res.error.block == "f"


def test_dot_product():
    blocks = {"s": _sine(2.0), "c": {"type": "Clock"}, "k": {"type": "Constant", "value": [0.5, -1.5]},
              "mux": {"type": "Mux", "inputs": 2}, "dp": {"type": "DotProduct"}, "dk": {"type": "DotProduct"},
              "ds": {"type": "DotProduct"}, "two": {"type": "Constant", "value": 2.0}}
    wires = ["s.out -> mux.in1", "c.out -> mux.in2", "mux.out -> dp.in1", "mux.out -> dp.in2", "k.out -> dk.in1",
             "mux.out -> dk.in2", "two.out -> ds.in1", "mux.out -> ds.in2"]
    res = _run(blocks, wires, ["mux.out", "dp.out", "dk.out", "ds.out"], stop=2.0)
    v = res["mux.out"]
    np.testing.assert_array_equal(res["dp.out"], v[:, 0] * v[:, 0] + v[:, 1] * v[:, 1])
    np.testing.assert_allclose(res["dk.out"], v @ np.array([0.5, -1.5]), rtol=1e-15, atol=1e-15)
    np.testing.assert_array_equal(res["ds.out"], 2.0 * v[:, 0] + 2.0 * v[:, 1])


def test_zero_pole_step_response_against_scipy():
    zeros, poles, gain = [-2.0], [-1.0, [-1.0, 2.0], [-1.0, -2.0]], 3.0
    z, p = np.array([-2.0]), np.array([-1.0, -1.0 + 2.0j, -1.0 - 2.0j])
    num, den = signal.zpk2tf(z, p, gain)
    blocks = {"u": {"type": "Step", "time": 0.0},
              "zp": {"type": "ZeroPole", "zeros": zeros, "poles": poles, "gain": gain},
              "tf": {"type": "TransferFunction", "num": num.tolist(), "den": den.tolist()},
              "default": {"type": "ZeroPole", "poles": [-1.0, -3.0]}}
    res = _run(blocks, ["u.out -> zp.in", "u.out -> tf.in", "u.out -> default.in"],
               ["zp.out", "tf.out", "default.out"], stop=6.0, step=1e-2)
    t = res.time
    _, want = signal.step(signal.ZerosPolesGain(z, p, gain), T=t)
    np.testing.assert_allclose(res["zp.out"], want, rtol=0, atol=1e-8)
    np.testing.assert_array_equal(res["zp.out"], res["tf.out"])        # the same machinery, the same bits
    # Simulink's default zeros [1] and gain 1 over poles -1, -3: (s - 1)/((s + 1)(s + 3)); its step response
    # by partial fractions: -1/3 + e^-t - (2/3) e^-3t
    np.testing.assert_allclose(res["default.out"], -1 / 3 + np.exp(-t) - 2 / 3 * np.exp(-3 * t), rtol=0, atol=1e-8)


def test_zero_pole_with_as_many_zeros_as_poles_feeds_through():
    blocks = {"u": {"type": "Step", "time": 0.0}, "zp": {"type": "ZeroPole", "zeros": [-3.0], "poles": [-1.0],
                                                        "gain": 2.0}}
    res = _run(blocks, ["u.out -> zp.in"], ["zp.out"], stop=3.0, step=1e-2)
    # 2 (s + 3)/(s + 1): step response 6 - 4 e^-t, 2 at t = 0 (the direct feedthrough)
    assert res["zp.out"][0] == 2.0
    np.testing.assert_allclose(res["zp.out"], 6.0 - 4.0 * np.exp(-res.time), rtol=0, atol=1e-8)


def test_discrete_zero_pole_against_lfilter():
    ts = 0.05
    z, p, k = np.array([0.5, -0.25]), np.array([0.8, 0.3 + 0.4j, 0.3 - 0.4j]), 1.75
    num, den = signal.zpk2tf(z, p, k)
    blocks = {"s": dict(_sine(1.0), sample_time=ts),
              "dzp": {"type": "DiscreteZeroPole", "zeros": z.tolist(), "poles": [0.8, [0.3, 0.4], [0.3, -0.4]],
                      "gain": k, "sample_time": ts},
              "default": {"type": "DiscreteZeroPole", "sample_time": ts}}
    res = _run(blocks, ["s.out -> dzp.in", "s.out -> default.in"], ["s.out", "dzp.out", "default.out"], stop=3.0,
               step=ts)
    u = res["s.out"]
    b = np.concatenate([np.zeros(len(den) - len(num)), num])
    np.testing.assert_allclose(res["dzp.out"], signal.lfilter(b, den, u), rtol=0, atol=1e-12)
    # the default (z - 1)/(z (z - 0.5)): y[k] = 0.5 y[k-1] + u[k-1] - u[k-2]
    y = np.zeros_like(u)
    for i in range(len(u)):
        y[i] = (0.5 * y[i - 1] if i >= 1 else 0.0) + (u[i - 1] if i >= 1 else 0.0) - (u[i - 2] if i >= 2 else 0.0)
    np.testing.assert_allclose(res["default.out"], y, rtol=0, atol=1e-13)


@pytest.mark.parametrize("block, match", [
    ({"type": "ZeroPole", "zeros": [1, 2, 3], "poles": [-1, -2]}, "'zeros': 3 zeros but 2 poles"),
    ({"type": "ZeroPole", "poles": [-1, [-1, 2]]}, "'poles': the complex value -1\\+2j has no conjugate"),
    ({"type": "ZeroPole", "zeros": [[1, 2, 3]]}, "'zeros': a complex value is a pair"),
    ({"type": "ZeroPole", "zeros": ["a"]}, "'zeros'"),
    ({"type": "ZeroPole", "gain": [1, 2]}, "'gain'"),
    ({"type": "DiscreteZeroPole", "zeros": [0.1, 0.2], "poles": [0.5], "sample_time": 0.1}, "'zeros'"),
    ({"type": "Bias", "bias": [[1, 2]]}, "'bias'"),
    ({"type": "TrigonometricFunction", "function": "sec"}, "'function': expected one of"),
    ({"type": "Sqrt", "function": "cbrt"}, "'function': expected one of"),
])
def test_math_bad_parameters_name_the_parameter(block, match):
    with pytest.raises(ParameterError, match=match):
        simulate({"diagram": "bad", "solver": {"method": "rk4", "step": 0.1, "stop": 0.1},
                  "blocks": {"c": {"type": "Constant", "value": 1.0}, "b": block},
                  "connections": ["c.out -> b.in"], "log": []})
