"""The model tree both file formats are read into: systems of blocks and lines, the block defaults, the solver
settings, and where each came from. Lines are resolved to the blocks of their own system (by name or by SID,
whichever the file used), with Simulink's port numbering kept (1-based numbers, or ``enable``, ``trigger``,
``ifaction``, ``state`` for the special ports)."""
from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class SlBlock:
    type: str                                   # Simulink's BlockType (Gain, SubSystem, Reference, S-Function, ...)
    name: str                                   # the block's name as Simulink shows it (newlines kept)
    sid: str = ""
    params: dict = field(default_factory=dict)  # parameter name -> text, as written in the file
    mask: dict = field(default_factory=dict)    # a masked block's parameters: name -> value text
    system: "SlSystem | None" = None            # a subsystem's contents
    ports: tuple = (None, None)                 # (inputs, outputs) when the file says so
    path: str = ""                              # the full Simulink path, model/sub/block

    def param(self, name: str, default=None):
        return self.params.get(name, default)


@dataclass
class SlLine:
    src: str                                    # block name in this system
    src_port: str                               # "1", "2", ... or "state"
    dst: str
    dst_port: str                               # "1", ... or "enable", "trigger", "ifaction", "reset"
    name: str = ""                              # the signal's name, if the line has one


@dataclass
class SlSystem:
    blocks: list = field(default_factory=list)
    lines: list = field(default_factory=list)
    path: str = ""

    def by_name(self) -> dict:
        return {b.name: b for b in self.blocks}


@dataclass
class SlModel:
    name: str
    file: str
    fmt: str                                    # "slx" or "mdl"
    layout: str                                 # what the file holds, for the report
    version: str = ""                           # Simulink's version (Model.Version), e.g. "8.0" for R2012b
    root: SlSystem = field(default_factory=SlSystem)
    defaults: dict = field(default_factory=dict)    # BlockType -> {param: text} (BlockParameterDefaults)
    config: dict = field(default_factory=dict)      # solver settings: Solver, SolverType, StopTime, FixedStep, ...
    workspace_mat: bytes | None = None              # simulink/modelworkspace.mat, if present
    notes: list = field(default_factory=list)


def walk(system: SlSystem):
    """Every block of a system and its subsystems, depth first, in file order."""
    for b in system.blocks:
        yield b
        if b.system is not None:
            yield from walk(b.system)


def assign_paths(system: SlSystem, path: str) -> None:
    """Set each block's full Simulink path (a '/' in a name is written '//', as Simulink does)."""
    system.path = path
    for b in system.blocks:
        b.path = f"{path}/{' '.join(b.name.replace('/', '//').split())}"   # a newline in a name shows as a space
        if b.system is not None:
            assign_paths(b.system, b.path)
