"""Kernel forms the C translator must accept and compile to C that gives the interpreted tier's values: a
run-time index into a tuple that is itself an item of P (``P[2][k]``), and a test on a boolean local
(``flag = True; if flag:``). Each block is registered for its test only (the registry is restored after it).
References: the sums and branches written out by hand."""
from __future__ import annotations

import numpy as np
import pytest

from quadflow.blocks.core.base import REGISTRY, Port
from quadflow.blocks.core.kernel import KernelBlock, Kernels, KernelState, kernel
from quadflow.runner.api import simulate
from quadflow.runner.compiled import ccompile

pytestmark = pytest.mark.skipif(ccompile.find_compiler() is None, reason="no C compiler")


@kernel
def weighted(P, u):
    """u times the sum of the weights P[2][k] for k below P[1] (a run-time bound)."""
    y = 0.0
    for k in range(3):
        if k < P[1]:
            y += P[2][k] * u
    return y


@kernel
def gated(P, u):
    flag = u > P[0]
    if flag:
        return u
    return 0.0


class Weighted(KernelBlock):
    """Test block: u (w0 + ... + w_{n-1})."""
    inputs = (Port("in"),)
    outputs = (Port("out"),)
    kernels = Kernels(output=weighted)

    def kernel_state(self):
        return KernelState((0.0, 2.0, (1.5, 2.25, 4.0)))


class Gated(KernelBlock):
    """Test block: u where u > 1, else 0."""
    inputs = (Port("in"),)
    outputs = (Port("out"),)
    kernels = Kernels(output=gated)

    def kernel_state(self):
        return KernelState((1.0,))


@pytest.fixture
def blocks(monkeypatch):
    for cls in (Weighted, Gated):
        cls.type_name = cls.__name__
        monkeypatch.setitem(REGISTRY, cls.__name__, cls)


def run(block_type: str, engine: str):
    diagram = {"diagram": "forms", "solver": {"method": "rk4", "step": 0.25, "stop": 2.0},
               "blocks": {"u": {"type": "Ramp", "slope": 1.0}, "b": {"type": block_type}},
               "connections": ["u.out -> b.in"], "log": ["u.out", "b.out"]}
    return simulate(diagram, engine=engine)


@pytest.mark.parametrize("engine", ["interpreted", "compiled"])
def test_a_run_time_index_into_an_item_of_p(blocks, engine):
    res = run("Weighted", engine)
    np.testing.assert_array_equal(res["b.out"], res["u.out"] * (1.5 + 2.25))


@pytest.mark.parametrize("engine", ["interpreted", "compiled"])
def test_a_boolean_local_as_a_test(blocks, engine):
    res = run("Gated", engine)
    u = res["u.out"]
    np.testing.assert_array_equal(res["b.out"], np.where(u > 1.0, u, 0.0))


def test_element_copies_become_loops():
    """Runs of element copies (D[a + q] = S[b + q], or one literal) are one loop each, in the same order;
    anything else stays a statement."""
    from quadflow.runner.compiled.ctranslate.cvalues import COPY_LOOP_MIN, copy_lines
    n = COPY_LOOP_MIN
    pairs = [(f"y[{3 + k}]", f"x[{k}]") for k in range(n)] + [("y[20]", "x[9]"), ("y[21]", "u * 2.0")] + \
        [(f"z[{k}]", "0.0") for k in range(n)] + [(f"w[{k}]", f"x[{2 * k}]") for k in range(n)]
    lines = copy_lines("  ", pairs)
    assert lines[0] == f"  for (int qf_c = 0; qf_c < {n}; qf_c++) y[3 + qf_c] = x[0 + qf_c];"
    assert lines[1:3] == ["  y[20] = x[9];", "  y[21] = u * 2.0;"]
    assert lines[3] == f"  for (int qf_c = 0; qf_c < {n}; qf_c++) z[0 + qf_c] = 0.0;"
    assert lines[4:] == [f"  w[{k}] = x[{2 * k}];" for k in range(n)]          # not contiguous: as it was
    short = [(f"y[{k}]", f"x[{k}]") for k in range(n - 1)]
    assert copy_lines("", short) == [f"y[{k}] = x[{k}];" for k in range(n - 1)]


def test_a_long_delay_line_compiles_to_a_short_program():
    """A TransportDelay of 2,048 samples: its kernels copy the buffer by loops (the C was about 8,000 lines a
    kernel, element by element, and took the C compiler half a minute); the tiers agree bit for bit."""
    from quadflow.runner.api import compile as compile_plan
    from quadflow.runner.compiled import cgen
    diagram = {"diagram": "delay", "solver": {"method": "rk4", "step": 0.01, "stop": 1.0},
               "blocks": {"s": {"type": "Sine"}, "td": {"type": "TransportDelay", "delay": 0.5, "buffer_size": 2048}},
               "connections": ["s.out -> td.in"], "log": ["td.out", "s.out"]}
    plan = compile_plan(diagram)
    source = cgen.generate(plan, plan.start_blocks()).source
    assert source.count("\n") < 1000
    a, b = simulate(diagram, engine="interpreted"), simulate(diagram, engine="compiled")
    np.testing.assert_array_equal(a["td.out"], b["td.out"])
    t = a.time
    np.testing.assert_allclose(a["td.out"][t >= 0.5 + 1e-9], np.sin(t[t >= 0.5 + 1e-9] - 0.5), atol=1e-4)
