"""The analysis commands: ``quadflow trim``, ``linearize``, ``loops`` and ``tune`` (thin layers over the API).

Every analysis module (python-control, scipy.signal, matplotlib) is imported when its command runs, so that
registering these commands keeps ``quadflow --help`` quick."""
from __future__ import annotations

import json
import math
from pathlib import Path


EXIT_RUN_FAILED = 1


def _pairs(items: list[str], what: str, need_value: bool) -> dict:
    from .signals import AnalysisError
    out = {}
    for item in items or []:
        name, sep, value = item.partition("=")
        if need_value and not sep:
            raise AnalysisError(f"{what} expects SIGNAL=VALUE, got {item!r}")
        out[name.strip()] = _value(value) if sep else None
    return out


def _value(text: str):
    from .signals import AnalysisError
    text = text.strip()
    try:
        v = json.loads(text)
    except ValueError:
        raise AnalysisError(f"expected a number or a list like [1, 2], got {text!r}") from None
    return v


def _common(p) -> None:
    p.add_argument("file", help="diagram (YAML)")
    p.add_argument("--set", action="append", metavar="NAME=EXPR", help="override a parameter (repeatable)")
    p.add_argument("--keep-quantizers", action="store_true",
                   help="linearize quantizers as they are (default: as a unit gain, Simulink's large-signal case)")


def add_parser(sub) -> None:
    p = sub.add_parser("trim", help="find an operating point (steady state) of a diagram",
                       description="Adjust --input signals (offsets added to them) and the states so that every "
                                   "state derivative vanishes (and each discrete state repeats after one period), "
                                   "with --output signals at their targets. Writes the operating point as JSON "
                                   "for 'quadflow linearize --at'. Exit 1 if the solver does not converge.")
    _common(p)
    p.add_argument("--input", action="append", metavar="SIGNAL[=GUESS]", help="signal to adjust, e.g. "
                   "throttle.out=38 (block.port or block.port[i]; a guess is a number or a list)")
    p.add_argument("--output", action="append", metavar="SIGNAL=VALUE", help="output target (repeatable)")
    p.add_argument("--fix", action="append", metavar="STATE", help="hold states at their start values: BLOCK, "
                   "BLOCK.x[i] or BLOCK.x[i:j]")
    p.add_argument("--free", action="append", metavar="STATE", help="states whose derivative need not vanish "
                   "(e.g. the position of a climb)")
    p.add_argument("--at", metavar="TIME|FILE.json", help="start from the diagram at this time or this point")
    p.add_argument("--tol", type=float, default=1e-8, help="largest residual accepted (default 1e-8)")
    p.add_argument("-o", "--out", metavar="FILE.json", help="write the operating point here")
    p.set_defaults(func=cmd_trim)

    p = sub.add_parser("linearize", help="A, B, C, D between signals of a diagram at an operating point",
                       description="Linearize FILE from --input signals (an offset added to each) to --output "
                                   "signals (as their blocks produce them): continuous, or with --ts the exact "
                                   "sampled model at that period (inputs held, outputs sampled; the diagram's "
                                   "holds, delays and discrete states included).")
    _common(p)
    p.add_argument("--input", action="append", required=True, metavar="SIGNAL")
    p.add_argument("--output", action="append", required=True, metavar="SIGNAL")
    p.add_argument("--open", action="append", metavar="SIGNAL", help="hold a signal at its operating value "
                   "(a loop break)")
    p.add_argument("--at", metavar="TIME|FILE.json", help="operating point: a time (the diagram simulated to it) "
                   "or a trim JSON (default: the initial state)")
    p.add_argument("--ts", metavar="SECONDS", help="sample time of a discrete model (a multiple of the "
                   "diagram's rates)")
    p.add_argument("-o", "--out", metavar="FILE.json", help="write A, B, C, D and the names as JSON")
    p.set_defaults(func=cmd_linearize)

    p = sub.add_parser("loops", help="margins, bandwidths and Bode plots of a diagram's feedback loops",
                       description="Analyse the loops of a LOOPS.yaml file (diagram, ts, at, set, loops: {name: "
                                   "{break_at, open, reference, output}}, optional sweep); --sweep checks each "
                                   "loop gain against a swept-sine simulation of the diagram.")
    p.add_argument("file", help="loops specification (YAML)")
    p.add_argument("--set", action="append", metavar="NAME=EXPR", help="override a parameter of the diagram")
    p.add_argument("--bode", metavar="FILE.png", help="write the Bode plots")
    p.add_argument("--sweep", action="store_true", help="measure each loop by a swept-sine simulation too")
    p.add_argument("--json", metavar="FILE.json", help="write the numbers")
    p.set_defaults(func=cmd_loops)

    p = sub.add_parser("tune", help="tune gains for a cost over runs, under loop-margin constraints",
                       description="Optimise the gains of STUDY.yaml (docs/analysis.md gives the format) and "
                                   "print the start, hand, SIMC and tuned gains with their costs and margins.")
    p.add_argument("file", help="study (YAML)")
    p.add_argument("--json", metavar="FILE.json", help="write the report")
    p.add_argument("--quiet", action="store_true", help="do not print each evaluation")
    p.set_defaults(func=cmd_tune)


def cmd_trim(args) -> int:
    from ..run.simulate import parse_overrides
    from .linearize import analysis_plan
    from .trim import TrimError, describe, trim
    plan = analysis_plan(args.file, parse_overrides(args.set), not args.keep_quantizers)
    try:
        op = trim(plan, _pairs(args.input, "--input", False), _pairs(args.output, "--output", True),
                  args.fix or [], args.free or [], at=args.at, tol=args.tol)
    except TrimError as exc:
        print(f"error: {exc}")
        return EXIT_RUN_FAILED
    for line in describe(op, plan):
        print(line)
    if args.out:
        op.save(args.out, plan)
        print(f"wrote {args.out}")
    return 0


def cmd_linearize(args) -> int:
    import numpy as np

    from ..run.simulate import parse_overrides
    from .linearize import analysis_plan, linearize
    plan = analysis_plan(args.file, parse_overrides(args.set), not args.keep_quantizers)
    sys = linearize(plan, args.input, args.output, at=args.at, ts=args.ts, openings=args.open or [])
    kind = f"discrete, dt = {sys.dt:g} s" if sys.dt else "continuous"
    print(f"{plan.diagram.name}: {sys.nstates} states, {sys.ninputs} inputs, {sys.noutputs} outputs ({kind})")
    print(f"  inputs:  {', '.join(sys.input_labels)}")
    print(f"  outputs: {', '.join(sys.output_labels)}")
    poles = sys.poles()
    if poles.size:
        worst = np.max(np.abs(poles)) if sys.dt else np.max(poles.real)
        print(f"  largest pole {'magnitude' if sys.dt else 'real part'}: {worst:.6g}")
    with np.printoptions(precision=6, suppress=True, linewidth=110):
        if sys.nstates <= 12:
            print(f"A =\n{sys.A}\nB =\n{sys.B}\nC =\n{sys.C}")
        print(f"D =\n{sys.D}")
        if sys.ninputs == 1 and sys.noutputs == 1:
            print(f"DC gain: {np.ravel(sys.dcgain())[0]:.6g}")
    if args.out:
        data = {"diagram": plan.diagram.file, "dt": sys.dt, "states": list(sys.state_labels),
                "inputs": list(sys.input_labels), "outputs": list(sys.output_labels),
                "A": sys.A.tolist(), "B": sys.B.tolist(), "C": sys.C.tolist(), "D": sys.D.tolist()}
        Path(args.out).write_text(json.dumps(data) + "\n")
        print(f"wrote {args.out}")
    return 0


def cmd_loops(args) -> int:
    from ..run.simulate import parse_overrides
    from .frequency import bode_figure
    from .loops import analyse_loops, load_loops
    spec = load_loops(args.file)
    rows = analyse_loops(spec, parse_overrides(args.set), args.sweep)
    for r in rows:
        bw = f"{r['bandwidth_rad_s']:.3g} rad/s ({r['bandwidth_hz']:.3g} Hz)" if r["bandwidth_rad_s"] else "n/a"
        print(f"{r['loop']:<10} PM {_f(r['phase_margin_deg'])} deg at {_f(r['gain_crossover_rad_s'])} rad/s, "
              f"GM {_f(r['gain_margin_db'])} dB at {_f(r['phase_crossover_rad_s'])} rad/s"
              + (f" ({_f(r['gain_reduction_margin_db'])} dB below)" if r["gain_reduction_margin_db"] else "") + ", "
              f"delay margin {_f(r['delay_margin_s'], 4)} s, bandwidth {bw}, closed loop "
              f"{'stable' if r['closed_loop_stable'] else 'UNSTABLE'}")
        if "sweep_max_db" in r:
            print(f"{'':<10} swept sine vs linearization: max {r['sweep_max_db']:.3g} dB, {r['sweep_max_deg']:.3g} "
                  f"deg over {len(r['sweep_frequencies'])} frequencies up to {max(r['sweep_frequencies']):.4g} rad/s")
    if args.bode:
        bode_figure([r["result"] for r in rows], args.bode, spec["title"])
        print(f"wrote {args.bode}")
    if args.json:
        Path(args.json).write_text(json.dumps([{k: v for k, v in r.items() if k != "result"} for r in rows],
                                              indent=2) + "\n")
        print(f"wrote {args.json}")
    return 0 if all(r["closed_loop_stable"] for r in rows) else EXIT_RUN_FAILED


def _f(v, digits=3) -> str:
    return "inf" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.{digits}g}"


def cmd_tune(args) -> int:
    from .tune import report_lines, tune
    rep = tune(args.file, None if args.quiet else print)
    for line in report_lines(rep):
        print(line)
    if args.json:
        Path(args.json).write_text(json.dumps(rep, indent=2, default=float) + "\n")
        print(f"wrote {args.json}")
    return 0
