"""`quadflow fmu export` without a DIAGRAM: the quadcopter plant, as a case of the general export (fmu/export.py).

    quadflow fmu export --out quadcopter.fmu                                    # default vehicle (Quad-Sim)
    quadflow fmu export --set mass=0.03 --set geometry=x --out cf.fmu           # Quadcopter parameters
    quadflow fmu export --diagram d.yaml --block plant --out plant.fmu --fmi 3.0

    from quadflow.fmu.plant_export import export_plant
    export_plant("plant.fmu", {"mass": "0.8"}, fmi_version="3.0")

The plant is written as a one-block diagram (:func:`plant_diagram`) and exported like any diagram, with both
interfaces: inputs ``omega`` (rad/s, 4), ``f_dist`` (N, inertial), ``m_dist`` (N m, body); outputs the
Quadcopter's ports (``position``, ``vel_b``, ``vel_i``, ``euler``, ``rates``, ``accel``, ``specific_force``,
``quaternion``); parameters the Quadcopter's numeric parameters (``mass``, ``arm``, ``Jxx`` ..., tunable) and
its initial state ``position0``, ``velocity0``, ``euler0``, ``rates0`` (fixed); ``geometry`` and ``ground`` are
the export's choice (they select kernels). Co-Simulation integrates with RK4 at ``--step`` (default 1 ms).
"""
from __future__ import annotations

import json
import tempfile
from pathlib import Path
from typing import Any, Mapping

from quadflow.blocks.core.errors import FMUError, ParameterError, QuadflowError

DEFAULT_IDENTIFIER = "quadcopter"
#: Quadcopter parameters that are its initial state: the FMU parameter is NAME0 (NAME is an output's name)
INITIAL = ("position", "velocity", "euler", "rates")
#: Quadcopter parameters that choose the model (kept as given, not FMU parameters)
CHOICES = ("geometry", "inertia", "ground")


def _quadcopter():
    from quadflow.blocks.core.base import REGISTRY
    import quadflow.blocks.vehicle.plant  # noqa: F401  (registers Quadcopter)
    return REGISTRY["Quadcopter"]


def _yaml(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)        # a YAML double-quoted scalar: every quote, backslash, control char escaped
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_yaml(v) for v in value) + "]"
    return repr(float(value))


def plant_values(values: Mapping[str, str] | None = None) -> dict[str, Any]:
    """Quadcopter parameters from ``name=value`` texts (the command line's --set), read as YAML and evaluated as
    in a diagram (``deg(10)``, ``[0, 0, 1]``); checked by building the block once."""
    import yaml

    from quadflow.runner.model.expr import Evaluator, evaluate_value, exact_to_float
    cls = _quadcopter()
    params = {p.name: p for p in cls.all_params()}
    out: dict[str, Any] = {}
    for name, text in (values or {}).items():
        p = params.get(name)
        if p is None or name == "sample_time":
            raise ParameterError(f"--set {name}: Quadcopter has no parameter '{name}' (its parameters: "
                                 f"{', '.join(n for n in params if n != 'sample_time')})")
        try:
            raw = yaml.safe_load(text) if isinstance(text, str) else text
        except yaml.YAMLError:
            raw = text
        if p.literal:
            out[name] = str(raw)
        else:
            try:
                out[name] = exact_to_float(evaluate_value(raw, Evaluator({})))
            except QuadflowError as exc:
                raise ParameterError(f"--set {name}={text}: {exc}") from None
    try:
        cls(name="plant", **out)
    except QuadflowError as exc:
        raise ParameterError(f"--set: {exc}") from None
    return out


def plant_from_diagram(path, block: str | None = None, overrides: Mapping[str, str] | None = None) -> tuple:
    """(the parameters given to the Quadcopter block ``block`` of a diagram, its name); with no name, the
    diagram's only Quadcopter."""
    from quadflow.runner.model.diagram import load_diagram
    cls = _quadcopter()
    d = load_diagram(path, dict(overrides or {}))
    quads = {n: lb for n, lb in d.blocks.items() if isinstance(lb.block, cls)}
    if block is None:
        if len(quads) != 1:
            raise FMUError(f"--block: diagram {path} has {len(quads)} Quadcopter blocks"
                           f"{' (' + ', '.join(quads) + ')' if quads else ''}; name the one to export")
        block = next(iter(quads))
    elif block not in d.blocks:
        raise FMUError(f"--block: diagram {path} has no block '{block}' (its Quadcopter blocks: "
                       f"{', '.join(quads) or 'none'})")
    elif block not in quads:
        raise FMUError(f"--block: block '{block}' of {path} is a {d.blocks[block].block.type_name}, not a "
                       f"Quadcopter (its Quadcopter blocks: {', '.join(quads) or 'none'})")
    given = {k: v for k, v in quads[block].params.items() if k != "sample_time"}
    return given, block


def plant_diagram(values: Mapping[str, Any], step: float = 0.001, description: str = "") -> str:
    """The YAML of a one-block diagram exporting a Quadcopter with parameters ``values`` (the others default)."""
    cls = _quadcopter()
    params, args = [], []
    for p in cls.all_params():
        if p.name == "sample_time":
            continue
        value = values.get(p.name, p.default)
        if value is None:
            continue
        if p.name in CHOICES:
            args.append(f"{p.name}: {_yaml(value)}")
            continue
        name = f"{p.name}0" if p.name in INITIAL else p.name
        params.append(f"  {name}: {_yaml(value)}")
        args.append(f"{p.name}: {name}")
    return "\n".join([
        "diagram: quadcopter",
        f"description: {_yaml(description or 'the quadcopter rigid body (quadflow Quadcopter block)')}",
        "parameters:", *params,
        "inports:",
        "  omega: {value: [0, 0, 0, 0], doc: 'rotor speeds (rad/s)'}",
        "  f_dist: {value: [0, 0, 0], doc: 'disturbance force, inertial (N)'}",
        "  m_dist: {value: [0, 0, 0], doc: 'disturbance moment, body (N m)'}",
        "outports: [position, vel_b, vel_i, euler, rates, accel, specific_force, quaternion]",
        f"solver: {{method: rk4, step: {step!r}, stop: 10}}",
        f"fmu: {{name: {DEFAULT_IDENTIFIER}}}",
        "blocks:",
        f"  quad: {{type: Quadcopter, {', '.join(args)}}}",
        "connections:",
        "  - in.omega -> quad.omega",
        "  - in.f_dist -> quad.f_dist",
        "  - in.m_dist -> quad.m_dist",
        *[f"  - quad.{o} -> out.{o}" for o in ("position", "vel_b", "vel_i", "euler", "rates", "accel",
                                             "specific_force", "quaternion")], ""])


def export_plant(out, values: Mapping[str, Any] | None = None, *, fmi_version: str = "2.0",
                 identifier: str = DEFAULT_IDENTIFIER, step: float = 0.001, kind: str = "both",
                 source: str = "the Quadcopter defaults"):
    """Export the Quadcopter with parameters ``values`` (converted values, see :func:`plant_values`)."""
    import math

    from .export import export_diagram
    if not (isinstance(step, (int, float)) and step > 0 and math.isfinite(step)):
        raise FMUError(f"--step: the Co-Simulation RK4 step must be a positive number of seconds, got {step!r}")
    with tempfile.TemporaryDirectory(prefix="quadflow-plant-") as tmp:
        d = Path(tmp) / "quadcopter.yaml"
        d.write_text(plant_diagram(dict(values or {}), step, f"Quadcopter rigid body from {source}: rotor speeds "
                                                             f"and disturbances in, its 8 outputs out; 13 states"))
        return export_diagram(d, out, fmi_version=fmi_version, kind=kind, identifier=identifier)


def cmd_export_plant(args, sets) -> int:
    """`quadflow fmu export` without a DIAGRAM (fmu/export.py parses the arguments)."""
    if args.diagram:
        values, name = plant_from_diagram(args.diagram, args.block, sets)
        source = f"diagram {Path(args.diagram).name}, block {name}"
    else:
        if args.block:
            raise FMUError("--block needs --diagram")
        values = plant_values(sets)
        source = "the Quadcopter defaults" + (f" with {', '.join(f'{k}={v}' for k, v in sets.items())}"
                                              if sets else "")
    result = export_plant(args.out, values, fmi_version=args.fmi, identifier=args.name or DEFAULT_IDENTIFIER,
                          step=args.step, source=source)
    print(result.summary().replace("wrote", "wrote the quadcopter plant", 1) + f"\n  from {source}")
    return 0
