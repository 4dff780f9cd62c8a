"""MATLAB .mat files read into workspace parameters: MAT v5 (and v4/v6/v7) with scipy.io, v7.3 (HDF5) with h5py.
Numbers, logical and numeric arrays (scalars, vectors, matrices) and character arrays are read; what else a file
holds (structs, cells, objects) is listed as skipped, by name and kind, never guessed at."""
from __future__ import annotations

import io
import re
from pathlib import Path

import numpy as np

from .source import SimulinkImportError

_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")


def _value(arr):
    """A plain value (float, list, nested lists, str) for a MATLAB array, or None if it is not numeric or text."""
    if isinstance(arr, str):
        return arr
    arr = np.asarray(arr)
    if arr.dtype.kind in "US":
        return "".join(str(x) for x in arr.reshape(-1))
    if arr.dtype.kind == "b":
        arr = arr.astype(float)
    if arr.dtype.kind not in "iuf":
        return None
    arr = np.squeeze(arr.astype(float))
    if arr.ndim == 0:
        return float(arr)
    if arr.ndim == 1:
        return [float(x) for x in arr]
    if arr.ndim == 2:
        return [[float(x) for x in row] for row in arr]
    return None


def _from_v5(data: bytes, where: str) -> tuple[dict, list]:
    import scipy.io
    try:
        raw = scipy.io.loadmat(io.BytesIO(data), squeeze_me=False, struct_as_record=True, mat_dtype=False)
    except NotImplementedError:
        raise
    except Exception as e:          # scipy raises many kinds for a file that is not MAT
        raise SimulinkImportError(f"not a readable MAT file: {e}", file=where) from None
    values, skipped = {}, []
    for k, v in raw.items():
        if k.startswith("__"):
            continue
        val = None
        if isinstance(v, np.ndarray) and v.dtype.kind in "US" and v.size:
            val = "".join(str(x) for x in v.reshape(-1))
        elif isinstance(v, np.ndarray) and v.dtype.kind in "biuf":
            val = _value(v)
        if val is None:
            kind = "struct" if getattr(v, "dtype", None) is not None and v.dtype.names else type(v).__name__
            skipped.append(f"{k} ({kind})")
        else:
            values[k] = val
    return values, skipped


def _from_h5(path_or_bytes, where: str) -> tuple[dict, list]:
    import h5py
    values, skipped = {}, []
    src = io.BytesIO(path_or_bytes) if isinstance(path_or_bytes, bytes) else str(path_or_bytes)
    try:
        fh = h5py.File(src, "r")
    except OSError as e:
        raise SimulinkImportError(f"not a readable MAT v7.3 (HDF5) file: {e}", file=where) from None
    with fh:
        for k in fh:
            if k.startswith("#"):
                continue
            obj = fh[k]
            cls = obj.attrs.get("MATLAB_class", b"")
            cls = cls.decode() if isinstance(cls, bytes) else str(cls)
            if not isinstance(obj, h5py.Dataset) or cls in ("struct", "cell") or obj.dtype.kind not in "biuf":
                skipped.append(f"{k} ({cls or 'group'})")
                continue
            arr = obj[()]
            if cls == "char":
                values[k] = "".join(chr(int(c)) for c in np.asarray(arr).T.reshape(-1))
                continue
            arr = np.asarray(arr).T          # HDF5 holds MATLAB's arrays transposed (column-major)
            val = _value(arr)
            if val is None:
                skipped.append(f"{k} ({cls})")
            else:
                values[k] = val
    return values, skipped


def read_mat(source: Path | bytes, where: str) -> tuple[dict, list]:
    """(values, skipped) of a .mat file (a path or its bytes): ``values`` name -> float, list or nested lists, str;
    ``skipped`` the variables that are not numbers or text, as 'name (kind)'."""
    data = source.read_bytes() if isinstance(source, Path) else source
    if data[:8] == b"\x89HDF\r\n\x1a\n" or data[512:520] == b"\x89HDF\r\n\x1a\n":
        values, skipped = _from_h5(data, where)
    else:
        try:
            values, skipped = _from_v5(data, where)
        except NotImplementedError:             # scipy: "Please use HDF reader for matlab v7.3 files"
            values, skipped = _from_h5(data, where)
    bad = [k for k in values if not _NAME.match(k)]
    for k in bad:
        skipped.append(f"{k} (not a valid parameter name)")
        del values[k]
    return values, skipped
