"""If / Switch Case action subsystems and Merge imported from Simulink files (.mdl text, .slx in both layouts):
the action subsystem an enabled subsystem whose enable is its If / Switch Case output, the Action Port's
InitializeStates its states_when_enabling, each Merge's action inputs wired from its sources' action signals;
run in both tiers (the conftest compares them bit for bit) against values worked out by hand (sl_models.py,
action_model's docstring). What cannot import is refused naming the Simulink path and why."""
from __future__ import annotations


import numpy as np
import pytest

import quadflow
from quadflow.runner.cli import main
from quadflow.runner.simulink.importer import import_simulink

import sl_models as M



def _reference(t: np.ndarray) -> dict:
    """action_model() by hand: the If's branches switch at the major steps 0.5 and 1.25 (t on the 0.01 grid);
    trunc(4 t) changes at 0.25, 0.5 and 1."""
    if_merged = np.where(t < 0.5, t, np.where(t < 1.25, 2 * t, 0.5 + (t - 1.25)))
    case_merged = np.where(t < 0.25, 10.0, np.where(t < 0.5, t - 0.25, np.where(t < 1.0, 20.0, t - 1.0)))
    return {"if_merged": if_merged, "case_merged": case_merged}


@pytest.mark.both_tiers
@pytest.mark.parametrize("fmt,layout", [("slx", "one"), ("slx", "split"), ("mdl", "names"), ("mdl", "sid")])
def test_if_and_switch_case_action_subsystems_merged_run_as_simulink_does(tmp_path, fmt, layout):
    result = import_simulink(M.write_model(M.action_model(), tmp_path, fmt, layout), tmp_path / "out")
    assert result.refused == []
    text = result.diagram.read_text()
    assert 'If: {type: If, inputs: 1, if_expression: "u1 < 0.5 | u1 >= 1.25"}' in text
    assert "Switch_Case: {type: SwitchCase, cases: [[0], [2, 3]]}" in text
    assert 'Accumulate: {type: "Accumulate.yaml", states_when_enabling: held, enable: "If.out1"}' in text
    assert 'Restart: {type: "Restart.yaml", states_when_enabling: reset, enable: "Switch_Case.out3"}' in text
    assert '"If.out2 -> Merge.act2"' in text and '"Switch_Case.out3 -> Merge_Cases.act3"' in text
    report = (tmp_path / "out" / "import-report.md").read_text()
    assert "action subsystem 'Accumulate'" in report and "actions/Accumulate/Action Port" in report
    res = quadflow.simulate(result.diagram)
    assert res.status == "completed", res.error
    want = _reference(res.time)
    for name, ref in want.items():
        np.testing.assert_allclose(res[f"{name}.in1"], ref, rtol=0, atol=1e-12, err_msg=name)


def test_what_the_action_import_cannot_translate_is_refused_naming_the_path(tmp_path):
    result = import_simulink(M.write_model(M.refused_action_model(), tmp_path, "mdl", "names"), tmp_path / "out")
    why = {p: r for p, _, r in result.refused}
    assert sorted(why) == ["refusals/From gain", "refusals/From trigger", "refusals/Half case", "refusals/Sum if"]
    assert "its input 2 is driven by 'Plain.out', not by an output of an action or enabled subsystem" \
        in why["refusals/From gain"]
    assert "its input 2 is driven by 'Sampled.y'" in why["refusals/From trigger"]
    assert "'u1 + 1' in 'u1 + 1 > 0' is not allowed" in why["refusals/Sum if"]
    assert "CaseConditions item '1.5': expected integers" in why["refusals/Half case"]
    assert main(["check", str(result.diagram)]) == 2
