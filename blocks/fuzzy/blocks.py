"""Fuzzy logic blocks: a general fuzzy inference block and the paper's flight supervisor."""
from __future__ import annotations

import math
import re
from fractions import Fraction
from pathlib import Path
from typing import Any, Mapping

from quadflow.blocks.core.base import Param, Port, register
from quadflow.blocks.core.errors import ParameterError
from quadflow.blocks.fuzzy.fis_format import read_fis
from quadflow.blocks.fuzzy.fis_yaml import fis_from_dict
from quadflow.blocks.fuzzy.inference import METHODS
from quadflow.blocks.fuzzy.kernels import fis_exact_centroids
from quadflow.blocks.fuzzy.system import FIS
from quadflow.blocks.core.kernel import KernelBlock, KernelState, Kernels, Pack, kernel

#: the paper's supervisor (diagrams/supervisor.fis; its commented twin is diagrams/supervisor_fis.yaml)
DEFAULT_SUPERVISOR = Path(__file__).resolve().parents[2] / "diagrams" / "supervisor.fis"

_PORT_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")

_METHOD = Param("method", "choice", default="exact", choices=METHODS,
                doc="exact: piecewise-linear defuzzification; sampled: MATLAB's evalfis on 'points' samples")
_POINTS = Param("points", "int", default=101, minimum=2, doc="output samples for method 'sampled'")


def _load(file: Path | None, system: Any) -> FIS:
    if isinstance(system, FIS):
        return system
    if system is not None:
        if not isinstance(system, Mapping):
            raise ParameterError(f"parameter 'system': expected a FIS mapping (name, inputs, outputs, rules), "
                                 f"got {type(system).__name__}")
        return fis_from_dict(system)
    return read_fis(file)


@register(category="fuzzy")
class FuzzyInference(KernelBlock):
    """Fuzzy inference (Mamdani or Sugeno): one scalar input port per FIS input, one output port per FIS output.

    The FIS comes from ``file`` (a MATLAB .fis file, or a .yaml file with the inline mapping of
    blocks/fuzzy/fis_format.py) or from ``system`` (that mapping written inline); give exactly one. Ports take the
    FIS variables' names; values are scalar floats in the units of the FIS ranges. Inputs outside their range
    are clipped; when no rule fires an output is the midpoint of its range. An inline ``system`` is taken
    literally from the YAML (a ``data`` parameter: its strings are not expressions)."""

    params = (Param("file", "path", default=None, doc="a .fis (or .yaml) file, relative to the diagram"),
              Param("system", "data", default=None, doc="the FIS as an inline mapping (see blocks/fuzzy/fis_format.py)"),
              _METHOD, _POINTS)

    def configure(self) -> None:
        if (self.file is None) == (self.system is None):
            raise ParameterError("give exactly one of 'file' (a .fis file) and 'system' (an inline FIS mapping)")
        self.fis = _load(self.file, self.system)
        for v in self.fis.inputs + self.fis.outputs:
            if not _PORT_NAME.match(v.name):
                raise ParameterError(f"FIS variable name {v.name!r} cannot name a port (use letters, digits, _)")
        self._ev = self.fis.evaluator(self.method, self.points)
        self.inputs = tuple(Port(v.name, doc=f"range [{v.range[0]:g}, {v.range[1]:g}]") for v in self.fis.inputs)
        self.outputs = tuple(Port(v.name, doc=f"range [{v.range[0]:g}, {v.range[1]:g}]") for v in self.fis.outputs)
        self._single = len(self.outputs) == 1
        # the exact centroid (min implication, max aggregation) is a kernel; other methods stay Python. One
        # output port takes a bare value (the interpreted tier does not split a flat 1-tuple)
        pack = (Pack(tuple(p.name for p in self.inputs)),)
        self.kernels = None if not self._ev.is_kernel else \
            Kernels(output=fuzzy_output_one, inputs=pack) if self._single else \
            Kernels(output=fuzzy_output, inputs=pack, flat_outputs=True)

    def kernel_state(self) -> KernelState:
        return KernelState(self._ev.F)

    def output(self, t: float, *u: float):
        if self.kernels is not None:
            return super().output(t, *u)
        y = self._ev(*u)
        return y[0] if self._single else y


@kernel
def fuzzy_output(P, u):
    return fis_exact_centroids(P, u)


@kernel
def fuzzy_output_one(P, u):
    return fis_exact_centroids(P, u)[0]


@kernel
def airframe_command(pitch, roll, alpha):
    """A commanded (pitch, roll) about the axes of a control frame turned by ``alpha`` (rad) about z from the
    airframe, expressed about the airframe's axes (same units as given). Pitch accelerates toward the frame's
    +x and roll toward its -y (reference model section 1), so the demand (pitch, -roll) turns by alpha."""
    c, s = math.cos(alpha), math.sin(alpha)
    return c * pitch + s * roll, -s * pitch + c * roll


@register(category="fuzzy")
class FlightSupervisor(KernelBlock):
    """The paper's fuzzy flight supervisor: mode (0 Extra Stable, 1 Aerobatic) and config (0 Plus, 1 X).

    The FIS (default diagrams/supervisor.fis) maps commanded pitch and roll (deg) and disturbance (%) to two
    defuzzified levels on [0, 1], ``mode_level`` and ``config_level``. Each level becomes a discrete choice
    with hysteresis (a choice 0 becomes 1 when its level exceeds ``switch_up``, a choice 1 becomes 0 when it
    falls below ``switch_down``) and a minimum dwell: after a switch the choice is held for at least ``dwell``
    seconds. The choices are discrete state; ``output(t, ...)`` returns the choices that hold at t given the
    inputs at t (so a switch shows at the sample that causes it) and ``update`` commits them. The FIS must have
    three inputs (pitch, roll, disturbance) and two outputs (mode, config), in that order.

    ``frame_angle`` (rad, optional, default 0) is the yaw of the control frame the commanded angles are
    expressed in, relative to the airframe's body axes (ControlFrame.alpha: +45 deg in X on a Plus-built
    airframe). The block turns the command into the airframe's axes before the FIS, pitch_b = cos a pitch +
    sin a roll, roll_b = -sin a pitch + cos a roll, so that it judges the same demand whichever configuration
    flies: otherwise a switch would turn its own inputs by 45 deg (a 60 deg pitch demand reads 42/42 deg in the
    X frame) and a rule on the angles could undo the switch it caused.

    ``fixed_mode`` / ``fixed_config`` (0 or 1) replace the FIS's choice by a fixed one (the study's fixed
    (mode, configuration) controllers); the levels are still computed and output."""

    requires_discrete = True
    default_sample_time = Fraction(1, 50)
    params = (Param("file", "path", default=None, doc="the supervisor FIS (.fis or .yaml); default "
                                                      "diagrams/supervisor.fis"),
              _METHOD, _POINTS,
              Param("switch_up", "float", default=0.6, minimum=0.0, maximum=1.0,
                    doc="a 0 choice switches to 1 when its level exceeds this"),
              Param("switch_down", "float", default=0.4, minimum=0.0, maximum=1.0,
                    doc="a 1 choice switches to 0 when its level falls below this"),
              Param("dwell", "float", default=0.5, unit="s", minimum=0.0,
                    doc="a choice is held at least this long after a switch"),
              Param("initial_mode", "int", default=0, minimum=0, maximum=1, doc="0 Extra Stable, 1 Aerobatic"),
              Param("initial_config", "int", default=0, minimum=0, maximum=1, doc="0 Plus, 1 X"),
              Param("fixed_mode", "int", default=-1, minimum=-1, maximum=1,
                    doc="-1: the FIS decides; 0 or 1: the mode is held there (experiments, tuning)"),
              Param("fixed_config", "int", default=-1, minimum=-1, maximum=1,
                    doc="-1: the FIS decides; 0 or 1: the configuration is held there"))
    inputs = (Port("pitch_cmd", unit="deg", doc="commanded pitch"),
              Port("roll_cmd", unit="deg", doc="commanded roll"),
              Port("disturbance", unit="%", doc="disturbance level, 0-100 %"),
              Port("frame_angle", unit="rad", optional=True, default=0.0,
                   doc="yaw of the commands' control frame relative to the airframe (ControlFrame.alpha)"))
    outputs = (Port("mode", doc="0.0 Extra Stable, 1.0 Aerobatic"),
               Port("config", doc="0.0 Plus, 1.0 X"),
               Port("mode_level", doc="defuzzified mode, 0-1"),
               Port("config_level", doc="defuzzified configuration, 0-1"))

    def configure(self) -> None:
        if not self.switch_down < self.switch_up:
            raise ParameterError(f"switch_down ({self.switch_down:g}) must be below switch_up ({self.switch_up:g})")
        self.fis = read_fis(self.file if self.file is not None else DEFAULT_SUPERVISOR)
        if len(self.fis.inputs) != 3 or len(self.fis.outputs) != 2:
            raise ParameterError(f"the supervisor FIS must have 3 inputs (pitch, roll, disturbance) and 2 outputs "
                                 f"(mode, config); {self.fis.name!r} has {len(self.fis.inputs)} and "
                                 f"{len(self.fis.outputs)}")
        self._ev = self.fis.evaluator(self.method, self.points)
        # a switch is allowed once t - t_switch >= dwell, with a tolerance for t = k * dt in floats
        self._dwell = self.dwell - 1e-9 * max(1.0, self.dwell)
        # the exact centroid is a kernel (compiled too); other methods evaluate the FIS in Python and decide
        # with the same kernel
        self.kernels = Kernels(output=supervisor_output, update=supervisor_update, work=2) \
            if self._ev.is_kernel else None

    @property
    def has_update(self) -> bool:
        return True

    def kernel_state(self) -> KernelState:
        fixed = (float(self.fixed_mode), float(self.fixed_config))
        choice = tuple(f if f >= 0 else float(v) for f, v in zip(fixed, (self.initial_mode, self.initial_config)))
        return KernelState((self._ev.F, fixed, self.switch_up, self.switch_down, self._dwell),
                           choice + (-math.inf, -math.inf))

    def start(self) -> None:
        super().start()
        self._x = self.kernel_run_state.d

    def output(self, t: float, pitch: float, roll: float, dist: float, frame_angle: float = 0.0) -> tuple:
        if self.kernels is not None:
            return super().output(t, pitch, roll, dist, frame_angle)
        if not hasattr(self, "_x"):
            self.start()
        if frame_angle != 0.0:
            pitch, roll = airframe_command(pitch, roll, frame_angle)
        y = supervisor_decide(self.kernel_run_state.P, t, self._x, self._ev(pitch, roll, dist))
        self._qf_w = y[4]
        return y[:4]

    def update(self, t: float, pitch: float, roll: float, dist: float, frame_angle: float = 0.0) -> None:
        if self.kernels is not None:
            return super().update(t, pitch, roll, dist, frame_angle)
        self._x = supervisor_update(t, self._x, self._qf_w, pitch, roll, dist, frame_angle)


@kernel
def supervisor_output(P, t, d, pitch, roll, dist, frame_angle):
    """(mode, config, mode_level, config_level) and the choices as work; d = (choices, their switch times)."""
    pb, rb = pitch, roll
    if frame_angle != 0.0:
        pb, rb = airframe_command(pitch, roll, frame_angle)
    return supervisor_decide(P, t, d, fis_exact_centroids(P[0], (pb, rb, dist)))


@kernel
def supervisor_decide(P, t, d, levels):
    """The choices the levels make, with hysteresis and dwell (see FlightSupervisor)."""
    F, fixed, up, down, dwell = P
    choice = [d[0], d[1]]
    for i in range(2):
        if fixed[i] >= 0.0:
            choice[i] = fixed[i]
        elif t - d[2 + i] < dwell:
            choice[i] = d[i]
        elif d[i] == 0.0 and levels[i] > up:
            choice[i] = 1.0
        elif d[i] == 1.0 and levels[i] < down:
            choice[i] = 0.0
    return choice[0], choice[1], levels[0], levels[1], (choice[0], choice[1])


@kernel
def supervisor_update(t, d, w, pitch, roll, dist, frame_angle):
    """Commit the choices; a changed one remembers when."""
    return (w[0], w[1], t if w[0] != d[0] else d[2], t if w[1] != d[1] else d[3])
