"""Sweeps: many scenes x transmitter placements x simulate configs, one run dir per cell, on
worker processes of this machine or on a Ray cluster (``scenekit sweep``, docs/scale.md).

``scenekit.sweep(...)`` is :func:`sweep` (this module is callable, so the package and the
facade function share the name)::

    import scenekit
    result = scenekit.sweep("sweep.toml", "out/sweep", executor="local", jobs=2)
    print(result.cells_complete, result.receivers_per_s)

Modules: ``spec`` (the sweep file), ``placements`` (explicit, grid, sampled positions),
``scenes`` (OSM and bundle scenes), ``tasks`` (the one task description), ``executors``
(local processes, Ray), ``driver`` (the loop, summary, manifest), ``layout`` (file names).
"""

from __future__ import annotations

import sys
import types
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from scenekit.sweep.driver import SweepProgress, SweepResult
    from scenekit.sweep.executors import Executor
    from scenekit.sweep.spec import SweepSpec

__all__ = ["sweep"]


def sweep(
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
    progress: Callable[[SweepProgress], None] | None = None,
) -> SweepResult:
    """Run the sweep ``spec`` (``SWEEP.toml``, a mapping with its keys, or a ``SweepSpec``)
    into ``out``: one run dir per scene x placement x config, ``sweep_summary.json`` and,
    last, ``sweep_manifest.csv``.

    ``executor`` is ``"local"`` (``jobs`` processes, default one per CPU) or ``"ray"``
    (``address`` joins a cluster, e.g. ``"auto"``; else a local runtime with ``jobs`` CPUs),
    or an executor from ``scenekit.sweep.executors.make_executor`` that the caller keeps
    (its warm workers then serve several sweeps).
    Each job runs ``threads`` Dr.Jit threads. A worker that dies mid-task is retried up to
    ``max_retries`` times; a failing cell is recorded and the others go on. ``resume`` keeps
    every complete cell and shard of an earlier run into ``out``; ``overwrite`` replaces
    it. ``progress`` gets a :class:`~scenekit.sweep.driver.SweepProgress` after each event.
    Raises :class:`~scenekit.errors.ScenekitError` subclasses for bad input.
    """
    from scenekit.sweep.driver import run_sweep

    return run_sweep(
        spec,
        out,
        executor=executor,
        jobs=jobs,
        threads=threads,
        address=address,
        resume=resume,
        overwrite=overwrite,
        max_retries=max_retries,
        progress=progress,
    )


class _CallableModule(types.ModuleType):
    """``scenekit.sweep(...)`` calls :func:`sweep` while ``scenekit.sweep.spec`` etc. stay
    reachable as submodules."""

    def __call__(
        self, spec: Any, out: Path | str, **kwargs: Any
    ) -> SweepResult:  # pragma: no cover - thin
        return sweep(spec, out, **kwargs)


sys.modules[__name__].__class__ = _CallableModule
