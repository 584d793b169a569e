"""Sweeps: many scenes x transmitter placements x simulate configs, one run dir per cell, on
worker processes of this machine or on a Ray cluster (``scenekit sweep``, docs/scale.md).

``scenekit.sweep(...)`` is :func:`sweep`, that is :func:`scenekit.sweep.driver.run_sweep`
(this module is callable, so the package and the facade function share the name)::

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
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from scenekit.sweep.driver import SweepResult
    from scenekit.sweep.driver import run_sweep as sweep

__all__ = ["sweep"]


def __getattr__(name: str) -> Any:
    """``sweep`` is :func:`scenekit.sweep.driver.run_sweep`, imported on first use (so
    ``import scenekit.sweep.spec`` does not load the driver and its executors)."""
    if name == "sweep":
        from scenekit.sweep.driver import run_sweep

        return run_sweep
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


class _CallableModule(types.ModuleType):
    """``scenekit.sweep(...)`` calls :func:`sweep` while ``scenekit.sweep.spec`` etc. stay
    reachable as submodules."""

    def __call__(
        self, spec: Any, out: Path | str, **kwargs: Any
    ) -> SweepResult:  # pragma: no cover - thin
        from scenekit.sweep.driver import run_sweep

        return run_sweep(spec, out, **kwargs)


sys.modules[__name__].__class__ = _CallableModule
