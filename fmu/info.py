"""Reading an FMU without running it: model description, interfaces, platforms, variables and port names.

``read_fmu(path)`` opens the archive and parses (and by default validates) modelDescription.xml with fmpy; every
problem is an :class:`blocks.errors.FMUError` naming the file. ``format_info`` renders what ``quadflow fmu info``
prints. The port naming rule lives here too (``port_name``), so the block and the listing agree.

Port names (``port_name``): a variable name that is already an identifier ([A-Za-z_][A-Za-z0-9_]*) is kept as is;
otherwise every run of other characters becomes one "_" and leading/trailing "_" are dropped ("der(x)" -> "der_x",
"body.pos[2]" -> "body_pos_2"), and a name that would start with a digit or be empty gets a "v_" prefix. Within one
block's inputs (and within its outputs) a name already taken gets "_2", "_3", ... in model-description order.
"""
from __future__ import annotations

import math
import re
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

from quadflow.blocks.core.errors import FMUError

_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_LIB_EXT = (".so", ".dll", ".dylib")
KIND_NAMES = {"cs": "Co-Simulation", "me": "Model Exchange", "se": "Scheduled Execution"}
#: variable types that can become ports (all carried as floats on the wires)
PORT_TYPES = {"Real", "Integer", "Boolean", "Enumeration", "Float64", "Float32", "Int8", "UInt8", "Int16",
              "UInt16", "Int32", "UInt32", "Int64", "UInt64"}


def port_name(variable_name: str) -> str:
    """The port name for an FMU variable (see the module docstring for the rule)."""
    if _IDENT.match(variable_name):
        return variable_name
    name = re.sub(r"[^A-Za-z0-9_]+", "_", variable_name).strip("_")
    if not name or name[0].isdigit():
        name = "v_" + name
    return name


def port_names(variable_names: list[str]) -> list[str]:
    """Port names for a list of variables, made unique with _2, _3, ... suffixes in order."""
    out: list[str] = []
    taken: set[str] = set()
    for v in variable_names:
        base = port_name(v)
        name, k = base, 2
        while name in taken:
            name = f"{base}_{k}"
            k += 1
        taken.add(name)
        out.append(name)
    return out


def this_platform(fmi_version: str) -> str:
    """The binaries/ folder fmpy loads on this machine for an FMI version ('linux64' or 'x86_64-linux')."""
    import fmpy
    return fmpy.platform if fmi_version.startswith("2") else fmpy.platform_tuple


@dataclass
class FMUInfo:
    """What an FMU archive contains. ``md`` is fmpy's ModelDescription."""

    path: Path
    md: object
    members: list[str] = field(default_factory=list)

    @property
    def fmi_version(self) -> str:
        return self.md.fmiVersion

    @property
    def kinds(self) -> list[str]:
        """The interfaces: 'cs', 'me' and/or 'se'."""
        out = []
        if self.md.coSimulation is not None:
            out.append("cs")
        if self.md.modelExchange is not None:
            out.append("me")
        if getattr(self.md, "scheduledExecution", None) is not None:
            out.append("se")
        return out

    def interface(self, kind: str):
        return {"cs": self.md.coSimulation, "me": self.md.modelExchange,
                "se": getattr(self.md, "scheduledExecution", None)}[kind]

    @property
    def binaries(self) -> dict[str, list[str]]:
        """binaries/ sub-folder -> shared-library file names in it."""
        out: dict[str, list[str]] = {}
        for m in self.members:
            parts = m.split("/")
            if len(parts) == 3 and parts[0] == "binaries" and parts[2].lower().endswith(_LIB_EXT):
                out.setdefault(parts[1], []).append(parts[2])
        return out

    @property
    def has_sources(self) -> bool:
        return any(m.startswith("sources/") and m.lower().endswith(".c") for m in self.members)

    @property
    def platforms(self) -> list[str]:
        return sorted(self.binaries) + (["c-code"] if self.has_sources else [])

    def library_member(self, model_identifier: str) -> str:
        """The archive member of this platform's shared library, or FMUError saying which platforms there are."""
        import fmpy
        folder = this_platform(self.fmi_version)
        want = f"binaries/{folder}/{model_identifier}{fmpy.sharedLibraryExtension}"
        if want in self.members:
            return want
        have = ", ".join(sorted(self.binaries)) or "none"
        hint = "; it ships C sources (sources/), which quadflow does not compile on import" if self.has_sources else ""
        raise FMUError(f"FMU {self.path}: no binary for this platform ({folder}: expected {want}); "
                       f"it has binaries for: {have}{hint}")

    def variable(self, name: str):
        for v in self.md.modelVariables:
            if v.name == name:
                return v
        return None


#: archive limits checked before anything is read or extracted (the FMU block's max_unpacked_mb / max_members)
MAX_UNPACKED_MB = 256
MAX_MEMBERS = 20000
#: a member that unpacks to more than RATIO_FLOOR bytes may be at most MAX_RATIO times its compressed size
#: (executables and XML pack 2-20 times; a zip bomb a thousand times)
MAX_RATIO = 200
RATIO_FLOOR = 1 << 20
_S_IFMT, _S_IFLNK, _S_IFREG, _S_IFDIR = 0o170000, 0o120000, 0o100000, 0o040000


def _limit_error(path, what: str, max_unpacked_mb: float) -> FMUError:
    return FMUError(f"FMU {path}: {what}, over the limit of {max_unpacked_mb:g} MB (parameter 'max_unpacked_mb', "
                    f"default {MAX_UNPACKED_MB})")


def check_archive(path: Path, infos: list, max_unpacked_mb: float = MAX_UNPACKED_MB,
                  max_members: int = MAX_MEMBERS) -> None:
    """Refuse an archive before extraction: more than ``max_members`` members, more than ``max_unpacked_mb`` MB
    unpacked (the sizes the archive declares; :func:`extract_archive` also counts the bytes it writes), a
    member packed more than MAX_RATIO times (a zip bomb), a member that is a symbolic link or a device, or whose
    name is absolute, climbs out with '..' or holds a NUL (zip-slip)."""
    if len(infos) > max_members:
        raise FMUError(f"FMU {path}: the archive has {len(infos)} members, over the limit of {max_members} "
                       f"(parameter 'max_members', default {MAX_MEMBERS})")
    total = sum(i.file_size for i in infos)
    if total > max_unpacked_mb * 1e6:
        raise _limit_error(path, f"the archive unpacks to {total / 1e6:.6g} MB", max_unpacked_mb)
    for i in infos:
        name = i.filename.replace("\\", "/")
        parts = name.split("/")
        if name.startswith("/") or re.match(r"^[A-Za-z]:", name) or ".." in parts or "\0" in name:
            raise FMUError(f"FMU {path}: archive member {i.filename!r} would be written outside the extraction "
                           f"folder (an absolute path or '..'); refused")
        mode = (i.external_attr >> 16) & _S_IFMT
        if mode not in (0, _S_IFREG, _S_IFDIR):
            what = "a symbolic link" if mode == _S_IFLNK else "not a regular file or folder"
            raise FMUError(f"FMU {path}: archive member {i.filename!r} is {what}; refused")
        if i.file_size > RATIO_FLOOR and i.file_size > MAX_RATIO * max(i.compress_size, 1):
            raise FMUError(f"FMU {path}: archive member {i.filename!r} unpacks to {i.file_size / 1e6:.6g} MB from "
                           f"{i.compress_size} bytes, more than {MAX_RATIO} times its packed size (a zip bomb?); "
                           f"refused")


def extract_archive(path: Path, dest: Path, max_unpacked_mb: float = MAX_UNPACKED_MB,
                    max_members: int = MAX_MEMBERS) -> None:
    """Unpack the FMU at ``path`` into the existing empty folder ``dest`` after :func:`check_archive`, member by
    member, counting the bytes actually written against the declared sizes and the limit; FMUError on any
    problem, and then ``dest`` is emptied again."""
    budget = max_unpacked_mb * 1e6
    written = 0
    root = dest.resolve()
    try:
        with zipfile.ZipFile(path) as zf:
            infos = zf.infolist()
            check_archive(path, infos, max_unpacked_mb, max_members)
            for i in infos:
                target = (root / i.filename.replace("\\", "/")).resolve()
                if not target.is_relative_to(root):
                    raise FMUError(f"FMU {path}: archive member {i.filename!r} would be written outside the "
                                   f"extraction folder; refused")
                if i.is_dir():
                    target.mkdir(parents=True, exist_ok=True)
                    continue
                target.parent.mkdir(parents=True, exist_ok=True)
                n = 0
                with zf.open(i) as src, open(target, "xb") as dst:
                    while True:
                        chunk = src.read(1 << 20)
                        if not chunk:
                            break
                        n += len(chunk)
                        written += len(chunk)
                        if n > i.file_size:
                            raise FMUError(f"FMU {path}: archive member {i.filename!r} unpacks to more than the "
                                           f"{i.file_size} bytes it declares; refused")
                        if written > budget:
                            raise _limit_error(path, f"the archive unpacks to more than {written / 1e6:.6g} MB",
                                               max_unpacked_mb)
                        dst.write(chunk)
    except FMUError:
        _empty(dest)
        raise
    except (zipfile.BadZipFile, zipfile.LargeZipFile, OSError, RuntimeError, ValueError, EOFError) as exc:
        _empty(dest)
        raise FMUError(f"FMU {path}: could not extract the archive: {exc}") from None


def _empty(folder: Path) -> None:
    import shutil
    for child in folder.iterdir():
        if child.is_dir() and not child.is_symlink():
            shutil.rmtree(child, ignore_errors=True)
        else:
            child.unlink(missing_ok=True)


def read_fmu(path: str | Path, validate: bool = True, max_unpacked_mb: float = MAX_UNPACKED_MB,
             max_members: int = MAX_MEMBERS) -> FMUInfo:
    """Open an FMU and read its model description (no extraction). FMUError names the file and the problem:
    missing file, not a zip archive, an archive over the limits or with unsafe member names
    (:func:`check_archive`), no or invalid modelDescription.xml, unsupported FMI version."""
    from fmpy.model_description import ValidationError, read_model_description
    path = Path(path)
    if not path.exists():
        raise FMUError(f"FMU {path}: file not found")
    if path.is_dir():
        raise FMUError(f"FMU {path}: is a directory, expected an .fmu file (a zip archive)")
    if not zipfile.is_zipfile(path):
        raise FMUError(f"FMU {path}: not an FMU (not a zip archive)")
    try:
        with zipfile.ZipFile(path) as zf:
            infos = zf.infolist()
    except (zipfile.BadZipFile, OSError) as exc:
        raise FMUError(f"FMU {path}: not an FMU (unreadable zip archive: {exc})") from None
    check_archive(path, infos, max_unpacked_mb, max_members)
    members = [i.filename for i in infos]
    if "modelDescription.xml" not in members:
        raise FMUError(f"FMU {path}: no modelDescription.xml in the archive")
    try:
        md = read_model_description(str(path), validate=validate)
    except ValidationError as exc:
        problems = exc.problems
        more = f" (and {len(problems) - 3} more)" if len(problems) > 3 else ""
        raise FMUError(f"FMU {path}: invalid modelDescription.xml: {'; '.join(problems[:3])}{more}") from None
    except Exception as exc:  # lxml syntax errors, fmpy's own checks (unsupported version, bad references)
        raise FMUError(f"FMU {path}: invalid modelDescription.xml: {type(exc).__name__}: {exc}") from None
    if md.fmiVersion is None or not (md.fmiVersion == "2.0" or md.fmiVersion.startswith("3.")):
        raise FMUError(f"FMU {path}: FMI {md.fmiVersion} is not supported (only FMI 2.0 and 3.0)")
    info = FMUInfo(path, md, members)
    if not info.kinds:
        raise FMUError(f"FMU {path}: invalid modelDescription.xml: no ModelExchange or CoSimulation element")
    return info


#: what a model description may ask the FMU block to allocate (a hostile one can declare anything)
MAX_VARIABLE_VALUES = 1 << 24
MAX_STATES = 1_000_000
MAX_EVENT_INDICATORS = 100_000


def check_sizes(info: FMUInfo, kind: str, variables: list) -> None:
    """Refuse absurd sizes before anything is allocated: a model identifier that is not a C identifier (FMI
    requires one; it names the library file), more than MAX_STATES states or MAX_EVENT_INDICATORS event
    indicators, a port variable whose dimensions are not positive integers or hold more than
    MAX_VARIABLE_VALUES values, a DefaultExperiment stepSize that is not a finite number."""
    from quadflow.runner.compiled.ctext import is_c_identifier
    md, path = info.md, info.path
    ident = info.interface(kind).modelIdentifier
    if not is_c_identifier(ident):
        raise FMUError(f"FMU {path}: invalid modelDescription.xml: modelIdentifier {str(ident)[:80]!r} is not a "
                       f"C identifier")
    for what, n, limit in (("continuous states", md.numberOfContinuousStates, MAX_STATES),
                           ("event indicators", md.numberOfEventIndicators, MAX_EVENT_INDICATORS)):
        try:
            n = int(n or 0)
        except (TypeError, ValueError):
            raise FMUError(f"FMU {path}: invalid modelDescription.xml: number of {what} {n!r}") from None
        if not 0 <= n <= limit:
            raise FMUError(f"FMU {path}: the model description declares {n} {what}; at most {limit} are supported")
    for v in variables:
        total = 1
        for d in v.shape or ():
            try:
                d = int(d)
            except (TypeError, ValueError):
                d = -1
            if d < 0:
                raise FMUError(f"FMU {path}: variable '{v.name}' has a dimension that is not a non-negative "
                               f"integer ({v.shape})")
            total *= d
            if total > MAX_VARIABLE_VALUES:
                raise FMUError(f"FMU {path}: variable '{v.name}' has shape {tuple(v.shape)}: more than "
                               f"{MAX_VARIABLE_VALUES} values")
    de = md.defaultExperiment
    step = getattr(de, "stepSize", None) if de is not None else None
    if step is not None:
        try:
            ok = math.isfinite(float(step))
        except (TypeError, ValueError):
            ok = False
        if not ok:
            raise FMUError(f"FMU {path}: invalid modelDescription.xml: DefaultExperiment stepSize {step!r} is not "
                           f"a finite number")


# ------------------------------------------------------------------------------------------------- printing

def unit_of(v) -> str:
    unit = v.unit
    if unit is None and v.declaredType is not None:
        unit = v.declaredType.unit
    return unit or ""


def _interface_line(info: FMUInfo, kind: str) -> str:
    it = info.interface(kind)
    flags = []
    if getattr(it, "canGetAndSetFMUstate", False):
        flags.append("can get/set state")
    if kind == "cs" and getattr(it, "canHandleVariableCommunicationStepSize", False):
        flags.append("variable step")
    if kind == "me" and getattr(it, "needsCompletedIntegratorStep", False):
        flags.append("needs completedIntegratorStep")
    extra = f"; {', '.join(flags)}" if flags else ""
    return f"{KIND_NAMES[kind]} (modelIdentifier {it.modelIdentifier}{extra})"


_CONTROL = re.compile("[\x00-\x1f\x7f-\x9f\u2028\u2029]")     # the FMU's text never drives the terminal


def format_info(info: FMUInfo) -> str:
    """The `quadflow fmu info` text: version, interfaces, platforms, experiment, then one line per variable."""
    md = info.md
    lines = [f"{info.path.name}: {md.modelName} (FMI {md.fmiVersion}"
             f"{', ' + md.generationTool if md.generationTool else ''})"]
    if md.description:
        lines.append(f"    {md.description}")
    lines.append("    kinds      " + "; ".join(_interface_line(info, k) for k in info.kinds))
    here = this_platform(md.fmiVersion)
    plats = [p + (" (this machine)" if p == here else "") for p in info.platforms]
    lines.append("    platforms  " + (", ".join(plats) or "none"))
    de = md.defaultExperiment
    if de is not None:
        bits = [f"{k} {getattr(de, k)}" for k in ("startTime", "stopTime", "stepSize", "tolerance")
                if getattr(de, k) is not None]
        if bits:
            lines.append("    experiment " + ", ".join(bits))
    lines.append(f"    states     {md.numberOfContinuousStates} continuous, "
                 f"{md.numberOfEventIndicators} event indicators")
    variables = [v for v in md.modelVariables if getattr(v, "alias", None) is None]
    ins = [v for v in variables if v.causality == "input"]
    outs = [v for v in variables if v.causality == "output"]
    in_ports = dict(zip((v.name for v in ins), port_names([v.name for v in ins])))
    out_ports = dict(zip((v.name for v in outs), port_names([v.name for v in outs])))
    order = {"input": 0, "output": 1, "parameter": 2, "structuralParameter": 2, "calculatedParameter": 3,
             "local": 4, "independent": 5}
    for v in sorted(variables, key=lambda v: order.get(v.causality, 6)):
        bits = [v.type]
        if v.variability:
            bits.append(v.variability)
        if v.shape:
            bits.append("shape " + "x".join(map(str, v.shape)))
        if v.start is not None:
            bits.append(f"start {v.start}")
        unit = unit_of(v)
        if unit:
            bits.append(unit)
        port = in_ports.get(v.name) or out_ports.get(v.name)
        where = f" -> port {port}" if port is not None and port != v.name else ""
        doc = f": {v.description}" if v.description else ""
        label = {"parameter": "param", "calculatedParameter": "calcpar", "structuralParameter": "struct",
                 "independent": "indep"}.get(v.causality, v.causality)
        lines.append(f"    {label:<7}  {v.name} ({', '.join(bits)}){where}{doc}")
    return "\n".join(_CONTROL.sub("?", line) for line in lines)
