"""Transmitter positions of a placement entry in one scene: explicit, a grid, or sampled.

Sampling draws points uniformly by area on the chosen surfaces (numpy, seeded by the
sweep seed and the scene and placement names) and moves them ``offset_m`` into the room
(up from a floor or the ground, down from a ceiling). Grid and sampled points inside a
closed object are rejected with the same test ``simulate`` applies to its devices
(:func:`scenekit.rt.sim_scene.devices_inside`), so every position kept is one
``simulate`` accepts.
"""

from __future__ import annotations

import zlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from scenekit.errors import ConfigError
from scenekit.rt.sim_scene import SceneSource
from scenekit.scene.mesh_io import read_mesh
from scenekit.sweep.spec import GridPlacement, PointsPlacement, SampledPlacement

__all__ = ["Placement", "placement_positions", "surface_triangles"]

Inside = Callable[[npt.NDArray[np.float64]], set[int]]
"""Indices of the points [m] that lie inside geometry."""

BATCH_FACTOR = 4
MAX_BATCHES = 50


@dataclass(frozen=True)
class Placement:
    """One transmitter position [m] of placement entry ``entry`` (``index`` in its order);
    ``dropped`` says why it is not used (inside an object), else empty."""

    entry: str
    index: int
    position_m: tuple[float, float, float]
    width: int
    dropped: str = ""

    @property
    def name(self) -> str:
        """``<entry>-<index>``, zero-padded so names sort in index order."""
        return f"{self.entry}-{self.index:0{self.width}d}"


def _width(n: int) -> int:
    return max(3, len(str(max(n - 1, 0))))


def _point(p: npt.ArrayLike) -> tuple[float, float, float]:
    a = np.asarray(p, dtype=np.float64).reshape(3)
    return (float(a[0]), float(a[1]), float(a[2]))


def surface_triangles(src: SceneSource, entry: SampledPlacement) -> npt.NDArray[np.float64]:
    """Triangles ``[m, 3, 3]`` [m] of the objects ``entry`` samples on.

    ``objects`` names them; otherwise objects of category ``surface``, else objects whose
    name starts with it. :class:`ConfigError` when there is none.
    """
    objs = src.model.objects
    if entry.objects:
        names = {o.name for o in objs}
        missing = [n for n in entry.objects if n not in names]
        if missing:
            raise ConfigError(
                f'placement "{entry.name}": no object "{missing[0]}" in scene {src.xml}',
                hint="list objects of the scene, or leave objects empty to use the category",
            )
        chosen = [o for o in objs if o.name in set(entry.objects)]
    else:
        chosen = [o for o in objs if o.category == entry.surface]
        if not chosen:
            chosen = [o for o in objs if o.name.lower().startswith(entry.surface)]
    if not chosen:
        raise ConfigError(
            f'placement "{entry.name}": scene {src.xml} has no {entry.surface} '
            f"(no object of category {entry.surface!r} or named {entry.surface}*)",
            hint="name the objects to sample on with objects = [...]",
        )
    tris = []
    for o in chosen:
        v, f = read_mesh(src.xml.parent / o.mesh)
        tris.append(np.asarray(v, dtype=np.float64)[np.asarray(f)])
    return np.concatenate(tris)


def _rng(seed: int, scene: str, entry: str) -> np.random.Generator:
    """A generator fixed by the seed and the names (not by the order of entries)."""
    return np.random.default_rng([seed, zlib.crc32(scene.encode()), zlib.crc32(entry.encode())])


def _sample(
    tris: npt.NDArray[np.float64], n: int, rng: np.random.Generator
) -> npt.NDArray[np.float64]:
    """``n`` points [m] uniform by area on triangles ``[m, 3, 3]``."""
    a, b, c = tris[:, 0], tris[:, 1], tris[:, 2]
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    total = float(area.sum())
    if total <= 0:
        raise ConfigError("the sampling surfaces have no area")
    k = rng.choice(len(tris), size=n, p=area / total)
    u, v = rng.random(n), rng.random(n)
    flip = u + v > 1
    u, v = np.where(flip, 1 - u, u), np.where(flip, 1 - v, v)
    return np.asarray(a[k] + u[:, None] * (b[k] - a[k]) + v[:, None] * (c[k] - a[k]))


def placement_positions(
    entry: PointsPlacement | GridPlacement | SampledPlacement,
    src: SceneSource,
    scene_name: str,
    seed: int,
    inside: Inside,
) -> list[Placement]:
    """The positions of ``entry`` in scene ``src``; ``inside`` tests points [m] against the
    scene's geometry. Dropped grid points are returned with ``dropped`` set."""
    if isinstance(entry, PointsPlacement):
        w = _width(len(entry.positions_m))
        return [Placement(entry.name, i, _point(p), w) for i, p in enumerate(entry.positions_m)]
    if isinstance(entry, GridPlacement):
        pts = entry.grid().positions()
        bad = inside(pts)
        w = _width(len(pts))
        return [
            Placement(entry.name, i, _point(p), w, "inside geometry" if i in bad else "")
            for i, p in enumerate(pts)
        ]
    tris = surface_triangles(src, entry)
    rng = _rng(entry.seed if entry.seed is not None else seed, scene_name, entry.name)
    sign = -1.0 if entry.surface == "ceiling" else 1.0
    kept: list[npt.NDArray[np.float64]] = []
    for _ in range(MAX_BATCHES):
        cand = _sample(tris, BATCH_FACTOR * entry.count, rng)
        cand[:, 2] += sign * entry.offset_m
        bad = inside(cand)
        kept += [p for i, p in enumerate(cand) if i not in bad]
        if len(kept) >= entry.count:
            break
    if len(kept) < entry.count:
        raise ConfigError(
            f'placement "{entry.name}": found {len(kept)} of {entry.count} positions outside '
            f"geometry on the {entry.surface} of scene {scene_name}",
            hint="lower count or change offset_m",
        )
    w = _width(entry.count)
    return [Placement(entry.name, i, _point(p), w) for i, p in enumerate(kept[: entry.count])]


def write_placements_csv(path: Path, rows: list[tuple[str, Placement]]) -> None:
    """``placements.csv``: scene, placement, index, position [m], why dropped (atomic)."""
    import csv
    import io

    from scenekit.atomic import write_text_atomic

    buf = io.StringIO(newline="")
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["scene", "placement", "index", "name", "x_m", "y_m", "z_m", "dropped"])
    for scene, p in rows:
        x, y, z = (repr(round(c, 9)) for c in p.position_m)
        w.writerow([scene, p.entry, p.index, p.name, x, y, z, p.dropped])
    write_text_atomic(path, buf.getvalue())
