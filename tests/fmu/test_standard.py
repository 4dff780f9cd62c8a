"""The FMU block conforms to the FMI standard (issue 11): time events, discrete inputs in Event Mode,
state_events: false, integer ranges and rounding, Co-Simulation start offsets, FMI 3 arrays, early failures.
Every FMU is written in C by the tests (tests/fmu/c); each result is checked against an analytic solution or
the behaviour the standard states, under a fixed-step (rk4) and a variable-step (dopri5) solver."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from quadflow.runner.api import compile
from quadflow.runner.interpreted.engine import Simulation

SOLVERS = {"rk4": "step: STEP", "dopri5": "max_step: STEP"}


def solver(method: str, step: float) -> str:
    return f"method: {method}, {SOLVERS[method].replace('STEP', repr(step))}"


def run(write, text: str, **files: Path):
    for key, path in files.items():
        text = text.replace(key, str(path))
    sim = Simulation(compile(write("d.yaml", text)))
    res = sim.run()
    return sim, res


# ------------------------------------------------------------------------------------ 1. time events (ME)

STAIRS = """
diagram: stairs
solver: {SOLVER, stop: 9.3}
blocks:
  s: {type: FMU, file: FMUFILE}
log: [s.counter, s.x, s.iterations]
"""


def stairs_exact(t, period=1.0):
    n = np.floor(t / period + 1e-12)
    return n, period * n * (n - 1) / 2 + n * (t - n * period)


@pytest.mark.parametrize("key", ["stairs2", "stairs3"])
@pytest.mark.parametrize("method, step", [("rk4", 0.3), ("dopri5", 0.3), ("rk4", 0.01)])
def test_time_events_are_handled_exactly_at_next_event_time(fmus, write, key, method, step, no_leaks):
    sim, res = run(write, STAIRS.replace("SOLVER", solver(method, step)), FMUFILE=fmus[key])
    assert res.ok, res.error
    assert [t for t, _ in sim.time_events] == [float(k) for k in range(1, 10)]   # once each, at nextEventTime
    n, x = stairs_exact(res.time)
    assert np.array_equal(res["s.counter"], n)          # the row at t = 9 shows 9: the value after the event
    assert res["s.counter"][np.flatnonzero(res.time == 9.0)[0]] == 9.0
    assert np.max(np.abs(res["s.x"] - x)) < 1e-12       # x integrates the staircase exactly between events
    assert abs(res["s.x"][-1] - 38.7) < 1e-12
    assert res["s.iterations"][-1] == 1 + 9     # the initialization's and one per event, none at other steps


def test_time_events_are_counted_in_the_results(fmus, write, no_leaks):
    from quadflow.runner.api import simulate
    res = simulate(write("d.yaml", STAIRS.replace("SOLVER", solver("rk4", 0.3)).replace("FMUFILE",
                                                                                      str(fmus["stairs3"]))))
    assert res.extra["time_events"] == 9 and res.time_events[-1] == (9.0, ["s"])


@pytest.mark.parametrize("key", ["stairs2", "stairs3"])
def test_time_event_period_that_no_step_lands_on(fmus, write, key, no_leaks):
    """period 0.37 s against RK4 steps of 0.25 s: every event inside a step, none on a tick."""
    text = STAIRS.replace("SOLVER", solver("rk4", 0.25)).replace("FMUFILE}", "FMUFILE, parameters: {period: 0.37}}")
    sim, res = run(write, text, FMUFILE=fmus[key])
    assert res.ok, res.error
    events = [t for t, _ in sim.time_events]
    assert len(events) == 25 and max(abs(e - k * 0.37) for e, k in zip(events, range(1, 26))) < 1e-12
    n, x = stairs_exact(res.time, 0.37)
    assert np.array_equal(res["s.counter"], n)
    assert np.max(np.abs(res["s.x"] - x)) < 1e-12


# ------------------------------------------------------------------ 2. discrete inputs set in Event Mode

SAMPLER = """
diagram: sampler
solver: {SOLVER, stop: 3}
blocks:
  u: {type: Constant, value: 2}
  k: {type: Step, time: 1.25, initial: 1, final: 3, sample_time: 0.5}
  p: {type: FMU, file: FMUFILE, kind: KIND}
connections:
  - u.out -> p.u
  - k.out -> p.k
log: [p.x, p.y, k.out]
"""


@pytest.mark.parametrize("key", ["sampler2", "sampler3"])
@pytest.mark.parametrize("method", ["rk4", "dopri5"])
def test_discrete_input_is_set_in_event_mode(fmus, write, key, method, no_leaks):
    """Model Exchange: the FMU refuses a discrete input in Continuous-Time Mode (as the standard requires); a
    change of k (1 -> 3 at the sample hit t = 1.5) enters Event Mode at that instant. x = integral of 2 k."""
    text = SAMPLER.replace("SOLVER", solver(method, 0.01)).replace("KIND", "me")
    sim, res = run(write, text, FMUFILE=fmus[key])
    assert res.ok, res.error
    t = res.time
    assert np.max(np.abs(res["p.x"] - np.where(t <= 1.5, 2 * t, 3.0 + 6 * (t - 1.5)))) < 1e-12
    # k is set in Initialization Mode at t = 0 (the row shows k = 1, not the start value 0) and in
    # Event Mode at the instant it changes, before the outputs (the row at 1.5 shows k = 3), as fmpy does
    y = res["p.y"]
    assert y[0] == 1.0 and np.all(y[t < 1.5] == 1.0) and np.all(y[t >= 1.5] == 3.0)
    blk = sim.plan.block("p").block
    feed = {p.name: p.feedthrough for p in blk.inputs}
    assert feed == {"u": False, "k": True}      # y depends on k (the model structure): it reads the new k


@pytest.mark.parametrize("key", ["sampler2", "sampler3"])
def test_discrete_input_in_co_simulation(fmus, write, key, no_leaks):
    """Co-Simulation: inputs are set in Step Mode before each doStep; x(t + h) = x + 2 k h exactly."""
    text = SAMPLER.replace("SOLVER", solver("rk4", 0.01)).replace("kind: KIND", "kind: cs, step: 0.01")
    _, res = run(write, text, FMUFILE=fmus[key])
    assert res.ok, res.error
    t = res.time
    assert np.max(np.abs(res["p.x"] - np.where(t <= 1.5, 2 * t, 3.0 + 6 * (t - 1.5)))) < 1e-12


# ------------------------------------------------------------------ 3. state_events: false

def ball_at_steps(times, h0=10.0, g=9.81, e=0.8):
    """The documented semantics replayed on the solver's own major steps (every logged row): exact free fall
    between steps; at a step whose indicator h changed domain (h > 0 vs h <= 0) since the previous step or event,
    the ball's event (h <= 0 and v < 0: h = 0, v = -e v) after that row. Returns the rows (h, v) and bounces."""
    h, v, up, bounces = h0, 0.0, h0 > 0, 0
    rows = [(h, v)]
    for t0, t1 in zip(times[:-1], times[1:]):
        dt = t1 - t0
        h, v = h + v * dt - g * dt * dt / 2, v - g * dt
        rows.append((h, v))
        if (h > 0) != up:
            if h <= 0 and v < 0:
                h, v, bounces = 0.0, -e * v, bounces + 1
            up = h > 0
    return np.array(rows), bounces


@pytest.mark.parametrize("key", ["ball2", "ball3"])
@pytest.mark.parametrize("method", ["rk4", "dopri5"])
def test_state_events_false_handles_indicators_at_major_steps(fmus, write, key, method, no_leaks):
    text = f"""
    diagram: ball
    solver: {{{solver(method, 0.01)}, stop: 8}}
    blocks:
      ball: {{type: FMU, file: FMUFILE, state_events: false, parameters: {{h: 10, e: 0.8, g: 9.81}}}}
    log: [ball.h, ball.v, ball.bounces]
    """
    sim, res = run(write, text, FMUFILE=fmus[key])
    assert res.ok, res.error
    assert sim.plan.zc_blocks == []                     # no zero-crossing location
    expected, bounces = ball_at_steps(res.time)
    assert np.max(np.abs(res["ball.h"] - expected[:, 0])) < 1e-9
    assert np.max(np.abs(res["ball.v"] - expected[:, 1])) < 1e-9
    assert res["ball.bounces"][-1] == bounces == 4      # as many as the exact bounces in 8 s (it fell to -43 m before)
    assert res["ball.h"].min() > -14.1 * 0.01           # never more than one step's fall below the floor


# ------------------------------------------------- 4. integer and enumeration ranges, rounding half away from 0

INTS = """
diagram: ints
solver: {SOLVER, stop: 1}
blocks:
  i8: {type: Step, time: 0.5, initial: -2.5, final: I8, sample_time: 0.1}
  u64: {type: Constant, value: 2**53}
  n: {type: Step, time: 0.5, initial: 2.5, final: N, sample_time: 0.1}
  mode: {type: Step, time: 0.5, initial: 2.4999999999999996, final: MODE, sample_time: 0.1}
  flag: {type: Constant, value: 0.25}
  p: {type: FMU, file: FMUFILE, kind: KIND}
connections:
  - i8.out -> p.i8
  - u64.out -> p.u64
  - n.out -> p.n
  - mode.out -> p.mode
  - flag.out -> p.flag
log: [p.i8_out, p.u64_out, p.n_out, p.mode_out, p.flag_out]
"""
INT_CASES = ["ints2-cs", "ints3-cs", "ints2-me", "ints3-me"]


def ints_text(method, kind, i8="-0.5", n="0.49999999999999994", mode="3.5", u64="2**53"):
    kind_text = "cs, step: 0.1" if kind == "cs" else "me"
    return (INTS.replace("SOLVER", solver(method, 0.1)).replace("KIND", kind_text).replace("I8", i8)
            .replace("final: N,", f"final: {n},").replace("MODE", mode).replace("2**53", u64))


@pytest.mark.parametrize("case", INT_CASES)
@pytest.mark.parametrize("method", ["rk4", "dopri5"])
def test_integer_inputs_round_half_away_from_zero(fmus, write, case, method, no_leaks):
    key, kind = case.split("-")
    big = 2 ** 53 if key == "ints3" else 2 ** 31 - 1       # FMI 2's Integer is 32 bits
    sim, res = run(write, ints_text(method, kind, mode="2.5", u64=str(big)), FMUFILE=fmus[key])
    assert res.ok, res.error
    last = {k: res[f"p.{k}_out"][-1] for k in ("i8", "u64", "n", "mode", "flag")}
    # at the end: i8 -0.5 -> -1, n 0.49999999999999994 -> 0, mode 2.5 -> 3 (round() would give 0, 0, 2)
    assert last == {"i8": -1.0, "u64": float(big), "n": 0.0, "mode": 3.0, "flag": 1.0}
    # before 0.5: -2.5 -> -3, 2.5 -> 3, 2.4999999999999996 -> 2. Rows before the inputs reach the outputs show
    # the FMU's start values: ME applies discrete inputs at the end of the major step t = 0, a CS output is the
    # one of the last doStep (the first ends at 0.1)
    t = res.time
    before = ((t > 0) if kind == "me" else (t > 0.1 - 1e-9)) & (t < 0.45)
    assert np.sum(before) >= 3
    assert np.all(res["p.i8_out"][before] == -3.0) and np.all(res["p.n_out"][before] == 3.0)
    assert np.all(res["p.mode_out"][before] == 2.0)


@pytest.mark.parametrize("case", INT_CASES)
@pytest.mark.parametrize("method", ["rk4", "dopri5"])
@pytest.mark.parametrize("what, values, message", [
    ("i8", dict(i8="200"), {"2": r"input 'i8' = 200(\.0)? at t = 0\.5 s is outside its declared range \[-128, 127\]",
                            "3": r"input 'i8' = 200(\.0)? at t = 0\.5 s is outside the range of Int8 \[-128, 127\]"}),
    ("n", dict(n="10.5"), {"*": r"input 'n' = 10\.5 at t = 0\.5 s is outside its declared range \[0, 10\] "
                                r"\(rounded: 11\)"}),
    ("mode", dict(mode="4"), {"*": r"input 'mode' = 4(\.0)? at t = 0\.5 s is not an item of enumeration Mode "
                                   r"\(items 1, 2, 3; rounded: 4\)"}),
])
def test_integer_inputs_out_of_range_are_errors(fmus, write, case, method, what, values, message, no_leaks):
    key, kind = case.split("-")
    _, res = run(write, ints_text(method, kind, u64="7", **values), FMUFILE=fmus[key])
    assert res.status == "failed"
    pattern = message.get(key[-1], message.get("*"))
    assert res.error.block == "p"
    assert re.search(pattern, str(res.error)), str(res.error)
    assert abs(res.error.time - 0.5) < 1e-12


@pytest.mark.parametrize("key, message", [
    ("ints2", r"input 'u64' = 1\.8446744073709552e\+19 at t = 0 s is outside the range of Integer "
              r"\[-2147483648, 2147483647\]"),
    ("ints3", r"input 'u64' = 1\.8446744073709552e\+19 at t = 0 s is outside the range of UInt64 "
              r"\[0, 18446744073709551615\]"),
])
def test_uint64_max_does_not_wrap(fmus, write, key, message, no_leaks):
    """2^64 - 1 on a float wire is 2^64: refused, not written as 0."""
    _, res = run(write, ints_text("rk4", "cs", u64="2**64 - 1"), FMUFILE=fmus[key])
    assert res.status == "failed"
    assert re.search(message, str(res.error)), str(res.error)


@pytest.mark.parametrize("x", [0.5, 1.5, 2.5, -0.5, -1.5, -2.5, 0.49999999999999994, -0.49999999999999994,
                               2.4999999999999996, 4503599627370495.5, 4503599627370497.0, 1e300 / 1e280, 0.0,
                               -0.0, 7.0, -7.25, 123.75])
def test_round_half_away_from_zero_is_decimal_round_half_up(x):
    from decimal import ROUND_HALF_UP, Decimal

    from quadflow.fmu.variables import round_half_away
    assert round_half_away(x) == int(Decimal(x).quantize(Decimal(1), rounding=ROUND_HALF_UP))


@pytest.mark.parametrize("key", ["ints2", "ints3"])
def test_integer_parameters_are_range_checked(fmus, key):
    from quadflow.blocks.core.errors import FMUError
    from quadflow.fmu.block import FMU
    FMU(name="p", file=str(fmus[key]), parameters={"count": 1000})
    with pytest.raises(FMUError, match=r"'count' = 1001 is outside its range \[0, 1000\] \((Int16|Integer) variable\)"):
        FMU(name="p", file=str(fmus[key]), parameters={"count": 1001})
    with pytest.raises(FMUError, match=r"variable 'count' is (Int16|Integer); got 2.5"):
        FMU(name="p", file=str(fmus[key]), parameters={"count": 2.5})


# ------------------------------------------------------------------ 5. Co-Simulation start offsets

@pytest.mark.parametrize("key", ["lag2", "lag3"])
@pytest.mark.parametrize("method", ["rk4", "dopri5"])
@pytest.mark.parametrize("start, step", [(0.25, 0.1), (1 / 3, 0.1), (0.0125, 0.01)])
def test_co_simulation_start_time_not_a_multiple_of_the_step(fmus, write, key, method, start, step, no_leaks):
    """Sample hits at start + k step: doStep(start + k step, step) every time, y exact at every hit."""
    text = f"""
    diagram: late
    solver: {{{solver(method, 0.05)}, start: {start!r}, stop: {start + 1.0!r}}}
    blocks:
      u: {{type: Constant, value: 1}}
      plant: {{type: FMU, file: FMUFILE, kind: cs, step: {step!r}, start_time: {start!r}, parameters: {{tau: 0.5}}}}
    connections:
      - u.out -> plant.u
    log: [plant.y, plant.steps]
    """
    sim, res = run(write, text, FMUFILE=fmus[key])
    assert res.ok, res.error
    blk = sim.plan.block("plant").block
    assert blk.sample_time.offset == (blk.start_time % blk.sample_time.period)
    k = np.round((res.time - start) / step, 6)
    hits = k == np.round(k)
    assert np.sum(hits) >= 10
    # the output at start + k step is the one after k doSteps: 1 - exp(-k step / tau), k steps taken
    assert np.max(np.abs(res["plant.y"][hits] - (1 - np.exp(-k[hits] * step / 0.5)))) < 1e-12
    assert np.array_equal(res["plant.steps"][hits], k[hits])


# ------------------------------------------------------------------ 6. FMI 3 arrays as vector and matrix ports

SS = """
diagram: ss
solver: {SOLVER, stop: 2}
blocks:
  u: {type: Constant, value: [1, -0.5]}
  G: {type: Constant, value: [[1, 2], [3, 4]]}
  p: {type: FMU, file: FMUFILE, kind: KIND,
      parameters: {A: [[0, 1], [-4, -2]], B: [[1, 0], [0.5, 1]], C: [[2, 0], [0, 1]], D: [[0, 1], [1, 0]]}}
connections:
  - u.out -> p.u
  - G.out -> p.G
log: [p.x, p.y, p.z, p.P]
"""


def ss_exact(t):
    """x(t) = A^-1 (e^{A t} - I) B u for x(0) = 0 and a constant u (scipy's expm as the reference)."""
    from scipy.linalg import expm
    A = np.array([[0, 1], [-4, -2]], float)
    B = np.array([[1, 0], [0.5, 1]])
    C = np.array([[2, 0], [0, 1]])
    D = np.array([[0, 1], [1, 0]])
    G = np.array([[1, 2], [3, 4]])
    u = np.array([1, -0.5])
    x = np.array([np.linalg.solve(A, (expm(A * tt) - np.eye(2)) @ B @ u) for tt in t])
    return x, x @ C.T + D @ u, x @ G.T, x[:, :, None] * u[None, None, :]


@pytest.mark.parametrize("kind", ["me", "cs"])
@pytest.mark.parametrize("method", ["rk4", "dopri5"])
def test_fmi3_arrays_are_vector_and_matrix_ports(fmus, write, kind, method, no_leaks):
    text = SS.replace("SOLVER", solver(method, 0.01) + (", rtol: 1e-10, atol: 1e-12" if method == "dopri5" else ""))
    text = text.replace("KIND", "cs, step: 0.01" if kind == "cs" else "me")
    sim, res = run(write, text, FMUFILE=fmus["ss3"])
    assert res.ok, res.error
    blk = sim.plan.block("p").block
    assert [(q.name, q.shape) for q in blk.inputs] == [("u", (2,)), ("G", (2, 2))]
    assert [(q.name, q.shape) for q in blk.outputs] == [("x", (2,)), ("y", (2,)), ("z", (2,)), ("P", (2, 2))]
    if kind == "me":
        assert blk.num_states == 2 and blk.initial_state() == [0.0, 0.0]
    t = res.time
    x, y, z, P = ss_exact(t)
    tol = 1e-8 if method == "rk4" or kind == "cs" else 1e-7
    assert res["p.P"].shape == (len(t), 2, 2)
    rows = np.ones(len(t), bool)
    if kind == "cs":   # outputs at the communication points (held between); the row at 0 shows the
        k = np.round(t / 0.01, 6)     # initialization's outputs (with the FMU's start inputs, u = 0)
        rows = (k == np.round(k)) & (t > 0)
        assert np.sum(rows) == 200
    for name, ref in (("x", x), ("y", y), ("z", z), ("P", P)):
        assert np.max(np.abs(res[f"p.{name}"][rows] - ref[rows])) < tol, name
    assert np.max(np.abs(x[-1])) > 0.1                  # far from the trivial answer


def test_array_parameters_and_inputs_are_shape_checked(fmus, write):
    from quadflow.blocks.core.errors import FMUError
    from quadflow.fmu.block import FMU
    with pytest.raises(FMUError, match=r"variable 'A' has shape \(2, 2\), the value \(3,\)"):
        FMU(name="p", file=str(fmus["ss3"]), parameters={"A": [1, 2, 3]})
    blk = FMU(name="p", file=str(fmus["ss3"]))
    assert np.array_equal(blk.inputs[1].default, np.eye(2))   # an unconnected array input reads its start


# ------------------------------------------------------------------ 7. a run that fails before its first row

@pytest.mark.parametrize("key", ["lag2", "lag3"])
@pytest.mark.parametrize("kind", ["cs", "me"])
@pytest.mark.parametrize("method", ["rk4", "dopri5"])
def test_failure_before_the_first_logged_row_exits_1_with_the_fmus_error(fmus, write, tmp_path, capsys, key, kind,
                                                                        method, no_leaks):
    from fmu_models import guid_of, model_description, rezip

    from quadflow.runner.cli import main
    xml = model_description("lag", "2.0" if key == "lag2" else "3.0", guid="{00000000-0000-0000-0000-000000000000}")
    wrong = rezip(fmus[key], tmp_path / "wrong.fmu", replace={"modelDescription.xml": xml.encode()})
    text = f"""
    diagram: early
    solver: {{{solver(method, 0.01)}, stop: 1}}
    blocks:
      u: {{type: Constant, value: 1}}
      plant: {{type: FMU, file: {wrong}, kind: {kind}}}
    connections:
      - u.out -> plant.u
    log: [plant.y]
    """
    out = tmp_path / "out"
    assert main(["run", str(write("d.yaml", text)), "--out", str(out)]) == 1
    captured = capsys.readouterr()
    assert "internal error" not in captured.err and "Traceback" not in captured.err
    assert "instantiation failed" in captured.err and guid_of("lag") in captured.err   # the FMU's own message
    assert "failed before its first logged row" in captured.out
    assert not out.exists() or not any(out.iterdir())        # nothing written
