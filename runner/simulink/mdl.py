"""The .mdl format, Simulink's text format: nested sections ``Name { ... }`` of ``Key value`` properties
(``Model { BlockParameterDefaults { Block { ... } } System { Block { ... } Line { ... Branch { ... } } } }``),
values bare words, ``[...]`` or double-quoted strings (adjacent strings joined, ``\\"`` and ``\\n`` escapes).
Lines name their blocks (``SrcBlock``/``SrcPort``/``DstBlock``/``DstPort``) or, in later releases, their SIDs
(``Src "12#out:1"``). What follows the ``Model`` section (the OPC package of R2014a and later) is not read."""
from __future__ import annotations

import re
from pathlib import Path

from .source import SimulinkImportError
from .tree import SlBlock, SlLine, SlModel, SlSystem
from .slx import SOLVER_KEYS, _port_ref, _ports_param

_TOKEN = re.compile(r'\s+|#[^\n]*|(\{)|(\})|"((?:[^"\\]|\\.)*)"|(\[[^\]]*\])|([^\s{}"\[\]#]+)', re.S)
_ESC = re.compile(r"\\(.)", re.S)
_ESCAPES = {"n": "\n", "t": "\t", "r": "\r"}
_MAX_DEPTH = 200


class Node:
    __slots__ = ("name", "props", "children", "line")

    def __init__(self, name: str, line: int):
        self.name, self.line = name, line
        self.props: dict = {}
        self.children: list = []

    def child(self, name: str):
        for c in self.children:
            if c.name == name:
                return c
        return None

    def iter(self, name: str):
        for c in self.children:
            if c.name == name:
                yield c
            yield from c.iter(name)


def _unescape(s: str) -> str:
    return _ESC.sub(lambda m: _ESCAPES.get(m.group(1), m.group(1)), s)


def parse_mdl(text: str, file: str) -> Node:
    """The first top-level section (``Model`` or ``Library``) of an .mdl text, as a tree of nodes."""
    pos, n = 0, len(text)
    line = 1
    stack: list[Node] = []
    top: Node | None = None
    key: str | None = None
    value: str | None = None
    quoted = False

    def flush():
        nonlocal key, value
        if key is not None:
            if value is None:
                raise SimulinkImportError(f"line {line}: property '{key}' has no value", file=file)
            stack[-1].props[key] = value
        key, value = None, None

    while pos < n:
        m = _TOKEN.match(text, pos)
        if m is None:
            raise SimulinkImportError(f"line {line}: cannot read {text[pos:pos + 20]!r} (an unterminated string?)",
                                      file=file)
        tok = m.group(0)
        open_, close, string, bracket, bare = m.groups()
        start_line = line
        line += tok.count("\n")
        pos = m.end()
        if open_:
            if key is None or value is not None:
                raise SimulinkImportError(f"line {start_line}: '{{' without a section name", file=file)
            node = Node(key, start_line)
            key = None
            if stack:
                stack[-1].children.append(node)
            elif top is None:
                top = node
            stack.append(node)
            if len(stack) > _MAX_DEPTH:
                raise SimulinkImportError(f"line {start_line}: sections nested over {_MAX_DEPTH} deep", file=file)
        elif close:
            if not stack:
                raise SimulinkImportError(f"line {start_line}: '}}' without an open section", file=file)
            flush()
            stack.pop()
            if not stack:
                return top
        elif string is not None:
            if key is None:
                raise SimulinkImportError(f"line {start_line}: a string where a property name was expected",
                                          file=file)
            s = _unescape(string)
            value = s if value is None else (value + s if quoted else None)
            if value is None:
                raise SimulinkImportError(f"line {start_line}: property '{key}' has two values", file=file)
            quoted = True
        elif bracket or bare:
            if not stack:
                if top is None and key is None:
                    key = bare or bracket
                    continue
                raise SimulinkImportError(f"line {start_line}: text outside the Model section", file=file)
            if key is not None and value is None:
                value, quoted = (bracket or bare), False
            else:
                flush()
                if bracket:
                    raise SimulinkImportError(f"line {start_line}: a value {bracket!r} where a property name was "
                                              f"expected", file=file)
                key, quoted = bare, False
    raise SimulinkImportError(f"the file ends inside the section '{stack[-1].name}' opened at line {stack[-1].line} "
                              f"(a truncated .mdl?)" if stack else "no Model section found (is this an .mdl file?)",
                              file=file)


def _mask(node: Node) -> dict:
    out = {}
    names = node.props.get("MaskNames") or node.props.get("MaskVariables")
    if names and "MaskValueString" in node.props:          # the older form: K=@1;Ts=@2; with "2|0.1"
        keys = [k.split("=")[0] for k in re.split(r"[|;]", names) if k.strip()]
        vals = node.props["MaskValueString"].split("|")
        out.update({k: v for k, v in zip(keys, vals)})
    for obj in node.children:
        if obj.name == "Object" and obj.props.get("$ClassName") == "Simulink.Mask":
            for p in obj.iter("Object"):
                if "Name" in p.props and "Value" in p.props:
                    out[p.props["Name"]] = p.props["Value"]
    return out


class _Builder:
    def __init__(self, file: str):
        self.file = file

    def system(self, node: Node) -> SlSystem:
        sysm = SlSystem()
        sids = {}
        for c in node.children:
            if c.name == "Block":
                b = self.block(c)
                sysm.blocks.append(b)
                if b.sid:
                    sids[b.sid] = b.name
        for c in node.children:
            if c.name == "Line":
                sysm.lines.extend(self.lines(c, sids))
        return sysm

    def block(self, node: Node) -> SlBlock:
        p = dict(node.props)
        if "BlockType" not in p or "Name" not in p:
            raise SimulinkImportError(f"line {node.line}: a Block without BlockType or Name", file=self.file)
        b = SlBlock(type=p.pop("BlockType"), name=p.pop("Name"), sid=p.pop("SID", ""), params=p)
        for c in node.children:
            if c.name == "System":
                b.system = self.system(c)
            elif c.name == "InstanceData":
                b.params.update(c.props)
        if "Ports" in p:
            b.ports = _ports_param(p["Ports"])
        b.mask = _mask(node)
        return b

    def lines(self, node: Node, sids: dict) -> list[SlLine]:
        out: list[SlLine] = []
        p = node.props
        where = f"line {node.line}"

        def block_of(sid):
            if sid not in sids:
                raise SimulinkImportError(f"{where}: a line refers to block SID {sid}, not in its system",
                                          file=self.file)
            return sids[sid]

        if "Src" in p:
            sid, src_port = _port_ref(p["Src"], where, self.file)
            src = block_of(sid)
        elif "SrcBlock" in p:
            src, src_port = p["SrcBlock"], p.get("SrcPort", "1")
        else:
            return out
        name = p.get("Name", "")

        def dsts(n: Node):
            q = n.props
            if "Dst" in q:
                sid, dport = _port_ref(q["Dst"], where, self.file)
                out.append(SlLine(src, src_port, block_of(sid), dport, name))
            elif "DstBlock" in q:
                out.append(SlLine(src, src_port, q["DstBlock"], q.get("DstPort", "1"), name))
            for c in n.children:
                if c.name == "Branch":
                    dsts(c)

        dsts(node)
        return out


def read_mdl(path: Path) -> SlModel:
    file = str(path)
    raw = path.read_bytes()
    if raw[:4] == b"PK\x03\x04":
        raise SimulinkImportError("this .mdl is a zip archive: rename it .slx", file=file)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        text = raw.decode("latin-1")
    top = parse_mdl(text, file)
    if top.name == "Library":
        raise SimulinkImportError("this is a Simulink library, not a model: import the model that uses it",
                                  file=file)
    if top.name != "Model":
        raise SimulinkImportError(f"unknown .mdl layout: the first section is '{top.name}', expected 'Model'",
                                  file=file)
    sys_node = top.child("System")
    if sys_node is None:
        raise SimulinkImportError(f"unknown .mdl layout: the Model section (line {top.line}) has no System",
                                  file=file)
    defaults = {}
    bpd = top.child("BlockParameterDefaults")
    if bpd is not None:
        for blk in bpd.children:
            if blk.name == "Block" and "BlockType" in blk.props:
                d = dict(blk.props)
                defaults.setdefault(d.pop("BlockType"), {}).update(d)
    config = {}
    for solver in top.iter("Simulink.SolverCC"):
        config = {k: v for k, v in solver.props.items() if k in SOLVER_KEYS}
        break
    if not config:
        config = {k: v for k, v in top.props.items() if k in SOLVER_KEYS}
    root = _Builder(file).system(sys_node)
    return SlModel(name=top.props.get("Name", path.stem), file=file, fmt="mdl", layout="mdl text",
                   version=top.props.get("Version", ""), root=root, defaults=defaults, config=config)

