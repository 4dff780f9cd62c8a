"""Each paper subsystem (diagrams/figNN_*.yaml) runs alone inside a small harness, against hand-derived values."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from quadflow.runner.api import simulate

DIAGRAMS = Path(__file__).resolve().parents[2] / "diagrams"


def harness(write, sub: str, sources: dict[str, str], outs: list[str], params: str = "", stop: float = 0.1,
            step: str = "1/1050") -> Path:
    """A harness diagram: Constant sources on the subsystem's inports, its outports logged."""
    blocks = [f"  sub: {{type: {DIAGRAMS / sub}{', ' + params if params else ''}}}"]
    conns = []
    for i, (port, value) in enumerate(sources.items()):
        blocks.append(f"  s{i}: {{type: Constant, value: {value}}}")
        conns.append(f"  - s{i}.out -> sub.{port}")
    text = (f"diagram: harness\nsolver: {{method: rk4, step: {step}, stop: {stop}}}\nblocks:\n" + "\n".join(blocks)
            + "\nconnections:\n" + "\n".join(conns) + "\nlog: [" + ", ".join(f"sub.{o}" for o in outs) + "]\n")
    return write("harness.yaml", text)


@pytest.mark.parametrize("psi,theta_raw,phi_raw", [
    (0.0, 0.32, 0.0),                   # target 1 m ahead: pitch (nose down) toward +x, Kp * 1 m
    (math.pi / 2, 0.0, 0.32),           # yawed 90 deg: the target lies to the right (-y body): roll positive
])
def test_fig05_position_controller(write, psi, theta_raw, phi_raw):
    path = harness(write, "fig05_position_controller.yaml",
                   {"target": "[1, 0, 1.5]", "pos": "[0, 0, 1.2]", "psi": psi, "u": 0, "v": 0,
                    "offset_theta": 0, "offset_phi": 0},
                   ["theta_cmd", "phi_cmd", "theta_raw", "phi_raw", "e_z"])
    res = simulate(path)
    lim = math.radians(12)
    assert res["sub.theta_raw"][-1] == pytest.approx(theta_raw, abs=1e-12)
    assert res["sub.phi_raw"][-1] == pytest.approx(phi_raw, abs=1e-12)
    assert res["sub.theta_cmd"][-1] == pytest.approx(min(theta_raw, lim), abs=1e-12)
    assert res["sub.phi_cmd"][-1] == pytest.approx(min(phi_raw, lim), abs=1e-12)
    assert res["sub.e_z"][-1] == pytest.approx(0.3, abs=1e-12)


@pytest.mark.parametrize("pitch_deg,dist,mode,config", [
    (60, 5, 1.0, 1.0),      # large command, calm air: Aerobatic and X (its larger authority)
    (5, 5, 0.0, 0.0),       # small command: Extra Stable
    (60, 80, 0.0, 1.0),     # high disturbance: Extra Stable and X
])
def test_fig11_supervisor(write, pitch_deg, dist, mode, config):
    path = harness(write, "fig11_supervisor.yaml",
                   {"pitch_cmd": f"rad({pitch_deg})", "roll_cmd": 0, "disturbance": dist}, ["mode", "config"],
                   stop=0.2)
    res = simulate(path)
    assert res["sub.mode"][-1] == mode and res["sub.config"][-1] == config


def test_fig08_fig09_mixers(write):
    """Section 5's tables, by hand, for Z=50, phi=1, theta=2, psi=0.5 (already on the 0.1 % quantizer grid)."""
    src = {"z": 50, "phi": 1, "theta": 2, "psi": 0.5}
    plus = simulate(harness(write, "fig08_plus_mixer.yaml", src, ["throttle"], stop=0.01))["sub.throttle"][-1]
    # m1 = Z - theta - psi, m2 = Z + phi + psi, m3 = Z + theta - psi, m4 = Z - phi + psi
    assert np.allclose(plus, [47.5, 51.5, 51.5, 49.5], atol=1e-12)
    x = simulate(harness(write, "fig09_x_mixer.yaml", src, ["throttle"], stop=0.01))["sub.throttle"][-1]
    # m1 = Z - phi - theta - psi, m2 = Z + phi - theta + psi, m3 = Z + phi + theta - psi, m4 = Z - phi + theta + psi
    assert np.allclose(x, [46.5, 49.5, 52.5, 51.5], atol=1e-12)
    q = simulate(harness(write, "fig08_plus_mixer.yaml", {"z": 38.87, "phi": 0, "theta": 0.04, "psi": 0},
                         ["throttle"], stop=0.01))["sub.throttle"][-1]
    assert np.allclose(q, [38.8, 38.9, 38.9, 38.9], atol=1e-12)   # 38.83 -> 38.8, 38.91 -> 38.9, 38.87 -> 38.9


def test_fig06_aerobatic_pi_arithmetic(write):
    """e = 0.1 rad, no rate: u_k = kp e + ki Ts sum_{j<k} e (forward Euler) = 0.2 + 1.1 * 0.1 * k/350."""
    res = simulate(harness(write, "fig06_aerobatic.yaml",
                           {"ref": 0.1, "meas": 0, "rate": 0, "track": 0, "tracking": 0}, ["u"], stop=1))
    u = res["sub.u"]
    k = np.floor(res.time * 350 + 1e-9)       # hits so far: the output holds between 350 Hz hits
    assert np.allclose(u, 0.2 + 1.1 * 0.1 * k / 350, atol=1e-12)


def test_fig06_rate_term_sign(write):
    """The derivative acts on the measured rate with a minus sign: u = -kd * rate = -1.2 * 0.5."""
    res = simulate(harness(write, "fig06_aerobatic.yaml",
                           {"ref": 0, "meas": 0, "rate": 0.5, "track": 0, "tracking": 0}, ["u"], stop=0.01))
    assert res["sub.u"][0] == pytest.approx(-0.6, abs=1e-12)


def test_fig07_kf_box_follows_a_constant_angle(write):
    """The KF box (P0 = 1000 I) converges to a constant measurement; then the PIDD2 error vanishes."""
    res = simulate(harness(write, "fig07_extra_stable.yaml",
                           {"ref": 0.2, "meas": 0.2, "rate": 0, "track": 0, "tracking": 0}, ["u", "angle_kf"],
                           stop=2))
    assert abs(res["sub.angle_kf"][-1] - 0.2) < 1e-3
    assert abs(res["sub.u"][-1]) < 0.05 * 5.5 * 0.2          # under 5 % of the initial proportional action


def test_tracking_axis_mode_selects_the_controller(write):
    """mode 1 gives the Aerobatic output, mode 0 the Extra Stable one (compared with each subsystem alone)."""
    src = {"ref": 0.1, "meas": 0.0, "rate": 0.0}
    aero = simulate(harness(write, "tracking_axis.yaml", {**src, "mode": 1}, ["u"], stop=0.5))["sub.u"]
    alone = simulate(harness(write, "fig06_aerobatic.yaml", {**src, "track": 0, "tracking": 0}, ["u"],
                             params="kp: 12.0, ki: 2.0, kd: 3.2", stop=0.5))["sub.u"]
    assert np.allclose(aero, alone, atol=1e-12)
    stable = simulate(harness(write, "tracking_axis.yaml", {**src, "mode": 0}, ["u"], stop=0.5))["sub.u"]
    assert not np.allclose(stable, aero)


def test_fig04_cascade(write):
    """Angle error 0.1 rad: the rate command starts at angle_kp * 0.1 = 0.4 rad/s; the rate PID's first output
    is rate_kp * 0.4 plus the filtered derivative's kick rate_kd * n * 0.4 = 0.6 + 0.4 = 1.0 %, which then
    decays (the kick's filter) while the angle PID's integral makes the rate command grow."""
    res = simulate(harness(write, "fig04_attitude_cascade.yaml", {"ref": 0.1, "angle": 0, "rate": 0},
                           ["u", "rate_cmd"], stop=0.1))
    assert res["sub.rate_cmd"][0] == pytest.approx(0.4, abs=1e-12)
    assert res["sub.u"][0] == pytest.approx(1.5 * 0.4 + 0.02 * 50 * 0.4, abs=1e-12)
    assert np.all(np.diff(res["sub.rate_cmd"]) >= 0)                # 0.4 + angle_ki * 0.1 * t, held between samples
    assert np.allclose(res["sub.rate_cmd"], 0.4 + 0.5 * 0.1 * res.time, atol=1e-3)
    assert 0.6 < res["sub.u"][-1] < res["sub.u"][0]


def test_fig10_level_at_rest(write):
    """Level and at rest: the EKF reads zero roll and pitch, the compensation stays zero, low disturbance."""
    res = simulate(harness(write, "fig10_drift_correction.yaml",
                           {"gyro": "[0, 0, 0]", "accel": "[0, 0, 9.81]", "enable": 1, "config": 0, "psi": 0,
                            "e_xy": 0}, ["roll", "pitch", "theta_comp", "disturbance"], stop=1))
    assert abs(res["sub.roll"][-1]) < 1e-9 and abs(res["sub.pitch"][-1]) < 1e-9
    assert abs(res["sub.theta_comp"][-1]) < 1e-9
    assert res["sub.disturbance"][-1] < 20.0            # below the supervisor's "high" threshold


def test_fig02_hover_throttle(write):
    """At the target, level, at rest: every motor gets the gravity offset 38.87 % on the 0.1 % grid."""
    res = simulate(harness(write, "fig02_hybrid_controller.yaml",
                           {"target": "[0, 0, 1.5]", "psi_target": 0, "pos": "[0, 0, 1.5]", "vel_i": "[0, 0, 0]",
                            "psi": 0, "gyro": "[0, 0, 0]", "accel": "[0, 0, 9.81]", "drift_enable": 1},
                           ["throttle", "mode", "config"], stop=0.05))
    assert np.allclose(res["sub.throttle"][-1], 38.9, atol=1e-12)
    assert res["sub.mode"][-1] == 0 and res["sub.config"][-1] == 0      # small angles, calm: Extra Stable, Plus


def test_every_diagram_passes_check(capsys, tmp_path):
    from quadflow.runner.cli import main
    fmu = tmp_path / "quadcopter.fmu"          # the FMU diagrams need the exported plant: build it here
    assert main(["fmu", "export", "--out", str(fmu)]) == 0
    files = sorted(DIAGRAMS.glob("*.yaml")) + sorted((DIAGRAMS / "experiments").glob("*.yaml"))
    assert len(files) >= 20
    checked = 0
    for f in files:
        if f.name == "supervisor_fis.yaml" or "blocks:" not in f.read_text():
            continue        # a FIS in YAML, or an experiment that runs another diagram
        extra = ["--set", f"plant_fmu={str(fmu)!r}"] if "plant_fmu:" in f.read_text() else []
        assert main(["check", str(f)] + extra) == 0, f.name
        assert "ok" in capsys.readouterr().out
        checked += 1
    assert checked >= 18
