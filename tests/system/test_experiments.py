"""The paper's result figures (Figs. 15-19, 21-23) as experiments: each runs through
``runner.paper.reproduce.run_experiment``, writes its PNG, and shows the closed-loop facts asserted here.

Every bound has its physical reason beside it. Numbers quoted as "measured" are today's values (seeded runs),
given so a reader can see the margin; the bounds come from the reasons, not from those values."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from quadflow.runner.paper.fis_tools import fis_eval
from quadflow.runner.paper.reproduce import run_experiment

ROOT = Path(__file__).resolve().parents[2]
EXP = ROOT / "diagrams" / "experiments"
FIS = ROOT / "diagrams" / "supervisor.fis"
G = 9.81


def _run(name: str, out: Path) -> dict:
    entry = run_experiment(EXP / name, out)
    png = out / entry["png"]
    assert png.exists() and png.stat().st_size > 10_000, png   # a real figure, not an empty canvas
    return entry


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    return tmp_path_factory.mktemp("experiments")


# ---------------------------------------------------------------------------------------------------- Fig. 15
def test_fig15_position_step(out):
    e = _run("fig15_position_controller.yaml", out)
    m = e["metrics"]
    assert e["png"] == "fig15.png"
    # Linearised about hover the position loop is x'' (1 + g kd) = g kp (e_xb - x'), kp 0.32, kd 0.1:
    # wn = sqrt(g kp / (1 + g kd)) = 1.26 rad/s, zeta = 0.63, i.e. 7.8 % overshoot for the ideal second-order
    # loop; the attitude loop's ~0.25 s lag costs phase and adds a little. So an underdamped, not oscillatory,
    # response: between 4 % and 15 % (measured 9.5 %).
    assert 4.0 < m["x_overshoot_pct"] < 15.0
    # settles within 5 % in under 6 s: 3 / (zeta wn) = 3.8 s, plus the start where the 12 deg angle limit
    # caps the asked 0.32 rad (measured 5.0 s) ...
    assert m["x_settling_s"] < 6.0
    # ... and not faster than physics allows: with at most g tan(12 deg) = 2.1 m/s^2, a 1 m move needs
    # 2 sqrt(1 / 2.1) = 1.4 s even bang-bang
    assert m["x_settling_s"] > 2 * math.sqrt(1.0 / (G * math.tan(math.radians(12))))
    # the loop about hover does not depend on x or the step's sign: the step back behaves alike (only IMU
    # noise and the drift compensation differ)
    assert abs(m["x_back_overshoot_pct"] - m["x_overshoot_pct"]) < 1.0
    assert abs(m["x_back_settling_s"] - m["x_settling_s"]) < 0.5
    assert m["x_back_settling_s"] < 6.0
    # the commanded x itself jumps by 1 m, so the largest error is the step (nothing overshoots by a metre)
    assert abs(m["x_max_error_m"] - 1.0) < 0.02
    # the desired body velocity is Eq. 15's error clipped at vmax = 1 m/s, and the velocity loop (bandwidth
    # g kp / (1 + g kd) = 1.6 rad/s) follows it from below
    assert m["body_velocity_max_mps"] < 1.0
    # altitude held: a 12 deg tilt loses 1 - cos 12 = 2.2 % of the lift (0.21 m/s^2); the altitude loop
    # (wn 1.75 rad/s) turns that into at most 0.21 / 1.75^2 = 0.07 m
    assert m["z_max_error_m"] < 0.07


# ---------------------------------------------------------------------------------------------------- Fig. 16
def test_fig16_theta_tracking(out):
    m = _run("fig16_theta_tracking.yaml", out)["metrics"]
    # at the jump the drone is at rest, so the second stage asks theta = kp dx = 0.32 * 0.5 rad = 9.17 deg,
    # under the 12 deg limit
    assert abs(m["theta_cmd_max_deg"] - math.degrees(0.32 * 0.5)) < 0.1
    # the largest tracking error is that jump itself: the attitude loop never lets theta run past a command
    # by more than the command's own step
    assert m["theta_max_error_deg"] <= m["theta_cmd_max_deg"] + 0.05
    # on the ramp back the command is smooth (it moves at the position loop's ~1.3 rad/s, well inside the
    # attitude loop's ~7 rad/s): the error is the attitude lag (~0.25 s) times the command's rate of a few
    # deg/s, under 1 deg RMS (measured 0.57)
    assert m["theta_ramp_rms_error_deg"] < 1.0
    # the measured theta is the complementary filter's: its accelerometer reads the thrust axis in
    # manoeuvres and pulls toward level with tau = 1 s, but the tilts here are a few deg held for ~1 s, so it
    # stays within 1 deg RMS of the true pitch (measured 0.64)
    assert m["theta_c_vs_true_rms_deg"] < 1.0
    # and the position loop brings the drone back to x = 0 (5 % of the 0.5 m step)
    assert abs(m["x_final_error_m"]) < 0.025


# ---------------------------------------------------------------------------------------------------- Fig. 17
def test_fig17_aerobatic_follows_fast_commands(out):
    m = _run("fig17_aerobatic_mode.yaml", out)["metrics"]
    # The Aerobatic loop is designed at wn = 7.4 rad/s, zeta = 1.0 (tracking_axis.yaml). At 1 Hz (6.28 rad/s)
    # that second-order loop passes the sine with gain 0.58 and a 81 deg lag (225 ms); the integral term adds
    # gain. Stable and bounded, following with a small lag (the paper's words): gain 0.5-0.9 ...
    assert 0.5 < m["gain"] < 0.9
    # ... and a lag between 120 and 300 ms (measured 196 ms: the paper's "small time lag")
    assert 120.0 < m["lag_ms"] < 300.0
    # a critically damped loop has no resonant peak: the measured angle never exceeds the 5 deg command
    assert m["theta_max_deg"] < 5.0
    # the correction stays linear: the sine needs J theta'' = (3.4 deg)(2 pi)^2 = 2.3 rad/s^2, i.e. 0.5 % at
    # 4.6 rad/s^2 per %, far from the 20 % limit (measured 0.76 % including the start)
    assert 0.3 < m["correction_max_pct"] < 1.5
    # the Plus mixer keeps pitch off the roll motors: roll stays level (only gyroscopic coupling, Jm = 3.8e-6)
    assert m["roll_max_deg"] < 0.5
    # altitude held: a 4 deg tilt loses 0.25 % of the lift
    assert m["z_max_error_m"] < 0.02


# ---------------------------------------------------------------------------------------------------- Fig. 18
def test_fig18_extra_stable_rejects_noise(out):
    e = _run("fig18_extra_stable_noise.yaml", out)
    m = e["metrics"]
    assert [r["name"] for r in e["runs"]] == ["stable", "aerobatic"]
    # The same noise on the measured angle: the Extra Stable mode's KF low-passes it before the PIDD2, the
    # Aerobatic PID applies its kp = 12 %/rad to the raw angle. So the vehicle's pitch is thrown off less in
    # Extra Stable (measured ratio 0.55; noise seeds 1-5 give 0.43-0.73).
    assert m["noise_rms_ratio_stable_over_aerobatic"] < 1.0
    # the proportional gains alone (10 vs 12 %/rad) would give a correction-noise ratio of 0.83: the KF must
    # attenuate the noise band by a further factor of more than 1.6 (measured ratio 0.33)
    assert m["correction_noise_ratio_stable_over_aerobatic"] < 0.5
    # both modes hold a 5 deg command once the noise stops (integral action: no steady error)
    assert m["stable_theta_quiet_rms_dev_deg"] < 0.2
    assert m["aerobatic_theta_quiet_rms_dev_deg"] < 0.2
    # The step response: Extra Stable is designed at zeta 0.75, Aerobatic at zeta 1.0, so Extra Stable
    # overshoots more (the paper notes Extra Stable overshooting the command early in its run) ...
    assert m["stable_theta_overshoot_pct"] > m["aerobatic_theta_overshoot_pct"]
    # ... and both settle within 5 % in under 1.2 s: 3 / (zeta wn) = 0.6 s for 6.8-7.4 rad/s, plus the 76 ms
    # motor lag and 20 ms ESC hold (measured 0.90 s and 0.69 s)
    assert m["stable_theta_settling_s"] < 1.2
    assert m["aerobatic_theta_settling_s"] < 1.2


# ---------------------------------------------------------------------------------------------------- Fig. 19
def test_fig19_ekf_through_harsh_manoeuvres(out):
    m = _run("fig19_ekf_pitch.yaml", out)["metrics"]
    # the manoeuvres really are harsh: two +-20 deg doublets flown
    assert m["pitch_max_deg"] > 18.0
    # A rotor-only multirotor's specific force lies along the thrust axis, so the accelerometer reads
    # "level" whatever the pitch: its angle's error is about the pitch itself
    assert m["accel_max_error_deg"] > 0.9 * m["pitch_max_deg"]
    # The complementary filter trusts that accelerometer with tau = 1 s; the EKF inflates its measurement
    # noise when |a| departs from g, so it is pulled less: EKF error < filter error < raw accelerometer error
    assert m["ekf_rms_error_deg"] < m["cf_rms_error_deg"] < m["accel_rms_error_deg"]
    assert m["ekf_max_error_deg"] < m["cf_max_error_deg"]
    # once level again the accelerometer is right, and the EKF reconverges within 1.5 s of each manoeuvre's
    # end (0.5 deg: a few sigma of the 0.05 m/s^2 accelerometer noise as an angle, plus the motors' ripple)
    assert m["ekf_max_error_after_first_deg"] < 0.5
    assert m["ekf_max_error_after_second_deg"] < 0.5


# ----------------------------------------------------------------------------------------------- Figs. 21-23
def _mode(pitch, roll, dist):
    return fis_eval(FIS, {"pitch_cmd": pitch, "roll_cmd": roll, "disturbance": dist})["mode"]


def _config(pitch, roll, dist):
    return fis_eval(FIS, {"pitch_cmd": pitch, "roll_cmd": roll, "disturbance": dist})["config"]


GRID = [-90, -60, -50, -40, -20, 0, 20, 40, 50, 60, 90]


def test_fig21_mode_surface(out):
    e = _run("fig21_mode_surface.yaml", out)
    assert e["png"] == "fig21.png"
    # the rule base's intent (reference model section 8): small commanded angles -> Extra Stable (< 0.5),
    # a large angle on either axis with low disturbance -> Aerobatic (> 0.5); "high" begins past 45 deg
    for p in GRID:
        for r in GRID:
            if max(abs(p), abs(r)) <= 40:
                assert _mode(p, r, 0) < 0.5, (p, r)
            elif max(abs(p), abs(r)) >= 50:
                assert _mode(p, r, 0) > 0.5, (p, r)
            # high disturbance -> Extra Stable whatever the angles
            assert _mode(p, r, 100) < 0.5, (p, r)


def test_fig22_config_surface(out):
    e = _run("fig22_config_surface.yaml", out)
    assert e["png"] == "fig22.png"
    # in calm air the configuration varies with the angles: Plus for small demands (both within 40 deg), X
    # once either passes 50 deg (the X frame's larger roll/pitch authority); under high disturbance X everywhere
    for p in GRID:
        for r in GRID:
            if max(abs(p), abs(r)) <= 40:
                assert _config(p, r, 0) < 0.5, (p, r)
            elif max(abs(p), abs(r)) >= 50:
                assert _config(p, r, 0) > 0.5, (p, r)
            assert _config(p, r, 100) > 0.5, (p, r)


def test_fig23_config_over_disturbance(out):
    e = _run("fig23_config_disturbance.yaml", out)
    assert e["png"] == "fig23.png"
    d = np.linspace(0, 100, 101)
    c = np.array([_config(0, 0, x) for x in d])
    # "low below 20 %, high above" (reference model section 8): Plus up to 15 %, X from 25 %, and a
    # monotone passage in between (more disturbance never favours Plus)
    assert np.all(c[d <= 15] < 0.5) and np.all(c[d >= 25] > 0.5)
    assert np.all(np.diff(c) >= -1e-12)
