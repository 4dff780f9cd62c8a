"""`quadflow fmu export DIAGRAM` (fmu/export.py): any diagram as an FMU whose C is the compiled plan.

References: the native run of the same diagram (interpreted tier; the compiled tier is compared with it bit for
bit by tests/conftest.py), analytic solutions (first-order lag, counters, a limited integrator), and FMI's
rules as fmpy's validation checks them."""
from __future__ import annotations

import math
import shutil
from fractions import Fraction

import numpy as np
import pytest
from cc_available import needs_cc

from quadflow.blocks.core.errors import FMUError
from quadflow.runner.api import simulate

pytestmark = needs_cc

LAG = """
diagram: lag
parameters:
  k: 2.0
  tau: 0.5
  x0: 0.25
inports:
  u: {value: 1.0}
outports: [y, x2]
solver: {method: rk4, step: 0.01, stop: 2}
blocks:
  g: {type: Gain, gain: k}
  tf: {type: TransferFunction, num: [1], den: [tau, 1]}
  integ: {type: Integrator, initial: [x0, 1]}
  mux: {type: Mux, inputs: 2}
connections:
  - in.u -> g.in
  - g.out -> tf.in, mux.in1
  - tf.out -> out.y, mux.in2
  - mux.out -> integ.in
  - integ.out -> out.x2
log: [tf.out, integ.out]
"""

# two counters: one at 350 Hz, one at 50 Hz, and the fast one sampled at 50 Hz
COUNTERS = """
diagram: counters
inports:
  inc: {value: 1.0}
outports: [fast, slow, fast_at_slow]
solver: {method: rk4, step: 1/350, stop: 1}
blocks:
  add_f: {type: Sum, signs: "++", sample_time: 1/350}
  z_f: {type: UnitDelay, sample_time: 1/350}
  add_s: {type: Sum, signs: "++", sample_time: 1/50}
  z_s: {type: UnitDelay, sample_time: 1/50}
  hold: {type: ZeroOrderHold, sample_time: 1/50}
connections:
  - in.inc -> add_f.in1, add_s.in1
  - z_f.out -> add_f.in2
  - add_f.out -> z_f.in, out.fast, hold.in
  - z_s.out -> add_s.in2
  - add_s.out -> z_s.in, out.slow
  - hold.out -> out.fast_at_slow
log: [add_f.out, add_s.out, hold.out]
"""

PID_CTRL = """
diagram: pid_ctrl
parameters:
  kp: 2.0
  ki: 1.5
  Ts: 1/350
inports: [ref, y]
outports: [u]
blocks:
  pid: {type: PID, kp: kp, ki: ki, kd: 0.05, limits: [-5, 5], anti_windup: clamping, sample_time: Ts}
connections:
  - in.ref -> pid.ref
  - in.y -> pid.meas
  - pid.out -> out.u
"""

LOOP = """
diagram: loop
solver: {method: rk4, step: 1/1050, stop: 3}
blocks:
  ref: {type: Step, time: 0.1, final: 1.0}
  ctrl: {type: pid_ctrl.yaml, kp: 3.0, ki: 8.0}
  plant: {type: TransferFunction, num: [1], den: [0.2, 1]}
connections:
  - ref.out -> ctrl.ref
  - plant.out -> ctrl.y
  - ctrl.u -> plant.in
log: [ref.out, plant.out, ctrl.pid.out]
"""


def _export(path, out, **kw):
    from fmpy.validation import validate_fmu

    from quadflow.fmu.export import export_diagram
    r = export_diagram(path, out, **kw)
    assert validate_fmu(str(out)) == [], f"fmpy validation of {out}"
    return r


def _slave(path, kind="cs"):
    """An instantiated and initialized fmpy FMU instance and its value references by name."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Model, FMU2Slave
    from fmpy.fmi3 import FMU3Model, FMU3Slave
    md = read_model_description(str(path))
    v3 = md.fmiVersion.startswith("3")
    iface = md.coSimulation if kind == "cs" else md.modelExchange
    cls = {("cs", False): FMU2Slave, ("me", False): FMU2Model, ("cs", True): FMU3Slave,
           ("me", True): FMU3Model}[(kind, v3)]
    fmu = cls(guid=md.guid, unzipDirectory=extract(str(path)), modelIdentifier=iface.modelIdentifier)
    fmu.instantiate()
    vr = {v.name: v.valueReference for v in md.modelVariables}
    SIZES.update({(str(path), v.valueReference): int(np.prod([int(d.start) for d in v.dimensions]) if v.dimensions
                                                     else 1) for v in md.modelVariables})
    SIZES[id(fmu)] = str(path)
    return fmu, vr, v3


SIZES: dict = {}


def _init(fmu, v3, t0=0.0):
    if v3:
        fmu.enterInitializationMode(startTime=t0)
    else:
        fmu.setupExperiment(startTime=t0)
        fmu.enterInitializationMode()
    fmu.exitInitializationMode()


def _get(fmu, v3, refs):
    if not v3:
        return list(fmu.getReal(refs))
    return list(fmu.getFloat64(refs, nValues=sum(SIZES[(SIZES[id(fmu)], r)] for r in refs)))


def _set(fmu, v3, refs, values):
    (fmu.setFloat64 if v3 else fmu.setReal)(refs, list(values))


# ---------------------------------------------------------------------------------------- Co-Simulation

@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_multi_rate_co_simulation_equals_the_native_run_at_every_tick(write, tmp_path, version):
    d = write("counters.yaml", COUNTERS)
    r = _export(d, tmp_path / "c.fmu", fmi_version=version, kind="cs")
    assert (r.cs, r.me, r.inputs, r.outputs) == (True, False, ["inc"], ["fast", "slow", "fast_at_slow"])
    native = simulate(d)
    t = native.time
    assert np.array_equal(native["add_f.out"], np.floor(t * 350 + 1e-9) + 1)     # the counters count
    fmu, vr, v3 = _slave(tmp_path / "c.fmu")
    _init(fmu, v3)
    outs = [vr["fast"], vr["slow"], vr["fast_at_slow"]]
    got = [_get(fmu, v3, outs)]
    for k in range(350):
        fmu.doStep(currentCommunicationPoint=k / 350, communicationStepSize=1 / 350)
        got.append(_get(fmu, v3, outs))
    fmu.terminate()
    fmu.freeInstance()
    want = np.stack([native["add_f.out"], native["add_s.out"], native["hold.out"]], axis=1)
    assert np.array_equal(np.array(got), want)


def test_a_communication_step_off_the_rates_shows_the_last_hit(write, tmp_path):
    """Steps of 1 ms (not a multiple of 1/350 s): after each, the outputs are those of the last hit <= t."""
    d = write("counters.yaml", COUNTERS)
    _export(d, tmp_path / "c.fmu", kind="cs")
    fmu, vr, v3 = _slave(tmp_path / "c.fmu")
    _init(fmu, v3)
    t = 0.0
    for i in range(1000):
        fmu.doStep(currentCommunicationPoint=t, communicationStepSize=0.001)
        t = (i + 1) * 0.001
        fast, slow = _get(fmu, v3, [vr["fast"], vr["slow"]])
        k = math.floor(t * 350 + 1e-9)                  # the last 350 Hz tick at or before t
        assert fast == k + 1 and slow == math.floor(t * 50 + 1e-9) + 1, t
    fmu.terminate()
    fmu.freeInstance()


@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_communication_points_are_forced_points_like_another_rate_in_the_diagram(write, tmp_path, version):
    """The lag (RK4, 10 ms) inside a diagram with a 1/30 s block makes major steps at both grids; the lag's FMU
    stepped at those same points computes the same numbers, bit for bit."""
    lag = write("lag.yaml", LAG)
    outer = write("outer.yaml", """
        diagram: outer
        solver: {method: rk4, step: 0.01, stop: 2}
        blocks:
          u: {type: Constant, value: 1.0}
          lag: {type: lag.yaml}
          z: {type: UnitDelay, sample_time: 1/30}
        connections:
          - u.out -> lag.u, z.in
        log: [lag.tf.out]
        """)
    _export(lag, tmp_path / "lag.fmu", fmi_version=version, kind="cs")
    native = simulate(outer)
    t = native.time
    assert len(t) > 201                                                 # the 1/30 s hits are extra points
    fmu, vr, v3 = _slave(tmp_path / "lag.fmu")
    _init(fmu, v3)
    got = [_get(fmu, v3, [vr["y"]])[0]]
    for i in range(len(t) - 1):
        fmu.doStep(currentCommunicationPoint=t[i], communicationStepSize=t[i + 1] - t[i])
        got.append(_get(fmu, v3, [vr["y"]])[0])
    fmu.terminate()
    fmu.freeInstance()
    got = np.array(got)
    bad = np.nonzero(got != native["lag.tf.out"])[0]
    assert bad.size == 0, (bad[:5], t[bad[:5]] * 30, got[bad[:3]] - native["lag.tf.out"][bad[:3]])


@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_a_pid_controller_subsystem_replayed_equals_the_native_loop_bit_for_bit(write, tmp_path, version):
    """The controller of a closed loop exported with --subsystem, fed the native run's inputs, gives the native
    run's commands exactly (the same C plan), with communication steps of one and of a third of a tick."""
    write("pid_ctrl.yaml", PID_CTRL)
    loop = write("loop.yaml", LOOP)
    r = _export(loop, tmp_path / "ctrl.fmu", subsystem="ctrl", fmi_version=version, kind="cs")
    assert r.inputs == ["ref", "y"] and r.outputs == ["u"] and "kp" in r.parameters
    native = simulate(loop)
    t, ref, y, u = native.time, native["ref.out"], native["plant.out"], native["ctrl.pid.out"]
    assert abs(y[-1] - 1.0) < 1e-2                                       # the loop settles on the reference
    for per_tick in (1, 3):
        fmu, vr, v3 = _slave(tmp_path / "ctrl.fmu")
        _init(fmu, v3)
        assert _get(fmu, v3, [vr["kp"]]) == [3.0]                        # the subsystem's given value
        got = []
        for i in range(0, len(t) - 1, 3 // per_tick):
            _set(fmu, v3, [vr["ref"], vr["y"]], [ref[i], y[i]])
            got.append((i, _get(fmu, v3, [vr["u"]])[0]))
            fmu.doStep(currentCommunicationPoint=t[i], communicationStepSize=t[i + 3 // per_tick] - t[i])
        fmu.terminate()
        fmu.freeInstance()
        idx = np.array([i for i, _ in got])
        assert np.array_equal(np.array([g for _, g in got]), u[idx]), per_tick


# ---------------------------------------------------------------------------------------- Model Exchange

class ME:
    """An ME FMU driven by hand: states, derivatives and indicators as lists of floats."""

    def __init__(self, path, nx, nz=0):
        self.fmu, self.vr, self.v3 = _slave(path, "me")
        self.nx, self.nz = nx, nz
        _init(self.fmu, self.v3)

    def _arr(self, n):
        from ctypes import POINTER, c_double
        a = np.zeros(max(n, 1))
        return a, a.ctypes.data_as(POINTER(c_double))

    def states(self):
        a, p = self._arr(self.nx)
        self.fmu.getContinuousStates(p, self.nx)
        return [float(v) for v in a[:self.nx]]

    def set(self, t, x):
        from ctypes import POINTER, c_double
        self.fmu.setTime(t)
        a = np.array(x, dtype=float)
        self.fmu.setContinuousStates(a.ctypes.data_as(POINTER(c_double)), self.nx)

    def ders(self, t, x):
        self.set(t, x)
        a, p = self._arr(self.nx)
        (self.fmu.getContinuousStateDerivatives if self.v3 else self.fmu.getDerivatives)(p, self.nx)
        return [float(v) for v in a[:self.nx]]

    def indicators(self):
        a, p = self._arr(self.nz)
        self.fmu.getEventIndicators(p, self.nz)
        return [float(v) for v in a[:self.nz]]

    def event(self):
        """The event iteration; (states changed, next event defined, next event time)."""
        out = self.fmu.updateDiscreteStates() if self.v3 else self.fmu.newDiscreteStates()
        return bool(out[3]), bool(out[4]), out[5]

    def completed(self) -> bool:
        r = self.fmu.completedIntegratorStep()
        return bool(r[0])

    def get(self, names):
        return _get(self.fmu, self.v3, [self.vr[n] for n in names])

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def rk4_master(me: ME, per_second: int, n: int, names: list[str]):
    """Fixed-step RK4 (steps of 1/per_second s) over an ME FMU in the engine's arithmetic (runner/compiled/cgen.py: t_k =
    k / per_second, h = t_k+1 - t_k, stages x + h * (a * K)), with its time events handled at the steps they
    fall on; the values of ``names`` at every step, and the event times."""
    _changed, defined, t_next = me.event()
    me.fmu.enterContinuousTimeMode()
    rows, events = [], []
    for k in range(n + 1):
        t = k / per_second
        h = (k + 1) / per_second - t
        if defined and abs(t - t_next) <= 1e-12 * max(1.0, t):
            events.append(t_next)
            me.fmu.enterEventMode()
            _changed, defined, t_next = me.event()
            me.fmu.enterContinuousTimeMode()
        rows.append(me.get(names))
        if k == n:
            break
        x = me.states()
        k0 = me.ders(t, x)
        k1 = me.ders(t + 0.5 * h, [x[q] + h * (0.5 * k0[q]) for q in range(len(x))])
        k2 = me.ders(t + 0.5 * h, [x[q] + h * (0.5 * k1[q]) for q in range(len(x))])
        k3 = me.ders(t + 1.0 * h, [x[q] + h * (1.0 * k2[q]) for q in range(len(x))])
        xn = [x[q] + h * (0.16666666666666666 * k0[q] + 0.3333333333333333 * k1[q] + 0.3333333333333333 * k2[q]
                          + 0.16666666666666666 * k3[q]) for q in range(len(x))]
        me.set((k + 1) / per_second, xn)
        assert not me.completed()
    return rows, events


@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_a_continuous_diagram_as_model_exchange_equals_the_native_run(write, tmp_path, version):
    """States (through an RK4 master in the engine's arithmetic) and derivatives equal the native run's."""
    d = write("lag.yaml", LAG)
    r = _export(d, tmp_path / "lag.fmu", fmi_version=version, kind="both")
    assert r.me and r.cs and r.states == 3
    from fmpy import read_model_description
    md = read_model_description(str(tmp_path / "lag.fmu"))
    deps = {u.variable.name: sorted(d.name for d in u.dependencies) for u in md.outputs}
    x2 = ["x2[0]", "x2[1]"] if version == "2.0" else ["x2"]
    assert deps["y"] == ["tf.x"] and all(deps[n] == ["integ.x[0]", "integ.x[1]"] for n in x2)   # no feedthrough
    der = {u.variable.name: sorted(d.name for d in u.dependencies) for u in md.derivatives}
    assert der["der(tf.x)"] == ["tf.x", "u"] and der["der(integ.x[1])"] == ["integ.x[0]", "integ.x[1]", "tf.x", "u"]
    native = simulate(d)
    me = ME(tmp_path / "lag.fmu", 3)
    assert me.states() == [0.0, 0.25, 1.0]
    rows, events = rk4_master(me, 100, 200, ["y", "x2[0]", "x2[1]"] if version == "2.0" else ["y", "x2"])
    assert events == []
    y = np.array([row[0] for row in rows])
    x2 = np.array([row[1:] for row in rows])
    assert np.array_equal(y, native["tf.out"]) and np.array_equal(x2, native["integ.out"])
    # derivatives at the native states, against the block's own (interpreted) derivative and the analytic lag
    from quadflow.runner.api import compile as compile_plan
    plan = compile_plan(d)
    tf = plan.block("tf").block
    tf.start()
    for i in (0, 50, 200):
        x = [native["tf.out"][i] * 0.5, native["integ.out"][i][0], native["integ.out"][i][1]]   # tf: y = x / tau
        got = me.ders(native.time[i], x)
        assert got[0] == tf.derivative(native.time[i], (x[0],), 2.0)[0]
        assert got[0] == pytest.approx(2.0 - x[0] / 0.5, rel=1e-15)       # dx = u - x / tau, y = x / tau
        assert got[1:] == [2.0, x[0] / 0.5]
    me.close()


def test_model_exchange_event_indicators_are_the_integrators_limits(write, tmp_path):
    """A limited integrator: its states are the value and its mode (0 free, 1 held at the upper limit, -1 at the
    lower), its indicators x - upper, x - lower and the release (u while held, 1 while free); fmpy's ME solver
    locates the limit."""
    from fmpy import simulate_fmu
    d = write("limit.yaml", """
        diagram: limit
        inports:
          u: {value: 1.0}
        outports: [y]
        solver: {method: rk4, step: 0.01, stop: 2}
        blocks:
          integ: {type: Integrator, initial: 0.0, lower: -0.5, upper: 0.8}
        connections:
          - in.u -> integ.in
          - integ.out -> out.y
        """)
    r = _export(d, tmp_path / "limit.fmu", kind="me")
    assert (r.cs, r.me, r.event_indicators) == (False, True, 3)
    me = ME(tmp_path / "limit.fmu", 2, 3)
    for x in (0.0, 0.3, 0.79):
        me.set(0.1, [x, 0.0])
        assert me.indicators() == [x - 0.8, x + 0.5, 1.0]
    me.set(0.1, [0.8, 1.0])                                               # held: the release indicator is u
    assert me.indicators() == [0.0, 1.3, 1.0]
    me.close()
    res = simulate_fmu(str(tmp_path / "limit.fmu"), fmi_type="ModelExchange", stop_time=2, output_interval=0.05,
                       output=["y"])
    y = dict(zip(np.round(res["time"], 6), res["y"]))
    assert y[0.5] == pytest.approx(0.5, abs=1e-9) and y[0.75] == pytest.approx(0.75, abs=1e-9)
    assert all(abs(v - 0.8) < 1e-6 for t, v in y.items() if t >= 0.85)          # held at the limit


@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_multi_rate_model_exchange_time_events_land_on_k_over_350(write, tmp_path, version):
    d = write("counters.yaml", COUNTERS)
    r = _export(d, tmp_path / "c.fmu", fmi_version=version, kind="me")
    assert r.me and r.states == 0
    native = simulate(d)
    me = ME(tmp_path / "c.fmu", 0)
    times, values = [], []
    _changed, defined, t_next = me.event()
    values.append(me.get(["fast", "slow", "fast_at_slow"]))
    while defined and t_next <= 1.0:
        times.append(t_next)
        me.set(t_next, [])
        me.fmu.enterEventMode()
        _changed, defined, t_next = me.event()
        values.append(me.get(["fast", "slow", "fast_at_slow"]))
    me.close()
    assert times == [float(Fraction(k, 350)) for k in range(1, 351)]        # exactly k/350 s, the 1/50 hits among
    want = np.stack([native["add_f.out"], native["add_s.out"], native["hold.out"]], axis=1)
    assert np.array_equal(np.array(values), want)


# ---------------------------------------------------------------------------------------- parameters, errors, CLI

@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_a_tunable_parameter_changes_the_gain_and_a_nonlinear_one_is_not_offered(write, tmp_path, version):
    from fmpy import simulate_fmu
    d = write("lag.yaml", LAG)
    r = _export(d, tmp_path / "lag.fmu", fmi_version=version, kind="cs")
    assert r.parameters == ["k", "x0"] and "nonlinearly" in r.excluded["tau"]
    from fmpy import read_model_description
    md = {v.name: v for v in read_model_description(str(tmp_path / "lag.fmu")).modelVariables}
    assert (md["k"].variability, md["x0"].variability) == ("tunable", "fixed")     # x0 is an initial state
    res = simulate_fmu(str(tmp_path / "lag.fmu"), stop_time=2, output_interval=0.5,
                       start_values={"k": 3.0, "x0": -1.0}, output=["y", "x2"])
    y = res["y"][-1]
    x2 = res["x2"][-1] if version == "3.0" else None
    assert y == pytest.approx(3.0 * (1 - math.exp(-2 / 0.5)), rel=1e-9)             # the lag's analytic step
    if x2 is not None:
        assert x2[0] == pytest.approx(-1.0 + 3.0 * 2, rel=1e-12)


def test_the_fmu_section_chooses_the_parameters(write, tmp_path):
    d = write("lag.yaml", LAG + "fmu: {parameters: [k], name: lag_k}\n")
    r = _export(d, tmp_path / "a.fmu", kind="cs")
    assert r.parameters == ["k"] and r.excluded == {}
    d2 = write("lag2.yaml", LAG + "fmu: {parameters: [tau]}\n")
    with pytest.raises(FMUError, match="'tau' cannot be an FMU parameter: block tf depends on it nonlinearly"):
        _export(d2, tmp_path / "b.fmu")
    d3 = write("lag3.yaml", LAG + "fmu: {parameters: none}\n")
    assert _export(d3, tmp_path / "c.fmu", kind="cs").parameters == []


def test_what_cannot_be_exported_is_said(write, tmp_path):
    from quadflow.fmu.export import export_diagram
    reset = write("reset.yaml", """
        diagram: reset
        inports: [u, r]
        outports: [y]
        blocks:
          integ: {type: Integrator, reset: rising}
        connections:
          - in.u -> integ.in
          - in.r -> integ.reset
          - integ.out -> out.y
        """)
    r = _export(reset, tmp_path / "r.fmu")           # its reset edge: an event indicator in ME, nothing to say
    assert (r.cs, r.me) == (True, True) and (r.states, r.event_indicators) == (2, 1)
    assert "discrete state" not in r.summary()
    relay = write("relay.yaml", """
        diagram: relay
        inports: [u]
        outports: [y]
        blocks:
          rel: {type: Relay, on_point: 0.5, off_point: 0.0, zero_crossing: false}
        connections:
          - in.u -> rel.in
          - rel.out -> out.y
        """)
    r = _export(relay, tmp_path / "rel.fmu")         # its state changes at completed integrator steps in ME
    assert (r.cs, r.me) == (True, True) and "rel update their discrete state at every completed" in r.summary()
    with pytest.raises(FMUError, match="--kind: expected one of auto, cs, me, both"):
        export_diagram(reset, tmp_path / "r.fmu", kind="mex")
    noout = write("noout.yaml", "diagram: n\nblocks:\n  c: {type: Constant, value: 1}\n")
    with pytest.raises(FMUError, match="no outports"):
        export_diagram(noout, tmp_path / "n.fmu")
    write("twice.py", """
        from quadflow.blocks.core.base import Block, Port, register

        @register(category="user")
        class TwiceForExport(Block):
            inputs = (Port("in"),)
            outputs = (Port("out"),)

            def output(self, t, u):
                return 2.0 * u
        """)
    py = write("py.yaml", "diagram: p\nimports: [twice.py]\ninports: [u]\noutports: [y]\nblocks:\n"
                          "  s: {type: TwiceForExport}\nconnections:\n  - in.u -> s.in\n  - s.out -> out.y\n")
    with pytest.raises(FMUError, match=r"have no kernels .*: s \(types: TwiceForExport\)"):
        export_diagram(py, tmp_path / "p.fmu")
    noisy = write("noisy.yaml", "diagram: n\noutports: [y]\nblocks:\n  r: {type: RandomNumber, seed: 3, "
                                "sample_time: 0.01}\nconnections:\n  - r.out -> out.y\n")
    with pytest.raises(FMUError, match="random blocks draw from numpy's generator.*: r "):
        export_diagram(noisy, tmp_path / "n.fmu")
    write("pid_ctrl.yaml", PID_CTRL)
    loop = write("loop.yaml", LOOP)
    from quadflow.blocks.core.errors import QuadflowError
    with pytest.raises(QuadflowError, match="'nope' is not a subsystem of loop.yaml .its subsystems: ctrl."):
        export_diagram(loop, tmp_path / "x.fmu", subsystem="nope")


def test_cli_export_help_info_and_errors(write, tmp_path, capsys):
    from quadflow.runner.cli import main
    with pytest.raises(SystemExit):
        main(["fmu", "export", "--help"])
    text = capsys.readouterr().out
    for phrase in ("--subsystem", "--kind", "fmu: {parameters: all | none | [kp, kd]}", "not a multiple",
                   "nextEventTime", "event indicators", "name[i]", "no Python at run time"):
        assert phrase in text, phrase
    d = write("counters.yaml", COUNTERS)
    out = tmp_path / "c.fmu"
    assert main(["fmu", "export", str(d), "--fmi", "3.0", "--out", str(out)]) == 0
    assert "Co-Simulation + Model Exchange" in capsys.readouterr().out
    assert main(["fmu", "info", str(out)]) == 0
    info = capsys.readouterr().out
    for name in ("inc", "fast", "slow", "fast_at_slow"):
        assert name in info
    assert main(["fmu", "export", str(d), "--subsystem", "x", "--out", str(tmp_path / "x.fmu")]) == 2
    assert "not a subsystem" in capsys.readouterr().err


def test_fmi2_exports_pass_the_compliance_checker_where_there_is_one(write, tmp_path):
    import subprocess
    checker = next((shutil.which(n) for n in ("fmuCheck.linux64", "fmuCheck") if shutil.which(n)), None)
    if checker is None:
        pytest.skip("the FMI compliance checker (fmuCheck) is not installed on this machine")
    d = write("counters.yaml", COUNTERS)
    for kind in ("cs", "me"):
        _export(d, tmp_path / f"{kind}.fmu", kind=kind)
        r = subprocess.run([checker, "-h", str(1 / 350), "-s", "1", str(tmp_path / f"{kind}.fmu")],
                           capture_output=True, text=True)
        assert r.returncode == 0, r.stderr


@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_fmu_state_save_restore_and_serialize(write, tmp_path, version):
    """getFMUstate / setFMUstate and serialization: stepping again from a restored state gives the same values."""
    d = write("lag.yaml", LAG)
    _export(d, tmp_path / "lag.fmu", fmi_version=version, kind="cs")
    fmu, vr, v3 = _slave(tmp_path / "lag.fmu")
    _init(fmu, v3)
    for k in range(50):
        fmu.doStep(currentCommunicationPoint=k / 100, communicationStepSize=0.01)
    state = fmu.getFMUState() if v3 else fmu.getFMUstate()
    blob = fmu.serializeFMUState(state) if v3 else fmu.serializeFMUstate(state)
    first = []
    for k in range(50, 80):
        fmu.doStep(currentCommunicationPoint=k / 100, communicationStepSize=0.01)
        first.append(_get(fmu, v3, [vr["y"]])[0])
    for restore in ("state", "blob"):
        if restore == "state":
            (fmu.setFMUState if v3 else fmu.setFMUstate)(state)
        else:
            again = fmu.deserializeFMUState(blob) if v3 else fmu.deSerializeFMUstate(blob)
            (fmu.setFMUState if v3 else fmu.setFMUstate)(again)
        second = []
        for k in range(50, 80):
            fmu.doStep(currentCommunicationPoint=k / 100, communicationStepSize=0.01)
            second.append(_get(fmu, v3, [vr["y"]])[0])
        assert second == first, restore
    fmu.terminate()
    fmu.freeInstance()
