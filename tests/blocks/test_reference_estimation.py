"""The estimators through the engine against references written here in numpy from reference model section 7:
the paper's KF box (KalmanAngle) and the general KalmanFilter as full-matrix Kalman
recursions, the complementary filters as their one-line recursions with the accelerometer angles' formulas,
and the attitude EKF as a textbook EKF (Jacobians F = I + Ts df/dx and H = dh/dx derived by hand below, the
gain K = P H' (H P H' + R I)^-1, P = (I - K H) P; the block runs an information form of the same update, so
the two agree only if both are right) with the Sage-Husa adaptive R.

The blocks are fed by scripted sources (sines, noise, pulses, a burst that drives the EKF's R to r_max and a
gap where the accelerometer reads exactly zero) and each logged output must agree to 1e-12. The autouse
fixture of tests/conftest.py reruns each compilable diagram in the compiled tier and requires the same bits.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from quadflow import simulate

FS = 350.0
TS = 1.0 / 350
T350 = "1/350"          # the exact rational in the diagrams (hits on an exact time base)
G = 9.81


def _run(blocks, wires, log, stop, step=T350):
    res = simulate({"diagram": "estimator_reference", "solver": {"method": "rk4", "step": step, "stop": stop},
                    "blocks": blocks, "connections": wires, "log": log})
    assert res.status == "completed"
    return res


def _close(got, want, rtol=1e-12, atol=1e-12, what=""):
    np.testing.assert_allclose(got, want, rtol=rtol, atol=atol, err_msg=what)


# ============================================================================ the paper's KF box (KalmanAngle)

def kalman_angle_reference(z, Q, R, x0, P0, dt):
    """The paper's KF box: A = [[1, dt, -dt], [0, 1, 0], [0, 0, 1]], C = [1, 0, 0], B = 0; each sample
    x = A x, P = A P A' + Q, K = P C' / (C P C' + R), x = x + K (z - C x), P = (I - K C) P. Outputs the angle
    and rate - bias."""
    A = np.array([[1.0, dt, -dt], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    C = np.array([[1.0, 0.0, 0.0]])
    x = np.array(x0, dtype=float).reshape(3, 1)
    P = np.array(P0, dtype=float)
    ang, rate, p00 = (np.empty(len(z)) for _ in range(3))
    for k, zk in enumerate(z):
        x = A @ x
        P = A @ P @ A.T + Q
        S = (C @ P @ C.T)[0, 0] + R
        K = P @ C.T / S
        x = x + K * (zk - (C @ x)[0, 0])
        P = (np.eye(3) - K @ C) @ P
        P = 0.5 * (P + P.T)
        ang[k], rate[k], p00[k] = x[0, 0], x[1, 0] - x[2, 0], P[0, 0]
    return ang, rate


KF_SOURCES = {
    "sine": {"type": "Sine", "amplitude": 0.3, "frequency": 2 * math.pi * 0.7, "phase": 0.4, "sample_time": T350},
    "noise": {"type": "RandomNumber", "variance": 4e-4, "seed": 5, "sample_time": T350},
    "jump": {"type": "Step", "time": 1.5, "final": -0.25, "sample_time": T350},
    "z": {"type": "Sum", "signs": "+++"},
}
KF_WIRES = ["sine.out -> z.in1", "noise.out -> z.in2", "jump.out -> z.in3"]

KF_CASES = {
    "defaults": {},
    "full_Q_x0_P0": {"Q": [[2e-6, 1e-7, -5e-8], [1e-7, 5e-3, 1e-6], [-5e-8, 1e-6, 3e-6]], "R": 1e-3,
                     "x0": [0.1, -0.5, 0.02], "P0": [[10.0, 1.0, 0.0], [1.0, 5.0, 0.5], [0.0, 0.5, 2.0]]},
    "diagonal_P0": {"Q": [1e-5, 1e-1, 1e-5], "R": 1e-2, "P0": [1.0, 100.0, 0.1]},
    "R_zero": {"R": 0.0},
}


def _kf_params(case):
    c = KF_CASES[case]
    Q = np.asarray(c.get("Q", [1e-6, 1e-2, 1e-6]), dtype=float)
    Q = np.diag(Q) if Q.ndim == 1 else Q
    P0 = np.asarray(c.get("P0", 1000.0), dtype=float)
    P0 = P0 * np.eye(3) if P0.ndim == 0 else (np.diag(P0) if P0.ndim == 1 else P0)
    return Q, c.get("R", 4e-4), c.get("x0", [0.0, 0.0, 0.0]), P0


def test_kalman_angle_matches_the_matrix_kalman_recursion():
    blocks = dict(KF_SOURCES)
    wires = list(KF_WIRES)
    for case, params in KF_CASES.items():
        blocks[case] = {"type": "KalmanAngle", **params, "sample_time": T350}
        wires.append(f"z.out -> {case}.in")
    res = _run(blocks, wires, ["z.out"] + [f"{c}.{p}" for c in KF_CASES for p in ("out", "rate")], stop=3.5)
    z = res["z.out"]
    assert len(z) == 1226
    for case in KF_CASES:
        Q, R, x0, P0 = _kf_params(case)
        ang, rate = kalman_angle_reference(z, Q, R, x0, P0, TS)
        # the first samples carry P0 = 1000 I: relative agreement there, absolute once it has converged
        _close(res[f"{case}.out"], ang, what=f"{case} angle")
        _close(res[f"{case}.rate"], rate, rtol=1e-11, atol=1e-10, what=f"{case} rate")
        if case == "R_zero":                     # the paper's R = 0: an exact pass-through
            np.testing.assert_array_equal(res[f"{case}.out"], z)


# ============================================================================ the general KalmanFilter

def kalman_filter_reference(A, B, C, D, Q, R, x0, P0, z, u):
    """Simulink's current-estimate Kalman filter: x[k|k] = x[k|k-1] + K (z - C x[k|k-1] - D u),
    K = P C' (C P C' + R)^-1, P[k|k] = (I - K C) P (I - K C)' + K R K'; then x[k+1|k] = A x + B u,
    P = A P A' + Q."""
    x = np.array(x0, dtype=float)
    P = np.array(P0, dtype=float)
    n = len(x)
    xs, ys, covs = [], [], []
    for k in range(len(z)):
        S = C @ P @ C.T + R
        K = P @ C.T @ np.linalg.inv(S)
        x = x + K @ (z[k] - C @ x - D @ u[k])
        IKC = np.eye(n) - K @ C
        P = IKC @ P @ IKC.T + K @ R @ K.T
        P = 0.5 * (P + P.T)
        xs.append(x.copy())
        ys.append(C @ x + D @ u[k])
        covs.append(np.diag(P).copy())
        x = A @ x + B @ u[k]
        P = A @ P @ A.T + Q
    return np.array(xs), np.array(ys), np.array(covs)


def test_general_kalman_filter_matches_the_joseph_form_recursion():
    """A damped oscillator with a control input and two measurements (position, and position + velocity with a
    feedthrough of u), measured with noise; x0 and P0 off the truth so the gain has a transient."""
    dt = 0.01
    A = [[1.0, dt], [-0.4 * dt, 1.0 - 0.1 * dt]]
    B = [[0.0], [dt]]
    C = [[1.0, 0.0], [1.0, 0.5]]
    D = [[0.0], [0.2]]
    Q = [[1e-6, 2e-7], [2e-7, 4e-5]]
    R = [[1e-3, 1e-4], [1e-4, 5e-3]]
    blocks = {
        "u": {"type": "Sine", "amplitude": 2.0, "frequency": 3.0, "sample_time": dt},
        "za": {"type": "Sine", "amplitude": 0.5, "frequency": 1.1, "sample_time": dt},
        "zb": {"type": "Step", "time": 0.8, "initial": 0.1, "final": -0.3, "sample_time": dt},
        "zm": {"type": "Mux", "inputs": 2},
        "noise": {"type": "RandomNumber", "mean": [0.0, 0.0], "variance": [1e-3, 5e-3], "seed": 3,
                  "sample_time": dt},
        "z": {"type": "Sum", "signs": "++"},
        "kf": {"type": "KalmanFilter", "A": A, "B": B, "C": C, "D": D, "Q": Q, "R": R, "x0": [0.3, -1.0],
               "P0": [[2.0, 0.1], [0.1, 3.0]], "sample_time": dt},
        "kf1": {"type": "KalmanFilter", "A": A, "C": [[1.0, 0.0]], "Q": Q, "R": 2e-3, "sample_time": dt},
    }
    wires = ["za.out -> zm.in1", "zb.out -> zm.in2", "zm.out -> z.in1", "noise.out -> z.in2",
             "z.out -> kf.z", "u.out -> kf.u", "za.out -> kf1.z"]
    res = _run(blocks, wires, ["z.out", "u.out", "za.out", "kf.x", "kf.y", "kf.cov", "kf1.x", "kf1.y",
                               "kf1.cov"], stop=2.0, step=dt)
    M = {k: np.array(v, dtype=float) for k, v in dict(A=A, B=B, C=C, D=D, Q=Q, R=R).items()}
    u = res["u.out"].reshape(-1, 1)
    xs, ys, covs = kalman_filter_reference(M["A"], M["B"], M["C"], M["D"], M["Q"], M["R"], [0.3, -1.0],
                                           [[2.0, 0.1], [0.1, 3.0]], res["z.out"], u)
    _close(res["kf.x"], xs, what="x")
    _close(res["kf.y"], ys, what="y")
    _close(res["kf.cov"], covs, what="cov")
    nu = np.zeros((len(u), 0))
    xs, ys, covs = kalman_filter_reference(M["A"], np.zeros((2, 0)), np.array([[1.0, 0.0]]), np.zeros((1, 0)),
                                           M["Q"], np.array([[2e-3]]), [0.0, 0.0], np.eye(2),
                                           res["za.out"].reshape(-1, 1), nu)
    _close(res["kf1.x"], xs, what="x (no input)")
    _close(res["kf1.y"], ys[:, 0], what="y (no input)")
    _close(res["kf1.cov"], covs, what="cov (no input)")


# ============================================================================ complementary filters

def complementary_reference(rate, angle, a, ts, initial=0.0):
    """angle[k] = a (angle[k-1] + rate[k] Ts) + (1 - a) angle_acc[k] (reference model section 7)."""
    y = np.empty(len(rate))
    prev = initial
    for k in range(len(rate)):
        prev = a * (prev + rate[k] * ts) + (1.0 - a) * angle[k]
        y[k] = prev
    return y


def accel_angles_reference(a):
    """theta_acc = -asin(ax/|a|), phi_acc = asin(ay/(|a| cos theta_acc)) (section 7)."""
    na = np.linalg.norm(a)
    theta = -math.asin(a[0] / na)
    phi = math.asin(a[1] / (na * math.cos(theta)))
    return phi, theta


def complementary_imu_reference(gyro, accel, a, ts, initial, euler_rates):
    phi, theta = initial
    out = np.empty((len(gyro), 2))
    for k in range(len(gyro)):
        p, q, r = gyro[k]
        if euler_rates:       # Euler-angle rates at the previous estimate
            dphi = p + (q * math.sin(phi) + r * math.cos(phi)) * math.tan(theta)
            dtheta = q * math.cos(phi) - r * math.sin(phi)
        else:
            dphi, dtheta = p, q
        phi_a, theta_a = accel_angles_reference(accel[k])
        phi = a * (phi + dphi * ts) + (1.0 - a) * phi_a
        theta = a * (theta + dtheta * ts) + (1.0 - a) * theta_a
        out[k] = phi, theta
    return out


IMU_SOURCES = {
    # gyro: body rates that tilt the frame to about +-0.8 rad (tan theta matters), with noise
    "p": {"type": "Sine", "amplitude": 0.8, "frequency": 2.1, "sample_time": T350},
    "q": {"type": "Sine", "amplitude": 1.0, "frequency": 1.3, "phase": 0.5, "sample_time": T350},
    "r": {"type": "Sine", "amplitude": 0.5, "frequency": 0.7, "bias": 0.1, "sample_time": T350},
    "gm": {"type": "Mux", "inputs": 3},
    "gn": {"type": "RandomNumber", "mean": [0.0, 0.0, 0.0], "variance": [0.01, 0.01, 0.01], "seed": 21,
           "sample_time": T350},
    "gyro": {"type": "Sum", "signs": "++"},
    # accel: specific force of a tilting, vibrating frame (z up, about g), noise, and a burst on ax
    "ax": {"type": "Sine", "amplitude": 3.0, "frequency": 1.1, "sample_time": T350},
    "ay": {"type": "Sine", "amplitude": 2.0, "frequency": 0.9, "phase": 1.0, "sample_time": T350},
    "az": {"type": "Sine", "amplitude": 1.5, "frequency": 4.0, "bias": G, "sample_time": T350},
    "burst": {"type": "Pulse", "amplitude": 15.0, "period": 100.0, "duty": 0.4, "delay": 2.0, "sample_time": T350},
    "axb": {"type": "Sum", "signs": "++"},
    "am": {"type": "Mux", "inputs": 3},
    "an": {"type": "RandomNumber", "mean": [0.0, 0.0, 0.0], "variance": [0.3, 0.3, 0.3], "seed": 22,
           "sample_time": T350},
    "araw": {"type": "Sum", "signs": "++"},
    # a gap of 0.1 s from 4.0 s on where the accelerometer reads exactly zero (no direction: no update)
    "gap_on": {"type": "Step", "time": 4.0, "initial": 1.0, "final": 0.0, "sample_time": T350},
    "gap_off": {"type": "Step", "time": 4.1, "initial": 0.0, "final": 1.0, "sample_time": T350},
    "gate": {"type": "Sum", "signs": "++"},
    "accel": {"type": "Product", "ops": "**"},
}
IMU_WIRES = ["p.out -> gm.in1", "q.out -> gm.in2", "r.out -> gm.in3", "gm.out -> gyro.in1", "gn.out -> gyro.in2",
             "ax.out -> axb.in1", "burst.out -> axb.in2", "axb.out -> am.in1", "ay.out -> am.in2",
             "az.out -> am.in3", "am.out -> araw.in1", "an.out -> araw.in2", "gap_on.out -> gate.in1",
             "gap_off.out -> gate.in2", "araw.out -> accel.in1", "gate.out -> accel.in2"]


def test_complementary_filters_match_their_recursions():
    blocks = {"rate": {"type": "Sine", "amplitude": 1.0, "frequency": 5.0, "sample_time": T350},
              "angle": {"type": "Sine", "amplitude": 0.3, "frequency": 1.0, "bias": 0.05, "sample_time": T350},
              "cf_default": {"type": "ComplementaryFilter", "sample_time": T350},
              "cf_a": {"type": "ComplementaryFilter", "a": 0.5, "initial": 0.4, "sample_time": T350},
              "cf_tau": {"type": "ComplementaryFilter", "tau": 1.0, "initial": -0.2, "sample_time": T350}}
    wires = [f"{s}.out -> {c}.{s}" for s in ("rate", "angle") for c in ("cf_default", "cf_a", "cf_tau")]
    blocks.update(IMU_SOURCES)
    wires += IMU_WIRES
    # (the IMU filters read an accelerometer without the zero gap: the angles' formula has no direction there)
    blocks["imu_acc"] = {"type": "Sum", "signs": "+"}
    wires.append("araw.out -> imu_acc.in1")
    imus = {"imu_default": {}, "imu_tau": {"tau": 1.0, "initial": [0.1, -0.2]},
            "imu_team37": {"a": 0.92, "euler_rates": False}, "imu_fast": {"a": 0.6, "initial": [-0.3, 0.4]}}
    for name, params in imus.items():
        blocks[name] = {"type": "ComplementaryFilterIMU", **params, "sample_time": T350}
        wires += [f"gyro.out -> {name}.gyro", f"imu_acc.out -> {name}.accel"]
    log = ["rate.out", "angle.out", "gyro.out", "imu_acc.out"] + [f"{c}.out" for c in ("cf_default", "cf_a", "cf_tau")]
    log += [f"{n}.{p}" for n in imus for p in ("roll", "pitch")]
    res = _run(blocks, wires, log, stop=3.0)
    rate, angle = res["rate.out"], res["angle.out"]
    _close(res["cf_default.out"], complementary_reference(rate, angle, 0.92, TS), what="a = 0.92")
    _close(res["cf_a.out"], complementary_reference(rate, angle, 0.5, TS, 0.4), what="a = 0.5")
    _close(res["cf_tau.out"], complementary_reference(rate, angle, 1.0 / (1.0 + TS), TS, -0.2), what="tau 1 s")
    gyro, accel = res["gyro.out"], res["imu_acc.out"]
    for name, params in imus.items():
        a = params.get("a", 0.92) if "tau" not in params else params["tau"] / (params["tau"] + TS)
        want = complementary_imu_reference(gyro, accel, a, TS, params.get("initial", [0.0, 0.0]),
                                           params.get("euler_rates", True))
        _close(res[f"{name}.roll"], want[:, 0], what=f"{name} roll")
        _close(res[f"{name}.pitch"], want[:, 1], what=f"{name} pitch")
    # the Euler-rate kinematics matter here: Team37's p, q integration differs at these tilts
    assert np.max(np.abs(res["imu_team37.pitch"] -
                         complementary_imu_reference(gyro, accel, 0.92, TS, [0, 0], True)[:, 1])) > 1e-3


# ============================================================================ attitude EKF

def ekf_reference(gyro, accel, ts, gyro_noise=0.01, accel_noise=0.5, q_extra=1e-7, r_max=25.0, adapt_rate=0.01,
                  mag_gain=1.0, g=G, initial=(0.0, 0.0), P0=(1.0, 1.0)):
    """A textbook EKF on x = [phi, theta] (reference model section 7; the block's docstring for Qk and R):

    predict  x = x + Ts f(x, w), f = [p + (q sin phi + r cos phi) tan theta, q cos phi - r sin phi],
             P = F P F' + Qk, F = I + Ts df/dx at the prior estimate,
             Qk = (gyro_noise Ts)^2 diag(1 + tan^2 theta, 1) + q_extra I;
    update   z = g a / |a| against h = g [-sin theta, cos theta sin phi, cos theta cos phi], H = dh/dx at the
             predicted x, R = r I3 (Sage-Husa: r = clip((1 - l) r + l (|z - h|^2 - tr(H P H')) / 2),
             m = (1 - l) m + l (|a| - g)^2, R = min(r + mag_gain max(m - r, 0), r_max)),
             K = P H' (H P H' + R)^-1, x = x + K (z - h), P = (I - K H) P (in Joseph form).
    Returns roll, pitch, [P00, P11], disturbance = 100 R / r_max, and counts of the branches taken."""
    rmin = accel_noise ** 2
    x = np.array(initial, dtype=float)
    P = np.diag(np.array(P0, dtype=float))
    r = m = rmin
    n = len(gyro)
    out = {"roll": np.empty(n), "pitch": np.empty(n), "cov": np.empty((n, 2)), "disturbance": np.empty(n)}
    seen = {"r at min": 0, "r at max": 0, "R at max": 0, "magnitude inflates": 0, "no update": 0}
    for k in range(n):
        phi, th = x
        p, q, rr = gyro[k]
        f = np.array([p + (q * math.sin(phi) + rr * math.cos(phi)) * math.tan(th),
                      q * math.cos(phi) - rr * math.sin(phi)])
        dfdx = np.array([[(q * math.cos(phi) - rr * math.sin(phi)) * math.tan(th),
                          (q * math.sin(phi) + rr * math.cos(phi)) / math.cos(th) ** 2],
                         [-q * math.sin(phi) - rr * math.cos(phi), 0.0]])
        F = np.eye(2) + ts * dfdx
        Qk = (gyro_noise * ts) ** 2 * np.diag([1.0 + math.tan(th) ** 2, 1.0]) + q_extra * np.eye(2)
        x = x + ts * f
        P = F @ P @ F.T + Qk
        a = np.asarray(accel[k], dtype=float)
        na = float(np.linalg.norm(a))
        if na > 1e-9 * g:
            phi, th = x
            z = g * a / na
            h = g * np.array([-math.sin(th), math.cos(th) * math.sin(phi), math.cos(th) * math.cos(phi)])
            H = g * np.array([[0.0, -math.cos(th)],
                              [math.cos(th) * math.cos(phi), -math.sin(th) * math.sin(phi)],
                              [-math.cos(th) * math.sin(phi), -math.sin(th) * math.cos(phi)]])
            nu = z - h
            if adapt_rate > 0:
                r = (1 - adapt_rate) * r + adapt_rate * 0.5 * (nu @ nu - np.trace(H @ P @ H.T))
                seen["r at min"] += r < rmin
                seen["r at max"] += r > r_max
                r = min(max(r, rmin), r_max)
                m = (1 - adapt_rate) * m + adapt_rate * (na - g) ** 2
            seen["magnitude inflates"] += m > r and mag_gain > 0
            R = min(r + mag_gain * max(m - r, 0.0), r_max)
            S = H @ P @ H.T + R * np.eye(3)
            K = P @ H.T @ np.linalg.inv(S)
            x = x + K @ nu
            IKH = np.eye(2) - K @ H
            P = IKH @ P @ IKH.T + R * (K @ K.T)        # Joseph form of (I - K H) P
        else:
            seen["no update"] += 1
            R = min(r + mag_gain * max(m - r, 0.0), r_max)
        seen["R at max"] += R == r_max
        out["roll"][k], out["pitch"][k] = x
        out["cov"][k] = P[0, 0], P[1, 1]
        out["disturbance"][k] = 100.0 * R / r_max
    return out, seen


#: the EKF diagram runs once, inside the first test that needs it, so that tests/conftest.py's autouse fixture
#: (function-scoped) has patched the engine: interpreted and repeated compiled, bit for bit (a module-scoped
#: fixture would run before it, in the default tier only)
_RUNS: dict = {}

EKF_CASES = {
    "ekf_defaults": {},
    "ekf_adaptive": {"accel_noise": 0.3, "r_max": 4.0, "adapt_rate": 0.05, "gyro_noise": 0.02, "q_extra": 1e-6,
                     "initial": [0.2, -0.3], "P0": [0.5, 2.0]},
    "ekf_no_magnitude": {"accel_noise": 0.3, "r_max": 4.0, "adapt_rate": 0.05, "mag_gain": 0.0},
    "ekf_fixed_R": {"accel_noise": 0.7, "adapt_rate": 0.0, "r_max": 1.0},
    "ekf_low_g": {"g": 9.0, "accel_noise": 0.2, "r_max": 2.0, "adapt_rate": 0.02, "mag_gain": 3.0},
    "ekf_high_floor": {"accel_noise": 1.6, "r_max": 9.0, "adapt_rate": 0.03},
}


@pytest.fixture
def ekf_run():
    if "ekf_run" in _RUNS:
        return _RUNS["ekf_run"]
    blocks = dict(IMU_SOURCES)
    wires = list(IMU_WIRES)
    for name, params in EKF_CASES.items():
        blocks[name] = {"type": "AttitudeEKF", **params, "sample_time": T350}
        wires += [f"gyro.out -> {name}.gyro", f"accel.out -> {name}.accel"]
    log = ["gyro.out", "accel.out"] + [f"{n}.{p}" for n in EKF_CASES for p in ("roll", "pitch", "cov",
                                                                                 "disturbance")]
    _RUNS["ekf_run"] = _run(blocks, wires, log, stop=6.0)
    return _RUNS["ekf_run"]


@pytest.mark.parametrize("name", list(EKF_CASES))
def test_attitude_ekf_matches_the_textbook_ekf(ekf_run, name):
    want, seen = ekf_reference(ekf_run["gyro.out"], ekf_run["accel.out"], TS, **EKF_CASES[name])
    _close(ekf_run[f"{name}.roll"], want["roll"], what="roll")
    _close(ekf_run[f"{name}.pitch"], want["pitch"], what="pitch")
    _close(ekf_run[f"{name}.cov"], want["cov"], rtol=1e-12, atol=0, what="covariance")
    _close(ekf_run[f"{name}.disturbance"], want["disturbance"], what="disturbance")
    # the scripted input took every branch: the zero gap skipped the update, pitch went past 0.5 rad
    assert seen["no update"] == 35, seen
    assert np.max(np.abs(want["pitch"])) > 0.5 and np.max(np.abs(want["roll"])) > 0.5
    adaptive = EKF_CASES[name].get("adapt_rate", 0.01) > 0
    if adaptive:                 # R clipped at both ends, and inflated by the magnitude (the burst on ax)
        assert seen["r at min"] >= (50 if name == "ekf_high_floor" else 1), seen
        assert seen["r at max"] > 100 and seen["R at max"] > 100, seen
        assert (seen["magnitude inflates"] > 100) == (EKF_CASES[name].get("mag_gain", 1.0) > 0), seen
    else:
        assert seen == {"r at min": 0, "r at max": 0, "R at max": 0, "magnitude inflates": 0, "no update": 35}
        np.testing.assert_array_equal(ekf_run[f"{name}.disturbance"], 100 * 0.7 ** 2 / 1.0)
