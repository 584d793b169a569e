"""Small generated bundles and one reconstruction, shared by the scan tests (seconds each)."""

from __future__ import annotations

from pathlib import Path

import pytest

from scenekit.scan.reconstruct import ReconstructResult, reconstruct
from scenekit.scan.simulate import SimConfig, simulate_bundle

REPO = Path(__file__).resolve().parents[2]
SMALL = SimConfig(rooms=1, scan_rate_hz=1.0, beams=32, azimuth_steps=180, seed=3)


def real_data_dir() -> Path | None:
    """``/work/shared/data/real`` or ``../shared/data/real`` next to the repo (None if absent)."""
    for cand in (REPO.parent / "shared" / "data" / "real", Path("/work/shared/data/real")):
        if cand.is_dir():
            return cand
    return None


@pytest.fixture(scope="session")
def small_bundle(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A one-room tour (about 20 scans of 32 x 180 rays) with ground truth."""
    out = tmp_path_factory.mktemp("bundle") / "one_room"
    simulate_bundle(out, SMALL)
    return out


@pytest.fixture(scope="session")
def small_scene(
    small_bundle: Path, tmp_path_factory: pytest.TempPathFactory
) -> tuple[Path, ReconstructResult]:
    """``reconstruct --report`` of the small bundle."""
    out = tmp_path_factory.mktemp("scene") / "one_room"
    return out, reconstruct(small_bundle, out, report=True)
