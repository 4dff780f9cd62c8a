"""Running a study's runs on Dask distributed: an embedded LocalCluster, a cluster by address, or this process.

Runs are grouped into tasks (``study_worker.run_batch``) whose size adapts to the measured run time: the first
tasks hold a run or two; later ones hold about ``target_task_s`` of work (at most ``max_batch`` runs), and near
the end they shrink so that no worker is left idle while another finishes a long task. About two tasks per
worker thread are in flight at any time, so the scheduler is never idle and an interrupted study has little
work to lose. A worker that dies takes its tasks with it; Dask runs them again elsewhere, and a task that keeps
killing workers (Dask's KilledWorker) is split: its runs are made again alone, one suspect at a time, and a run
that kills its worker each time it runs alone is recorded as an error. A run that comes back interrupted
(Ctrl-C in this process, or its worker stopping) is not done: the study stops (here) or makes it again (there).

Security: the local cluster's scheduler, nanny and workers listen on 127.0.0.1 with TLS only, with a key and
self-signed certificate made for this study in memory (distributed's ``Security.temporary``): another local
user can neither connect nor submit code. Their HTTP servers serve nothing unless the dashboard is asked for
(``dashboard=True``: 127.0.0.1 only). A scheduler by address needs its security (``load_security``: the TLS
certificate, key and CA files) and a ``tls://`` address; a plain ``tcp://`` one is refused.
"""
from __future__ import annotations

import contextlib
import logging
import math
import os
import signal
import threading
import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from quadflow.blocks.core.errors import QuadflowError

from .study_worker import run_batch, warm_up

Item = tuple[int, str, dict]          # (run_id, diagram, overrides)
MAX_ALONE = 2                         # a run whose task dies this many times when it runs alone is an error


def cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def plan_workers(requested: int | None, runs: int, notices: list[str]) -> int:
    """Worker processes for a local study: the request (default one per core), never more than the cores or
    the runs to make."""
    n_cores = cores()
    want = requested or n_cores
    if requested is not None and requested < 1:
        raise QuadflowError(f"--workers: expected a whole number >= 1, got {requested}")
    n = max(1, min(want, n_cores, runs))
    if requested and n < requested:
        limit = "runs to make" if runs < min(requested, n_cores) else "cores"
        notices.append(f"--workers {requested}: using {n} (no more worker processes than the {n} {limit})")
    return n


#: what starting the local Dask cluster costs (TLS key, scheduler, a nanny and a worker process per core that
#: import quadflow): about 3-5 s on a laptop; a study whose runs together take less than about
#: DASK_WORTH_S runs in this process instead, where it pays nothing of it
DASK_START_S = 4.0
DASK_WORTH_S = 15.0
PROBE_RUNS = 2                        # runs made in this process to measure the run time before choosing
UNMEASURED = "the run time is not measured yet"


@dataclass
class Choice:
    """Where a study's runs execute: ``kind`` 'serial' (this process, one run after the other), 'local' (a
    local Dask cluster of ``workers`` processes) or 'remote' (the --scheduler's cluster); ``reason`` says why,
    in the words of the line the study prints."""

    kind: str
    workers: int
    reason: str

    def line(self) -> str:
        where = {"serial": "in this process", "local": f"a local Dask cluster of {self.workers} worker process"
                 f"{'es' if self.workers != 1 else ''}",
                 "remote": "the Dask cluster at --scheduler"}[self.kind]
        return f"executor: {where} ({self.reason})"


EXECUTORS = ("auto", "serial", "dask")


def choose_executor(runs: int, run_s: float | None, *, scheduler: str | None = None, workers: int | None = None,
                    executor: str = "auto", n_cores: int | None = None, notices: list[str] | None = None) -> Choice:
    """The executor for ``runs`` runs of about ``run_s`` seconds each (None: not measured yet).

    ``--scheduler`` is its cluster; ``executor`` 'serial' or 'dask' (a local cluster) is taken as given, and
    so is ``--workers`` (1: this process; more: a local cluster of that many). Otherwise (``auto``) the size
    decides: one core or one run, or runs that take less than DASK_WORTH_S in all, run in this process (a
    cluster would cost more to start than it saves); more work goes to a local cluster of one worker per
    core (at most one per run)."""
    n_cores = n_cores or cores()
    notices = [] if notices is None else notices
    if executor not in EXECUTORS:
        raise QuadflowError(f"--executor: expected one of {', '.join(EXECUTORS)}, got {executor!r}")
    if scheduler:
        return Choice("remote", 0, "--scheduler")
    if workers is not None and workers < 1:
        raise QuadflowError(f"--workers: expected a whole number >= 1, got {workers}")
    if executor == "serial":
        return Choice("serial", 1, "--executor serial")
    if executor == "dask":
        return Choice("local", plan_workers(workers, runs, notices), "--executor dask")
    if workers == 1:
        return Choice("serial", 1, "--workers 1")
    if workers is not None:
        n = plan_workers(workers, runs, notices)
        return Choice("local" if n > 1 else "serial", n, f"--workers {workers}")
    if runs <= 1:
        return Choice("serial", 1, f"{runs} run to make")
    if n_cores <= 1:
        return Choice("serial", 1, "one core: a cluster could not run more at once")
    if run_s is None:
        return Choice("serial", 1, UNMEASURED)
    if runs * run_s < DASK_WORTH_S:
        return Choice("serial", 1, small_reason(runs, run_s))
    return Choice("local", max(1, min(n_cores, runs)), f"{sizes(runs, run_s)}: more than this process would "
                                                       f"make quickly")


def sizes(runs: int, run_s: float) -> str:
    return f"{runs} runs of about {_seconds(run_s)}, {_seconds(runs * run_s)} in all"


def small_reason(runs: int, run_s: float) -> str:
    return (f"{sizes(runs, run_s)}: too little work to gain from a Dask cluster, whose start-up takes about "
            f"{DASK_START_S:g} s")


def _seconds(s: float) -> str:
    return f"{s * 1000:.3g} ms" if s < 1 else f"{s:.3g} s" if s < 100 else f"{s:.0f} s"


@dataclass
class Progress:
    total: int
    done: int = 0
    failed: int = 0
    started: float = field(default_factory=time.monotonic)

    @property
    def rate_per_min(self) -> float:
        dt = time.monotonic() - self.started
        return 60.0 * self.done / dt if dt > 0 else 0.0


class Batcher:
    """Task sizes from the measured time per run."""

    def __init__(self, slots: int, target_task_s: float = 2.0, max_batch: int = 256, fixed: int | None = None):
        self.slots = max(1, slots)
        self.target = target_task_s
        self.max_batch = max_batch
        self.fixed = fixed
        self.per_run: float | None = None

    def observe(self, rows: list[dict]) -> None:
        times = [r.get("wall_s", 0.0) for r in rows]
        if times:
            t = sum(times) / len(times)
            self.per_run = t if self.per_run is None else 0.7 * self.per_run + 0.3 * t

    def size(self, remaining: int) -> int:
        if self.fixed:
            return self.fixed
        if self.per_run is None:
            return 1
        by_time = max(1, min(self.max_batch, int(self.target / max(self.per_run, 1e-6))))
        tail = max(1, math.ceil(remaining / (2 * self.slots)))
        return min(by_time, tail)


class Executor:
    """Where the runs execute. ``kind``: 'local' (a LocalCluster started here), 'remote' (a scheduler by address)
    or 'serial' (this process, one run after the other: a single worker needs no cluster). A remote scheduler
    needs ``security`` (see load_security); ``dashboard`` serves a local cluster's dashboard on 127.0.0.1."""

    def __init__(self, scheduler: str | None = None, workers: int = 1, connect_timeout: float = 30.0, *,
                 security: Any = None, dashboard: bool = False):
        self.scheduler = scheduler
        self.workers = workers
        self.security = remote_security(scheduler, security) if scheduler else None
        self.want_dashboard = dashboard
        self.local = False          # a local cluster even of one worker (--executor dask)
        self.client = None
        self.cluster = None
        self.connect_timeout = connect_timeout
        self._slots, self._slots_at = 1, -math.inf
        self._dashboard: str | None | bool = False      # not asked yet

    @property
    def kind(self) -> str:
        return "remote" if self.scheduler else ("local" if self.workers > 1 or self.local else "serial")

    # ------------------------------------------------------------------------------------------- life
    def __enter__(self) -> "Executor":
        if self.kind == "serial":
            return self
        from distributed import Client
        if self.kind == "local":
            import dask
            from distributed import LocalCluster
            from distributed.security import Security
            self.security = Security.temporary()       # this study's own key and certificate, in memory
            closed = {} if self.want_dashboard and _has_bokeh() else {
                "distributed.scheduler.http.routes": [], "distributed.worker.http.routes": []}
            with _workers_ignore_ctrl_c(), dask.config.set(closed):
                self.cluster = LocalCluster(n_workers=self.workers, threads_per_worker=1, processes=True,
                                            protocol="tls://", host="127.0.0.1", security=self.security,
                                            dashboard_address="127.0.0.1:0" if not closed else None,
                                            worker_dashboard_address=None, silence_logs=logging.CRITICAL)
            self.client = Client(self.cluster, security=self.security)
        else:
            try:
                self.client = Client(self.scheduler, timeout=self.connect_timeout, security=self.security)
            except (OSError, TimeoutError, ValueError, TypeError) as exc:
                raise QuadflowError(f"--scheduler {self.scheduler}: cannot connect ({exc})") from None
            try:
                self.client.wait_for_workers(1, timeout=self.connect_timeout)
            except TimeoutError:
                self.close()
                raise QuadflowError(f"--scheduler {self.scheduler}: no worker joined within "
                                    f"{self.connect_timeout:g} s") from None
        try:
            self.client.run(warm_up)
        except Exception as exc:  # noqa: BLE001 - a worker without quadflow, or one that cannot import it
            self.close()
            raise QuadflowError(f"a Dask worker cannot load quadflow ({type(exc).__name__}: {exc}); every worker "
                                f"needs quadflow installed and the diagram files at the same paths") from None
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        if self.client is not None:
            self.client.close()
            self.client = None
        if self.cluster is not None:
            self.cluster.close()
            self.cluster = None

    def describe(self) -> dict[str, Any]:
        if self.client is None:
            return {"kind": "serial", "workers": 1, "threads": 1}
        info = self.client.scheduler_info()
        threads = sum(w.get("nthreads", 1) for w in info.get("workers", {}).values())
        return {"kind": self.kind, "scheduler": info.get("address"), "workers": len(info.get("workers", {})),
                "threads": threads, "dashboard": self.dashboard(),
                "security": "TLS, a certificate made for this study" if self.kind == "local" else "TLS"}

    def dashboard(self) -> str | None:
        """The Dask dashboard's address, when one answers (it needs bokeh on the scheduler's side)."""
        if self._dashboard is not False:
            return self._dashboard
        self._dashboard = None
        if self.kind == "local" and not self.want_dashboard:
            return None
        if self.client is not None and "dashboard" in self.client.scheduler_info().get("services", {}):
            import urllib.request
            try:
                with urllib.request.urlopen(self.client.dashboard_link, timeout=2) as reply:
                    self._dashboard = self.client.dashboard_link if reply.status == 200 else None
            except OSError:
                pass
        return self._dashboard

    def slots(self) -> int:
        """Worker threads in the cluster (asked of the scheduler at most once a second: workers come and go)."""
        if self.client is None:
            return 1
        now = time.monotonic()
        if now - self._slots_at > 1.0:
            self._slots = max(1, sum(self.client.nthreads().values()))
            self._slots_at = now
        return self._slots

    # ------------------------------------------------------------------------------------------- running
    def run(self, items: list[Item], job: dict, on_rows: Callable[[list[dict]], None], batcher: Batcher) -> None:
        """Run every item; ``on_rows`` gets each task's rows as they finish. KeyboardInterrupt propagates after
        the tasks in flight are cancelled."""
        if self.client is None:
            for item in items:
                rows = run_batch([item], job)
                batcher.observe(rows)
                on_rows(rows)
                if any(r.get("status") == "interrupted" for r in rows):
                    raise KeyboardInterrupt        # Ctrl-C (or SIGTERM) landed in the run: it is not done
            return
        from distributed import as_completed
        queue: deque[Item] = deque(items)
        suspects: deque[Item] = deque()        # runs of tasks that did not return, made again alone
        attempts: dict[int, int] = {}          # run id -> times it was in a task that did not return
        interrupted: dict[int, int] = {}       # run id -> times its worker returned it interrupted
        futures: dict[Any, list[Item]] = {}
        done = as_completed()

        def submit(batch: list[Item]) -> None:
            fut = self.client.submit(run_batch, batch, job, pure=False, retries=0)
            futures[fut] = batch
            done.add(fut)

        def fill() -> None:
            if suspects and not any(len(b) == 1 and b[0][0] in attempts for b in futures.values()):
                submit([suspects.popleft()])    # one suspect at a time: it cannot take another down with it
            want = 2 * self.slots()
            while queue and len(futures) < want:
                n = batcher.size(len(queue))
                submit([queue.popleft() for _ in range(min(n, len(queue)))])

        try:
            fill()
            for fut in done:
                batch = futures.pop(fut)
                try:
                    rows = fut.result()
                except Exception as exc:  # noqa: BLE001 - its workers died (KilledWorker), or it was lost
                    on_rows(self._lost(exc, batch, attempts, suspects))
                else:
                    batcher.observe(rows)
                    on_rows(self._redo_interrupted(rows, batch, interrupted, queue))
                fut.release()
                fill()
        except BaseException:
            for fut in list(futures):
                fut.cancel()
            raise

    def _redo_interrupted(self, rows: list[dict], batch: list[Item], attempts: dict[int, int],
                          queue: deque) -> list[dict]:
        """Rows of runs that their worker interrupted (it was being stopped) are not results: those runs go back
        to the queue (after MAX_ALONE + 1 such returns, an error row)."""
        items = {item[0]: item for item in batch}
        out = []
        for r in rows:
            if r.get("status") != "interrupted":
                out.append(r)
                continue
            rid = r["run_id"]
            attempts[rid] = attempts.get(rid, 0) + 1
            if attempts[rid] > MAX_ALONE:
                out.append({**r, "status": "error", "error": f"the run was interrupted on its worker "
                                                             f"{attempts[rid]} times ({r.get('error', '')})"})
            else:
                queue.appendleft(items[rid])
        return out

    def _lost(self, exc: Exception, batch: list[Item], attempts: dict[int, int], suspects: deque) -> list[dict]:
        """A task that did not return (Dask already ran it again after each worker death, up to its
        allowed-failures): its runs are made again one at a time, alone; a run whose task did not return
        ``MAX_ALONE`` times when alone is an error row (it kills its worker), and the study goes on."""
        reason = f"{type(exc).__name__}: {exc}"
        rows = []
        for item in batch:
            rid = item[0]
            alone = len(batch) == 1 and rid in attempts
            attempts[rid] = attempts.get(rid, 0) + (1 if alone else 0)
            if attempts[rid] >= MAX_ALONE:
                rows.append({"run_id": rid, "status": "error", "worker": "", "wall_s": 0.0,
                             "error": f"the run's worker did not return it, {MAX_ALONE} times when run alone "
                                      f"({reason})"})
            else:
                suspects.append(item)
        return rows


# ----------------------------------------------------------------------------------------------- security
SECURITY_KEYS = ("tls_ca_file", "tls_client_cert", "tls_client_key")


def remote_security(address: str, security: Any):
    """The distributed Security to reach the scheduler at ``address``: ``security`` (a file, see
    load_security, or a Security with TLS); refused without one, or for an address that is not tls://."""
    from distributed.security import Security
    scheme = address.split("://", 1)[0] if "://" in address else "tcp"
    if security is None:
        raise QuadflowError(f"--scheduler {address}: needs the cluster's security (--security FILE: its TLS "
                            f"certificate, key and CA, see docs/studies.md); without TLS any user who can reach "
                            f"the scheduler could run code as you")
    if scheme != "tls":
        raise QuadflowError(f"--scheduler {address}: a '{scheme}://' address is not encrypted; give the "
                            f"scheduler's tls:// address (start it with --protocol tls and its certificate)")
    if isinstance(security, Security):
        if not (security.require_encryption and security.tls_client_cert and security.tls_ca_file):
            raise QuadflowError("security: a Security with require_encryption, tls_ca_file and tls_client_cert "
                                "is needed")
        return security
    return load_security(security)


def load_security(path: str | Path):
    """A security file as a distributed Security with TLS required. The file is YAML, either
    ``{tls_ca_file: ca.pem, tls_client_cert: cert.pem, tls_client_key: key.pem}`` or a Dask configuration
    (``distributed: {comm: {tls: {ca-file: ..., client: {cert: ..., key: ...}}}}``); relative paths are
    relative to the file. The key must be readable by its owner only."""
    from distributed.security import Security

    from ..model.yamlio import YMap, load_yaml_file
    path = Path(path).resolve()
    file = str(path)
    doc = load_yaml_file(path)
    if not isinstance(doc, YMap):
        raise QuadflowError("a security file is a YAML mapping of tls_ca_file, tls_client_cert, tls_client_key",
                            file=file, line=1)
    node: Any = doc
    if "distributed" in doc:
        for key in ("distributed", "comm", "tls"):
            node = node.get(key) if isinstance(node, YMap) else None
        client = node.get("client") if isinstance(node, YMap) else None
        values = {"tls_ca_file": node.get("ca-file") if isinstance(node, YMap) else None,
                  "tls_client_cert": client.get("cert") if isinstance(client, YMap) else None,
                  "tls_client_key": client.get("key") if isinstance(client, YMap) else None}
    else:
        unknown = [k for k in doc if k not in SECURITY_KEYS]
        if unknown:
            raise QuadflowError(f"unknown key '{unknown[0]}' (expected {', '.join(SECURITY_KEYS)})", file=file,
                                line=doc.key_line(unknown[0]))
        values = {k: doc.get(k) for k in SECURITY_KEYS}
    files = {}
    for key, value in values.items():
        if key == "tls_client_key" and value is None:
            continue                        # the key may be in the certificate's file
        if not isinstance(value, str) or not value.strip():
            raise QuadflowError(f"{key}: expected the path of a PEM file", file=file, line=doc.line)
        p = (path.parent / value).resolve()
        if not p.is_file():
            raise QuadflowError(f"{key}: {p} not found", file=file, line=doc.line)
        files[key] = str(p)
    key_file = Path(files.get("tls_client_key") or files["tls_client_cert"])
    mode = key_file.stat().st_mode & 0o777
    if mode & 0o077:
        raise QuadflowError(f"{key_file}: the private key is readable by other users (mode {mode:04o}); "
                            f"chmod 600 it", file=file)
    return Security(require_encryption=True, **files)


def write_security(folder: str | Path) -> Path:
    """Make a key and a self-signed certificate for a cluster (cert.pem, key.pem; mode 600 in a folder of mode
    700) and the security file that names them (security.yaml, returned): the scheduler and workers are
    started with ``--tls-ca-file cert.pem --tls-cert cert.pem --tls-key key.pem``, the study with
    ``--security security.yaml``."""
    from distributed.security import Security
    folder = Path(folder)
    folder.mkdir(mode=0o700, parents=True, exist_ok=True)
    os.chmod(folder, 0o700)
    sec = Security.temporary()
    for name, text in (("cert.pem", sec.tls_client_cert), ("key.pem", sec.tls_client_key)):
        fd = os.open(folder / name, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | os.O_NOFOLLOW, 0o600)
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.chmod(folder / name, 0o600)
    out = folder / "security.yaml"
    out.write_text("tls_ca_file: cert.pem\ntls_client_cert: cert.pem\ntls_client_key: key.pem\n")
    return out


@contextlib.contextmanager
def _workers_ignore_ctrl_c():
    """Worker processes started in here inherit an ignored SIGINT: a terminal's Ctrl-C reaches the whole process
    group, and it is this process that must handle it (keep what is finished, then stop the cluster), not the
    workers dying midway with tracebacks of their own."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _has_bokeh() -> bool:
    try:
        import bokeh  # noqa: F401
        return True
    except ImportError:
        return False
