"""Where tasks run: worker processes on this machine (``local``) or Ray tasks (``ray``).

Both take the same :mod:`scenekit.sweep.tasks` objects and report the same events:
:class:`Started`, :class:`Retried` (a worker died mid-task; the task runs again, up to
``max_retries`` times) and :class:`Finished` (the task's :class:`TaskReport`). A task that
raises is not retried: its error is deterministic and comes back as data.

* ``local``: ``jobs`` spawned processes, each with ``threads`` Dr.Jit threads, warmed up
  (Sionna imported) before the clock starts; a task is only dispatched while the declared
  memory of the running ones fits in :data:`LOCAL_MEMORY_FRACTION` of the machine.
* ``ray``: each task is a Ray task with ``num_cpus = threads`` and ``memory`` = its declared
  memory, so Ray packs them onto nodes; ``address`` joins a running cluster (``auto``),
  otherwise a local runtime with ``jobs`` CPUs starts (and stops with the sweep). A process
  that already called ``ray.init`` is used as it is.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import socket
import subprocess
import sys
import time
from collections import deque
from dataclasses import dataclass, field
from multiprocessing.connection import Connection, wait
from typing import Any

from scenekit.errors import BackendError, ConfigError
from scenekit.rt.shards import machine_memory_bytes
from scenekit.sweep.tasks import Task, TaskReport, execute, warm_up

__all__ = [
    "EXECUTORS",
    "Event",
    "Executor",
    "Finished",
    "LocalExecutor",
    "RayExecutor",
    "Retried",
    "Started",
    "make_executor",
]

EXECUTORS = ("local", "ray")
LOCAL_MEMORY_FRACTION = 0.8
"""Share of the machine's memory the local executor lets running tasks declare."""
RAY_OBJECT_STORE_BYTES = 200 * 2**20
"""Object store of a local Ray runtime [B]: tasks pass paths and small dicts only."""
START_TIMEOUT_S = 600.0


@dataclass(frozen=True)
class Started:
    """``task`` began (attempt ``attempt``) on ``worker`` (``host:pid``; empty if unknown)."""

    task: Task
    attempt: int
    worker: str = ""
    pid: int | None = None


@dataclass(frozen=True)
class Retried:
    """``task``'s worker died (``reason``); attempt ``attempt`` is queued."""

    task: Task
    attempt: int
    reason: str


@dataclass(frozen=True)
class Finished:
    """``task`` ended after ``attempts`` attempts with ``report``."""

    task: Task
    report: TaskReport
    attempts: int


Event = Started | Retried | Finished


class Executor:
    """What the sweep driver needs of an executor."""

    kind = "?"
    startup_s = 0.0
    started = False
    threads = 1

    def start(self) -> None:
        """Start workers (and warm them up); ``startup_s`` says how long it took [s]."""
        raise NotImplementedError

    def can_submit(self, task: Task) -> bool:
        """Whether ``task`` may be submitted now (free worker, memory)."""
        raise NotImplementedError

    def submit(self, task: Task) -> list[Event]:
        """Hand ``task`` over; may report events at once."""
        raise NotImplementedError

    def poll(self, timeout: float) -> list[Event]:
        """Events since the last call, waiting up to ``timeout`` [s] for the first."""
        raise NotImplementedError

    def busy(self) -> int:
        """Tasks submitted and not finished (retries included)."""
        raise NotImplementedError

    def close(self) -> None:
        """Stop the workers (running tasks are abandoned); ``start`` may be called again."""
        raise NotImplementedError

    def describe(self) -> dict[str, Any]:
        """Kind, workers, threads, address, start-up time, for the summary."""
        raise NotImplementedError


def thread_env(threads: int) -> dict[str, str]:
    """Environment that holds a worker's OpenMP/BLAS pools to its CPUs (as Ray does for a
    task's ``num_cpus``): idle BLAS threads spinning on a shared core slow the solver."""
    n = str(threads)
    return {"OMP_NUM_THREADS": n, "OPENBLAS_NUM_THREADS": n, "MKL_NUM_THREADS": n}


def _die_with_parent() -> None:
    """Linux: this process gets SIGKILL when the driver dies (best effort)."""
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG


def _worker_main(conn: Connection, threads: int) -> None:
    """A local worker: warm up, then run tasks from ``conn`` until told to stop."""
    _die_with_parent()
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the driver's to handle
    try:
        name = warm_up(threads)
    except Exception as exc:
        conn.send(("failed", str(exc).splitlines()[0] if str(exc) else type(exc).__name__))
        return
    conn.send(("ready", name))
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):
            return
        if msg is None:
            return
        key, task = msg
        conn.send(("started", key))
        report = execute(task)
        try:
            conn.send(("done", key, report))
        except (BrokenPipeError, OSError):
            return


@dataclass
class _Slot:
    proc: Any
    conn: Connection
    ready: bool = False
    name: str = ""
    task: Task | None = None
    attempt: int = 0


@dataclass
class LocalExecutor(Executor):
    """``jobs`` worker processes on this machine (see the module docstring)."""

    jobs: int
    threads: int = 1
    max_retries: int = 3
    memory_bytes: int = 0
    kind = "local"
    _slots: list[_Slot] = field(default_factory=list)
    _retry: deque[tuple[Task, int]] = field(default_factory=deque)
    _closing: bool = False

    def __post_init__(self) -> None:
        if self.memory_bytes <= 0:
            self.memory_bytes = int(LOCAL_MEMORY_FRACTION * machine_memory_bytes())

    def _spawn(self) -> _Slot:
        """A worker process (``python -m scenekit.sweep.worker``) on one end of a socket
        pair: no re-import of the caller's main module, so plain scripts work."""
        mine, theirs = socket.socketpair()
        proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "scenekit.sweep.worker",
                str(theirs.fileno()),
                str(self.threads),
            ],
            pass_fds=(theirs.fileno(),),
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,  # the console is the driver's (progress bar)
            env={**os.environ, **thread_env(self.threads)},
        )
        theirs.close()
        slot = _Slot(proc, Connection(mine.detach()))
        self._slots.append(slot)
        return slot

    def start(self) -> None:
        t0 = time.perf_counter()
        for _ in range(self.jobs):
            self._spawn()
        deadline = time.monotonic() + START_TIMEOUT_S
        while not all(s.ready for s in self._slots):
            if time.monotonic() > deadline:
                self.close()
                raise BackendError("local workers did not start in time")
            self.poll(1.0)
        self.startup_s = time.perf_counter() - t0
        self.started = True

    def _in_use(self) -> int:
        return sum(s.task.memory_bytes for s in self._slots if s.task is not None)

    def _idle(self) -> list[_Slot]:
        return [s for s in self._slots if s.ready and s.task is None]

    def _fits(self, task: Task) -> bool:
        running = any(s.task is not None for s in self._slots)
        return not running or self._in_use() + task.memory_bytes <= self.memory_bytes

    def can_submit(self, task: Task) -> bool:
        return not self._retry and len(self._idle()) > 0 and self._fits(task)

    def _dispatch(self, slot: _Slot, task: Task, attempt: int) -> None:
        slot.task, slot.attempt = task, attempt
        slot.conn.send((task.key, task))

    def submit(self, task: Task) -> list[Event]:
        idle = self._idle()
        if not idle:
            self._retry.append((task, 1))
            return []
        self._dispatch(idle[0], task, 1)
        return []

    def _died(self, slot: _Slot) -> list[Event]:
        try:
            code = slot.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:  # its socket closed, but it lingers
            slot.proc.kill()
            code = slot.proc.wait()
        self._slots.remove(slot)
        with contextlib.suppress(OSError):
            slot.conn.close()
        if self._closing:
            return []
        if not slot.ready:
            raise BackendError(f"a local worker exited while starting (exit code {code})")
        why = f"signal {-code}" if code is not None and code < 0 else f"exit code {code}"
        reason = f"worker {slot.name} died ({why})"
        events: list[Event] = []
        task = slot.task
        if task is not None:
            if slot.attempt <= self.max_retries:
                self._retry.append((task, slot.attempt + 1))
                events.append(Retried(task, slot.attempt + 1, reason))
            else:
                report = TaskReport(
                    False, {}, f"{reason} on each of {slot.attempt} attempts", worker=slot.name
                )
                events.append(Finished(task, report, slot.attempt))
        self._spawn()
        return events

    def poll(self, timeout: float) -> list[Event]:
        events: list[Event] = []
        ready = set(wait([s.conn for s in self._slots], timeout=timeout))
        for slot in list(self._slots):
            if slot.conn not in ready:
                continue
            dead = False
            try:
                while slot.conn.poll():
                    events += self._message(slot, slot.conn.recv())
            except (EOFError, OSError):
                dead = True
            if dead:
                events += self._died(slot)
        while self._retry and self._idle():
            task, attempt = self._retry.popleft()
            self._dispatch(self._idle()[0], task, attempt)
        return events

    def _message(self, slot: _Slot, msg: tuple[Any, ...]) -> list[Event]:
        if msg[0] == "ready":
            slot.ready, slot.name = True, str(msg[1])
        elif msg[0] == "failed":
            raise BackendError(f"a local worker could not start: {msg[1]}")
        elif msg[0] == "started" and slot.task is not None:
            return [Started(slot.task, slot.attempt, slot.name, slot.proc.pid)]
        elif msg[0] == "done" and slot.task is not None:
            task, slot.task = slot.task, None
            return [Finished(task, msg[2], slot.attempt)]
        return []

    def busy(self) -> int:
        return len(self._retry) + sum(1 for s in self._slots if s.task is not None)

    def close(self) -> None:
        self._closing = True
        for slot in self._slots:
            with contextlib.suppress(OSError, BrokenPipeError):
                if slot.task is None:
                    slot.conn.send(None)
        for slot in self._slots:
            if slot.task is not None:
                slot.proc.kill()
        deadline = time.monotonic() + 5
        for slot in self._slots:
            try:
                slot.proc.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                slot.proc.kill()
                slot.proc.wait()
            with contextlib.suppress(OSError):
                slot.conn.close()
        self._slots.clear()
        self._retry.clear()
        self._closing = self.started = False

    def describe(self) -> dict[str, Any]:
        return {
            "kind": "local",
            "jobs": self.jobs,
            "threads_per_job": self.threads,
            "memory_gib": round(self.memory_bytes / 2**30, 2),
            "startup_s": round(self.startup_s, 3),
        }


def import_ray() -> Any:
    """The ``ray`` module, or a one-line :class:`ConfigError` saying how to install it."""
    try:
        import ray
    except ImportError:
        raise ConfigError(
            "the ray executor needs Ray, which is not installed",
            hint="pip install 'scenekit[ray]' (or use --executor local)",
        ) from None
    return ray


@dataclass
class RayExecutor(Executor):
    """Ray tasks (see the module docstring)."""

    jobs: int
    threads: int = 1
    max_retries: int = 3
    address: str | None = None
    kind = "ray"
    _ray: Any = None
    _fn: Any = None
    _refs: dict[Any, tuple[Task, int]] = field(default_factory=dict)
    _owns_runtime: bool = False
    _slots: int = 1
    _max_node_memory: float = 0.0
    _info: dict[str, Any] = field(default_factory=dict)

    def start(self) -> None:
        ray = import_ray()
        self._ray = ray
        t0 = time.perf_counter()
        if not ray.is_initialized():
            common: dict[str, Any] = {"log_to_driver": False, "logging_level": "warning"}
            if self.address:
                _check_reachable(self.address)
            try:
                if self.address:
                    ray.init(address=self.address, **common)
                else:
                    ray.init(
                        num_cpus=self.jobs,
                        include_dashboard=False,
                        object_store_memory=RAY_OBJECT_STORE_BYTES,
                        **common,
                    )
            except ConnectionError as exc:
                raise BackendError(
                    f"cannot join the Ray cluster at {self.address}: {exc}".splitlines()[0],
                    hint="start one with `ray start --head`, or leave out --address",
                ) from None
            self._owns_runtime = True
        self._fn = ray.remote(execute)
        res = ray.cluster_resources()
        cpus = float(res.get("CPU", 1.0))
        self._slots = max(1, int(cpus // max(self.threads, 1)))
        self._max_node_memory = max(
            (
                float(n.get("Resources", {}).get("memory", 0.0))
                for n in ray.nodes()
                if n.get("Alive")
            ),
            default=0.0,
        )
        warm = ray.remote(warm_up)
        names = ray.get(
            [warm.options(num_cpus=self.threads).remote(self.threads) for _ in range(self._slots)]
        )
        self.startup_s = time.perf_counter() - t0
        self.started = True
        self._info = {
            "cpus": cpus,
            "nodes": sum(1 for n in ray.nodes() if n.get("Alive")),
            "workers_warmed": len(set(names)),
            "ray_version": ray.__version__,
        }

    def can_submit(self, task: Task) -> bool:
        return len(self._refs) < 2 * self._slots

    def _submit(self, task: Task, attempt: int) -> None:
        opts = {
            "name": task.label,
            "num_cpus": task.num_cpus,
            "memory": max(1, int(task.memory_bytes)),
            "max_retries": 0,  # worker deaths are retried here, counted per task
            "retry_exceptions": False,
        }
        ref = self._fn.options(**opts).remote(task)
        self._refs[ref] = (task, attempt)

    def submit(self, task: Task) -> list[Event]:
        if self._max_node_memory and task.memory_bytes > self._max_node_memory:
            gib = task.memory_bytes / 2**30
            report = TaskReport(
                False,
                {},
                f"{task.label} declares {gib:.2f} GiB; the largest Ray node offers "
                f"{self._max_node_memory / 2**30:.2f} GiB (set output.memory_budget_gib lower)",
            )
            return [Finished(task, report, 0)]
        self._submit(task, 1)
        return [Started(task, 1)]

    def poll(self, timeout: float) -> list[Event]:
        ray = self._ray
        if not self._refs:
            time.sleep(min(timeout, 0.05))
            return []
        refs = list(self._refs)
        ready, _ = ray.wait(refs, num_returns=1, timeout=timeout)
        if ready:
            ready, _ = ray.wait(refs, num_returns=len(refs), timeout=0)
        events: list[Event] = []
        for ref in ready:
            task, attempt = self._refs.pop(ref)
            try:
                events.append(Finished(task, ray.get(ref), attempt))
            except ray.exceptions.TaskCancelledError:
                events.append(Finished(task, TaskReport(False, {}, "cancelled"), attempt))
            except ray.exceptions.RayTaskError as exc:  # execute() returns errors; a bug
                first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
                events.append(Finished(task, TaskReport(False, {}, first, str(exc)), attempt))
            except ray.exceptions.RayError as exc:  # the worker or node died
                reason = f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"
                if attempt <= self.max_retries:
                    self._submit(task, attempt + 1)
                    events.append(Retried(task, attempt + 1, reason))
                else:
                    report = TaskReport(False, {}, f"{reason} on each of {attempt} attempts")
                    events.append(Finished(task, report, attempt))
        return events

    def busy(self) -> int:
        return len(self._refs)

    def close(self) -> None:
        ray = self._ray
        if ray is None:
            return
        for ref in list(self._refs):
            with contextlib.suppress(Exception):
                ray.cancel(ref, force=True)
        self._refs.clear()
        if self._owns_runtime:
            ray.shutdown()
            self._owns_runtime = False
        self.started = False

    def describe(self) -> dict[str, Any]:
        return {
            "kind": "ray",
            "address": self.address or ("local runtime" if self._owns_runtime else "existing"),
            "jobs": self._slots,
            "threads_per_job": self.threads,
            "startup_s": round(self.startup_s, 3),
            **self._info,
        }


def _check_reachable(address: str) -> None:
    """A one-line :class:`BackendError` now, rather than ``ray.init`` retrying for minutes,
    when no Ray cluster answers at ``address`` (``auto``: the one ``ray start`` recorded)."""
    if address.startswith("ray://"):
        return  # Ray Client: ray.init reports it
    try:
        from ray._private.services import canonicalize_bootstrap_address

        resolved = canonicalize_bootstrap_address(address)
    except Exception:  # a Ray without this helper, or a malformed address: ray.init says
        return
    hint = "start one with `ray start --head`, or leave out --address for a local runtime"
    if resolved is None:
        raise BackendError(f"no running Ray cluster found for --address {address}", hint=hint)
    host, _, port = str(resolved).rpartition(":")
    try:
        socket.create_connection((host, int(port)), timeout=5).close()
    except (OSError, ValueError) as exc:
        why = getattr(exc, "strerror", None) or str(exc) or type(exc).__name__
        raise BackendError(f"no Ray cluster answers at {resolved}: {why}", hint=hint) from None


def default_jobs() -> int:
    """CPUs this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def make_executor(
    kind: str,
    *,
    jobs: int | None = None,
    threads: int = 1,
    max_retries: int = 3,
    address: str | None = None,
) -> Executor:
    """An executor by name; :class:`ConfigError` for an unknown one, or for Ray missing."""
    import difflib

    if kind not in EXECUTORS:
        close = difflib.get_close_matches(kind, EXECUTORS, n=1)
        hint = f"did you mean {close[0]}?" if close else f"use one of {', '.join(EXECUTORS)}"
        raise ConfigError(f"unknown executor {kind!r}", hint=hint)
    if jobs is not None and jobs < 1:
        raise ConfigError(f"--jobs must be >= 1 (got {jobs})")
    if threads < 1:
        raise ConfigError(f"--threads must be >= 1 (got {threads})")
    if max_retries < 0:
        raise ConfigError(f"--max-retries must be >= 0 (got {max_retries})")
    n = jobs if jobs is not None else max(1, default_jobs() // threads)
    if kind == "local":
        if address:
            raise ConfigError("--address is for the ray executor", hint="add --executor ray")
        return LocalExecutor(n, threads, max_retries)
    import_ray()
    return RayExecutor(n, threads, max_retries, address)
