"""The sweep dir layout (one home for its names; each cell is a run dir of
:mod:`scenekit.dataset.layout`)::

    sweep.json              what this sweep is (spec, config hashes); written first
    scenes/<name>/          scenes the sweep built (OSM extracts, bundles through `run`)
    placements.csv          every transmitter position, with the dropped ones and why
    runs/<scene>/<config>/<placement>-<i>/   one ordinary run dir per cell
    sweep_summary.json      counts, sizes, timings, progress, failures
    sweep_manifest.csv      one row per complete cell with its manifest's sha256; written last
"""

from __future__ import annotations

from pathlib import Path

__all__ = [
    "PLACEMENTS_CSV",
    "RUNS_DIR",
    "SCENES_DIR",
    "SWEEP_JSON",
    "SWEEP_MANIFEST",
    "SWEEP_SUMMARY",
    "cell_dir",
    "cell_id",
]

SWEEP_JSON = "sweep.json"
SCENES_DIR = "scenes"
PLACEMENTS_CSV = "placements.csv"
RUNS_DIR = "runs"
SWEEP_SUMMARY = "sweep_summary.json"
SWEEP_MANIFEST = "sweep_manifest.csv"


def cell_id(scene: str, config: str, placement: str) -> str:
    """``<scene>/<config>/<placement>``: the cell's name and its path under ``runs/``."""
    return f"{scene}/{config}/{placement}"


def cell_dir(out: Path, cell: str) -> Path:
    """The run dir of ``cell`` in sweep dir ``out``."""
    return out / RUNS_DIR / cell
