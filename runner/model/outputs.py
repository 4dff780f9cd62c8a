"""The names of a results folder's own files, and the checks of the file names a diagram gives its outputs
(a plot's ``file:``): a plain name inside the folder, not one of the run's own files. The loader checks a
diagram's names with these; the results folder (runner/results/) writes its files under them."""
from __future__ import annotations

import re
from typing import Any

from quadflow.blocks.core.errors import DiagramError

#: a run's signal files, by format (HDF5 is the run's own store)
FILES = {"hdf5": "signals.h5", "npz": "signals.npz", "csv": "signals.csv", "mat": "signals.mat",
         "parquet": "signals.parquet"}
#: the run's record
RECORD = "run.json"

PLOT_SUFFIXES = (".png", ".svg", ".pdf")


def check_output_name(name: Any, what: str, file: str, line: int | None, plots: list[dict]) -> None:
    """A file name a diagram gives for an output: a plain name inside the results folder (no folder, no '..',
    no separator), not one of the run's own files, not given twice."""
    try:
        plain_file_name(name, what)
    except ValueError as exc:
        raise DiagramError(str(exc), file=file, line=line) from None
    if not str(name).lower().endswith(PLOT_SUFFIXES):
        raise DiagramError(f"{what}: {name!r} must end in {', '.join(PLOT_SUFFIXES)}", file=file, line=line)
    reserved = set(FILES.values()) | {RECORD, "metrics.json", "metrics.parquet"}
    if name in reserved:
        raise DiagramError(f"{what}: {name!r} is a file of the run itself", file=file, line=line)
    if any(p.get("file") == name for p in plots):
        raise DiagramError(f"{what}: {name!r} is given to two plots", file=file, line=line)


def plain_file_name(name: object, what: str) -> str:
    """``name`` if it is a plain file name (no folder, no '..', no separator, not hidden); else a message."""
    if not isinstance(name, str) or not name.strip():
        raise ValueError(f"{what}: expected a file name, got {name!r}")
    if "/" in name or "\\" in name or "\0" in name:
        raise ValueError(f"{what}: {name!r} must be a plain file name (no folders or separators): the results "
                         f"folder holds every file a run writes")
    if name in (".", "..") or name.startswith("."):
        raise ValueError(f"{what}: {name!r} must be a plain file name, not '..' or a hidden name")
    if re.match(r"^[A-Za-z]:", name):
        raise ValueError(f"{what}: {name!r} must be a plain file name (no drive)")
    return name
