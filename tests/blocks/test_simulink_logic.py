"""Relational Operator, Logical Operator, Compare To Constant and Compare To Zero through the engine, against
numpy's comparisons and logical functions (true 1.0, false 0.0; an input is true when it is not 0).

Sampled inputs are ramps on a binary grid (k/8: exact), so that equality and every threshold are met exactly.
In continuous time the ordered comparisons switch at the located crossing: the integral of the comparison's
output is the crossing time, found here by scipy's brentq. The autouse fixture of tests/conftest.py reruns each
diagram in the compiled tier and requires the same bits and events.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from quadflow import simulate
from quadflow.blocks.core.errors import ParameterError

DT = 1.0 / 8


def _run(blocks, wires, log, stop, step=DT, method="rk4"):
    res = simulate({"diagram": "logic_reference", "solver": {"method": method, "step": step, "stop": stop},
                    "blocks": blocks, "connections": wires, "log": log})
    assert res.status == "completed"
    return res


def _ramp(initial, slope=1.0):
    return {"type": "Ramp", "slope": slope, "initial": initial, "sample_time": DT}


OPS = {"==": np.equal, "~=": np.not_equal, "!=": np.not_equal, "<": np.less, "<=": np.less_equal,
       ">=": np.greater_equal, ">": np.greater}


def test_relational_operator_every_operator_sampled():
    # a rises 1/s from -2, b falls 1/2 per s from 1: they meet exactly at t = 2 (a = b = 0)
    blocks = {"a": _ramp(-2.0), "b": _ramp(1.0, -0.5)}
    for k, op in enumerate(OPS):
        blocks[f"r{k}"] = {"type": "RelationalOperator", "operator": op}
    wires = [w for k in range(len(OPS)) for w in (f"a.out -> r{k}.in1", f"b.out -> r{k}.in2")]
    res = _run(blocks, wires, ["a.out", "b.out"] + [f"r{k}.out" for k in range(len(OPS))], stop=4.0)
    a, b = res["a.out"], res["b.out"]
    assert np.sum(a == b) == 1
    for k, (op, f) in enumerate(OPS.items()):
        np.testing.assert_array_equal(res[f"r{k}.out"], f(a, b).astype(float), err_msg=op)


def test_relational_operator_vector_against_scalar():
    blocks = {"a": _ramp(-1.0), "b": _ramp(2.0, -1.0), "mux": {"type": "Mux", "inputs": 2},
              "half": {"type": "Constant", "value": 0.5},
              "ge": {"type": "RelationalOperator", "operator": ">="},
              "lt": {"type": "RelationalOperator", "operator": "<"}}
    wires = ["a.out -> mux.in1", "b.out -> mux.in2", "mux.out -> ge.in1", "half.out -> ge.in2",
             "half.out -> lt.in1", "mux.out -> lt.in2"]
    res = _run(blocks, wires, ["mux.out", "ge.out", "lt.out"], stop=3.0)
    u = res["mux.out"]
    assert np.sum(u == 0.5) == 2               # the threshold met exactly by both elements
    np.testing.assert_array_equal(res["ge.out"], (u >= 0.5).astype(float))
    np.testing.assert_array_equal(res["lt.out"], (0.5 < u).astype(float))


def test_compare_to_constant_and_zero_at_the_threshold():
    blocks = {"u": _ramp(-1.5)}
    for k, op in enumerate(OPS):
        blocks[f"c{k}"] = {"type": "CompareToConstant", "operator": op, "constant": 0.75}
        blocks[f"z{k}"] = {"type": "CompareToZero", "operator": op}
    blocks["default"] = {"type": "CompareToConstant"}         # u <= 3.0
    blocks["zdefault"] = {"type": "CompareToZero"}            # u <= 0
    names = [n for n in blocks if n != "u"]
    res = _run(blocks, [f"u.out -> {n}.in" for n in names], ["u.out"] + [f"{n}.out" for n in names], stop=6.0)
    u = res["u.out"]
    assert np.sum(u == 0.75) == 1 and np.sum(u == 0.0) == 1 and np.sum(u == 3.0) == 1
    for k, (op, f) in enumerate(OPS.items()):
        np.testing.assert_array_equal(res[f"c{k}.out"], f(u, 0.75).astype(float), err_msg=op)
        np.testing.assert_array_equal(res[f"z{k}.out"], f(u, 0.0).astype(float), err_msg=op)
    np.testing.assert_array_equal(res["default.out"], (u <= 3.0).astype(float))
    np.testing.assert_array_equal(res["zdefault.out"], (u <= 0.0).astype(float))


def test_compare_to_constant_vector_constant():
    blocks = {"u": _ramp(-1.0), "c": {"type": "CompareToConstant", "operator": ">", "constant": [0.0, 1.0, 2.0]}}
    res = _run(blocks, ["u.out -> c.in"], ["u.out", "c.out"], stop=3.0)
    u = res["u.out"]
    np.testing.assert_array_equal(res["c.out"], (u[:, None] > np.array([0.0, 1.0, 2.0])).astype(float))


def _pulse(period, delay=0.0):
    return {"type": "Pulse", "amplitude": 1.0, "period": period, "duty": 50.0, "delay": delay, "sample_time": DT}


LOGIC = {"AND": lambda v: np.all(v, axis=0), "OR": lambda v: np.any(v, axis=0),
         "NAND": lambda v: ~np.all(v, axis=0), "NOR": lambda v: ~np.any(v, axis=0),
         "XOR": lambda v: np.sum(v, axis=0) % 2 == 1, "NXOR": lambda v: np.sum(v, axis=0) % 2 == 0}


def test_logical_operator_three_inputs_every_operator():
    # three square waves of periods 1, 2 and 4 s: all eight combinations occur; the third is scaled by -2.5
    # (any non-zero value is true)
    blocks = {"p1": _pulse(1.0), "p2": _pulse(2.0), "p4": _pulse(4.0), "neg": {"type": "Gain", "gain": -2.5},
              "not": {"type": "LogicalOperator", "operator": "NOT"}}
    for op in LOGIC:
        blocks[op] = {"type": "LogicalOperator", "operator": op, "inputs": 3}
    wires = ["p4.out -> neg.in", "p1.out -> not.in"] + \
        [w for op in LOGIC for w in (f"p1.out -> {op}.in1", f"p2.out -> {op}.in2", f"neg.out -> {op}.in3")]
    res = _run(blocks, wires, ["p1.out", "p2.out", "neg.out", "not.out"] + [f"{op}.out" for op in LOGIC], stop=8.0)
    v = np.stack([res["p1.out"] != 0, res["p2.out"] != 0, res["neg.out"] != 0])
    assert len({tuple(c) for c in v.T}) == 8
    for op, f in LOGIC.items():
        np.testing.assert_array_equal(res[f"{op}.out"], f(v).astype(float), err_msg=op)
    np.testing.assert_array_equal(res["not.out"], (res["p1.out"] == 0).astype(float))


def test_logical_operator_one_vector_input_reduces_and_vectors_combine_elementwise():
    blocks = {"p1": _pulse(1.0), "p2": _pulse(2.0), "mux": {"type": "Mux", "inputs": 2},
              "all": {"type": "LogicalOperator", "operator": "AND", "inputs": 1},
              "xor1": {"type": "LogicalOperator", "operator": "XOR", "inputs": 1},
              "one": {"type": "Constant", "value": 1.0},
              "or_vec": {"type": "LogicalOperator", "operator": "NOR", "inputs": 2},
              "not_vec": {"type": "LogicalOperator", "operator": "NOT"}}
    wires = ["p1.out -> mux.in1", "p2.out -> mux.in2", "mux.out -> all.in", "mux.out -> xor1.in",
             "mux.out -> or_vec.in1", "p1.out -> or_vec.in2", "mux.out -> not_vec.in"]
    res = _run(blocks, wires, ["mux.out", "all.out", "xor1.out", "or_vec.out", "not_vec.out"], stop=4.0)
    v = res["mux.out"] != 0
    np.testing.assert_array_equal(res["all.out"], np.all(v, axis=1).astype(float))
    np.testing.assert_array_equal(res["xor1.out"], np.logical_xor(v[:, 0], v[:, 1]).astype(float))
    np.testing.assert_array_equal(res["or_vec.out"], (~(v | v[:, [0]])).astype(float))
    np.testing.assert_array_equal(res["not_vec.out"], (~v).astype(float))


def test_continuous_comparisons_switch_at_the_located_crossing():
    """2 sin(2 t) > t - 1 holds until t1 (brentq); its output integrated is t1 within the crossing tolerance."""
    t1 = brentq(lambda t: 2.0 * math.sin(2.0 * t) - (t - 1.0), 1.0, 2.0, xtol=1e-15)
    blocks = {"s": {"type": "Sine", "amplitude": 2.0, "frequency": 2.0}, "r": {"type": "Ramp", "initial": -1.0},
              "gt": {"type": "RelationalOperator", "operator": ">"}, "i_gt": {"type": "Integrator"},
              "gt_off": {"type": "RelationalOperator", "operator": ">", "zero_crossing": False},
              "i_off": {"type": "Integrator"},
              # u - 1 <= 0 until t = 2: Compare To Zero on the ramp, and Compare To Constant on the sine
              "cz": {"type": "CompareToZero", "operator": "<="}, "i_cz": {"type": "Integrator"},
              "cc": {"type": "CompareToConstant", "operator": ">=", "constant": 1.0}, "i_cc": {"type": "Integrator"}}
    wires = ["s.out -> gt.in1", "r.out -> gt.in2", "gt.out -> i_gt.in", "s.out -> gt_off.in1",
             "r.out -> gt_off.in2", "gt_off.out -> i_off.in", "r.out -> cz.in", "cz.out -> i_cz.in",
             "s.out -> cc.in", "cc.out -> i_cc.in"]
    res = _run(blocks, wires, ["gt.out", "i_gt.out", "i_off.out", "i_cz.out", "i_cc.out"], stop=3.0, step=0.25)
    assert abs(res["i_gt.out"][-1] - t1) < 1e-9
    assert abs(res["i_cz.out"][-1] - 1.0) < 1e-9            # r = t - 1 <= 0 for t <= 1
    # 2 sin(2t) >= 1 for t in [pi/12, 5 pi/12] (and not again before 3 s, where it would start at 13 pi/12)
    assert abs(res["i_cc.out"][-1] - (5 - 1) * math.pi / 12) < 1e-9
    # without zero crossings the switch falls inside a step: the integral is off by far more
    assert abs(res["i_off.out"][-1] - t1) > 1e-4


@pytest.mark.parametrize("block, match", [
    ({"type": "RelationalOperator", "operator": "=<"}, "'operator': expected one of"),
    ({"type": "RelationalOperator", "operator": "isNaN"}, "'operator': expected one of"),
    ({"type": "CompareToConstant", "constant": "x"}, "'constant'"),
    ({"type": "CompareToConstant", "constant": [[1, 2], [3, 4]]}, "'constant': expected a number or a vector"),
    ({"type": "LogicalOperator", "operator": "NOT", "inputs": 3}, "'inputs': NOT takes one input"),
    ({"type": "LogicalOperator", "operator": "XAND"}, "'operator': expected one of"),
    ({"type": "LogicalOperator", "inputs": 0}, "'inputs': must be >= 1"),
])
def test_logic_bad_parameters_name_the_parameter(block, match):
    with pytest.raises(ParameterError, match=match):
        simulate({"diagram": "bad", "solver": {"method": "rk4", "step": 0.1, "stop": 0.1},
                  "blocks": {"c": {"type": "Constant", "value": 1.0}, "b": block}, "connections": [], "log": []})


DETECT = {"DetectRisePositive": lambda p, u: (u > 0) & (p <= 0),
          "DetectRiseNonnegative": lambda p, u: (u >= 0) & (p < 0),
          "DetectFallNegative": lambda p, u: (u < 0) & (p >= 0),
          "DetectFallNonpositive": lambda p, u: (u <= 0) & (p > 0),
          "DetectIncrease": lambda p, u: u > p, "DetectDecrease": lambda p, u: u < p,
          "DetectChange": lambda p, u: u != p}


@pytest.mark.parametrize("initial", [0.0, -1.0, 2.0])
def test_detect_blocks_against_the_previous_sample(initial):
    # a staircase through -1, 0, 1 and back (each level held several samples: changes, holds, and zero itself)
    levels = [0.0, 0.0, 1.0, 1.0, 0.0, -1.0, -1.0, 0.0, 0.0, 1.0, -1.0, 0.0, 2.0, 2.0]
    blocks = {"u": {"type": "RepeatingSequence", "times": [0.0] + [v for k in range(1, len(levels))
                                                                   for v in (k * 0.25, k * 0.25)] + [len(levels) * 0.25],
                    "values": [v for v in levels for _ in range(2)], "sample_time": DT}}
    for name in DETECT:
        blocks[name] = {"type": name, "initial": initial}
    res = _run(blocks, [f"u.out -> {n}.in" for n in DETECT], ["u.out"] + [f"{n}.out" for n in DETECT], stop=3.5)
    u = res["u.out"]
    assert set(np.unique(u)) == {-1.0, 0.0, 1.0, 2.0}
    prev = np.concatenate([[initial], u[:-1]])
    for name, f in DETECT.items():
        np.testing.assert_array_equal(res[f"{name}.out"], f(prev, u).astype(float), err_msg=name)
        assert name == "DetectRiseNonnegative" or np.any(res[f"{name}.out"] == 1.0), name


def test_detect_on_a_vector_at_a_slower_rate():
    blocks = {"s": {"type": "Sine", "frequency": 2.0, "sample_time": 0.25}, "c": {"type": "Constant", "value": 0.0},
              "mux": {"type": "Mux", "inputs": 2},
              "d": {"type": "DetectChange", "sample_time": 0.25, "initial": [0.0, 1.0]}}
    res = _run(blocks, ["s.out -> mux.in1", "c.out -> mux.in2", "mux.out -> d.in"], ["mux.out", "d.out"], stop=2.0)
    u, y = res["mux.out"], res["d.out"]
    hits = np.arange(0, len(u), 2)                    # the block's 0.25 s hits on the 1/8 s grid
    prev = np.vstack([[0.0, 1.0], u[hits][:-1]])
    np.testing.assert_array_equal(y[hits], (u[hits] != prev).astype(float))
    np.testing.assert_array_equal(y[hits[:-1] + 1], y[hits[:-1]])     # held between hits
    assert y[0, 1] == 1.0 and np.all(y[2:, 1] == 0.0)
