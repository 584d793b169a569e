"""Round trip: every bundled Sionna scene -> scene dir -> Sionna RT, same names, materials, gains."""

from __future__ import annotations

from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np
import pytest

from scenekit.convert import convert_xml

from .conftest import SIONNA_SCENES, sionna_scene_xml

# One transmitter and a ring of receivers per scene, placed where paths exist [m].
PLACEMENT: dict[str, tuple[list[float], list[list[float]]]] = {}


def _devices(scene: Any) -> tuple[list[float], list[list[float]]]:
    """Tx above the scene centre, receivers on a ring around it, 1.5 m above the floor."""
    bbox = scene.mi_scene.bbox()
    lo, hi = np.array(bbox.min), np.array(bbox.max)
    centre = (lo + hi) / 2
    extent = hi - lo
    inside = extent.max() < 30  # small test scenes: stay inside the bounding box
    tx_z = lo[2] + (0.6 * extent[2] if inside else extent[2] + 10)
    tx = [float(centre[0] + 0.1 * extent[0]), float(centre[1] + 0.05 * extent[1]), float(tx_z)]
    radius = 0.3 * min(extent[0], extent[1]) if inside else 0.25 * min(extent[0], extent[1])
    rx_z = lo[2] + (0.3 * extent[2] if inside else 1.5)
    rxs = [
        [float(centre[0] + radius * np.cos(a)), float(centre[1] + radius * np.sin(a)), float(rx_z)]
        for a in np.linspace(0, 2 * np.pi, 6, endpoint=False)
    ]
    return tx, rxs


def _path_gains_db(rt: ModuleType, scene: Any, tx: list[float], rxs: list[list[float]]) -> np.ndarray:
    scene.tx_array = rt.PlanarArray(num_rows=1, num_cols=1, pattern="iso", polarization="V")
    scene.rx_array = rt.PlanarArray(num_rows=1, num_cols=1, pattern="iso", polarization="V")
    scene.add(rt.Transmitter("rt-tx", position=tx))
    for i, pos in enumerate(rxs):
        scene.add(rt.Receiver(f"rt-rx-{i}", position=pos))
    paths = rt.PathSolver()(scene, max_depth=2, samples_per_src=20_000, seed=1)
    a_re, a_im = (np.asarray(x.numpy()) for x in paths.a)
    power = (a_re**2 + a_im**2).reshape(len(rxs), -1).sum(axis=1)
    with np.errstate(divide="ignore"):
        return np.asarray(10 * np.log10(power))


def _materials(scene: Any) -> dict[str, tuple[str, float]]:
    return {
        name: (obj.radio_material.itu_type, round(float(obj.radio_material.thickness[0]), 6))
        for name, obj in scene.objects.items()
    }


@pytest.mark.parametrize("name", SIONNA_SCENES)
def test_roundtrip_sionna_example(rt: ModuleType, tmp_path: Path, name: str) -> None:
    src = sionna_scene_xml(name)
    out = tmp_path / name
    report = convert_xml(src, out)
    assert (out / "scene.xml").is_file() and (out / "scene.json").is_file()
    assert len(list((out / "meshes").glob("*.ply"))) == len(report.scene.objects)

    original = rt.load_scene(str(src), merge_shapes=False)
    converted = rt.load_scene(str(out / "scene.xml"), merge_shapes=False)
    assert sorted(converted.objects) == sorted(original.objects)
    assert _materials(converted) == _materials(original)

    tx, rxs = _devices(original)
    gains_original = _path_gains_db(rt, original, tx, rxs)
    gains_converted = _path_gains_db(rt, converted, tx, rxs)
    finite = np.isfinite(gains_original)
    assert finite.any(), f"no receiver of {name} sees any path: the placement is useless"
    np.testing.assert_array_equal(np.isfinite(gains_converted), finite)
    diff = np.abs(gains_converted[finite] - gains_original[finite])
    assert diff.max() < 0.01, f"{name}: path gains differ by up to {diff.max():.4f} dB"
