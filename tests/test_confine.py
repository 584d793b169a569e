"""Paths written inside files stay inside their folder: scan bundles, scene dirs (issue 15)."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np
import pytest

from scenekit.confine import confined
from scenekit.scan.bundle import BundleError, read_bundle, read_cloud

SAMPLE = Path(__file__).resolve().parents[1] / "samples" / "sim_office_bundle"


def test_confined(tmp_path: Path) -> None:
    (tmp_path / "root" / "a").mkdir(parents=True)
    (tmp_path / "secret").write_text("x")
    os.symlink(tmp_path / "secret", tmp_path / "root" / "a" / "link")
    root = tmp_path / "root"
    assert confined(root, "a/file.ply") == (root / "a" / "file.ply").resolve()
    assert confined(root, "a/../a/file.ply") is not None
    for bad in ("../secret", "/etc/passwd", "a/link", "a\\..\\..\\secret"):
        assert confined(root, bad) is None, bad


def test_bundle_scan_linked_outside_is_refused(tmp_path: Path) -> None:
    bundle = tmp_path / "bundle"
    shutil.copytree(SAMPLE, bundle)
    b = read_bundle(bundle)
    first = bundle / b.scans[0].file
    moved = tmp_path / "elsewhere.npz"
    first.rename(moved)
    os.symlink(moved, first)
    with pytest.raises(BundleError, match="leads outside the bundle"):
        read_bundle(bundle).scan(0)


def test_npz_bomb_is_refused_before_inflating(tmp_path: Path) -> None:
    path = tmp_path / "bomb.npz"
    np.savez_compressed(path, points=np.zeros((4_000_000, 3), np.float32))  # 48 MB of zeros
    assert path.stat().st_size < 1_000_000
    with pytest.raises(BundleError, match="would inflate to 46 MiB"):
        read_cloud(path)
