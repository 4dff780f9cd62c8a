"""Where a run's logged signals go while it runs: in memory, or streamed to an HDF5 file in chunks.

The engine logs rows into a fixed-size chunk (runner/results/results.py) and hands each full chunk to the store, so
the engine's own memory does not grow with the run. ``HDF5Store`` appends each chunk to resizable, chunked
datasets through h5py: peak memory is one chunk whatever the run's length, and the file is the run folder's
``signals.h5`` itself (the HDF5 export is the store; npz, CSV, MAT and Parquet are made from it a chunk at a
time). HDF5 rather than Zarr: one self-describing file per run (a Zarr store is a folder of one file per chunk,
thousands for a long run, which is slow to move and copy), readable by MATLAB (``h5read``), pandas, R and every
HDF5 tool, and h5py is already a dependency. A run killed while writing leaves a damaged file only in its
staging folder, which is never moved into place (runner/results/rundir.py).

Layout of ``signals.h5``: a dataset ``time`` (rows,) and one dataset per logged signal, named by its label
(``plant.position``), of shape (rows, *sample shape), float64; the root attribute ``labels`` lists the signals
in log order.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from quadflow.blocks.core.errors import SimulationError


class OutputError(SimulationError):
    """The run's signals could not be kept: the disk is full, a write failed, or they outgrow max_output_bytes.
    The run stops; with a results folder, the folder is left as it was (runner/results/rundir.py)."""


class MemoryStore:
    """Chunks kept in memory (``simulate()`` without an output folder): arrays on demand, concatenated once."""

    def __init__(self, labels: list[str], shapes: list[tuple]):
        self.labels, self.shapes = labels, shapes
        self.rows = 0
        self._time: list[np.ndarray] = []
        self._chunks: list[list[np.ndarray]] = [[] for _ in labels]
        self._cache: dict[int, np.ndarray] = {}

    def append(self, t: np.ndarray, arrays: list[np.ndarray]) -> None:
        if not len(t):
            return
        self._time.append(np.array(t, dtype=np.float64))
        for k, a in enumerate(arrays):
            self._chunks[k].append(np.array(a, dtype=np.float64))
        self.rows += len(t)
        self._cache.clear()

    def _joined(self, k: int) -> np.ndarray:
        """Signal k (-1: time), joined into one array once and kept."""
        if k not in self._cache:
            parts = self._time if k < 0 else self._chunks[k]
            shape = () if k < 0 else tuple(self.shapes[k])
            joined = np.concatenate(parts) if parts else np.zeros((0,) + shape)
            if k < 0:
                self._time = [joined] if len(joined) else []
            else:
                self._chunks[k] = [joined] if len(joined) else []
            self._cache[k] = joined
        return self._cache[k]

    def time(self) -> np.ndarray:
        return self._joined(-1)

    def signal(self, k: int) -> np.ndarray:
        return self._joined(k)

    def read(self, a: int, b: int) -> tuple[np.ndarray, list[np.ndarray]]:
        return self.time()[a:b], [self.signal(k)[a:b] for k in range(len(self.labels))]

    def read_one(self, k: int, a: int, b: int) -> np.ndarray:
        """Rows a:b of signal k (-1: time)."""
        return self._joined(k)[a:b]

    def last_time(self) -> float | None:
        return float(self._time[-1][-1]) if self._time else None

    def close(self) -> None:
        pass


class HDF5Store:
    """Chunks appended to an HDF5 file (h5py), which stays open for reading after the run."""

    def __init__(self, path: str | Path, labels: list[str], shapes: list[tuple], chunk_rows: int,
                 attrs: dict[str, Any] | None = None):
        import h5py
        self.path = Path(path)
        self.labels, self.shapes = labels, shapes
        self.rows = 0
        # no chunk cache: every write is one whole chunk (below), and HDF5's cache would otherwise keep the
        # written chunks in memory (measured: all of a 10^6 x 100 run, 800 MB)
        self._file = h5py.File(self.path, "w", rdcc_nbytes=0)
        self._dead = False            # a write failed and the file was abandoned: never touch it again
        self._file.attrs["labels"] = list(labels)
        for k, v in (attrs or {}).items():
            self._file.attrs[k] = v
        self.chunk_rows = rows = max(1, chunk_rows)
        self._sets = [self._file.create_dataset("time", shape=(0,), maxshape=(None,), dtype="f8", chunks=(rows,))]
        for lab, shape in zip(labels, shapes):
            shape = tuple(shape)
            self._sets.append(self._file.create_dataset(lab, shape=(0,) + shape, maxshape=(None,) + shape,
                                                        dtype="f8", chunks=(rows,) + shape))
        self._pending = [np.zeros((rows,) + tuple(ds.shape[1:])) for ds in self._sets]   # the next whole chunk
        self._filled = 0
        self._written = 0
        self._last: float | None = None

    @classmethod
    def open(cls, path: str | Path) -> "HDF5Store":
        """A finished run's signals.h5, opened read-only."""
        import h5py
        self = cls.__new__(cls)
        self.path = Path(path)
        self._file = h5py.File(self.path, "r")
        self._dead = False
        self.labels = [str(x) for x in self._file.attrs["labels"]]
        self._sets = [self._file["time"]] + [self._file[lab] for lab in self.labels]
        self.shapes = [tuple(ds.shape[1:]) for ds in self._sets[1:]]
        self.rows = len(self._sets[0])
        self._last = float(self._sets[0][-1]) if self.rows else None
        self._filled = 0
        return self

    def append(self, t: np.ndarray, arrays: list[np.ndarray]) -> None:
        """Add rows; they reach the file a whole chunk at a time (aligned to the datasets' chunks)."""
        n = len(t)
        if not n:
            return
        data = [t] + list(arrays)
        done = 0
        while done < n:
            take = min(n - done, self.chunk_rows - self._filled)
            for buf, d in zip(self._pending, data):
                buf[self._filled:self._filled + take] = d[done:done + take]
            self._filled += take
            done += take
            if self._filled == self.chunk_rows:
                self._write_pending()
        self.rows += n
        self._last = float(t[-1])

    def _write_pending(self) -> None:
        if not self._filled:
            return
        a, b = self._written, self._written + self._filled
        try:
            for ds, buf in zip(self._sets, self._pending):
                ds.resize(b, axis=0)
                ds[a:b] = buf[:self._filled]
        except OSError as exc:
            self._broken(exc)
        self._written, self._filled = b, 0

    def _broken(self, exc: OSError) -> None:
        """A write failed (a full disk, most often): close the file at once, saying nothing more (HDF5 would
        otherwise try again, and fail noisily, when the file is collected), and stop the run."""
        why = "no space left on the device" if "errno = 28" in str(exc) or exc.errno == 28 else \
            " ".join(str(exc).split())[:200]
        self._filled = 0
        self._close_quietly()
        raise OutputError(f"{self.path.name} cannot be written ({why}): the run stopped", time=self._last)

    def _close_quietly(self) -> None:
        self._dead = True
        try:
            self._file.close()
        except Exception:  # noqa: BLE001 - the file is abandoned: what it says on closing changes nothing
            pass

    def _readable(self) -> None:
        if self._dead:
            raise OutputError(f"{self.path.name} could not be written: its signals are lost")
        if self._file.mode != "r" and getattr(self, "_filled", 0):
            self._write_pending()

    def time(self) -> np.ndarray:
        self._readable()
        return self._sets[0][:]

    def signal(self, k: int) -> np.ndarray:
        self._readable()
        return self._sets[k + 1][:]

    def read(self, a: int, b: int) -> tuple[np.ndarray, list[np.ndarray]]:
        self._readable()
        return self._sets[0][a:b], [ds[a:b] for ds in self._sets[1:]]

    def read_one(self, k: int, a: int, b: int) -> np.ndarray:
        """Rows a:b of signal k (-1: time)."""
        self._readable()
        return self._sets[k + 1][a:b]

    def last_time(self) -> float | None:
        return self._last

    def flush(self) -> None:
        """Write the rows still waiting for a whole chunk, and flush the file (the run has ended)."""
        if not self._dead and self._file.mode != "r":
            self._write_pending()
            try:
                self._file.flush()
            except OSError as exc:
                self._broken(exc)

    def close(self) -> None:
        if not self._dead and self._file.id.valid:
            try:
                self.flush()
            except OutputError:
                return
            self._file.close()


def write_hdf5(res, path: Path) -> Path:
    """``signals.h5`` of a run whose signals are not already in one (kept in memory), a chunk at a time."""
    store = HDF5Store(path, res.labels, res.shapes, res.chunk_rows)
    try:
        for t, arrays in res.chunks():
            store.append(t, arrays)
    finally:
        store.close()
    return path
