"""Proximity effects of a room on a quadcopter's four rotors: the floor (ground effect), the ceiling, walls and
obstacles, and the turbulence recirculating near them. Forces in newtons (inertial frame, z up) for the
plant's ``f_dist``, moments in N m (body frame) for its ``m_dist``.

Every effect acts on each rotor at its own hub, so a drone half over a ledge or tilted near a wall gets the
moment as well as the force. The laws and the published experiments their coefficients come from are derived
in docs/indoor-aerodynamics.md; in short, with R the rotor radius and T_i = c_T w_i^2 a rotor's thrust away
from any surface:

* floor and ceiling: T_i' / T_i = 1 + c_a exp(-c_b h / R), h the distance from the rotor plane to the surface
  (the exponential form of He & Leang, fitted to the whole-quadcopter measurements of Du Mutel de Pierrepont
  Franzetti et al. 2024 at constant rotor speed); finite at h = 0;
* walls and obstacles (axis-aligned boxes): a pull toward the surface of k_w T_i (1 - d / (reach R)) for a
  rotor disc whose edge is d < reach R from it (the suction reported near walls; no published magnitude: k_w
  is swept);
* recirculating turbulence: per rotor, T_i times a band-limited (first-order, time constant ``turb_tau``)
  unit Gauss-Markov process scaled by s_max exp(-d / (decay R)), d the rotor disc's distance to the nearest
  surface (an assumed law: no published measurement of its intensity against distance; s_max is swept).

**Sampling** (as the disturbance blocks of environment.py): discrete; ``position`` and ``euler`` are sampled at
each update and used until the next (non-feedthrough: no algebraic loop with the plant), ``omega`` is read at
the hit. The turbulence is drawn from numpy's default_rng(seed)."""
from __future__ import annotations

import math

import numpy as np

from quadflow.blocks.core.base import Param, Port, register
from quadflow.blocks.core.errors import ParameterError
from quadflow.blocks.vehicle.plant import QUADSIM
from quadflow.blocks.core.kernel import KernelBlock, KernelState, Kernels, NoiseStream, kernel, normal_draws

_ZERO3 = (0.0, 0.0, 0.0)
_CHUNK = 1024
#: the clearance (m) reported when no wall, obstacle or ceiling is nearer (a room with none): signals stay
#: finite, as the engine requires of every signal (it stops a run at a NaN or an infinity)
FAR = 1000.0


@kernel
def exp_thrust_ratio(h: float, rotor_radius: float, c_a: float, c_b: float) -> float:
    """T / T_far = 1 + c_a exp(-c_b h / R) for a rotor plane h m from a floor or ceiling (h < 0 counts as 0)."""
    if h < 0.0:
        h = 0.0
    return 1.0 + c_a * math.exp(-c_b * h / rotor_radius)


@kernel
def wall_pull(d: float, rotor_radius: float, k_w: float, reach: float) -> float:
    """Pull toward a wall as a fraction of the rotor's thrust: k_w (1 - d / (reach R)) for a disc edge d m from
    it (0 beyond reach R; d < 0, an overlap, counts as 0)."""
    if d < 0.0:
        d = 0.0
    s = 1.0 - d / (reach * rotor_radius)
    return k_w * s if s > 0.0 else 0.0


@kernel
def recirculation_sigma(d: float, rotor_radius: float, s_max: float, decay: float) -> float:
    """Relative thrust fluctuation (rms) of a rotor disc d m from the nearest surface: s_max exp(-d / (decay R))."""
    if d < 0.0:
        d = 0.0
    return s_max * math.exp(-d / (decay * rotor_radius))


def rotor_offsets(arm: float, geometry: str) -> tuple:
    """Body-frame (x, y) of rotors 1..4 (reference model section 1): Plus along the arms, X turned -45 deg."""
    if geometry == "x":
        a = arm / math.sqrt(2.0)
        return ((a, -a), (a, a), (-a, a), (-a, -a))
    return ((arm, 0.0), (0.0, arm), (-arm, 0.0), (0.0, -arm))


@kernel
def rotation(phi: float, theta: float, psi: float) -> tuple:
    """R = Rz(psi) Ry(theta) Rx(phi), body to inertial, as nine floats row by row."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    return (cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf,
            sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf,
            -st, ct * sf, ct * cf)


@kernel
def box_offset(hx: float, hy: float, hz: float, box) -> tuple:
    """(distance m, unit x, unit y) from a point to an axis-aligned box (xmin, ymin, zmin, xmax, ymax, zmax);
    the unit vector is the horizontal direction toward the box's nearest point ((0, 0) inside or straight
    above or below it)."""
    cx = min(max(hx, box[0]), box[3])
    cy = min(max(hy, box[1]), box[4])
    cz = min(max(hz, box[2]), box[5])
    dx, dy, dz = cx - hx, cy - hy, cz - hz
    d = math.sqrt(dx * dx + dy * dy + dz * dz)
    h = math.sqrt(dx * dx + dy * dy)      # not math.hypot: CPython's differs from C's in the last bit
    return (d, dx / h, dy / h) if h > 0.0 else (d, 0.0, 0.0)


def _boxes(value) -> tuple:
    a = np.asarray(value, dtype=float)
    if a.size == 0:
        return ()
    a = a.reshape(-1, 6) if a.ndim == 1 and a.size == 6 else a
    if a.ndim != 2 or a.shape[1] != 6:
        raise ParameterError(f"parameter 'boxes': expected rows [xmin, ymin, zmin, xmax, ymax, zmax], got shape "
                             f"{np.shape(value)}")
    if np.any(a[:, 3:] < a[:, :3]):
        raise ParameterError("parameter 'boxes': every max must be >= its min")
    return tuple(tuple(float(v) for v in row) for row in a)


@register(category="disturbance")
class Room(KernelBlock):
    """A room's proximity effects on the four rotors (module docstring): ``force`` (N, inertial) and
    ``moment`` (N m, body) for the plant, ``clearance`` (m: the smallest distance from a rotor disc's edge to a
    wall, obstacle or the ceiling, at most FAR = 1000 m; the floor is where the drone lands and does not count),
    ``contact`` (1 while the clearance is 0 or less: a propeller would strike), ``thrust_ratio`` (total thrust
    over its value far from every surface) and ``near`` = exp(-clearance / (turb_decay R)) (1 at a wall or the ceiling, the
    turbulence law's weight; for diagrams that inject a test disturbance near surfaces).

    Surfaces: a floor at z = ``floor`` and a ceiling at z = ``ceiling`` (inf: none), and ``boxes`` [[xmin,
    ymin, zmin, xmax, ymax, zmax], ...] for walls and obstacles. The vehicle: ``arm``, ``rotor_radius``,
    ``geometry`` (as the plant's), ``c_T``. Set a coefficient to 0 to switch its effect off."""

    params = (Param("floor", "float", default=0.0, unit="m", doc="height of the floor"),
              Param("ceiling", "float", default=math.inf, unit="m", doc="height of the ceiling (inf: none)"),
              Param("boxes", "any", default=[], unit="m", doc="walls and obstacles: rows [xmin, ymin, zmin, xmax, "
                                                              "ymax, zmax]"),
              Param("geometry", "choice", default="plus", choices=("plus", "x"), doc="as the plant's"),
              Param("arm", "float", default=QUADSIM["arm"], unit="m", minimum=0.0, exclusive_minimum=True),
              Param("rotor_radius", "float", default=0.127, unit="m", minimum=0.0, exclusive_minimum=True),
              Param("c_T", "float", default=QUADSIM["c_T"], unit="N/(rad/s)^2", minimum=0.0),
              Param("ground_ca", "float", default=0.526, minimum=0.0, doc="floor: c_a (Du Mutel 2024, 10 in)"),
              Param("ground_cb", "float", default=2.08, minimum=0.0, exclusive_minimum=True, doc="floor: c_b"),
              Param("ceiling_ca", "float", default=0.17, minimum=0.0, doc="ceiling: c_a (Du Mutel 2024, 10 in)"),
              Param("ceiling_cb", "float", default=0.43, minimum=0.0, exclusive_minimum=True, doc="ceiling: c_b"),
              Param("wall_k", "float", default=0.0, minimum=0.0, doc="wall pull at contact, fraction of thrust"),
              Param("wall_reach", "float", default=4.0, minimum=0.0, exclusive_minimum=True,
                    doc="wall pull reach, in rotor radii from the disc's edge"),
              Param("turb_max", "float", default=0.0, minimum=0.0, doc="thrust fluctuation (rms, relative) at a surface"),
              Param("turb_decay", "float", default=2.0, minimum=0.0, exclusive_minimum=True,
                    doc="its decay length, in rotor radii"),
              Param("turb_tau", "float", default=0.08, unit="s", minimum=0.0, exclusive_minimum=True,
                    doc="its correlation time (first-order band limit, corner 1/(2 pi tau))"),
              Param("initial_position", "vector", default=[0.0, 0.0, 0.0], unit="m",
                    doc="the drone's position until the first update"),
              Param("seed", "int", default=0))
    inputs = (Port("position", shape=(3,), feedthrough=False, unit="m", doc="plant position (sampled)"),
              Port("euler", shape=(3,), optional=True, default=_ZERO3, feedthrough=False, unit="rad",
                   doc="plant attitude (sampled)"),
              Port("omega", shape=(4,), unit="rad/s", doc="rotor speeds"))
    outputs = (Port("force", shape=(3,), unit="N"), Port("moment", shape=(3,), unit="N m"),
               Port("clearance", unit="m"), Port("contact"), Port("thrust_ratio"), Port("near"))
    requires_discrete = True

    def configure(self):
        self._box = _boxes(self.boxes)
        if not self.ceiling > self.floor:
            raise ParameterError(f"parameter 'ceiling': must be above the floor ({self.floor:g} m)")
        if np.shape(self.initial_position) != (3,):
            raise ParameterError("parameter 'initial_position': expected 3 values")
        self._r = rotor_offsets(self.arm, self.geometry)
        self.configure_kernels()

    direct_tuples = True

    def configure_kernels(self):
        self.kernels = Kernels(output=room_output, update=room_update)

    def kernel_state(self) -> KernelState:
        a = math.exp(-self.dt / self.turb_tau)
        b = math.sqrt(1.0 - a * a)
        boxes = self._box or ((0.0,) * 6,)
        P = (self.floor, self.ceiling, self.rotor_radius, self.ground_ca, self.ground_cb, self.ceiling_ca,
             self.ceiling_cb, self.wall_k, self.wall_reach, self.turb_max, self.turb_decay, self.c_T, a, b,
             float(len(self._box)), tuple(v for r in self._r for v in r), boxes)
        rng = np.random.default_rng(self.seed)
        x0 = tuple(float(v) for v in rng.standard_normal(4))          # stationary start
        p0 = tuple(float(v) for v in self.initial_position)
        return KernelState(P, x0 + room_sample(P, p0, _ZERO3, x0), NoiseStream(rng, 4, normal_draws))


@kernel
def room_sample(P, p, euler, x):
    """Per-rotor thrust factors (4), wall pulls (4 x 2), the clearance and R (9) at the sampled pose, for the
    turbulence state x (4)."""
    floor, ceiling, R, gca, gcb, cca, ccb, wall_k, reach, turb_max, turb_decay = P[0:11]
    offs, boxes = P[15], P[16]
    rot = rotation(euler[0], euler[1], euler[2])
    out = [0.0] * 22
    clearance = FAR
    for i in range(4):
        bx, by = offs[2 * i], offs[2 * i + 1]
        hx = p[0] + rot[0] * bx + rot[1] * by
        hy = p[1] + rot[3] * bx + rot[4] * by
        hz = p[2] + rot[6] * bx + rot[7] * by
        h_floor = hz - floor
        h_ceil = ceiling - hz
        delta = exp_thrust_ratio(h_floor, R, gca, gcb) - 1.0
        if h_ceil < math.inf:
            delta += exp_thrust_ratio(h_ceil, R, cca, ccb) - 1.0
            clearance = min(clearance, h_ceil)
        near = min(h_floor, h_ceil)
        fx = 0.0
        fy = 0.0
        for k in range(int(P[14])):
            d, ux, uy = box_offset(hx, hy, hz, boxes[k])
            edge = d - R                    # from the disc's edge (the disc lies in the rotor plane)
            clearance = min(clearance, edge)
            near = min(near, edge)
            kp = wall_pull(edge, R, wall_k, reach)
            fx += kp * ux
            fy += kp * uy
        sigma = recirculation_sigma(near, R, turb_max, turb_decay)
        out[i] = delta + sigma * x[i]
        out[4 + 2 * i] = fx
        out[5 + 2 * i] = fy
    out[12] = clearance
    for k in range(9):
        out[13 + k] = rot[k]
    return tuple(out)


@kernel
def room_output(P, d, position, euler, omega):
    """d = (turbulence state (4), room_sample of the last update (22))."""
    R, ct, turb_decay = P[2], P[11], P[10]
    offs = P[15]
    rot = d[17:26]
    fx = 0.0
    fy = 0.0
    fz = 0.0
    mx = 0.0
    my = 0.0
    mz = 0.0
    total = 0.0
    extra = 0.0
    for i in range(4):
        w = omega[i]
        thrust = ct * w * w
        total += thrust
        dt_i = d[4 + i] * thrust
        extra += dt_i
        bx, by = offs[2 * i], offs[2 * i + 1]
        px = d[8 + 2 * i] * thrust
        py = d[9 + 2 * i] * thrust
        fx += px
        fy += py
        # the pull in body axes (R^T F), then r x F in the body frame (r = (bx, by, 0))
        pbx = rot[0] * px + rot[3] * py
        pby = rot[1] * px + rot[4] * py
        pbz = rot[2] * px + rot[5] * py
        mx += by * (pbz + dt_i)
        my -= bx * (pbz + dt_i)
        mz += bx * pby - by * pbx
    fx += rot[2] * extra
    fy += rot[5] * extra
    fz += rot[8] * extra
    c = d[16]
    ratio = (total + extra) / total if total > 0.0 else 1.0
    near = math.exp(-(c if c > 0.0 else 0.0) / (turb_decay * R))
    return (fx, fy, fz), (mx, my, mz), c, (1.0 if c <= 0.0 else 0.0), ratio, near


@kernel
def room_update(P, d, noise, position, euler, omega):
    a, b = P[12], P[13]
    x = (a * d[0] + b * noise[0], a * d[1] + b * noise[1], a * d[2] + b * noise[2], a * d[3] + b * noise[3])
    s = room_sample(P, position, euler, x)
    y = [0.0] * 26
    for k in range(4):
        y[k] = x[k]
    for k in range(22):
        y[4 + k] = s[k]
    return tuple(y)
