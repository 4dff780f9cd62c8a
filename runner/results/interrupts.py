"""Interruptions of a command-line run: SIGTERM is Ctrl-C, and a finished run's results are never dropped.

``with stop_signals():`` makes SIGTERM raise :class:`Terminated` (a KeyboardInterrupt), so that a run stopped by
a service manager, ``timeout`` or ``kill`` keeps what Ctrl-C keeps: the rows logged so far, written as an
``interrupted`` run; a second signal while the run stops is ignored. ``with deferred_signals() as caught:`` holds SIGINT and SIGTERM back while the results are
written and moved into place: a signal then is noted (``caught.signal``), said once, and acted on after the
folder is whole, so a single or double Ctrl-C during the export never loses a finished run nor prints a
traceback. Both restore the handlers they found.
"""
from __future__ import annotations

import signal
import sys
import threading
from contextlib import contextmanager
from typing import Iterator


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where Ctrl-C would raise KeyboardInterrupt."""


class Caught:
    signal: int | None = None


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


@contextmanager
def stop_signals() -> Iterator[None]:
    """The first SIGINT or SIGTERM stops the run (KeyboardInterrupt, Terminated); any further one, while the run
    winds down to its partial results, is said and ignored (a second Ctrl-C never cuts that short)."""
    if not _main_thread():
        yield
        return
    stopping = []

    def on_signal(signum, frame):
        if stopping:
            print(f"\n{signal.Signals(signum).name} received: already stopping, keeping what was logged",
                  file=sys.stderr, flush=True)
            return
        stopping.append(signum)
        if signum == signal.SIGTERM:
            raise Terminated("terminated (SIGTERM)")
        raise KeyboardInterrupt

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)


@contextmanager
def deferred_signals(what: str = "writing the results") -> Iterator[Caught]:
    caught = Caught()
    if not _main_thread():
        yield caught
        return

    def hold(signum, frame):
        if caught.signal is None:
            print(f"\n{signal.Signals(signum).name} received while {what}: finishing them first",
                  file=sys.stderr, flush=True)
        caught.signal = signum

    old = {s: signal.signal(s, hold) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield caught
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def interrupted_message(exc: BaseException) -> str:
    """'interrupted (Ctrl-C)' or 'interrupted (SIGTERM)', for a run's error."""
    return "interrupted (SIGTERM)" if isinstance(exc, Terminated) else "interrupted (Ctrl-C)"


__all__ = ["Terminated", "stop_signals", "deferred_signals", "interrupted_message"]
