"""The .slx format: an OPC zip. Two layouts are read:

* one file: ``simulink/blockdiagram.xml`` holds the model, its configuration, the block defaults and the
  whole block tree (subsystems as nested ``<System>`` elements), lines by block name (``SrcBlock``/``SrcPort``)
  or by SID (``<P Name="Src">12#out:1</P>``) (the early releases);
* split: ``simulink/blockdiagram.xml`` holds the model and ``<System Ref="system_root"/>``, each system in its
  own ``simulink/systems/system_N.xml`` (subsystems as ``<System Ref="system_N"/>``), the block defaults in
  ``simulink/bddefaults.xml`` and the configuration in ``simulink/configSet0.xml`` (the later releases).

The model workspace, if any, is ``simulink/modelworkspace.mat``."""
from __future__ import annotations

from pathlib import Path

from .source import SimulinkImportError, open_archive, parse_xml
from .tree import SlBlock, SlLine, SlModel, SlSystem

BD = "simulink/blockdiagram.xml"
SYSTEMS = "simulink/systems/"
SOLVER_KEYS = ("Solver", "SolverType", "SolverName", "StartTime", "StopTime", "FixedStep", "MaxStep", "MinStep",
               "InitialStep", "RelTol", "AbsTol", "ZeroCrossControl")


def _ps(elem) -> dict:
    """The ``<P Name="...">text</P>`` children of an element."""
    out = {}
    for p in elem:
        if p.tag == "P":
            name = p.get("Name") or p.get("name")
            if name:
                out[name] = (p.text or "").strip()
    return out


def _mask(elem) -> dict:
    out = {}
    for mask in elem.iter("Mask"):
        for mp in mask.iter("MaskParameter"):
            name = mp.get("Name")
            val = mp.find("Value")
            if name:
                out[name] = (val.text or "").strip() if val is not None else ""
        break
    return out


def _port_ref(text: str, where: str, file: str) -> tuple[str, str]:
    """``12#out:1`` -> ("12", "1"); ``12#enable`` -> ("12", "enable")."""
    sid, hash_, port = text.strip().partition("#")
    if not hash_ or not sid:
        raise SimulinkImportError(f"{where}: a line end {text!r}: expected SID#out:N or SID#in:N", file=file)
    kind, _, num = port.partition(":")
    return sid, (num if kind in ("in", "out") and num else kind)


class _Reader:
    def __init__(self, archive, file: str):
        self.ar = archive
        self.file = file
        self.member = BD

    def xml(self, name: str):
        if not self.ar.has(name):
            return None
        self.member = name
        return parse_xml(self.ar.read(name), name, self.file)

    def system(self, elem, member: str) -> SlSystem:
        ref = elem.get("Ref")
        if ref is not None:
            name = f"{SYSTEMS}{ref}.xml"
            if not self.ar.has(name):
                raise SimulinkImportError(f"{member}: the system '{ref}' it refers to ({name}) is not in the archive",
                                          file=self.file)
            root = self.xml(name)
            if root.tag != "System":
                raise SimulinkImportError(f"{name}: expected a <System> element, found <{root.tag}>", file=self.file)
            return self.system(root, name)
        sysm = SlSystem()
        sids = {}
        for child in elem:
            if child.tag == "Block":
                b = self.block(child, member)
                sysm.blocks.append(b)
                if b.sid:
                    sids[b.sid] = b.name
            elif child.tag == "Line":
                sysm.lines.extend(self.lines(child, member, sids))
        return sysm

    def block(self, elem, member: str) -> SlBlock:
        btype, name = elem.get("BlockType"), elem.get("Name")
        if btype is None or name is None:
            raise SimulinkImportError(f"{member}: a <Block> without BlockType or Name", file=self.file)
        b = SlBlock(type=btype, name=name, sid=elem.get("SID", ""), params=_ps(elem))
        for child in elem:
            if child.tag == "InstanceData":
                b.params.update(_ps(child))
            elif child.tag == "PortCounts":
                b.ports = (_int(child.get("in")), _int(child.get("out")))
            elif child.tag == "System":
                b.system = self.system(child, member)
        if b.ports == (None, None) and "Ports" in b.params:
            b.ports = _ports_param(b.params["Ports"])
        b.mask = _mask(elem)
        return b

    def lines(self, elem, member: str, sids: dict) -> list[SlLine]:
        ps = _ps(elem)
        out: list[SlLine] = []

        def block_of(sid: str) -> str:
            if sid in sids:
                return sids[sid]
            short = sid.rpartition("::")[2]
            for k, v in sids.items():
                if k.rpartition("::")[2] == short:
                    return v
            raise SimulinkImportError(f"{member}: a line refers to block SID {sid}, not in its system", file=self.file)

        if "Src" in ps:
            sid, sport = _port_ref(ps["Src"], member, self.file)
            src, src_port = block_of(sid), sport
        elif "SrcBlock" in ps:
            src, src_port = ps["SrcBlock"], ps.get("SrcPort", "1")
        else:                           # a line with no source (unconnected): nothing flows on it
            return out
        name = ps.get("Name", "")

        def dsts(e):
            p = _ps(e)
            if "Dst" in p:
                sid, dport = _port_ref(p["Dst"], member, self.file)
                out.append(SlLine(src, src_port, block_of(sid), dport, name))
            elif "DstBlock" in p:
                out.append(SlLine(src, src_port, p["DstBlock"], p.get("DstPort", "1"), name))
            for br in e:
                if br.tag == "Branch":
                    dsts(br)

        dsts(elem)
        return out


def _int(v):
    try:
        return int(v)
    except (TypeError, ValueError):
        return None


def _ports_param(text: str) -> tuple:
    nums = [t for t in text.replace("[", " ").replace("]", " ").replace(",", " ").split() if t.strip()]
    vals = [_int(t) for t in nums]
    return (vals[0] if vals else None, vals[1] if len(vals) > 1 else None)


def _defaults(root) -> dict:
    out = {}
    if root is None:
        return out
    for bpd in root.iter("BlockParameterDefaults"):
        for blk in bpd:
            if blk.tag == "Block" and blk.get("BlockType"):
                out.setdefault(blk.get("BlockType"), {}).update(_ps(blk))
    return out


def _solver(*roots) -> dict:
    for root in roots:
        if root is None:
            continue
        for obj in root.iter("Object"):
            if obj.get("ClassName") == "Simulink.SolverCC":
                return {k: v for k, v in _ps(obj).items() if k in SOLVER_KEYS}
    return {}


def read_slx(path: Path) -> SlModel:
    file = str(path)
    ar = open_archive(path)
    try:
        r = _Reader(ar, file)
        if not ar.has(BD):
            members = ", ".join(sorted(ar.names)[:8]) or "none"
            raise SimulinkImportError(f"unknown .slx layout: no {BD} (members: {members}); expected an .slx saved "
                                      f"by Simulink R2012a or later", file=file)
        info = r.xml(BD)
        model = info.find("Model") if info.tag == "ModelInformation" else (info if info.tag == "Model" else None)
        if model is None:
            found = "a library" if info.find("Library") is not None else f"<{info.tag}>"
            raise SimulinkImportError(f"unknown .slx layout: {BD} holds {found}, expected "
                                      f"<ModelInformation><Model>...</Model>", file=file)
        top = _ps(model)
        name = model.get("Name") or top.get("Name") or path.stem
        sys_elem = model.find("System")
        if sys_elem is None:
            raise SimulinkImportError(f"unknown .slx layout: the <Model> in {BD} has no <System> (neither inline nor "
                                      f"a Ref to {SYSTEMS}system_root.xml)", file=file)
        split = sys_elem.get("Ref") is not None
        defaults = _defaults(model)
        bdd = r.xml("simulink/bddefaults.xml")
        defaults_bdd = _defaults(bdd)
        for k, v in defaults_bdd.items():
            defaults.setdefault(k, {}).update(v)
        configs = [r.xml(n) for n in sorted(ar.names) if n.startswith("simulink/configSet") and n.endswith(".xml")]
        config = _solver(model, *configs) or {k: v for k, v in top.items() if k in SOLVER_KEYS}
        root = r.system(sys_elem, BD)
        layout = ("split: simulink/blockdiagram.xml and simulink/systems/system_*.xml" if split
                  else "one file: simulink/blockdiagram.xml")
        ws = ar.read("simulink/modelworkspace.mat") if ar.has("simulink/modelworkspace.mat") else None
        version = top.get("Version", "")
        if ar.has("metadata/mwcoreProperties.xml"):         # the release that saved it (R2013b and later)
            props = r.xml("metadata/mwcoreProperties.xml")
            rel = next((e.text for e in props.iter() if e.tag.endswith("matlabRelease") and e.text), None)
            if rel:
                version = f"{version} ({rel.strip()})" if version else rel.strip()
        return SlModel(name=name, file=file, fmt="slx", layout=layout, version=version, root=root,
                       defaults=defaults, config=config, workspace_mat=ws)
    finally:
        ar.close()
