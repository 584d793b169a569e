"""Pictures of the twin for the report: a cutaway from above and a top-down plan (matplotlib).

Drawn from the scene dir's meshes (``scene.json`` + ``meshes/*.ply``), so no ray tracer or
GPU is needed and the same run gives the same PNG bytes. Ceilings are left out and the walls
nearest the camera become faint outlines, so the rooms, openings, furniture and the
propagation paths inside can be seen. Objects are coloured by material (legend), transmitters
are red triangles, paths are polylines transmitter -> bounces -> receiver read from the run's
``paths/vertices``.

Nothing here imports Sionna.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from scenekit.report.plots import _mark_transmitters, _plt, _png, _spread

__all__ = [
    "CUTAWAY_AZIMUTH_DEG",
    "CUTAWAY_ELEVATION_DEG",
    "PathSet",
    "TwinObject",
    "cutaway_png",
    "hidden_for_cutaway",
    "load_twin",
    "material_colour",
    "read_paths",
    "top_view_png",
]

F64 = npt.NDArray[np.float64]

CUTAWAY_AZIMUTH_DEG = -60.0
"""Camera azimuth of the cutaway [deg] (matplotlib ``view_init``: -60 looks from the south-east)."""
CUTAWAY_ELEVATION_DEG = 48.0
"""Camera elevation of the cutaway above the horizon [deg]."""

# ITU-R P.2040 types (and scenekit's own kinds) -> RGB; others get a tab20 colour by name order
MATERIAL_COLOURS: dict[str, str] = {
    "concrete": "#9e9e9e",
    "brick": "#b5553c",
    "plasterboard": "#d8c48a",
    "wood": "#a0703c",
    "glass": "#7ec8e3",
    "ceiling_board": "#d8d8c8",
    "chipboard": "#c8a878",
    "plywood": "#c09050",
    "marble": "#e0e0e8",
    "floorboard": "#b08858",
    "metal": "#5f6b7a",
    "very_dry_ground": "#c8b890",
    "medium_dry_ground": "#a89870",
    "wet_ground": "#7a6a50",
    "absorber": "#303030",
}
HIDDEN_CATEGORIES = ("ceiling",)
VERTICAL_CATEGORIES = ("wall", "window", "door")
MAX_EDGE_M = 0.6  # large faces are split to this edge length so depth sorting works
MAX_PATHS_PER_RX = 6
N_RECEIVERS = 4


@dataclass(frozen=True)
class TwinObject:
    """One object of a scene dir: name, category, material label, triangles ``[m, 3, 3]`` [m]."""

    name: str
    category: str
    material: str
    triangles: F64


@dataclass
class PathSet:
    """Propagation paths of a few receivers: polylines [m] and their power [dB].

    ``polylines[i]`` is ``[k, 3]`` (tx, bounces..., rx); ``power_db[i]`` the path power
    ``mean |a|^2`` [dB]; ``rx`` ``[n, 3]`` every receiver of the run [m]; ``tx`` name ->
    position [m].
    """

    polylines: list[F64] = field(default_factory=list)
    power_db: list[float] = field(default_factory=list)
    rx: F64 = field(default_factory=lambda: np.zeros((0, 3)))
    picked_rx: F64 = field(default_factory=lambda: np.zeros((0, 3)))
    tx: dict[str, tuple[float, float, float]] = field(default_factory=dict)


def load_twin(scene_dir: Path) -> list[TwinObject]:
    """Every object of scene dir ``scene_dir`` with its world-space triangles [m]."""
    from scenekit.scene.mesh_io import read_mesh
    from scenekit.scene.scenedir import read_scene_dir

    out: list[TwinObject] = []
    for obj in read_scene_dir(scene_dir).objects:
        v, f = read_mesh(scene_dir / obj.mesh)
        tri = np.asarray(v, dtype=np.float64)[np.asarray(f, dtype=np.int64)].reshape(-1, 3, 3)
        mat = obj.material
        if mat is None:
            label = "unassigned"
        else:
            label = str(mat.itu_type) if mat.kind == "itu" else mat.kind
        out.append(TwinObject(obj.name, obj.category or "", label, tri))
    return out


def material_colour(material: str, known: Sequence[str] = ()) -> str:
    """A fixed colour for ``material``; unlisted ones take a tab20 colour by their rank in ``known``."""
    if material in MATERIAL_COLOURS:
        return MATERIAL_COLOURS[material]
    from matplotlib import colors

    others = sorted(m for m in set(known) | {material} if m not in MATERIAL_COLOURS)
    cmap = _plt().get_cmap("tab20")
    return str(colors.to_hex(cmap(others.index(material) % 20)))


def _is_hidden_category(o: TwinObject) -> bool:
    return o.category in HIDDEN_CATEGORIES or o.name.lower().startswith("ceiling")


def _camera_dir(azimuth_deg: float) -> F64:
    """Horizontal unit vector from the scene towards the camera (matplotlib's azimuth)."""
    a = math.radians(azimuth_deg)
    return np.array([math.cos(a), math.sin(a)])


def hidden_for_cutaway(
    objects: Sequence[TwinObject], azimuth_deg: float = CUTAWAY_AZIMUTH_DEG
) -> set[str]:
    """Names the cutaway does not draw solid: ceilings and the walls nearest the camera.

    A vertical object (wall, window, door) with horizontal normal ``n`` (turned towards the
    camera) is hidden when it faces the camera (``n . view > 0.3``) and lies in the outer
    half of the building along ``n``: the exterior walls towards the viewer (and the windows
    and doors in them) go, the interior walls and the far walls stay.
    """
    hidden = {o.name for o in objects if _is_hidden_category(o)}
    solid = [o for o in objects if o.name not in hidden and len(o.triangles)]
    if not solid:
        return hidden
    pts = np.concatenate([o.triangles.reshape(-1, 3) for o in solid])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    centre = (lo[:2] + hi[:2]) / 2
    d = _camera_dir(azimuth_deg)
    corners = np.array([[lo[0], lo[1]], [lo[0], hi[1]], [hi[0], lo[1]], [hi[0], hi[1]]])
    for o in solid:
        if o.category not in VERTICAL_CATEGORIES:
            continue
        tri = o.triangles
        n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        k = int(np.argmax(np.linalg.norm(n, axis=1)))
        nh = n[k, :2]
        if np.linalg.norm(nh) < 1e-9 or abs(n[k, 2]) > np.linalg.norm(nh):
            continue  # not vertical
        nh = nh / np.linalg.norm(nh)
        if float(nh @ d) < 0:
            nh = -nh
        if float(nh @ d) <= 0.3:
            continue
        reach = float(np.max((corners - centre) @ nh))  # half extent along n [m]
        c = (tri.reshape(-1, 3).min(axis=0)[:2] + tri.reshape(-1, 3).max(axis=0)[:2]) / 2
        if reach > 0 and float((c - centre) @ nh) > 0.5 * reach:
            hidden.add(o.name)
    return hidden


def _subdivide(tri: F64, max_edge_m: float = MAX_EDGE_M) -> F64:
    """Split triangles ``[m, 3, 3]`` at their longest edge until every edge is <= ``max_edge_m``."""
    done: list[F64] = []
    todo = tri
    for _ in range(16):
        if not len(todo):
            break
        e = np.stack(
            [
                np.linalg.norm(todo[:, 1] - todo[:, 0], axis=1),
                np.linalg.norm(todo[:, 2] - todo[:, 1], axis=1),
                np.linalg.norm(todo[:, 0] - todo[:, 2], axis=1),
            ],
            axis=1,
        )
        small = e.max(axis=1) <= max_edge_m
        done.append(todo[small])
        big = todo[~small]
        k = np.argmax(e[~small], axis=1)
        # rotate so the longest edge is (0, 1)
        idx = np.stack([k, (k + 1) % 3, (k + 2) % 3], axis=1)
        r = np.take_along_axis(big, idx[:, :, None], axis=1)
        mid = (r[:, 0] + r[:, 1]) / 2
        todo = np.concatenate(
            [np.stack([r[:, 0], mid, r[:, 2]], axis=1), np.stack([mid, r[:, 1], r[:, 2]], axis=1)]
        )
    done.append(todo)
    return np.concatenate(done) if done else tri


def read_paths(
    dataset: Path,
    transmitters: dict[str, tuple[float, float, float]],
    *,
    n_receivers: int = N_RECEIVERS,
    max_paths: int = MAX_PATHS_PER_RX,
) -> PathSet:
    """Paths of ``n_receivers`` receivers spread over the run (first transmitter), strongest first.

    ``transmitters`` maps names to positions [m]. An unreadable or path-less run gives an
    empty set (the views still show the twin and the devices).
    """
    import scenekit.dataset

    out = PathSet(tx=dict(transmitters))
    try:
        with scenekit.dataset.open(dataset) as ds:
            rows = ds.rows
            out.rx = np.array(
                sorted(
                    {(float(r["rx_x_m"]), float(r["rx_y_m"]), float(r["rx_z_m"])) for r in rows}
                ),
                dtype=np.float64,
            ).reshape(-1, 3)
            first = [i for i, r in enumerate(rows) if int(r["tx_index"]) == 0]
            picks = [first[k] for k in _spread(len(first), n_receivers)]
            picked: list[list[float]] = []
            for i in picks:
                s = ds[i]
                row = s.row
                tx = np.array([float(row[f"tx_{a}_m"]) for a in "xyz"])
                rx = np.array([float(row[f"rx_{a}_m"]) for a in "xyz"])
                picked.append(rx.tolist())
                if "vertices" not in s.arrays:
                    continue
                valid = np.asarray(s["valid"], dtype=bool)
                power = np.mean(np.abs(np.asarray(s["a"])) ** 2, axis=(0, 1))
                inter = np.asarray(s["interactions"])
                verts = np.asarray(s["vertices"], dtype=np.float64)
                order = [int(p) for p in np.argsort(-power, kind="stable") if valid[p]]
                for p in order[:max_paths]:
                    depth = int((inter[:, p] != 0).sum())
                    pts = [tx, *(verts[d, p] for d in range(depth)), rx]
                    out.polylines.append(np.array(pts, dtype=np.float64).reshape(-1, 3))
                    out.power_db.append(10 * math.log10(max(float(power[p]), 1e-30)))
            out.picked_rx = np.array(picked, dtype=np.float64).reshape(-1, 3)
    except Exception:  # the pictures are decoration: an unreadable run never fails the report
        return PathSet(tx=dict(transmitters))
    return out


def _legend_handles(materials: Sequence[str]) -> list[Any]:
    from matplotlib.patches import Patch

    return [
        Patch(facecolor=material_colour(m, materials), edgecolor="0.3", label=m)
        for m in sorted(set(materials))
    ]


def _path_colours(power_db: Sequence[float]) -> tuple[list[Any], Any, Any]:
    """Colours of the paths by power [dB] (plasma, 40 dB range), the norm and the colormap."""
    from matplotlib.colors import Normalize

    plt = _plt()
    cmap = plt.get_cmap("plasma")
    hi = max(power_db) if power_db else 0.0
    norm = Normalize(vmin=hi - 40.0, vmax=hi)
    return [cmap(norm(p)) for p in power_db], norm, cmap


def _shade(colour: str, normal: F64, alpha: float) -> tuple[float, float, float, float]:
    """Flat shading: a fixed light from above / south-west, ambient 0.55 (opaque faces only:
    overlapping transparent triangles would show their seams)."""
    from matplotlib import colors

    light = np.array([-0.4, -0.6, 0.7])
    light /= np.linalg.norm(light)
    nn = float(np.linalg.norm(normal))
    k = abs(float(normal @ light)) / nn if nn > 0 else 1.0
    r, g, b = colors.to_rgb(colour)
    f = 0.55 + 0.45 * k
    return (r * f, g * f, b * f, alpha)


def _device_handles(ghost: bool) -> list[Any]:
    from matplotlib.lines import Line2D

    out = [
        Line2D([], [], marker="^", ls="", color="red", markeredgecolor="white", label="tx"),
        Line2D([], [], marker="o", ls="", color="tab:orange", ms=4, label="rx"),
        Line2D(
            [],
            [],
            marker="o",
            ls="",
            color="tab:orange",
            markeredgecolor="k",
            label="rx with paths drawn",
        ),
    ]
    if ghost:
        out.append(Line2D([], [], color="0.3", lw=0.7, label="wall cut away (outline)"))
    return out


def cutaway_png(
    objects: Sequence[TwinObject],
    paths: PathSet,
    *,
    title: str = "",
    azimuth_deg: float = CUTAWAY_AZIMUTH_DEG,
    elevation_deg: float = CUTAWAY_ELEVATION_DEG,
) -> bytes | None:
    """Oblique cutaway from above: ceilings hidden, nearest walls as outlines, paths inside.

    None when the scene has no triangles.
    """
    from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

    if not any(len(o.triangles) for o in objects):
        return None
    hidden = hidden_for_cutaway(objects, azimuth_deg)
    materials = [o.material for o in objects if not _is_hidden_category(o) and len(o.triangles)]
    plt = _plt()
    fig = plt.figure(figsize=(9.0, 6.2))
    try:
        ax = fig.add_subplot(projection="3d", computed_zorder=False)
        pts = np.concatenate([o.triangles.reshape(-1, 3) for o in objects if len(o.triangles)])
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        # drawn in this order: floors, every other solid object (depth-sorted together), the
        # hidden walls as outlines, then paths and devices on top
        floor_polys: list[F64] = []
        floor_cols: list[Any] = []
        polys: list[F64] = []
        cols: list[Any] = []
        ghost: list[F64] = []
        for o in objects:
            if not len(o.triangles) or _is_hidden_category(o):
                continue
            colour = material_colour(o.material, materials)
            if o.name in hidden:
                ghost.extend(_outline(o.triangles))
                continue
            if o.category == "floor":
                normals = np.cross(
                    o.triangles[:, 1] - o.triangles[:, 0], o.triangles[:, 2] - o.triangles[:, 0]
                )
                floor_polys.extend(o.triangles)
                floor_cols.extend(_shade(colour, n, 1.0) for n in normals)
                continue
            tri = _subdivide(o.triangles)
            normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
            polys.extend(tri)
            cols.extend(_shade(colour, n, 1.0) for n in normals)
        if floor_polys:
            ax.add_collection3d(
                Poly3DCollection(
                    floor_polys,
                    facecolors=floor_cols,
                    edgecolors=floor_cols,
                    linewidths=0.5,
                    zorder=1,
                )
            )
        if polys:
            ax.add_collection3d(
                Poly3DCollection(polys, facecolors=cols, edgecolors=cols, linewidths=0.6, zorder=2)
            )
        if ghost:
            ax.add_collection3d(
                Line3DCollection(ghost, colors=[(0.25, 0.25, 0.25, 0.7)], linewidths=0.7, zorder=3)
            )
        colours, norm, cmap = _path_colours(paths.power_db)
        if paths.polylines:
            order = np.argsort(paths.power_db, kind="stable")  # strongest drawn last
            segs = [seg for i in order for seg in _segments(paths.polylines[i])]
            seg_cols = [colours[i] for i in order for _ in range(len(paths.polylines[i]) - 1)]
            ax.add_collection3d(Line3DCollection(segs, colors=seg_cols, linewidths=1.2, zorder=4))
            sm = plt.cm.ScalarMappable(norm=norm, cmap=cmap)
            fig.colorbar(sm, ax=ax, shrink=0.5, pad=0.0, label="path power [dB]")
        if len(paths.rx):
            ax.scatter(*paths.rx.T, s=4, c="tab:orange", depthshade=False, zorder=5)
        if len(paths.picked_rx):
            ax.scatter(
                *paths.picked_rx.T,
                s=30,
                c="tab:orange",
                edgecolors="k",
                depthshade=False,
                zorder=6,
            )
        for name, p in sorted(paths.tx.items()):
            ax.scatter(
                [p[0]],
                [p[1]],
                [p[2]],
                s=110,
                marker="^",
                c="red",
                edgecolors="white",
                depthshade=False,
                zorder=7,
            )
            ax.text(p[0], p[1], p[2] + 0.3, name, fontsize=8, color="darkred", zorder=8)
        span = np.maximum(hi - lo, 1e-3)
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_zlim(lo[2], hi[2])
        ax.set_box_aspect((float(span[0]), float(span[1]), float(span[2])), zoom=1.05)
        ax.view_init(elev=elevation_deg, azim=azimuth_deg)
        ax.set_axis_off()
        ax.legend(
            handles=_legend_handles(materials) + _device_handles(bool(ghost)),
            loc="upper left",
            bbox_to_anchor=(0.0, 1.0),
            fontsize=7,
            title="material",
            title_fontsize=7,
            framealpha=0.9,
        )
        size = f"{span[0]:.1f} x {span[1]:.1f} x {span[2]:.1f} m"
        ax.set_title(
            title or f"cutaway ({size}): ceilings and the walls nearest the camera removed",
            fontsize=9,
        )
        return _png(fig, dpi=120)
    finally:
        plt.close(fig)


def _segments(polyline: F64) -> list[F64]:
    return [polyline[i : i + 2] for i in range(len(polyline) - 1)]


def _outline(tri: F64) -> list[F64]:
    """Boundary edges of a triangle set (edges used once) as segments ``[2, 3]`` [m]."""
    key = np.round(tri, 4)
    edges: dict[tuple[float, ...], tuple[F64, int]] = {}
    for t, kt in zip(tri, key, strict=True):
        for i, j in ((0, 1), (1, 2), (2, 0)):
            a, b = tuple(kt[i]), tuple(kt[j])
            k = a + b if a <= b else b + a
            seg, n = edges.get(k, (np.stack([t[i], t[j]]), 0))
            edges[k] = (seg, n + 1)
    return [seg for _, (seg, n) in sorted(edges.items()) if n == 1]


def top_view_png(
    objects: Sequence[TwinObject],
    paths: PathSet,
    *,
    cut_z_m: float | None = None,
    title: str = "",
) -> bytes | None:
    """Top-down orthographic plan: floors and furniture footprints filled, walls/windows/doors
    cut at ``cut_z_m`` [m] (default: 1.2 m above the lowest floor) as thick lines by material,
    paths and devices drawn over them. None when the scene has no triangles.
    """
    from matplotlib.collections import LineCollection, PolyCollection

    from scenekit.dataset.plots import floor_plan_segments

    if not any(len(o.triangles) for o in objects):
        return None
    floors = [o for o in objects if o.category == "floor" and len(o.triangles)]
    base = (
        min(float(o.triangles[..., 2].min()) for o in floors)
        if floors
        else min(float(o.triangles[..., 2].min()) for o in objects if len(o.triangles))
    )
    z = base + 1.2 if cut_z_m is None else cut_z_m
    shown = [o for o in objects if not _is_hidden_category(o) and len(o.triangles)]
    materials = [o.material for o in shown]
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8.0, 6.0))
    try:
        for o in shown:
            colour = material_colour(o.material, materials)
            if o.category == "floor":
                pale = _pale(colour)  # opaque: overlapping triangles leave no seams
                ax.add_collection(
                    PolyCollection(
                        list(o.triangles[:, :, :2]),
                        facecolors=pale,
                        edgecolors=pale,
                        linewidths=0.4,
                        zorder=1,
                    )
                )
            elif o.category in VERTICAL_CATEGORIES:
                segs = floor_plan_segments({o.name: (o.triangles.reshape(-1, 3), _faces(o))}, z)
                if len(segs):
                    lw = 3.2 if o.category == "wall" else 2.4
                    ax.add_collection(
                        LineCollection(list(segs), colors=colour, linewidths=lw, zorder=3)
                    )
            else:
                ax.add_collection(
                    PolyCollection(
                        list(o.triangles[:, :, :2]),
                        facecolors=colour,
                        edgecolors=colour,
                        linewidths=0.4,
                        zorder=2,
                    )
                )
        colours, norm, cmap = _path_colours(paths.power_db)
        if paths.polylines:
            order = np.argsort(paths.power_db, kind="stable")  # strongest drawn last
            ax.add_collection(
                LineCollection(
                    [paths.polylines[i][:, :2] for i in order],
                    colors=[colours[i] for i in order],
                    linewidths=1.0,
                    zorder=4,
                )
            )
            sm = plt.cm.ScalarMappable(norm=norm, cmap=cmap)
            fig.colorbar(sm, ax=ax, shrink=0.8, label="path power [dB]")
        if len(paths.rx):
            ax.scatter(paths.rx[:, 0], paths.rx[:, 1], s=6, c="tab:orange", zorder=5)
        if len(paths.picked_rx):
            ax.scatter(
                paths.picked_rx[:, 0],
                paths.picked_rx[:, 1],
                s=30,
                c="tab:orange",
                edgecolors="k",
                zorder=6,
            )
        _mark_transmitters(
            ax,
            sorted(paths.tx.items()),
            size=90,
            offset_pt=5,
            fontsize=8,
            label_colour="darkred",
            zorder=7,
        )
        ax.autoscale_view()
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        handles = _legend_handles(materials) + _device_handles(False)
        ax.legend(
            handles=handles,
            loc="upper center",
            bbox_to_anchor=(0.5, -0.12),
            fontsize=7,
            ncol=min(len(handles), 5),
            frameon=False,
        )
        ax.set_title(title or f"top view (walls cut at z = {z:.2f} m)", fontsize=9)
        return _png(fig, dpi=110)
    finally:
        plt.close(fig)


def _pale(colour: str, k: float = 0.3) -> tuple[float, float, float]:
    """``colour`` mixed with white (``k`` of the colour), opaque."""
    from matplotlib import colors

    r, g, b = colors.to_rgb(colour)
    return (1 - k + k * r, 1 - k + k * g, 1 - k + k * b)


def _faces(o: TwinObject) -> npt.NDArray[np.int64]:
    return np.arange(len(o.triangles) * 3, dtype=np.int64).reshape(-1, 3)
