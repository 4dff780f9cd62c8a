"""Time of ``quadflow import`` on a generated 1,000-block Simulink model (target: under 5 s).

The model: a Step into a chain of 20 subsystems of 50 blocks each (an Inport, 48 blocks of Gain, Sum with a
Constant, Unit Delay in turn, an Outport): 1,000 blocks in the subsystems, 1,022 with the root's Step, Outport
and the 20 subsystem blocks, the gains a variable 'g' of the model workspace. It is written
as an .slx (split layout: a system file per subsystem, the model workspace as modelworkspace.mat) and as an .mdl
(lines by name with branches), the same generator as the tests use (tests/simulink/sl_models.py). Timed: the
whole import (read, translate, write the diagram, 20 subsystem files and the report), best of --repeat runs;
then the imported diagram is loaded and compiled once (not timed) to show it is whole.

    python bench/bench_simulink_import.py [--repeat 3] [--blocks 1000]
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "simulink"))
import sl_models as M  # noqa: E402

TARGET_S = 5.0


def count_blocks(desc: dict) -> int:
    n = 0
    for b in desc["blocks"]:
        n += 1
        if "system" in b:
            n += count_blocks(b["system"])
    return n


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--blocks", type=int, default=1000)
    args = ap.parse_args(argv)
    import quadflow
    from quadflow.runner.simulink.importer import import_simulink
    desc = M.big_model(args.blocks)
    n = count_blocks(desc)
    worst = 0.0
    with tempfile.TemporaryDirectory(prefix="qf-bench-import-") as tmp:
        tmp = Path(tmp)
        slx, mdl = tmp / "big.slx", tmp / "big.mdl"
        M.write_slx(desc, slx, "split", {"g": 1.001})
        M.write_mdl(desc, mdl)
        import scipy.io
        scipy.io.savemat(tmp / "ws.mat", {"g": 1.001})
        for path, params in ((slx, []), (mdl, [tmp / "ws.mat"])):
            best = float("inf")
            for k in range(args.repeat):
                out = tmp / f"out_{path.suffix[1:]}_{k}"
                t0 = time.perf_counter()
                result = import_simulink(path, out, params=params)
                best = min(best, time.perf_counter() - t0)
            assert result.refused == [], result.refused
            plan = quadflow.compile(result.diagram)
            worst = max(worst, best)
            print(f"{path.name}: {n} blocks ({path.stat().st_size / 1024:.0f} kB) imported in {best:.3f} s "
                  f"(best of {args.repeat}); {len(result.files)} files; the diagram compiles to "
                  f"{len(plan.blocks)} blocks")
    verdict = "met" if worst < TARGET_S else "MISSED"
    print(f"target < {TARGET_S:g} s: {verdict}")
    return 0 if worst < TARGET_S else 1


if __name__ == "__main__":
    sys.exit(main())
