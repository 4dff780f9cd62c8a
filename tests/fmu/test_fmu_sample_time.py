"""The FMU block takes ``sample_time`` like every other block (the Co-Simulation communication step); ``step``,
its former name, is still accepted; the two together, or either for Model Exchange, are refused with the name
given; a misspelt key suggests sample_time."""
from __future__ import annotations

import numpy as np
import pytest

from quadflow.blocks.core.errors import QuadflowError
from quadflow.fmu.block import FMU
from quadflow.runner.api import compile, simulate

LAG = """
diagram: lag_cs
solver: {method: rk4, step: 0.001, stop: 0.2}
blocks:
  u: {type: Constant, value: 1}
  plant: {type: FMU, file: FILE, kind: cs, KEY: 1/350, parameters: {tau: 0.5}}
connections:
  - u.out -> plant.u
log: [plant.y]
"""


@pytest.mark.parametrize("key", ["lag2", "lag3"])
def test_sample_time_is_the_communication_step(fmus, key):
    blk = FMU(name="p", file=str(fmus[key]), sample_time=1 / 350)
    assert blk.sample_time.period == pytest.approx(1 / 350)
    assert FMU(name="p", file=str(fmus[key]), step=1 / 350).sample_time == blk.sample_time


def test_sample_time_and_step_run_alike(fmus, write):
    runs = {}
    for key in ("sample_time", "step"):
        path = write(f"{key}.yaml", LAG.replace("FILE", str(fmus["lag2"])).replace("KEY", key))
        runs[key] = simulate(path, engine="interpreted")
    assert np.array_equal(runs["sample_time"]["plant.y"], runs["step"]["plant.y"])
    t = runs["sample_time"].time
    # held between hits of 1/350 s: the value changes only at multiples of the communication step
    changes = t[1:][np.diff(runs["sample_time"]["plant.y"]) != 0]
    assert np.allclose(np.round(changes * 350), changes * 350, atol=1e-9)


def test_both_names_refused(fmus):
    with pytest.raises(QuadflowError, match="former name of 'sample_time'"):
        FMU(name="p", file=str(fmus["lag2"]), sample_time=0.01, step=0.01)


def test_model_exchange_refuses_sample_time_by_its_name(fmus):
    with pytest.raises(QuadflowError, match="parameter 'sample_time': only for Co-Simulation"):
        FMU(name="p", file=str(fmus["lag2"]), kind="me", sample_time=0.01)


def test_a_misspelt_sample_time_suggests_sample_time_first(fmus, write):
    path = write("bad.yaml", LAG.replace("FILE", str(fmus["lag2"])).replace("KEY", "sampletime"))
    with pytest.raises(QuadflowError) as e:
        compile(path)
    assert e.value.line == 5 and "did you mean sample_time" in e.value.message
