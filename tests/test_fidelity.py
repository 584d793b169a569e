"""Twin fidelity: the metrics are computed from the runs (identity, wall perturbation)."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from scenekit.errors import SceneFormatError
from scenekit.fidelity import compare_runs, write_fidelity

from .test_pipeline_support import TINY_CONFIG, copy_run, shift_walls, tiny_run


def test_identical_runs_agree_perfectly(tmp_path: Path) -> None:
    gt = tiny_run().out / "ground_truth" / "dataset"
    r = compare_runs(gt, gt)
    m = r.metrics
    assert m["path_gain_db"]["rmse"] == 0.0
    assert m["los"]["agreement"] == 1.0
    assert m["beams"]["top1"] == 1.0 and m["beams"]["top_k"] == 1.0
    assert m["beams"]["loss_db_mean"] == 0.0
    write_fidelity(r, tmp_path / "fid")
    doc = json.loads((tmp_path / "fid" / "fidelity.json").read_text())
    assert doc["metrics"]["samples"] == 20
    for name in ("scatter.png", "error_map.png"):
        assert (tmp_path / "fid" / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rows = (tmp_path / "fid" / "samples.csv").read_text().splitlines()
    assert len(rows) == 21


def test_metrics_match_the_manifests() -> None:
    out = tiny_run().out
    r = compare_runs(out / "dataset", out / "ground_truth" / "dataset")
    both = np.isfinite(r.path_gain_twin) & np.isfinite(r.path_gain_gt)
    err = (r.path_gain_twin - r.path_gain_gt)[both]
    assert r.metrics["path_gain_db"]["rmse"] == pytest.approx(float(np.sqrt(np.mean(err**2))))
    saved = tiny_run().result.fidelity["metrics"]
    assert saved["path_gain_db"]["rmse"] == pytest.approx(r.metrics["path_gain_db"]["rmse"])


def test_moving_the_walls_by_half_a_metre_grows_the_error(tmp_path: Path) -> None:
    """End to end through the report: perturb the twin's walls, re-run, read report.json."""
    from scenekit.pipeline import run

    before = json.loads((tiny_run().out / "report.json").read_text())["fidelity"]
    out = copy_run(tmp_path / "run")
    assert shift_walls(out / "twin", 0.5) >= 4
    res = run(tiny_run().bundle, TINY_CONFIG, out, force=("simulate",))
    status = {s.name: s.status for s in res.stages}
    assert status["simulate"] == status["fidelity"] == status["report"] == "ran"
    assert status["materials"] == status["ground_truth"] == "skipped"
    after = json.loads((out / "report.json").read_text())["fidelity"]
    b, a = before["path_gain_db"], after["path_gain_db"]
    assert math.isfinite(b["rmse"]) and math.isfinite(a["rmse"])
    assert a["rmse"] > b["rmse"] + 1.0, (b, a)
    assert a["p95_abs"] > b["p95_abs"]
    # the same numbers straight from the two datasets, and in the HTML
    direct = compare_runs(out / "dataset", out / "ground_truth" / "dataset").metrics
    assert direct["path_gain_db"]["rmse"] == pytest.approx(a["rmse"])
    assert f"{a['rmse']:.3f}" in (out / "report.html").read_text()


def test_runs_with_other_samples_are_refused(tmp_path: Path) -> None:
    out = tiny_run().out
    gt = tmp_path / "gt"
    shutil.copytree(out / "ground_truth" / "dataset", gt)
    manifest = gt / "manifest.csv"
    lines = manifest.read_text().splitlines()
    manifest.write_text("\n".join(lines[:-1]) + "\n")
    with pytest.raises(SceneFormatError, match="same config"):
        compare_runs(out / "dataset", gt)
