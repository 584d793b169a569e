"""The sweep driver: scenes and placements first, then every cell as prepare -> shards ->
finish tasks on one executor, then the summary and (last) ``sweep_manifest.csv``.

The driver does no ray tracing: it plans (configs, scene hashes, shard splits and their
memory from :mod:`scenekit.rt.shards`), hands tasks to the executor, and records what came
back. A task that fails fails its cell only; a worker that dies is retried by the executor.
With ``resume`` every complete cell (manifest written, same ``run.json``) is kept, and a
cell's shards already written are kept by its prepare task.
"""

from __future__ import annotations

import csv
import heapq
import io
import itertools
import json
import shutil
import time
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from scenekit._version import __version__
from scenekit.atomic import check_resumable, write_text_atomic
from scenekit.errors import OutputExistsError, ScenekitError
from scenekit.rt.config import SimulationConfig
from scenekit.rt.shards import BASE_BYTES, GIB, shard_memory_bytes
from scenekit.sweep.executors import Event, Executor, Finished, Retried, Started, make_executor
from scenekit.sweep.layout import (
    PLACEMENTS_CSV,
    SWEEP_JSON,
    SWEEP_MANIFEST,
    SWEEP_SUMMARY,
    cell_dir,
    cell_id,
)
from scenekit.sweep.placements import Placement, write_placements_csv
from scenekit.sweep.spec import SweepSpec, load_sweep, parse_sweep
from scenekit.sweep.tasks import (
    CellRef,
    FinishTask,
    PrepareTask,
    SceneTask,
    ShardTask,
    Task,
    run_stats,
)

__all__ = [
    "MANIFEST_COLUMNS",
    "CellFailure",
    "SweepProgress",
    "SweepResult",
    "run_sweep",
]

SCHEMA_VERSION = 1
MANIFEST_COLUMNS = (
    "schema_version",
    "cell",
    "scene",
    "config",
    "placement",
    "tx_x_m",
    "tx_y_m",
    "tx_z_m",
    "run_dir",
    "receivers",
    "samples",
    "shards",
    "manifest_sha256",
    "manifest_bytes",
    "run_bytes",
)
"""``sweep_manifest.csv`` columns: one row per complete cell, sorted by cell (no timings,
so the same sweep gives the same bytes on any executor)."""
PRIORITY = {"finish": 0, "shard": 1, "prepare": 2, "scene": 3}
"""Finish started cells before opening new ones."""
SCENE_TASK_BYTES = {"scene": BASE_BYTES, "osm": GIB, "bundle": 4 * GIB}
"""Declared memory of building and placing a scene [B]."""

Progress = Callable[["SweepProgress"], None]


@dataclass(frozen=True)
class SweepProgress:
    """The whole sweep after one event (``event``: start, started, retry, shard, cell,
    failed, done), with a one-line ``message`` for the notable ones; rates in receivers/s,
    times in s (``eta_s`` None until a shard finished)."""

    event: str
    message: str
    cells_total: int
    cells_done: int
    cells_failed: int
    shards_total: int
    shards_done: int
    receivers_total: int
    receivers_done: int
    receivers_per_s: float
    eta_s: float | None
    elapsed_s: float
    retries: int
    task: str = ""
    pid: int | None = None


@dataclass(frozen=True)
class CellFailure:
    """A cell (or ``<scene>/*`` for a scene) that failed, at which task, and why."""

    cell: str
    task: str
    error: str
    attempts: int
    traceback: str = ""


@dataclass(frozen=True)
class SweepResult:
    """What a sweep produced: where, counts, times [s] and rate [receivers/s], failures."""

    out: Path
    manifest: Path
    summary: Path
    cells_total: int
    cells_complete: int
    cells_reused: int
    cells_failed: int
    shards_computed: int
    shards_reused: int
    retries: int
    receivers_computed: int
    receivers_per_s: float
    startup_s: float
    seconds: float
    failures: tuple[CellFailure, ...]


@dataclass
class _Cell:
    ref: CellRef
    scene: str
    config: str
    placement: Placement
    plan: Any = None
    state: str = "new"  # new, reused, running, done, failed
    remaining: set[int] = field(default_factory=set)
    shards_reused: int = 0
    rx_left: int = 0
    stats: dict[str, Any] = field(default_factory=dict)


def _check_out(out: Path, ident: dict[str, Any], resume: bool, overwrite: bool) -> bool:
    """Whether ``out`` may be used (raises :class:`OutputExistsError` if not); True when it
    holds a sweep to replace. Writes nothing."""
    marker = out / SWEEP_JSON
    if out.exists() and not out.is_dir():
        raise OutputExistsError(f"{out} exists and is not a folder", hint="choose another -o")
    if not (out.is_dir() and any(out.iterdir())):
        return False
    if not marker.is_file():
        raise OutputExistsError(
            f"{out} is not empty and is not a scenekit sweep (no {SWEEP_JSON})",
            hint="choose another -o",
        )
    if resume:
        check_resumable(
            out,
            marker,
            ident,
            hint="rerun with the same sweep file and configs, or use --overwrite",
        )
        return False
    if overwrite:
        return True
    raise OutputExistsError(
        f"{out} already exists", hint="pass --resume to continue it or --overwrite"
    )


def _open_out(out: Path, doc: dict[str, Any], replace: bool) -> None:
    """Empty ``out`` if ``replace``; drop the old summary and manifest; write ``sweep.json``."""
    if replace:
        shutil.rmtree(out)
    out.mkdir(parents=True, exist_ok=True)
    for name in (SWEEP_MANIFEST, SWEEP_SUMMARY):  # the commit records go first
        (out / name).unlink(missing_ok=True)
    write_text_atomic(out / SWEEP_JSON, json.dumps(doc, indent=2, sort_keys=True) + "\n")


def _with_tx(cfg: SimulationConfig, pos: tuple[float, float, float]) -> SimulationConfig:
    tx = cfg.transmitters[0].model_copy(update={"position_m": pos})
    return cfg.model_copy(update={"transmitters": [tx]})


class _Sweep:
    """One sweep's state while it runs."""

    def __init__(
        self,
        spec: SweepSpec,
        out: Path,
        ex: Executor,
        configs: dict[str, SimulationConfig],
        threads: int,
        progress: Progress | None,
    ) -> None:
        self.spec, self.out, self.ex, self.configs = spec, out, ex, configs
        self.threads = threads
        self.emit = progress
        self.queue: list[tuple[int, int, Task]] = []
        self.seq = itertools.count()
        self.cells: dict[str, _Cell] = {}
        self.scenes: dict[str, dict[str, Any]] = {}
        self.failures: list[CellFailure] = []
        self.retries = 0
        self.t0 = time.perf_counter()
        self.t_compute: float | None = None
        self.task_s: dict[str, float] = {k: 0.0 for k in PRIORITY}
        self.rx_todo = 0
        self.rx_done = 0
        self.shards_total = 0
        self.shards_done = 0
        self.shards_computed = 0
        self.timeline: list[dict[str, Any]] = []
        self.mine: set[int] = set()

    # -- progress ----------------------------------------------------------------------

    def snapshot(
        self, event: str, message: str = "", task: str = "", pid: int | None = None
    ) -> SweepProgress:
        """The sweep now; the rate counts computed receivers since the cells started."""
        now = time.perf_counter()
        busy = now - self.t_compute if self.t_compute is not None else 0.0
        rate = self.rx_done / busy if busy > 0 and self.rx_done else 0.0
        eta = (self.rx_todo - self.rx_done) / rate if rate > 0 else None
        states = [c.state for c in self.cells.values()]
        return SweepProgress(
            event=event,
            message=message,
            cells_total=len(states),
            cells_done=sum(s in ("done", "reused") for s in states),
            cells_failed=sum(s == "failed" for s in states),
            shards_total=self.shards_total,
            shards_done=self.shards_done,
            receivers_total=self.rx_todo,
            receivers_done=self.rx_done,
            receivers_per_s=rate,
            eta_s=eta,
            elapsed_s=now - self.t0,
            retries=self.retries,
            task=task,
            pid=pid,
        )

    def report(self, event: str, message: str = "", task: str = "", pid: int | None = None) -> None:
        """Send a snapshot to the progress callback, if any."""
        if self.emit is not None:
            self.emit(self.snapshot(event, message, task, pid))

    # -- the task loop -----------------------------------------------------------------

    def push(self, task: Task) -> None:
        """Queue ``task`` (finishes first, then shards, then new cells)."""
        heapq.heappush(self.queue, (PRIORITY[task.kind], next(self.seq), task))

    def _live(self, task: Task) -> bool:
        if isinstance(task, SceneTask):
            return True
        return self.cells[task.cell.cell].state == "running"

    def _submit(self, task: Task) -> None:
        self.mine.add(id(task))
        self.on(self.ex.submit(task))

    def pump(self) -> None:
        """Run queued tasks (and those they queue) until none is left."""
        while self.queue or self.ex.busy():
            while self.queue and self.ex.can_submit(self.queue[0][2]):
                _, _, task = heapq.heappop(self.queue)
                if self._live(task):
                    self._submit(task)
            self.on(self.ex.poll(0.25))

    def on(self, events: list[Event]) -> None:
        """Handle executor events (of this sweep's tasks: an executor the caller keeps may
        still report tasks of an interrupted earlier sweep)."""
        for ev in events:
            if id(ev.task) not in self.mine:
                continue
            if isinstance(ev, Started):
                self.report("started", "", ev.task.label, ev.pid)
            elif isinstance(ev, Retried):
                self.retries += 1
                self.report(
                    "retry",
                    f"retrying {ev.task.label} (attempt {ev.attempt}): {ev.reason}",
                    ev.task.label,
                )
            else:
                self.finished(ev)

    def fail(self, cell: _Cell, ev: Finished) -> None:
        """Record ``cell`` as failed at ``ev``'s task; its queued tasks are dropped."""
        cell.state = "failed"
        r = ev.report
        self.failures.append(
            CellFailure(cell.ref.cell, ev.task.label, r.error, ev.attempts, r.traceback)
        )
        self.rx_todo -= cell.rx_left
        cell.rx_left = 0
        self.report(
            "failed", f"cell {cell.ref.cell} failed at {ev.task.label}: {r.error}", ev.task.label
        )

    def finished(self, ev: Finished) -> None:
        """A task ended: queue what follows it in its cell, or record the cell."""
        task, r = ev.task, ev.report
        self.task_s[task.kind] += r.seconds
        if isinstance(task, SceneTask):
            if r.ok:
                self.scenes[task.entry.name] = r.value
            else:
                self.failures.append(
                    CellFailure(
                        f"{task.entry.name}/*", task.label, r.error, ev.attempts, r.traceback
                    )
                )
                self.report("failed", f"scene {task.entry.name} failed: {r.error}", task.label)
            return
        cell = self.cells[task.cell.cell]
        if cell.state != "running":
            return
        if not r.ok:
            self.fail(cell, ev)
            return
        plan = cell.plan
        if isinstance(task, PrepareTask):
            todo = [int(k) for k in r.value["todo"]]
            cell.remaining = set(todo)
            cell.shards_reused = plan.n_shards - len(todo)
            self.shards_done += cell.shards_reused
            reused_rx = sum(
                len(plan.shard_index(k)) for k in range(plan.n_shards) if k not in cell.remaining
            )
            self.rx_todo -= reused_rx
            cell.rx_left -= reused_rx
            mesh = plan.mesh_bytes()
            for k in todo:
                n = len(plan.shard_index(k))
                mem = shard_memory_bytes(plan.cfg, n, mesh)
                self.push(ShardTask(cell.ref, k, plan.n_shards, n, mem, self.threads))
            if not todo:
                self.push(FinishTask(cell.ref, task.memory_bytes, self.threads))
        elif isinstance(task, ShardTask):
            cell.remaining.discard(task.shard)
            self.shards_done += 1
            self.shards_computed += 1
            self.rx_done += task.receivers
            cell.rx_left -= task.receivers
            self.report("shard", "", task.label)
            if not cell.remaining:
                mem = shard_memory_bytes(plan.cfg, 0, plan.mesh_bytes())
                self.push(FinishTask(cell.ref, mem, self.threads))
        else:
            cell.state, cell.stats = "done", dict(r.value)
            self.timeline.append(
                {
                    "elapsed_s": round(time.perf_counter() - self.t0, 3),
                    "cells_done": sum(c.state in ("done", "reused") for c in self.cells.values()),
                    "receivers_done": self.rx_done,
                }
            )
            self.report("cell", f"cell {cell.ref.cell} done", task.label)

    # -- phases ------------------------------------------------------------------------

    def run_scenes(self) -> None:
        """Build every scene and place the transmitters; write ``placements.csv``."""
        first = next(iter(self.configs.values()))
        used = {(scene, entry) for scene, entry, _ in self.triples()}
        for scene in self.spec.scenes:
            # in a list sweep a scene only places what its cells use
            placements = tuple(p for p in self.spec.placements if (scene.name, p.name) in used)
            if not placements:
                continue
            self.push(
                SceneTask(
                    scene,
                    placements,
                    self.spec.seed,
                    self.out,
                    first,
                    SCENE_TASK_BYTES[scene.kind],
                    self.threads,
                )
            )
        self.pump()
        rows = [
            (scene, p)
            for scene in sorted(self.scenes)
            for entry in self.spec.placements
            for p in self.scenes[scene]["placements"].get(entry.name, [])
        ]
        write_placements_csv(self.out / PLACEMENTS_CSV, rows)

    def triples(self) -> list[tuple[str, str, str]]:
        """(scene, placement entry, config) names to cross."""
        if self.spec.mode == "list":
            return [(c.scene, c.placement, c.config) for c in self.spec.cells]
        return [
            (s.name, p.name, c.name)
            for s in self.spec.scenes
            for p in self.spec.placements
            for c in self.spec.configs
        ]

    def plan_cells(self, resume: bool) -> None:
        """Plan every cell (no Sionna); keep complete ones on resume, queue the others."""
        from scenekit.rt.sim_scene import resolve_scene
        from scenekit.rt.simulate import plan_run, run_complete

        sources: dict[str, Any] = {}
        for scene, entry, config in self.triples():
            if scene not in self.scenes:
                continue  # the scene failed (recorded)
            path = Path(self.scenes[scene]["scene"])
            for pl in self.scenes[scene]["placements"][entry]:
                if pl.dropped:
                    continue
                cid = cell_id(scene, config, pl.name)
                cfg = _with_tx(self.configs[config], pl.position_m)
                cell = _Cell(CellRef(cid, path, cfg, cell_dir(self.out, cid)), scene, config, pl)
                self.cells[cid] = cell
                try:
                    if scene not in sources:
                        sources[scene] = resolve_scene(path)
                    cell.plan = plan_run(path, cfg, source=sources[scene])
                except ScenekitError as exc:
                    cell.state = "failed"
                    self.failures.append(CellFailure(cid, "plan", exc.one_line(), 1))
                    continue
                self.shards_total += cell.plan.n_shards
                if resume and run_complete(cell.plan, cell.ref.run_dir):
                    cell.state = "reused"
                    cell.shards_reused = cell.plan.n_shards
                    self.shards_done += cell.plan.n_shards
                    cell.stats = run_stats(cell.ref.run_dir)
                    continue
                cell.state = "running"
                cell.rx_left = len(cell.plan.rx)
                self.rx_todo += cell.rx_left
                mem = shard_memory_bytes(cfg, 0, cell.plan.mesh_bytes())
                self.push(PrepareTask(cell.ref, mem, self.threads))

    def run_cells(self) -> None:
        """Run every queued cell to its manifest (or its failure)."""
        self.t_compute = time.perf_counter()
        self.report("start", f"{len(self.cells)} cells, {self.shards_total} shards")
        self.pump()
        self.report("done")

    # -- outputs -----------------------------------------------------------------------

    def manifest_rows(self) -> list[dict[str, Any]]:
        """One row per complete cell, sorted by cell."""
        rows = []
        for cid in sorted(self.cells):
            c = self.cells[cid]
            if c.state not in ("done", "reused"):
                continue
            x, y, z = c.placement.position_m
            rows.append(
                {
                    "schema_version": SCHEMA_VERSION,
                    "cell": cid,
                    "scene": c.scene,
                    "config": c.config,
                    "placement": c.placement.name,
                    "tx_x_m": x,
                    "tx_y_m": y,
                    "tx_z_m": z,
                    "run_dir": c.ref.run_dir.relative_to(self.out).as_posix(),
                    "receivers": len(c.plan.rx),
                    "samples": c.stats["samples"],
                    "shards": c.stats["shards"],
                    "manifest_sha256": c.stats["manifest_sha256"],
                    "manifest_bytes": c.stats["manifest_bytes"],
                    "run_bytes": c.stats["run_bytes"],
                }
            )
        return rows

    def summary(self, rows: list[dict[str, Any]], wall_s: float) -> dict[str, Any]:
        """``sweep_summary.json``: counts, sizes [B], timings [s], progress, failures."""
        cells = list(self.cells.values())
        compute_s = time.perf_counter() - self.t_compute if self.t_compute else 0.0
        last = self.snapshot("done")
        dropped = [
            {"scene": s, "placement": p.name, "position_m": list(p.position_m), "why": p.dropped}
            for s, v in sorted(self.scenes.items())
            for ps in v["placements"].values()
            for p in ps
            if p.dropped
        ]
        total_bytes = sum(int(r["run_bytes"]) for r in rows)
        return {
            "schema_version": SCHEMA_VERSION,
            "scenekit_version": __version__,
            "executor": self.ex.describe(),
            "cells": {
                "total": len(cells),
                "complete": len(rows),
                "computed": sum(c.state == "done" for c in cells),
                "reused": sum(c.state == "reused" for c in cells),
                "failed": sum(c.state == "failed" for c in cells),
            },
            "scenes": {
                "total": len(self.spec.scenes),
                "failed": len(self.spec.scenes) - len(self.scenes),
            },
            "placements": {
                "total": sum(
                    len(ps) for v in self.scenes.values() for ps in v["placements"].values()
                ),
                "dropped": dropped,
            },
            "shards": {
                "total": self.shards_total,
                "computed": self.shards_computed,
                "reused": sum(c.shards_reused for c in cells),
                "retries": self.retries,
            },
            "receivers": {
                "total": sum(len(c.plan.rx) for c in cells if c.plan is not None),
                "computed": self.rx_done,
            },
            "samples": sum(int(r["samples"]) for r in rows),
            "bytes": {
                "total": total_bytes,
                "per_cell_mean": total_bytes / len(rows) if rows else 0.0,
            },
            "timings_s": {
                "wall": round(wall_s, 3),
                "startup": round(self.ex.startup_s, 3),
                "compute": round(compute_s, 3),
                "tasks": {k: round(v, 3) for k, v in self.task_s.items()},
            },
            "throughput": {
                "receivers_per_s": round(self.rx_done / compute_s, 3) if compute_s > 0 else 0.0,
                "cells_per_s": round(sum(c.state == "done" for c in cells) / compute_s, 4)
                if compute_s > 0
                else 0.0,
            },
            "progress": {
                k: v
                for k, v in asdict(last).items()
                if k not in ("event", "message", "task", "pid")
            },
            "timeline": self.timeline,
            "failures": [asdict(f) for f in self.failures],
        }


def _write_manifest(path: Path, rows: list[dict[str, Any]]) -> None:
    """``sweep_manifest.csv`` (atomic; floats as in the run manifests)."""
    buf = io.StringIO(newline="")
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(MANIFEST_COLUMNS)
    for r in rows:
        w.writerow(
            [
                repr(round(v, 9)) if isinstance(v, float) else str(v)
                for v in (r[c] for c in MANIFEST_COLUMNS)
            ]
        )
    write_text_atomic(path, buf.getvalue())


def run_sweep(
    spec: SweepSpec | Mapping[str, Any] | Path | str,
    out: Path | str,
    *,
    executor: str | Executor = "local",
    jobs: int | None = None,
    threads: int = 1,
    address: str | None = None,
    resume: bool = False,
    overwrite: bool = False,
    max_retries: int = 3,
    progress: Progress | None = None,
) -> SweepResult:
    """Run the sweep ``spec`` (``SWEEP.toml``, a mapping with its keys, or a :class:`SweepSpec`)
    into ``out``: one run dir per scene x placement x config, ``sweep_summary.json`` and,
    last, ``sweep_manifest.csv``. This is ``scenekit.sweep(...)`` (see :mod:`scenekit.sweep`).

    ``executor`` is ``"local"`` (``jobs`` processes, default one per CPU) or ``"ray"``
    (``address`` joins a cluster, e.g. ``"auto"``; else a local runtime with ``jobs`` CPUs),
    or an :class:`~scenekit.sweep.executors.Executor` the caller made (``make_executor``)
    and keeps: it is started if needed and left running, so several sweeps share warm
    workers (``jobs``, ``threads``, ``address``, ``max_retries`` are then the executor's).
    Each job runs ``threads`` Dr.Jit threads. A worker that dies mid-task is retried up to
    ``max_retries`` times; a failing cell is recorded and the others go on. ``resume`` keeps
    every complete cell and shard of an earlier run into ``out``; ``overwrite`` replaces
    it. ``progress`` gets a :class:`SweepProgress` after each event.
    Raises :class:`~scenekit.errors.ScenekitError` subclasses for bad input.
    """
    t0 = time.perf_counter()
    if isinstance(spec, SweepSpec):
        sweep = spec.resolved(Path.cwd())
    elif isinstance(spec, Mapping):
        sweep = parse_sweep(dict(spec), Path.cwd())
    else:
        sweep = load_sweep(spec)
    configs = sweep.load_configs()
    owned = not isinstance(executor, Executor)
    ex = (
        make_executor(
            executor, jobs=jobs, threads=threads, max_retries=max_retries, address=address
        )
        if isinstance(executor, str)
        else executor
    )
    out = Path(out).resolve()  # workers (other nodes, Ray's folders) need absolute paths
    ident = {
        "schema_version": SCHEMA_VERSION,
        "spec_sha256": sweep.sha256(),
        "config_sha256": {k: v.sha256() for k, v in sorted(configs.items())},
        "scenekit_version": __version__,
    }
    replace = _check_out(out, ident, resume, overwrite)
    state = _Sweep(sweep, out, ex, configs, ex.threads, progress)
    try:
        if not ex.started:  # before anything is written: a missing cluster writes nothing
            ex.start()
        _open_out(out, {**ident, "spec": json.loads(sweep.to_json())}, replace)
        state.run_scenes()
        state.plan_cells(resume)
        state.run_cells()
    finally:
        if owned:
            ex.close()
    rows = state.manifest_rows()
    summary = state.summary(rows, time.perf_counter() - t0)
    write_text_atomic(out / SWEEP_SUMMARY, json.dumps(summary, indent=2) + "\n")
    _write_manifest(out / SWEEP_MANIFEST, rows)
    tp = summary["throughput"]["receivers_per_s"]
    return SweepResult(
        out=out,
        manifest=out / SWEEP_MANIFEST,
        summary=out / SWEEP_SUMMARY,
        cells_total=summary["cells"]["total"],
        cells_complete=summary["cells"]["complete"],
        cells_reused=summary["cells"]["reused"],
        cells_failed=summary["cells"]["failed"],
        shards_computed=state.shards_computed,
        shards_reused=summary["shards"]["reused"],
        retries=state.retries,
        receivers_computed=state.rx_done,
        receivers_per_s=float(tp),
        startup_s=ex.startup_s,
        seconds=time.perf_counter() - t0,
        failures=tuple(state.failures),
    )
