"""Evidence per reconstructed object: what the scan says about its material.

A name like ``wall_003`` says nothing about what the wall is made of; the scan does: its
thickness between two observed faces (or, seen from one side, its openings' deepest
jamb), whether it bounds the building, its height and area, its openings, and how bright
its faces return the LiDAR. :func:`object_evidence` turns a
:class:`~scenekit.scan.structure.Structure` (plus the mapped cloud's intensities, when the
bundle has them) into :class:`~scenekit.scene.model.Evidence` per object, stored in
scene.json and matched by the ``when`` conditions of material rules.

Intensity is corrected for incidence (``I / max(cos(theta), 0.3)``, theta between the ray and
the wall normal) and divided by the median over every wall point of the bundle, so 1.0 is
"as bright as this building's walls on average" whatever the sensor's intensity scale.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
import numpy.typing as npt

from scenekit.scan.geometry import F64, mesh_area
from scenekit.scan.structure import Structure, WallModel
from scenekit.scene.model import Evidence

__all__ = ["object_evidence", "wall_intensity"]


def _wall_points(w: WallModel, points: F64, z0: float, z1: float) -> npt.NDArray[np.bool_]:
    """Points within the wall's slab (half thickness + 5 cm) and extent."""
    dist = np.abs(points @ w.normal - w.offset)
    u = points @ w.direction
    return (
        (dist <= 0.5 * w.thickness + 0.05)
        & (u >= w.u0)
        & (u <= w.u1)
        & (points[:, 2] > z0 + 0.05)
        & (points[:, 2] < z1 - 0.05)
    )


def wall_intensity(
    walls: dict[str, WallModel],
    points: F64,
    origins: F64,
    intensity: npt.NDArray[np.floating],
    floor_z: float,
    ceiling_z: float,
    min_points: int = 30,
) -> dict[str, tuple[float, float, float]]:
    """Per wall: (median, 10th, 90th percentile) of the relative, incidence-corrected intensity.

    ``points``/``origins`` (N,3) are returns and the sensor positions that saw them [m];
    walls with fewer than ``min_points`` returns are left out.
    """
    raw: dict[str, F64] = {}
    for name, w in walls.items():
        sel = _wall_points(w, points, floor_z, ceiling_z)
        if int(sel.sum()) < min_points:
            continue
        ray = points[sel] - origins[sel]
        cos = np.abs(ray @ w.normal) / np.maximum(np.linalg.norm(ray, axis=1), 1e-9)
        raw[name] = np.asarray(intensity[sel], dtype=np.float64) / np.maximum(cos, 0.3)
    if not raw:
        return {}
    scale = float(np.median(np.concatenate(list(raw.values()))))
    if scale <= 0:
        return {}
    return {
        name: tuple(float(x) / scale for x in np.percentile(v, [50, 10, 90]))  # type: ignore[misc]
        for name, v in raw.items()
    }


def object_evidence(
    structure: Structure,
    intensity: dict[str, tuple[float, float, float]] | None = None,
) -> dict[str, Evidence]:
    """Evidence for every wall (and the ceiling when it was inferred), by object name."""
    out: dict[str, Evidence] = {}
    height = structure.ceiling_z - structure.floor_z
    for name, w in structure.wall_names.items():
        if name not in structure.objects:
            continue
        _, v, f = structure.objects[name]
        band = (intensity or {}).get(name)
        how: Literal["faces", "reveals"] | None = None
        if w.both_faces or w.thickness_from_reveals:
            how = "faces" if w.both_faces else "reveals"
        out[name] = Evidence(
            thickness_m=round(w.thickness, 4),
            both_faces=w.both_faces,
            thickness_from=how,
            exterior=w.exterior,
            height_m=round(height, 3),
            area_m2=round(mesh_area(v, f), 3),
            openings=len(w.openings),
            intensity_rel=None if band is None else round(band[0], 3),
            intensity_rel_p10=None if band is None else round(band[1], 3),
            intensity_rel_p90=None if band is None else round(band[2], 3),
            rooms=tuple(w.rooms) or None,
        )
    per_room = {name: room.inferred for name, room in structure.rooms}
    for name, (cat, _, _) in structure.objects.items():
        if cat != "ceiling":
            continue
        why = per_room.get(name, structure.ceiling_inferred)
        if why is not None:  # each room's ceiling says whether it was seen or inferred
            out[name] = Evidence(inferred=why)
    return out
