"""Math (Product, Abs, MathFunction, Saturation, Switch, MinMax) and routing (Mux, Demux, Selector) blocks."""
from __future__ import annotations

import math

import numpy as np
import pytest

from quadflow.blocks.core.errors import CompileError, ParameterError
from quadflow.blocks.general.math_ops import MATH_FUNCTIONS, Abs, Gain, MathFunction, MinMax, Product, Saturation, Sum, Switch
from quadflow.blocks.general.routing import Demux, Mux, Selector
from quadflow.runner.api import simulate

S, V3 = (), (3,)


def built(cls, shapes, **params):
    """A block configured and shape-resolved as the compiler would do it."""
    b = cls(name="b", **params)
    b.resolved_shapes = b.output_shapes(list(shapes))
    return b


# ------------------------------------------------------------------------------------------------- Product

def test_product_scalars_use_floats():
    b = built(Product, [S, S, S], ops="**/")
    y = b.output(0.0, 2.0, 3.0, 4.0)
    assert y == 1.5 and type(y) is float
    assert built(Product, [S, S], ops="*/").output(0.0, 1.0, 4.0) == 0.25
    assert built(Product, [S, S], ops="**").output(0.0, 3.0, -2.0) == -6.0
    assert built(Product, [S], ops="/").output(0.0, 4.0) == 0.25
    assert built(Product, [S, S], ops="/*").output(0.0, 4.0, 2.0) == 0.5


def test_product_vectors_elementwise_and_broadcast():
    b = built(Product, [V3, S], ops="*/")
    assert b.resolved_shapes == [V3]
    np.testing.assert_allclose(b.output(0.0, np.array([1.0, 2.0, 3.0]), 2.0), [0.5, 1.0, 1.5])
    b = built(Product, [V3, V3, V3], ops="**/")
    np.testing.assert_allclose(b.output(0.0, (1.0, 2.0, 3.0), np.array([4.0, 5.0, 6.0]), (2.0, 2.0, 3.0)),
                               [2.0, 5.0, 6.0])


def test_product_bad_ops():
    for ops in ("", "*+", "x"):
        with pytest.raises(ParameterError, match="parameter 'ops': expected a string of \\* and /"):
            Product(ops=ops)


def test_product_division_by_zero_names_block(write):
    path = write("div.yaml", """
        diagram: div
        solver: {method: rk4, step: 0.1, stop: 1}
        blocks:
          one: {type: Constant, value: 1}
          den: {type: Step, time: 0.5, initial: 1, final: 0}
          q: {type: Product, ops: "*/"}
        connections: [one.out -> q.in1, den.out -> q.in2]
        log: [q.out]
        """)
    res = simulate(path, raise_on_error=False, engine="interpreted")
    assert res.status == "failed" and res.error.block == "q" and "ZeroDivisionError" in str(res.error)
    np.testing.assert_array_equal(res["q.out"], [1.0] * 5)
    # compiled, the division gives inf (C's arithmetic), and the non-finite check stops the run at the same
    # instant, naming the same block and the same rows
    res = simulate(path, raise_on_error=False, engine="compiled")
    assert res.status == "failed" and res.error.block == "q" and res.error.time == 0.5
    assert "NaN or infinite" in str(res.error)
    np.testing.assert_array_equal(res["q.out"], [1.0] * 5)


# ------------------------------------------------------------------------------------------ Abs, functions

def test_abs():
    assert built(Abs, [S]).output(0.0, -2.5) == 2.5
    np.testing.assert_array_equal(built(Abs, [V3]).output(0.0, np.array([-1.0, 0.0, 2.0])), [1.0, 0.0, 2.0])
    np.testing.assert_array_equal(built(Abs, [V3]).output(0.0, (-1.0, -2.0, 3.0)), [1.0, 2.0, 3.0])


UNARY_REF = {"exp": np.exp, "log": np.log, "log10": np.log10, "sqrt": np.sqrt, "square": np.square,
             "reciprocal": lambda x: 1.0 / x, "sin": np.sin, "cos": np.cos, "tan": np.tan, "asin": np.arcsin,
             "acos": np.arccos, "atan": np.arctan, "sinh": np.sinh, "cosh": np.cosh, "tanh": np.tanh,
             "sign": np.sign}
BINARY_REF = {"atan2": np.arctan2, "hypot": np.hypot, "pow": np.power, "min": np.minimum, "max": np.maximum}


def test_function_list_is_the_whitelist():
    assert set(MATH_FUNCTIONS) == set(UNARY_REF) | set(BINARY_REF)


@pytest.mark.parametrize("name", sorted(UNARY_REF))
def test_unary_functions_scalar_and_vector(name):
    xs = np.array([0.2, 0.5, 0.9])
    b = built(MathFunction, [S], function=name)
    assert [p.name for p in b.inputs] == ["in"]
    for x in xs:
        y = b.output(0.0, float(x))
        assert type(y) is float
        assert y == pytest.approx(float(UNARY_REF[name](x)), rel=1e-15, abs=1e-300)
    bv = built(MathFunction, [V3], function=name)
    np.testing.assert_allclose(bv.output(0.0, xs), UNARY_REF[name](xs), rtol=1e-15)


@pytest.mark.parametrize("name", sorted(BINARY_REF))
def test_binary_functions_scalar_and_vector(name):
    a, c = np.array([0.3, -1.5, 2.0]), np.array([2.0, 0.5, 3.0])
    b = built(MathFunction, [S, S], function=name)
    assert [p.name for p in b.inputs] == ["in1", "in2"]
    for x, y in zip(a, c):
        if name == "pow" and x < 0:
            continue
        assert b.output(0.0, float(x), float(y)) == pytest.approx(float(BINARY_REF[name](x, y)), rel=1e-15)
    bv = built(MathFunction, [V3, V3], function=name)
    with np.errstate(invalid="ignore"):
        np.testing.assert_allclose(bv.output(0.0, a, c), BINARY_REF[name](a, c), rtol=1e-15)


def test_atan2_argument_order():
    b = built(MathFunction, [S, S], function="atan2")
    assert b.output(0.0, 1.0, 0.0) == pytest.approx(math.pi / 2)     # atan2(y = in1, x = in2)
    assert built(MathFunction, [S], function="sign").output(0.0, 0.0) == 0.0


def test_unknown_function_lists_the_valid_ones():
    with pytest.raises(ParameterError) as info:
        MathFunction(function="erf")
    msg = str(info.value)
    assert "parameter 'function'" in msg and "'erf'" in msg
    for name in MATH_FUNCTIONS:
        assert name in msg


def test_scalar_domain_error_raises():
    with pytest.raises(ValueError):
        built(MathFunction, [S], function="log").output(0.0, -1.0)


# -------------------------------------------------------------------------------------- Saturation, Switch

def test_saturation_scalar_and_vector_limits():
    b = built(Saturation, [S], upper=1.0, lower=-2.0)
    assert [b.output(0.0, u) for u in (-5.0, -2.0, 0.3, 1.0, 7.0)] == [-2.0, -2.0, 0.3, 1.0, 1.0]
    assert type(b.output(0.0, 0.3)) is float
    v = built(Saturation, [V3], upper=[1, 2, 3], lower=[0, -1, 2.5])
    np.testing.assert_array_equal(v.output(0.0, np.array([5.0, -5.0, 2.7])), [1.0, -1.0, 2.7])
    w = built(Saturation, [S], upper=[1, 2], lower=0)
    assert w.resolved_shapes == [(2,)]
    np.testing.assert_array_equal(w.output(0.0, 1.5), [1.0, 1.5])
    assert Saturation().output(0.0, 3.0) == 0.5                      # Simulink's defaults: [-0.5, 0.5]


def test_saturation_bad_limits():
    with pytest.raises(ParameterError, match="'lower': must not exceed 'upper'"):
        Saturation(upper=0.0, lower=1.0)
    with pytest.raises(ParameterError, match="'lower'"):
        Saturation(upper=[1, 2], lower=[0, 0, 0])
    with pytest.raises(ParameterError, match="'upper': expected a scalar or a vector"):
        Saturation(upper=[[1, 2]], lower=0)


@pytest.mark.parametrize("criterion,threshold,table", [
    ("u2 >= threshold", 0.5, {0.4: "b", 0.5: "a", 0.6: "a"}),
    ("u2 > threshold", 0.5, {0.4: "b", 0.5: "b", 0.6: "a"}),
    ("u2 != 0", 0.5, {0.0: "b", -0.1: "a", 0.4: "a"}),
])
def test_switch_criteria(criterion, threshold, table):
    b = built(Switch, [S, S, S], criterion=criterion, threshold=threshold)
    assert [p.name for p in b.inputs] == ["in1", "ctrl", "in3"]
    for c, which in table.items():
        assert b.output(0.0, 1.0, c, 2.0) == (1.0 if which == "a" else 2.0)


def test_switch_vector_data_and_elementwise_ctrl():
    a, c = np.array([1.0, 2.0, 3.0]), np.array([10.0, 20.0, 30.0])
    b = built(Switch, [V3, S, V3])
    assert b.output(0.0, a, 1.0, c) is a
    e = built(Switch, [V3, V3, V3])
    np.testing.assert_array_equal(e.output(0.0, a, np.array([1.0, -1.0, 0.0]), c), [1.0, 20.0, 3.0])


def test_switch_bad_criterion_and_shapes(write):
    with pytest.raises(ParameterError, match="expected one of u2 >= threshold, u2 > threshold, u2 != 0"):
        Switch(criterion=">=")
    path = write("sw.yaml", """
        diagram: sw
        blocks:
          a: {type: Constant, value: [1, 2]}
          b: {type: Constant, value: 3}
          sw: {type: Switch}
        connections: [a.out -> sw.in1, b.out -> sw.ctrl, b.out -> sw.in3]
        """)
    with pytest.raises(CompileError, match="in1 is shape \\(2,\\) but in3 is a scalar"):
        simulate(path)


def test_minmax():
    b = built(MinMax, [S, S, S], function="max", inputs=3)
    assert [p.name for p in b.inputs] == ["in1", "in2", "in3"]
    assert b.output(0.0, 1.0, 5.0, -2.0) == 5.0
    v = built(MinMax, [V3, S], function="min", inputs=2)
    np.testing.assert_array_equal(v.output(0.0, np.array([1.0, 5.0, -2.0]), 2.0), [1.0, 2.0, -2.0])
    one = built(MinMax, [V3], function="min")
    assert one.resolved_shapes == [()]
    assert one.output(0.0, np.array([3.0, -1.0, 2.0])) == -1.0
    assert built(MinMax, [S], function="max").output(0.0, 4.0) == 4.0
    with pytest.raises(ParameterError, match="'inputs': must be >= 1"):
        MinMax(inputs=0)


def test_existing_gain_and_sum_still_work():
    assert Gain(gain=2.0).output(0.0, 3.0) == 6.0
    np.testing.assert_array_equal(Gain(gain=[[1, 2], [3, 4]]).output(0.0, np.array([1.0, 1.0])), [3.0, 7.0])
    assert Sum(signs="+-+").output(0.0, 1.0, 2.0, 4.0) == 3.0


# ------------------------------------------------------------------------------------------------- routing

def test_mux_shapes_and_values():
    b = built(Mux, [S, (2,), S], inputs=3)
    assert [p.name for p in b.inputs] == ["in1", "in2", "in3"]
    assert b.resolved_shapes == [(4,)]
    np.testing.assert_array_equal(b.output(0.0, 1.0, np.array([2.0, 3.0]), 4.0), [1.0, 2.0, 3.0, 4.0])
    np.testing.assert_array_equal(b.output(0.0, 1.0, (2.0, 3.0), 4.0), [1.0, 2.0, 3.0, 4.0])
    s = built(Mux, [S, S], inputs=2)
    y = s.output(0.0, 1.0, 2.0)
    assert isinstance(y, np.ndarray) and y.dtype == float and y.tolist() == [1.0, 2.0]
    w = built(Mux, [S, (3,)], inputs=[1, 3])
    assert w.resolved_shapes == [(4,)]
    with pytest.raises(ValueError, match="in2 has width 2, but 'inputs' says 3"):
        Mux(inputs=[1, 3]).output_shapes([(), (2,)])


def test_demux_shapes_and_values():
    b = built(Demux, [(4,)], outputs=4)
    assert [p.name for p in b.outputs] == ["out1", "out2", "out3", "out4"]
    assert b.resolved_shapes == [(), (), (), ()]
    ys = b.output(0.0, np.array([1.0, 2.0, 3.0, 4.0]))
    assert list(ys) == [1.0, 2.0, 3.0, 4.0] and all(type(y) is float for y in ys)
    assert list(b.output(0.0, (1.0, 2.0, 3.0, 4.0))) == [1.0, 2.0, 3.0, 4.0]
    eq = built(Demux, [(6,)], outputs=2)
    assert eq.resolved_shapes == [(3,), (3,)]
    a, c = eq.output(0.0, np.arange(6.0))
    np.testing.assert_array_equal(a, [0.0, 1.0, 2.0])
    np.testing.assert_array_equal(c, [3.0, 4.0, 5.0])
    w = built(Demux, [(4,)], outputs=[1, 3])
    assert w.resolved_shapes == [(), (3,)]
    first, rest = w.output(0.0, np.array([9.0, 8.0, 7.0, 6.0]))
    assert first == 9.0 and type(first) is float
    np.testing.assert_array_equal(rest, [8.0, 7.0, 6.0])
    one = built(Demux, [(3,)], outputs=1)
    np.testing.assert_array_equal(one.output(0.0, (1.0, 2.0, 3.0)), [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="cannot split a width-5 input into 2 equal outputs"):
        Demux(outputs=2).output_shapes([(5,)])
    with pytest.raises(ValueError, match="add up to 3"):
        Demux(outputs=[1, 2]).output_shapes([(4,)])


def test_selector_shapes_and_values():
    u = np.array([10.0, 11.0, 12.0, 13.0])
    one = built(Selector, [(4,)], indices=2)
    assert one.resolved_shapes == [()]
    y = one.output(0.0, u)
    assert y == 12.0 and type(y) is float
    assert one.output(0.0, (10.0, 11.0, 12.0, 13.0)) == 12.0
    many = built(Selector, [(4,)], indices=[3, 0, 0])
    assert many.resolved_shapes == [(3,)]
    np.testing.assert_array_equal(many.output(0.0, u), [13.0, 10.0, 10.0])
    single_list = built(Selector, [(4,)], indices=[1])
    assert single_list.resolved_shapes == [(1,)]
    with pytest.raises(ValueError, match="index 4 is out of range for a width-4 input"):
        Selector(indices=[0, 4]).output_shapes([(4,)])


@pytest.mark.parametrize("cls,params,fragment", [
    (Mux, {"inputs": 0}, "'inputs': expected a positive integer count"),
    (Mux, {"inputs": 2.5}, "'inputs': expected a positive integer count"),
    (Mux, {"inputs": [2, 0]}, "'inputs': widths must be positive integers"),
    (Mux, {"inputs": "two"}, "'inputs': expected a count n or a list of widths"),
    (Demux, {"outputs": -1}, "'outputs': expected a positive integer count"),
    (Selector, {"indices": -1}, "'indices': indices are 0-based non-negative integers"),
    (Selector, {"indices": [0.5]}, "'indices': indices are 0-based non-negative integers"),
    (Selector, {"indices": []}, "'indices': expected an index or a non-empty list"),
])
def test_routing_bad_parameters(cls, params, fragment):
    with pytest.raises(ParameterError, match=fragment):
        cls(**params)


def test_math_and_routing_through_yaml(write):
    path = write("route.yaml", """
        diagram: routing
        solver: {method: rk4, step: 0.1, stop: 1}
        blocks:
          clk: {type: Clock}
          two: {type: Constant, value: 2}
          vec: {type: Constant, value: [1, -2, 3]}
          mux: {type: Mux, inputs: [1, 3, 1]}
          sel: {type: Selector, indices: [4, 2]}
          dmx: {type: Demux, outputs: [1, 1]}
          sq: {type: MathFunction, function: pow}
          prod: {type: Product, ops: "**/"}
          mag: {type: Abs}
          lim: {type: Saturation, upper: 0.5, lower: -0.5}
          big: {type: MinMax, function: max}
          sw: {type: Switch, criterion: u2 > threshold, threshold: 0.45}
        connections:
          - clk.out -> mux.in1, sq.in1, prod.in1, sw.ctrl
          - vec.out -> mux.in2
          - two.out -> mux.in3, sq.in2, prod.in2, prod.in3
          - mux.out -> sel.in
          - sel.out -> dmx.in, mag.in
          - dmx.out2 -> lim.in
          - mag.out -> big.in1
          - lim.out -> sw.in1
          - dmx.out1 -> sw.in3
        log: [mux.out, sel.out, dmx.out1, dmx.out2, sq.out, prod.out, mag.out, lim.out, big.out, sw.out]
        """)
    res = simulate(path)
    t = res.time
    n = len(t)
    np.testing.assert_allclose(res["mux.out"], np.column_stack([t, np.tile([1, -2, 3], (n, 1)), 2 * np.ones(n)]))
    np.testing.assert_allclose(res["sel.out"], np.tile([2.0, -2.0], (n, 1)))
    np.testing.assert_allclose(res["dmx.out1"], 2.0)
    np.testing.assert_allclose(res["dmx.out2"], -2.0)
    np.testing.assert_allclose(res["sq.out"], t ** 2, atol=1e-15)
    np.testing.assert_allclose(res["prod.out"], t, atol=1e-15)
    np.testing.assert_allclose(res["mag.out"], np.tile([2.0, 2.0], (n, 1)))
    np.testing.assert_allclose(res["lim.out"], -0.5)
    np.testing.assert_allclose(res["big.out"], 2.0)
    np.testing.assert_allclose(res["sw.out"], np.where(t > 0.45, -0.5, 2.0))


def test_routing_shape_errors_in_yaml(write):
    path = write("bad.yaml", """
        diagram: bad
        blocks:
          v: {type: Constant, value: [1, 2, 3]}
          sel: {type: Selector, indices: 3}
        connections: [v.out -> sel.in]
        """)
    with pytest.raises(CompileError) as info:
        simulate(path)
    assert "block 'sel'" in str(info.value) and "index 3 is out of range for a width-3 input" in str(info.value)


LOOP = """
diagram: muxloop
solver: {method: rk4, step: 0.1, stop: 0.3}
blocks:
  mux: {type: Mux, inputs: INPUTS}
  one: {type: Constant, value: 1}
  sel: {type: Selector, indices: 0}
  d: {type: UnitDelay, sample_time: 0.1}
  add: {type: Sum}
connections:
  - one.out -> mux.in1
  - d.out -> mux.in2
  - mux.out -> sel.in
  - sel.out -> add.in1
  - d.out -> add.in2
  - add.out -> d.in
log: [mux.out, add.out]
"""


def test_mux_in_a_feedback_loop_needs_widths(write):
    # shapes around a loop are not known when the Mux is reached: declared widths settle them
    res = simulate(write("loop.yaml", LOOP.replace("INPUTS", "[1, 1]")))
    np.testing.assert_array_equal(res["mux.out"], [[1, 0], [1, 1], [1, 2], [1, 3]])
    np.testing.assert_array_equal(res["add.out"], [1, 2, 3, 4])
    with pytest.raises(CompileError, match="give 'inputs' as a list of widths"):
        simulate(write("loop2.yaml", LOOP.replace("INPUTS", "2")))


def test_unknown_input_shapes_use_declared_widths():
    assert Demux(outputs=[1, 2]).output_shapes(["any"]) == [(), (2,)]
    with pytest.raises(ValueError, match="give 'outputs' as a list of widths"):
        Demux(outputs=2).output_shapes(["any"])
    assert Selector(indices=[0, 1]).output_shapes(["any"]) == [(2,)]
    assert Mux(inputs=[2, 1]).output_shapes([(2,), "any"]) == [(3,)]


def test_sum_and_gain_take_tuple_valued_vector_wires(tmp_path):
    """Vector wires may carry tuples (the plant's outputs do): Sum and Gain must add, not concatenate."""
    from quadflow.runner.api import simulate
    (tmp_path / "tup.py").write_text(
        "from quadflow import Block, Port\n"
        "class Tup(Block):\n"
        "    outputs = (Port('out', shape=(3,)),)\n"
        "    def output(self, t):\n"
        "        return (1.0, 2.0, 3.0)\n")
    p = tmp_path / "t.yaml"
    p.write_text("diagram: tuples\nimports: [tup.py]\nsolver: {stop: 0.02, step: 0.01}\nblocks:\n"
                 "  a: {type: Tup}\n  b: {type: Tup}\n  s: {type: Sum, signs: '+-+'}\n  d: {type: Sum, signs: '++'}\n"
                 "  g: {type: Gain, gain: 2}\n"
                 "connections: [a.out -> s.in1, b.out -> s.in2, a.out -> s.in3, a.out -> d.in1, b.out -> d.in2,"
                 " a.out -> g.in]\nlog: [s.out, d.out, g.out]\n")
    res = simulate(p)
    assert np.allclose(res["s.out"][-1], [1, 2, 3])
    assert np.allclose(res["d.out"][-1], [2, 4, 6])
    assert np.allclose(res["g.out"][-1], [2, 4, 6])


def test_the_blocks_tests_run_interpreted_and_compared_compiled(write):
    """Guard of tests/conftest.py's both_tiers: a simulate() in these tests runs the interpreted tier (its
    default is auto) and that run is repeated compiled and compared, so every block's reference test checks
    both tiers."""
    from quadflow.runner.compiled import ccompile
    from quadflow.runner.interpreted.engine import Simulation
    if ccompile.find_compiler() is None:
        pytest.skip("no C compiler: only the interpreted tier runs")
    assert Simulation.run.__name__ == "run_both"
    res = simulate(write("g.yaml", """
        diagram: g
        solver: {method: rk4, step: 0.1, stop: 0.3}
        blocks:
          one: {type: Constant, value: 2}
          g: {type: Gain, gain: 3}
        connections: [one.out -> g.in]
        log: [g.out]
        """))
    assert res.extra["engine"]["tier"] == "interpreted"
    np.testing.assert_array_equal(res["g.out"], [6.0] * 4)
