"""scenekit.dataset: HDF5 + manifest writers, the run reader, plots and video (no Sionna).

``scenekit.dataset.open(RUN_DIR)`` opens a run written by ``scenekit simulate``.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from scenekit.dataset.reader import Dataset

__all__ = ["open"]


def open(run_dir: Path | str, *, verify: bool = False) -> Dataset:
    """Open a run directory (manifest rows, samples, radio maps); ``verify`` checks sha256."""
    from scenekit.dataset.reader import open_run

    return open_run(run_dir, verify=verify)
