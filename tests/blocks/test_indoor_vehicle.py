"""The indoor vehicle (diagrams/missions/indoor_vehicle.yaml) in its missions: a contact ends the flight as a
located crash, and the assumed laws (the wall pull, the recirculating turbulence) can be set apart from the
disturbance level, down to zero."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from quadflow.runner.api import compile, simulate

MISSIONS = Path(__file__).resolve().parents[2] / "diagrams" / "missions"
CEILING, BODY = 2.0, 0.05          # ceiling_hover's ceiling (m); QuadcopterInRoom's default body radius (m)


@pytest.mark.parametrize("overrides, wall_k, turb_max", [
    ({"level": "3"}, 0.05, 0.10),
    ({"level": "3", "wall_k": "0", "turb_max": "0"}, 0.0, 0.0),
    ({"level": "1", "wall_k": "0.04", "turb_max": "0.07"}, 0.04, 0.07),
    ({"level": "0", "turb_max": "0.02"}, 0.0, 0.02),
])
def test_wall_pull_and_turbulence_are_set_apart_from_the_level(overrides, wall_k, turb_max):
    for mission in ("wall_pass", "ceiling_hover", "corridor", "doorway", "square_dash"):
        room = compile(MISSIONS / f"{mission}.yaml", overrides).block("vehicle.room").block
        assert (room.wall_k, room.turb_max) == (wall_k, turb_max), mission


def test_the_detector_and_crash_options_name_what_they_take():
    with pytest.raises(Exception, match="detector"):
        compile(MISSIONS / "wall_pass.yaml", {"detector": "'oracle'"})
    plan = compile(MISSIONS / "wall_pass.yaml", {"crash": "0"})
    assert plan.block("vehicle.plant").block.crash is False
    assert compile(MISSIONS / "wall_pass.yaml").block("vehicle.plant").block.crash is True   # crashes on by default


def test_ceiling_hover_crashes_into_the_ceiling_and_stays_there():
    """At level 1 the climb to the first hover (0.4 m under the ceiling) overshoots and the ceiling's thrust gain
    draws the drone up: the body's top meets the ceiling. With crash: 1 that is one located event, the wreck is
    held with its top at the ceiling and nothing flies above it; with crash: 0 the same contact is reported (same
    time, same speed) and the flight goes on through the ceiling (the impossible flight the crash removes)."""
    crash = simulate(MISSIONS / "ceiling_hover.yaml", {"level": "1", "crash": "1"})
    t, z = crash.time, crash["vehicle.position"][:, 2]
    t_c = float(crash["vehicle.crash_time"][-1])
    v_c = float(crash["vehicle.impact_speed"][-1])
    assert crash["vehicle.crashed"][-1] == 1.0 and 4.0 < t_c < 8.0 and 0.0 < v_c < 1.0
    assert [e[1] for e in crash.events] == [["vehicle.plant"]] and crash.events[0][0] == pytest.approx(t_c)
    assert z.max() == pytest.approx(CEILING - BODY, abs=1e-6)
    after = t > t_c
    assert np.all(crash["vehicle.position"][after] == crash["vehicle.position"][after][0])
    assert np.all(crash["vehicle.crash_time"][after] == t_c)
    flag = simulate(MISSIONS / "ceiling_hover.yaml", {"level": "1", "crash": "0"})
    assert float(flag["vehicle.crash_time"][-1]) == t_c and float(flag["vehicle.impact_speed"][-1]) == v_c
    assert flag["vehicle.position"][:, 2].max() > CEILING + 0.2


def test_wall_pass_at_the_high_end_strikes_the_wall_with_rotor_2():
    """At level 3 (k_w = 0.05) the close pass is drawn into the wall (the wall's face is the plane y = 0.6): with
    crash: 1 and the force-observer detector, one located event, and the wreck is held with rotor 2's disc (hub
    at R(euler) [0, arm, 0] from the centre, Plus) touching the face: 0.6 - y_hub = R."""
    arm, r = 0.22225, 0.127
    res = simulate(MISSIONS / "wall_pass.yaml", {"level": "3", "crash": "1", "detector": "'force_observer'"})
    t_c = float(res["vehicle.crash_time"][-1])
    assert res["vehicle.crashed"][-1] == 1.0 and 10.0 < t_c < 41.0
    assert [e[1] for e in res.events] == [["vehicle.plant"]] and res.events[0][0] == pytest.approx(t_c)
    p, (phi, th, psi) = res["vehicle.position"][-1], res["vehicle.euler"][-1]
    # the second column of R = Rz(psi) Ry(theta) Rx(phi): the body y axis in inertial axes
    y_axis = np.array([np.cos(psi) * np.sin(th) * np.sin(phi) - np.sin(psi) * np.cos(phi),
                       np.sin(psi) * np.sin(th) * np.sin(phi) + np.cos(psi) * np.cos(phi),
                       np.cos(th) * np.sin(phi)])
    hub = p + arm * y_axis
    assert 0.6 - hub[1] == pytest.approx(r, abs=1e-6)
    assert np.all(res["vehicle.position"][res.time > t_c] == p)
