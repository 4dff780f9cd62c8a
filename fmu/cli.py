"""`quadflow fmu ACTION ...`: FMU tools on the command line.

runner/cli.py calls :func:`add_parser` with its sub-parsers; that adds the ``fmu`` command, whose actions come
from the ``ACTIONS`` registry below. To add an action (e.g. ``export``), call :func:`register_action` at import
time of this module (or of a module imported here):

    def _export_setup(p):                       # p: the action's argparse parser
        p.add_argument("file")
    def _export(args) -> int:                   # returns the exit code; raise QuadflowError for user errors
        ...
    register_action("export", "export a diagram as an FMU", _export_setup, _export)
"""
from __future__ import annotations

import argparse
from typing import Callable

from quadflow.blocks.core.errors import FMUError


#: action name -> (help, setup(parser), func(args) -> exit code), in registration order
ACTIONS: dict[str, tuple[str, Callable[[argparse.ArgumentParser], None], Callable[[argparse.Namespace], int]]] = {}


def register_action(name: str, help: str, setup: Callable[[argparse.ArgumentParser], None],
                    func: Callable[[argparse.Namespace], int]) -> None:
    """Make ``quadflow fmu NAME`` run ``func(args)``; ``setup`` adds the action's arguments."""
    ACTIONS[name] = (help, setup, func)


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``fmu`` command (with one sub-parser per registered action) to the main CLI's sub-parsers."""
    p = subparsers.add_parser("fmu", help="Functional Mock-up Units: inspect (and more)",
                              description="FMU tools. Actions: " + ", ".join(ACTIONS) + ".")
    sub = p.add_subparsers(dest="fmu_command", metavar="ACTION", required=True)
    for name, (help_text, setup, func) in ACTIONS.items():
        sp = sub.add_parser(name, help=help_text, description=help_text)
        setup(sp)
        sp.set_defaults(func=func)
    return p


# ------------------------------------------------------------------------------------------------ info

def _info_setup(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", help="the .fmu file")
    p.add_argument("--no-validate", action="store_true",
                   help="do not validate modelDescription.xml against the FMI schema")


def cmd_info(args) -> int:
    from .info import format_info, read_fmu
    print(format_info(read_fmu(args.file, validate=not args.no_validate)))
    return 0


register_action("info", "print an FMU's FMI version, interfaces, platforms and variables", _info_setup, cmd_info)


HELP = """\
Export a diagram (or one of its subsystems) as a standalone FMU with its C sources inside; the C is the plan
the compiled engine runs (no Python at run time).

  inputs      the diagram's inports, outputs its outports, with their shapes: FMI 3 arrays, FMI 2 one
              scalar per element named name[i] (name[i,j] for a matrix)
  parameters  the workspace parameters that reach the plan affinely: tunable (between communication steps,
              or at events) when they move only block parameters, fixed when they move an initial state or a
              constant block (read at the end of initialization). A diagram chooses with
                  fmu: {parameters: all | none | [kp, kd]}        (default all; --parameters overrides)
              and the export lists the parameters it cannot offer, with the reason (e.g. a sample time)
  --kind      cs: doStep runs the diagram's own schedule (its rates, solver and step) up to the communication
              point, a forced point of the schedule (as another block's rate hit is inside a diagram): a
              solver step that would pass it is shortened to land on it, the step grid and the rates stay
              anchored at the start time, and the discrete outputs are held between hits, so a communication
              step that is not a multiple of the rates shows the outputs of the last hit. A communication
              point off the FMU's tick grid refines the grid (to the exact p/q, q <= 1e9, of the time's
              double), so any master's times are exact. The outputs are computed again when inputs change,
              so a master can read direct feedthrough.
              me: continuous states are the FMU's states, every rate group's hits are time events
              (nextEventTime), zero-crossing functions are event indicators; the discrete outputs are held
              between events; a block that updates a discrete state at every major step of the diagram's
              own solver (continuous sample time, e.g. the Quadcopter's yaw unwrapping) updates it at
              every completed integrator step and event (the export notes which). both (and auto, the
              default): one FMU with both
  start time  any time with an exact form p/q (q <= 1e9), usually 0; the step grid and rates start there
Blocks without kernels and random blocks (numpy draws) cannot be exported: the error names them.

Without DIAGRAM: the quadcopter plant (Model Exchange + Co-Simulation): the default vehicle with --set
values, or --diagram D [--block B] a diagram's Quadcopter block.
"""


def _export_setup(p) -> None:
    p.formatter_class = argparse.RawDescriptionHelpFormatter
    p.description = HELP
    p.add_argument("diagram_file", nargs="?", metavar="DIAGRAM", help="the diagram (.yaml) to export")
    p.add_argument("--subsystem", metavar="PATH", help="export this subsystem of DIAGRAM (hierarchical name, "
                                                      "e.g. ctrl or ctrl.pitch) with the parameters it is given")
    p.add_argument("--out", required=True, metavar="FILE.fmu", help="the FMU to write")
    p.add_argument("--fmi", default="2.0", choices=("2.0", "3.0"), help="FMI version (default 2.0)")
    p.add_argument("--kind", default="auto", choices=("auto", "cs", "me", "both"),
                   help="interfaces (default auto: see above)")
    p.add_argument("--parameters", metavar="all|none|A,B", help="the parameters to offer (default: the "
                                                               "diagram's fmu: section, else all)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="a parameter override (its value becomes the FMU parameter's start); without DIAGRAM a "
                        "Quadcopter parameter (e.g. --set mass=0.03 --set 'position=[0, 0, 1]')")
    p.add_argument("--name", metavar="ID", help="model identifier (library name; default from the file name)")
    p.add_argument("--diagram", metavar="FILE.yaml", help="plant export: take the plant from this diagram's "
                                                         "Quadcopter block")
    p.add_argument("--block", metavar="NAME", help="plant export: the Quadcopter block (default the only one)")
    p.add_argument("--step", type=float, default=0.001, metavar="S",
                   help="plant export: the Co-Simulation RK4 step parameter's start, s (default 0.001)")


def cmd_export(args) -> int:
    from quadflow.runner.run.simulate import parse_overrides

    from .export import export_diagram
    sets = parse_overrides(args.set)
    if args.diagram_file is None:
        if args.subsystem or args.parameters or args.kind != "auto":
            raise FMUError("--subsystem, --parameters and --kind need a DIAGRAM to export")
        from .plant_export import cmd_export_plant
        return cmd_export_plant(args, sets)
    if args.diagram or args.block:
        raise FMUError("--diagram/--block select the plant export; with DIAGRAM use --subsystem")
    params = args.parameters
    if params is not None and params not in ("all", "none"):
        params = [s.strip() for s in params.split(",") if s.strip()]
    result = export_diagram(args.diagram_file, args.out, subsystem=args.subsystem, fmi_version=args.fmi,
                            kind=args.kind, overrides=sets, parameters=params, identifier=args.name)
    print(result.summary())
    return 0


register_action("export", "export a diagram (or a subsystem, or the quadcopter plant) as a standalone FMU "
                "(FMI 2.0/3.0, Co-Simulation and Model Exchange, C sources inside)",
                _export_setup, cmd_export)
