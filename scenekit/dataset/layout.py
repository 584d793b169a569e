"""The run-dir layout ``scenekit simulate`` writes and every reader reads (one home for names)."""

from __future__ import annotations

__all__ = ["CHANNELS", "IMAGES_DIR", "MANIFEST", "SHARD_DIR", "shard_name"]

CHANNELS = "channels.h5"
"""The run's root HDF5 file: attributes, codebook, scene metadata, radio maps."""
MANIFEST = "manifest.csv"
"""One row per sample (written last: a run without it is incomplete)."""
SHARD_DIR = "shards"
"""Per-shard HDF5 files with the per-path arrays."""
IMAGES_DIR = "images"


def shard_name(k: int) -> str:
    """Relative POSIX path of shard ``k``."""
    return f"{SHARD_DIR}/samples-{k:05d}.h5"
