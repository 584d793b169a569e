"""Receiver placement: grid and point receivers inside a closed object are dropped."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from scenekit.pipeline.config import PipelineConfig
from scenekit.rt.config import SimulationConfig
from scenekit.scan.config import ReconstructConfig

__all__ = [
    "devices_config",
    "height_over",
    "points_inside",
    "reconstruct_config",
    "transmitters_over_ceilings",
]


def _closed_meshes(scene_dir: Path) -> list[tuple[str, Any]]:
    """(name, triangles [m, 3, 3]) of the watertight objects of a scene dir."""
    import numpy as np

    from scenekit.scene.mesh_io import read_mesh
    from scenekit.scene.scenedir import read_scene_dir

    out: list[tuple[str, Any]] = []
    for obj in read_scene_dir(scene_dir).objects:
        v, f = read_mesh(scene_dir / obj.mesh)
        if len(f) < 4:
            continue
        _, weld = np.unique(np.round(v.astype(np.float64), 5), axis=0, return_inverse=True)
        fw = weld.reshape(-1)[f]
        edges = np.sort(np.concatenate([fw[:, [0, 1]], fw[:, [1, 2]], fw[:, [2, 0]]]), axis=1)
        _, counts = np.unique(edges, axis=0, return_counts=True)
        if (counts == 2).all():
            out.append((obj.name, v.astype(np.float64)[f]))
    return out


def points_inside(scene_dir: Path, points: Any) -> list[tuple[int, str]]:
    """Points [m] ``[n, 3]`` inside a closed object of a scene dir: ``(index, object)``.

    Ray parity (one slightly tilted ray per point, Moller-Trumbore in numpy); open surfaces
    (walls, floors as single quads) cannot contain a point.
    """
    import numpy as np

    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    d = np.array([0.0123, 0.0371, 1.0])
    d /= np.linalg.norm(d)
    found: list[tuple[int, str]] = []
    for name, tri in _closed_meshes(scene_dir):
        e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
        pvec = np.cross(d, e2)  # [m, 3]
        det = np.einsum("ij,ij->i", e1, pvec)
        ok = np.abs(det) > 1e-12
        inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
        chunk = max(1, 1_000_000 // len(tri))
        for start in range(0, len(pts), chunk):
            p = pts[start : start + chunk]
            tvec = p[:, None, :] - tri[None, :, 0]  # [n, m, 3]
            u = np.einsum("nmj,mj->nm", tvec, pvec) * inv
            qvec = np.cross(tvec, e1[None])
            v = np.einsum("j,nmj->nm", d, qvec) * inv
            t = np.einsum("mj,nmj->nm", e2, qvec) * inv
            hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 1e-9)
            for i in np.nonzero(hit.sum(axis=1) % 2 == 1)[0]:
                found.append((start + int(i), name))
    return sorted(found)


def reconstruct_config(cfg: PipelineConfig) -> ReconstructConfig:
    """The reconstruct section, with the simulate transmitters added to its mounted devices
    (``devices.ceilings_over_transmitters``): an access point the user hung at 3.2 m is
    evidence that the ceiling over it is higher, which a level LiDAR never saw."""
    if not cfg.devices.ceilings_over_transmitters:
        return cfg.reconstruct
    return cfg.reconstruct.with_devices([tx.position_m for tx in cfg.simulate.transmitters])


def devices_config(
    cfg: PipelineConfig, scenes: list[Path]
) -> tuple[SimulationConfig, list[dict[str, Any]]]:
    """The simulate config without grid/point receivers inside closed objects of ``scenes``.

    Returns the config (unchanged when nothing is dropped) and the dropped receivers.
    """
    from scenekit.rt.config import GridReceivers, PointReceivers

    sim = cfg.simulate
    if not cfg.devices.drop_inside:
        return sim, []
    sets: list[Any] = []
    dropped: list[dict[str, Any]] = []
    changed = False
    for rs in sim.receivers:
        if not isinstance(rs, GridReceivers | PointReceivers):
            sets.append(rs)
            continue
        pos = rs.positions()
        bad: dict[int, str] = {}
        for scene_dir in scenes:
            for i, obj in points_inside(scene_dir, pos):
                bad.setdefault(i, f"{scene_dir.name}/{obj}")
        if not bad:
            sets.append(rs)
            continue
        changed = True
        for i, where in sorted(bad.items()):
            dropped.append(
                {"set": rs.name, "index": i, "position_m": pos[i].tolist(), "inside": where}
            )
        keep = [tuple(float(x) for x in p) for k, p in enumerate(pos) if k not in bad]
        if keep:
            velocity = getattr(rs, "velocity_m_per_s", (0.0, 0.0, 0.0))
            sets.append(
                PointReceivers(
                    kind="points", name=rs.name, positions_m=keep, velocity_m_per_s=velocity
                )
            )
    if not changed:
        return sim, []
    return sim.model_copy(update={"receivers": sets}), dropped


def transmitters_over_ceilings(scene_dir: Path, sim: SimulationConfig) -> list[str]:
    """One line per transmitter that lies at or above the ceiling over it in a scene dir.

    A twin's ceiling is often inferred (a level LiDAR rarely sees it): put below an access
    point hung under the real one, it leaves the transmitter radiating from the void over
    the room, and the radio map under it is no twin of the site.
    """
    import numpy as np

    from scenekit.scene.mesh_io import read_mesh
    from scenekit.scene.scenedir import read_scene_dir

    ceilings = []
    for obj in read_scene_dir(scene_dir).objects:
        if obj.category == "ceiling":
            v, f = read_mesh(scene_dir / obj.mesh)
            why = obj.evidence.inferred if obj.evidence is not None else None
            ceilings.append((obj.name, v.astype(np.float64)[f], why))
    lines: list[str] = []
    for tx in sim.transmitters:
        p = np.asarray(tx.position_m, dtype=np.float64)
        for name, tri, why in ceilings:
            z = height_over(tri, p[:2])
            if z is not None and p[2] >= z - 0.05:
                seen = f"inferred: {why}" if why else "observed"
                lines.append(
                    f'transmitter "{tx.name}" at {p[2]:.2f} m is at or above {name} at '
                    f"{z:.2f} m over it ({seen})"
                )
                break
    return lines


def height_over(tri: Any, xy: Any) -> float | None:
    """Height [m] of the triangles ``tri`` (m, 3, 3) over the point ``xy``, or None."""
    import numpy as np

    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    v0, v1, v2 = (b - a)[:, :2], (c - a)[:, :2], xy[None, :] - a[:, :2]
    den = v0[:, 0] * v1[:, 1] - v1[:, 0] * v0[:, 1]
    ok = np.abs(den) > 1e-12
    den = np.where(ok, den, 1.0)
    s = (v2[:, 0] * v1[:, 1] - v1[:, 0] * v2[:, 1]) / den
    t = (v0[:, 0] * v2[:, 1] - v2[:, 0] * v0[:, 1]) / den
    inside = ok & (s >= 0) & (t >= 0) & (s + t <= 1)
    if not inside.any():
        return None
    k = int(np.flatnonzero(inside)[0])
    return float(a[k, 2] + s[k] * (b[k, 2] - a[k, 2]) + t[k] * (c[k, 2] - a[k, 2]))
