"""Estimator behaviours that the mutation run of blocks/control/estimation.py (bench/mutation.py,
docs/testing.md) found untested. Each expected value is worked out by hand in the test or computed here from the
equations in numpy, never read from the blocks themselves."""
from __future__ import annotations

import math

import numpy as np
import pytest

from quadflow.blocks.core.errors import ParameterError
from quadflow.blocks.control.estimation import (AttitudeEKF, ComplementaryFilter, ComplementaryFilterIMU, KalmanAngle,
                                                KalmanFilter)
from test_estimation import TS, run  # noqa: E402  (drives a discrete block as the engine does)


# ------------------------------------------------------------------------- covariance parameters (_psd)

def test_a_covariance_of_unit_entries_is_checked_to_1e_12_absolute():
    """The symmetry and semi-definiteness tolerances are 1e-12 times the larger of 1 and the largest entry: for
    entries of at most 1 that is 1e-12 absolute. An asymmetry of 1.5e-12 is refused, 0.5e-12 and 1e-12 (the
    bound itself) accepted; a smallest eigenvalue of -1.5e-12 refused, of exactly -1e-12 accepted; the same
    for entries of 1e-6."""
    with pytest.raises(ParameterError, match="symmetric"):
        KalmanAngle(Q=[[1.0, 1.5e-12, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    KalmanAngle(Q=[[1.0, 0.5e-12, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    KalmanAngle(Q=[[1.0, 1e-12, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])       # the bound itself
    with pytest.raises(ParameterError, match="semi-definite"):
        KalmanAngle(Q=[1e-6, 1e-2, -1.5e-12])
    KalmanAngle(Q=[1e-6, 1e-2, -1e-12])          # eigvalsh of a diagonal matrix is its diagonal, exactly
    # small entries are held to the same 1e-12, not to 1e-12 of their size
    KalmanAngle(Q=[[1e-6, 0.5e-12, 0.0], [0.0, 1e-6, 0.0], [0.0, 0.0, 1e-6]])
    KalmanAngle(Q=[1e-6, 1e-2, -0.5e-12])


def test_a_large_covariance_is_checked_relative_to_its_largest_entry():
    """With a largest entry of 1e6 the tolerance is 1e-6: an asymmetry of 5e-7 passes, 2e-6 does not; a
    smallest eigenvalue of -1e-7 passes, -2e-6 does not."""
    KalmanAngle(Q=[[1e6, 5e-7, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    with pytest.raises(ParameterError, match="symmetric"):
        KalmanAngle(Q=[[1e6, 2e-6, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    KalmanAngle(Q=[1e6, 1.0, -1e-7])
    with pytest.raises(ParameterError, match="semi-definite"):
        KalmanAngle(Q=[1e6, 1.0, -2e-6])


# ------------------------------------------------------------------------- the general KalmanFilter

def test_the_measurement_port_is_scalar_for_one_row_of_c_and_a_vector_otherwise():
    """The docstring's interface: z is a scalar when C has one row, a p-vector for p rows; u likewise by B's
    columns."""
    one = KalmanFilter(A=[[1.0, 0.1], [0.0, 1.0]], C=[[1.0, 0.0]], Q=[1e-3, 1e-3], R=[0.1])
    assert one.inputs[0].name == "z" and one.inputs[0].shape == ()
    assert one.outputs[1].shape == ()
    two = KalmanFilter(A=[[1.0, 0.1], [0.0, 1.0]], C=[[1.0, 0.0], [0.0, 1.0]], Q=[1e-3, 1e-3], R=[0.1, 0.2])
    assert two.inputs[0].shape == (2,) and two.outputs[1].shape == (2,)
    ctl = KalmanFilter(A=[[1.0]], B=[[0.5]], C=[[1.0]], Q=[1e-3], R=[0.1])
    assert [p.name for p in ctl.inputs] == ["z", "u"] and ctl.inputs[1].shape == ()
    ctl2 = KalmanFilter(A=[[1.0]], B=[[0.5, 0.25]], C=[[1.0]], Q=[1e-3], R=[0.1])
    assert ctl2.inputs[1].shape == (2,)


def test_the_control_input_is_feedthrough_only_with_a_nonzero_d():
    """y = C x[k|k] + D u[k] reads u[k] at once only through D (x[k|k] uses u[k-1]): without D, or with D = 0,
    u is not feedthrough, so u may be computed from the filter's own outputs (an LQG loop) without an
    algebraic loop."""
    for d in ({}, {"D": [[0.0]]}):
        kf = KalmanFilter(A=[[1.0]], B=[[0.5]], C=[[1.0]], Q=[1e-3], R=[0.1], **d)
        assert kf.inputs[1].feedthrough is False
    assert KalmanFilter(A=[[1.0]], B=[[0.5]], C=[[1.0]], D=[[1.0]], Q=[1e-3], R=[0.1]).inputs[1].feedthrough is True
    # a zero D without a control input is no feedthrough at all: accepted, and there is no u
    kf = KalmanFilter(A=[[1.0]], C=[[1.0]], D=[[0.0]], Q=[1e-3], R=[0.1])
    assert [p.name for p in kf.inputs] == ["z"]
    assert run(kf, [2.0])[0][1] == pytest.approx(2.0 * 1.0 / 1.1, rel=1e-14)     # K = P0/(P0 + R) = 1/1.1
    assert KalmanFilter(A=[[1.0]], B=[[0.5]], C=[[1.0]], D=[[2.0]], Q=[1e-3], R=[0.1]).inputs[1].feedthrough is True


def test_a_singular_innovation_covariance_is_a_simulation_error():
    """P0 = 0, Q = 0 and R = 0: C P C' + R = 0 at the first sample, which has no inverse."""
    from quadflow.blocks.core.errors import SimulationError
    kf = KalmanFilter(A=[[1.0]], C=[[1.0]], Q=[0.0], R=[0.0], P0=[0.0])
    with pytest.raises(SimulationError, match="singular"):
        run(kf, [1.0])


# ------------------------------------------------------------------------- accelerometer angles

def test_a_specific_force_along_x_only_is_pitch_minus_90_deg_and_roll_zero():
    """ax = |a|, ay = az = 0: theta = -asin(ax/|a|) = -pi/2, and phi, asin(ay/(|a| cos theta)), is 0/0 there;
    the module defines it as 0. ax = -|a| is theta = +pi/2."""
    from quadflow.blocks.control.estimation import accel_angles
    assert accel_angles(9.81, 0.0, 0.0) == (0.0, -math.pi / 2)
    assert accel_angles(-2.0, 0.0, 0.0) == (0.0, math.pi / 2)
    assert accel_angles(0.0, 0.0, 0.0) == (0.0, 0.0)          # no reading: no direction, level by definition


def test_the_accelerometer_angles_of_a_reading_of_unit_length():
    """A sensor reading in g: |a| = 1 exactly (0.6^2 + 0.8^2 = 1 in doubles too). Pitch -asin(0.6) for a = [0.6,
    0, 0.8]; roll asin(0.6) for [0, 0.6, 0.8] (|a| cos theta = 1)."""
    from quadflow.blocks.control.estimation import accel_angles
    assert accel_angles(0.6, 0.0, 0.8) == pytest.approx((0.0, -math.asin(0.6)), rel=1e-15, abs=1e-300)
    assert accel_angles(0.0, 0.6, 0.8) == pytest.approx((math.asin(0.6), 0.0), rel=1e-15, abs=1e-300)
    imu = ComplementaryFilterIMU(a=0.0, sample_time=TS)     # a = 0: the accelerometer angles alone
    (roll, pitch), = run(imu, [np.zeros(3)], [np.array([9.81, 0.0, 0.0])])
    assert (roll, pitch) == (0.0, -math.pi / 2)


# ------------------------------------------------------------------------- the attitude EKF

@pytest.mark.parametrize("accel", [[0.0, 0.0, 0.0], [0.0, 3e-9, 4e-9], [0.0, 0.0, 1e-9 * 9.81]],
                         ids=["zero", "below", "at_the_bound"])
def test_the_ekf_without_an_accelerometer_reading_predicts_only(accel):
    """|a| <= 1e-9 g (no direction: 0, 5e-9, exactly 1e-9 g) skips the update. From the defaults (P0 = I, R =
    rmin = accel_noise^2 = 0.25, the smoothed (|a| - g)^2 = rmin too) at rest: the angles stay 0, P00 = P11 =
    1 + (gyro_noise Ts)^2 + q_extra (F = I at rest), and the disturbance is 100 R / r_max = 100 * 0.25 / 25 =
    1 % (no excess of (|a| - g)^2 over R)."""
    ekf = AttitudeEKF(sample_time=TS)
    roll, pitch, cov, dist = run(ekf, [np.zeros(3)], [np.array(accel)])[0]
    assert (roll, pitch) == (0.0, 0.0)
    want = 1.0 + (0.01 * TS) ** 2 + 1e-7
    np.testing.assert_allclose(cov, [want, want], rtol=1e-15)
    assert dist == pytest.approx(1.0, rel=1e-14)


def test_the_ekf_updates_from_a_reading_just_above_1e_9_g():
    """|a| = 1.01e-9 g, level: the direction [0, 0, 1] agrees with the model at rest (the angles stay 0), and
    the update shrinks the predicted variances (information form: P+ = P / (1 + P g^2 / R) per axis at rest,
    where H'H = g^2 I): P = 1 + (0.01 Ts)^2 + 1e-7 before, P / (1 + 9.81^2 P / 0.25) after."""
    ekf = AttitudeEKF(sample_time=TS, adapt_rate=0.0)      # R stays at its floor 0.25
    roll, pitch, cov, _ = run(ekf, [np.zeros(3)], [np.array([0.0, 0.0, 1.01e-9 * 9.81])])[0]
    assert (roll, pitch) == (0.0, 0.0)
    p = 1.0 + (0.01 * TS) ** 2 + 1e-7
    np.testing.assert_allclose(cov, [p / (1 + 9.81 ** 2 * p / 0.25)] * 2, rtol=1e-12)


@pytest.mark.parametrize("cls", [KalmanAngle, KalmanFilter, ComplementaryFilter, ComplementaryFilterIMU, AttitudeEKF])
def test_every_numeric_default_is_inside_its_declared_bounds(cls):
    """A default is a value the user could have given: within the parameter's own minimum (exclusive where
    declared) and maximum, e.g. a positive accelerometer noise standard deviation."""
    checked = 0
    for p in cls.params:
        if isinstance(p.default, (int, float)) and not isinstance(p.default, bool):
            if p.minimum is not None:
                assert p.default > p.minimum if p.exclusive_minimum else p.default >= p.minimum, p.name
            if p.maximum is not None:
                assert p.default <= p.maximum, p.name
            checked += 1
    assert checked or cls in (KalmanFilter, ComplementaryFilter, ComplementaryFilterIMU)


def test_the_ekf_defaults_are_the_documented_ones():
    """The reference model's EKF: gyro noise 0.01 rad/s, accelerometer noise 0.5 m/s^2 (R floor 0.25),
    q_extra 1e-7, r_max 25, forgetting factor 0.01, mag_gain 1, g = 9.81, P0 = [1, 1]."""
    ekf = AttitudeEKF()
    assert (ekf.gyro_noise, ekf.accel_noise, ekf.q_extra, ekf.r_max, ekf.adapt_rate, ekf.mag_gain, ekf.g) == \
        (0.01, 0.5, 1e-7, 25.0, 0.01, 1.0, 9.81)
    assert list(ekf.initial) == [0.0, 0.0] and list(ekf.P0) == [1.0, 1.0]


def test_the_imu_filter_integrates_euler_rates_by_default():
    """a = 1 (the gyro alone), one sample from roll 0.4, pitch 0.3 with gyro [p, q, r] = [0.1, 0.2, 0.3]:
    by default the Euler-angle rates phi' = p + (q sin phi + r cos phi) tan theta, theta' = q cos phi - r sin
    phi; with euler_rates false, p and q."""
    phi, theta, ts = 0.4, 0.3, 0.01
    p, q, r = 0.1, 0.2, 0.3
    gyro, accel = [np.array([p, q, r])], [np.array([0.0, 0.0, 9.81])]
    (roll, pitch), = run(ComplementaryFilterIMU(a=1.0, initial=[phi, theta], sample_time=ts), gyro, accel, ts=ts)
    assert roll == pytest.approx(phi + ts * (p + (q * math.sin(phi) + r * math.cos(phi)) * math.tan(theta)),
                                 rel=1e-14)
    assert pitch == pytest.approx(theta + ts * (q * math.cos(phi) - r * math.sin(phi)), rel=1e-14)
    (roll, pitch), = run(ComplementaryFilterIMU(a=1.0, initial=[phi, theta], sample_time=ts, euler_rates=False),
                         gyro, accel, ts=ts)
    assert (roll, pitch) == pytest.approx((phi + ts * p, theta + ts * q), rel=1e-14)


def test_the_ekf_keeps_the_inflated_r_while_the_accelerometer_is_silent():
    """Level and at rest, one sample reading |a| = g + 5 straight up (the direction agrees with the model:
    no innovation, so the Sage-Husa estimate falls below the floor and stays at rmin = 0.25), then one reading
    0 (predict only). The smoothed (|a| - g)^2 is (1 - 0.01) 0.25 + 0.01 * 25 = 0.4975 after the first sample
    and unchanged by the second; R = rmin + mag_gain (0.4975 - rmin) = 0.4975 both times: a disturbance of
    100 * 0.4975 / 25 = 1.99 %."""
    ekf = AttitudeEKF(sample_time=TS)
    outs = run(ekf, [np.zeros(3)] * 2, [np.array([0.0, 0.0, 9.81 + 5.0]), np.zeros(3)])
    assert [o[3] for o in outs] == pytest.approx([1.99, 1.99], rel=1e-12)


def test_the_attitude_estimators_run_in_the_compiled_tier():
    """Their kernels and accel_angles, which they call, translate to C: engine compiled runs them (no fallback
    to the interpreted tier). A static tilt of roll 0.3, pitch -0.2 read by the accelerometer alone (a = 0)
    is those angles."""
    from quadflow import simulate
    from quadflow.runner.compiled import ccompile
    if ccompile.find_compiler() is None:
        pytest.skip("no C compiler")
    phi, theta = 0.3, -0.2
    f = [-9.81 * math.sin(theta), 9.81 * math.cos(theta) * math.sin(phi), 9.81 * math.cos(theta) * math.cos(phi)]
    res = simulate({"diagram": "attitude_compiled", "solver": {"method": "rk4", "step": "1/350", "stop": 0.1},
                    "blocks": {"gyro": {"type": "Constant", "value": [0.0, 0.0, 0.0]},
                               "acc": {"type": "Constant", "value": f},
                               "cf": {"type": "ComplementaryFilterIMU", "a": 0.0, "sample_time": "1/350"},
                               "ekf": {"type": "AttitudeEKF", "sample_time": "1/350"}},
                    "connections": ["gyro.out -> cf.gyro", "acc.out -> cf.accel", "gyro.out -> ekf.gyro",
                                    "acc.out -> ekf.accel"],
                    "log": ["cf.roll", "cf.pitch", "ekf.roll"]}, engine="compiled")
    assert res.status == "completed"
    np.testing.assert_allclose(res["cf.roll"], phi, rtol=1e-14)
    np.testing.assert_allclose(res["cf.pitch"], theta, rtol=1e-14)
    assert np.all(np.isfinite(res["ekf.roll"]))


@pytest.mark.parametrize("kind", ["ComplementaryFilter", "ComplementaryFilterIMU", "KalmanAngle", "KalmanFilter",
                                  "AttitudeEKF"])
def test_the_discrete_estimators_take_the_fixed_step_when_no_sample_time_is_given(kind):
    """Discrete blocks: without a sample_time, fed by constants, they run at the fixed solver step T = 0.01.
    The complementary filters at a = 0.5, rate 1, accelerometer angle 0: angle[k] = 0.5 (angle[k-1] + 0.01) =
    0.005, 0.0075, 0.00875. KalmanAngle with R = 0 passes its input through; KalmanFilter estimating a
    constant from z = 1 with R = 1 and the prior N(0, 1) gives the posterior mean (k + 1)/(k + 2); the EKF at
    rest on a level accelerometer stays level."""
    from quadflow import simulate
    want = [0.005, 0.0075, 0.00875]
    if kind == "KalmanFilter":      # x' = x, z = x + v, Q = 0, R = 1, prior N(0, 1), z = 1: the mean (k+1)/(k+2)
        blocks = {"z": {"type": "Constant", "value": 1.0},
                  "f": {"type": kind, "A": [[1.0]], "C": [[1.0]], "Q": [0.0], "R": [1.0]}}
        wires, out, want = ["z.out -> f.z"], "f.y", [1 / 2, 2 / 3, 3 / 4]
    elif kind == "KalmanAngle":
        blocks = {"z": {"type": "Constant", "value": 0.3}, "f": {"type": kind, "R": 0.0}}
        wires, out, want = ["z.out -> f.in"], "f.out", [0.3] * 3
    elif kind == "AttitudeEKF":
        blocks = {"rate": {"type": "Constant", "value": [0.0, 0.0, 0.0]},
                  "acc": {"type": "Constant", "value": [0.0, 0.0, 9.81]}, "f": {"type": kind}}
        wires, out, want = ["rate.out -> f.gyro", "acc.out -> f.accel"], "f.roll", [0.0] * 3
    elif kind == "ComplementaryFilter":
        blocks = {"rate": {"type": "Constant", "value": 1.0}, "acc": {"type": "Constant", "value": 0.0},
                  "f": {"type": kind, "a": 0.5}}
        wires, out = ["rate.out -> f.rate", "acc.out -> f.angle"], "f.out"
    else:       # roll rate 1 at level (the Euler rate is p), the accelerometer level
        blocks = {"rate": {"type": "Constant", "value": [1.0, 0.0, 0.0]},
                  "acc": {"type": "Constant", "value": [0.0, 0.0, 9.81]}, "f": {"type": kind, "a": 0.5}}
        wires, out = ["rate.out -> f.gyro", "acc.out -> f.accel"], "f.roll"
    res = simulate({"diagram": "cf_step", "solver": {"method": "rk4", "step": 0.01, "stop": 0.02},
                    "blocks": blocks, "connections": wires, "log": [out]})
    np.testing.assert_allclose(res.time, [0.0, 0.01, 0.02], atol=1e-15)
    np.testing.assert_allclose(res[out], want, rtol=1e-13)


def test_the_ekf_accepts_any_positive_gravity():
    """g in the accelerometer's units: g = 1 for a sensor that reads in g (the noise then in g too); g must be
    positive."""
    ekf = AttitudeEKF(g=1.0, accel_noise=0.05, r_max=0.25, sample_time=TS)
    phi = 0.2
    roll, pitch, _, _ = run(ekf, [np.zeros(3)] * 400, [np.array([0.0, math.sin(phi), math.cos(phi)])] * 400)[-1]
    assert roll == pytest.approx(phi, abs=1e-3) and pitch == pytest.approx(0.0, abs=1e-12)   # converging
    AttitudeEKF(g=0.5)
    for g in (0.0, -9.81):
        with pytest.raises(ParameterError, match="'g'"):
            AttitudeEKF(g=g)


@pytest.mark.parametrize("kw", [{"adapt_rate": -0.1}, {"mag_gain": -0.5}])
def test_the_ekf_refuses_negative_rates_and_gains(kw):
    """A forgetting factor is in [0, 1] and an inflation gain is not negative."""
    with pytest.raises(ParameterError, match=list(kw)[0]):
        AttitudeEKF(**kw)


def test_the_ekf_starts_from_each_of_its_initial_variances():
    """P0 = [2, 0.5], accelerometer silent (predict only), at rest: P00 = 2 + (0.01 Ts)^2 + 1e-7 and
    P11 = 0.5 + (0.01 Ts)^2 + 1e-7 (F = I, Qk = (gyro_noise Ts)^2 diag(1 + tan^2 0, 1) + q_extra I)."""
    ekf = AttitudeEKF(P0=[2.0, 0.5], sample_time=TS)
    _, _, cov, _ = run(ekf, [np.zeros(3)], [np.zeros(3)])[0]
    extra = (0.01 * TS) ** 2 + 1e-7
    np.testing.assert_allclose(cov, [2.0 + extra, 0.5 + extra], rtol=1e-15)


def test_the_ekf_takes_r_max_equal_to_its_floor():
    """r_max = accel_noise^2: R is pinned at 0.25, its floor and its ceiling, so the disturbance (100 R /
    r_max) is 100 % whatever the accelerometer reads."""
    ekf = AttitudeEKF(accel_noise=0.5, r_max=0.25, sample_time=TS)
    outs = run(ekf, [np.zeros(3)] * 3, [np.array([0.0, 0.0, 9.81]), np.array([0.0, 1.0, 12.0]), np.zeros(3)])
    assert [o[3] for o in outs] == pytest.approx([100.0] * 3, rel=1e-15)
    with pytest.raises(ParameterError, match="r_max"):
        AttitudeEKF(accel_noise=0.5, r_max=0.2499)


def test_the_kf_box_gain_is_the_next_samples_kalman_gain():
    """KalmanAngle.gain = P- C' / (C P- C' + R) with P- = A P A' + Q from the current posterior P, checked
    against a numpy Kalman recursion of the paper's model with a full Q (off-diagonal terms in every entry)."""
    dt, R = 0.01, 1e-3
    Q = np.array([[2e-6, 1e-7, -5e-8], [1e-7, 5e-3, 1e-6], [-5e-8, 1e-6, 3e-6]])
    P0 = np.array([[10.0, 1.0, 0.5], [1.0, 5.0, 0.5], [0.5, 0.5, 2.0]])
    A = np.array([[1.0, dt, -dt], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    C = np.array([[1.0, 0.0, 0.0]])
    z = [0.1, 0.05, -0.02, 0.08]
    blk = KalmanAngle(Q=Q.tolist(), R=R, P0=P0.tolist(), sample_time=dt)
    blk.start()
    P = P0
    for k, zk in enumerate(z):
        Pm = A @ P @ A.T + Q
        K = Pm @ C.T / (C @ Pm @ C.T + R)
        np.testing.assert_allclose(blk.gain, K[:, 0], rtol=1e-9)
        blk.output(k * dt, zk)
        blk.update(k * dt, zk)
        P = (np.eye(3) - K @ C) @ Pm


def test_the_kalman_filter_needs_a_discrete_rate_under_a_variable_step_solver():
    """A discrete block with no sample_time has no step to take under ode45: refused at compile time."""
    from quadflow import simulate
    from quadflow.blocks.core.errors import QuadflowError
    with pytest.raises(QuadflowError, match="needs a discrete sample time"):
        simulate({"diagram": "kf_ode45", "solver": {"method": "ode45", "stop": 0.1},
                  "blocks": {"z": {"type": "Sine", "amplitude": 1.0, "frequency": 1.0},
                             "f": {"type": "KalmanFilter", "A": [[1.0]], "C": [[1.0]], "Q": [0.0], "R": [1.0]}},
                  "connections": ["z.out -> f.z"], "log": ["f.y"]})
