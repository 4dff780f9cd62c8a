"""Zero-Pole blocks, continuous and discrete: a transfer function given by its zeros, poles and gain (Simulink's
Zero-Pole and Discrete Zero-Pole), run by the transfer-function blocks' machinery:

    H(s) = K (s - z1)(s - z2)...(s - zm) / ((s - p1)(s - p2)...(s - pn)),   m <= n,

and the same in z for the discrete one. A zero or pole is a number, or a complex one as a pair [re, im];
complex ones must come with their conjugates (the coefficients are real). The output is in the input's units
times the gain's.
"""
from __future__ import annotations

import numpy as np

from quadflow.blocks.core.base import Param, register
from quadflow.blocks.core.errors import ParameterError
from quadflow.blocks.general.continuous import TransferFunction
from quadflow.blocks.general.discrete import DiscreteTransferFunction


def _roots(value, name: str) -> np.ndarray:
    """Zeros or poles as a complex array: numbers, or [re, im] pairs."""
    if value is None:
        return np.zeros(0, dtype=complex)
    items = value.tolist() if isinstance(value, np.ndarray) else value
    if not isinstance(items, (list, tuple)):
        items = [items]
    out = []
    for v in items:
        if isinstance(v, (list, tuple, np.ndarray)):
            if len(v) != 2:
                raise ParameterError(f"parameter '{name}': a complex value is a pair [re, im], got {list(v)!r}")
            re, im = v
        else:
            re, im = v, 0.0
        try:
            z = complex(float(re), float(im))
        except (TypeError, ValueError):
            raise ParameterError(f"parameter '{name}': expected numbers or [re, im] pairs, got {v!r}") from None
        if not (np.isfinite(z.real) and np.isfinite(z.imag)):
            raise ParameterError(f"parameter '{name}': expected finite values, got {v!r}")
        out.append(z)
    return np.array(out, dtype=complex)


def _real_poly(roots: np.ndarray, name: str) -> np.ndarray:
    """The monic polynomial with these roots; refused unless complex roots come with their conjugates."""
    complex_ones = roots[roots.imag != 0]
    for z in complex_ones:
        if np.sum(roots == z) != np.sum(roots == np.conj(z)):
            raise ParameterError(f"parameter '{name}': the complex value {z.real:g}{z.imag:+g}j has no conjugate "
                                 f"{z.real:g}{-z.imag:+g}j (the transfer function's coefficients must be real)")
    return np.real(np.poly(roots)) if roots.size else np.ones(1)


def zpk_coefficients(zeros, poles, gain):
    """(num, den) of K prod(s - z) / prod(s - p), ParameterError naming the bad parameter."""
    z = _roots(zeros, "zeros")
    p = _roots(poles, "poles")
    if z.size > p.size:
        raise ParameterError(f"parameter 'zeros': {z.size} zeros but {p.size} poles (the transfer function would "
                             f"be improper: at most as many zeros as poles)")
    num = gain * _real_poly(z, "zeros")
    den = _real_poly(p, "poles")
    return num, den


_ZPK = (Param("zeros", "any", default=[1.0], doc="zeros: numbers, or [re, im] pairs for complex ones"),
        Param("poles", "any", default=[0.0, -1.0], doc="poles: numbers, or [re, im] pairs for complex ones"),
        Param("gain", "float", default=1.0, doc="gain K"))


@register(category="continuous")
class ZeroPole(TransferFunction):
    """H(s) = K prod(s - zeros) / prod(s - poles) (Simulink's Zero-Pole; single input, single output): a
    TransferFunction with the polynomials expanded from the zeros and poles; zero initial state."""

    params = _ZPK

    def configure(self):
        self.num, self.den = zpk_coefficients(self.zeros, self.poles, self.gain)
        super().configure()


@register(category="discrete")
class DiscreteZeroPole(DiscreteTransferFunction):
    """H(z) = K prod(z - zeros) / prod(z - poles) (Simulink's Discrete Zero-Pole; single input, single output):
    a DiscreteTransferFunction with the polynomials expanded from the zeros and poles."""

    params = (Param("zeros", "any", default=[1.0], doc="zeros: numbers, or [re, im] pairs for complex ones"),
              Param("poles", "any", default=[0.0, 0.5], doc="poles: numbers, or [re, im] pairs for complex ones"),
              Param("gain", "float", default=1.0, doc="gain K"))

    def configure(self):
        self.num, self.den = zpk_coefficients(self.zeros, self.poles, self.gain)
        super().configure()
