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

TS = 1 / 350


def run(block, *inputs, ts=TS):
    """Drive a discrete block as the engine does: output then update at t = k ts; returns the outputs."""
    block.start()
    outs = []
    for k in range(len(inputs[0])):
        args = tuple(x[k] for x in inputs)
        outs.append(block.output(k * ts, *args))
        block.update(k * ts, *args)
    return outs


# ------------------------------------------------------------------------- covariance parameters (_psd)

def test_a_covariance_of_unit_entries_is_checked_to_1e_12_absolute():
    """The symmetry and semi-definiteness tolerances are 1e-12 times the larger of 1 and the largest entry: for
    entries of at most 1 that is 1e-12 absolute. An asymmetry of 1.5e-12 is refused, 0.5e-12 accepted; a
    smallest eigenvalue of -1.5e-12 refused, of exactly -1e-12 (the bound itself) accepted."""
    with pytest.raises(ParameterError, match="symmetric"):
        KalmanAngle(Q=[[1.0, 1.5e-12, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    KalmanAngle(Q=[[1.0, 0.5e-12, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    with pytest.raises(ParameterError, match="semi-definite"):
        KalmanAngle(Q=[1e-6, 1e-2, -1.5e-12])
    KalmanAngle(Q=[1e-6, 1e-2, -1e-12])          # eigvalsh of a diagonal matrix is its diagonal, exactly


def test_a_large_covariance_is_checked_relative_to_its_largest_entry():
    """With a largest entry of 1e6 the tolerance is 1e-6: an asymmetry of 5e-7 passes, 2e-6 does not."""
    KalmanAngle(Q=[[1e6, 5e-7, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    with pytest.raises(ParameterError, match="symmetric"):
        KalmanAngle(Q=[[1e6, 2e-6, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])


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
