"""The safe reading of a model file: its size checked before it is opened, a zip's member names and sizes checked
before any member is read, and XML parsed without entities, external references or a document type (defusedxml;
where it is missing, the standard parser after a refusal of any ``<!DOCTYPE`` or ``<!ENTITY``)."""
from __future__ import annotations

import re
import zipfile
from dataclasses import dataclass
from pathlib import Path, PurePosixPath

from quadflow.blocks.core.errors import QuadflowError

#: the largest model file read (bytes); larger ones are refused before they are opened
MAX_MODEL_BYTES = 256 * 1024 * 1024
#: the largest member of an .slx read, and the largest sum of the members' sizes (bytes, as unpacked)
MAX_MEMBER_BYTES = 256 * 1024 * 1024
MAX_UNPACKED_BYTES = 512 * 1024 * 1024
MAX_MEMBERS = 20000
#: a member unpacking to more than this many times its packed size is refused (a zip bomb)
MAX_RATIO = 200


class SimulinkImportError(QuadflowError):
    """A model file that cannot be read: too large, not a model, a damaged or hostile archive, unknown layout."""


def check_size(path: Path, limit: int = MAX_MODEL_BYTES) -> int:
    """The file's size; a missing file or one over ``limit`` bytes is refused before it is opened."""
    if not path.is_file():
        raise SimulinkImportError(f"no such model file (expected an existing .slx or .mdl file)", file=str(path))
    size = path.stat().st_size
    if size > limit:
        raise SimulinkImportError(f"the model file is {size / 2**20:.0f} MB, over the limit of {limit / 2**20:.0f} MB "
                                  f"(refused before reading it)", file=str(path))
    return size


def _member_name_ok(name: str) -> bool:
    if not name or "\\" in name or "\x00" in name or name.startswith("/") or re.match(r"^[A-Za-z]:", name):
        return False
    return ".." not in PurePosixPath(name).parts


@dataclass
class Archive:
    """An .slx (OPC zip) whose member names and sizes have been checked; members are read with a size cap."""
    path: Path
    zf: zipfile.ZipFile
    names: set

    def has(self, name: str) -> bool:
        return name in self.names

    def read(self, name: str) -> bytes:
        info = self.zf.getinfo(name)
        try:
            with self.zf.open(info) as fh:
                data = fh.read(info.file_size + 1)
        except (zipfile.BadZipFile, EOFError, OSError, ValueError, NotImplementedError) as e:
            raise SimulinkImportError(f"member '{name}' cannot be read: {e} (a truncated or damaged .slx?)",
                                      file=str(self.path)) from None
        if len(data) > info.file_size:
            raise SimulinkImportError(f"member '{name}' unpacks to more than its declared {info.file_size} bytes "
                                      f"(a damaged or hostile archive)", file=str(self.path))
        return data

    def close(self) -> None:
        self.zf.close()


def open_archive(path: Path) -> Archive:
    """Open an .slx, checking every member's name (no absolute path, drive or '..') and size before reading."""
    try:
        zf = zipfile.ZipFile(path)
    except zipfile.BadZipFile as e:
        raise SimulinkImportError(f"not a readable .slx (an .slx is a zip archive): {e}; the file may be truncated",
                                  file=str(path)) from None
    except OSError as e:
        raise SimulinkImportError(f"cannot open the model: {e}", file=str(path)) from None
    infos = zf.infolist()
    if len(infos) > MAX_MEMBERS:
        zf.close()
        raise SimulinkImportError(f"the archive has {len(infos)} members, over the limit of {MAX_MEMBERS}",
                                  file=str(path))
    total = 0
    for info in infos:
        if not _member_name_ok(info.filename):
            zf.close()
            raise SimulinkImportError(f"refused archive member name {info.filename!r}: an absolute path, a drive or "
                                      f"'..' (path traversal); nothing was written", file=str(path))
        if info.file_size > MAX_MEMBER_BYTES:
            zf.close()
            raise SimulinkImportError(f"member '{info.filename}' unpacks to {info.file_size / 2**20:.0f} MB, over the "
                                      f"limit of {MAX_MEMBER_BYTES / 2**20:.0f} MB", file=str(path))
        if info.compress_size and info.file_size > 4096 and info.file_size / info.compress_size > MAX_RATIO:
            zf.close()
            raise SimulinkImportError(f"member '{info.filename}' unpacks {info.file_size / info.compress_size:.0f} "
                                      f"times its packed size (a zip bomb?)", file=str(path))
        total += info.file_size
    if total > MAX_UNPACKED_BYTES:
        zf.close()
        raise SimulinkImportError(f"the archive unpacks to {total / 2**20:.0f} MB, over the limit of "
                                  f"{MAX_UNPACKED_BYTES / 2**20:.0f} MB", file=str(path))
    return Archive(path, zf, {i.filename for i in infos})


try:                                    # the safe parser: no entities, no external references
    from defusedxml import ElementTree as _SAFE_ET
    from defusedxml.common import DefusedXmlException as _Defused
except ImportError:                     # pragma: no cover - defusedxml is a dependency
    _SAFE_ET = None
    _Defused = ()

import xml.etree.ElementTree as _ET  # noqa: E402  (the element type, and the fallback parser)

_DTD = re.compile(rb"<!\s*(DOCTYPE|ENTITY)", re.IGNORECASE)


def parse_xml(data: bytes, where: str, file: str):
    """Parse XML text (a member of an .slx) with entities, external references and document types refused."""
    if _DTD.search(data):
        raise SimulinkImportError(f"{where}: refused: the XML declares a document type or entities (an XML bomb or "
                                  f"external entity); Simulink's files have none", file=file)
    try:
        if _SAFE_ET is not None:
            return _SAFE_ET.fromstring(data, forbid_dtd=True)
        return _ET.fromstring(data)
    except _Defused as e:
        raise SimulinkImportError(f"{where}: refused: {e} (an XML bomb or external entity)", file=file) from None
    except _ET.ParseError as e:
        raise SimulinkImportError(f"{where}: not well-formed XML: {e}", file=file) from None
