"""Linearization against analytic models and scipy's ZOH discretization; trim of the hover."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.signal import cont2discrete

from quadflow.runner.analysis.linearize import linearize
from quadflow.runner.analysis.signals import AnalysisError
from quadflow.runner.analysis.trim import trim

ROOT = Path(__file__).resolve().parents[2]

MSD = ROOT / "diagrams" / "analysis" / "mass_spring_damper.yaml"
MSD_ZOH = ROOT / "diagrams" / "analysis" / "msd_sampled.yaml"
HOVER = ROOT / "diagrams" / "analysis" / "hover.yaml"


def _order(sys, names):
    """Permutation putting the model's states in the order ``names``."""
    labels = list(sys.state_labels)
    return [labels.index(n) for n in names]


@pytest.mark.parametrize("m,c,k", [(2.0, 0.6, 8.0), (0.5, 3.0, 40.0)])
def test_mass_spring_damper_equals_the_analytic_model(m, c, k):
    sys = linearize(MSD, ["force.out"], ["pos.out", "vel.out", "net.out"],
                    overrides={"m": str(m), "c": str(c), "k": str(k)})
    p = _order(sys, ["pos/x[0]", "vel/x[0]"])
    A, B, C, D = sys.A[np.ix_(p, p)], sys.B[p], sys.C[:, p], sys.D
    # m x'' + c x' + k x = F with the state (x, v); the net force F - c v - k x is the third output
    np.testing.assert_allclose(A, [[0, 1], [-k / m, -c / m]], rtol=0, atol=1e-9)
    np.testing.assert_allclose(B, [[0], [1 / m]], rtol=0, atol=1e-9)
    np.testing.assert_allclose(C, [[1, 0], [0, 1], [-k, -c]], rtol=0, atol=1e-9)
    np.testing.assert_allclose(D, [[0], [0], [1]], rtol=0, atol=1e-9)
    assert sys.dt == 0


def test_zoh_sampled_plant_equals_cont2discrete():
    m, c, k, ts = 2.0, 0.6, 8.0, 0.05
    sys = linearize(MSD_ZOH, ["command.out"], ["pos.out", "sensor.out"], ts=ts)
    assert sys.dt == ts
    p = _order(sys, ["pos/x[0]", "vel/x[0]", "sensor/_x"])
    A, B, C = sys.A[np.ix_(p, p)], sys.B[p], sys.C[:, p]
    Ac = np.array([[0, 1], [-k / m, -c / m]])
    Bc = np.array([[0], [1 / m]])
    Ad, Bd, *_ = cont2discrete((Ac, Bc, np.eye(2), np.zeros((2, 1))), ts, method="zoh")
    # the plant's ZOH discretization, and the delay holding last sample's position
    np.testing.assert_allclose(A[:2, :2], Ad, rtol=0, atol=1e-10)
    np.testing.assert_allclose(B[:2], Bd, rtol=0, atol=1e-10)
    np.testing.assert_allclose(A[2], [1, 0, 0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(A[:2, 2], [0, 0], atol=0)
    np.testing.assert_allclose(C, [[1, 0, 0], [0, 0, 1]], atol=1e-12)
    np.testing.assert_allclose(sys.D, [[0], [0]], atol=1e-12)


def test_a_sample_time_off_the_diagram_rates_is_refused():
    with pytest.raises(AnalysisError, match="not a multiple"):
        linearize(MSD_ZOH, ["command.out"], ["pos.out"], ts=0.03)


def test_continuous_linearization_of_discrete_states_is_refused():
    with pytest.raises(AnalysisError, match="sensor.*--ts"):
        linearize(MSD_ZOH, ["command.out"], ["pos.out"])


def test_unknown_signal_names_the_choices():
    with pytest.raises(AnalysisError, match="did you mean pos.out"):
        linearize(MSD, ["force.out"], ["pos.outt"])


def test_trim_finds_the_hover_rotor_speed():
    op = trim(HOVER, {"throttle.out": None}, fix=["plant.x[0:3]"])
    m, g, c_t = 1.023, 9.81, 1.3555e-5     # Quad-Sim's vehicle (reference-model section 4)
    hover = math.sqrt(m * g / (4 * c_t))
    rpm = op.x[:4]                          # the motors come first in the plan
    np.testing.assert_allclose(rpm * 2 * math.pi / 60, hover, rtol=1e-9)
    # the throttle whose speed map (RPM = 80.584 u + 976.2, section 3) gives that speed
    np.testing.assert_allclose(op.info["inputs"]["throttle.out"], (hover * 60 / (2 * math.pi) - 976.2) / 80.584,
                               rtol=1e-9)
    assert op.info["max_residual"] < 1e-8


def test_trim_against_a_steady_wind_tilts_into_it():
    """A 0.8 N force along +x: the thrust must lean back by atan(F / (m g)) and grow to sqrt((m g)^2 + F^2)."""
    from quadflow.runner.analysis.linearize import analysis_plan
    from quadflow.runner.analysis.operating_point import PlanEvaluator
    from quadflow.runner.analysis.signals import resolve
    plan = analysis_plan(HOVER, {"wind_x": "0.8"})
    op = trim(plan, {"throttle.out": None}, fix=["plant.x[0:3]"])
    m, g, c_t, force = 1.023, 9.81, 1.3555e-5, 0.8
    np.testing.assert_allclose(op.x[:4] * 2 * math.pi / 60, math.sqrt(math.hypot(m * g, force) / (4 * c_t)),
                               rtol=1e-9)
    ev = PlanEvaluator(plan)
    ev.load(op)
    ev.outputs(op.time, every_rate=True)
    phi, theta, _psi = ev.read([resolve(plan, "plant.euler")])
    assert theta == pytest.approx(-math.atan(force / (m * g)), abs=1e-9)      # nose up: thrust leans to -x
    assert abs(phi) < 1e-6


PENDULUM = """
diagram: pendulum
parameters: {g_l: 9.81, b: 0.3, theta0: 0.0, u0: 0.0}
solver: {method: rk4, step: 0.001, stop: 1}
blocks:
  torque: {type: Constant, value: u0}
  sin: {type: MathFunction, function: sin}
  grav: {type: Gain, gain: -g_l}
  damp: {type: Gain, gain: -b}
  acc: {type: Sum, signs: "+++"}
  omega: {type: Integrator, initial: 0.0}
  theta: {type: Integrator, initial: theta0}
  height: {type: MathFunction, function: cos}
connections:
  - theta.out -> sin.in
  - sin.out -> grav.in
  - omega.out -> damp.in
  - grav.out -> acc.in1
  - damp.out -> acc.in2
  - torque.out -> acc.in3
  - acc.out -> omega.in
  - omega.out -> theta.in
  - theta.out -> height.in
log: [theta.out]
"""


def _pendulum_rhs(x, u, g_l=9.81, b=0.3):
    """theta'' = -g/l sin(theta) - b omega + u, and the output cos(theta), written here from the equations."""
    theta, omega = x
    return np.array([omega, -g_l * math.sin(theta) - b * omega + u]), np.array([math.cos(theta)])


@pytest.mark.parametrize("theta0", [0.0, 0.6, 1.2, 2.0, -2.9])
def test_a_nonlinear_plant_linearized_at_several_operating_points(write, theta0):
    """A pendulum held at theta0 by the torque u0 = g/l sin(theta0) (an equilibrium, so the operating point
    is the initial state): A, B, C, D against the hand-derived Jacobian and against central differences of the
    equations written in the test (not the engine's own differencing)."""
    g_l, b = 9.81, 0.3
    u0 = g_l * math.sin(theta0)
    path = write("pendulum.yaml", PENDULUM)
    sys = linearize(path, ["torque.out"], ["height.out"], overrides={"theta0": repr(theta0), "u0": repr(u0)})
    p = _order(sys, ["theta/x[0]", "omega/x[0]"])
    A, B, C, D = sys.A[np.ix_(p, p)], sys.B[p], sys.C[:, p], sys.D
    x0 = np.array([theta0, 0.0])
    np.testing.assert_allclose(A, [[0, 1], [-g_l * math.cos(theta0), -b]], rtol=0, atol=1e-7)
    np.testing.assert_allclose(B, [[0], [1]], rtol=0, atol=1e-7)
    np.testing.assert_allclose(C, [[-math.sin(theta0), 0]], rtol=0, atol=1e-7)
    np.testing.assert_allclose(D, [[0]], rtol=0, atol=1e-9)
    h = 1e-6                                  # central differences of the equations, column by column
    fd_A = np.column_stack([(_pendulum_rhs(x0 + h * e, u0)[0] - _pendulum_rhs(x0 - h * e, u0)[0]) / (2 * h)
                            for e in np.eye(2)])
    fd_C = np.column_stack([(_pendulum_rhs(x0 + h * e, u0)[1] - _pendulum_rhs(x0 - h * e, u0)[1]) / (2 * h)
                            for e in np.eye(2)])
    fd_B = ((_pendulum_rhs(x0, u0 + h)[0] - _pendulum_rhs(x0, u0 - h)[0]) / (2 * h)).reshape(2, 1)
    np.testing.assert_allclose(A, fd_A, rtol=0, atol=1e-6)
    np.testing.assert_allclose(B, fd_B, rtol=0, atol=1e-6)
    np.testing.assert_allclose(C, fd_C, rtol=0, atol=1e-6)


def test_zero_crossing_modes_are_no_states_of_the_linear_model():
    """A continuous Saturation (inside its limits) in a unity loop around 1/(s + 1), and a limited integrator
    (away from its limits) after it: the modes both keep as states are left out; A, B, C by hand:
    x1' = -2 x1 + u, x2' = x1, y = x2."""
    from quadflow.runner.api import load
    diagram = load({"diagram": "modes", "solver": {"method": "rk4", "step": 0.01, "stop": 1.0},
                    "blocks": {"u": {"type": "Constant", "value": 0.0}, "s": {"type": "Sum", "signs": "+-"},
                               "sat": {"type": "Saturation", "upper": 1.0, "lower": -1.0},
                               "p": {"type": "TransferFunction", "num": [1.0], "den": [1.0, 1.0]},
                               "int": {"type": "Integrator", "upper": 10.0, "lower": -10.0}},
                    "connections": ["u.out -> s.in1", "p.out -> s.in2", "s.out -> sat.in", "sat.out -> p.in",
                                    "p.out -> int.in"], "log": ["int.out"]})
    sys = linearize(diagram, inputs=["u.out"], outputs=["int.out"])
    assert sys.nstates == 2
    order = np.argsort([name.startswith("int") for name in sys.state_labels])       # p first, then int
    A = np.asarray(sys.A)[np.ix_(order, order)]
    np.testing.assert_allclose(A, [[-2.0, 0.0], [1.0, 0.0]], atol=1e-9)
    np.testing.assert_allclose(np.asarray(sys.B)[order], [[1.0], [0.0]], atol=1e-9)
    np.testing.assert_allclose(np.asarray(sys.C)[:, order], [[0.0, 1.0]], atol=1e-9)
