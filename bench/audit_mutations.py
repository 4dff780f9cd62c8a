"""The one-line bugs an outside audit made in quadflow and found the suite blind to, made again: each is applied
to a fresh clone of HEAD (never the working tree), the module's targeted tests (bench/mutation.py's MODULES, a
part of the suite) run against it, and the first failing test is printed. Every mutation must turn them red.

    python bench/audit_mutations.py            # all; --only rk38 ... for some; --list to see them

Each mutation is an exact text replacement in one file; a replacement that no longer matches the source (the
code moved on) is reported as such, not skipped silently. Slow (minutes): not part of CI; the tests it runs are.
"""
from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from mutation import MODULES, make_clone  # noqa: E402

# (name, file, old text, new text, what the bug does, the MODULES entry whose tests must catch it)
AUDIT = [
    ("rk38", "runner/plan/solvers.py", "[F(-1, 3), 1]", "[F(1, 3), 1]",
     "rk38's a31 -1/3 -> +1/3 (order 4 -> 1)", "runner/plan/solvers.py"),
    ("bs23", "runner/plan/solvers.py", "[0, F(3, 4)]", "[0, F(2, 3)]",
     "bs23's a32 3/4 -> 2/3", "runner/plan/solvers.py"),
    ("ralston", "runner/plan/solvers.py", "[F(1, 4), F(3, 4)]", "[F(3, 4), F(1, 4)]",
     "Ralston's weights swapped (order 2 -> 1)", "runner/plan/solvers.py"),
    ("shrink", "runner/interpreted/engine.py", "h = hh * max(0.2, 0.9 * err ** expo)",
     "h = hh * min(0.2, 0.9 * err ** expo)", "the interpreted tier's step shrink after a rejected step, max -> min",
     "runner/interpreted/engine.py"),
    ("bisection", "runner/compiled/cloops.py", "b < 200 && hi - lo > tol", "b < 8 && hi - lo > tol",
     "the C zero-crossing bisection's iteration bound cut (events off by ~1e-5 s)", "runner/compiled/cloops.py"),
    ("log10", "runner/compiled/ctranslate/cvalues.py", '"log10": ("log10", 1)', '"log10": ("log", 1)',
     "the C translator maps log10 to log", "runner/compiled/ctranslate"),
    ("clamp-lo-discrete", "blocks/control/pid.py", "(u < lo and ie < 0.0)", "(u < lo and ie > 0.0)",
     "discrete PID clamping's lower branch inverted", "blocks/control/pid.py"),
    ("clamp-lo-continuous", "blocks/control/pid.py", "(u < lo and di < 0.0)", "(u < lo and di > 0.0)",
     "continuous PID clamping's lower branch inverted", "blocks/control/pid.py"),
    ("ekf-cross", "blocks/control/estimation.py", "b0 = f10 * p00 + p01", "b0 = f01 * p00 + p01",
     "the EKF covariance prediction's cross term f10 -> f01", "blocks/control/estimation.py"),
    ("pm-argmax", "runner/analysis/frequency.py", "k = int(np.argmin(pms))", "k = int(np.argmax(pms))",
     "the phase margin taken at the largest, not the smallest, crossing margin", "runner/analysis/frequency.py"),
]


def run_one(clone: Path, env: dict, name, file, old, new, what, module) -> tuple[str, str]:
    """('caught' with the first failing test | 'MISSED' | 'stale' when ``old`` is not in the file)."""
    path = clone / file
    text = path.read_text()
    if text.count(old) != 1:
        return "stale", f"'{old}' occurs {text.count(old)} times in {file}"
    path.write_text(text.replace(old, new))
    try:
        tests = [t for t in MODULES[module] if (clone / t.split("::")[0]).exists()]
        p = subprocess.run([sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider",
                            "-o", "addopts=-ra", *tests], cwd=clone, env=env, capture_output=True, text=True)
    finally:
        path.write_text(text)
    if p.returncode == 0:
        return "MISSED", "the targeted tests pass"
    failed = re.findall(r"^(?:FAILED|ERROR) (\S+)", p.stdout, re.M)
    return "caught", failed[0] if failed else f"pytest exit {p.returncode}"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--only", nargs="+", metavar="NAME", help="these mutations only (see --list)")
    ap.add_argument("--list", action="store_true", help="list the mutations and exit")
    args = ap.parse_args()
    chosen = AUDIT
    if args.list:
        for name, file, _old, _new, what, _m in AUDIT:
            print(f"{name:<20} {file:<40} {what}")
        return 0
    if args.only:
        unknown = set(args.only) - {a[0] for a in AUDIT}
        if unknown:
            ap.error(f"unknown mutation(s) {', '.join(sorted(unknown))}; --list shows them")
        chosen = [a for a in AUDIT if a[0] in args.only]
    bad = 0
    with tempfile.TemporaryDirectory(prefix="qf-audit-") as tmp:
        clone, env = make_clone(Path(tmp))
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=clone, capture_output=True,
                              text=True).stdout.strip()
        print(f"HEAD {head}, load {os.getloadavg()[0]:.1f}")
        for entry in chosen:
            t0 = time.perf_counter()
            verdict, detail = run_one(clone, env, *entry)
            bad += verdict != "caught"
            print(f"{verdict:<7} {entry[0]:<20} {entry[4]}: {detail} ({time.perf_counter() - t0:.0f} s)", flush=True)
    print(f"{len(chosen) - bad} of {len(chosen)} caught")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
