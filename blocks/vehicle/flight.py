"""Flight-level blocks of the paper's position and tracking controller (reference-model section 6) and of its
drift correction (section 7), plus the waypoint mission that drives them.

Frames as in reference-model section 1: inertial x forward, y left, z up; angles in radians."""
from __future__ import annotations

import math

import numpy as np

from quadflow.blocks.core.base import Param, Port, register
from quadflow.blocks.core.errors import ParameterError
from quadflow.blocks.core.kernel import KernelBlock, KernelState, Kernels, kernel


@register(category="flight")
class Waypoints(KernelBlock):
    """A waypoint mission: the target position (m) and yaw (rad) move from waypoint to waypoint in straight
    lines at ``speed`` m/s (a segment speed of 0 or inf jumps), and hold ``hold`` s at each. Outputs the target,
    its yaw and the index of the waypoint being approached (0-based), all functions of time."""

    params = (Param("points", "matrix", doc="rows [x, y, z] or [x, y, z, psi] in m (and rad)"),
              Param("speed", "any", default=0.5, unit="m/s", doc="cruise speed: one value or one per segment"),
              Param("hold", "any", default=2.0, unit="s", doc="time held at each waypoint: one value or one each"),
              Param("start_time", "float", default=0.0, unit="s", doc="time the first waypoint is first reached"))
    outputs = (Port("pos", shape=(3,), unit="m"), Port("psi", unit="rad"), Port("index"))
    default_sample_time = 0

    def configure(self):
        pts = np.asarray(self.points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] not in (3, 4) or len(pts) < 1:
            raise ParameterError(f"parameter 'points': expected rows [x, y, z] or [x, y, z, psi], got {pts.shape}")
        if pts.shape[1] == 3:
            pts = np.hstack([pts, np.zeros((len(pts), 1))])
        n = len(pts)
        speeds = np.broadcast_to(np.asarray(self.speed, dtype=float), (max(n - 1, 1),)).copy() \
            if np.ndim(self.speed) == 0 else np.asarray(self.speed, dtype=float)
        holds = np.broadcast_to(np.asarray(self.hold, dtype=float), (n,)).copy() \
            if np.ndim(self.hold) == 0 else np.asarray(self.hold, dtype=float)
        if len(speeds) != max(n - 1, 1) or len(holds) != n:
            raise ParameterError(f"parameters 'speed'/'hold': expected {n - 1} speeds and {n} holds")
        if np.any(speeds < 0) or np.any(holds < 0):
            raise ParameterError("parameters 'speed'/'hold': must not be negative")
        # schedule: (t_arrive, t_leave) for each waypoint
        t = float(self.start_time)
        arrive, leave = [], []
        for i in range(n):
            if i:
                dist = float(np.linalg.norm(pts[i, :3] - pts[i - 1, :3]))
                sp = speeds[i - 1]
                t += 0.0 if (sp == 0 or math.isinf(sp)) else dist / sp
            arrive.append(t)
            t += holds[i]
            leave.append(t)
        self._pts = tuple(tuple(map(float, p)) for p in pts)
        self._arrive, self._leave = tuple(arrive), tuple(float(v) for v in leave)
        self.schedule = list(zip(arrive, leave))
        self.kernels = Kernels(output=waypoints_output)

    def kernel_state(self) -> KernelState:
        return KernelState((self._pts, tuple(float(v) for v in self._arrive), self._leave))


@kernel
def waypoint(pts, i):
    """Waypoint i as (position, yaw, index)."""
    return ((pts[i][0], pts[i][1], pts[i][2]), pts[i][3], float(i))


@kernel
def waypoints_output(P, t):
    pts, arrive, leave = P
    n = len(pts)
    if t <= arrive[0]:
        return waypoint(pts, 0)
    for i in range(n):
        if t <= leave[i]:
            return waypoint(pts, i)
        if i + 1 < n and t < arrive[i + 1]:
            s = (t - leave[i]) / (arrive[i + 1] - leave[i])
            a0, a1, a2, a3 = pts[i]
            b0, b1, b2, b3 = pts[i + 1]
            return ((a0 + s * (b0 - a0), a1 + s * (b1 - a1), a2 + s * (b2 - a2)), a3 + s * (b3 - a3), float(i + 1))
    return waypoint(pts, n - 1)


@register(category="flight")
class BodyFrameError(KernelBlock):
    """Paper Eq. 15/16: the position error rotated by the yaw into the body (heading) frame, in m:
    e_xb = dx cos psi + dy sin psi, e_yb = -dx sin psi + dy cos psi, e_z = z_d - z."""

    inputs = (Port("target", shape=(3,), unit="m"), Port("pos", shape=(3,), unit="m"), Port("psi", unit="rad"))
    outputs = (Port("e_xb", unit="m"), Port("e_yb", unit="m"), Port("e_z", unit="m"))
    kernels = Kernels(output=None)

    def configure(self):
        self.kernels = Kernels(output=body_frame_error)


@kernel
def body_frame_error(target, pos, psi):
    ex, ey = heading_rotation(target[0] - pos[0], target[1] - pos[1], psi)
    return ex, ey, target[2] - pos[2]


@register(category="flight")
class HeadingFrame(KernelBlock):
    """An inertial vector rotated by the yaw into the heading frame (the rotation of Eq. 15/16), in the
    vector's own unit (a velocity in m/s stays in m/s): x_h = x cos psi + y sin psi, y_h = -x sin psi + y cos psi,
    z_h = z."""

    inputs = (Port("vec", shape=(3,), doc="inertial vector, any unit"), Port("psi", unit="rad"))
    outputs = (Port("x"), Port("y"), Port("z"))

    def configure(self):
        self.kernels = Kernels(output=heading_frame)


@kernel
def heading_rotation(x, y, psi):
    """(x, y) of the inertial frame in the heading frame of yaw psi (rad)."""
    c, s = math.cos(psi), math.sin(psi)
    return (x * c + y * s, -x * s + y * c)


@kernel
def heading_frame(vec, psi):
    xh, yh = heading_rotation(vec[0], vec[1], psi)
    return xh, yh, vec[2]


@register(category="flight")
class VelocityToAngle(KernelBlock):
    """Second stage of the position controller (reference-model section 6, Quad-Sim): the body-frame position
    error, clipped to ``vmax``, is the desired body velocity; a feed-forward PD on the velocity error gives
    theta_cmd = sat(Kp (e_xb - u) - Kd du/dt) and phi_cmd = -sat(Kp (e_yb - v) - Kd dv/dt), in rad.

    Also outputs the raw commands: the same PD without the velocity and angle limits, i.e. the angle the
    position error asks for. The fuzzy supervisor reads these as the commanded pitch and roll (a far target asks
    for a large angle, which selects the Aerobatic mode); the drone flies the limited commands."""

    params = (Param("kp", default=0.32, unit="rad/(m/s)"), Param("kd", default=0.1, unit="rad/(m/s^2)"),
              Param("limit", default=math.radians(12), unit="rad", minimum=0.0, exclusive_minimum=True,
                    doc="saturation of the angle commands"),
              Param("vmax", default=1.0, unit="m/s", minimum=0.0, exclusive_minimum=True,
                    doc="limit of the desired body velocity"))
    inputs = (Port("e_xb", unit="m"), Port("e_yb", unit="m"), Port("u", unit="m/s"), Port("v", unit="m/s"),
              Port("offset_theta", unit="rad", optional=True, doc="added before saturation (drift correction)"),
              Port("offset_phi", unit="rad", optional=True, doc="added before the sign inversion"))
    outputs = (Port("theta_cmd", unit="rad"), Port("phi_cmd", unit="rad"), Port("theta_raw", unit="rad"),
               Port("phi_raw", unit="rad"))
    requires_discrete = True

    def configure(self):
        self.kernels = Kernels(output=velocity_to_angle_output, update=velocity_to_angle_update)

    def kernel_state(self) -> KernelState:
        return KernelState((self.kp, self.kd, self.limit, self.vmax, self.dt), (0.0, 0.0, 0.0))


@kernel
def velocity_to_angle_output(P, d, e_xb, e_yb, u, v, off_th, off_ph):
    """d = (u, v at the previous hit, 1.0 once there is one)."""
    kp, kd, lim, vm, dt = P
    ux = min(max(e_xb, -vm), vm)
    vy = min(max(e_yb, -vm), vm)
    du = 0.0 if d[2] == 0.0 else (u - d[0]) / dt
    dv = 0.0 if d[2] == 0.0 else (v - d[1]) / dt
    th = kp * (ux - u) - kd * du + off_th
    ph = kp * (vy - v) - kd * dv + off_ph
    th_raw = kp * (e_xb - u) - kd * du + off_th
    ph_raw = kp * (e_yb - v) - kd * dv + off_ph
    return min(max(th, -lim), lim), -min(max(ph, -lim), lim), th_raw, -ph_raw


@kernel
def velocity_to_angle_update(P, d, e_xb, e_yb, u, v, off_th, off_ph):
    return (u, v, 1.0)


@register(category="flight")
class DriftCorrection(KernelBlock):
    """Drift correction (paper Figs. 3 and 10, reference-model section 7).

    The EKF's roll and pitch, estimated apart from the control loop, are compared with the compensation the
    position controller already applies; the difference (the drift) is integrated with time constant ``tau``
    into the compensation, which is fed back as an angle offset of the position controller. In steady flight
    the compensation then equals the tilt the drone must hold against the drift (wind, wall turbulence), so the
    position error it would otherwise need returns to zero. Uses only the EKF's estimates (IMU) and the
    position controller's own error - never the simulated wind. The drift is integrated only near hover (the
    horizontal position error ``e_xy`` below ``gate`` m): the tilt of an intended manoeuvre is not drift.
    ``enabled: false`` (or the enable input at 0) holds the compensation at zero."""

    params = (Param("tau", default=2.0, unit="s", minimum=0.0, exclusive_minimum=True,
                    doc="time constant of the drift integration"),
              Param("limit", default=math.radians(10), unit="rad", minimum=0.0, doc="largest compensation"),
              Param("enabled", "bool", default=True),
              Param("gate", default=math.inf, unit="m", minimum=0.0,
                    doc="integrate only while the horizontal position error is below this"))
    inputs = (Port("theta_est", unit="rad", feedthrough=False), Port("phi_est", unit="rad", feedthrough=False),
              Port("enable", optional=True, default=1.0, feedthrough=False),
              Port("e_xy", optional=True, default=0.0, unit="m", feedthrough=False,
                   doc="horizontal position error (for the gate)"))
    outputs = (Port("theta_comp", unit="rad"), Port("phi_comp", unit="rad"), Port("drift_theta", unit="rad"),
               Port("drift_phi", unit="rad"))
    requires_discrete = True

    def configure(self):
        self.kernels = Kernels(output=drift_output, update=drift_update)

    def kernel_state(self) -> KernelState:
        return KernelState((1.0 if self.enabled else 0.0, self.gate, self.dt / self.tau, self.limit),
                           (0.0, 0.0, 0.0, 0.0))


@kernel
def drift_output(d, theta_est, phi_est, enable, e_xy):
    """d = (theta_comp, phi_comp, drift_theta, drift_phi)"""
    return d[0], d[1], d[2], d[3]


@kernel
def drift_update(P, d, theta_est, phi_est, enable, e_xy):
    enabled, gate, k, lim = P
    th, ph = d[0], d[1]
    d_th = theta_est - th
    d_ph = -phi_est - ph          # the position controller's roll channel is sign-inverted
    if enabled == 0.0 or enable <= 0.5:
        return (0.0, 0.0, d_th, -d_ph)
    if e_xy >= gate:
        return (th, ph, d_th, -d_ph)
    return (min(max(th + k * d_th, -lim), lim), min(max(ph + k * d_ph, -lim), lim), d_th, -d_ph)


@register(category="flight")
class AccelCompensation(KernelBlock):
    """The accelerometer reading with the drone's own acceleration taken out, in m/s^2 (body axes):
    f_b - R^T a_i, where a_i is the backward difference of the ``vel_i`` input over one sample and R the
    estimated attitude (ZYX [phi, theta, psi]): the quasi-static reading the attitude EKF models, so that its
    adaptive noise estimate does not read the manoeuvres. What remains besides gravity (R^T [0, 0, g]) and
    sensor noise depends on that velocity: a velocity that contains the external forces' effect (the plant's
    true velocity, or a navigation estimate that follows it) removes them too, since they are part of the
    acceleration it differences, and leaves only what changes within one sample; the forces remain in the
    reading only as far as the velocity misses them. ForceObserver (observer.py) reads them from the
    accelerometer and the commanded thrust instead."""

    inputs = (Port("accel", shape=(3,), unit="m/s^2", doc="measured specific force, body axes"),
              Port("vel_i", shape=(3,), unit="m/s", doc="measured inertial velocity"),
              Port("euler", shape=(3,), unit="rad", doc="estimated [phi, theta, psi]"))
    outputs = (Port("accel_quasi_static", shape=(3,), unit="m/s^2"),)
    requires_discrete = True

    def configure(self):
        self.kernels = Kernels(output=accel_compensation_output, update=accel_compensation_update)

    def kernel_state(self) -> KernelState:
        return KernelState((1.0 / self.dt,), (0.0, 0.0, 0.0, 0.0))


@kernel
def accel_compensation_update(d, accel, vel_i, euler):
    return (vel_i[0], vel_i[1], vel_i[2], 1.0)


@kernel
def accel_compensation_output(P, d, accel, vel_i, euler):
    """d = (the previous hit's inertial velocity, 1.0 once there is one)."""
    if d[3] == 0.0:
        return accel
    k = P[0]
    ax = (vel_i[0] - d[0]) * k
    ay = (vel_i[1] - d[1]) * k
    az = (vel_i[2] - d[2]) * k
    phi, theta, psi = euler
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    # R^T a for R = Rz(psi) Ry(theta) Rx(phi) (body to inertial)
    bx = ct * cp * ax + ct * sp * ay - st * az
    by = (sf * st * cp - cf * sp) * ax + (sf * st * sp + cf * cp) * ay + sf * ct * az
    bz = (cf * st * cp + sf * sp) * ax + (cf * st * sp - sf * cp) * ay + cf * ct * az
    return (accel[0] - bx, accel[1] - by, accel[2] - bz)
