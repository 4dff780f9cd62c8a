"""A study's results on disk: a Parquet table that grows as runs finish, and the kept signals by run id.

The first finished runs are flushed at once (a study shows on disk that it works), later ones buffered and
flushed every few seconds (and on Ctrl-C) as one *part*: ``parts/NNNNNN.parquet``
(pyarrow) with, beside it, the kept signals of those runs in ``signals/NNNNNN.h5`` (h5py: one group per run id,
one chunked dataset per signal). Each file is written under a temporary name and renamed into place, the
signals first and the table part last, so a part on disk is always whole: a study killed at any moment keeps
every flushed run, and ``--resume`` reads the parts to know which runs are done. When a study ends (or is
interrupted) the parts are merged into ``results.parquet``, one row per run id, sorted.

The store trusts nothing it finds: ``store.json`` (the manifest) records the study's digest and token and the
SHA-256 of every file the store wrote, entered before the file is renamed into place. Opening a store for
``--resume`` checks every data file against it: a file it does not list (another study's table), one whose
content changed (edited metrics, a truncated write) or a symbolic link is refused with a StoreError; a listed
file that is absent was cut short by a kill, and its runs are made again."""
from __future__ import annotations

import hashlib
import json
import math
import os
import re
import stat
import time
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from quadflow.blocks.core.errors import QuadflowError

RESULTS = "results.parquet"
MANIFEST = "store.json"
PART = re.compile(r"^(parts/\d{6}\.parquet|signals/\d{6}\.h5)$")
ARROW_TYPES = {"int": pa.int64(), "float": pa.float64(), "str": pa.string()}
BASE_COLUMNS = [("run_id", "int"), ("sample", "int")]
TAIL_COLUMNS = [("status", "str"), ("error", "str"), ("wall_s", "float"), ("tier", "str"), ("worker", "str"),
                ("session", "int"), ("signals", "str")]
FINISHED = ("completed", "failed", "error")     # an "interrupted" run is not finished: it runs again on resume


def schema(factors: list[tuple[str, str]], metrics: list[str]) -> pa.Schema:
    cols = BASE_COLUMNS + factors + TAIL_COLUMNS + [(m, "float") for m in metrics]
    seen: set[str] = set()
    fields = []
    for name, kind in cols:
        if name in seen:
            raise QuadflowError(f"column '{name}' appears twice in the results table: rename the factor or "
                                f"metric")
        seen.add(name)
        fields.append(pa.field(name, ARROW_TYPES[kind]))
    return pa.schema(fields)


class StoreError(QuadflowError):
    """A study folder's results cannot be trusted: a file not written by this study, changed, or a link."""


def sha256_of(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


class ResultStore:
    """Appends rows (dicts with the schema's columns, optionally ``_signals``) to a study folder.

    ``study`` and ``token`` tie the store to its study (the study file's digest, the folder's random token):
    a new store (``resume`` False) starts an empty manifest; a resumed one checks the folder against its own."""

    def __init__(self, folder: Path, table_schema: pa.Schema, flush_every_s: float = 5.0, flush_rows: int = 2000,
                 *, study: str = "", token: str = "", resume: bool = False):
        self.folder = Path(folder)
        self.schema = table_schema
        self.flush_every_s = flush_every_s
        self.flush_rows = flush_rows
        self.buffer: list[dict] = []
        self.last_flush = -math.inf          # the first rows are flushed as they come
        for sub in ("parts", "signals"):
            _real_folder(self.folder / sub)
        (self.folder / "parts").mkdir(parents=True, exist_ok=True)
        for stale in [*self.folder.glob("parts/*.tmp"), *self.folder.glob("signals/*.tmp"),
                      *self.folder.glob(RESULTS + ".tmp"), *self.folder.glob(MANIFEST + ".tmp")]:
            if stale.is_symlink() or not stale.is_dir():
                stale.unlink()      # a write cut short by a kill: its runs were never counted as finished
        self.manifest = self._open_manifest(study, token, resume)
        earlier = [*self.folder.glob("parts/*"), *self.folder.glob("signals/*"), *map(Path, self.manifest["files"])]
        self.next_part = 1 + max((int(p.stem) for p in earlier if p.stem.isdigit()), default=0)

    # ------------------------------------------------------------------------------------------- trust
    def _open_manifest(self, study: str, token: str, resume: bool) -> dict:
        path = self.folder / MANIFEST
        fresh = {"format": 1, "study": study, "token": token, "files": {}}
        if not resume:
            if self._data_files():
                raise StoreError(f"{self.folder}: holds results already; a new study needs an empty folder")
            self._write_manifest(fresh)
            return fresh
        if not path.exists() and not path.is_symlink():
            if self._data_files():
                raise StoreError(f"{path}: not found: the results in {self.folder} cannot be checked (a study of "
                                 f"an older quadflow, or not made by quadflow); start a new folder")
            self._write_manifest(fresh)
            return fresh
        manifest = read_json(path, "the study's store manifest")
        files = manifest.get("files")
        if (manifest.get("format") != 1 or not isinstance(files, dict)
                or not all(isinstance(k, str) and isinstance(v, list) for k, v in files.items())):
            raise StoreError(f"{path}: not a study store manifest (expected format 1 with a files mapping)")
        if manifest.get("token") != token or manifest.get("study") != study:
            raise StoreError(f"{path}: belongs to another study (its study digest or folder token differs from "
                             f"study.json's): these results are not this study's; start a new folder")
        for rel in list(files):
            if rel != RESULTS and not PART.match(rel):
                raise StoreError(f"{path}: lists '{rel}', which is not a file a study writes")
            p = self.folder / rel
            if not p.exists() and not p.is_symlink():
                del files[rel]          # entered, then the write was cut short by a kill: its runs run again
        for p in self._data_files():
            rel = p.relative_to(self.folder).as_posix()
            st = os.lstat(p)
            if not stat.S_ISREG(st.st_mode):
                raise StoreError(f"{p}: is {'a symbolic link' if stat.S_ISLNK(st.st_mode) else 'not a file'}: "
                                 f"a study writes plain files only; this store was changed by hand")
            if rel not in files:
                raise StoreError(f"{p}: was not written by this study (not in its {MANIFEST}): another study's "
                                 f"results or a file put here by hand; remove it or start a new folder")
            if sha256_of(p) not in files[rel]:
                raise StoreError(f"{p}: its content changed since this study wrote it (edited or truncated): "
                                 f"the results cannot be trusted; start a new folder")
        self._write_manifest(manifest)
        return manifest

    def _data_files(self) -> list[Path]:
        """Every entry where the store keeps data (results.parquet, parts/*, signals/*), but stale .tmp files."""
        found = [self.folder / RESULTS] if os.path.lexists(self.folder / RESULTS) else []
        for sub in ("parts", "signals"):
            if (self.folder / sub).is_dir():
                found += sorted(p for p in (self.folder / sub).iterdir() if not p.name.endswith(".tmp"))
        return found

    def _enter(self, rel: str, digests: list[str]) -> None:
        self.manifest["files"][rel] = digests
        self._write_manifest(self.manifest)

    def _write_manifest(self, manifest: dict) -> None:
        tmp = self.folder / (MANIFEST + ".tmp")
        tmp.write_text(json.dumps(manifest, indent=1) + "\n")
        os.replace(tmp, self.folder / MANIFEST)

    def _place(self, tmp: Path, final: Path) -> None:
        """Enter ``tmp``'s digest under ``final``'s name, then rename it into place."""
        self._enter(final.relative_to(self.folder).as_posix(), [sha256_of(tmp)])
        os.replace(tmp, final)

    # ------------------------------------------------------------------------------------------- writing
    def add(self, rows: list[dict]) -> None:
        self.buffer.extend(r for r in rows if r.get("status") in FINISHED)
        if len(self.buffer) >= self.flush_rows or time.monotonic() - self.last_flush >= self.flush_every_s:
            self.flush()

    def flush(self) -> None:
        self.last_flush = time.monotonic()
        if not self.buffer:
            return
        rows, self.buffer = self.buffer, []
        name = f"{self.next_part:06d}"
        self.next_part += 1
        if any(r.get("_signals") for r in rows):
            self._write_signals(rows, name)
        table = pa.Table.from_pylist([{f.name: _cell(r.get(f.name), f.type) for f in self.schema} for r in rows],
                                     schema=self.schema)
        final = self.folder / "parts" / f"{name}.parquet"
        tmp = final.with_suffix(".parquet.tmp")
        pq.write_table(table, tmp)
        self._place(tmp, final)

    def _write_signals(self, rows: list[dict], name: str) -> None:
        import h5py
        folder = self.folder / "signals"
        folder.mkdir(exist_ok=True)
        final = folder / f"{name}.h5"
        tmp = folder / f"{name}.h5.tmp"
        with h5py.File(tmp, "w") as h5:
            for r in rows:
                sig = r.get("_signals")
                if not sig:
                    continue
                g = h5.create_group(f"{int(r['run_id']):08d}")
                for label, arr in sig.items():
                    arr = np.asarray(arr)
                    g.create_dataset(label, data=arr, chunks=True if arr.size else None)
                r["signals"] = f"signals/{name}.h5"
        self._place(tmp, final)

    # ------------------------------------------------------------------------------------------- reading
    def _tables(self) -> list[pa.Table]:
        names = [RESULTS] + sorted(k for k in self.manifest["files"] if k.startswith("parts/"))
        tables = []
        for rel in names:
            p = self.folder / rel
            if rel not in self.manifest["files"] or not p.exists():
                continue
            try:
                tables.append(pq.read_table(p))
            except (pa.ArrowException, OSError) as exc:
                raise StoreError(f"{p}: cannot be read as a results table ({exc})") from None
        return tables

    def read(self) -> pa.Table:
        """Every finished run once (the last row written for a run id wins), sorted by run id."""
        tables = [t.select(self.schema.names).cast(self.schema) if set(self.schema.names) <= set(t.column_names)
                  else _conform(t, self.schema) for t in self._tables()]
        if not tables:
            return self.schema.empty_table()
        table = pa.concat_tables(tables)
        ids = table.column("run_id").to_numpy()
        last = {int(r): i for i, r in enumerate(ids)}
        order = sorted(last)
        return table.take(pa.array([last[r] for r in order], type=pa.int64()))

    def finished_ids(self) -> set[int]:
        return {int(r) for r in self.read().column("run_id").to_pylist()}

    def compact(self) -> Path:
        """Merge the parts into results.parquet (written whole, then the parts removed)."""
        self.flush()
        table = self.read()
        final = self.folder / RESULTS
        tmp = final.with_suffix(".parquet.tmp")
        pq.write_table(table, tmp)
        files = self.manifest["files"]
        self._enter(RESULTS, files.get(RESULTS, [])[-1:] + [sha256_of(tmp)])   # old or new: both whole, both ours
        os.replace(tmp, final)
        for rel in [k for k in files if k.startswith("parts/")]:
            (self.folder / rel).unlink(missing_ok=True)
            del files[rel]
        files[RESULTS] = files[RESULTS][-1:]
        self._write_manifest(self.manifest)
        for p in (self.folder / "parts").glob("*.tmp"):
            p.unlink()           # any write of a killed earlier session
        (self.folder / "parts").rmdir()
        return final


def _real_folder(path: Path) -> None:
    if path.is_symlink() or (path.exists() and not path.is_dir()):
        raise StoreError(f"{path}: is {'a symbolic link' if path.is_symlink() else 'not a folder'}: a study "
                         f"writes its own folders only; this store was changed by hand")


def read_json(path: Path, what: str) -> dict:
    """A JSON object from a file of the study folder (a plain file, not a link); StoreError if it is not one."""
    from quadflow.blocks.core import limits
    try:
        st = os.lstat(path)
        if not stat.S_ISREG(st.st_mode):
            raise StoreError(f"{path}: {what} is {'a symbolic link' if stat.S_ISLNK(st.st_mode) else 'not a file'}")
        if st.st_size > limits.get("max_file_bytes"):
            raise StoreError(limits.exceeded("max_file_bytes", f"{path}: {what} of {st.st_size:,} bytes is too "
                                                               f"large"))
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise StoreError(f"{path}: {what} cannot be read ({getattr(exc, 'strerror', None) or exc})") from None
    except json.JSONDecodeError as exc:
        raise StoreError(f"{path}: {what} is not valid JSON (line {exc.lineno}: {exc.msg})") from None
    if not isinstance(data, dict):
        raise StoreError(f"{path}: {what}: expected a JSON object, got {type(data).__name__}")
    return data


def _conform(t: pa.Table, table_schema: pa.Schema) -> pa.Table:
    cols = {n: t.column(n) for n in t.column_names}
    arrays = [cols[f.name].cast(f.type) if f.name in cols else pa.nulls(len(t), f.type) for f in table_schema]
    return pa.Table.from_arrays(arrays, schema=table_schema)


def _cell(v: Any, typ: pa.DataType) -> Any:
    if v is None:
        return None
    if pa.types.is_string(typ):
        return str(v)
    if pa.types.is_integer(typ):
        return int(v)
    return float(v)


def load_signals(folder: str | Path, run_id: int) -> dict[str, np.ndarray]:
    """The kept signals of one run of a study folder: {"time": ..., label: array}."""
    import h5py
    folder = Path(folder)
    table = pq.read_table(folder / RESULTS, columns=["run_id", "signals"], filters=[("run_id", "=", int(run_id))])
    if table.num_rows == 0:
        raise QuadflowError(f"run {run_id} is not in {folder / RESULTS}")
    where = table.column("signals")[0].as_py()
    if not where:
        raise QuadflowError(f"run {run_id} kept no signals (the study file's keep: names them)")
    if not re.match(r"^signals/\d{6}\.h5$", where) or not stat.S_ISREG(os.lstat(folder / where).st_mode):
        raise StoreError(f"{folder / RESULTS}: run {run_id}'s signals file {where!r} is not one a study writes")
    with h5py.File(folder / where, "r") as h5:
        g = h5[f"{int(run_id):08d}"]
        return {k: g[k][()] for k in g}
