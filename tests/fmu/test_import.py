"""The FMU block (issue 7, import): FMI 2 and 3, Co-Simulation and Model Exchange, against analytic solutions;
every bad-FMU case with its message and no instance or folder left behind; the CLI's `fmu info`."""
from __future__ import annotations

import gc
import math
import zipfile
from pathlib import Path

import numpy as np
import pytest
from cc_available import no_compiler

from quadflow.blocks.core.errors import FMUError, QuadflowError, SimulationError
from quadflow.fmu import block as fb
from quadflow.fmu.block import FMU
from quadflow.fmu.build import build_fmu
from quadflow.fmu.info import port_name, port_names, read_fmu
from fmu_models import guid_of, model_description, rezip
from quadflow.runner.api import compile, simulate
from quadflow.runner.interpreted.engine import Simulation

LAG_CS = """
diagram: lag_cs
parameters: {tau: 0.5}
solver: {method: rk4, step: 0.001, stop: 2}
blocks:
  u: {type: Constant, value: 1}
  plant: {type: FMU, file: FILE, kind: cs, step: 0.001, parameters: {tau: tau}}
connections:
  - u.out -> plant.u
log: [plant.y, plant.steps]
"""


def diagram(write, text: str, fmu: Path, name: str = "d.yaml") -> Path:
    return write(name, text.replace("FILE", str(fmu)))


# ------------------------------------------------------------------------------------------- the test FMUs

def test_test_fmus_validate_and_run_in_fmpy(fmus):
    from fmpy import simulate_fmu
    from fmpy.validation import validate_fmu
    for key, path in fmus.items():
        assert validate_fmu(str(path)) == [], key
    for key in ("lag2", "lag3"):
        for kind in ("CoSimulation", "ModelExchange"):
            r = simulate_fmu(str(fmus[key]), fmi_type=kind, stop_time=1.0, start_values={"u": 1.0, "tau": 0.5})
            assert abs(r["y"][-1] - (1 - math.exp(-2.0))) < (1e-12 if kind == "CoSimulation" else 1e-4), (key, kind)
    for key in ("ball2", "ball3"):
        r = simulate_fmu(str(fmus[key]), stop_time=1.0)
        assert r["bounces"][-1] == 1   # the first bounce is at sqrt(2/9.81) = 0.45 s
    for key in ("ramp2", "ramp3"):
        r = simulate_fmu(str(fmus[key]), stop_time=1.0)
        assert abs(r["x"][-1]) < 1e-9


# --------------------------------------------------------------------------------------------- Co-Simulation

@pytest.mark.parametrize("key", ["lag2", "lag3"])
def test_cs_lag_is_exact(fmus, write, key, no_leaks):
    res = simulate(diagram(write, LAG_CS, fmus[key]))
    t = res.time
    y = res["plant.y"]
    assert t[-1] == 2.0 and len(t) == 2001
    assert np.max(np.abs(y - (1 - np.exp(-t / 0.5)))) < 1e-9
    assert y[0] == 0.0                                   # output at t = 0 from the initialization
    assert np.array_equal(res["plant.steps"], np.arange(2001.0))   # one doStep per tick, none at the end


@pytest.mark.parametrize("key", ["lag2", "lag3"])
def test_cs_step_defaults_to_default_experiment_and_is_the_sample_time(fmus, key):
    blk = FMU(name="p", file=str(fmus[key]))
    assert blk.sample_time.period == pytest.approx(0.001) and str(blk.sample_time).startswith("discrete 1/1000")
    assert [p.name for p in blk.inputs] == ["u"] and [p.name for p in blk.outputs] == ["y", "steps"]
    assert not blk.inputs[0].feedthrough                      # acts at the next sample
    assert blk.outputs[0].unit == "" and blk.inputs[0].optional and blk.inputs[0].default == 0.0
    blk2 = FMU(name="p", file=str(fmus[key]), step=1 / 350)
    assert blk2.sample_time.period == pytest.approx(1 / 350)


def test_cs_in_a_closed_loop_with_a_multirate_tick(fmus, write, no_leaks):
    """A proportional loop around the Co-Simulation lag at a step that is not the solver's: no algebraic loop,
    and the discrete closed loop follows its exact recurrence."""
    text = """
    diagram: loop
    solver: {method: rk4, step: 0.001, stop: 1}
    blocks:
      r: {type: Constant, value: 1}
      e: {type: Sum, signs: "+-"}
      k: {type: Gain, gain: 4}
      plant: {type: FMU, file: FILE, step: 1/350, parameters: {tau: 0.2}}
    connections:
      - r.out -> e.in1
      - plant.y -> e.in2
      - e.out -> k.in
      - k.out -> plant.u
    log: [plant.y]
    """
    res = simulate(diagram(write, text, fmus["lag2"]))
    a = math.exp(-(1 / 350) / 0.2)
    y, expected = 0.0, [0.0]
    for _ in range(350):
        u = 4 * (1 - y)
        y = u + (y - u) * a
        expected.append(y)
    hits = np.isclose(res.time * 350, np.round(res.time * 350), atol=1e-9, rtol=0)
    got = res["plant.y"][hits]
    assert np.max(np.abs(got - np.array(expected))) < 1e-12


@pytest.mark.parametrize("key", ["lag2", "lag3"])
def test_cs_save_and_restore_state(fmus, key, no_leaks):
    blk = FMU(name="p", file=str(fmus[key]), parameters={"tau": 0.5})
    blk.start()
    try:
        h = 0.001
        for k in range(10):
            blk.update(k * h, 1.0)
        saved_y = blk.output(10 * h, 1.0)
        token = blk.save_state()
        for k in range(10, 20):
            blk.update(k * h, 1.0)
        assert blk.output(20 * h, 1.0) != saved_y
        blk.restore_state(token)
        assert blk.output(10 * h, 1.0) == saved_y
        blk.update(10 * h, 1.0)                # the FMU continues from the restored time
        assert blk.output(11 * h, 1.0)[0] == pytest.approx(1 - math.exp(-11 * h / 0.5), abs=1e-12)
        with pytest.raises(FMUError, match="token"):
            blk.restore_state(object())
    finally:
        blk.finish()
    with pytest.raises(FMUError, match="running instance"):
        blk.save_state()


def test_restore_state_resends_inputs(fmus, no_leaks):
    """The block skips re-sending an unchanged input; after a restore the FMU may hold another one."""
    blk = FMU(name="p", file=str(fmus["lag2"]), parameters={"tau": 0.5}, outputs="y")
    blk.start()
    try:
        h = 0.001
        blk.update(0.0, 0.0)
        token = blk.save_state()          # the FMU holds u = 0
        blk.update(h, 1.0)
        blk.restore_state(token)          # u = 0 again inside the FMU
        blk.update(h, 1.0)                # so u = 1 must be sent again
        assert blk.output(2 * h, 1.0) == pytest.approx(1 - math.exp(-h / 0.5), abs=1e-15)
    finally:
        blk.finish()


def test_save_state_refused_without_the_capability(fmus, tmp_path, no_leaks):
    xml = model_description("lag", "2.0", ("cs", "me"), can_get_set_state=False)
    path = rezip(fmus["lag2"], tmp_path / "nostate.fmu", replace={"modelDescription.xml": xml.encode()})
    blk = FMU(name="p", file=str(path))
    blk.start()
    try:
        with pytest.raises(FMUError, match="canGetAndSetFMUstate is false"):
            blk.save_state()
    finally:
        blk.finish()


# --------------------------------------------------------------------------------------------- Model Exchange

def ball_times(g=9.81, e=0.8, h0=10.0, stop=8.0):
    t = math.sqrt(2 * h0 / g)
    out = [t]
    v = g * t
    while True:
        v *= e
        t += 2 * v / g
        if t > stop:
            return out
        out.append(t)


BALL = """
diagram: ball
solver: {method: METHOD, step: 0.01, stop: 8}
blocks:
  ball: {type: FMU, file: FILE, parameters: {h: 10, e: 0.8, g: 9.81}}
log: [ball.h, ball.v, ball.bounces]
"""


@pytest.mark.parametrize("key", ["ball2", "ball3"])
@pytest.mark.parametrize("method", ["rk4", "dopri5"])
def test_me_ball_bounce_times(fmus, write, key, method, no_leaks):
    plan = compile(diagram(write, BALL.replace("METHOD", method), fmus[key]))
    blk = plan.block("ball").block
    assert blk.num_states == 2 and blk.zero_crossing_directions == (0,)
    sim = Simulation(plan)
    res = sim.run()
    assert res.ok, res.error
    expected = ball_times()
    got = [t for t, _ in sim.events]
    assert len(got) == len(expected)
    # each bounce located within the solver's zero_crossing_tol (1e-10 s) after its time; a bounce located
    # d late starts the next flight d late with e g d more speed, 2 e d more flight: (1 + 2 e) d on every later one
    tol, e = 1e-10, 0.8
    for k, (a, b) in enumerate(zip(got, expected)):
        assert 0.0 <= a - b <= tol * (1 + (1 + 2 * e) * k) + 4 * math.ulp(b), (k, a - b)
    assert res["ball.h"].min() > -1e-9
    assert res["ball.bounces"][-1] == len(expected)


@pytest.mark.parametrize("key", ["lag2", "lag3"])
def test_me_lag_through_rk4(fmus, write, key, no_leaks):
    text = LAG_CS.replace("kind: cs, step: 0.001", "kind: me").replace("step: 0.001, stop: 2",
                                                                       "step: 0.01, stop: 2")
    res = simulate(diagram(write, text, fmus[key]))
    err = np.max(np.abs(res["plant.y"] - (1 - np.exp(-res.time / 0.5))))
    assert err < 1e-9       # RK4 at h/tau = 0.02
    assert err > 0          # it really is the diagram's solver integrating


@pytest.mark.parametrize("key", ["ramp2", "ramp3"])
def test_me_time_event_at_and_between_major_steps(fmus, write, key, no_leaks):
    text = """
    diagram: ramp
    solver: {method: rk4, step: 0.01, stop: 1}
    blocks:
      r: {type: FMU, file: FILE, parameters: {t_switch: TS}}
    log: [r.x]
    """
    res = simulate(diagram(write, text.replace("TS", "0.5"), fmus[key]))
    x = res["r.x"]
    assert abs(x[50] - 0.5) < 1e-12 and abs(x[-1]) < 1e-12
    assert np.max(np.abs(x - np.where(res.time < 0.5, res.time, 1 - res.time))) < 1e-12
    # a time event between major steps is handled at nextEventTime itself (the step is split there):
    # x(1) = 2 t_switch - 1 exactly (before issue 11 it was handled at the next major step, 0.51, giving 0.02)
    res = simulate(diagram(write, text.replace("TS", "0.505"), fmus[key], "d2.yaml"))
    assert abs(res["r.x"][-1] - 0.01) < 1e-12


def test_me_save_state_restores_discrete_state(fmus, no_leaks):
    blk = FMU(name="b", file=str(fmus["ball2"]), parameters={"h": 1.0})
    blk.start()
    try:
        x = tuple(blk.initial_state())
        token = blk.save_state()
        x = blk.on_zero_crossing(0.45, (-1e-9, -4.4), 0)    # a bounce: v := -e v, bounces := 1
        assert x[0] == 0.0 and x[1] == pytest.approx(0.7 * 4.4)
        assert blk.output(0.45, x)[2] == 1.0
        blk.restore_state(token)
        assert blk.output(0.0, (1.0, 0.0))[2] == 0.0
    finally:
        blk.finish()


# ----------------------------------------------------------------------------------- ports and parameters

def test_port_naming_rule():
    assert port_name("u") == "u" and port_name("_x1") == "_x1"
    assert port_name("der(x)") == "der_x"
    assert port_name("body.pos[2]") == "body_pos_2"
    assert port_name("2nd") == "v_2nd" and port_name("((") == "v_"
    assert port_names(["a.b", "a_b", "a(b)"]) == ["a_b", "a_b_2", "a_b_3"]


def test_inputs_and_outputs_select_variables(fmus):
    blk = FMU(name="p", file=str(fmus["lag2"]), kind="me", outputs="y, der(y)", inputs="")
    assert [p.name for p in blk.outputs] == ["y", "der_y"]
    assert blk.outputs[1].doc.startswith("FMU variable der(y)")
    assert blk.inputs == ()
    blk = FMU(name="p", file=str(fmus["lag2"]), kind="me", outputs="der_y")   # port names work too
    assert [p.name for p in blk.outputs] == ["der_y"] and blk.inputs[0].feedthrough   # der(y) reads u
    with pytest.raises(FMUError, match=r"parameter 'outputs': FMU .*lag2.fmu has no variable 'z' \(its outputs: y, steps\)"):
        FMU(name="p", file=str(fmus["lag2"]), outputs="z")
    with pytest.raises(FMUError, match="'tau' of FMU .* is not an input"):
        FMU(name="p", file=str(fmus["lag2"]), inputs="tau")


def test_units_and_start_values_come_from_the_model_description(fmus):
    blk = FMU(name="b", file=str(fmus["ball3"]))
    assert [(p.name, p.unit) for p in blk.outputs] == [("h", "m"), ("v", "m/s"), ("bounces", "")]
    assert blk.initial_state() == [1.0, 0.0]
    blk = FMU(name="b", file=str(fmus["ball3"]), parameters={"h": 2.5})
    blk.start()
    try:
        assert blk.initial_state() == [2.5, 0.0]
    finally:
        blk.finish()


@pytest.mark.parametrize("mapping, message", [
    ({"nope": 1}, r"has no variable 'nope' \(settable: u?.*tau, fail_after, discard_after\)"),
    ({"der(y)": 1}, r"variable 'der\(y\)' of FMU .* cannot be set \(causality local, variability continuous, "
                    r"initial calculated\)"),
    ({"steps": 1}, r"variable 'steps' .* cannot be set \(causality output"),
    ({"time": 1}, r"'time' .* cannot be set \(causality independent"),
    ({"tau": True}, r"variable 'tau' is Real; got True"),
])
def test_bad_parameters_are_clear_errors(fmus, mapping, message):
    with pytest.raises(FMUError, match=message):
        FMU(name="p", file=str(fmus["lag2"]), parameters=mapping)


def test_bad_parameter_in_yaml_names_file_and_line(fmus, write):
    path = diagram(write, LAG_CS.replace("{tau: tau}", "{tau: tau, nope: 2}"), fmus["lag2"])
    with pytest.raises(FMUError) as info:
        compile(path)
    msg = str(info.value)
    assert msg.startswith(f"{path}:6: block 'plant': parameter 'parameters': FMU ")
    assert "has no variable 'nope'" in msg


def test_step_is_refused_for_model_exchange(fmus):
    with pytest.raises(QuadflowError, match="parameter 'step': only for Co-Simulation"):
        FMU(name="p", file=str(fmus["lag2"]), kind="me", step=0.01)
    with pytest.raises(FMUError, match=r"parameter 'kind': FMU .*ball2.fmu has no Co-Simulation interface "
                                       r"\(it has Model Exchange\)"):
        FMU(name="p", file=str(fmus["ball2"]), kind="cs")


# ------------------------------------------------------------------------------------------------ bad FMUs

def test_missing_file(write, tmp_path):
    path = diagram(write, LAG_CS, tmp_path / "nowhere" / "plant.fmu")
    with pytest.raises(FMUError) as info:
        compile(path)
    assert f"FMU {tmp_path / 'nowhere' / 'plant.fmu'}: file not found" in str(info.value)
    assert str(info.value).startswith(f"{path}:")


def test_not_a_zip(tmp_path):
    bad = tmp_path / "plant.fmu"
    bad.write_bytes(b"this is not a zip archive\n" * 10)
    with pytest.raises(FMUError, match=rf"FMU {bad}: not an FMU \(not a zip archive\)"):
        FMU(name="p", file=str(bad))


def test_invalid_model_description(fmus, tmp_path):
    broken = rezip(fmus["lag2"], tmp_path / "broken.fmu",
                   replace={"modelDescription.xml": b"<?xml version='1.0'?>\n<fmiModelDescription fmiVersion="})
    with pytest.raises(FMUError, match=rf"FMU {broken}: invalid modelDescription.xml: XMLSyntaxError"):
        FMU(name="p", file=str(broken))
    schema = rezip(fmus["lag2"], tmp_path / "schema.fmu", replace={"modelDescription.xml": model_description(
        "lag", "2.0").replace('causality="input"', 'causality="sideways"').encode()})
    with pytest.raises(FMUError, match=rf"FMU {schema}: invalid modelDescription.xml: .*sideways"):
        FMU(name="p", file=str(schema))
    empty = rezip(fmus["lag2"], tmp_path / "nomd.fmu", drop=("modelDescription.xml",))
    with pytest.raises(FMUError, match=rf"FMU {empty}: no modelDescription.xml in the archive"):
        read_fmu(empty)


def test_no_binary_for_this_platform(fmus, tmp_path):
    mac = rezip(fmus["lag2"], tmp_path / "mac.fmu", drop=("binaries/",),
                add={"binaries/darwin64/lag.dylib": b"\0" * 16})
    with pytest.raises(FMUError) as info:
        FMU(name="p", file=str(mac))
    msg = str(info.value)
    assert msg.startswith(f"FMU {mac}: no binary for this platform (linux64: expected binaries/linux64/lag.so)")
    assert "it has binaries for: darwin64" in msg and "sources/" in msg
    none = rezip(fmus["lag3"], tmp_path / "none.fmu", drop=("binaries/", "sources/"))
    with pytest.raises(FMUError, match=r"no binary for this platform \(x86_64-linux: .*\); it has binaries for: none$"):
        FMU(name="p", file=str(none))


@pytest.mark.parametrize("key", ["lag2", "lag3"])
def test_instantiation_failure_wrong_guid(fmus, write, tmp_path, key, instances, extracted):
    version = "2.0" if key == "lag2" else "3.0"
    xml = model_description("lag", version, guid="{00000000-0000-0000-0000-000000000000}")
    wrong = rezip(fmus[key], tmp_path / "wrong.fmu", replace={"modelDescription.xml": xml.encode()})
    with pytest.raises(SimulationError) as info:
        simulate(diagram(write, LAG_CS, wrong))
    msg = str(info.value)
    func = "fmi2Instantiate" if key == "lag2" else "fmi3InstantiateCoSimulation"
    assert f"FMU {wrong}: instantiation failed ({func} returned NULL)" in msg
    assert "wrong" in msg and guid_of("lag") in msg               # the FMU's own log message
    assert "block 'plant'" in msg and "(at t = 0 s)" in msg
    assert instances.created() == 0
    assert len(extracted) == 1 and not extracted[0].exists()
    assert fb.open_instances() == []


@pytest.mark.parametrize("key", ["lag2", "lag3"])
def test_step_error_reports_time_and_frees_everything(fmus, write, key, instances, extracted):
    path = diagram(write, LAG_CS.replace("{tau: tau}", "{tau: tau, fail_after: 0.5}"), fmus[key])
    with pytest.raises(SimulationError) as info:
        simulate(path)
    msg = str(info.value)
    func = "fmi2DoStep" if key == "lag2" else "fmi3DoStep"
    assert f"FMU {fmus[key]}: {func} (step 0.001 s) returned Error at t = 0.5 s" in msg
    assert "lag: step from t = 0.5 refused (fail_after = 0.5)" in msg
    res = info.value.results
    assert res.status == "failed" and abs(res.time[res.rows - 1] - 0.5) < 1e-12   # logged up to the failure
    assert instances.created() == 1 and all(v == 0 for v in instances().values())
    assert len(extracted) == 1 and not extracted[0].exists()
    assert fb.open_instances() == []


@pytest.mark.parametrize("key", ["lag2", "lag3"])
def test_step_discard_reports_time(fmus, write, key, no_leaks):
    path = diagram(write, LAG_CS.replace("{tau: tau}", "{tau: tau, discard_after: 0.25}"), fmus[key])
    with pytest.raises(SimulationError) as info:
        simulate(path)
    msg = str(info.value)
    assert "returned Discard at t = 0.25 s, last successful time 0.25 s" in msg
    assert "discarded (discard_after = 0.25)" in msg


def test_interrupted_run_frees_everything(fmus, write, no_leaks):
    """Ctrl-C in the middle of a run (here raised by another block at t = 0.3 s)."""
    write("interrupt.py", """
        from quadflow.blocks.core.base import Block, Port

        class Interrupt(Block):
            inputs = (Port("in"),)
            outputs = (Port("out"),)
            default_sample_time = 0

            def output(self, t, u):
                if t >= 0.3:
                    raise KeyboardInterrupt
                return u
        """)
    text = LAG_CS.replace("blocks:", "imports: [interrupt.py]\nblocks:\n  stop: {type: Interrupt}").replace(
        "- u.out -> plant.u", "- u.out -> stop.in\n  - stop.out -> plant.u")
    res = Simulation(compile(diagram(write, text, fmus["lag2"]))).run()
    assert res.status == "interrupted"
    assert abs(res.time[res.rows - 1] - 0.299) < 1e-12


def test_finalizer_frees_an_abandoned_instance(fmus, instances, extracted):
    blk = FMU(name="abandoned", file=str(fmus["lag3"]))
    blk.start()
    assert len(fb.open_instances()) == 1 and instances() == {"abandoned": 1}
    del blk
    gc.collect()
    assert fb.open_instances() == [] and instances() == {"abandoned": 0}
    assert not extracted[0].exists()


@pytest.mark.parametrize("kind", ["cs", "me"])
def test_start_time_must_match_the_solver(fmus, write, kind, no_leaks):
    text = LAG_CS.replace("stop: 2}", "stop: 2, start: 1}")
    if kind == "me":
        text = text.replace("kind: cs, step: 0.001", "kind: me")
    with pytest.raises(SimulationError, match=r"parameter 'start_time': FMU .* was initialized at t = 0 s but "
                                              r"the simulation starts at t = 1 s"):
        simulate(diagram(write, text, fmus["lag2"]))
    res = simulate(diagram(write, text.replace("file: FILE,", "file: FILE, start_time: 1,"),
                           fmus["lag2"], "ok.yaml"))
    assert res.time[0] == 1.0
    assert abs(res["plant.y"][-1] - (1 - math.exp(-1 / 0.5))) < 1e-8


def test_two_runs_of_one_plan_reinstantiate(fmus, write, no_leaks, instances):
    plan = compile(diagram(write, LAG_CS, fmus["lag2"]))
    sim = Simulation(plan)
    first = sim.run()["plant.y"].copy()
    second = sim.run()["plant.y"]
    assert np.array_equal(first, second)
    assert instances.created() == 2


# --------------------------------------------------------------------------------------------- CLI and build

def test_cli_fmu_info(fmus, capsys):
    from quadflow.runner.cli import main
    assert main(["fmu", "info", str(fmus["lag2"])]) == 0
    out = capsys.readouterr().out
    assert out.startswith("lag2.fmu: lag (FMI 2.0, quadflow tests)")
    assert "kinds      Co-Simulation (modelIdentifier lag; can get/set state, variable step); Model Exchange" in out
    assert "platforms  linux64 (this machine), c-code" in out
    assert "    input    u (Real, continuous, start 0): input" in out
    assert "    param    tau (Real, fixed, start 1, s): time constant" in out
    assert "    local    der(y) (Real, continuous): dy/dt" in out
    assert main(["fmu", "info", str(fmus["ball3"])]) == 0
    out = capsys.readouterr().out
    assert "FMI 3.0" in out and "x86_64-linux (this machine)" in out and "2 continuous, 1 event indicators" in out
    assert main(["fmu", "info", "/no/such.fmu"]) == 2
    assert "error: FMU /no/such.fmu: file not found" in capsys.readouterr().err


def test_cli_lists_the_fmu_block(capsys):
    from quadflow.runner.cli import main
    assert main(["blocks", "FMU"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("FMU: A Functional Mock-up Unit")
    assert "param  file (path, required)" in out and "param  parameters (any, default None)" in out


def test_build_fmu_errors(tmp_path, monkeypatch):
    bad = tmp_path / "bad.c"
    bad.write_text("this is not C;\n")
    with pytest.raises(FMUError, match=r"compiling FMU 'bad' failed \(.* exit code 1\):\n.*error"):
        build_fmu([bad], "<x/>", "bad", tmp_path / "bad.fmu", "2.0")
    assert not (tmp_path / "bad.fmu").exists()
    with pytest.raises(FMUError, match="source file not found"):
        build_fmu([tmp_path / "missing.c"], "<x/>", "m", tmp_path / "m.fmu", "2.0")
    with pytest.raises(FMUError, match="fmi_version must be one of 2.0, 3.0"):
        build_fmu([bad], "<x/>", "bad", tmp_path / "bad.fmu", "1.0")
    no_compiler(monkeypatch)
    with pytest.raises(FMUError, match="no C compiler found"):
        build_fmu([bad], "<x/>", "bad", tmp_path / "bad.fmu", "2.0")


def test_build_fmu_layout(fmus):
    with zipfile.ZipFile(fmus["lag2"]) as zf:
        names = set(zf.namelist())
    assert {"modelDescription.xml", "binaries/linux64/lag.so", "sources/lag.c", "sources/model.h",
            "sources/fmi2_framework.h"} <= names
    with zipfile.ZipFile(fmus["ball3"]) as zf:
        assert "binaries/x86_64-linux/ball.so" in zf.namelist()
