"""The lookup tables (LookupTable1D, LookupTable2D, LookupTableND) through the engine, against references that do
not come from the blocks: numpy.interp (1-D linear, clipped), scipy's RegularGridInterpolator (2-D and 3-D,
multilinear, its linear extrapolation with ``fill_value=None``), and Simulink's definitions written here for
nearest (ties to the higher breakpoint), flat ('use input below'), linear Lagrange and linear extrapolation.

The inputs are ramps on a binary grid (k/8: exact), which hit every breakpoint exactly and run past both ends of
the table; a breakpoint hit gives its table value exactly. The autouse fixture of tests/conftest.py reruns each
diagram in the compiled tier and requires the same bits.
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import RegularGridInterpolator

from quadflow import simulate
from quadflow.blocks.core.errors import ParameterError

DT = 1.0 / 8

BP = [0.0, 1.0, 2.5, 4.0]
TABLE = [1.0, 3.0, -2.0, 5.0]


def _run(blocks, wires, log, stop, step=DT):
    res = simulate({"diagram": "lookup_reference", "solver": {"method": "rk4", "step": step, "stop": stop},
                    "blocks": blocks, "connections": wires, "log": log})
    assert res.status == "completed"
    return res


def _ramp(initial, slope=1.0):
    return {"type": "Ramp", "slope": slope, "initial": initial, "sample_time": DT}


def nearest_reference(x, bp, table):
    """The table value at the breakpoint nearest x (clipped); halfway between two, the higher one."""
    bp = np.asarray(bp)
    out = []
    for v in np.clip(x, bp[0], bp[-1]):
        d = np.abs(bp - v)
        out.append(table[int(np.flatnonzero(d == d.min())[-1])])
    return np.array(out)


def flat_reference(x, bp, table):
    """The table value at the last breakpoint at or below x (the first one below the table)."""
    idx = np.clip(np.searchsorted(bp, x, side="right") - 1, 0, len(bp) - 1)
    return np.asarray(table)[idx]


def linear_extrapolation_reference(x, bp, table):
    """np.interp inside; outside, the end interval's line: y0 + (x - b0) (y1 - y0) / (b1 - b0)."""
    y = np.interp(x, bp, table)
    lo, hi = x < bp[0], x > bp[-1]
    y[lo] = table[0] + (x[lo] - bp[0]) * (table[1] - table[0]) / (bp[1] - bp[0])
    y[hi] = table[-2] + (x[hi] - bp[-2]) * (table[-1] - table[-2]) / (bp[-1] - bp[-2])
    return y


def test_lookup_1d_every_method_against_its_definition():
    blocks = {"u": _ramp(-2.0),
              "clip": {"type": "LookupTable1D", "table": TABLE, "breakpoints": BP},
              "extrap": {"type": "LookupTable1D", "table": TABLE, "breakpoints": BP, "extrapolation": "linear"},
              "lagrange": {"type": "LookupTable1D", "table": TABLE, "breakpoints": BP,
                           "interpolation": "linear_lagrange", "extrapolation": "linear"},
              "nearest": {"type": "LookupTable1D", "table": TABLE, "breakpoints": BP, "interpolation": "nearest"},
              "flat": {"type": "LookupTable1D", "table": TABLE, "breakpoints": BP, "interpolation": "flat"},
              "default": {"type": "LookupTable1D"}}
    names = ["clip", "extrap", "lagrange", "nearest", "flat", "default"]
    res = _run(blocks, [f"u.out -> {n}.in" for n in names], ["u.out"] + [f"{n}.out" for n in names], stop=8.0)
    x = res["u.out"]
    assert x[0] == -2.0 and x[-1] == 6.0
    np.testing.assert_allclose(res["clip.out"], np.interp(x, BP, TABLE), rtol=0, atol=1e-14)
    np.testing.assert_allclose(res["extrap.out"], linear_extrapolation_reference(x, BP, TABLE), rtol=0, atol=1e-13)
    # Lagrange: (1 - f) y0 + f y1 with the same f; the same line as point-slope up to rounding
    np.testing.assert_allclose(res["lagrange.out"], linear_extrapolation_reference(x, BP, TABLE), rtol=0,
                               atol=1e-13)
    np.testing.assert_array_equal(res["nearest.out"], nearest_reference(x, BP, TABLE))
    np.testing.assert_array_equal(res["flat.out"], flat_reference(x, BP, TABLE))
    # Simulink's default table: tanh on -5..5, against np.interp
    np.testing.assert_allclose(res["default.out"], np.interp(x, np.arange(-5.0, 6.0), np.tanh(np.arange(-5.0, 6.0))),
                               rtol=0, atol=1e-15)
    # every breakpoint is hit exactly and gives its table value exactly, in every method
    for b, v in zip(BP, TABLE):
        k = np.flatnonzero(x == b)
        assert k.size == 1
        for n in ("clip", "extrap", "lagrange", "nearest", "flat"):
            assert res[f"{n}.out"][k[0]] == v, (n, b)
    # the halfway point between 1.0 and 2.5 (1.75) goes to the higher breakpoint; just below it to the lower
    assert res["nearest.out"][np.flatnonzero(x == 1.75)[0]] == -2.0
    assert res["nearest.out"][np.flatnonzero(x == 1.625)[0]] == 3.0
    # flat holds the value below up to the next breakpoint, and the last value from the last breakpoint on
    assert res["flat.out"][np.flatnonzero(x == 2.375)[0]] == 3.0
    assert np.all(res["flat.out"][x >= 4.0] == 5.0) and np.all(res["flat.out"][x < 1.0] == 1.0)
    # extrapolation at both ends: clip holds, linear follows the end intervals' slopes (2 below, 14/3 above)
    assert np.all(res["clip.out"][x < 0] == 1.0) and np.all(res["clip.out"][x > 4] == 5.0)
    assert res["extrap.out"][0] == 1.0 + (-2.0) * 2.0
    np.testing.assert_allclose(res["extrap.out"][-1], 5.0 + 2.0 * 7.0 / 1.5, rtol=1e-15)


def test_lookup_1d_vector_input_element_wise():
    blocks = {"a": _ramp(-1.0), "b": _ramp(5.0, -1.0), "mux": {"type": "Mux", "inputs": 2},
              "lt": {"type": "LookupTable1D", "table": TABLE, "breakpoints": BP, "extrapolation": "linear"}}
    res = _run(blocks, ["a.out -> mux.in1", "b.out -> mux.in2", "mux.out -> lt.in"], ["mux.out", "lt.out"], 6.0)
    u = res["mux.out"]
    want = np.stack([linear_extrapolation_reference(u[:, j], BP, TABLE) for j in range(2)], axis=1)
    np.testing.assert_allclose(res["lt.out"], want, rtol=0, atol=1e-13)


B1 = [0.0, 1.0, 3.0]
B2 = [-1.0, 0.0, 0.5, 2.0]
T2 = [[1.0, 2.0, 0.5, -1.0], [4.0, -3.0, 2.0, 6.0], [0.0, 1.5, 7.0, 2.5]]


def _grid_2d(interpolation="linear", extrapolation="clip"):
    return {"type": "LookupTable2D", "table": T2, "breakpoints1": B1, "breakpoints2": B2,
            "interpolation": interpolation, "extrapolation": extrapolation}


def test_lookup_2d_against_scipy_regular_grid():
    # in1 sweeps the rows' range and beyond, in2 the columns' (at another speed, so the grid is covered)
    blocks = {"u1": _ramp(-1.5), "u2": _ramp(-2.5),
              "s2": {"type": "Sine", "amplitude": 2.6, "frequency": 3.1, "bias": 0.4, "sample_time": DT},
              "clip": _grid_2d(), "extrap": _grid_2d(extrapolation="linear"),
              "clip_s": _grid_2d(), "extrap_s": _grid_2d(extrapolation="linear"),
              "nearest": _grid_2d("nearest"), "flat": _grid_2d("flat"), "default": {"type": "LookupTable2D"},
              "two": {"type": "Constant", "value": 2.0}, "five": {"type": "Constant", "value": 5.5}}
    names = ["clip", "extrap", "nearest", "flat"]
    wires = [f"u1.out -> {n}.in1" for n in names] + [f"u2.out -> {n}.in2" for n in names] + \
        ["two.out -> default.in1", "five.out -> default.in2", "u1.out -> clip_s.in1", "s2.out -> clip_s.in2",
         "u1.out -> extrap_s.in1", "s2.out -> extrap_s.in2"]
    res = _run(blocks, wires, ["u1.out", "u2.out", "s2.out", "default.out", "clip_s.out", "extrap_s.out"]
               + [f"{n}.out" for n in names], stop=6.0)
    x1, x2, s2 = res["u1.out"], res["u2.out"], res["s2.out"]
    pts = np.stack([x1, x2], axis=1)
    clipped = np.stack([np.clip(x1, B1[0], B1[-1]), np.clip(x2, B2[0], B2[-1])], axis=1)
    lin = RegularGridInterpolator((B1, B2), np.array(T2), method="linear")
    np.testing.assert_allclose(res["clip.out"], lin(clipped), rtol=0, atol=1e-13)
    ext = RegularGridInterpolator((B1, B2), np.array(T2), method="linear", bounds_error=False, fill_value=None)
    np.testing.assert_allclose(res["extrap.out"], ext(pts), rtol=0, atol=1e-12)
    # a sine across the columns, beyond both ends, while in1 ramps across the rows
    assert s2.min() < B2[0] and s2.max() > B2[-1]
    np.testing.assert_allclose(res["extrap_s.out"], ext(np.stack([x1, s2], axis=1)), rtol=0, atol=1e-12)
    np.testing.assert_allclose(res["clip_s.out"], lin(np.stack([np.clip(x1, B1[0], B1[-1]),
                                                               np.clip(s2, B2[0], B2[-1])], axis=1)),
                               rtol=0, atol=1e-13)
    # nearest and flat per dimension, written here (ties to the higher breakpoint; 'use input below')
    idx = [np.array([int(np.flatnonzero(np.abs(np.asarray(b) - v) == np.abs(np.asarray(b) - v).min())[-1])
                     for v in np.clip(x, b[0], b[-1])]) for x, b in ((x1, B1), (x2, B2))]
    np.testing.assert_array_equal(res["nearest.out"], np.array(T2)[idx[0], idx[1]])
    below = [np.clip(np.searchsorted(b, x, side="right") - 1, 0, len(b) - 1) for x, b in ((x1, B1), (x2, B2))]
    np.testing.assert_array_equal(res["flat.out"], np.array(T2)[below[0], below[1]])
    # the extrapolation reached beyond all four edges, and grid points were hit exactly
    assert x1.min() < B1[0] and x1.max() > B1[-1] and x2.min() < B2[0] and x2.max() > B2[-1]
    on_grid = np.isin(x1, B1) & np.isin(x2, B2)
    assert on_grid.sum() == 3
    for k in np.flatnonzero(on_grid):
        assert res["clip.out"][k] == T2[B1.index(x1[k])][B2.index(x2[k])]
    # Simulink's default 2-D table at (2, 5.5): between 19 and 20 on row 2
    assert res["default.out"][0] == 19.5


def test_lookup_nd_three_dimensions_against_scipy():
    rng = np.random.default_rng(7)
    g = ([0.0, 1.0, 2.0], [-1.0, 1.0], [0.0, 0.5, 1.0, 4.0])
    table = rng.normal(size=(3, 2, 4)).round(3)
    blocks = {"u1": _ramp(-0.5, 0.5), "u2": _ramp(-1.5, 0.625), "u3": _ramp(-0.25, 0.875),
              "lt": {"type": "LookupTableND", "table": table.tolist(), "breakpoints": [list(b) for b in g],
                     "extrapolation": "linear"},
              "clip": {"type": "LookupTableND", "table": table.tolist(), "breakpoints": [list(b) for b in g]}}
    wires = [f"u{j}.out -> {n}.in{j}" for j in (1, 2, 3) for n in ("lt", "clip")]
    res = _run(blocks, wires, ["u1.out", "u2.out", "u3.out", "lt.out", "clip.out"], stop=6.0)
    pts = np.stack([res["u1.out"], res["u2.out"], res["u3.out"]], axis=1)
    ext = RegularGridInterpolator(g, table, method="linear", bounds_error=False, fill_value=None)
    np.testing.assert_allclose(res["lt.out"], ext(pts), rtol=0, atol=1e-12)
    lin = RegularGridInterpolator(g, table, method="linear")
    clipped = np.stack([np.clip(pts[:, j], g[j][0], g[j][-1]) for j in range(3)], axis=1)
    np.testing.assert_allclose(res["clip.out"], lin(clipped), rtol=0, atol=1e-12)


def test_lookup_nd_one_dimension_is_the_1d_table():
    blocks = {"u": _ramp(-2.0), "nd": {"type": "LookupTableND", "table": TABLE, "breakpoints": [BP]},
              "one": {"type": "LookupTable1D", "table": TABLE, "breakpoints": BP}}
    res = _run(blocks, ["u.out -> nd.in", "u.out -> one.in"], ["nd.out", "one.out"], stop=8.0)
    np.testing.assert_array_equal(res["nd.out"], res["one.out"])


@pytest.mark.parametrize("block, match", [
    ({"type": "LookupTable1D", "table": [1, 2, 3], "breakpoints": [0, 2, 1]}, "'breakpoints'.*strictly increasing"),
    ({"type": "LookupTable1D", "table": [1, 2, 3], "breakpoints": [0, 1, 1]}, "'breakpoints'.*strictly increasing"),
    ({"type": "LookupTable1D", "table": [1, 2], "breakpoints": [0, 1, 2]}, "'table': expected 3 values"),
    ({"type": "LookupTable1D", "table": [1], "breakpoints": [0]}, "'breakpoints': expected at least two"),
    ({"type": "LookupTable1D", "interpolation": "flat", "extrapolation": "linear"}, "'extrapolation'"),
    ({"type": "LookupTable1D", "table": [1, 2], "breakpoints": [0, "inf"]}, "'breakpoints'"),
    ({"type": "LookupTable2D", "table": [[1, 2], [3, 4]], "breakpoints1": [0, 1], "breakpoints2": [0, 1, 2]},
     "'table': expected 2 x 3 values"),
    ({"type": "LookupTable2D", "breakpoints2": [4, 6, 5]}, "'breakpoints2'.*strictly increasing"),
    ({"type": "LookupTableND", "table": [[1, 2], [3, 4]], "breakpoints": [0, 1]}, "'breakpoints': expected a list"),
    ({"type": "LookupTableND", "table": [1, 2, 3], "breakpoints": [[0, 1]]}, "'table': expected 2 values"),
    ({"type": "LookupTable1D", "interpolation": "cubic"}, "'interpolation': expected one of"),
])
def test_lookup_bad_parameters_name_the_parameter(block, match):
    with pytest.raises(ParameterError, match=match):
        simulate({"diagram": "bad", "solver": {"method": "rk4", "step": 0.1, "stop": 0.1},
                  "blocks": {"c": {"type": "Constant", "value": 1.0}, "lt": block},
                  "connections": ["c.out -> lt.in" if block["type"] != "LookupTable2D" else "c.out -> lt.in1"]
                  + (["c.out -> lt.in2"] if block["type"] == "LookupTable2D" else []), "log": ["lt.out"]})
