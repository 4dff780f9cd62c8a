"""One run of an FMU: the extraction folder, the loaded library, the instance, its log messages, saved states.

``_Instance.extract()`` unpacks the archive into a fresh temporary folder; ``release()`` frees saved states,
terminates and frees the instance, unloads the library and removes the folder (idempotent, never raises).
An ``_Instance`` holds no reference to the block, so a weakref finalizer on the block can release it.
``open_instances()`` lists the instances not yet released (for tests).

Log messages of the FMU (FMI 2 ``logger``, FMI 3 ``logMessage``) are routed to the instance that created
them by a key passed as the component environment; warnings and errors are kept for the next error message.
"""
from __future__ import annotations

import itertools
import shutil
import sys
import tempfile
import threading
from collections import deque
from ctypes import byref
from pathlib import Path
from typing import Any


from .info import MAX_MEMBERS, MAX_UNPACKED_MB, extract_archive

STATUS = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")

# ------------------------------------------------------------------------------------- the FMU's log messages
_SINKS: dict[int, "_Instance"] = {}
_keys = itertools.count(1)
_lock = threading.Lock()


def _log_message(key, status: int, category: bytes | None, message: bytes | None, name: str = "") -> None:
    inst = _SINKS.get(key) if key else None
    text = (message or b"").decode("utf-8", "replace")
    cat = (category or b"").decode("utf-8", "replace")
    label = STATUS[status] if 0 <= status < len(STATUS) else str(status)
    if inst is None:   # an instance quadflow did not create (e.g. fmpy.simulate_fmu): print as fmpy does
        print(f"[{label.upper()}] {text}")
        return
    inst.messages.append((label, cat, text))
    if status >= 1:
        inst.unreported.append(f"{label}: {text}")
    if inst.echo:
        print(f"[FMU {inst.name}] {label} {cat}: {text}", file=sys.stderr)


def _fmi2_logger(env, instance_name, status, category, message):
    _log_message(env, status, category, message)


_FMI2_LOGGER = None   # the ctypes callback, created on first use (fmpy's C proxy formats the varargs)


def fmi2_callbacks(key: int):
    """The fmi2CallbackFunctions of an instance: fmpy's memory functions and a logger routed by ``key``."""
    global _FMI2_LOGGER
    from fmpy import calloc, free
    from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                           fmi2CallbackLoggerTYPE)
    from fmpy.logging import addLoggerProxy
    if _FMI2_LOGGER is None:
        _FMI2_LOGGER = fmi2CallbackLoggerTYPE(_fmi2_logger)
    cb = fmi2CallbackFunctions()
    cb.logger = _FMI2_LOGGER
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    cb.componentEnvironment = key
    addLoggerProxy(byref(cb))   # replaces cb.logger by a C function that formats and calls _FMI2_LOGGER
    return cb


def fmi3_logger(key: int):
    """The FMI 3 logMessage callback of an instance (routed by ``key``)."""
    def log3(env, status, category, message):
        _log_message(key, status, category, message)
    return log3


# ------------------------------------------------------------------------------------------ live instances
_OPEN: dict[int, "_Instance"] = {}


def open_instances() -> list[tuple[str, str]]:
    """(FMU path, extraction folder) of every FMU instance not yet released (empty after clean runs)."""
    return [(str(i.path), str(i.dir)) for i in list(_OPEN.values())]


class FMUStateToken:
    """A saved FMU state (see :meth:`FMU.save_state`)."""

    __slots__ = ("ptr", "owner", "time", "outputs", "next_event", "__weakref__")

    def __init__(self, ptr, owner: int, time: float | None, outputs: Any, next_event: float):
        self.ptr, self.owner, self.time, self.outputs, self.next_event = ptr, owner, time, outputs, next_event

    def __repr__(self) -> str:
        return f"<FMUStateToken t={self.time}>"


class _Instance:
    """Everything one run of an FMU holds: the extraction folder, the loaded library, the instance and saved
    states. Holds no reference to the block, so a weakref finalizer on the block can release it."""

    def __init__(self, path: Path, name: str, echo: bool, limits: tuple[float, int] = (MAX_UNPACKED_MB, MAX_MEMBERS)):
        self.path = path
        self.limits = limits     # (max_unpacked_mb, max_members), checked again before extraction
        self.name = name
        self.echo = echo
        self.dir: Path | None = None
        self.fmu = None          # fmpy's FMU2Slave / FMU2Model / FMU3Slave / FMU3Model
        self.comp = None         # the instance pointer (c_void_p)
        self.callbacks = None    # kept alive while the instance is
        self.level = 0           # worst status seen: >= 3 no terminate, 4 no free
        self.initialized = False
        self.tokens: list[FMUStateToken] = []
        self.messages: deque = deque(maxlen=100)
        self.unreported: list[str] = []
        with _lock:
            self.key = next(_keys)
        _SINKS[self.key] = self
        self.released = False

    def extract(self) -> None:
        self.dir = Path(tempfile.mkdtemp(prefix="quadflow-fmu-"))
        _OPEN[self.key] = self
        extract_archive(self.path, self.dir, *self.limits)     # checked again: the file may have changed since

    def say(self) -> str:
        """The FMU's warnings/errors logged since the last report, as a suffix for an error message."""
        if not self.unreported:
            return ""
        text = "; ".join(self.unreported[-3:])
        self.unreported.clear()
        return f" (FMU log: {text})"

    def release(self) -> None:
        """Free saved states, terminate and free the instance, unload the library, remove the folder. Idempotent;
        never raises."""
        if self.released:
            return
        self.released = True
        fmu, comp = self.fmu, self.comp
        try:
            if fmu is not None and comp is not None and self.level < 4:
                v = "fmi2" if type(fmu).__name__.startswith("FMU2") else "fmi3"
                for tok in self.tokens:
                    if tok.ptr is not None and tok.ptr.value:
                        try:
                            fmu._functions[f"{v}Free{'FMUstate' if v == 'fmi2' else 'FMUState'}"](comp, byref(tok.ptr))
                        except Exception:
                            pass
                        tok.ptr = None
                if self.initialized and self.level < 3:
                    try:
                        fmu._functions[f"{v}Terminate"](comp)
                    except Exception:
                        pass
                try:
                    fmu._functions[f"{v}FreeInstance"](comp)
                except Exception:
                    pass
            if fmu is not None and self.level < 4:
                try:
                    fmu.freeLibrary()
                except Exception:
                    pass
        finally:
            self.tokens.clear()
            self.fmu = self.comp = None
            self.callbacks = None
            if self.dir is not None:
                shutil.rmtree(self.dir, ignore_errors=True)
            _OPEN.pop(self.key, None)
            _SINKS.pop(self.key, None)
