"""Simulink's Stop Simulation (BlockType Stop) and Assertion (BlockType Assertion: Enabled,
StopWhenAssertionFail) imported from the project's own model files (.mdl text by names and by SID, .slx in both
layouts) to StopSimulation and Assertion (blocks/general/run_control.py), and run in both tiers (the conftest
compares them bit for bit) against times worked out by hand."""
from __future__ import annotations


import numpy as np
import pytest

import quadflow
from quadflow.runner.simulink.importer import import_simulink

import sl_models as M


def _compare(name: str, relop: str, const: str) -> dict:
    return {"type": "Reference", "name": name, "params": {
        "SourceBlock": "simulink/Logic and Bit\nOperations/Compare\nTo Constant",
        "SourceType": "Compare To Constant", "relop": relop, "const": const}, "instance": True}


def run_control_model() -> dict:
    """A clock on a fixed step of 0.1 s (ode1, stop time 2): 'Late' (t > 0.55) into a Stop block, so the run
    ends at t = 0.6; 'Early' (t < 0.35) into an Assertion that only warns (StopWhenAssertionFail off), failing
    at 0.4, 0.5 and 0.6; a disabled Assertion (Enabled off) on a zero constant, which does nothing; a default
    Assertion (left to Simulink's defaults: on, on) on 'Always' (t >= 0), which holds."""
    return {"name": "run_control", "config": {"SolverType": "Fixed-step", "Solver": "ode1", "FixedStep": "0.1",
                                              "StopTime": "2"},
            "blocks": [
                M.blk("Clock", "Clock"),
                _compare("Late", ">", "0.55"), _compare("Early", "<", "0.35"), _compare("Always", ">=", "0"),
                {"type": "Stop", "name": "Stop\nSimulation", "ports": (1, 0), "params": {}},
                {"type": "Assertion", "name": "Early check", "ports": (1, 0),
                 "params": {"Enabled": "on", "StopWhenAssertionFail": "off"}},
                M.blk("Constant", "Zero", Value="0"),
                {"type": "Assertion", "name": "Off", "ports": (1, 0), "params": {"Enabled": "off"}},
                {"type": "Assertion", "name": "Holds", "ports": (1, 0), "params": {}},
                {"type": "Outport", "name": "t", "params": {"Port": "1"}},
            ],
            "lines": [("Clock", 1, [("Late", 1), ("Early", 1), ("Always", 1), ("t", 1)]),
                      ("Late", 1, [("Stop\nSimulation", 1)]), ("Early", 1, [("Early check", 1)]),
                      ("Zero", 1, [("Off", 1)]), ("Always", 1, [("Holds", 1)])]}



@pytest.mark.both_tiers
@pytest.mark.parametrize("fmt,layout", [("mdl", "names"), ("mdl", "sid"), ("slx", "one"), ("slx", "split")])
def test_stop_and_assertion_import_and_end_the_run_as_simulink_does(tmp_path, fmt, layout):
    result = import_simulink(M.write_model(run_control_model(), tmp_path, fmt, layout), tmp_path / "out")
    assert result.refused == []
    text = result.diagram.read_text()
    assert "Stop_Simulation: {type: StopSimulation}" in text
    assert "Early_check: {type: Assertion, enabled: true, stop_when_assertion_fails: false, sample_time: -1}" in text
    assert '"Off": {type: Assertion, enabled: false, stop_when_assertion_fails: true, sample_time: -1}' in text
    assert "Holds: {type: Assertion, enabled: true, stop_when_assertion_fails: true, sample_time: -1}" in text
    for engine in ("interpreted", "compiled"):
        res = quadflow.simulate(result.diagram, engine=engine)
        assert res.status == "completed" and res.stopped_at == 0.6
        np.testing.assert_allclose(res.time, np.arange(7) / 10, rtol=0, atol=1e-15)
        np.testing.assert_allclose(res["t.in1"], np.arange(7) / 10, rtol=0, atol=1e-15)
        assert res.extra["notes"] == [
            "Stop_Simulation (StopSimulation): stop requested at t = 0.6 s; the run ended there",
            "warning: Early_check (Assertion): assertion failed at t = 0.4 s and at 2 later major steps; the run "
            "went on (stop_when_assertion_fails: false)"]


def test_an_assertion_callback_is_not_run_and_the_import_says_so(tmp_path):
    desc = run_control_model()
    desc["blocks"][8]["params"]["AssertionFailFcn"] = "disp('failed')"
    result = import_simulink(M.write_model(desc, tmp_path, "mdl", "names"), tmp_path / "out")
    report = (tmp_path / "out" / "import-report.md").read_text()
    assert "its AssertionFailFcn callback (\"disp('failed')\", MATLAB code) is not run" in report
    assert result.refused == []
