"""QuadcopterInRoom (blocks/vehicle/collision.py): contacts with the floor, the ceiling and walls as located events,
against impact times and speeds computed by hand from constant-acceleration and constant-velocity motion."""
from __future__ import annotations

import math

import numpy as np
import pytest

from quadflow.blocks.core.errors import ParameterError
from quadflow.blocks.vehicle.collision import QuadcopterInRoom
from quadflow.runner.api import simulate

# Quad-Sim's arm (reference-model section 4) and the 10 inch rotor's radius, typed here, not imported
ARM, R, G = 0.22225, 0.127, 9.81
TOL_T = 1e-9          # s: the engine locates a crossing within 1e-10 s; RK4 is exact for these motions


def flow(v) -> str:
    return "[" + ", ".join(repr(float(c)) for c in v) + "]"


def room_diagram(write, quad: str, stop: float = 2.0, step: float = 0.001, omega=(0.0, 0.0, 0.0, 0.0)):
    return write("d.yaml", f"""
        diagram: collision_test
        solver: {{method: rk4, step: {step}, stop: {stop}}}
        blocks:
          w: {{type: Constant, value: {flow(omega)}}}
          quad: {{type: QuadcopterInRoom, {quad}}}
        connections:
          - w.out -> quad.omega
        log: [quad.position, quad.vel_i, quad.euler, quad.accel, quad.crashed, quad.crash_time, quad.impact_speed]
        """)


def crash_of(res):
    return float(res["quad.crash_time"][-1]), float(res["quad.impact_speed"][-1]), float(res["quad.crashed"][-1])


@pytest.mark.parametrize("h", [1.0, 2.5])
def test_free_fall_onto_the_floor_crashes_at_sqrt_2h_over_g(write, h):
    # rotors stopped: z = h - g t^2 / 2 reaches 0 at t = sqrt(2 h / g) with speed g t (4.43 m/s from 1 m,
    # far above the 1 m/s landing limit)
    res = simulate(room_diagram(write, f"position: [0.3, -0.2, {h}]"))
    t_hit = math.sqrt(2.0 * h / G)
    t, v, crashed = crash_of(res)
    assert crashed == 1.0
    assert t == pytest.approx(t_hit, abs=TOL_T)
    assert v == pytest.approx(G * t_hit, abs=1e-8)
    assert len(res.events) == 1 and res.events[0][0] == pytest.approx(t_hit, abs=TOL_T)
    assert res.events[0][1] == ["quad"]
    # from the crash on the wreck is held where it struck, at rest
    after = res.time > t_hit
    pos = res["quad.position"][after]
    assert np.all(pos == pos[0]) and abs(pos[0][2]) < 1e-8 and pos[0][:2] == pytest.approx([0.3, -0.2])
    assert np.all(res["quad.vel_i"][after] == 0.0) and np.all(res["quad.accel"][after] == 0.0)
    # before it, crash_time is the time itself and nothing has struck
    before = res.time < t_hit
    assert np.array_equal(res["quad.crash_time"][before], res.time[before])
    assert np.all(res["quad.crashed"][before] == 0.0) and np.all(res["quad.impact_speed"][before] == 0.0)


def test_a_touchdown_slower_than_the_landing_speed_is_a_landing(write):
    # from 4 cm: sqrt(2 g h) = 0.886 m/s, under the 1 m/s limit: the floor holds the drone, no crash
    res = simulate(room_diagram(write, "position: [0, 0, 0.04]", stop=0.5))
    t, v, crashed = crash_of(res)
    assert crashed == 0.0 and v == 0.0 and t == pytest.approx(0.5)
    assert np.all(res["quad.position"][res.time > 0.1] == 0.0)
    # with a 0.5 m/s limit the same drop is a crash at t = sqrt(2 h / g)
    res = simulate(room_diagram(write, "position: [0, 0, 0.04], landing_speed: 0.5", stop=0.5))
    t, v, crashed = crash_of(res)
    assert crashed == 1.0 and t == pytest.approx(math.sqrt(0.08 / G), abs=TOL_T)
    assert v == pytest.approx(math.sqrt(2 * G * 0.04), abs=1e-8)


@pytest.mark.parametrize("body_radius", [0.0, 0.05, 0.2])
def test_a_constant_climb_strikes_the_ceiling(write, body_radius):
    # no gravity, no thrust: z = z0 + c t. Level, the rotor discs' highest points are at the hubs' height z, the
    # body's top at z + body_radius: the body strikes first when it has a radius, at (H - z0 - rb) / c
    z0, c, ceiling = 1.0, 0.4, 2.0
    res = simulate(room_diagram(write, f"gravity: 0, position: [0, 0, {z0}], velocity: [0, 0, {c}], "
                                       f"ceiling: {ceiling}, body_radius: {body_radius}", stop=4.0))
    t, v, crashed = crash_of(res)
    assert crashed == 1.0
    assert t == pytest.approx((ceiling - z0 - body_radius) / c, abs=TOL_T)
    assert v == pytest.approx(c, abs=1e-12)
    held = res["quad.position"][res.time > t]
    assert held[:, 2] == pytest.approx(ceiling - body_radius, abs=1e-9)


def test_a_tilted_rotor_disc_strikes_the_ceiling_with_its_rim(write):
    # rolled by phi (Plus): rotor 2's hub is arm sin(phi) higher than the centre and its disc's rim R sin(phi)
    # above the hub, so the rim meets the ceiling at z = H - (arm + R) sin(phi) (0.103 m, above the body's 0.05)
    phi, z0, c, ceiling = 0.3, 1.0, 0.5, 2.0
    res = simulate(room_diagram(write, f"gravity: 0, position: [0, 0, {z0}], velocity: [0, 0, {c}], "
                                       f"euler: [{phi}, 0, 0], ceiling: {ceiling}", stop=3.0))
    t, v, crashed = crash_of(res)
    assert crashed == 1.0
    assert t == pytest.approx((ceiling - z0 - (ARM + R) * math.sin(phi)) / c, abs=TOL_T)
    assert v == pytest.approx(c, abs=1e-12)
    # the wreck keeps the attitude it struck with
    assert res["quad.euler"][-1][0] == pytest.approx(phi, abs=1e-9)


@pytest.mark.parametrize("geometry, reach", [("plus", ARM), ("x", ARM / math.sqrt(2.0))])
def test_a_drift_into_a_wall_strikes_with_the_nearest_rotor(write, geometry, reach):
    # no gravity, drifting at v toward a wall whose face is the plane y = y_w: the nearest rotor's hub is
    # `reach` toward the wall (Plus: rotor 2 on the y axis, arm; X: rotors 2 and 3 at arm / sqrt 2), its disc
    # touches when hub y + R = y_w, so t = (y_w - reach - R - y0) / v
    y0, vy, y_w = 0.0, 0.3, 0.8
    res = simulate(room_diagram(write, f"gravity: 0, geometry: {geometry}, position: [0, {y0}, 1], "
                                       f"velocity: [0, {vy}, 0], boxes: [[-2, {y_w}, 0, 2, 1.0, 3]]", stop=3.0))
    t, v, crashed = crash_of(res)
    assert crashed == 1.0
    assert t == pytest.approx((y_w - reach - R - y0) / vy, abs=TOL_T)
    assert v == pytest.approx(vy, abs=1e-12)
    assert res["quad.position"][-1][1] == pytest.approx(y_w - reach - R, abs=1e-9)


def test_a_forward_flight_strikes_an_obstacle_with_the_front_rotor(write):
    # a Plus drone flying along +x toward a narrow obstacle (the box x >= x_c, |y| <= 0.05, z in [0.5, 1.5]): rotor 1
    # (hub at x + arm) meets the face x = x_c when the box lies beside its path within R: here the box spans
    # y in [-0.05, 0.05], so the hub reaches the face head on: t = (x_c - arm - R - x0) / v
    x0, vx, xc = 0.0, 1.2, 1.5
    res = simulate(room_diagram(write, f"gravity: 0, position: [{x0}, 0, 1], velocity: [{vx}, 0, 0], "
                                       f"boxes: [[{xc}, -0.05, 0.5, 2, 0.05, 1.5]]", stop=2.0))
    t, v, _ = crash_of(res)
    assert t == pytest.approx((xc - ARM - R - x0) / vx, abs=TOL_T)
    assert v == pytest.approx(vx, abs=1e-12)


def test_reporting_only_locates_the_first_contact_and_flies_on(write):
    z0, c, ceiling = 1.0, 0.4, 2.0
    res = simulate(room_diagram(write, f"gravity: 0, position: [0, 0, {z0}], velocity: [0, 0, {c}], "
                                       f"ceiling: {ceiling}, crash: false", stop=4.0))
    t, v, crashed = crash_of(res)
    assert crashed == 1.0 and t == pytest.approx((ceiling - z0 - 0.05) / c, abs=TOL_T) and v == pytest.approx(c)
    assert len(res.events) == 1                      # the rotors' later crossings are not events
    assert res["quad.position"][-1][2] == pytest.approx(z0 + 4.0 * c, abs=1e-9)     # through the ceiling


def test_hover_far_from_every_surface_never_crashes(write):
    w = math.sqrt(1.023 * G / (4 * 1.3555e-5))
    res = simulate(room_diagram(write, "position: [0, 0, 1], ceiling: 2.5, boxes: [[2, -1, 0, 3, 1, 3]]",
                                stop=1.0, omega=(w, w, w, w)))
    t, v, crashed = crash_of(res)
    assert crashed == 0.0 and res.events == [] and t == pytest.approx(1.0)
    assert np.max(np.abs(res["quad.position"] - [0, 0, 1])) < 1e-6


def test_contact_functions_by_hand():
    q = QuadcopterInRoom(position=[0.0, 0.0, 1.0], ceiling=2.0, boxes=[[1.0, -1.0, 0.0, 2.0, 1.0, 3.0]],
                         body_radius=0.1)
    z = q.contact_clearances(q.initial_state())
    assert len(z) == 11 and len(q.zero_crossing_directions) == 11 and q.num_mode_states == 3
    assert z[0] == 1.0                                             # the floor: z
    assert z[1:5] == pytest.approx([1.0] * 4) and z[5] == pytest.approx(0.9)
    # the box's face x = 1: rotor 1 (hub x = arm) at 1 - arm - R, rotors 2 and 4 (hubs at y = +-arm, x = 0)
    # at 1 - R, rotor 3 at 1 + arm - R, the body at 1 - 0.1
    assert z[6:11] == pytest.approx([1 - ARM - R, 1 - R, 1 + ARM - R, 1 - R, 0.9])


@pytest.mark.parametrize("values, name", [
    (dict(position=[0.0, 0.0, 1.97], ceiling=2.0), "position"),
    (dict(position=[0.0, 0.5, 1.0], boxes=[[-1, 0.8, 0, 1, 1, 2]]), "position"),
    (dict(ceiling=-1.0), "ceiling"),
    (dict(boxes=[[0, 0, 0, 1]]), "boxes"),
    (dict(landing_speed=-1.0), "landing_speed"),
])
def test_parameter_errors_name_the_parameter(values, name):
    with pytest.raises(ParameterError, match=f"'{name}'"):
        QuadcopterInRoom(**values)
