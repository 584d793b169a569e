"""Check that a scene dir traces exactly like the XML it was converted from.

Both files are loaded with ``merge_shapes=False`` (names kept), compared object by object
(ITU type, thickness), and traced with one transmitter and a ring of receivers: the path
gains [dB] must agree.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from scenekit.rt.backend import import_sionna_rt

Position = list[float]


@dataclass
class RoundTripResult:
    """Outcome of comparing an original scene with its converted scene dir."""

    objects: int
    names_equal: bool
    materials_equal: bool
    gains_original_db: npt.NDArray[np.float64]
    gains_converted_db: npt.NDArray[np.float64]
    seconds: float

    @property
    def receivers_with_paths(self) -> int:
        """Receivers that got at least one path in the original scene."""
        return int(np.isfinite(self.gains_original_db).sum())

    @property
    def same_reachability(self) -> bool:
        """The same receivers are reached (finite gain) in both scenes."""
        return bool(
            (np.isfinite(self.gains_original_db) == np.isfinite(self.gains_converted_db)).all()
        )

    @property
    def max_abs_diff_db(self) -> float:
        """Largest path-gain difference over receivers reached in both [dB]."""
        both = np.isfinite(self.gains_original_db) & np.isfinite(self.gains_converted_db)
        if not both.any():
            return float("nan")
        return float(np.abs(self.gains_original_db[both] - self.gains_converted_db[both]).max())


def ring_devices(scene: Any, n_rx: int = 6) -> tuple[Position, list[Position]]:
    """A transmitter and ``n_rx`` receivers placed from the scene's bounding box [m].

    Small scenes (under 30 m) get the devices inside the box; city scenes get the
    transmitter 10 m above the tallest roof and the receivers 1.5 m above the ground.
    """
    bbox = scene.mi_scene.bbox()
    lo, hi = np.array(bbox.min, dtype=float), np.array(bbox.max, dtype=float)
    centre, extent = (lo + hi) / 2, hi - lo
    inside = extent.max() < 30
    tx_z = lo[2] + (0.6 * extent[2] if inside else extent[2] + 10)
    tx = [float(centre[0] + 0.1 * extent[0]), float(centre[1] + 0.05 * extent[1]), float(tx_z)]
    radius = (0.3 if inside else 0.25) * min(extent[0], extent[1])
    rx_z = lo[2] + (0.3 * extent[2] if inside else 1.5)
    angles = np.linspace(0, 2 * np.pi, n_rx, endpoint=False)
    rxs = [
        [float(centre[0] + radius * np.cos(a)), float(centre[1] + radius * np.sin(a)), float(rx_z)]
        for a in angles
    ]
    return tx, rxs


def path_gains_db(
    scene: Any, tx: Position, rxs: list[Position], *, max_depth: int = 2, samples: int = 20_000
) -> npt.NDArray[np.float64]:
    """Total path gain per receiver [dB] (``-inf`` where no path exists), iso antennas."""
    rt = import_sionna_rt()
    scene.tx_array = rt.PlanarArray(num_rows=1, num_cols=1, pattern="iso", polarization="V")
    scene.rx_array = rt.PlanarArray(num_rows=1, num_cols=1, pattern="iso", polarization="V")
    scene.add(rt.Transmitter("roundtrip-tx", position=tx))
    for i, pos in enumerate(rxs):
        scene.add(rt.Receiver(f"roundtrip-rx-{i}", position=pos))
    paths = rt.PathSolver()(scene, max_depth=max_depth, samples_per_src=samples, seed=1)
    a_re, a_im = (np.asarray(x.numpy(), dtype=np.float64) for x in paths.a)
    power = (a_re**2 + a_im**2).reshape(len(rxs), -1).sum(axis=1)
    with np.errstate(divide="ignore"):
        return np.asarray(10 * np.log10(power), dtype=np.float64)


def materials_by_object(scene: Any) -> dict[str, tuple[str | None, float]]:
    """``{object: (itu_type or None, thickness [m])}`` of a loaded Sionna scene."""
    out: dict[str, tuple[str | None, float]] = {}
    for name, obj in scene.objects.items():
        mat = obj.radio_material
        out[name] = (getattr(mat, "itu_type", None), round(float(mat.thickness[0]), 6))
    return out


def compare_scenes(original_xml: Path, converted_xml: Path) -> RoundTripResult:
    """Load both scenes in Sionna RT and compare names, materials and path gains."""
    rt = import_sionna_rt()
    start = time.perf_counter()
    original = rt.load_scene(str(original_xml), merge_shapes=False)
    converted = rt.load_scene(str(converted_xml), merge_shapes=False)
    names_equal = sorted(original.objects) == sorted(converted.objects)
    materials_equal = materials_by_object(original) == materials_by_object(converted)
    tx, rxs = ring_devices(original)
    gains_a = path_gains_db(original, tx, rxs)
    gains_b = path_gains_db(converted, tx, rxs)
    return RoundTripResult(
        objects=len(converted.objects),
        names_equal=names_equal,
        materials_equal=materials_equal,
        gains_original_db=gains_a,
        gains_converted_db=gains_b,
        seconds=time.perf_counter() - start,
    )
