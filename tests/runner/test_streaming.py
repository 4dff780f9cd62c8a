"""Memory bounded by design: the schedule is computed a window at a time (and equals the schedule counted tick by
tick), a run of 10^9 steps starts at once in constant memory, and logged signals stream to an HDF5 store in
chunks that read back exactly."""
from __future__ import annotations

import json
import shutil
import tracemalloc
from fractions import Fraction
from pathlib import Path
from types import SimpleNamespace

import h5py
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from quadflow.blocks.core.base import SampleTime
from quadflow.runner.api import compile, simulate
from quadflow.runner.cli import main
from quadflow.runner.interpreted.engine import Simulation
from quadflow.runner.plan.schedule import Cursor, Schedule

DATA = Path(__file__).parent / "data"


def brute_force(k0, k1, step, groups, log_every):
    """The schedule by its definition, one tick at a time: (tick, mask, logged)."""
    out = []
    for k in range(k0, k1 + 1):
        mask = sum(1 << g for g, (p, off) in enumerate(groups) if (k - off) % p == 0 and k >= off)
        hit = k in (k0, k1) or (step and (k - k0) % step == 0) or mask or (log_every and (k - k0) % log_every == 0)
        if hit:
            out.append((k, mask, True if not log_every else (k - k0) % log_every == 0))
    return out


def fake_plan(k0, k1, step, groups, log_every):
    base = Fraction(1, 1000)
    solver = SimpleNamespace(start=k0 * base, stop=k1 * base, step=step * base if step else None,
                             log_interval=log_every * base if log_every else None,
                             table=SimpleNamespace(adaptive=step is None))
    return SimpleNamespace(solver=solver, base=base,
                           groups=[SampleTime("discrete", p * base, off * base) for p, off in groups])


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 40), st.integers(1, 400), st.one_of(st.none(), st.integers(1, 9)),
       st.lists(st.tuples(st.integers(2, 30), st.integers(0, 29)).map(lambda t: (t[0], t[1] % t[0])), max_size=3),
       st.one_of(st.none(), st.integers(1, 13)), st.integers(2, 17))
def test_windows_and_patterns_equal_the_schedule_counted_tick_by_tick(k0, n, step, groups, log_every, size):
    k1 = k0 + n
    want = brute_force(k0, k1, step, groups, log_every)
    sched = Schedule(fake_plan(k0, k1, step, groups, log_every))
    got, prev_last = [], None
    for ticks, times, masks, logmask, final in sched.windows(size):
        assert len(ticks) <= size
        rows = list(zip(ticks.tolist(), masks.tolist(), logmask.tolist()))
        if prev_last is not None:
            assert rows[0] == prev_last                  # windows overlap by one tick
            rows = rows[1:]
        got += rows
        prev_last = got[-1]
        assert np.array_equal(times, ticks / 1000)
    assert got == want
    assert sched.patterns() == sorted({2 * m + lg for _k, m, lg in want}) or step is None
    cur, seen = Cursor(sched, size), []
    while True:
        seen.append((round(cur.t * 1000), cur.mask, cur.log))
        if cur.last:
            break
        cur.advance()
    assert seen == want


def test_a_billion_step_run_starts_at_once_in_constant_memory(tmp_path):
    shutil.copy(DATA / "user_blocks.py", tmp_path / "user_blocks.py")
    (tmp_path / "d.yaml").write_text("""diagram: long
imports: [user_blocks.py]
solver: {method: rk4, step: 0.001, stop: 1000000}
blocks:
  src: {type: Step, time: 0}
  stop_here: {type: InterruptAt, at: 0.5}
  z: {type: UnitDelay, sample_time: 0.003}
connections: [src.out -> stop_here.in, src.out -> z.in]
log: [stop_here.out, z.out]
""")
    tracemalloc.start()
    sim = Simulation(compile(tmp_path / "d.yaml"))         # 10^9 steps
    res = sim.run()
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert res.status == "interrupted" and res.rows == 500
    # the whole schedule as int64 ticks, float times and masks would be 24 GB; one window and one chunk are MBs
    assert peak < 64 * 2 ** 20, peak


def test_signals_stream_to_the_store_and_read_back_exactly(tmp_path):
    (tmp_path / "d.yaml").write_text("""diagram: lag
solver: {method: rk4, step: 0.001, stop: 30, log_interval: 0.003}
blocks:
  src: {type: Step, time: 0}
  lag: {type: TransferFunction, num: [1], den: [0.5, 1]}
  vec: {type: Mux, inputs: 2}
connections: [src.out -> lag.in, src.out -> vec.in1, lag.out -> vec.in2]
log: [lag.out, vec.out]
""")
    out = tmp_path / "res"
    assert main(["run", str(tmp_path / "d.yaml"), "--out", str(out), "--no-plot"]) == 0
    mem = simulate(tmp_path / "d.yaml")
    with h5py.File(out / "signals.h5") as f:
        assert list(f.attrs["labels"]) == ["lag.out", "vec.out"]
        t = f["time"][:]
        assert len(t) == 10001 and np.array_equal(t, mem.time)                  # 0, 0.003, ..., 30
        assert np.max(np.abs(f["lag.out"][:] - (1 - np.exp(-t / 0.5)))) < 1e-9  # the analytic response
        assert f["vec.out"].shape == (10001, 2) and np.array_equal(f["vec.out"][:, 1], f["lag.out"][:])
        assert f["lag.out"].chunks is not None                                 # written chunk by chunk
    npz = np.load(out / "signals.npz")
    assert np.array_equal(npz["lag.out"], mem["lag.out"]) and np.array_equal(npz["time"], mem.time)
    rec = json.loads((out / "run.json").read_text())
    assert rec["rows"] == 10001 and "signals.h5" in rec["outputs"]


@pytest.mark.parametrize("at", [0.2, 0.5, 5.0, 11.0])
def test_a_failure_mid_chunk_keeps_exactly_the_rows_before_it(tmp_path, at):
    shutil.copy(DATA / "user_blocks.py", tmp_path / "user_blocks.py")
    (tmp_path / "d.yaml").write_text(f"""diagram: cut
imports: [user_blocks.py]
solver: {{method: rk4, step: 0.0001, stop: 20}}
blocks:
  src: {{type: Clock}}
  stop_here: {{type: InterruptAt, at: {at}}}
connections: [src.out -> stop_here.in]
log: [src.out, stop_here.out]
""")
    res = simulate(tmp_path / "d.yaml", raise_on_error=False)
    assert res.status == "interrupted"
    n = round(at / 0.0001)                      # rows at t = 0, 1e-4, ..., at - 1e-4
    assert res.rows == n and np.allclose(res["src.out"], np.arange(n) * 1e-4, atol=1e-12)
    if at == 11.0:
        assert n > res.chunk_rows                # this cut falls after a chunk was handed to the store


CHILD = r"""
import resource, sys
from quadflow.runner.api import compile
from quadflow.runner.interpreted.engine import Simulation
Simulation(compile(sys.argv[1], {"stop": "1"})).run(store=sys.argv[2] + "/warm.h5").store.close()   # warm
sim = Simulation(compile(sys.argv[1]))
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
res = sim.run(store=sys.argv[2] + "/s.h5")
res.store.close()
print(res.rows, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before)
"""


def test_streaming_to_hdf5_keeps_native_memory_flat(tmp_path):
    """HDF5's chunk cache would keep every written chunk (the whole run) in memory: measured in a fresh process,
    peak RSS grows by far less than the signals' size."""
    import subprocess
    import sys
    signals = 40
    lines = ["diagram: wide", "parameters: {stop: 300}", "solver: {method: rk4, step: 0.001, stop: stop}",
             "blocks:", "  src: {type: Clock}", f"  g: {{type: Gain, gain: 'linspace(1, 2, {signals})'}}",
             f"  d: {{type: Demux, outputs: {signals}}}", "connections: [src.out -> g.in, g.out -> d.in]",
             "log: [" + ", ".join(f"d.out{k}" for k in range(1, signals + 1)) + "]"]
    path = tmp_path / "wide.yaml"
    path.write_text("\n".join(lines) + "\n")
    out = subprocess.run([sys.executable, "-c", CHILD, str(path), str(tmp_path)], capture_output=True, text=True,
                         timeout=600)
    assert out.returncode == 0, out.stderr
    rows, grown_kb = map(int, out.stdout.split())
    data_mb = rows * (signals + 1) * 8 / 2 ** 20            # 300001 rows: 94 MB of signals
    assert rows == 300001 and grown_kb / 1024 < data_mb / 3, (grown_kb / 1024, data_mb)
