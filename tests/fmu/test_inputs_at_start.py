"""The FMU block sets the connected inputs before it reads the outputs, in
Initialization Mode at the start (Co-Simulation and Model Exchange) and, for discrete inputs in Model Exchange,
in Event Mode at the instant they change. The reference is fmpy.simulate_fmu with the same input signal:
its first row (inputs set in Initialization Mode) and, in Model Exchange, its row after the input event.

Co-Simulation rows at a change: quadflow's FMU block sets a direct-feedthrough input before it reads the
outputs of that communication point (README, FMU co-simulation), where fmpy records the outputs of the step
before it sets the new inputs; so the rows compared are t = 0 and the communication point after the change.

The project's own FMUs (tests/fmu/c) always; the Modelica Reference FMUs Feedthrough (FMI 2, 3) and StateSpace
(FMI 3) when QUADFLOW_REFERENCE_FMUS names a checkout of their sources (tests/fmu/reference_fmus.py)."""
from __future__ import annotations

import numpy as np
import pytest

from quadflow.runner.api import compile
from quadflow.runner.interpreted.engine import Simulation
from reference_fmus import build_reference, reference_root

T_CHANGE, STOP, STEP = 0.5, 1.0, 0.1


def quadflow_run(write, path, kind, steps: dict, consts: dict, outputs: list, block_first: bool = False):
    """Run an FMU block driven by held steps (name -> (before, after) at T_CHANGE) and constants."""
    blocks, conns = [], []
    for k, (name, (a, b)) in enumerate(steps.items()):
        blocks.append(f"  s{k}: {{type: Step, time: {T_CHANGE}, initial: {a!r}, final: {b!r}, sample_time: {STEP}}}")
        conns.append(f"  - s{k}.out -> f.{name}")
    for k, (name, value) in enumerate(consts.items()):
        blocks.append(f"  c{k}: {{type: Constant, value: {list(map(float, value))}}}")
        conns.append(f"  - c{k}.out -> f.{name}")
    fmu = (f"  f: {{type: FMU, file: {path}, kind: {kind}, inputs: \"{', '.join([*steps, *consts])}\", "
           f"outputs: \"{', '.join(outputs)}\"{', step: ' + repr(STEP) if kind == 'cs' else ''}}}")
    blocks = [fmu] + blocks if block_first else blocks + [fmu]
    text = "\n".join(["diagram: inputs", f"solver: {{method: rk4, step: {STEP}, stop: {STOP}}}", "blocks:",
                      *blocks, "connections:", *conns, f"log: [{', '.join('f.' + o for o in outputs)}]", ""])
    res = Simulation(compile(write("d.yaml", text))).run()
    assert res.ok, res.error
    return res


def fmpy_run(path, kind, steps: dict, consts: dict, outputs: list):
    import fmpy
    names = [*steps, *consts]
    dtype = [("time", float)] + [(n, float) if n in steps else (n, float, (len(consts[n]),)) for n in names]
    rows = []
    for t, after in ((0.0, False), (T_CHANGE, False), (T_CHANGE, True), (STOP, True)):
        rows.append((t, *[steps[n][after] if n in steps else tuple(consts[n]) for n in names]))
    sig = np.array(rows, dtype=dtype)
    return fmpy.simulate_fmu(str(path), fmi_type={"cs": "CoSimulation", "me": "ModelExchange"}[kind], input=sig,
                             stop_time=STOP, output_interval=STEP, step_size=STEP, solver="Euler", output=outputs)


def at(res, name, t, last=True):
    times = res["time"] if isinstance(res, np.ndarray) else res.time
    rows = np.flatnonzero(np.isclose(times, t, rtol=0, atol=1e-12))
    col = res[name]
    return np.asarray(col[rows[-1] if last else rows[0]], dtype=float)


def compare(write, path, kinds, steps, consts, outputs):
    """quadflow's rows against fmpy's: at 0, and at the change (Model Exchange) or the communication point
    after it (Co-Simulation; see the module docstring)."""
    for kind in kinds:
        f = fmpy_run(path, kind, steps, consts, outputs)
        for block_first in (False, True):          # the FMU before or after its drivers in the YAML
            q = quadflow_run(write, path, kind, steps, consts, outputs, block_first)
            for o in outputs:
                assert np.array_equal(at(q, f"f.{o}", 0.0), at(f, o, 0.0)), (kind, block_first, o, "t = 0")
                t = T_CHANGE if kind == "me" else T_CHANGE + STEP
                assert np.array_equal(at(q, f"f.{o}", t), at(f, o, t)), (kind, block_first, o, t)


# ------------------------------------------------------------------------------------- the project's FMUs

@pytest.mark.parametrize("key", ["sampler2", "sampler3"])
def test_discrete_integer_input_at_start_and_at_its_change(fmus, write, key, no_leaks):
    """y = k (a discrete Integer input): y(0) = k(0), and the row at the change shows the new k."""
    compare(write, fmus[key], ("me", "cs"), {"u": (1.0, 1.0), "k": (-3.0, 4.0)}, {}, ["y"])


@pytest.mark.parametrize("key", ["ints2", "ints3"])
def test_discrete_inputs_of_every_type_at_start_and_at_their_change(fmus, write, key, no_leaks):
    steps = {"i8": (-5.0, 7.0), "n": (3.0, 9.0), "mode": (2.0, 3.0), "flag": (1.0, 0.0)}
    compare(write, fmus[key], ("me", "cs"), steps, {}, [f"{n}_out" for n in steps])


def test_state_space_arrays_at_start(fmus, write, tmp_path, no_leaks):
    """ss3 with D = I: y(0) = C x0 + D u(0) = u(0) in both interfaces (was the start value in Co-Simulation)."""
    for kind in ("cs", "me"):
        q = quadflow_run(write, fmus["ss3"], kind, {}, {"u": [0.5, -1.0]}, ["y"])
        assert np.array_equal(at(q, "f.y", 0.0), [0.0, 0.0])         # D = 0: y = C x0
    import fmpy
    text = write("ssd.yaml", f"""
        diagram: ssd
        solver: {{method: rk4, step: 0.1, stop: 0.3}}
        blocks:
          c: {{type: Constant, value: [0.5, -1.0]}}
          f: {{type: FMU, file: {fmus['ss3']}, kind: KIND, step: 0.1, parameters: {{D: [[1, 0], [0, 1]]}},
              outputs: y}}
        connections:
          - c.out -> f.u
        log: [f.y]
        """)
    sig = np.array([(0.0, (0.5, -1.0)), (1.0, (0.5, -1.0))], dtype=[("time", float), ("u", float, (2,))])
    for kind, fk in (("cs", "CoSimulation"), ("me", "ModelExchange")):
        d = tmp_path / f"ssd_{kind}.yaml"
        d.write_text(text.read_text().replace("KIND", kind).replace(", step: 0.1," if kind == "me" else "@@", ","))
        res = Simulation(compile(d)).run()
        assert res.ok, res.error
        ref = fmpy.simulate_fmu(str(fmus["ss3"]), fmi_type=fk, input=sig, stop_time=0.3, output_interval=0.1,
                                step_size=0.1, solver="Euler", output=["y"], start_values={"D": [1, 0, 0, 1]})
        assert np.array_equal(res["f.y"][0], [0.5, -1.0]) and np.array_equal(np.asarray(ref["y"][0]), [0.5, -1.0])


# ----------------------------------------------------------------------------------- the Reference FMUs

needs_reference = pytest.mark.skipif(reference_root() is None, reason="QUADFLOW_REFERENCE_FMUS is not set to a "
                                                                       "checkout of the Reference FMUs' sources")


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("reference-fmus")
    return {(m, v): build_reference(m, v, out) for m, v in
            (("Feedthrough", "2.0"), ("Feedthrough", "3.0"), ("StateSpace", "3.0"))}


@needs_reference
@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_reference_feedthrough(reference, write, version, no_leaks):
    """Float64 continuous and discrete inputs, and an Int32 and a Boolean input (all discrete but the first)."""
    steps = {"Float64_continuous_input": (0.25, 0.75), "Float64_discrete_input": (-1.5, 2.0),
             "Int32_input": (-4.0, 6.0), "Boolean_input": (1.0, 0.0)}
    outs = ["Float64_continuous_output", "Float64_discrete_output", "Int32_output", "Boolean_output"]
    compare(write, reference[("Feedthrough", version)], ("me", "cs"), steps, {}, outs)


@needs_reference
def test_reference_state_space_fmi3(reference, write, no_leaks):
    """The issue's case: u = [0.5, -1, 2] gives y(0) = u (x0 = 0, C = D = I), not the start value [1, 2, 3]."""
    path = reference[("StateSpace", "3.0")]
    for kind in ("cs", "me"):
        q = quadflow_run(write, path, kind, {}, {"u": [0.5, -1.0, 2.0]}, ["y"])
        f = fmpy_run(path, kind, {}, {"u": [0.5, -1.0, 2.0]}, ["y"])
        assert np.array_equal(at(q, "f.y", 0.0), [0.5, -1.0, 2.0])
        assert np.array_equal(at(q, "f.y", 0.0), at(f, "y", 0.0))
