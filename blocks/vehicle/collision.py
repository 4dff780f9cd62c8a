"""The quadcopter in a room with hard surfaces: the rigid body of ``plant.py`` whose rotors and body can strike
the floor, the ceiling and the walls and obstacles of a room, each strike an event located in time.

**What touches.** Each rotor is a disc of radius ``rotor_radius`` R centred on its hub (the arm's end, at the
reference point's height in body axes: the same rotor geometry as the ``Room`` block), and the body is a
sphere of radius ``body_radius`` around the reference point. With z_hub a hub's height (the hub positions
p + R(q) [x_i, y_i, 0] in the inertial frame), the clearances in metres whose falling zero crossings are the
contacts are:

* the ceiling (z = ``ceiling``): per rotor, ceiling - z_hub - R sqrt(1 - n_z^2), the gap above the disc's
  highest point (n the rotor axis, the body z axis in inertial axes: a level disc's highest point is its hub's
  height, a tilted one's rises by R times the sine of the tilt); for the body, ceiling - z - body_radius;
* walls and obstacles (axis-aligned ``boxes`` [xmin, ymin, zmin, xmax, ymax, zmax]): per rotor, the distance
  from the hub to the box minus R (the disc counted as the sphere of its radius, as in the ``Room`` block's
  clearance); for the body, the distance from the reference point to the box minus ``body_radius``;
* the floor (z = 0, with ``ground: true``): the touchdown, z falling through 0. A touchdown is a landing when
  the downward speed is at most ``landing_speed`` (the plant's ground model then holds the drone) and a crash
  when it is faster.

**What a crash does.** At the located time the vehicle stops where it struck: velocity and body rates are set
to zero and every derivative is zero from then on (the wreck is held in place, its attitude as it struck), the
outputs read as a vehicle at rest (``accel`` zero, ``specific_force`` R^T [0, 0, g]). Three mode states record
it: ``crashed`` (0, then 1), ``crash_time`` (s) and ``impact_speed`` (m/s, the speed |v| of the reference point
at the strike). The ``crash_time`` output is the time t until a crash and the crash's time after it, so its
last value is the time the flight lasted. With ``crash: false`` the first contact is located and reported the
same way but the flight goes on (through the surface: not physics; for comparing with flights that only flag
contacts). Only the first contact is an event; a held wreck has no further ones (``Results.events`` lists it
under this block's name).

State: the plant's 13 (``plant.py``), then the three mode states (no derivative; changed only by the event).
"""
from __future__ import annotations

import math

import numpy as np

from quadflow.blocks.core.base import Param, Port, register
from quadflow.blocks.core.errors import ParameterError
from quadflow.blocks.core.kernel import KernelState, Kernels, kernel
from quadflow.blocks.vehicle.plant import (Quadcopter, quadcopter_block_output, quadcopter_block_update,
                                           quadcopter_jump, quadcopter_rhs, quaternion_rotation)
from quadflow.blocks.vehicle.proximity import _boxes, rotor_offsets

_ZERO16 = (0.0,) * 16


@kernel
def box_distance(x, y, z, box):
    """Distance (m) from the point (x, y, z) to the axis-aligned box (xmin, ymin, zmin, xmax, ymax, zmax); 0
    inside it."""
    dx = min(max(x, box[0]), box[3]) - x
    dy = min(max(y, box[1]), box[4]) - y
    dz = min(max(z, box[2]), box[5]) - z
    return math.sqrt(dx * dx + dy * dy + dz * dz)


@kernel
def contact_clearances(C, x):
    """The contact functions (m) at the state x (module docstring), in the order: floor (z), the ceiling for
    rotors 1-4 and the body, then per box rotors 1-4 and the body. C = (ground, has ceiling, ceiling, R,
    body radius, landing speed, hold, number of boxes, rotor offsets (8), boxes, one 0.0 per function)."""
    ground, has_ceiling, ceiling, R, rb = C[0], C[1], C[2], C[3], C[4]
    nb = int(C[7])
    offs, boxes = C[8], C[9]
    z = [1.0] * len(C[10])
    px, py, pz = x[0], x[1], x[2]
    r11, r12, r13, r21, r22, r23, r31, r32, r33, nq = quaternion_rotation(x[6], x[7], x[8], x[9])
    if ground != 0.0:
        z[0] = pz
    s = 1.0 - r33 * r33
    rise = R * math.sqrt(s) if s > 0.0 else 0.0
    hx = [0.0] * 4
    hy = [0.0] * 4
    hz = [0.0] * 4
    for i in range(4):
        bx, by = offs[2 * i], offs[2 * i + 1]
        hx[i] = px + r11 * bx + r12 * by
        hy[i] = py + r21 * bx + r22 * by
        hz[i] = pz + r31 * bx + r32 * by
        if has_ceiling != 0.0:
            z[1 + i] = ceiling - hz[i] - rise
    if has_ceiling != 0.0:
        z[5] = ceiling - pz - rb
    for k in range(nb):
        for i in range(4):
            z[6 + 5 * k + i] = box_distance(hx[i], hy[i], hz[i], boxes[k]) - R
        z[10 + 5 * k] = box_distance(px, py, pz, boxes[k]) - rb
    return tuple(z)


@kernel
def room_quadcopter_zero_crossings(P, x, omega, f_dist, m_dist):
    """The contact functions; after the first contact, constants (no further events)."""
    if x[13] > 0.5:
        y = [1.0] * len(P[1][10])
        return tuple(y)
    return contact_clearances(P[1], x)


@kernel
def room_quadcopter_on_zero_crossing(P, t, x, index, omega, f_dist, m_dist):
    """A contact at time t: a touchdown no faster than the landing speed leaves the state alone; any other
    contact records (1, t, |v|) and, when contacts crash the vehicle, stops it (zero velocity and rates)."""
    if x[13] > 0.5:
        return x
    C = P[1]
    u, v, w = x[3], x[4], x[5]
    speed = math.sqrt(u * u + v * v + w * w)
    if index == 0:
        r11, r12, r13, r21, r22, r23, r31, r32, r33, nq = quaternion_rotation(x[6], x[7], x[8], x[9])
        vz = r31 * u + r32 * v + r33 * w
        if 0.0 - vz <= C[5]:
            return x
    if C[6] != 0.0:
        return (x[0], x[1], x[2], 0.0, 0.0, 0.0, x[6], x[7], x[8], x[9], 0.0, 0.0, 0.0, 1.0, t, speed)
    return (x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], x[8], x[9], x[10], x[11], x[12], 1.0, t, speed)


@kernel
def room_quadcopter_rhs(P, x, omega, f_dist, m_dist):
    """The plant's derivatives, and zero for the mode states; all zero once crashed (the wreck is held). Below
    the floor and descending faster than the landing speed (within the step of a crash's touchdown) the floor
    does not hold the drone, so that the solver stages follow the free fall and the event is located on it."""
    if x[13] > 0.5 and P[1][6] != 0.0:
        return _ZERO16
    Q = P[0]
    if x[2] <= 0.0 and P[1][0] != 0.0:
        r11, r12, r13, r21, r22, r23, r31, r32, r33, nq = quaternion_rotation(x[6], x[7], x[8], x[9])
        if 0.0 - (r31 * x[3] + r32 * x[4] + r33 * x[5]) > P[1][5]:
            Q = P[2]            # faster than a landing: free flight through the touchdown, which the event judges
    a = quadcopter_rhs(Q, x[0:13], omega, f_dist, m_dist)
    return (a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7], a[8], a[9], a[10], a[11], a[12], 0.0, 0.0, 0.0)


@kernel
def room_quadcopter_output(P, t, x, d, omega, f_dist, m_dist):
    """The plant's outputs (a vehicle at rest once crashed), then crashed, crash_time (s), impact_speed (m/s)."""
    pos, vb, vi, euler, rates, acc, sf, quat, work = quadcopter_block_output(P[0], x[0:13], d, omega, f_dist,
                                                                            m_dist)
    crashed = x[13]
    if crashed > 0.5 and P[1][6] != 0.0:
        g = P[0][9]
        r11, r12, r13, r21, r22, r23, r31, r32, r33, nq = quaternion_rotation(x[6], x[7], x[8], x[9])
        acc = (0.0, 0.0, 0.0)
        sf = (g * r31, g * r32, g * r33)
    when = x[14] if crashed > 0.5 else t
    return (pos, vb, vi, euler, rates, acc, sf, quat, crashed, when, x[15], work)


@kernel
def room_quadcopter_jump(P, x, d, omega, f_dist, m_dist):
    """The plant's floor clamp while flying; a held wreck is left where it struck."""
    if x[13] > 0.5 and P[1][6] != 0.0:
        return x
    a = quadcopter_jump(P[0], x[0:13], d, omega, f_dist, m_dist)
    return (a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7], a[8], a[9], a[10], a[11], a[12], x[13], x[14], x[15])


@register(category="plant")
class QuadcopterInRoom(Quadcopter):
    """The Quadcopter rigid body (its parameters, ports and equations) in a room whose floor, ceiling, walls and
    obstacles it can strike: each contact of a rotor disc or of the body is a located zero-crossing event that
    ends the flight as a crash (the state held from then on) with its time and impact speed (module docstring).

    Extra parameters: ``ceiling`` (m, inf: none), ``boxes`` (m, rows [xmin, ymin, zmin, xmax, ymax, zmax]),
    ``rotor_radius`` (m), ``body_radius`` (m), ``landing_speed`` (m/s, the fastest touchdown that is a landing),
    ``crash`` (true: a contact stops the vehicle; false: it is only located and reported). Extra outputs:
    ``crashed`` (0, or 1 from the contact on), ``crash_time`` (s: t until the contact, then its time),
    ``impact_speed`` (m/s: 0, then |v| at the contact)."""

    params = Quadcopter.params + (
        Param("ceiling", "float", default=math.inf, unit="m", doc="height of the ceiling (inf: none)"),
        Param("boxes", "any", default=[], unit="m", doc="walls and obstacles: rows [xmin, ymin, zmin, xmax, ymax, "
                                                        "zmax]"),
        Param("rotor_radius", "float", default=0.127, unit="m", minimum=0.0, exclusive_minimum=True,
              doc="R, the radius of each rotor disc (Quad-Sim: 10 inch propellers)"),
        Param("body_radius", "float", default=0.05, unit="m", minimum=0.0,
              doc="radius of the sphere around the reference point that stands for the body"),
        Param("landing_speed", "float", default=1.0, unit="m/s", minimum=0.0,
              doc="the fastest downward speed at a touchdown that is a landing, not a crash"),
        Param("crash", "bool", default=True,
              doc="true: a contact ends the flight (state held); false: it is located and reported only"))
    outputs = Quadcopter.outputs + (Port("crashed"), Port("crash_time", unit="s"), Port("impact_speed", unit="m/s"))

    def configure(self):
        super().configure()
        self._box = _boxes(self.boxes)
        if self.ground and not self.ceiling > 0.0:
            raise ParameterError(f"parameter 'ceiling': must be above the floor (z = 0), got {self.ceiling}")
        offs = rotor_offsets(self.arm, self.geometry)
        has_ceiling = 1.0 if math.isfinite(self.ceiling) else 0.0
        self.C = (1.0 if self.ground else 0.0, has_ceiling, float(self.ceiling) if has_ceiling else 0.0,
                  float(self.rotor_radius), float(self.body_radius), float(self.landing_speed),
                  1.0 if self.crash else 0.0, float(len(self._box)), tuple(v for r in offs for v in r),
                  self._box or ((0.0,) * 6,), (0.0,) * (6 + 5 * len(self._box)))
        self.num_states = 16
        self.num_mode_states = 3
        self.zero_crossing_directions = (-1,) * (6 + 5 * len(self._box))
        self._x0 = list(self._x0) + [0.0, 0.0, 0.0]
        z0 = contact_clearances(self.C, tuple(self._x0))
        names = ["the floor"] + [f"the ceiling (rotor {i + 1})" for i in range(4)] + ["the ceiling (body)"] + \
                [f"box {k + 1} ({'rotor ' + str(i + 1) if i < 4 else 'body'})" for k in range(len(self._box))
                 for i in range(5)]
        for j, (c, what) in enumerate(zip(z0, names)):
            if j > 0 and c <= 0.0:
                raise ParameterError(f"parameter 'position': the vehicle starts in contact with {what} "
                                     f"(clearance {c:.4g} m); start it clear of every surface")
        self.kernels = Kernels(output=room_quadcopter_output, derivative=room_quadcopter_rhs,
                               update=quadcopter_block_update, jump=room_quadcopter_jump if self.ground else None,
                               zero_crossings=room_quadcopter_zero_crossings,
                               on_zero_crossing=room_quadcopter_on_zero_crossing, work=1, bookkeeping=True)

    def kernel_state(self) -> KernelState:
        P = tuple(float(v) for v in self.P)
        return KernelState((P, self.C, P[:10] + (0.0,) + P[11:]), (self._psi0,))

    def contact_clearances(self, x) -> tuple:
        """The contact functions (m) at the 16-float state x, in the order of the module docstring."""
        return contact_clearances(self.C, tuple(float(v) for v in np.asarray(x, dtype=float).reshape(-1)))
