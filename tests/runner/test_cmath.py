"""Every function the kernel translator maps to C, run compiled and compared with Python.

The reference is Python itself: the interpreted tier runs a kernel's ``math.log10(a)`` as that very call, so the
compiled tier must give the same bits. One small kernel per mapped function (the math functions of
runner/compiled/ctranslate/cvalues.py's MATH_FUNCS and MATH_TESTS, read from the table so that a new mapping is covered
too; the builtins abs, min, max, float, int; the operators that become C functions, ``**`` -> pow and
``%`` -> qf_pymod, and ``/``; the constants of MATH_CONSTS) is translated with translate_source, compiled with
ccompile.build (the compiled tier's compiler and flags) and called through ctypes on a grid of edge values
(0, -0.0, +-1 and the floats next to them, tiny and subnormal, huge, the overflow thresholds, inf, nan) and
seeded random values over 40 decades. The arguments reach C at run time (from arrays), never as constants the
C compiler could fold.

What docs/kernels.md documents and is asserted: the same numbers bit for bit (a NaN matches any NaN); where
Python raises (a math domain error, an overflow, a division by zero) C gives NaN or inf. A Python ``**`` that
returns a complex number (a negative base, a fractional exponent) raises nothing in Python: C gives NaN
(asserted, undocumented). Divergences found, tested apart as expected failures until the translator is fixed
(each reported): math.floor and math.ceil return a Python int, so a zero result is +0.0 in Python and -0.0 in C
(ceil(-0.5), floor(-0.0)); int() of a float outside the C long range, inf or nan is a C cast (undefined
behaviour: a finite wrong number) where Python gives the exact integer or raises; math.hypot is CPython's own
algorithm, not the C library's, and differs by one ulp on some arguments.

A second test runs the MathFunction block, every one of its functions, in both tiers through the engine against
Python's math on in-domain values.
"""
from __future__ import annotations

import ctypes
import itertools
import math
import struct

import numpy as np
import pytest

import quadflow
from quadflow.runner.compiled import ccompile
from quadflow.runner.compiled.ctranslate.cvalues import MATH_CONSTS, MATH_FUNCS, MATH_TESTS
from quadflow.runner.compiled.ctranslate.translate import translate_source

pytestmark = pytest.mark.skipif(ccompile.find_compiler() is None, reason="no C compiler")

# name: (arity, kernel body expression, the Python reference)
CASES: dict = {}
for _name, (_cfun, _n) in MATH_FUNCS.items():
    _args = "a, b" if _n == 2 else "a"
    CASES[_name] = (_n, f"math.{_name}({_args})", getattr(math, _name))
for _name in MATH_TESTS:
    CASES[_name] = (1, f"1.0 if math.{_name}(a) else 0.0", (lambda fn: lambda a: 1.0 if fn(a) else 0.0)(
        getattr(math, _name)))
CASES.update({
    "abs": (1, "abs(a)", abs),
    "min": (2, "min(a, b)", min),
    "max": (2, "max(a, b)", max),
    "min3": (2, "min(a, b, a * 0.5)", lambda a, b: min(a, b, a * 0.5)),
    "max3": (2, "max(a, b, a * 0.5)", lambda a, b: max(a, b, a * 0.5)),
    "float": (1, "float(a)", float),
    "int": (1, "float(int(a))", lambda a: float(int(a))),
    "int_abs": (1, "float(abs(int(a)))", lambda a: float(abs(int(a)))),
    "op_pow": (2, "a ** b", lambda a, b: a ** b),
    "op_mod": (2, "a % b", lambda a, b: a % b),
    "op_div": (2, "a / b", lambda a, b: a / b),
})
for _name, _value in MATH_CONSTS.items():
    CASES["const_" + _name] = (1, f"math.{_name}", lambda a, v=_value: v)

ONE = 1.0
EDGE = [0.0, -0.0, 1.0, -1.0, math.nextafter(ONE, 2.0), math.nextafter(ONE, 0.0), -math.nextafter(ONE, 2.0),
        -math.nextafter(ONE, 0.0), 0.5, -0.5, 2.0, -2.0, 3.0, -3.0, 0.1, -0.1, 10.0, 100.0, 1e-300, -1e-300,
        5e-324, -5e-324, 2.2250738585072014e-308, 1e300, -1e300, 1.7976931348623157e308, -1.7976931348623157e308,
        709.0, 709.78, 709.79, 710.0, 710.5, -745.0, -745.2, -746.0, math.pi, math.pi / 2, -math.pi, 1e16,
        -1e16, 1e-16, 2.0 ** 63, -(2.0 ** 63), 2.0 ** 62, math.inf, -math.inf, math.nan]
EDGE2 = [0.0, -0.0, 1.0, -1.0, 0.5, -0.5, 2.0, -2.5, 3.0, 1e-300, -1e-300, 5e-324, 1e300, -1e300, 1e16,
         1.7976931348623157e308, math.inf, -math.inf, math.nan]


def random_values(rng, k):
    """k values of order one and k over 40 decades, both signs."""
    return np.concatenate([rng.uniform(-4.0, 4.0, k),
                           np.where(rng.uniform(size=k) < 0.5, -1.0, 1.0) * 10.0 ** rng.uniform(-20, 20, k)])


def grid(arity: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    if arity == 1:
        a = np.concatenate([np.array(EDGE), random_values(rng, 300)])
        return a, np.zeros_like(a)
    pairs = np.array(list(itertools.product(EDGE2, EDGE2)))
    a = np.concatenate([pairs[:, 0], random_values(rng, 300)])
    b = np.concatenate([pairs[:, 1], rng.permutation(random_values(rng, 300))])
    return a, b


@pytest.fixture(scope="module")
def compiled():
    """name -> f(a, b) evaluating the translated kernel in C over arrays."""
    src, entries = [], []
    for name, (n, body, _ref) in CASES.items():
        src.append(f"def k_{name}({'a, b' if n == 2 else 'a'}):\n    return {body}\n")
        entries.append((f"k_{name}", (None,) * n))
    module = translate_source("\n".join(src), entries, "qf_test_cmath")
    wrappers = []
    for name, (n, _body, _ref) in CASES.items():
        cname = module.entry(f"k_{name}").c_name
        call = f"{cname}(a[i], b[i])" if n == 2 else f"{cname}(a[i])"
        wrappers.append(f"void call_{name}(const double *a, const double *b, double *out, long n)\n"
                        f"{{ for (long i = 0; i < n; i++) out[i] = {call}; }}")
    code = module.prelude + "\n" + module.code + "\n" + "\n".join(wrappers) + "\n"
    lib = ccompile.load(ccompile.build(code)[0])
    ptr = ctypes.POINTER(ctypes.c_double)

    def run(name, a, b):
        a, b = np.ascontiguousarray(a, dtype=float), np.ascontiguousarray(b, dtype=float)
        out = np.empty(len(a))
        getattr(lib, f"call_{name}")(a.ctypes.data_as(ptr), b.ctypes.data_as(ptr), out.ctypes.data_as(ptr),
                                     ctypes.c_long(len(a)))
        return out
    return run


def same_bits(x: float, y: float) -> bool:
    return (math.isnan(x) and math.isnan(y)) or struct.pack("<d", x) == struct.pack("<d", y)


def python_value(ref, args):
    """(kind, value): ('float', v) Python's result as a float; ('raises', name); ('complex', v)."""
    try:
        r = ref(*args)
    except (ValueError, OverflowError, ZeroDivisionError) as exc:
        return "raises", type(exc).__name__
    if isinstance(r, complex):
        return "complex", r
    return "float", float(r)


def known_divergence(name, args, py: float, c: float) -> bool:
    """The reported divergences (see the module's docstring and the expected failures below)."""
    if name in ("floor", "ceil") and py == 0.0 and c == 0.0:
        return True                                     # Python's int 0 is +0.0; C keeps -0.0
    if name == "hypot" and abs(c - py) <= math.ulp(py):
        return True                                     # CPython's own hypot, one ulp from the C library's
    return False


@pytest.mark.parametrize("name", list(CASES))
def test_compiled_function_is_python_bit_for_bit(compiled, name):
    n, _body, ref = CASES[name]
    a, b = grid(n, seed=len(name))
    out = compiled(name, a, b)
    bad = []
    for x, y, c in zip(a.tolist(), b.tolist(), out.tolist()):
        args = (x, y) if n == 2 else (x,)
        if name in ("int", "int_abs") and not abs(x) < 2.0 ** 63:
            continue                                    # reported: a C cast out of the long range (below)
        kind, py = python_value(ref, args)
        if kind == "raises":
            ok = not math.isfinite(c)                   # documented: C gives NaN or inf where Python raises
        elif kind == "complex":
            ok = math.isnan(c)
        else:
            ok = same_bits(py, c) or known_divergence(name, args, py, c)
        if not ok:
            bad.append((args, kind, py, c))
    assert not bad, f"{name}: C differs from Python on {len(bad)} of {len(a)} arguments, e.g. {bad[:5]}"


def test_the_grid_visits_every_kind_of_result(compiled):
    """The edge values do reach the interesting cases: Python raising (domain and range errors), NaN and inf
    arguments, signed zeros, results at both ends of the range."""
    kinds = {}
    for name, (n, _body, ref) in CASES.items():
        a, b = grid(n, seed=len(name))
        kinds[name] = {python_value(ref, (x, y) if n == 2 else (x,))[0] for x, y in zip(a.tolist(), b.tolist())}
    for name in ("log", "log10", "log2", "log1p", "sqrt", "asin", "acos", "acosh", "atanh", "exp", "sinh", "cosh",
                 "expm1", "fmod", "pow", "op_pow", "op_mod", "op_div", "int"):
        assert "raises" in kinds[name], name
    assert "complex" in kinds["op_pow"]


@pytest.mark.xfail(strict=True, reason="reported: math.floor/math.ceil return a Python int (a zero is +0.0), the "
                                       "translator maps them to C floor/ceil (-0.0)")
@pytest.mark.parametrize("name,arg", [("floor", -0.0), ("ceil", -0.5), ("ceil", -0.0)])
def test_floor_and_ceil_of_a_zero_result_keep_pythons_sign(compiled, name, arg):
    c = compiled(name, [arg], [0.0])[0]
    assert same_bits(float(CASES[name][2](arg)), c)


@pytest.mark.xfail(strict=True, reason="reported: int() of a float is a C (long) cast: undefined outside the long "
                                       "range, and neither NaN nor inf where Python raises")
@pytest.mark.parametrize("arg", [1e300, -1e19, math.inf, math.nan])
def test_int_of_a_float_outside_the_long_range(compiled, arg):
    c = compiled("int", [arg], [0.0])[0]
    kind, py = python_value(CASES["int"][2], (arg,))
    assert (not math.isfinite(c)) if kind == "raises" else same_bits(py, c)


@pytest.mark.xfail(strict=False, reason="reported: math.hypot is CPython's own algorithm, one ulp from the C "
                                        "library's hypot on some arguments (whether depends on the libm)")
def test_hypot_bit_for_bit(compiled):
    a, b = grid(2, seed=17)
    out = compiled("hypot", a, b)
    assert all(same_bits(math.hypot(x, y), c) for x, y, c in zip(a.tolist(), b.tolist(), out.tolist())
               if math.isfinite(x) and math.isfinite(y))


# ------------------------------------------------------------------------------ the MathFunction block
UNARY_VALUES = {"log": [0.1, 1.0, 2.5, 1e300, 5e-324], "log10": [0.1, 1.0, 2.5, 1e300, 5e-324, 1000.0],
                "sqrt": [0.0, 2.0, 1e-300, 1e300], "asin": [-1.0, -0.3, 0.0, 0.7, 1.0],
                "acos": [-1.0, -0.3, 0.0, 0.7, 1.0]}
GENERAL = [-3.0, -0.7, -0.0, 0.0, 0.2, 1.0, 2.5, 30.0]
BINARY_B = [1.5, -2.0, 0.0, 0.25, -0.5, 2.0, 3.0, -1e-3]


def block_reference(function, a, b):
    special = {"square": lambda x, y: x * x, "reciprocal": lambda x, y: 1.0 / x,
               "sign": lambda x, y: 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0 * x),
               "min": lambda x, y: min(x, y), "max": lambda x, y: max(x, y)}
    f = special.get(function) or getattr(math, function)
    return [f(x, y) if function in special or function in ("atan2", "hypot", "pow") else f(x)
            for x, y in zip(a, b)]


def math_function_diagram(scalar: bool):
    """Every MathFunction function on in-domain values: one block per value (scalar) or per function (vector)."""
    from quadflow.blocks.general.math_ops import _BINARY, MATH_FUNCTIONS
    blocks, log, connections, cases = {}, [], [], []
    for k, function in enumerate(MATH_FUNCTIONS):
        a = UNARY_VALUES.get(function, GENERAL)
        if function == "reciprocal":
            a = [v for v in a if v != 0.0]
        if function == "pow":
            a = [abs(v) + 0.5 for v in a]            # positive bases: no domain error
        b = BINARY_B[:len(a)]
        groups = [([x], [y], f"{k}_{j}") for j, (x, y) in enumerate(zip(a, b))] if scalar else [(a, b, f"{k}")]
        for ga, gb, tag in groups:
            blocks[f"a{tag}"] = {"type": "Constant", "value": ga[0] if scalar else ga}
            blocks[f"f{tag}"] = {"type": "MathFunction", "function": function}
            if function in _BINARY:
                blocks[f"b{tag}"] = {"type": "Constant", "value": gb[0] if scalar else gb}
                connections += [f"a{tag}.out -> f{tag}.in1", f"b{tag}.out -> f{tag}.in2"]
            else:
                connections.append(f"a{tag}.out -> f{tag}.in")
            log += [f"f{tag}.out", f"a{tag}.out"] + ([f"b{tag}.out"] if function in _BINARY else [])
            cases.append((function, f"f{tag}.out", f"a{tag}.out", f"b{tag}.out" if function in _BINARY else None))
    diagram = {"diagram": "math_functions", "solver": {"method": "rk4", "step": 0.5, "stop": 1},
               "blocks": blocks, "connections": connections, "log": log}
    return diagram, cases


def test_math_function_block_in_both_tiers():
    diagram, cases = math_function_diagram(scalar=True)
    interp = quadflow.simulate(diagram, engine="interpreted")
    comp = quadflow.simulate(diagram, engine="compiled")
    assert comp.extra["engine"]["tier"] == "compiled"
    for function, label, a, b in cases:
        for res in (interp, comp):
            # the reference from the inputs as logged (a Constant's -0.0 is read as an exact rational: +0.0)
            ua = np.atleast_1d(res[a][-1]).tolist()
            want = block_reference(function, ua, np.atleast_1d(res[b][-1]).tolist() if b else [0.0] * len(ua))
            got = np.atleast_1d(res[label][-1]).tolist()
            assert all(same_bits(float(w), g) or function == "hypot" and abs(w - g) <= math.ulp(w)
                       for w, g in zip(want, got)) and len(got) == len(want), \
                (function, res.extra["engine"]["tier"], want, got)


def test_vector_math_function_block_compiles():
    diagram, cases = math_function_diagram(scalar=False)
    comp = quadflow.simulate(diagram, engine="compiled")
    for function, label, a, b in cases:
        ua = comp[a][-1].tolist()
        want = block_reference(function, ua, comp[b][-1].tolist() if b else [0.0] * len(ua))
        assert all(same_bits(float(w), g) for w, g in zip(want, comp[label][-1].tolist())), function
