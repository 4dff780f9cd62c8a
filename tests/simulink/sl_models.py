"""Simulink model files for the import tests, written in Simulink's real formats from a small description:
.mdl text (lines by block name with Branch sections, or by SID) and .slx zips in both layouts (one
blockdiagram.xml with nested systems, or blockdiagram.xml plus simulink/systems/system_N.xml with
bddefaults.xml and configSet0.xml), with a model workspace as simulink/modelworkspace.mat.

A description: {"name", "version", "config": {Solver, SolverType, StopTime, FixedStep, ...},
"defaults": {BlockType: {param: text}}, "blocks": [block], "lines": [(src, src_port, [(dst, dst_port), ...],
name?)]}; a block: {"type", "name", "params": {...}, "system": {"blocks", "lines"}, "ports": (in, out),
"mask": {name: value}}."""
from __future__ import annotations

import io
import zipfile
from xml.sax.saxutils import escape, quoteattr

import scipy.io

CONTENT_TYPES = ('<?xml version="1.0" encoding="UTF-8"?>\n<Types xmlns="http://schemas.openxmlformats.org/package/'
                 '2006/content-types"><Default Extension="xml" ContentType="application/vnd.mathworks.simulink.'
                 'mdl+xml"/><Default Extension="mat" ContentType="application/vnd.mathworks.matlab.mat"/></Types>')
RELS = ('<?xml version="1.0" encoding="UTF-8"?>\n<Relationships xmlns="http://schemas.openxmlformats.org/package/'
        '2006/relationships"><Relationship Id="blockDiagram" Type="http://schemas.mathworks.com/simulink/2010/'
        'relationships/blockDiagram" Target="simulink/blockdiagram.xml"/></Relationships>')


def _sids(system: dict, counter: list) -> None:
    for b in system["blocks"]:
        counter[0] += 1
        b.setdefault("sid", str(counter[0]))
        if "system" in b:
            _sids(b["system"], counter)


# ----------------------------------------------------------------------------------------------------- .mdl
def _q(text: str) -> str:
    return '"' + str(text).replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


def _mdl_system(system: dict, ind: str, by_sid: bool, out: list) -> None:
    out.append(f"{ind}System {{")
    out.append(f"{ind}  Name\t\t{_q(system.get('name', 'system'))}")
    for b in system["blocks"]:
        out.append(f"{ind}  Block {{")
        out.append(f"{ind}    BlockType\t\t{b['type']}")
        out.append(f"{ind}    Name\t\t{_q(b['name'])}")
        out.append(f"{ind}    SID\t\t{_q(b['sid'])}")
        if "ports" in b:
            out.append(f"{ind}    Ports\t\t[{', '.join(str(p) for p in b['ports'])}]")
        for k, v in b.get("params", {}).items():
            out.append(f"{ind}    {k}\t\t{_q(v)}")
        if b.get("mask"):
            names = "|".join(b["mask"])
            out.append(f"{ind}    MaskVariables\t\t{_q(''.join(f'{k}=@{i + 1};' for i, k in enumerate(b['mask'])))}")
            out.append(f"{ind}    MaskValueString\t\t{_q('|'.join(b['mask'].values()))}")
            assert names
        if "system" in b:
            sub = dict(b["system"], name=b["name"])
            _mdl_system(sub, ind + "    ", by_sid, out)
        out.append(f"{ind}  }}")
    sids = {b["name"]: b["sid"] for b in system["blocks"]}
    for ln in system.get("lines", []):
        src, sport, dsts = ln[0], ln[1], ln[2]
        out.append(f"{ind}  Line {{")
        if len(ln) > 3:
            out.append(f"{ind}    Name\t\t{_q(ln[3])}")
        if by_sid:
            out.append(f"{ind}    Src\t\t{_q(f'{sids[src]}#out:{sport}')}")
        else:
            out.append(f"{ind}    SrcBlock\t\t{_q(src)}")
            out.append(f"{ind}    SrcPort\t\t{sport}")

        def dst_lines(d, ind2):
            dst, dport = d
            if by_sid:
                kind = f"in:{dport}" if str(dport).isdigit() else str(dport)
                return [f"{ind2}Dst\t\t{_q(f'{sids[dst]}#{kind}')}"]
            return [f"{ind2}DstBlock\t\t{_q(dst)}", f"{ind2}DstPort\t\t{dport}"]

        if len(dsts) == 1:
            out.extend(dst_lines(dsts[0], ind + "    "))
        else:
            for d in dsts:
                out.append(f"{ind}    Branch {{")
                out.append(f"{ind}      Points\t\t[0, 20]")
                out.extend(dst_lines(d, ind + "      "))
                out.append(f"{ind}    }}")
        out.append(f"{ind}  }}")
    out.append(f"{ind}}}")


def mdl_text(desc: dict, by_sid: bool = False) -> str:
    _sids({"blocks": desc["blocks"]}, [0])
    out = ["# Simulink model written by the quadflow import tests", "Model {",
           f"  Name\t\t\t{_q(desc['name'])}", f"  Version\t\t{desc.get('version', '8.0')}",
           "  Array {", '    Type\t\t"Handle"', "    Dimension\t\t1", "    Simulink.ConfigSet {",
           "      $ObjectID\t\t1", '      Version\t\t"1.12.1"', "      Array {", '        Type\t\t"Handle"',
           "        Dimension\t\t1", "        Simulink.SolverCC {", "          $ObjectID\t\t2"]
    for k, v in desc.get("config", {}).items():
        out.append(f"          {k}\t\t{_q(v)}")
    out += ["        }", "      }", "    }", "  }"]
    if desc.get("defaults"):
        out.append("  BlockParameterDefaults {")
        for btype, ps in desc["defaults"].items():
            out.append("    Block {")
            out.append(f"      BlockType\t\t{btype}")
            for k, v in ps.items():
                out.append(f"      {k}\t\t{_q(v)}")
            out.append("    }")
        out.append("  }")
    _mdl_system({"name": desc["name"], "blocks": desc["blocks"], "lines": desc.get("lines", [])}, "  ", by_sid,
                out)
    out.append("}")
    return "\n".join(out) + "\n"


# ----------------------------------------------------------------------------------------------------- .slx
def _p(name, value, ind):
    return f'{ind}<P Name="{name}">{escape(str(value))}</P>\n'


def _slx_system(system: dict, split: bool, files: dict, ind: str = "") -> str:
    x = f"{ind}<System>\n"
    for b in system["blocks"]:
        x += f'{ind}  <Block BlockType={quoteattr(b["type"])} Name={quoteattr(b["name"])} SID="{b["sid"]}">\n'
        if "ports" in b:
            x += f'{ind}    <PortCounts in="{b["ports"][0]}" out="{b["ports"][1]}"/>\n'
        inst = b.get("instance", False)
        ps = b.get("params", {})
        lib = {k: v for k, v in ps.items() if k in ("SourceBlock", "SourceType")}
        for k, v in (lib.items() if inst else ps.items()):
            x += _p(k, v, ind + "    ")
        if inst:
            x += f"{ind}    <InstanceData>\n"
            for k, v in ps.items():
                if k not in lib:
                    x += _p(k, v, ind + "      ")
            x += f"{ind}    </InstanceData>\n"
        if b.get("mask"):
            x += f"{ind}    <Mask>\n"
            for k, v in b["mask"].items():
                x += (f'{ind}      <MaskParameter Name="{k}" Type="edit"><Prompt>{k}</Prompt>'
                      f'<Value>{escape(v)}</Value></MaskParameter>\n')
            x += f"{ind}    </Mask>\n"
        if "system" in b:
            if split:
                files[f"simulink/systems/system_{b['sid']}.xml"] = (
                    '<?xml version="1.0" encoding="utf-8"?>\n' + _slx_system(b["system"], split, files))
                x += f'{ind}    <System Ref="system_{b["sid"]}"/>\n'
            else:
                x += _slx_system(b["system"], split, files, ind + "    ")
        x += f"{ind}  </Block>\n"
    sids = {b["name"]: b["sid"] for b in system["blocks"]}
    for ln in system.get("lines", []):
        src, sport, dsts = ln[0], ln[1], ln[2]
        x += f"{ind}  <Line>\n"
        if len(ln) > 3:
            x += _p("Name", ln[3], ind + "    ")
        x += _p("Src", f"{sids[src]}#out:{sport}", ind + "    ")

        def dst(d):
            kind = f"in:{d[1]}" if str(d[1]).isdigit() else str(d[1])
            return f"{sids[d[0]]}#{kind}"
        if len(dsts) == 1:
            x += _p("Dst", dst(dsts[0]), ind + "    ")
        else:
            for d in dsts:
                x += f"{ind}    <Branch>\n" + _p("Dst", dst(d), ind + "      ") + f"{ind}    </Branch>\n"
        x += f"{ind}  </Line>\n"
    return x + f"{ind}</System>\n"


def _defaults_xml(defaults: dict, ind: str) -> str:
    x = f"{ind}<BlockParameterDefaults>\n"
    for btype, ps in defaults.items():
        x += f'{ind}  <Block BlockType="{btype}">\n' + "".join(_p(k, v, ind + "    ") for k, v in ps.items())
        x += f"{ind}  </Block>\n"
    return x + f"{ind}</BlockParameterDefaults>\n"


def _config_xml(config: dict, ind: str) -> str:
    x = f'{ind}<Object PropName="Components" ObjectID="2" ClassName="Simulink.SolverCC">\n'
    x += "".join(_p(k, v, ind + "  ") for k, v in config.items())
    return x + f"{ind}</Object>\n"


def mat_bytes(values: dict) -> bytes:
    buf = io.BytesIO()
    scipy.io.savemat(buf, values)
    return buf.getvalue()


def slx_members(desc: dict, layout: str = "one", workspace: dict | None = None) -> dict:
    _sids({"blocks": desc["blocks"]}, [0])
    split = layout == "split"
    files: dict = {"[Content_Types].xml": CONTENT_TYPES, "_rels/.rels": RELS}
    root = {"blocks": desc["blocks"], "lines": desc.get("lines", [])}
    bd = ('<?xml version="1.0" encoding="utf-8"?>\n<ModelInformation Version="1.0">\n'
          f'  <Model Name={quoteattr(desc["name"])}>\n' + _p("Version", desc.get("version", "8.0"), "    "))
    config = ('    <ConfigManagerSettings/>\n    <Array PropName="ConfigurationSets" Type="Handle" Dimension="1">\n'
              '      <Object ObjectID="1" ClassName="Simulink.ConfigSet">\n'
              + _config_xml(desc.get("config", {}), "        ") + "      </Object>\n    </Array>\n")
    if split:
        files["simulink/configSet0.xml"] = ('<?xml version="1.0" encoding="utf-8"?>\n<ConfigSet>\n'
                                            '  <Object ObjectID="1" ClassName="Simulink.ConfigSet">\n'
                                            + _config_xml(desc.get("config", {}), "    ") + "  </Object>\n"
                                            "</ConfigSet>\n")
        if desc.get("defaults"):
            files["simulink/bddefaults.xml"] = ('<?xml version="1.0" encoding="utf-8"?>\n<BlockDiagramDefaults>\n'
                                                + _defaults_xml(desc["defaults"], "  ") + "</BlockDiagramDefaults>\n")
        files["simulink/systems/system_root.xml"] = ('<?xml version="1.0" encoding="utf-8"?>\n'
                                                     + _slx_system(root, True, files))
        bd += '    <System Ref="system_root"/>\n'
    else:
        bd += config
        if desc.get("defaults"):
            bd += _defaults_xml(desc["defaults"], "    ")
        bd += _slx_system(root, False, files, "    ")
    bd += "  </Model>\n</ModelInformation>\n"
    files["simulink/blockdiagram.xml"] = bd
    if workspace:
        files["simulink/modelworkspace.mat"] = mat_bytes(workspace)
    return files


def write_zip(path, members: dict) -> None:
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in members.items():
            z.writestr(name, data)


def write_slx(desc: dict, path, layout: str = "one", workspace: dict | None = None) -> None:
    write_zip(path, slx_members(desc, layout, workspace))


def write_mdl(desc: dict, path, by_sid: bool = False) -> None:
    path.write_text(mdl_text(desc, by_sid))


def write_model(desc: dict, folder, fmt: str, layout: str):
    """The model as ``folder/<name>_<layout>.<fmt>`` (.slx in ``layout``, or .mdl by SID when layout is 'sid')."""
    path = folder / f"{desc['name']}_{layout}.{fmt}"
    if fmt == "slx":
        write_slx(desc, path, layout)
    else:
        write_mdl(desc, path, by_sid=layout == "sid")
    return path


# ------------------------------------------------------------------------------------------- the test models
def blk(btype: str, name: str, **params) -> dict:
    return {"type": btype, "name": name, "params": {k: str(v) for k, v in params.items()}}


def loop_model() -> dict:
    """A controller (a PI library block on the error, and an enabled subsystem integrating the error from
    t = 1.2 on, its state held), a plant subsystem (1-D Lookup Table actuator, Transport Delay, Transfer Fcn lag,
    Integrator), a reference Step, a Scope and a root Outport."""
    plant = {"blocks": [
        {"type": "Inport", "name": "u", "params": {}},
        blk("Lookup_n-D", "Actuator", NumberOfTableDimensions="1", Table="[0 0.8 1.5 1.9 2]",
            BreakpointsForDimension1="[-1 0 1 2 3]", ExtrapMethod="Clip"),
        blk("TransportDelay", "Delay", DelayTime="0.05", InitialOutput="0"),
        blk("TransferFcn", "Lag", Numerator="[1]", Denominator="[tau 1]"),
        blk("Integrator", "Position", InitialCondition="0"),
        {"type": "Outport", "name": "y", "params": {}},
    ], "lines": [("u", 1, [("Actuator", 1)]), ("Actuator", 1, [("Delay", 1)]), ("Delay", 1, [("Lag", 1)]),
                 ("Lag", 1, [("Position", 1)]), ("Position", 1, [("y", 1)])]}
    boost = {"blocks": [
        {"type": "Inport", "name": "e", "params": {}},
        blk("EnablePort", "Enable", StatesWhenEnabling="held"),
        blk("Gain", "Ki2", Gain="0.3"),
        blk("Integrator", "Accumulate", InitialCondition="0"),
        {"type": "Outport", "name": "u_i", "params": {"OutputWhenDisabled": "held", "InitialOutput": "[]"}},
    ], "lines": [("e", 1, [("Ki2", 1)]), ("Ki2", 1, [("Accumulate", 1)]), ("Accumulate", 1, [("u_i", 1)])]}
    return {"name": "servo_loop", "version": "8.0",
            "config": {"SolverType": "Fixed-step", "Solver": "ode4", "FixedStep": "0.001", "StartTime": "0.0",
                       "StopTime": "3"},
            "blocks": [
                blk("Step", "Reference", Time="0.2", Before="0", After="1"),
                blk("Sum", "Error", Inputs="|+-"),
                {"type": "Reference", "name": "PI\nController", "params": {
                    "SourceBlock": "simulink/Continuous/PID Controller", "SourceType": "PID 1dof",
                    "Controller": "PI", "P": "Kp", "I": "Ki"}, "instance": True},
                {"type": "SubSystem", "name": "Plant", "params": {}, "ports": (1, 1), "system": plant},
                blk("Step", "Boost On", Time="1.2", Before="0", After="1"),
                {"type": "SubSystem", "name": "Boost", "params": {}, "ports": (1, 1, 1), "system": boost},
                blk("Sum", "Command", Inputs="++"),
                {"type": "Outport", "name": "y", "params": {}},
                blk("Scope", "Scope", NumInputPorts="2"),
            ],
            "lines": [("Reference", 1, [("Error", 1), ("Scope", 2)]),
                      ("Error", 1, [("PI\nController", 1), ("Boost", 1)]),
                      ("Boost On", 1, [("Boost", "enable")]),
                      ("PI\nController", 1, [("Command", 1)]), ("Boost", 1, [("Command", 2)]),
                      ("Command", 1, [("Plant", 1)]),
                      ("Plant", 1, [("Error", 2), ("y", 1), ("Scope", 1)], "position")]}


LOOP_WORKSPACE = {"Kp": 2.0, "Ki": 0.5, "tau": 0.25}

LOOP_BY_HAND = """\
diagram: servo_loop_by_hand
parameters: {Kp: 2.0, Ki: 0.5, tau: 0.25}
solver: {method: rk4, step: 0.001, stop: 3}
blocks:
  reference: {type: Step, time: 0.2, initial: 0, final: 1, sample_time: 0}
  error: {type: Sum, signs: "+-"}
  pi: {type: PID, kp: Kp, ki: Ki, kd: 0, form: parallel, sample_time: 0}
  zero: {type: Constant, value: 0}
  boost_on: {type: Step, time: 1.2, initial: 0, final: 1}
  boost: {type: boost_by_hand.yaml, enable: boost_on.out, states_when_enabling: held}
  command: {type: Sum, signs: "++"}
  plant: {type: plant_by_hand.yaml, tau: tau}
  y: {type: Scope, inputs: 1}
  scope: {type: Scope, inputs: 2}
connections:
  - reference.out -> error.in1, scope.in2
  - error.out -> pi.ref, boost.e
  - zero.out -> pi.meas
  - pi.out -> command.in1
  - boost.u_i -> command.in2
  - command.out -> plant.u
  - plant.y -> error.in2, y.in1, scope.in1
"""

BOOST_BY_HAND = """\
diagram: boost_by_hand
inports: [e]
outports: [u_i]
blocks:
  ki2: {type: Gain, gain: 0.3}
  accumulate: {type: Integrator, initial: 0}
connections:
  - in.e -> ki2.in
  - ki2.out -> accumulate.in
  - accumulate.out -> out.u_i
"""

PLANT_BY_HAND = """\
diagram: plant_by_hand
parameters: {tau: 0.25}
inports: [u]
outports: [y]
blocks:
  actuator: {type: LookupTable1D, table: [0, 0.8, 1.5, 1.9, 2], breakpoints: [-1, 0, 1, 2, 3],
             interpolation: linear, extrapolation: clip}
  delay: {type: TransportDelay, delay: 0.05, initial: 0, buffer_size: 1024}
  lag: {type: TransferFunction, num: [1], den: [tau, 1]}
  position: {type: Integrator, initial: 0}
connections:
  - in.u -> actuator.in
  - actuator.out -> delay.in
  - delay.out -> lag.in
  - lag.out -> position.in
  - position.out -> out.y
"""


def sfun_model() -> dict:
    """A plant as an S-Function between a Step and the root Outport, and a Scope on both."""
    return {"name": "sfun_model", "version": "9.1",
            "config": {"SolverType": "Fixed-step", "Solver": "ode4", "FixedStep": "0.01", "StopTime": "2"},
            "blocks": [
                blk("Step", "Command", Time="0", Before="0", After="1"),
                {"type": "S-Function", "name": "Plant\nS-Fun", "ports": (1, 1),
                 "params": {"FunctionName": "quad_plant", "Parameters": "m, g"}},
                {"type": "Outport", "name": "y", "params": {}},
                blk("Scope", "Scope", NumInputPorts="1"),
            ],
            "lines": [("Command", 1, [("Plant\nS-Fun", 1)]), ("Plant\nS-Fun", 1, [("y", 1), ("Scope", 1)])]}


def routing_model() -> dict:
    """Goto/From: a global tag read inside a subsystem, a scoped tag written inside a subsystem and read at the
    root under its Goto Tag Visibility, a local pair; a Mux into a Demux; block defaults; two library links."""
    inner = {"blocks": [
        blk("From", "From speed", GotoTag="speed"),
        blk("Gain", "Double", Gain="2"),
        {"type": "Outport", "name": "o", "params": {}},
    ], "lines": [("From speed", 1, [("Double", 1)]), ("Double", 1, [("o", 1)])]}
    src = {"blocks": [
        blk("Constant", "Three", Value="3"),
        blk("Goto", "Goto ref", GotoTag="ref", TagVisibility="scoped"),
    ], "lines": [("Three", 1, [("Goto ref", 1)])]}
    return {"name": "routing", "version": "8.4",
            "config": {"SolverType": "Fixed-step", "Solver": "ode1", "FixedStep": "0.1", "StopTime": "1"},
            "defaults": {"Gain": {"Gain": "5", "SampleTime": "-1"}},
            "blocks": [
                blk("Clock", "Clock"),
                blk("Goto", "Goto speed", GotoTag="speed", TagVisibility="global"),
                {"type": "SubSystem", "name": "Inner", "params": {}, "ports": (0, 1), "system": inner},
                {"type": "SubSystem", "name": "Source", "params": {}, "ports": (0, 0), "system": src},
                blk("GotoTagVisibility", "Visibility", GotoTag="ref"),
                blk("From", "From ref", GotoTag="ref"),
                blk("Goto", "Goto local", GotoTag="loc"),
                blk("From", "From local", GotoTag="loc"),
                {"type": "Gain", "name": "Five", "params": {}},
                blk("Mux", "Mux", Inputs="2"),
                blk("Demux", "Demux", Outputs="2"),
                {"type": "Reference", "name": "Slope", "params": {
                    "SourceBlock": "simulink/Discrete/Discrete Derivative", "SourceType": "Discrete Derivative",
                    "gainval": "2", "ICPrevScaledInput": "0", "SampleTime": "0.1"}, "instance": True},
                {"type": "Reference", "name": "Late", "params": {
                    "SourceBlock": "simulink/Logic and Bit\nOperations/Compare\nTo Constant",
                    "SourceType": "Compare To Constant", "relop": ">", "const": "0.5"}, "instance": True},
                {"type": "Outport", "name": "inner", "params": {"Port": "1"}},
                {"type": "Outport", "name": "five_ref", "params": {"Port": "2"}},
                {"type": "Outport", "name": "first", "params": {"Port": "3"}},
                {"type": "Outport", "name": "second", "params": {"Port": "4"}},
                {"type": "Outport", "name": "slope", "params": {"Port": "5"}},
                {"type": "Outport", "name": "late", "params": {"Port": "6"}},
            ],
            "lines": [("Clock", 1, [("Goto speed", 1), ("Goto local", 1), ("Mux", 2), ("Slope", 1), ("Late", 1)]),
                      ("Inner", 1, [("inner", 1)]),
                      ("From ref", 1, [("Five", 1), ("Mux", 1)]),
                      ("Five", 1, [("five_ref", 1)]),
                      ("Mux", 1, [("Demux", 1)]),
                      ("Demux", 1, [("first", 1)]), ("From local", 1, [("second", 1)]),
                      ("Slope", 1, [("slope", 1)]), ("Late", 1, [("late", 1)])]}


def masked_model() -> dict:
    """A masked subsystem whose gain is its mask parameter K = 2*Kbase, Kbase from a .mat file."""
    sub = {"blocks": [{"type": "Inport", "name": "in", "params": {}}, blk("Gain", "K gain", Gain="K"),
                      {"type": "Outport", "name": "out", "params": {}}],
           "lines": [("in", 1, [("K gain", 1)]), ("K gain", 1, [("out", 1)])]}
    return {"name": "masked", "version": "8.0",
            "config": {"SolverType": "Fixed-step", "Solver": "ode4", "FixedStep": "0.5", "StopTime": "1"},
            "blocks": [blk("Constant", "One", Value="1"),
                       {"type": "SubSystem", "name": "Scaled", "params": {}, "ports": (1, 1), "system": sub,
                        "mask": {"K": "2*Kbase"}},
                       {"type": "Outport", "name": "y", "params": {}}],
            "lines": [("One", 1, [("Scaled", 1)]), ("Scaled", 1, [("y", 1)])]}


def _port(name: str, no: int, **params) -> dict:
    return {"type": "Outport", "name": name, "params": {"Port": str(no), **{k: str(v) for k, v in params.items()}}}


def _inport(name: str = "u") -> dict:
    return {"type": "Inport", "name": name, "params": {}}


def _sub(name: str, ports: tuple, blocks: list, lines: list) -> dict:
    return {"type": "SubSystem", "name": name, "params": {}, "ports": ports, "system": {"blocks": blocks,
                                                                                      "lines": lines}}


def enabled_model() -> dict:
    """Enabled, triggered and enabled-and-triggered subsystems, fed a Constant 1 and the Clock, the enable and
    the trigger a 1 Hz sine of phase -pi/3 (above 0 on (1/6, 2/3) + k; rising edges at 1/6, 7/6, 13/6, falling at
    2/3, 5/3, each located by the engine's zero-crossing search):

    * Held: an Integrator of 1, states and outputs held (EnablePort and Outport defaults);
    * Reset: the same, StatesWhenEnabling reset, OutputWhenDisabled reset with InitialOutput -1, enabled by
      three Steps on [0.5, 1) and from 1.5 on (edges at major steps: the engine resets the states at the major
      step where the enable is seen above 0);
    * Rising / Falling / Either: triggered (TriggerType), the Clock sampled at each edge; Rising also counts
      its edges (a Unit Delay inheriting its sample time, a Sum, a Constant);
    * Late: enabled by a Step at 1.2 and triggered on either edge of the sine: the Clock at 1.5 from then on."""
    def integrating(name, enable_params, out_params):
        return _sub(name, (1, 1, 1), [_inport(), blk("EnablePort", "Enable", **enable_params),
                                      blk("Integrator", "Int", InitialCondition="0"), _port("y", 1, **out_params)],
                    [("u", 1, [("Int", 1)]), ("Int", 1, [("y", 1)])])

    def sampling(name, ttype, ports=(1, 1, 0, 1), enable=False, count=False):
        blocks = [_inport(), blk("TriggerPort", "Trigger", TriggerType=ttype), blk("Gain", "Sample", Gain="1"),
                  _port("y", 1)]
        lines = [("u", 1, [("Sample", 1)]), ("Sample", 1, [("y", 1)])]
        if enable:
            blocks.append(blk("EnablePort", "Enable"))
        if count:
            blocks += [blk("Constant", "One", Value="1"), blk("UnitDelay", "Previous", InitialCondition="0"),
                       blk("Sum", "Add", Inputs="++"), _port("n", 2)]
            lines += [("One", 1, [("Add", 1)]), ("Previous", 1, [("Add", 2)]), ("Add", 1, [("Previous", 1), ("n", 1)])]
            ports = (1, 2, 0, 1)
        return _sub(name, ports, blocks, lines)

    outs = ["held", "reset", "rising", "count", "falling", "either", "late"]
    return {"name": "enabled", "version": "9.1",
            "config": {"SolverType": "Fixed-step", "Solver": "ode4", "FixedStep": "0.01", "StopTime": "2.2"},
            "blocks": [blk("Sin", "Wave", Amplitude="1", Frequency="2*pi", Phase="-pi/3", Bias="0"),
                       blk("Constant", "One", Value="1"), blk("Clock", "Clock"),
                       blk("Step", "Gate", Time="1.2", Before="0", After="1"),
                       blk("Step", "On", Time="0.5"), blk("Step", "Off", Time="1", After="-1"),
                       blk("Step", "On again", Time="1.5"), blk("Sum", "Window", Inputs="+++"),
                       integrating("Held", {}, {}),
                       integrating("Reset", {"StatesWhenEnabling": "reset"},
                                   {"OutputWhenDisabled": "reset", "InitialOutput": "-1"}),
                       sampling("Rising", "rising", count=True), sampling("Falling", "falling"),
                       sampling("Either", "either"), sampling("Late", "either", ports=(1, 1, 1, 1), enable=True)]
            + [_port(n, i + 1) for i, n in enumerate(outs)],
            "lines": [("Wave", 1, [("Held", "enable"), ("Rising", "trigger"),
                                   ("Falling", "trigger"), ("Either", "trigger"), ("Late", "trigger")]),
                      ("One", 1, [("Held", 1), ("Reset", 1)]),
                      ("Clock", 1, [("Rising", 1), ("Falling", 1), ("Either", 1), ("Late", 1)]),
                      ("Gate", 1, [("Late", "enable")]),
                      ("On", 1, [("Window", 1)]), ("Off", 1, [("Window", 2)]), ("On again", 1, [("Window", 3)]),
                      ("Window", 1, [("Reset", "enable")]),
                      ("Held", 1, [("held", 1)]), ("Reset", 1, [("reset", 1)]), ("Rising", 1, [("rising", 1)]),
                      ("Rising", 2, [("count", 1)]), ("Falling", 1, [("falling", 1)]),
                      ("Either", 1, [("either", 1)]), ("Late", 1, [("late", 1)])]}


def unsupported_control_model() -> dict:
    """Subsystems the engine cannot run as Simulink does: a function-call subsystem, an Enable port showing its
    signal, Outports that differ in OutputWhenDisabled, a held Outport with a nonzero InitialOutput."""
    def one(name, extra, outs, ports):
        return _sub(name, ports, [_inport(), extra, blk("Gain", "G", Gain="2")] + outs,
                    [("u", 1, [("G", 1)])] + [("G", 1, [(o["name"], 1) for o in outs])])
    return {"name": "unsupported", "config": {"SolverType": "Fixed-step", "Solver": "ode4", "FixedStep": "0.1",
                                              "StopTime": "1"},
            "blocks": [blk("Step", "Gate", Time="0.5"),
                       one("Call", blk("TriggerPort", "function", TriggerType="function-call"), [_port("y", 1)],
                           (1, 1, 0, 1)),
                       one("Shown", blk("EnablePort", "Enable", ShowOutputPort="on"), [_port("y", 1)], (1, 1, 1)),
                       one("Mixed", blk("EnablePort", "Enable"),
                           [_port("a", 1, OutputWhenDisabled="reset"), _port("b", 2, OutputWhenDisabled="held")],
                           (1, 2, 1)),
                       one("Primed", blk("EnablePort", "Enable"), [_port("y", 1, InitialOutput="3")], (1, 1, 1))],
            "lines": [("Gate", 1, [("Call", 1), ("Call", "trigger"), ("Shown", 1), ("Shown", "enable"),
                                   ("Mixed", 1), ("Mixed", "enable"), ("Primed", 1), ("Primed", "enable")])]}


def attributes_model() -> dict:
    """Multiport Switch (zero-based with an additional default port; specified indices), Data Type Conversion
    (int8 nearest wrapping, uint8 floor saturating, boolean), IC, Saturation Dynamic (a library link) and a Delay
    of 3 samples, on ramps of the Clock (c = 2t - 1.5, w = 20t - 160, up = t/4) and a sine."""
    def ramp(name, gain, bias):
        return [blk("Gain", f"{name} gain", Gain=gain), blk("Bias", name, Bias=bias)]
    outs = ["pick", "chosen", "int8", "uint8", "bool", "start", "limited", "delayed"]
    return {"name": "attributes", "version": "9.1",
            "config": {"SolverType": "Fixed-step", "Solver": "ode4", "FixedStep": "0.125", "StopTime": "4"},
            "blocks": [blk("Clock", "Clock"), blk("Sin", "Wave", Amplitude="2", Frequency="3"),
                       *ramp("c", "2", "-1.5"), *ramp("w", "20", "-160"), blk("Gain", "up", Gain="0.25"),
                       blk("Constant", "Ten", Value="10"), blk("Constant", "Twenty", Value="20"),
                       blk("Constant", "Else", Value="99"), blk("Constant", "Floor", Value="-0.5"),
                       blk("MultiPortSwitch", "Pick", DataPortOrder="Zero-based contiguous", Inputs="2",
                           DataPortForDefault="Additional data port"),
                       blk("MultiPortSwitch", "Chosen", DataPortOrder="Specify indices", DataPortIndices="{4,-1,2}"),
                       blk("DataTypeConversion", "To int8", OutDataTypeStr="int8", RndMeth="Nearest"),
                       blk("DataTypeConversion", "To uint8", OutDataTypeStr="uint8", RndMeth="Floor",
                           SaturateOnIntegerOverflow="on"),
                       blk("DataTypeConversion", "To bool", OutDataTypeStr="boolean"),
                       blk("InitialCondition", "Start", Value="5"),
                       {"type": "Reference", "name": "Limits", "params": {
                           "SourceBlock": "simulink/Discontinuities/Saturation Dynamic",
                           "SourceType": "Saturation Dynamic"}, "ports": (3, 1)},
                       blk("Delay", "Three", DelayLength="3", InitialCondition="-3", SampleTime="0.25")]
            + [_port(n, i + 1) for i, n in enumerate(outs)],
            "lines": [("Clock", 1, [("c gain", 1), ("w gain", 1), ("up", 1), ("Start", 1)]),
                      ("c gain", 1, [("c", 1)]), ("w gain", 1, [("w", 1)]),
                      ("c", 1, [("Pick", 1), ("Chosen", 1)]),
                      ("Ten", 1, [("Pick", 2), ("Chosen", 2)]), ("Twenty", 1, [("Pick", 3), ("Chosen", 3)]),
                      ("Else", 1, [("Pick", 4), ("Chosen", 4)]),
                      ("w", 1, [("To int8", 1), ("To uint8", 1), ("To bool", 1)]),
                      ("up", 1, [("Limits", 1)]), ("Wave", 1, [("Limits", 2), ("Three", 1)]),
                      ("Floor", 1, [("Limits", 3)]),
                      ("Pick", 1, [("pick", 1)]), ("Chosen", 1, [("chosen", 1)]), ("To int8", 1, [("int8", 1)]),
                      ("To uint8", 1, [("uint8", 1)]), ("To bool", 1, [("bool", 1)]), ("Start", 1, [("start", 1)]),
                      ("Limits", 1, [("limited", 1)]), ("Three", 1, [("delayed", 1)])]}


def big_model(n: int) -> dict:
    """n blocks in a chain of n // 50 subsystems of 50 (an Inport, Gains, Sums with a Constant, Unit Delays, an
    Outport), plus the root's Step and Outport and the subsystem blocks, for the bench."""
    subs, lines, k = [], [], 0
    per = 50
    for s in range(n // per):
        blocks = [{"type": "Inport", "name": "u", "params": {}}]
        sl = []
        prev = "u"
        i = 0
        while len(blocks) < per - 1:
            kind = i % 3 if len(blocks) < per - 2 else 0     # a Sum brings its Constant: not in the last slot
            i += 1
            name = f"b{k}"
            k += 1
            if kind == 0:
                blocks.append(blk("Gain", name, Gain="g"))
                sl.append((prev, 1, [(name, 1)]))
            elif kind == 1:
                blocks.append(blk("Sum", name, Inputs="+-"))
                sl.append((prev, 1, [(name, 1)]))
                blocks.append(blk("Constant", f"c{k}", Value="0.5"))
                sl.append((f"c{k}", 1, [(name, 2)]))
            else:
                blocks.append(blk("UnitDelay", name, InitialCondition="0", SampleTime="0.01"))
                sl.append((prev, 1, [(name, 1)]))
            prev = name
        blocks.append({"type": "Outport", "name": "y", "params": {}})
        sl.append((prev, 1, [("y", 1)]))
        subs.append({"type": "SubSystem", "name": f"Stage {s}", "params": {}, "ports": (1, 1),
                     "system": {"blocks": blocks, "lines": sl}})
    root = [blk("Step", "In", Time="0")] + subs + [{"type": "Outport", "name": "y", "params": {}}]
    prev = "In"
    for s in subs:
        lines.append((prev, 1, [(s["name"], 1)]))
        prev = s["name"]
    lines.append((prev, 1, [("y", 1)]))
    return {"name": "big", "config": {"SolverType": "Fixed-step", "Solver": "ode1", "FixedStep": "0.01",
                                      "StopTime": "1"}, "blocks": root, "lines": lines}


def misc_model() -> dict:
    """A Bus Creator/Bus Selector pair by signal names, an unconnected input, a From with no Goto, a Stateflow
    chart, a MATLAB Function and a Fcn block."""
    chart_inside = {"blocks": [{"type": "Inport", "name": "u", "params": {}},
                               {"type": "S-Function", "name": " SFunction ", "ports": (1, 1),
                                "params": {"FunctionName": "sf_sfun"}},
                               {"type": "Outport", "name": "y", "params": {}}],
                    "lines": [("u", 1, [(" SFunction ", 1)]), (" SFunction ", 1, [("y", 1)])]}
    return {"name": "misc", "config": {"SolverType": "Fixed-step", "Solver": "ode1", "FixedStep": "0.5",
                                       "StopTime": "1"},
            "blocks": [
                blk("Constant", "A", Value="1"), blk("Constant", "B", Value="2"),
                blk("BusCreator", "Bus", Inputs="2"),
                blk("BusSelector", "Pick", OutputSignals="beta,alpha"),
                blk("Gain", "Open", Gain="4"),
                blk("From", "Lost", GotoTag="nowhere"), blk("Terminator", "End"),
                {"type": "SubSystem", "name": "Chart", "ports": (1, 1), "params": {"SFBlockType": "Chart"},
                 "system": chart_inside},
                {"type": "SubSystem", "name": "ML Fcn", "ports": (1, 1),
                 "params": {"SFBlockType": "MATLAB Function"}, "system": chart_inside},
                blk("Fcn", "Expr", Expr="u(1)^2"),
                {"type": "Outport", "name": "beta_out", "params": {"Port": "1"}},
                {"type": "Outport", "name": "alpha_out", "params": {"Port": "2"}},
                {"type": "Outport", "name": "zero", "params": {"Port": "3"}},
                {"type": "Outport", "name": "ml", "params": {"Port": "4"}},
            ],
            "lines": [("A", 1, [("Bus", 1), ("Chart", 1), ("ML Fcn", 1), ("Expr", 1)], "alpha"),
                      ("B", 1, [("Bus", 2)], "beta"),
                      ("Bus", 1, [("Pick", 1)]), ("Pick", 1, [("beta_out", 1)]), ("Pick", 2, [("alpha_out", 1)]),
                      ("Open", 1, [("zero", 1)]), ("Lost", 1, [("End", 1)]), ("ML Fcn", 1, [("ml", 1)])]}


TRIPLE = """\
diagram: triple
inports: [u]
outports: [y]
blocks:
  k: {type: Gain, gain: 3}
connections:
  - in.u -> k.in
  - k.out -> out.y
"""


def inherited_loop_model() -> dict:
    """A loop of inherited (-1) blocks fed by a discrete Sine (T = 0.1): Simulink runs the loop at 0.1 s."""
    return {"name": "inherited_loop", "version": "9.0",
            "config": {"SolverType": "Variable-step", "Solver": "ode45", "StopTime": "2"},
            "blocks": [blk("Sin", "Drive", SampleTime="0.1"), blk("Sum", "Sum", Inputs="+-"),
                       blk("DiscreteIntegrator", "Acc", SampleTime="-1"),
                       blk("Gain", "Leak", Gain="0.5"), {"type": "Outport", "name": "x", "params": {}}],
            "lines": [("Drive", 1, [("Sum", 1)]), ("Sum", 1, [("Acc", 1)]),
                      ("Acc", 1, [("Leak", 1), ("x", 1)]), ("Leak", 1, [("Sum", 2)])]}


def generators_model(variants: bool = True) -> dict:
    """A Signal Generator (square, 1 Hz, amplitude 2) into an Integrator, a sawtooth at pi rad/sec (0.5 Hz), a
    Second-Order Integrator on a constant 3 from x0 1, dx0 -2, a Variable Transport Delay in 'Variable time delay'
    mode of the Clock by 0.3 s (initial -1); and the variants without a twin: a random Signal Generator, a
    Second-Order Integrator limiting x, a Variable Transport Delay in its transport mode (left out with
    variants=False, for a model that runs)."""
    outs = ["sq", "isq", "saw", "x", "dx", "late"]
    desc = {"name": "generators", "version": "7.9",
            "config": {"SolverType": "Fixed-step", "Solver": "ode4", "FixedStep": "0.05", "StopTime": "2"},
            "blocks": [blk("SignalGenerator", "Square", WaveForm="square", Amplitude="2", Frequency="1",
                           Units="Hertz"),
                       blk("SignalGenerator", "Saw", WaveForm="sawtooth", Frequency="pi"),
                       blk("Integrator", "Area"), blk("Constant", "Accel", Value="3"),
                       blk("SecondOrderIntegrator", "Fall", ICX="1", ICDXDT="-2"),
                       blk("Clock", "Clock"), blk("Constant", "Lag", Value="0.3"),
                       blk("VariableTransportDelay", "Late", VariableDelayType="Variable time delay",
                           MaximumDelay="1", InitialOutput="-1", MaximumPoints="256"),
                       blk("SignalGenerator", "Noise", WaveForm="random"),
                       blk("SecondOrderIntegrator", "Bounded", LimitX="on", UpperLimitX="1"),
                       blk("VariableTransportDelay", "Pipe"),
                       blk("Terminator", "T1"), blk("Terminator", "T2"), blk("Terminator", "T3"),
                       blk("Terminator", "T4")]
            + [_port(n, i + 1) for i, n in enumerate(outs)],
            "lines": [("Square", 1, [("Area", 1), ("sq", 1)]), ("Area", 1, [("isq", 1)]), ("Saw", 1, [("saw", 1)]),
                      ("Accel", 1, [("Fall", 1), ("Bounded", 1)]), ("Fall", 1, [("x", 1)]), ("Fall", 2, [("dx", 1)]),
                      ("Clock", 1, [("Late", 1), ("Pipe", 1)]), ("Lag", 1, [("Late", 2), ("Pipe", 2)]),
                      ("Late", 1, [("late", 1)]), ("Noise", 1, [("T1", 1)]), ("Bounded", 1, [("T2", 1)]),
                      ("Bounded", 2, [("T3", 1)]), ("Pipe", 1, [("T4", 1)])]}
    if not variants:
        gone = {"Noise", "Bounded", "Pipe", "T1", "T2", "T3", "T4"}
        desc["blocks"] = [b for b in desc["blocks"] if b["name"] not in gone]
        desc["lines"] = [(src, port, [d for d in dsts if d[0] not in gone]) for src, port, dsts in desc["lines"]
                         if src not in gone]
    return desc


def action_model() -> dict:
    """If / Switch Case action subsystems merged (fixed step 0.01, ode4, to 1.5 s), worked out by hand:

    * If on the Clock (IfExpression ``u1 < 0.5 | u1 >= 1.25``, ShowElse): the if branch an integrator of 1
      (Action Port InitializeStates held), the else branch a Gain 2 of the Clock; merged: t on [0, 0.5), 2t on
      [0.5, 1.25), 0.5 + (t - 1.25) from 1.25 (the integral held while the else branch ran);
    * Switch Case on 4 t (CaseConditions ``{0, [2 3]}``, ShowDefaultCase): case 0 a Constant 10, case [2 3] a
      Constant 20, the default an integrator of 1 with InitializeStates reset; trunc(4 t) is 0 on [0, 0.25), 1
      on [0.25, 0.5), 2 and 3 on [0.5, 1), 4 and 5 from 1; merged: 10, t - 0.25, 20, t - 1 (reset at 1)."""
    def integrating(name, states):
        return _sub(name, (1, 1, 0, 0, 0, 0, 0, 1), [_inport(), blk("ActionPort", "Action Port",
                                                                    InitializeStates=states),
                                                     blk("Integrator", "Int"), _port("y", 1)],
                    [("u", 1, [("Int", 1)]), ("Int", 1, [("y", 1)])])

    def constant(name, value):
        return _sub(name, (0, 1, 0, 0, 0, 0, 0, 1), [blk("ActionPort", "Action Port"),
                                                     blk("Constant", "C", Value=value), _port("y", 1)],
                    [("C", 1, [("y", 1)])])

    scale = _sub("Scale", (1, 1, 0, 0, 0, 0, 0, 1), [_inport(), blk("ActionPort", "Action Port"),
                                                     blk("Gain", "G", Gain="2"), _port("y", 1)],
                 [("u", 1, [("G", 1)]), ("G", 1, [("y", 1)])])
    return {"name": "actions", "version": "10.1",
            "config": {"SolverType": "Fixed-step", "Solver": "ode4", "FixedStep": "0.01", "StopTime": "1.5"},
            "blocks": [blk("Clock", "Clock"), blk("Constant", "One", Value="1"), blk("Gain", "Four", Gain="4"),
                       dict(blk("If", "If", NumInputs="1", IfExpression="u1 < 0.5 | u1 >= 1.25", ShowElse="on"),
                            ports=(1, 2)),
                       integrating("Accumulate", "held"), scale,
                       dict(blk("SwitchCase", "Switch Case", CaseConditions="{0,[2 3]}", ShowDefaultCase="on"),
                            ports=(1, 3)),
                       constant("Ten", "10"), constant("Twenty", "20"), integrating("Restart", "reset"),
                       dict(blk("Merge", "Merge", Inputs="2", InitialOutput="[]"), ports=(2, 1)),
                       dict(blk("Merge", "Merge Cases", Inputs="3"), ports=(3, 1)),
                       _port("if_merged", 1), _port("case_merged", 2)],
            "lines": [("Clock", 1, [("If", 1), ("Scale", 1), ("Four", 1)]),
                      ("One", 1, [("Accumulate", 1), ("Restart", 1)]),
                      ("If", 1, [("Accumulate", "ifaction")]), ("If", 2, [("Scale", "ifaction")]),
                      ("Four", 1, [("Switch Case", 1)]),
                      ("Switch Case", 1, [("Ten", "ifaction")]), ("Switch Case", 2, [("Twenty", "ifaction")]),
                      ("Switch Case", 3, [("Restart", "ifaction")]),
                      ("Accumulate", 1, [("Merge", 1)]), ("Scale", 1, [("Merge", 2)]),
                      ("Ten", 1, [("Merge Cases", 1)]), ("Twenty", 1, [("Merge Cases", 2)]),
                      ("Restart", 1, [("Merge Cases", 3)]),
                      ("Merge", 1, [("if_merged", 1)]), ("Merge Cases", 1, [("case_merged", 1)])]}


def refused_action_model() -> dict:
    """What the action import refuses: a Merge fed by a Gain, a Merge fed by a triggered subsystem, an If
    expression with arithmetic, a Switch Case with a non-integer case."""
    act = _sub("Act", (1, 1, 0, 0, 0, 0, 0, 1), [_inport(), blk("ActionPort", "Action Port"),
                                                 blk("Gain", "G", Gain="2"), _port("y", 1)],
               [("u", 1, [("G", 1)]), ("G", 1, [("y", 1)])])
    trig = _sub("Sampled", (1, 1, 0, 1), [_inport(), blk("TriggerPort", "Trigger"), blk("Gain", "G", Gain="1"),
                                          _port("y", 1)], [("u", 1, [("G", 1)]), ("G", 1, [("y", 1)])])
    return {"name": "refusals", "config": {"SolverType": "Fixed-step", "Solver": "ode4", "FixedStep": "0.1",
                                           "StopTime": "1"},
            "blocks": [blk("Clock", "Clock"), dict(blk("If", "If", IfExpression="u1 > 0.5", ShowElse="off"),
                                                   ports=(1, 1)),
                       act, trig, blk("Gain", "Plain", Gain="3"),
                       dict(blk("Merge", "From gain", Inputs="2"), ports=(2, 1)),
                       dict(blk("Merge", "From trigger", Inputs="2"), ports=(2, 1)),
                       dict(blk("If", "Sum if", IfExpression="u1 + 1 > 0"), ports=(1, 2)),
                       dict(blk("SwitchCase", "Half case", CaseConditions="{1.5}"), ports=(1, 2))],
            "lines": [("Clock", 1, [("If", 1), ("Act", 1), ("Sampled", 1), ("Sampled", "trigger"), ("Plain", 1),
                                    ("Sum if", 1), ("Half case", 1)]),
                      ("If", 1, [("Act", "ifaction")]),
                      ("Act", 1, [("From gain", 1), ("From trigger", 1)]), ("Plain", 1, [("From gain", 2)]),
                      ("Sampled", 1, [("From trigger", 2)])]}
