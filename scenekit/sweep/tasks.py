"""The one task description both executors run: small frozen dataclasses, picklable, each
with its memory [B] and CPUs declared, executed by :func:`execute` in a worker process.

A cell (one run dir) becomes a :class:`PrepareTask` (load, check, ``run.json``; returns the
shards still to do), one :class:`ShardTask` per shard (one PathSolver call, one HDF5 file
written atomically) and a :class:`FinishTask` (radio maps, ``channels.h5``, images and,
last, the manifest). A :class:`SceneTask` builds a scene (OSM, bundle) and places the
transmitters in it first. The Sionna work is :mod:`scenekit.rt.simulate`'s, so a cell's
bytes are those of ``scenekit simulate`` whichever process computed which shard.

A worker keeps the last loaded runs (:data:`KEEP_LOADED`), so the shards of a cell that
land on the same worker load its scene once.
"""

from __future__ import annotations

import hashlib
import json
import os
import socket
import time
import traceback
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

from scenekit.errors import ScenekitError
from scenekit.rt.config import SimulationConfig

if TYPE_CHECKING:
    from scenekit.rt.sim_scene import SceneSource
    from scenekit.rt.simulate import LoadedRun
    from scenekit.sweep.spec import SceneEntry

__all__ = [
    "CellRef",
    "FinishTask",
    "PrepareTask",
    "SceneTask",
    "ShardTask",
    "Task",
    "TaskReport",
    "execute",
    "warm_up",
]

KEEP_LOADED = 2
"""Loaded runs a worker keeps (each holds a Sionna scene)."""


@dataclass(frozen=True)
class CellRef:
    """One cell: its id, scene (dir or XML), simulate config (transmitter placed), run dir."""

    cell: str
    scene: Path
    config: SimulationConfig
    run_dir: Path


@dataclass(frozen=True)
class SceneTask:
    """Build scene ``entry`` (if it is built from something) and place the transmitters."""

    kind: ClassVar[str] = "scene"
    entry: SceneEntry
    placements: tuple[Any, ...]
    seed: int
    sweep_dir: Path
    config: SimulationConfig
    memory_bytes: int
    num_cpus: int

    @property
    def key(self) -> str:
        """Unique among the sweep's tasks."""
        return f"scene:{self.entry.name}"

    @property
    def label(self) -> str:
        """Short name (Ray task name, logs)."""
        return f"scene {self.entry.name}"

    def run(self) -> dict[str, Any]:
        """Scene path and the placements by entry name."""
        from scenekit.rt.sim_scene import (
            check_scene_materials,
            devices_inside,
            load_sionna_scene,
        )
        from scenekit.sweep.placements import placement_positions
        from scenekit.sweep.scenes import materialize

        path = materialize(self.entry, self.sweep_dir, self.config.frequency_hz)
        src = _source(path)
        loaded: list[Any] = []

        def inside(points: Any) -> set[int]:
            if not loaded:
                from scenekit.materials.itu import load_itu_table

                check_scene_materials(src.model, load_itu_table(), self.config.frequency_hz)
                loaded.append(load_sionna_scene(src, self.config))
            return {i for i, _ in devices_inside(loaded[0], points)}

        placements = {
            p.name: placement_positions(p, src, self.entry.name, self.seed, inside)
            for p in self.placements
        }
        return {"scene": str(path), "placements": placements}


@dataclass(frozen=True)
class PrepareTask:
    """Load and check a cell, write its ``run.json``; returns the shards still to compute."""

    kind: ClassVar[str] = "prepare"
    cell: CellRef
    memory_bytes: int
    num_cpus: int

    @property
    def key(self) -> str:
        """Unique among the sweep's tasks."""
        return f"prepare:{self.cell.cell}"

    @property
    def label(self) -> str:
        """Short name (Ray task name, logs)."""
        return f"prepare {self.cell.cell}"

    def run(self) -> dict[str, Any]:
        """``{"todo": [shard, ...]}``."""
        from scenekit.rt.simulate import open_run

        loaded = _loaded(self.cell)
        return {"todo": open_run(loaded.plan, self.cell.run_dir, resume=True, overwrite=False)}


@dataclass(frozen=True)
class ShardTask:
    """Compute shard ``shard`` of a cell (one solver call) and write it atomically."""

    kind: ClassVar[str] = "shard"
    cell: CellRef
    shard: int
    n_shards: int
    receivers: int
    memory_bytes: int
    num_cpus: int

    @property
    def key(self) -> str:
        """Unique among the sweep's tasks."""
        return f"shard:{self.cell.cell}:{self.shard}"

    @property
    def label(self) -> str:
        """Short name (Ray task name, logs)."""
        return f"shard {self.cell.cell} {self.shard + 1}/{self.n_shards}"

    def run(self) -> dict[str, Any]:
        """``{"receivers": n, "bytes": size}``."""
        path = _loaded(self.cell).compute_shard(self.cell.run_dir, self.shard)
        return {"receivers": self.receivers, "bytes": path.stat().st_size}


@dataclass(frozen=True)
class FinishTask:
    """Radio maps, ``channels.h5``, images and the manifest of a cell whose shards are done."""

    kind: ClassVar[str] = "finish"
    cell: CellRef
    memory_bytes: int
    num_cpus: int

    @property
    def key(self) -> str:
        """Unique among the sweep's tasks."""
        return f"finish:{self.cell.cell}"

    @property
    def label(self) -> str:
        """Short name (Ray task name, logs)."""
        return f"finish {self.cell.cell}"

    def run(self) -> dict[str, Any]:
        """What the sweep manifest records of the cell (see :func:`run_stats`)."""
        loaded = _loaded(self.cell)
        loaded.finish(self.cell.run_dir)
        return run_stats(self.cell.run_dir)


Task = SceneTask | PrepareTask | ShardTask | FinishTask


def run_stats(run_dir: Path) -> dict[str, Any]:
    """Samples, shards, manifest sha256 and size, and all bytes [B] of a finished run dir."""
    from scenekit.dataset.h5 import file_sha256
    from scenekit.dataset.layout import MANIFEST, SHARD_DIR

    manifest = run_dir / MANIFEST
    with open(manifest, encoding="utf-8") as fh:
        samples = sum(1 for _ in fh) - 1
    files = [p for p in run_dir.rglob("*") if p.is_file()]
    return {
        "samples": samples,
        "shards": len(list((run_dir / SHARD_DIR).glob("*.h5"))),
        "manifest_sha256": file_sha256(manifest),
        "manifest_bytes": manifest.stat().st_size,
        "run_bytes": sum(p.stat().st_size for p in files),
    }


@dataclass(frozen=True)
class TaskReport:
    """How a task ended in its worker: its value, or a one-line error (``traceback`` for
    bugs, empty for user errors), and where and how long it ran [s]."""

    ok: bool
    value: dict[str, Any]
    error: str = ""
    traceback: str = ""
    seconds: float = 0.0
    worker: str = ""


def _worker_name() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


def execute(task: Task) -> TaskReport:
    """Run ``task`` here with its CPUs as Dr.Jit threads; errors come back as data."""
    from scenekit.rt.shards import use_threads

    t0 = time.perf_counter()
    try:
        use_threads(task.num_cpus)
        value = task.run()
    except ScenekitError as exc:
        return TaskReport(False, {}, exc.one_line(), "", time.perf_counter() - t0, _worker_name())
    except Exception as exc:  # a bug: keep the traceback for the summary
        first = f"{type(exc).__name__}: {exc}".splitlines()[0] if str(exc) else type(exc).__name__
        return TaskReport(
            False, {}, first, traceback.format_exc(), time.perf_counter() - t0, _worker_name()
        )
    return TaskReport(True, value, "", "", time.perf_counter() - t0, _worker_name())


def warm_up(threads: int) -> str:
    """Import Sionna RT and set the threads in this worker (start-up, not a task); returns
    the worker's name."""
    from scenekit.rt.backend import import_sionna_rt
    from scenekit.rt.shards import use_threads

    import_sionna_rt()
    use_threads(threads)
    return _worker_name()


# --- worker-side caches ---------------------------------------------------------------------

_SOURCES: dict[str, SceneSource] = {}
_LOADED: OrderedDict[str, LoadedRun] = OrderedDict()


def _source(path: Path) -> SceneSource:
    """The resolved scene at ``path``, hashed once per process."""
    from scenekit.rt.sim_scene import resolve_scene

    key = str(path)
    if key not in _SOURCES:
        _SOURCES[key] = resolve_scene(path)
    return _SOURCES[key]


def _loaded(cell: CellRef) -> LoadedRun:
    """The cell's plan with its scene loaded in Sionna (kept for the cell's next tasks)."""
    from scenekit.rt.simulate import LoadedRun, plan_run

    digest = hashlib.sha256(
        json.dumps([cell.cell, str(cell.scene), cell.config.sha256()]).encode()
    ).hexdigest()
    hit = _LOADED.get(digest)
    if hit is not None:
        _LOADED.move_to_end(digest)
        return hit
    plan = plan_run(cell.scene, cell.config, source=_source(cell.scene))
    loaded = LoadedRun(plan)
    _LOADED[digest] = loaded
    while len(_LOADED) > KEEP_LOADED:
        _LOADED.popitem(last=False)
    return loaded
