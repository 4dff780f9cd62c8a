"""The indoor missions (diagrams/missions/*.yaml) fly, and show the facts their physics predicts."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from quadflow.runner.api import compile, simulate
from quadflow.runner.results.metrics import compute_metrics

MISSIONS = Path(__file__).resolve().parents[2] / "diagrams" / "missions"
NAMES = ["corridor", "wall_pass", "ceiling_hover", "doorway", "square_dash"]
ARM, R = 0.22225, 0.127


def fly(name: str, **overrides):
    path = MISSIONS / f"{name}.yaml"
    plan = compile(path, {k: str(v) for k, v in overrides.items()})
    res = simulate(path, {k: str(v) for k, v in overrides.items()})
    return res, compute_metrics(plan.diagram.extra["metrics"], res)


@pytest.fixture(scope="module")
def wall():
    return {level: fly("wall_pass", level=level) for level in (0, 2, 3, 4)}


@pytest.mark.parametrize("name", NAMES)
def test_every_mission_flies_at_its_defaults(name):
    """Each mission at its defaults (level 2, the supervisor) flies to the end and reaches every waypoint within
    the 15 cm the study's missions are planned to; only the ceiling hover touches (0.15 m under the ceiling the
    ceiling effect pulls the rotors up: tests below), and only the square-and-dash's sharp dash asks the
    supervisor for Aerobatic and X (4 switches each, as in the flagship), the disturbance staying below its 20 %
    threshold elsewhere."""
    res, m = fly(name)
    assert res.status == "completed" and float(res.time[-1]) == pytest.approx(float(res.plan.solver.stop))
    assert m["waypoint_max_miss_m"] < 0.15
    assert m["contact"] == (1 if name == "ceiling_hover" else 0)
    switches = (m["mode_switches"], m["config_switches"])
    assert switches == ((4, 4) if name == "square_dash" else (0, 0))
    assert m["max_disturbance_pct"] < 20.0


def test_wall_pass_calm_flies_the_planned_clearance(wall):
    _res, m = wall[0]
    # the close pass is planned with the disc edge 0.10 m from the wall (0.6 - 0.15 - arm - R)
    assert 0.6 - 0.15 - ARM - R == pytest.approx(0.10, abs=1e-3)
    assert m["min_clearance_m"] == pytest.approx(0.10, abs=0.03)
    assert m["contact"] == 0 and m["cross_track_m"] < 0.03


def test_wall_pass_the_wall_pulls_the_drone_closer(wall):
    # the pull toward the wall, k_w T (1 - d / 4R) on the near rotors, which the position loop holds only with
    # an offset: at the middle of the ranges (k_w = 0.02) the drone flies closer to the wall and off its path;
    # at the high end (k_w = 0.05) the pull wins during the close pass and the propellers reach the wall
    calm, mid, high = wall[0][1], wall[2][1], wall[3][1]
    assert mid["min_clearance_m"] < calm["min_clearance_m"]
    assert mid["cross_track_m"] > 1.4 * calm["cross_track_m"]
    assert mid["contact"] == 0 and high["contact"] == 1


def test_published_physics_does_not_reach_the_detector(wall):
    # at the high end of every published range the disturbance the supervisor reads stays far below its
    # 20 % threshold in the air (the forces change over tens of ms; the detector sees sample-to-sample
    # changes, reference model 7a), so the configuration never leaves Plus in this mission (no demand beyond
    # 45 deg either)
    res, m = wall[3]
    assert m["max_disturbance_pct"] < 5.0
    assert m["config_switches"] == 0


def test_a_test_disturbance_near_the_wall_switches_the_configuration_in_the_air(wall):
    # level 4 adds a synthetic disturbance near surfaces (white force noise drawn every 350 Hz sample, 0.5 N
    # per axis at a wall, fading as exp(-clearance / 2R)); not physics, but the kind of disturbance the
    # detector measures. The supervisor must switch to X in the air, near the wall, because the disturbance
    # crossed the 20 % threshold, before any contact.
    res, m = wall[4]
    t = res.time
    config = np.asarray(res["vehicle.config"])
    dist = np.asarray(res["vehicle.disturbance"])
    z = np.asarray(res["vehicle.position"])[:, 2]
    clearance = np.asarray(res["vehicle.clearance"])
    contact = np.asarray(res["vehicle.contact"])
    first = int(np.nonzero(np.diff(config) > 0)[0][0]) + 1        # the first switch to X
    assert z[first] > 0.8                                           # in the air (the pass is flown at 1 m)
    assert clearance[first] < 0.15                                  # near the wall
    # why: the disturbance had crossed the threshold (the FIS's config level passes the switch-up point
    # 0.6 only above 20 %) within the supervisor's last 50 Hz period
    recent = (t > t[first] - 0.03) & (t <= t[first])
    assert dist[recent].max() > 20.0
    # not an impact: no contact before it, and the drone was far from the floor
    assert contact[: first + 1].max() == 0.0
    # and before the drone came near the wall, the same noise (faded) left Plus alone
    early = t < 10.0
    assert np.all(config[early] == 0.0) and dist[early].max() < 20.0


def test_ceiling_calm_holds_the_closest_hover():
    _res, m = fly("ceiling_hover", level=0)
    # planned 0.15 m; the climb to it at 0.25 m/s overshoots by a few cm (the altitude loop's zeta 0.55)
    assert m["contact"] == 0 and m["min_clearance_m"] > 0.08


def test_ceiling_suction_beats_the_altitude_loop():
    # Hand derivation: near the ceiling the thrust gain 1 + c_a exp(-c_b h / R) grows as the gap h shrinks;
    # its gradient times the weight is a negative stiffness k_c = W c_a c_b / R exp(-c_b h / R). The altitude
    # loop's proportional stiffness is k_p = 8 %/m x (2 x 80.584 / 4108.5 per %) x W: 1 % of throttle changes
    # the hover thrust by 3.9 %. At the closest hover (0.15 m) k_c > k_p for the middle of the measured range,
    # so the hold is statically unstable and the drone is drawn into the ceiling.
    weight = 1.023 * 9.81
    k_p = 8.0 * 2 * 80.584 / (80.584 * 38.87 + 976.2) * weight
    c_a, c_b, h = 0.19, 0.87, 0.15
    k_c = weight * c_a * c_b / R * math.exp(-c_b * h / R)
    assert k_c > k_p
    _res, m = fly("ceiling_hover", level=2)
    assert m["contact"] == 1


@pytest.mark.parametrize("name", ["corridor", "doorway"])
def test_corridor_and_doorway_pass_without_contact(name):
    res, m = fly(name, level=2)
    assert res.status == "completed" and m["contact"] == 0
    assert m["min_clearance_m"] > 0.05 and m["cross_track_m"] < 0.05
