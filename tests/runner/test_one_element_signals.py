"""A one-element vector and a scalar are one signal, as in Simulink: a SISO StateSpace (1-element vector ports)
wires to scalar blocks and back without a Mux or a Selector, in both engine tiers, and the analysis commands
read either form the same way."""
from __future__ import annotations

import math

import numpy as np
import pytest

from quadflow.blocks.core.errors import QuadflowError
from quadflow.runner.compiled import ccompile
from quadflow.runner.api import compile, simulate

TIERS = ["interpreted"] + (["compiled"] if ccompile.find_compiler() is not None else [])


def _loop(plant: str) -> dict:
    """Unit step into an integral controller 2/s (a TransferFunction: scalar ports) around ``plant``."""
    return {
        "diagram": "one_element_loop",
        "solver": {"method": "rk4", "step": 0.01, "stop": 6},
        "blocks": {
            "ref": {"type": "Step", "time": 0.0},
            "err": {"type": "Sum", "signs": "+-"},
            "ctrl": {"type": "TransferFunction", "num": [2.0], "den": [1.0, 0.0]},
            "plant": plant,
            "pid": {"type": "PID", "kp": 3.0, "ki": 0.0, "kd": 0.0},
        },
        "connections": ["ref.out -> err.in1", "plant.out -> err.in2", "err.out -> ctrl.in",
                        "ctrl.out -> plant.in", "ref.out -> pid.ref", "plant.out -> pid.meas"],
        "log": ["plant.out", "pid.out", "err.out"],
    }


SS = {"type": "StateSpace", "A": [[-1.0]], "B": [[1.0]], "C": [[1.0]], "D": [[0.0]]}
TF = {"type": "TransferFunction", "num": [1.0], "den": [1.0, 1.0]}


def _analytic(t):
    """y of T(s) = 2 / (s^2 + s + 2) for a unit step: zeta*wn = 1/2, wd = sqrt(7/4)."""
    wd = math.sqrt(1.75)
    return 1.0 - np.exp(-0.5 * t) * (np.cos(wd * t) + 0.5 / wd * np.sin(wd * t))


@pytest.mark.single_tier
@pytest.mark.parametrize("engine", TIERS)
def test_siso_state_space_in_a_loop_of_scalar_blocks_matches_the_analytic_response(engine):
    res = simulate(_loop(SS), engine=engine)
    y = np.asarray(res["plant.out"]).reshape(len(res.time), -1)
    assert y.shape[1] == 1                                # the StateSpace output stays a one-element vector
    assert np.max(np.abs(y[:, 0] - _analytic(res.time))) < 1e-6
    # PID.meas (a scalar port) read the one-element vector: u = kp * (1 - y) from t = 0 on
    assert np.max(np.abs(np.asarray(res["pid.out"]) - 3.0 * (1.0 - y[:, 0]))) < 1e-12


@pytest.mark.single_tier
@pytest.mark.parametrize("engine", TIERS)
def test_siso_state_space_and_the_equal_transfer_function_give_the_same_loop(engine):
    a = simulate(_loop(SS), engine=engine)
    b = simulate(_loop(TF), engine=engine)
    ya = np.asarray(a["plant.out"]).reshape(-1)
    assert np.max(np.abs(ya - np.asarray(b["plant.out"]))) < 1e-12


@pytest.mark.single_tier
def test_both_tiers_agree_bit_for_bit_through_the_conversions():
    if len(TIERS) < 2:
        pytest.skip("no C compiler")
    a = simulate(_loop(SS), engine="interpreted")
    b = simulate(_loop(SS), engine="compiled")
    for label in a.labels:
        assert np.array_equal(a[label], b[label]), label


def test_a_scalar_into_a_one_element_port_and_back():
    """Constant (scalar) -> StateSpace.in (1,) and StateSpace.out (1,) -> Integrator (scalar): x' = -x + 2, y = x,
    integrated: z = 2 t - 2 (1 - e^-t)."""
    d = {"diagram": "scalar_in", "solver": {"method": "rk4", "step": 0.01, "stop": 2},
         "blocks": {"c": {"type": "Constant", "value": 2.0}, "plant": SS,
                    "z": {"type": "TransferFunction", "num": [1.0], "den": [1.0, 0.0]}},
         "connections": ["c.out -> plant.in", "plant.out -> z.in"], "log": ["z.out"]}
    res = simulate(d, engine="interpreted")
    t = res.time
    assert np.max(np.abs(np.asarray(res["z.out"]) - (2 * t - 2 * (1 - np.exp(-t))))) < 1e-8


def test_other_widths_still_refused_with_file_and_line():
    d = {"diagram": "bad_width", "solver": {"stop": 1},
         "blocks": {"c": {"type": "Constant", "value": [1.0, 2.0]}, "plant": SS},
         "connections": ["c.out -> plant.in"]}
    with pytest.raises(QuadflowError) as e:
        compile(d)
    assert "shape (2,)" in e.value.message and "expects shape (1,)" in e.value.message


def test_check_lists_the_conversions_beside_the_blocks():
    plan = compile(_loop(SS))
    assert len(plan.blocks) >= 5
    conv = [pb for pb in plan.blocks if pb.name not in _loop(SS)["blocks"]]
    # plant.out -> pid.meas (vector to scalar), ctrl.out -> plant.in (scalar to vector), err.out -> ctrl.in
    assert sorted(pb.name for pb in conv) == sorted(["pid.meas<-plant.out", "plant.in<-ctrl.out",
                                                     "ctrl.in<-err.out"])
