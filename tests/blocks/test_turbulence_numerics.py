"""The Dryden model's own small matrix routines (blocks/vehicle/turbulence.py: small_expm, small_lyapunov),
which stand in for scipy's at run time, against scipy.linalg and against closed forms."""
import math

import numpy as np
import pytest
from scipy import linalg

from quadflow.blocks.vehicle import turbulence as tb


@pytest.mark.parametrize("n", [1, 2, 3, 4, 6])
@pytest.mark.parametrize("scale", [1e-6, 1e-3, 0.1, 1.0, 4.0])
def test_small_expm_equals_scipy(n, scale):
    rng = np.random.default_rng(n * 1000 + int(scale * 10))
    m = rng.standard_normal((n, n)) * scale
    want = linalg.expm(m)
    got = tb.small_expm(m)
    assert np.allclose(got, want, rtol=1e-12, atol=1e-14 * np.abs(want).max())


def test_small_expm_closed_forms():
    # a rotation generator and a nilpotent (Jordan) block, whose exponentials are known exactly
    w = 2.5
    got = tb.small_expm(np.array([[0.0, -w], [w, 0.0]]))
    assert np.allclose(got, [[math.cos(w), -math.sin(w)], [math.sin(w), math.cos(w)]], rtol=0, atol=1e-15)
    a, t = 3.0, 0.2
    got = tb.small_expm(np.array([[-a, 1.0], [0.0, -a]]) * t)
    assert np.allclose(got, math.exp(-a * t) * np.array([[1.0, t], [0.0, 1.0]]), rtol=1e-15, atol=0)
    assert np.array_equal(tb.small_expm(np.zeros((3, 3))), np.eye(3))


@pytest.mark.parametrize("comp", ["u", "v", "w"])
@pytest.mark.parametrize("length,airspeed", [(1.5, 0.3), (30.0, 5.0), (533.0, 12.0)])
def test_lyapunov_of_the_forming_filters_equals_scipy(comp, length, airspeed):
    a, b, _ = tb._forming_filter(length, airspeed, comp)
    q = -(b @ b.T) * math.pi
    got = tb.small_lyapunov(a, q)
    want = linalg.solve_continuous_lyapunov(a, q)
    assert np.allclose(got, want, rtol=1e-12, atol=1e-13 * np.abs(want).max())
    assert np.allclose(a @ got + got @ a.T, q, rtol=0, atol=1e-12 * np.abs(q).max())


def test_first_order_discretisation_by_hand():
    # u: x' = -x/tau + n, E[n n] = pi delta: phi = exp(-dt/tau), Qd = pi tau/2 (1 - phi^2), P_inf = pi tau / 2
    length, airspeed, dt = 40.0, 4.0, 0.01
    tau = length / airspeed
    n, phi, chol, _, p_chol = tb._discretised("u", length, airspeed, dt)
    assert n == 1
    assert phi[0, 0] == pytest.approx(math.exp(-dt / tau), rel=1e-14)
    assert chol[0, 0] ** 2 == pytest.approx(math.pi * tau / 2 * -math.expm1(-2 * dt / tau), rel=1e-10)
    assert p_chol[0, 0] ** 2 == pytest.approx(math.pi * tau / 2, rel=1e-13)
