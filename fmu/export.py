"""`quadflow fmu export DIAGRAM`: any diagram (or one of its subsystems) as a standalone FMU, FMI 2.0 or 3.0,
Co-Simulation and, where the diagram allows it, Model Exchange; its C is the plan the compiled engine runs.

    quadflow fmu export diagrams/fig02_hybrid_controller.yaml --out ctrl.fmu
    quadflow fmu export diagrams/hybrid_flight.yaml --subsystem ctrl --fmi 3.0 --kind cs --out ctrl3.fmu
    quadflow fmu export lag.yaml --kind me --set k=3 --out lag.fmu

    from quadflow.fmu.export import export_diagram
    result = export_diagram("lag.yaml", "lag.fmu", fmi_version="3.0", kind="both")

* Inputs are the diagram's inports, outputs its outports, each with its shape (an array in FMI 3, scalars
  ``name[i]`` in FMI 2); parameters are its workspace parameters that reach the plan affinely
  (fmu/tunable.py; an ``fmu:`` section chooses which: ``fmu: {parameters: all | none | [a, b]}``).
* Co-Simulation: doStep runs the diagram's own schedule (its rates, solver and step) up to the communication
  point, which is a forced point of the schedule as another block's rate hit is inside a quadflow diagram:
  a solver step that would pass it is shortened, the step grid and the rates stay anchored at the start, and
  between hits the discrete outputs are held (templates/qf_plan_model.h). So an FMU stepped at the points
  where a quadflow diagram would make major steps computes what that diagram computes.
* Model Exchange: continuous states are the FMU's states, the rate groups' hits time events (nextEventTime),
  zero-crossing functions event indicators; blocks that update a discrete state at every major step of the
  diagram's own solver update it at every completed integrator step and event (the export notes which).
* No Python at run time: random blocks (numpy draws) and blocks without kernels are refused with their names.

Without DIAGRAM the command exports the quadcopter plant (fmu/plant_export.py): ``--diagram D --block B`` a
diagram's Quadcopter, or the default vehicle with ``--set`` values.
"""
from __future__ import annotations

import hashlib
import re
import shutil
import tempfile
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from quadflow.blocks.core.errors import FMUError
from quadflow.runner.compiled.ctext import is_c_identifier

from . import plan_wrapper
from .build import FMI_VERSIONS, build_fmu
from .model_description import Interfaces, model_description, scalarize, xml_attr
from .plan_source import ExportPlan, export_plan, load_for_export
from .tunable import offer as offer_parameters

TEMPLATES = Path(__file__).resolve().parent / "templates"
KINDS = ("auto", "cs", "me", "both")
#: C flags of the FMU: the compiled engine's arithmetic (runner/compiled/ccompile.py FLAGS), only the FMI functions exported
CFLAGS = ("-std=c99", "-ffp-contract=off", "-fno-math-errno", "-fvisibility=hidden")


@dataclass
class ExportResult:
    path: Path
    fmi_version: str
    cs: bool
    me: bool
    me_note: str | None
    inputs: list = field(default_factory=list)
    outputs: list = field(default_factory=list)
    parameters: list = field(default_factory=list)
    excluded: dict = field(default_factory=dict)
    states: int = 0
    event_indicators: int = 0

    def summary(self) -> str:
        kind = " + ".join(k for k, on in (("Co-Simulation", self.cs), ("Model Exchange", self.me)) if on)
        lines = [f"wrote {self.path}: FMI {self.fmi_version} {kind}; {len(self.inputs)} inputs, "
                 f"{len(self.outputs)} outputs, {len(self.parameters)} parameters, {self.states} states, "
                 f"{self.event_indicators} event indicators (C sources inside)"]
        if self.me and self.me_note:
            lines.append(f"  note: {self.me_note}")
        for name, why in self.excluded.items():
            lines.append(f"  parameter {name} not offered: {why}")
        return "\n".join(x for x in lines if x)


def _identifier(name: str) -> str:
    ident = re.sub(r"[^A-Za-z0-9_]+", "_", name).strip("_") or "model"
    return ident if not ident[0].isdigit() else "m_" + ident


def check_identifier(identifier: object, field: str = "--name") -> str:
    """``identifier`` when it is a C identifier not starting with fmi2/fmi3/qf_; FMUError naming ``field``."""
    if not is_c_identifier(identifier) or identifier.startswith(("fmi2", "fmi3", "qf_")):
        raise FMUError(f"{field}: {identifier!r} is not usable as a model identifier (expected a C identifier: "
                       f"ASCII letters, digits and _, not starting with a digit or with fmi2/fmi3/qf_)")
    return identifier


def _interfaces(ep: ExportPlan, kind: str) -> tuple[bool, bool]:
    if kind not in KINDS:
        raise FMUError(f"--kind: expected one of {', '.join(KINDS)}, got {kind!r}")
    if kind == "auto":
        return True, True
    return kind in ("cs", "both"), kind in ("me", "both")


def export_diagram(path, out, *, subsystem: str | None = None, fmi_version: str = "2.0", kind: str = "auto",
                   overrides: Mapping[str, str] | None = None, parameters: Any = None,
                   identifier: str | None = None) -> ExportResult:
    """Export the diagram at ``path`` (or its ``subsystem``, a hierarchical name) as an FMU at ``out``.

    ``kind``: cs, me, both, or auto (both). ``parameters``:
    all, none or a list of names (default: the diagram's ``fmu: parameters``, else all). ``overrides`` are
    --set values (they become the parameters' start values). FMUError when the diagram cannot be exported."""
    if fmi_version not in FMI_VERSIONS:
        raise FMUError(f"--fmi: expected one of {', '.join(FMI_VERSIONS)}, got {fmi_version!r}")
    out = Path(out)
    if out.suffix.lower() != ".fmu":
        raise FMUError(f"--out: expected a .fmu file name, got {out}")
    overrides = dict(overrides or {})
    ep = export_plan(path, subsystem, overrides)
    section = ep.diagram.extra.get("fmu") or {}
    if not isinstance(section, dict) or set(section) - {"parameters", "name", "description"}:
        raise FMUError("fmu: expected a mapping with 'parameters' (all, none or a list), 'name' (the model "
                       "identifier) and 'description'", file=ep.diagram.file)
    if identifier is not None:
        check_identifier(identifier, "--name")
    elif section.get("name") is not None:
        identifier = check_identifier(section["name"], "fmu: name")
    else:
        identifier = check_identifier(_identifier(Path(path).stem + (f"_{subsystem}" if subsystem else "")),
                                      "the model identifier made of the file name (set fmu: name)")
    if not isinstance(section.get("description", ""), str):
        raise FMUError(f"fmu: description: expected a text, got {section['description']!r}", file=ep.diagram.file)
    cs, me = _interfaces(ep, kind)
    prefix = subsystem + "." if subsystem else ""
    choice = parameters if parameters is not None else section.get("parameters", "all")
    offer = offer_parameters(ep, lambda extra: export_plan(path, subsystem, extra, load_for_export(
        path, subsystem, extra), ports=False), choice, prefix, overrides)
    V = plan_wrapper.variables(ep, offer, me)
    src = plan_wrapper.generate(ep, offer, scalarize(V) if fmi_version == "2.0" else V, cs, me)
    sv = ep.plan.solver
    ifaces = Interfaces(cs, me, ep.cplan.layout.nz, float(sv.start), float(sv.stop),
                        float(sv.step) if sv.step else float(sv.max_step))
    what = f"subsystem {subsystem} of {Path(path).name}" if subsystem else Path(path).name
    description = section.get("description") or (f"{ep.diagram.name}: {what} as an FMU (quadflow compiled plan, "
                                                 f"{len(ep.plan.blocks)} blocks)")
    glue = f"qf_fmi{fmi_version[0]}_glue.h"
    templates = ("qf_plan_model.h", "qf_glue.h", "qf_glue_api.h", glue)
    digest = hashlib.sha256()
    for part in (src.plan_h, src.tables_h, src.params_h, fmi_version, identifier, description,
                 model_description(V, fmi_version, identifier, "", description, ifaces, []),
                 *((TEMPLATES / f).read_text() for f in templates)):
        digest.update(part.encode())
    guid = "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, "quadflow:" + digest.hexdigest())) + "}"
    main = f"{identifier}.c"
    xml = model_description(V, fmi_version, identifier, guid, description, ifaces, [main])
    with tempfile.TemporaryDirectory(prefix="quadflow-export-") as tmp:
        d = Path(tmp)
        (d / main).write_text(plan_wrapper.main_c(identifier, fmi_version, guid, description))
        (d / "qf_plan.h").write_text(src.plan_h)
        (d / "qf_tables.h").write_text(src.tables_h)
        (d / "qf_params.h").write_text(src.params_h)
        for f in templates:
            shutil.copyfile(TEMPLATES / f, d / f)
        headers = ["qf_plan.h", "qf_tables.h", "qf_params.h", *templates]
        srcs = [d / main] + [d / h for h in headers]
        if fmi_version == "3.0":
            (d / "buildDescription.xml").write_text(build_description(identifier, main, headers, CFLAGS))
            srcs.append(d / "buildDescription.xml")
        build_fmu(srcs, xml, identifier, out, fmi_version, include_sources=True, cflags=CFLAGS)
    return ExportResult(out, fmi_version, cs, me, ep.me_note, [p.name for p in ep.inputs],
                        [p.name for p in ep.outputs], [p.name for p in offer.parameters], offer.excluded,
                        ep.plan.num_states if me else 0, ep.cplan.layout.nz if me else 0)


def build_description(identifier: str, main: str, headers: list[str], cflags=CFLAGS) -> str:
    """FMI 3 buildDescription.xml: one translation unit, the headers beside it, libm."""
    check_identifier(identifier, "model identifier")
    return "\n".join([
        '<?xml version="1.0" encoding="UTF-8"?>',
        '<fmiBuildDescription fmiVersion="3.0">',
        f'  <BuildConfiguration modelIdentifier="{identifier}" description='
        f'{xml_attr("one translation unit; headers: " + ", ".join(headers))}>',
        f'    <SourceFileSet language="C99" compilerOptions={xml_attr(" ".join(cflags))}>',
        f'      <SourceFile name={xml_attr(main)}/>',
        '      <PreprocessorDefinition name="FMI_VERSION" value="3" optional="true"'
        ' description="the FMI major version (the source assumes 3 if undefined)"/>',
        '      <IncludeDirectory name="."/>',
        '    </SourceFileSet>',
        '    <Library name="m" description="the C math library (libm)"/>',
        '  </BuildConfiguration>',
        '</fmiBuildDescription>', ""])
