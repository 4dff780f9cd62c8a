"""A FIS larger than the fuzzy kernel's old fixed working array (130 MF slots) overflowed it
(compiled y = 0.5 instead of 1/3, a C stack-buffer overflow; interpreted IndexError; `fis eval` internal error).
Every kernel array is now sized from the FIS, and the compiled tier takes FISs up to KERNEL_MAX_FLOATS. Each
size is checked against an independent numpy Mamdani computation: at the compiled cap in both tiers, past it
(interpreted, refused by --engine compiled with the block named), at the loader's max_fis_mfs (interpreted and
`fis eval`) and past that (exit 2 naming the file and the limit). A FIFO given as a .fis file is refused, not
waited on."""
from __future__ import annotations

import os
import threading
from pathlib import Path

import numpy as np
import pytest

from quadflow.blocks.core import limits
from quadflow.blocks.core.errors import QuadflowError
from quadflow.blocks.fuzzy.fis_format import FISError, read_fis
from quadflow.blocks.fuzzy.kernels import KERNEL_MAX_FLOATS, compiled_size
from quadflow.runner.compiled import ccompile
from quadflow.runner.api import simulate
from quadflow.runner.cli import main

pytestmark = pytest.mark.single_tier          # the tiers are chosen explicitly below

OUT_MFS = ((-0.5, 0.0, 0.5), (0.0, 0.5, 1.0), (0.5, 1.0, 1.5))   # y's lo, mid, hi on [0, 1]
N_NOT = 3                                                        # rules "x is NOT MF_k" (k = n, n-1, n-2)


def fis_text(n: int) -> str:
    """One input x on [0, n] with n triangles MF_k = [k-2, k-1, k]; rule k: x is MF_k -> y is OUT_MFS[k % 3];
    N_NOT rules with weight 0.25: x is NOT MF_k -> y is mid."""
    rules = [f"{k}, {k % 3 + 1} (1) : 1" for k in range(1, n + 1)]
    rules += [f"-{n - j}, 2 (0.25) : 1" for j in range(N_NOT)]
    mfs = [f"MF{k}='m{k}':'trimf',[{k - 2} {k - 1} {k}]" for k in range(1, n + 1)]
    outs = [f"MF{j + 1}='o{j}':'trimf',[{a} {b} {c}]" for j, (a, b, c) in enumerate(OUT_MFS)]
    return "\n".join(["[System]", "Name='big'", "Type='mamdani'", "NumInputs=1", "NumOutputs=1",
                      f"NumRules={len(rules)}", "AndMethod='min'", "OrMethod='max'", "ImpMethod='min'",
                      "AggMethod='max'", "DefuzzMethod='centroid'", "", "[Input1]", "Name='x'",
                      f"Range=[0 {n}]", f"NumMFs={n}", *mfs, "", "[Output1]", "Name='y'", "Range=[0 1]",
                      "NumMFs=3", *outs, "", "[Rules]", *rules]) + "\n"


def tri(a: float, b: float, c: float, v):
    """MATLAB's trimf, written from its definition (numpy)."""
    v = np.asarray(v, dtype=float)
    up = np.where(b > a, (v - a) / (b - a if b > a else 1.0), (v >= b).astype(float))
    down = np.where(c > b, (c - v) / (c - b if c > b else 1.0), (v <= b).astype(float))
    return np.clip(np.minimum(up, down), 0.0, 1.0)


def reference(n: int, x: float) -> float:
    """The Mamdani centroid (min implication, max aggregation) on a grid of 2,000,001 points: the clipped
    triangles' kinks make the trapezoid rule's error O(h^2) = 1e-13."""
    x = min(max(x, 0.0), float(n))
    strength = {j: 0.0 for j in range(3)}
    for k in range(1, n + 1):
        strength[k % 3] = max(strength[k % 3], float(tri(k - 2, k - 1, k, x)))
    for j in range(N_NOT):
        k = n - j
        strength[1] = max(strength[1], 0.25 * (1.0 - float(tri(k - 2, k - 1, k, x))))
    y = np.linspace(0.0, 1.0, 2_000_001)
    agg = np.zeros_like(y)
    for j, (a, b, c) in enumerate(OUT_MFS):
        agg = np.maximum(agg, np.minimum(strength[j], tri(a, b, c, y)))
    return float(np.trapezoid(agg * y, y) / np.trapezoid(agg, y))


def diagram(tmp_path: Path, n: int, x: float) -> Path:
    (tmp_path / "big.fis").write_text(fis_text(n))
    path = tmp_path / "d.yaml"
    path.write_text("diagram: big\nsolver: {method: rk4, step: 0.01, stop: 0.02}\nblocks:\n"
                    f"  x: {{type: Constant, value: {x!r}}}\n  fis: {{type: FuzzyInference, file: big.fis}}\n"
                    "connections: [x.out -> fis.x]\nlog: [fis.y]\n")
    return path


def largest_compilable() -> int:
    """The largest n whose flattened FIS is within the compiled tier's cap."""
    lo, hi = 130, limits.get("max_fis_mfs")         # fits, does not fit (bisection)
    assert compiled_size(read_fis_text(lo).evaluator().F) <= KERNEL_MAX_FLOATS
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if compiled_size(read_fis_text(mid).evaluator().F) <= KERNEL_MAX_FLOATS:
            lo = mid
        else:
            hi = mid
    return lo


def read_fis_text(n: int):
    from quadflow.blocks.fuzzy.fis_format import parse_fis
    return parse_fis(fis_text(n))


def test_past_the_old_130_slot_array_both_tiers_agree_with_numpy(tmp_path):
    """The audit's case (129 MFs; compiled y = 0.5, interpreted IndexError) and the largest FIS the compiled
    tier takes: MF slots past 130, negated slots at the end of the array."""
    if ccompile.find_compiler() is None:
        pytest.skip("no C compiler")
    for n in (129, largest_compilable()):
        fis = read_fis_text(n)
        assert 2 + n + N_NOT > 130 and fis.evaluator().is_kernel
        for x in (n - 0.7, n - 1.5, 3.25):
            path = diagram(tmp_path, n, x)
            want = reference(n, x)
            for engine in ("interpreted", "compiled"):
                y = simulate(path, engine=engine, plots=False)["fis.y"][-1]
                assert y == pytest.approx(want, abs=1e-9), (n, x, engine)
            assert fis.evaluate((x,))[0] == pytest.approx(want, abs=1e-9)


def test_past_the_compiled_cap_runs_interpreted_and_compiled_names_the_block(tmp_path):
    n = largest_compilable() + 1
    fis = read_fis_text(n)
    assert compiled_size(fis.evaluator().F) > KERNEL_MAX_FLOATS and not fis.evaluator().is_kernel
    path = diagram(tmp_path, n, n - 0.7)
    assert simulate(path, plots=False)["fis.y"][-1] == pytest.approx(reference(n, n - 0.7), abs=1e-9)
    if ccompile.find_compiler() is not None:
        with pytest.raises(QuadflowError, match="'fis'|fis"):
            simulate(path, engine="compiled", plots=False)


def test_at_the_loader_limit_interpreted_and_fis_eval_agree_with_numpy(tmp_path, capsys):
    n = limits.get("max_fis_mfs")
    path = diagram(tmp_path, n, n - 0.7)
    want = reference(n, n - 0.7)
    assert simulate(path, plots=False)["fis.y"][-1] == pytest.approx(want, abs=1e-9)
    assert main(["fis", "eval", str(tmp_path / "big.fis"), repr(n - 0.7)]) == 0
    assert float(capsys.readouterr().out.split("=")[1]) == pytest.approx(want, rel=1e-5)   # printed %.6g


def test_past_the_loader_limit_is_exit_2_naming_file_and_limit(tmp_path, capsys):
    n = limits.get("max_fis_mfs") + 1
    path = diagram(tmp_path, n, 1.0)
    fis = tmp_path / "big.fis"
    for argv in (["fis", "eval", str(fis), "1"], ["check", str(path)]):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and "Traceback" not in err and "internal error" not in err, err
        assert "big.fis:" in err and "too many MFs" in err and "limit max_fis_mfs = " in err, err


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no named pipes")
def test_a_fifo_as_fis_file_is_refused_not_waited_on(tmp_path, capsys):
    fifo = tmp_path / "pipe.fis"
    os.mkfifo(fifo)
    path = tmp_path / "d.yaml"
    path.write_text("diagram: p\nblocks:\n  x: {type: Constant, value: 1}\n"
                    "  fis: {type: FuzzyInference, file: pipe.fis}\nconnections: [x.out -> fis.x]\n")
    # a writer that unblocks a reader stuck in open(), so that a regression fails instead of hanging
    done = threading.Event()

    def unblock():
        if not done.wait(30):
            with open(fifo, "w") as fh:
                fh.write("x")

    threading.Thread(target=unblock, daemon=True).start()
    try:
        with pytest.raises(FISError, match="not a regular file"):
            read_fis(fifo)
        for argv in (["fis", "eval", str(fifo), "1"], ["check", str(path)]):
            assert main(argv) == 2
            err = capsys.readouterr().err
            assert "pipe.fis" in err and "not a regular file" in err, err
        assert main(["fis", "eval", str(tmp_path), "1"]) == 2          # a folder
        assert "not a regular file" in capsys.readouterr().err
    finally:
        done.set()
