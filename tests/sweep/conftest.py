"""The reference sweep (local executor, two jobs) that the other executors must match."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pytest

import scenekit

from .support import block_world, run_hashes


@dataclass(frozen=True)
class Reference:
    """A finished sweep: its sweep file, output dir and the sha256 of what it wrote."""

    spec: Path
    out: Path
    hashes: dict[str, str]


@pytest.fixture(scope="session")
def reference(tmp_path_factory: pytest.TempPathFactory) -> Reference:
    """Three placements x one config on the block scene, two shards a cell, ``jobs=2``."""
    spec = block_world(tmp_path_factory.mktemp("reference"), samples=30_000)
    out = spec.parent / "out"
    result = scenekit.sweep(spec, out, executor="local", jobs=2)
    assert result.cells_complete == 3 and not result.failures, result.failures
    return Reference(spec, out, run_hashes(out))
