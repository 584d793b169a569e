"""``scenekit scan import`` on a KITTI sequence: format detection, bundle written, clear errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from typer.testing import CliRunner

from scenekit.cli.main import app
from scenekit.scan.bundle import read_bundle

runner = CliRunner()


def _kitti(folder: Path, n: int = 3) -> Path:
    (folder / "velodyne").mkdir(parents=True)
    rng = np.random.default_rng(0)
    poses = []
    for i in range(n):
        pts = np.hstack([rng.uniform(-5, 5, (200, 3)), rng.uniform(0, 1, (200, 1))])
        pts.astype("<f4").tofile(folder / "velodyne" / f"{i:06d}.bin")
        pose = np.eye(4)[:3]
        pose[2, 3] = 0.5 * i  # camera z = forward
        poses.append(" ".join(f"{v:.6e}" for v in pose.ravel()))
    (folder / "poses.txt").write_text("\n".join(poses) + "\n", encoding="utf-8")
    return folder


def test_scan_import_kitti_then_errors(tmp_path: Path) -> None:
    seq = _kitti(tmp_path / "00")
    out = tmp_path / "bundle"
    result = runner.invoke(app, ["scan", "import", str(seq), "-o", str(out)])
    assert result.exit_code == 0, result.stderr
    assert "3 scans" in result.stderr
    bundle = read_bundle(out)
    assert len(bundle.scans) == 3
    result = runner.invoke(app, ["scan", "import", str(tmp_path / "nothing.xyz"), "-o", str(out)])
    assert result.exit_code == 2
    assert "cannot tell the format" in result.stderr and len(result.stderr.splitlines()) == 1
