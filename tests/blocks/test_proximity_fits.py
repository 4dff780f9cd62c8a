"""The floor and ceiling coefficients of the indoor missions (docs/indoor-aerodynamics.md sections 1 and 2)
refitted with scipy from the thrust ratios typed in test_proximity.py: the coefficients, their standard errors
and correlations as the page states them."""
from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import curve_fit

HERE = Path(__file__).resolve().parent
_spec = importlib.util.spec_from_file_location("proximity_data", HERE / "test_proximity.py")
data = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(data)

#: the 12 inch ground-effect point at 2.30 R (mean 0.987, below 1: the form cannot follow it), in the fit
GROUND_12_FAR = (2.2966, 0.987)
# (c_a, SE, c_b, SE, correlation) as docs/indoor-aerodynamics.md states them
STATED = {"ground_10": (0.526, 0.148, 2.083, 0.618, 0.94), "ground_12": (0.466, 0.062, 1.741, 0.285, 0.87),
          "ceiling_10": (0.167, 0.009, 0.452, 0.047, 0.80), "ceiling_12": (0.218, 0.036, 1.288, 0.281, 0.82)}


def points(name):
    rows = {"ground_10": data.GROUND_10, "ground_12": data.GROUND_12, "ceiling_10": data.CEILING_10,
            "ceiling_12": data.CEILING_12}[name]
    x, y = [r[0] for r in rows], [r[1] for r in rows]
    if name == "ground_12":
        x.append(GROUND_12_FAR[0])
        y.append(GROUND_12_FAR[1])
    return np.array(x), np.array(y)


@pytest.mark.parametrize("name", sorted(STATED))
def test_the_fits_and_their_standard_errors(name):
    x, y = points(name)
    p, cov = curve_fit(lambda h, a, b: 1.0 + a * np.exp(-b * h), x, y, p0=(0.3, 1.0))
    se = np.sqrt(np.diag(cov))
    a, sa, b, sb, corr = STATED[name]
    assert len(x) == 4
    assert p == pytest.approx([a, b], abs=6e-4)
    assert se == pytest.approx([sa, sb], abs=6e-4)
    assert cov[0, 1] / (se[0] * se[1]) == pytest.approx(corr, abs=6e-3)
    assert (p.round(3) == [data.FITS[name][0], data.FITS[name][1]]).all()
