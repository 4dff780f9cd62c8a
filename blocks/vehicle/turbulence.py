"""The Dryden turbulence model of MIL-F-8785C (blocks/vehicle/environment.py's module docstring): the spectra,
the exact discretisation of the forming filters and the sampled processes, as kernels for the blocks."""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from quadflow.blocks.core.kernel import NoiseStream, kernel, normal_draws

FT = 0.3048


def mil_f_8785c_low_altitude(height: float, w20: float) -> tuple[tuple, tuple]:
    """MIL-F-8785C low-altitude turbulence: ((sigma_u, sigma_v, sigma_w) m/s, (L_u, L_v, L_w) m) at ``height``
    (m, clamped to the model's 10..1000 ft) for the wind speed ``w20`` (m/s) at 20 ft.

    L_w = h, L_u = L_v = h / (0.177 + 0.000823 h)^1.2 (h in ft); sigma_w = 0.1 W20,
    sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4."""
    h = min(max(height / FT, 10.0), 1000.0)
    k = 0.177 + 0.000823 * h
    lu = h / k ** 1.2
    sw = 0.1 * w20
    su = sw / k ** 0.4
    return (su, su, sw), (lu * FT, lu * FT, h * FT)


def dryden_psd(omega_spatial, sigma: float, length: float, component: str):
    """MIL-F-8785C Dryden spectrum Phi(Omega) ((m/s)^2 per rad/m, one-sided) of component 'u', 'v' or 'w'."""
    x = np.asarray(omega_spatial, dtype=float) * length
    if component == "u":
        return sigma ** 2 * (2.0 * length / math.pi) / (1.0 + x * x)
    return sigma ** 2 * (length / math.pi) * (1.0 + 3.0 * x * x) / (1.0 + x * x) ** 2


def _forming_filter(length: float, airspeed: float, component: str):
    """(A, B, C) of the unit-sigma Dryden forming filter in controllable canonical form."""
    tau = length / airspeed
    if component == "u":
        k = math.sqrt(2.0 * length / (math.pi * airspeed))
        return np.array([[-1.0 / tau]]), np.array([[1.0]]), np.array([[k / tau]])
    k = math.sqrt(length / (math.pi * airspeed))
    a = np.array([[-2.0 / tau, -1.0 / tau ** 2], [1.0, 0.0]])
    return a, np.array([[1.0], [0.0]]), np.array([[k * math.sqrt(3.0) / tau, k / tau ** 2]])


class DrydenProcess:
    """Three unit-variance Dryden processes (u, v, w) sampled every ``dt`` s by the exact discretisation of
    their forming filters. ``params`` (21 floats: per axis its transition, Cholesky factor of the noise
    covariance and output row; u has one state, v and w two) and the state ``x`` (5) feed the kernels
    :func:`dryden_value` and :func:`dryden_step`; ``noise`` gives the unit draws (5 per step) that follow the
    draws of the stationary initial state. White noise of one-sided PSD 1 per rad/s has intensity pi, i.e.
    E[n(t) n(t + s)] = pi delta(s)."""

    def __init__(self, lengths, airspeed: float, dt: float, rng: np.random.Generator):
        params, x0 = [], []
        for comp, length in zip("uvw", lengths):
            n, phi, chol, c, p_chol = _discretised(comp, float(length), float(airspeed), float(dt))
            if n == 1:
                params += [phi[0, 0], chol[0, 0], c[0, 0]]
            else:
                params += [phi[0, 0], phi[0, 1], phi[1, 0], phi[1, 1], chol[0, 0], chol[1, 0], chol[1, 1],
                           c[0, 0], c[0, 1]]
            x0.extend((p_chol @ rng.standard_normal(n)).tolist())
        self.params = tuple(float(v) for v in params)
        self.x = tuple(float(v) for v in x0)
        self.noise = NoiseStream(rng, 5, normal_draws)

    def value(self) -> tuple[float, float, float]:
        return dryden_value(self.params, self.x)

    def step(self) -> None:
        self.x = dryden_step(self.params, self.x, self.noise.next_row())


@lru_cache(maxsize=64)
def _discretised(comp: str, length: float, airspeed: float, dt: float):
    """(states, transition, Cholesky factor of the sample noise, output row, Cholesky factor of the stationary
    covariance) of one forming filter sampled every dt (Van Loan). Pure in its arguments and cached: every run of
    a study (every start()) needs the same matrices, and the matrix exponentials are most of a flight's set-up
    time. The arrays are shared: read them, never change them."""
    a, b, c = _forming_filter(length, airspeed, comp)
    n = a.shape[0]
    qc = b @ b.T * math.pi
    m = np.zeros((2 * n, 2 * n))
    m[:n, :n] = -a
    m[:n, n:] = qc
    m[n:, n:] = a.T
    e = small_expm(m * dt)
    phi = e[n:, n:].T
    qd = phi @ e[:n, n:]
    qd = 0.5 * (qd + qd.T)
    chol = np.linalg.cholesky(qd + 1e-300 * np.eye(n))
    p_inf = small_lyapunov(a, -qc)
    p_inf = 0.5 * (p_inf + p_inf.T)
    return n, phi, chol, c, np.linalg.cholesky(p_inf)


def small_expm(m: np.ndarray) -> np.ndarray:
    """exp(m) of a small square matrix by scaling and squaring its Taylor series (Moler and Van Loan's method 3):
    m / 2^s has a 1-norm at most 1/4, so 20 terms leave a truncation error below 1e-30 of the result before the
    s squarings. Here instead of scipy.linalg.expm so that a run does not import scipy (a fifth of a command's
    start-up) for a 2x2 or 4x4 matrix; tests/blocks/test_turbulence_numerics.py holds it to scipy's."""
    m = np.asarray(m, dtype=float)
    norm = float(np.abs(m).sum(axis=0).max()) if m.size else 0.0
    s = max(0, math.ceil(math.log2(norm / 0.25))) if norm > 0.25 else 0
    a = m / 2.0 ** s
    term = np.eye(m.shape[0])
    e = term.copy()
    for k in range(1, 21):
        term = term @ a / k
        e = e + term
    for _ in range(s):
        e = e @ e
    return e


def small_lyapunov(a: np.ndarray, q: np.ndarray) -> np.ndarray:
    """X with a X + X a^T = q (a stable), solved as the linear system on X's entries, (a (x) I + I (x) a) vec X =
    vec q: exact for the 1x1 and 2x2 forming filters, without scipy (small_expm says why)."""
    n = a.shape[0]
    eye = np.eye(n)
    return np.linalg.solve(np.kron(a, eye) + np.kron(eye, a), np.asarray(q, dtype=float).reshape(-1)).reshape(n, n)


@kernel
def dryden_value(D, x):
    """The three unit-variance velocities of the Dryden state x (D: DrydenProcess.params)."""
    return (D[2] * x[0], D[10] * x[1] + D[11] * x[2], D[19] * x[3] + D[20] * x[4])


@kernel
def dryden_step(D, x, z):
    """The state one sample later, driven by the unit draws z (5)."""
    x1, x2 = x[1], x[2]
    x3, x4 = x[3], x[4]
    return (D[0] * x[0] + D[1] * z[0],
            D[3] * x1 + D[4] * x2 + D[7] * z[1], D[5] * x1 + D[6] * x2 + D[8] * z[1] + D[9] * z[2],
            D[12] * x3 + D[13] * x4 + D[16] * z[3], D[14] * x3 + D[15] * x4 + D[17] * z[3] + D[18] * z[4])
