"""The Fcn block (Simulink's Fcn): expressions of u against the same expression computed with numpy, in both
engine tiers (tests/conftest.py repeats every run compiled and compares bit for bit, and the key test calls
both tiers itself); hostile or malformed expressions refused, naming the parameter, the token and what was
expected."""
from __future__ import annotations

import numpy as np
import pytest

from quadflow.blocks.core.errors import ParameterError, QuadflowError
from quadflow.blocks.general.fcn import parse_expression
from quadflow.runner.api import simulate
from quadflow.runner.compiled import ccompile


def diagram(expression: str, vector: bool = True) -> dict:
    blocks = {"t": {"type": "Clock"}, "s": {"type": "Sine", "frequency": 3.0},
              "m": {"type": "Mux", "inputs": 2},
              "f": {"type": "Fcn", "expression": expression}}
    conns = ["t.out -> m.in1", "s.out -> m.in2", "m.out -> f.in"] if vector else ["s.out -> f.in"]
    if not vector:
        del blocks["m"], blocks["t"]
    return {"diagram": "fcn", "solver": {"method": "rk4", "step": 0.01, "stop": 2.0}, "blocks": blocks,
            "connections": conns, "log": ["f.out", "s.out"] + (["m.out"] if vector else [])}


def run_both(d):
    a = simulate(d, engine="interpreted")
    assert a.status == "completed", a.error
    if ccompile.find_compiler() is not None:
        b = simulate(d, engine="compiled")
        assert np.array_equal(a["f.out"], b["f.out"])
    return a


CASES = [
    ("sin(u(1))^2 + u[2]*e - pi", lambda t, s: np.sin(t) ** 2 + s * np.e - np.pi),
    ("(u(1) > 0.5 && !(u(2) < 0)) + (u(1) <= 1 || u(2) == 0)",
     lambda t, s: ((t > 0.5) & ~(s < 0)).astype(float) + ((t <= 1) | (s == 0)).astype(float)),
    ("sgn(u(2) - 0.3) + rem(u(1) * 7, 2) + abs(u(2)) - fabs(-u(1))",
     lambda t, s: np.sign(s - 0.3) + np.fmod(t * 7, 2) + np.abs(s) - np.abs(t)),
    ("exp(-u(1)) * cos(3*u(1)) + sqrt(u(1) + 1) + log(u(1) + 2) + ln(2) + log10(u(1) + 1)",
     lambda t, s: np.exp(-t) * np.cos(3 * t) + np.sqrt(t + 1) + np.log(t + 2) + np.log(2) + np.log10(t + 1)),
    ("atan2(u(2), u(1) + 1) + hypot(u(1), u(2)) + pow(u(1), 2) + power(2, u(1)) + min(u(1), u(2)) + "
     "max(u(1), u(2)) + floor(3*u(1)) + ceil(u(2)) + tanh(u(2)) + sinh(u(2)) + cosh(u(2))",
     lambda t, s: np.arctan2(s, t + 1) + np.hypot(t, s) + t ** 2 + 2.0 ** t + np.minimum(t, s) + np.maximum(t, s)
     + np.floor(3 * t) + np.ceil(s) + np.tanh(s) + np.sinh(s) + np.cosh(s)),
    ("-u(1)^2 + 2^-1 + asin(u(2) / 2) + acos(u(2) / 2) + atan(u(1)) + tan(u(1) / 4) + 1e-3",
     lambda t, s: -(t ** 2) + 0.5 + np.arcsin(s / 2) + np.arccos(s / 2) + np.arctan(t) + np.tan(t / 4) + 1e-3),
]


@pytest.mark.parametrize("expression, reference", CASES, ids=[c[0][:30] for c in CASES])
def test_fcn_equals_the_same_expression_in_numpy(expression, reference):
    res = run_both(diagram(expression))
    t, s = res["m.out"][:, 0], res["m.out"][:, 1]
    np.testing.assert_allclose(res["f.out"], reference(t, s), rtol=1e-13, atol=1e-13)


def test_fcn_of_a_scalar_input():
    res = run_both(diagram("2*u + u(1)^3", vector=False))
    s = res["s.out"]
    np.testing.assert_allclose(res["f.out"], 2 * s + s ** 3, rtol=1e-14, atol=1e-15)


@pytest.mark.parametrize("expression, token", [
    ("__import__('os').system('true')", "__import__"),
    ("u.__class__", "u.__class__"),
    ("(lambda: 1)()", "lambda"),
    ("2^99999", "99999"),
    ("u(1)^-5000", "5000"),
    ("1e400", "1e400"),
    ("open('f')", "open"),
    ("[x for x in u]", "[x for x in u]"),
    ("'text'", "'text'"),
    ("u(1) if u(2) else 3", "u(1) if u(2) else 3"),
    ("sin(u, 2)", "sin(u, 2)"),
    ("x + 1", "x"),
    ("u(0)", "0"),
    ("u(1.5)", "1.5"),
    ("u[1:2]", "1:2"),
    ("1 < u < 2", "1 < u < 2"),
    ("sin(x=u)", "sin(x=u)"),
    ("getattr(u, 'real')", "getattr"),
])
def test_hostile_and_malformed_expressions_are_refused(expression, token):
    with pytest.raises(ParameterError) as e:
        parse_expression(expression)
    msg = e.value.message
    assert msg.startswith("parameter 'expression'") and "expected" in msg
    assert repr(token) in msg or token in msg, msg


@pytest.mark.parametrize("expression, words", [
    ("u(1) +", "expected"), ("(u(1)", "not a complete expression"), ("u; u", "one expression on one line"),
    ("u\nu", "one expression on one line"), ("+".join(["u"] * 500), "more than 400 terms"),
    ("u" * 3000, "longer than 2000 characters"), ("", "expected an expression of u"),
])
def test_malformed_expressions_say_what_is_wrong(expression, words):
    with pytest.raises(ParameterError) as e:
        parse_expression(expression)
    assert words in e.value.message and "parameter 'expression'" in e.value.message


def test_an_element_past_the_input_is_refused_at_the_block():
    with pytest.raises(QuadflowError) as e:
        simulate(diagram("u(3) + 1"))
    assert "u(3)" in e.value.message and "2 elements" in e.value.message and e.value.block == "f"


def test_the_kernel_text_holds_no_user_text():
    """Only numbers written from their floats, u's elements and the whitelisted functions reach the kernel."""
    body, top = parse_expression("sin(u(2)) + 0.1 * pi + u")
    assert "math.sin(U[1])" in body and "3.141592653589793" in body and "u0" in body
    assert "sin(u(2))" not in body and "pi" not in body and top == 2
