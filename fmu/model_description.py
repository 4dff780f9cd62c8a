"""The variables of an exported plan and its modelDescription.xml (FMI 2.0 and 3.0).

Variables, in value-reference order (all Float64/Real): ``time`` (vr 0; not listed in FMI 2, where it is
optional and some importers reject it), the inputs (the diagram's inports), the outputs (its outports), the
parameters (tunable or fixed, see fmu/tunable.py), and with Model Exchange the continuous states
(``BLOCK.x`` or ``BLOCK.x[k]``), their derivatives ``der(...)`` and the event indicators ``BLOCK.zc[q]``.
A vector or matrix port is one array variable in FMI 3 (``<Dimension start="3"/>``) and one scalar per
element in FMI 2, named ``name[i]`` (``name[i,j]`` for a matrix), in row-major order.

User text (names, descriptions, units) reaches the XML only through :func:`xml_attr`: escaped by
``xml.sax.saxutils.quoteattr``, with the characters XML 1.0 cannot carry (NUL, other control characters,
lone surrogates) replaced by ``_``; the model identifier must be a C identifier.
"""
from __future__ import annotations

import itertools
import re
from dataclasses import dataclass
from xml.sax.saxutils import quoteattr

import numpy as np

TOOL = "quadflow fmu export (fmu/export.py)"
#: what XML 1.0 cannot hold (https://www.w3.org/TR/xml/#charsets): C0 controls but tab/newline/CR, surrogates,
#: U+FFFE and U+FFFF
_NOT_XML = re.compile("[^\t\n\r\x20-\ud7ff\ue000-\ufffd\U00010000-\U0010ffff]")


def xml_text(text: object) -> str:
    """``text`` with every character XML 1.0 cannot carry replaced by ``_``."""
    return _NOT_XML.sub("_", str(text))


def xml_attr(text: object) -> str:
    """An XML attribute value, quotes included, holding ``text`` (escaped; see :func:`xml_text`)."""
    return quoteattr(xml_text(text), {"\n": "&#10;", "\r": "&#13;", "\t": "&#9;"})


def _ident(identifier: str) -> str:
    from quadflow.runner.compiled.ctext import is_c_identifier
    if not is_c_identifier(identifier):
        from quadflow.blocks.core.errors import FMUError
        raise FMUError(f"model identifier {identifier!r} is not a C identifier")
    return identifier


@dataclass
class Variable:
    name: str
    kind: str                  # time input output param state der zc (where the C keeps it: qf_plan_model.h)
    offset: int                # into that store
    shape: tuple               # () for a scalar
    causality: str             # independent input output parameter local
    variability: str           # continuous discrete tunable fixed
    initial: str | None = None
    start: tuple | None = None
    description: str = ""
    derivative: str | None = None      # the state this is the derivative of
    depends: tuple | None = None       # names of the variables it depends on (ModelStructure; None: unknown)
    unit: str | None = None            # the block port's (or parameter's) unit, as quadflow writes it

    @property
    def size(self) -> int:
        return int(np.prod(self.shape, dtype=int)) if self.shape else 1


def _element_names(name: str, shape: tuple) -> list[str]:
    return [f"{name}[{','.join(map(str, idx))}]" for idx in itertools.product(*(range(n) for n in shape))]


def scalarize(V: list[Variable]) -> list[Variable]:
    """FMI 2: each array variable as one scalar per element (row-major); dependencies on an array become
    dependencies on each of its elements."""
    elements = {v.name: _element_names(v.name, v.shape) if v.shape else [v.name] for v in V}

    def deps(v):
        return None if v.depends is None else tuple(e for d in v.depends for e in elements[d])
    out = []
    for v in V:
        if not v.shape:
            out.append(Variable(v.name, v.kind, v.offset, (), v.causality, v.variability, v.initial, v.start,
                                v.description, v.derivative, deps(v), v.unit))
            continue
        for e, nm in enumerate(elements[v.name]):
            out.append(Variable(nm, v.kind, v.offset + e, (), v.causality, v.variability, v.initial,
                                None if v.start is None else (v.start[e],), v.description, v.derivative, deps(v),
                                v.unit))
    return out


def _fmt(x: float) -> str:
    return repr(float(x))


def _start_attr(v: Variable) -> str:
    if v.start is None:
        return ""
    return f' start="{" ".join(_fmt(s) for s in v.start)}"'


def _units(V: list[Variable]) -> list[str]:
    """UnitDefinitions: each unit the variables use, by name (quadflow's unit strings, e.g. rad/s, N m)."""
    used = sorted({v.unit for v in V if v.unit})
    if not used:
        return []
    return ["  <UnitDefinitions>"] + [f"    <Unit name={xml_attr(u)}/>" for u in used] + ["  </UnitDefinitions>"]


def _attrs(v: Variable, vr: int) -> str:
    a = f'name={xml_attr(v.name)} valueReference="{vr}"'
    if v.description:
        a += f" description={xml_attr(v.description)}"
    a += f' causality="{v.causality}" variability="{v.variability}"'
    if v.initial:
        a += f' initial="{v.initial}"'
    return a


@dataclass
class Interfaces:
    cs: bool
    me: bool
    nz: int
    start: float
    stop: float
    step: float


def model_description(V: list[Variable], fmi_version: str, identifier: str, guid: str, description: str,
                      ifaces: Interfaces, sources: list[str]) -> str:
    """modelDescription.xml; ``V`` as :func:`variables` gives them (scalarised here for FMI 2)."""
    de = (f'<DefaultExperiment startTime="{_fmt(ifaces.start)}" stopTime="{_fmt(ifaces.stop)}" '
          f'stepSize="{_fmt(ifaces.step)}"/>')
    identifier = _ident(identifier)
    if fmi_version == "2.0":
        return _md2(scalarize(V), identifier, guid, description, ifaces, sources, de)
    return _md3(V, identifier, guid, description, ifaces, de)


def _md2(V, identifier, guid, description, ifaces, sources, de) -> str:
    listed = [(vr, v) for vr, v in enumerate(V) if v.causality != "independent"]
    index = {v.name: i + 1 for i, (_vr, v) in enumerate(listed)}
    files = "".join(f'<File name={xml_attr(s)}/>' for s in sources)
    out = ['<?xml version="1.0" encoding="UTF-8"?>',
           f'<fmiModelDescription fmiVersion="2.0" modelName="{identifier}" guid={xml_attr(guid)}',
           f'  description={xml_attr(description)}',
           f'  generationTool="{TOOL}" variableNamingConvention="structured" '
           f'numberOfEventIndicators="{ifaces.nz if ifaces.me else 0}">']
    if ifaces.me:
        out += [f'  <ModelExchange modelIdentifier="{identifier}" completedIntegratorStepNotNeeded="false"'
                f' canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false">',
                f'    <SourceFiles>{files}</SourceFiles>', '  </ModelExchange>']
    if ifaces.cs:
        out += [f'  <CoSimulation modelIdentifier="{identifier}" canHandleVariableCommunicationStepSize="true"'
                f' canInterpolateInputs="false" maxOutputDerivativeOrder="0" canGetAndSetFMUstate="true"'
                f' canSerializeFMUstate="true" providesDirectionalDerivative="false">',
                f'    <SourceFiles>{files}</SourceFiles>', '  </CoSimulation>']
    out += _units([v for _, v in listed]) + [f"  {de}", "  <ModelVariables>"]
    for vr, v in listed:
        t = (f" unit={xml_attr(v.unit)}" if v.unit else "") + _start_attr(v)
        if v.derivative:
            t += f' derivative="{index[v.derivative]}"'
        out.append(f"    <!-- {index[v.name]} -->")
        out.append(f"    <ScalarVariable {_attrs(v, vr)}><Real{t}/></ScalarVariable>")
    out += ["  </ModelVariables>", "  <ModelStructure>"]
    outputs = [v for _, v in listed if v.causality == "output"]
    ders = [v for _, v in listed if v.kind == "der"]
    initial = [v for _, v in listed if v.initial == "calculated" and v.kind in ("output", "state", "der")]

    def unknown(v, with_deps):
        if not with_deps or v.depends is None:
            return f'      <Unknown index="{index[v.name]}"/>'
        ds = sorted(index[d] for d in v.depends if d in index)
        return f'      <Unknown index="{index[v.name]}" dependencies="{" ".join(map(str, ds))}"/>'
    for tag, group in (("Outputs", outputs), ("Derivatives", ders), ("InitialUnknowns", initial)):
        if group:
            out.append(f"    <{tag}>")
            out += [unknown(v, tag != "InitialUnknowns") for v in group]
            out.append(f"    </{tag}>")
    out += ["  </ModelStructure>", "</fmiModelDescription>"]
    return "\n".join(out) + "\n"


def _md3(V, identifier, guid, description, ifaces, de) -> str:
    out = ['<?xml version="1.0" encoding="UTF-8"?>',
           f'<fmiModelDescription fmiVersion="3.0" modelName="{identifier}" instantiationToken={xml_attr(guid)}',
           f'  description={xml_attr(description)}',
           f'  generationTool="{TOOL}" variableNamingConvention="structured">']
    if ifaces.me:
        out.append(f'  <ModelExchange modelIdentifier="{identifier}" needsCompletedIntegratorStep="true"'
                   f' canGetAndSetFMUState="true" canSerializeFMUState="true" providesDirectionalDerivatives="false"/>')
    if ifaces.cs:
        out.append(f'  <CoSimulation modelIdentifier="{identifier}" canHandleVariableCommunicationStepSize="true"'
                   f' canGetAndSetFMUState="true" canSerializeFMUState="true" providesDirectionalDerivatives="false"'
                   f' hasEventMode="false" maxOutputDerivativeOrder="0"/>')
    out += _units(V) + [f"  {de}", "  <ModelVariables>"]
    vr_of = {v.name: vr for vr, v in enumerate(V)}
    for vr, v in enumerate(V):
        a = _attrs(v, vr) + (f" unit={xml_attr(v.unit)}" if v.unit else "") + _start_attr(v)
        if v.derivative:
            a += f' derivative="{vr_of[v.derivative]}"'
        if v.shape:
            dims = "".join(f'<Dimension start="{n}"/>' for n in v.shape)
            out.append(f"    <Float64 {a}>{dims}</Float64>")
        else:
            out.append(f"    <Float64 {a}/>")
    out += ["  </ModelVariables>", "  <ModelStructure>"]

    def deps3(v):
        if v.depends is None:
            return ""
        return f' dependencies="{" ".join(str(r) for r in sorted(vr_of[d] for d in v.depends if d in vr_of))}"'
    for vr, v in enumerate(V):
        if v.causality == "output":
            out.append(f'    <Output valueReference="{vr}"{deps3(v)}/>')
    for vr, v in enumerate(V):
        if v.kind == "der":
            out.append(f'    <ContinuousStateDerivative valueReference="{vr}"{deps3(v)}/>')
    for vr, v in enumerate(V):
        if v.initial == "calculated" and v.kind in ("output", "state", "der"):
            out.append(f'    <InitialUnknown valueReference="{vr}"/>')
    for vr, v in enumerate(V):
        if v.kind == "zc":
            out.append(f'    <EventIndicator valueReference="{vr}"/>')
    out += ["  </ModelStructure>", "</fmiModelDescription>"]
    return "\n".join(out) + "\n"
