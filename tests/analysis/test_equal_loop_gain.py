"""Plus and X at equal loop gain: the indoor vehicle linearized (quadflow.linearize) from the roll channel's
correction to the body rates, every correction held (the attitude, yaw and altitude loops opened), at the same
flight point. Section 5's geometry: X's four motors carry each axis at lever d sin 45, Plus's two at d, so X
makes sqrt(2) times the moment per percent about its own control axis; Plus with plus_moment_gain sqrt(2) makes
the same, and X with x_moment_gain 1/sqrt(2) Plus's."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from quadflow.runner.analysis.linearize import linearize

MISSION = Path(__file__).resolve().parents[2] / "diagrams" / "missions" / "ceiling_hover.yaml"
CORRECTIONS = [f"vehicle.ctrl.{axis}.select.out" for axis in ("roll", "pitch", "yaw")] + ["vehicle.ctrl.altitude.out"]
TS = 1 / 50                       # the ESC period: the sampled map holds the whole multi-rate schedule
FREQS = (1.0, 5.0, 10.0)          # rad/s, within the attitude loop's band


def roll_gain(overrides: dict[str, str], alpha: float) -> np.ndarray:
    """The roll correction (%) -> rate about the control frame's x axis (turned by alpha about z), at FREQS."""
    sys = linearize(MISSION, inputs=["vehicle.ctrl.roll.select.out"], outputs=["vehicle.plant.rates"], at=3.0,
                    ts=TS, openings=CORRECTIONS, overrides={"level": "0", "crash": "0", **overrides})
    out = []
    for w in FREQS:
        p, q, _ = np.ravel(sys(np.exp(1j * w * TS)))
        out.append(math.cos(alpha) * p + math.sin(alpha) * q)     # Rz(alpha)^T omega, its x element
    return np.array(out)


@pytest.fixture(scope="module")
def gains():
    quarter = math.pi / 4
    return {"plus": roll_gain({"controller": "1"}, 0.0),
            "x": roll_gain({"controller": "2"}, quarter),
            "plus_eq": roll_gain({"controller": "1", "plus_moment_gain": "sqrt(2)"}, 0.0),
            "x_eq": roll_gain({"controller": "2", "x_moment_gain": "1/sqrt(2)"}, quarter)}


def test_x_has_sqrt2_the_loop_gain_of_plus(gains):
    assert np.abs(gains["plus"]).min() > 0.05
    assert gains["x"] == pytest.approx(math.sqrt(2) * gains["plus"], rel=2e-3)


def test_plus_scaled_by_sqrt2_flies_at_x_loop_gain(gains):
    assert gains["plus_eq"] == pytest.approx(gains["x"], rel=2e-3)


def test_x_scaled_down_flies_at_plus_loop_gain(gains):
    assert gains["x_eq"] == pytest.approx(gains["plus"], rel=2e-3)
