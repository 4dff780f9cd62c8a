"""Building a plan (loading, checking, generating code) with Python's cyclic garbage collector paused.

A build allocates millions of long-lived objects for a large diagram (YAML nodes, blocks, wires, source
lines) and almost no cyclic garbage; the collector's full passes over that growing heap made the build grow
faster than linearly (a 100,000-block chain: 26 s with it, 16 s without). Collection resumes, and catches up,
when the outermost build step returns. An error the outermost step raises about a diagram given as text or a
dict shows the line of its YAML it cites (runner/model/yamlio.py's ``show_line``)."""
from __future__ import annotations

import functools
import gc
from typing import Callable, TypeVar

F = TypeVar("F", bound=Callable)


def gc_paused(func: F) -> F:
    """Run ``func`` with the cyclic collector off (nested calls leave it to the outermost)."""
    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        if not gc.isenabled():
            return func(*args, **kwargs)
        gc.disable()
        try:
            return func(*args, **kwargs)
        except Exception as exc:        # an error citing a diagram given in memory shows its line (yamlio)
            from .yamlio import show_line
            show_line(exc)
            raise
        finally:
            gc.enable()
    return wrapper  # type: ignore[return-value]
