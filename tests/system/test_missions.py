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
    """Each mission at its defaults (level 2, the supervisor, crashes on) flies to the end and reaches every
    waypoint within the 15 cm the study's missions are planned to; only the ceiling hover strikes a surface (the
    ceiling effect draws the drone up into the ceiling: tests below), and only the square-and-dash's sharp dash
    asks the supervisor for Aerobatic and X (4 switches each, as in the flagship), the disturbance staying below
    its 20 % threshold elsewhere."""
    res, m = fly(name)
    assert res.status == "completed" and float(res.time[-1]) == pytest.approx(float(res.plan.solver.stop))
    if name == "ceiling_hover":
        # the flight ends in a crash at the ceiling: the body (a 0.05 m sphere about the reference point) meets
        # the 2.0 m ceiling while the target is 0.4 m under it; the metrics after it read the wreck
        assert m["crashed"] == 1
        z = np.asarray(res["vehicle.position"])[:, 2]
        at = int(np.searchsorted(res.time, m["crash_time_s"]))
        assert z[at] == pytest.approx(2.0 - 0.05, abs=2e-3)
        assert np.asarray(res["mission.pos"])[at, 2] <= 2.0 - 0.4 + 1e-9
        return
    assert m["crashed"] == 0
    assert m["waypoint_max_miss_m"] < 0.15
    assert m["contact"] == 0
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
    # 45 deg either). The flight ends where the wall pull draws a rotor into the wall (the crash, next test's
    # contact): the stop to rest is the only thing the detector reads, so the flight is judged up to the crash
    res, m = wall[3]
    assert m["crashed"] == 1
    t = res.time
    flying = t < m["crash_time_s"]
    assert flying.sum() > 0.5 * len(t)
    assert np.asarray(res["vehicle.disturbance"])[flying].max() < 5.0
    assert np.count_nonzero(np.diff(np.asarray(res["vehicle.config"])[flying])) == 0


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
    # the unstable gap, where k_c = k_p: h* = R / c_b ln(W c_a c_b / (R k_p)), about 0.21 m; the hold 0.4 m under
    # the ceiling is stable (k_c < k_p there), but the climb to it overshoots into h < h* and the drone is drawn
    # in: the body strikes the ceiling as a located crash
    h_star = R / c_b * math.log(weight * c_a * c_b / (R * k_p))
    assert 0.15 < h_star < 0.4
    res, m = fly("ceiling_hover", level=2)
    assert m["crashed"] == 1
    z = np.asarray(res["vehicle.position"])[:, 2]
    at = int(np.searchsorted(res.time, m["crash_time_s"]))
    assert z[at] == pytest.approx(2.0 - 0.05, abs=2e-3)      # the body's top (0.05 m sphere) at the ceiling
    # it passed the unstable gap 0.2 s before the strike (the rotor hubs at the reference point's height)
    assert z[int(np.searchsorted(res.time, m["crash_time_s"] - 0.2))] > 2.0 - h_star


@pytest.mark.parametrize("name", ["corridor", "doorway"])
def test_corridor_and_doorway_pass_without_contact(name):
    res, m = fly(name, level=2)
    assert res.status == "completed" and m["contact"] == 0
    assert m["min_clearance_m"] > 0.05 and m["cross_track_m"] < 0.05


NEW = ["wall_dash", "ceiling_climb", "doorway_turn", "ground_hover"]


@pytest.mark.parametrize("name", NEW)
def test_the_missions_that_need_both_fly_with_a_fixed_plus(name):
    """The missions that put an aggressive manoeuvre next to a surface (and the near-ground hover), flown by
    the fixed (Extra Stable, Plus) at level 2 with crashes on: to the end, no strike, every held waypoint
    within the 15 cm the missions are planned to."""
    res, m = fly(name, controller=1)
    assert res.status == "completed" and float(res.time[-1]) == pytest.approx(float(res.plan.solver.stop))
    assert m["crashed"] == 0 and m["waypoint_max_miss_m"] < 0.15
    assert m["mode_switches"] == 0 and m["config_switches"] == 0


@pytest.mark.parametrize("name,demand", [("wall_dash", True), ("ceiling_climb", True), ("doorway_turn", True),
                                         ("ground_hover", False)])
def test_the_dashes_ask_for_more_than_45_deg(name, demand):
    # the position loop's raw tilt demand is pos_kp times the position error before the angle limit: a target
    # stepped 3 m or more asks 0.32 x 3 = 0.96 rad (55 deg), past the supervisor's 35-55 deg 'high' ramp, so it
    # chooses Aerobatic; the ground hover's 0.25-0.3 m/s legs never do
    step = {"wall_dash": 4.0, "ceiling_climb": 3.0, "doorway_turn": 4.1, "ground_hover": 0.0}[name]
    assert (0.32 * step > math.radians(45)) == demand
    _res, m = fly(name, level=0)
    assert (m["mode_switches"] > 0) == demand


def test_the_ground_hover_sits_in_the_floor_effect():
    # at 0.2 m the rotors are 1.57 R above the floor: 1 + c_a exp(-c_b h / R) with the level-2 fit (0.526,
    # 2.083) adds 2.0 % thrust, 0.4 % at 0.3 m; the altitude loop holds both (its integral takes the offset),
    # and nothing touches the floor
    gain = 1 + 0.526 * math.exp(-2.083 * 0.2 / R)
    assert gain == pytest.approx(1.0197, abs=5e-4)
    res, m = fly("ground_hover", level=2)
    z = np.asarray(res["vehicle.position"])[:, 2]
    hold = (res.time > 14.0) & (res.time < 16.0)          # the 0.2 m hover, after its descent has settled
    assert abs(z[hold].mean() - 0.2) < 0.02
    assert m["crashed"] == 0 and m["altitude_rms_error_m"] < 0.05

