"""The two engine tiers: every diagram of diagrams/, diagrams/experiments/ and diagrams/missions/ logs the same signals compiled and
interpreted, bit for bit (seeds and noise included); --engine auto/compiled/interpreted; the compiled tier's
cache and errors."""
from __future__ import annotations

import numpy as np
import pytest

from quadflow.blocks.core.errors import QuadflowError
from quadflow.runner.compiled import ccompile
from quadflow.runner.api import compile, make_simulation, simulate
from quadflow.runner.cli import main
from quadflow.runner.compiled.ctier import CompiledSimulation, python_only_blocks
from quadflow.runner.interpreted.engine import Simulation

ROOT = __import__("pathlib").Path(__file__).resolve().parents[2]

DIAGRAMS = [p for p in sorted((ROOT / "diagrams").glob("*.yaml")) + sorted((ROOT / "diagrams" / "experiments").glob(
    "*.yaml")) + sorted((ROOT / "diagrams" / "missions").glob("*.yaml")) if any(line.startswith("diagram:") for line in p.read_text().splitlines())]   # not FIS twins
needs_cc = pytest.mark.skipif(ccompile.find_compiler() is None, reason="no C compiler")


@needs_cc
def test_a_kernel_the_translator_cannot_take_runs_interpreted_under_auto(write):
    """A kernel block whose kernel is outside the translatable subset (a while loop): auto runs interpreted and
    says why, compiled refuses with the translator's message; neither crashes."""
    write("odd.py", """
        from quadflow.blocks.core.base import Port, register
        from quadflow.blocks.core.kernel import KernelBlock, KernelState, Kernels, kernel

        @kernel
        def halve_until_small(P, u):
            v = u
            while v > 1.0:
                v = v / 2.0
            return v

        @register
        class HalveUntilSmall(KernelBlock):
            \"\"\"y = u halved until it is at most 1.\"\"\"
            inputs = (Port("in"),)
            outputs = (Port("out"),)
            kernels = Kernels(output=halve_until_small)

            def kernel_state(self):
                return KernelState((0.0,))
        """)
    path = write("odd.yaml", """
        diagram: odd
        imports: [odd.py]
        solver: {method: rk4, step: 0.1, stop: 0.2}
        blocks:
          c: {type: Constant, value: 5.0}
          h: {type: HalveUntilSmall}
        connections: [c.out -> h.in]
        log: [h.out]
        """)
    sim = make_simulation(compile(path), "auto")
    assert sim.tier == "interpreted" and "halve_until_small" in sim.engine_note
    assert sim.run()["h.out"][-1] == 0.625
    with pytest.raises(QuadflowError, match="--engine compiled: .*halve_until_small"):
        make_simulation(compile(path), "compiled")


@needs_cc
@pytest.mark.single_tier
@pytest.mark.parametrize("path", DIAGRAMS, ids=lambda p: p.name)
def test_every_diagram_is_bit_identical_in_both_tiers(path):
    from quadflow.blocks.core.errors import FMUError
    try:
        plan = compile(path)
    except FMUError:
        pytest.skip(f"{path.name} holds an FMU that is exported elsewhere (Python-only anyway)")
    if python_only_blocks(plan):
        kinds = {plan.block(b).block.type_name for b in python_only_blocks(plan)}
        assert kinds <= {"FMU"}, f"{path.name}: blocks without kernels: {kinds}"
        pytest.skip(f"{path.name} holds an FMU (Python-only)")
    stop = min(float(plan.solver.stop), 12.0)       # the first 12 s: every mode of the long flights
    interp = Simulation(compile(path, stop=stop)).run()
    comp = CompiledSimulation(compile(path, stop=stop)).run()
    assert interp.status == comp.status == "completed", (interp.error, comp.error)
    assert np.array_equal(interp.time, comp.time)
    for label in interp.labels:
        assert np.array_equal(interp[label], comp[label]), label


@pytest.fixture
def registry_restored():
    """The block registry as it was before the test: the block the test registers itself does not leak into
    later tests of the same process (pytest-xdist runs many files in one worker), e.g. into the general
    schema's block list."""
    from quadflow.blocks.core.base import REGISTRY
    from quadflow.runner.model.library import library
    library()                       # the built-in blocks first: they stay
    saved = dict(REGISTRY)
    yield
    for name in set(REGISTRY) - set(saved):
        del REGISTRY[name]


def test_fmu_diagram_runs_interpreted_under_auto_and_is_refused_compiled(tmp_path, write, registry_restored):
    # a Python-only user block keeps the diagram interpreted: auto says which, compiled refuses naming it
    (tmp_path / "userblock.py").write_text(
        "from quadflow.blocks.core.base import Block, Port, register\n"
        "@register\nclass Twice2(Block):\n    inputs = (Port('in'),)\n    outputs = (Port('out'),)\n"
        "    def output(self, t, u):\n        return 2.0 * u\n")
    import sys
    sys.path.insert(0, str(tmp_path))
    try:
        import userblock  # noqa: F401
    finally:
        sys.path.remove(str(tmp_path))
    path = write("user.yaml", """
        diagram: user
        solver: {method: rk4, step: 0.01, stop: 0.1}
        blocks:
          src: {type: Step, time: 0}
          tw: {type: Twice2}
        connections: [src.out -> tw.in]
        log: [tw.out]
        """)
    sim = make_simulation(compile(path), "auto")
    assert sim.tier == "interpreted" and "tw" in sim.engine_note and "Twice2" in sim.engine_note
    res = sim.run()
    assert res.ok and res.extra["engine"]["tier"] == "interpreted" and "tw" in res.extra["engine"]["note"]
    with pytest.raises(QuadflowError, match="--engine compiled: .*tw .*Twice2"):
        make_simulation(compile(path), "compiled")
    assert main(["run", str(path), "--engine", "compiled"]) == 2


@needs_cc
def test_auto_compiles_records_the_compiler_and_reuses_the_cache(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("QUADFLOW_CACHE", str(tmp_path / "cache"))
    pid = ROOT / "bench" / "pid_loop.yaml"
    first = make_simulation(compile(pid, overrides={"kp": "2.0"}), "auto")
    assert first.tier == "compiled" and not first.cached
    # parameters given as overrides (--set, a study's factors) stay data: the same C for another value
    again = make_simulation(compile(pid, overrides={"kp": "2.5"}), "auto")
    assert again.cached and again.library_path == first.library_path
    res = again.run()
    rec = res.record()
    assert rec["engine"]["tier"] == "compiled" and rec["engine"]["compiler"]["command"]
    interp = make_simulation(compile(pid, overrides={"kp": "2.5"}), "interpreted").run()
    assert np.array_equal(res["plant.out"], interp["plant.out"])
    assert main(["build", str(pid), "--emit-c", str(tmp_path / "c")]) == 0
    text = (tmp_path / "c" / "bench_pid.c").read_text()
    assert "int qf_run(qf_model *m, int64_t max_steps)" in text and "qf_pid_continuous_output" in text


@needs_cc
def test_emitted_c_is_the_c_a_run_compiles(tmp_path, capsys):
    # the run compiles its non-tunable parameters in as constants; --emit-c must write that code, not another
    pid = ROOT / "bench" / "pid_loop.yaml"
    sim = make_simulation(compile(pid), "compiled")
    assert main(["build", str(pid), "--emit-c", str(tmp_path / "c")]) == 0
    assert (tmp_path / "c" / "bench_pid.c").read_text() == sim.cplan.source
    assert f"cached {sim.library_path}" in capsys.readouterr().out
    # a parameter given with --set stays a run-time value in both
    sim = make_simulation(compile(pid, overrides={"kp": "2.5"}), "compiled")
    assert main(["build", str(pid), "--set", "kp=2.5", "--emit-c", str(tmp_path / "d")]) == 0
    assert (tmp_path / "d" / "bench_pid.c").read_text() == sim.cplan.source


@pytest.mark.parametrize("flags, refused", [
    ("-march=x86-64-v3", ["-march=x86-64-v3"]), ("-O3 -ffast-math", ["-ffast-math"]), ("-Ofast", ["-Ofast"]),
    ("-mfma -mavx2", ["-mfma", "-mavx2"]), ("-ffp-contract=fast", ["-ffp-contract=fast"]),
    ("-mfpmath=387", ["-mfpmath=387"]), ("-fno-signed-zeros", ["-fno-signed-zeros"]), ("-m32", ["-m32"])])
def test_compiler_flags_that_change_arithmetic_are_refused(monkeypatch, flags, refused):
    # the compiled tier equals the interpreted tier bit for bit only with IEEE arithmetic as Python does it
    from quadflow.runner.compiled import ccompile
    monkeypatch.setenv("QUADFLOW_CC", f"gcc {flags}")
    ccompile.find_compiler.cache_clear()
    try:
        with pytest.raises(ccompile.CompilerError, match="may change floating-point results") as err:
            ccompile.find_compiler()
        assert all(f in str(err.value) for f in refused)
    finally:
        monkeypatch.delenv("QUADFLOW_CC")
        ccompile.find_compiler.cache_clear()


@needs_cc
def test_compiler_flags_that_keep_arithmetic_pass(monkeypatch):
    from quadflow.runner.compiled import ccompile
    cc = ccompile.find_compiler().argv[0]
    monkeypatch.setenv("QUADFLOW_CC", f"{cc} -O2 -m64 -mtune=generic -ffp-contract=off")
    ccompile.find_compiler.cache_clear()
    try:
        assert ccompile.find_compiler().argv[1:] == ("-O2", "-m64", "-mtune=generic", "-ffp-contract=off")
        assert not any(ccompile._changes_arithmetic(w) for w in ("-m", "ziglang", "cc", "-O3", "-g", "-I/x"))
    finally:
        monkeypatch.delenv("QUADFLOW_CC")
        ccompile.find_compiler.cache_clear()


def test_unknown_engine_is_a_clear_error():
    with pytest.raises(QuadflowError, match="--engine: expected one of auto, compiled, interpreted"):
        make_simulation(compile(ROOT / "bench" / "pid_loop.yaml"), "fast")


NONFINITE = """
diagram: overflow
solver: {solver}
blocks:
  src: {{type: Ramp, slope: 1}}
  big: {{type: Gain, gain: 1.0e308}}
  mix: {{type: Mux, inputs: 2}}
  neg: {{type: Gain, gain: -1}}
  diff: {{type: Sum, signs: "++"}}
  lag: {{type: TransferFunction, num: [1], den: [0.5, 1]}}
  k: {{type: Constant, value: {constant}}}
  kk: {{type: Gain, gain: 10}}
connections: [src.out -> big.in, big.out -> mix.in1, src.out -> mix.in2, big.out -> neg.in, big.out -> diff.in1,
              neg.out -> diff.in2, src.out -> lag.in, k.out -> kk.in]
log: [lag.out, mix.out, kk.out]
"""


@needs_cc
@pytest.mark.single_tier
@pytest.mark.parametrize("solver", ["{method: rk4, step: 0.1, stop: 3}",
                                    "{method: dopri5, stop: 3, log_interval: 0.1, max_step: 0.1}"])
def test_a_signal_that_overflows_stops_both_tiers_at_the_same_time_and_block(write, solver):
    # 1e308 t exceeds the largest double (1.797e308) first at t = 1.8: big.out is inf there (and diff.out
    # = inf - inf is NaN, but big comes first in execution order); the row at 1.8 is not logged
    path = write("d.yaml", NONFINITE.format(solver=solver, constant=1))
    runs = [Simulation(compile(path)).run(), CompiledSimulation(compile(path)).run()]
    for res in runs:
        assert res.status == "failed" and res.error.block == "big", res.error
        assert res.error.time == pytest.approx(1.8) and "signal big.out became NaN or infinite" in str(res.error)
        assert "d.yaml:5" in str(res.error)
        assert res.time[-1] == pytest.approx(1.7) and np.isfinite(res["mix.out"]).all()
    assert np.array_equal(runs[0].time, runs[1].time) and np.array_equal(runs[0]["lag.out"], runs[1]["lag.out"])


@needs_cc
@pytest.mark.single_tier
def test_a_constant_that_overflows_stops_both_tiers_before_the_first_step(write):
    path = write("d.yaml", NONFINITE.format(solver="{method: rk4, step: 0.1, stop: 3}", constant="1.0e308"))
    for res in (Simulation(compile(path)).run(), CompiledSimulation(compile(path)).run()):
        assert res.status == "failed" and res.error.block == "kk" and res.error.time == 0.0, res.error
        assert res.rows == 0


@needs_cc
@pytest.mark.single_tier
def test_the_compiled_tier_streams_its_log_into_the_store_a_chunk_at_a_time(tmp_path, monkeypatch):
    # chunks of 256 rows (the smallest): a 10 s run logged every 1 ms is 10,001 rows in 40 chunks, streamed
    # into an HDF5 file; the C log buffer holds one chunk, and the rows equal the interpreted run's
    from quadflow.runner.results import results as results_module
    monkeypatch.setattr(results_module, "CHUNK_BYTES", 1)
    plan = compile(ROOT / "bench" / "pid_loop.yaml", stop=10)
    sim = CompiledSimulation(plan)
    res = sim.run(store=tmp_path / "signals.h5")
    assert res.ok and res.chunk_rows == 256 and res.rows == 10001
    assert sim._keep[0]["log"].shape[0] == 256
    interp = Simulation(compile(ROOT / "bench" / "pid_loop.yaml", stop=10)).run()
    assert np.array_equal(res.time, interp.time)
    for label in interp.labels:
        assert np.array_equal(res[label], interp[label]), label
    res.store.close()


def _chain(n: int) -> str:
    lines = ["diagram: chain", "solver: {method: rk4, step: 0.001, stop: 0.01}", "blocks:",
             "  src: {type: Step, time: 0}"]
    lines += [f"  lag{i}: {{type: TransferFunction, num: [1], den: [0.1, 1]}}" for i in range(n)]
    lines += ["connections:", "  - src.out -> lag0.in"] + [f"  - lag{i - 1}.out -> lag{i}.in" for i in range(1, n)]
    return "\n".join(lines + [f"log: [lag0.out, lag{n - 1}.out]"]) + "\n"


@pytest.mark.single_tier
def test_a_large_plan_is_generated_in_the_large_form_and_equals_the_cells(write, monkeypatch):
    """Above pygen.CELL_LIMIT blocks, signals and states the interpreted tier is generated by
    runner/interpreted/pygen_large.py: a 2,500-block chain is built that way, its first lag follows the exact solution to
    RK4's accuracy and both tiers log the same bits; the flagship forced into the large form logs, bit for bit,
    what its closure cells log. (tests/runner/test_engine.py and others run in both forms too: plan_form.)"""
    from quadflow.runner.interpreted import pygen
    big = compile(write("chain.yaml", _chain(2500)))
    assert pygen.is_large(big)
    sim = Simulation(big)
    assert "def step_major(t, h, *y):" in sim.gen.source
    res = sim.run()
    assert res.ok
    np.testing.assert_allclose(res["lag0.out"], 1 - np.exp(-res.time / 0.1), rtol=0, atol=1e-9)   # RK4, 1 ms
    if ccompile.find_compiler() is not None:
        compiled = CompiledSimulation(big).run()
        assert np.array_equal(compiled["lag2499.out"], res["lag2499.out"])
        assert np.array_equal(compiled["lag0.out"], res["lag0.out"])
    flagship = compile(ROOT / "diagrams" / "hybrid_flight.yaml")
    assert not pygen.is_large(flagship)       # an ordinary diagram keeps its cells
    cells = Simulation(flagship).run()
    monkeypatch.setattr(pygen, "CELL_LIMIT", 0)
    sim = Simulation(compile(ROOT / "diagrams" / "hybrid_flight.yaml"))
    assert "def step_major(t, h, *y):" in sim.gen.source
    large = sim.run()
    assert cells.ok and large.ok
    assert np.array_equal(cells.time, large.time)
    for name in cells.signals():
        assert np.array_equal(cells[name], large[name]), name


@pytest.mark.single_tier
def test_the_large_form_grows_linearly_in_functions_of_bounded_size(write):
    """What makes building a 100,000-block diagram linear (bench/bench_build.py times it): the large form's
    source has the same number of lines per block at 2,000 and 4,000 blocks, no function longer than
    pygen_large.LINES_PER_PART block lines (plus its frame), and no line that grows with the plan (no function
    that lists every state or signal); each top-level function is compiled alone."""
    from quadflow.runner.interpreted import pygen_large
    texts = {}
    for n in (2000, 4000):
        sim = Simulation(compile(write(f"chain{n}.yaml", _chain(n))))
        texts[n] = sim.gen.source
        assert sim.run().ok
    lines = {n: t.splitlines() for n, t in texts.items()}
    assert 1.98 < len(lines[4000]) / len(lines[2000]) < 2.02
    assert max(map(len, lines[4000])) <= max(map(len, lines[2000])) * 1.05
    for n, text in lines.items():
        starts = [k for k, line in enumerate(text) if line.startswith("def ")] + [len(text)]
        longest = max(b - a for a, b in zip(starts, starts[1:]))
        assert longest <= pygen_large.LINES_PER_PART + 8, (n, longest)
        assert len(pygen_large._compiled_units(texts[n])) == len(starts) - 1 + sum(
            1 for line in text if line and not line[0].isspace() and not line.startswith("def "))


@needs_cc
def test_a_flat_output_kernel_with_one_scalar_output_runs_in_both_tiers(write):
    """flat_outputs with a single scalar port: the kernel returns the 1-tuple of its one element; both tiers
    take its element (the interpreted tier stored the tuple itself and failed)."""
    write("flat.py", """
        from quadflow.blocks.core.base import Port, register
        from quadflow.blocks.core.kernel import KernelBlock, KernelState, Kernels, kernel

        @kernel
        def plus_one_flat(P, u):
            return (u + 1.0,)

        @register
        class PlusOneFlat(KernelBlock):
            \"\"\"y = u + 1, its kernel returning the flat tuple of its outputs.\"\"\"
            inputs = (Port("in"),)
            outputs = (Port("out"),)
            kernels = Kernels(output=plus_one_flat, flat_outputs=True)

            def kernel_state(self):
                return KernelState((0.0,))
        """)
    path = write("flat.yaml", """
        diagram: flat
        imports: [flat.py]
        solver: {method: rk4, step: 0.1, stop: 0.2}
        blocks:
          c: {type: Constant, value: 2.0}
          p: {type: PlusOneFlat}
        connections: [c.out -> p.in]
        log: [p.out]
        """)
    for engine in ("interpreted", "compiled"):
        assert simulate(path, engine=engine)["p.out"].tolist() == [3.0, 3.0, 3.0]
