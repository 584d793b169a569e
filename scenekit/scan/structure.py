"""Structure from a registered cloud: floor, ceiling, walls (thin quads), openings, clutter boxes.

Steps (thresholds in :class:`~scenekit.scan.config.StructureConfig`):

1. iterative RANSAC planes (Open3D ``segment_plane``, seeded) on a voxel cloud;
2. horizontal planes -> floor (lowest) and ceiling (highest); vertical planes -> wall faces,
   snapped to the dominant (Manhattan) axes when most wall area agrees, kept as they are
   otherwise; faces split where their points leave a gap;
3. faces with opposite normals a plausible wall thickness apart are one wall (centre plane,
   thickness measured along the stretches where both sides were seen); a face seen from
   one side only is a wall whose centre lies half the default thickness behind it; wall
   ends are snapped to the walls they meet;
4. openings by visibility: a wall cell is open when most rays that cross the wall plane there
   end well beyond the wall (seen *through*); cells no ray crosses stay wall (occlusion never
   makes an opening); open regions touching the floor and tall enough are doors, others windows;
5. the rest (off every plane, above the floor, below the ceiling) clustered by DBSCAN into
   ``furniture`` boxes aligned with the walls.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree

from scenekit.scan.closed_doors import closed_doors
from scenekit.scan.config import StructureConfig
from scenekit.scan.footprint import Footprint, column_bottoms, seen_through
from scenekit.scan.geometry import (
    F64,
    FACE_CLEAR_M,
    I64,
    Rect,
    box_mesh,
    merge_meshes,
    polygon_distance,
    quad_mesh,
    wall_quad,
    wall_rectangles,
)
from scenekit.scan.panes import grown_to_pane
from scenekit.scan.reveals import reveal_depth, seen_side
from scenekit.scan.rooms import RoomModel, RoomPlan, room_plan

__all__ = ["Structure", "WallModel", "extract_structure"]


@dataclass
class _Face:
    normal: F64  # unit, horizontal, towards the sensor
    offset: float  # n . p = offset on the plane
    u0: float
    u1: float
    z0: float
    z1: float
    count: int
    points: F64
    views: F64 | None = None  # the sensor position that saw each point

    def along(self, normal: F64) -> tuple[float, float, float]:
        """(offset, u0, u1) [m] of this face's points measured with another face's
        ``normal``: two faces fitted a degree apart, 15 m from the origin, would otherwise
        differ by 25 cm in offset and extent where they actually stand."""
        u = self.points @ np.array([-normal[1], normal[0], 0.0])
        return (
            float(np.median(self.points @ normal)),
            float(np.percentile(u, 0.5)),
            float(np.percentile(u, 99.5)),
        )


@dataclass
class WallModel:
    """A reconstructed wall: centre plane ``normal . p = offset``, extent along ``direction``."""

    normal: F64
    offset: float
    u0: float
    u1: float
    thickness: float
    both_faces: bool
    openings: list[tuple[str, Rect]] = field(default_factory=list)
    exterior: bool | None = None
    """Whether the wall bounds the building (floor on one side only); None: not decided."""
    top_z: float | None = None
    """Height the wall rises to [m]: the higher ceiling of the rooms on its two sides."""
    rooms: list[str] = field(default_factory=list)
    """The rooms on either side (named by their ceiling objects); empty: one room only."""
    closed: list[Rect] = field(default_factory=list)
    """The door openings seen closed (a leaf recessed into the wall): always a door quad."""
    thickness_from_reveals: bool = False
    """Seen from one side, its thickness is its openings' deepest jamb (not the default)."""

    @property
    def direction(self) -> F64:
        """Unit vector along the wall (normal turned by +90 deg)."""
        return np.array([-self.normal[1], self.normal[0], 0.0])

    @property
    def origin(self) -> F64:
        """The centre-plane point at u = 0, z = 0."""
        result: F64 = self.normal * self.offset
        return result

    def length(self) -> float:
        """Length [m]."""
        return self.u1 - self.u0


@dataclass
class Structure:
    """The result: named objects and what was found."""

    objects: dict[str, tuple[str, F64, I64]]
    walls: list[WallModel]
    wall_names: dict[str, WallModel]
    floor_z: float
    ceiling_z: float
    manhattan: bool
    yaw_deg: float
    planes: int
    clutter_points: int
    # Poisson clutter: name -> triangles before/after, hausdorff_m, rms_m [m] of simplification
    clutter_meshes: dict[str, dict[str, float]] = field(default_factory=dict)
    ceiling_inferred: str | None = None
    """Why the ceiling height is inferred (None: a ceiling plane was observed)."""
    sensor_z: float | None = None
    """Highest sensor position [m] (from the view origins)."""
    wall_top_z: float | None = None
    """Highest wall return inside the building [m] (99.5th percentile of the wall planes)."""
    rooms: list[tuple[str, RoomModel]] = field(default_factory=list)
    """The rooms of the plan and their ceilings (object name of the ceiling over each)."""


def _horizontal(v: F64) -> F64:
    w = np.array([v[0], v[1], 0.0])
    n = np.linalg.norm(w)
    result: F64 = w / n if n > 0 else w
    return result


def ransac_plane(cloud: Any, distance_m: float, iterations: int) -> tuple[F64, I64]:
    """Open3D's RANSAC plane ``(a, b, c, d)`` and inlier indices, run on one thread.

    Threaded, Open3D hands random samples to iterations and stops early in the order its
    threads happen to run, so even a seeded run (``o3d.utility.random.seed``) picks another
    plane with another thread count or load. On one thread the seed decides alone.
    """
    from scenekit.o3d import serial_open3d

    with serial_open3d():
        model, inliers = cloud.segment_plane(
            distance_threshold=distance_m, ransac_n=3, num_iterations=iterations
        )
    return np.asarray(model, dtype=np.float64), np.asarray(inliers, dtype=np.int64)


def _ransac_planes(
    points: F64, cfg: StructureConfig, view_origins: F64 | None = None
) -> list[tuple[F64, float, npt.NDArray[np.int64]]]:
    """Planes (unit normal, offset [m], inlier indices) found one after another, largest first.

    With ``view_origins`` (the sensor position that saw each point), the far faces of the
    walls found are searched for afterwards (:func:`~scenekit.scan.far_faces.far_faces`).
    """
    from scenekit.o3d import import_open3d

    o3d = import_open3d()
    o3d.utility.random.seed(cfg.seed)
    full = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    full.estimate_normals(o3d.geometry.KDTreeSearchParamKNN(16))
    normals = np.asarray(full.normals)
    cos_ok = np.cos(np.radians(cfg.normal_tol_deg))
    remaining = np.arange(len(points))
    # inliers of a failed plane seed no more planes but may still join a later one: a level
    # LiDAR's rings make a "plane" at its own height across every wall, whose normals do not
    # agree; deleting its inliers took the walls' points in that band with it
    deferred = np.zeros(0, dtype=np.int64)
    out: list[tuple[F64, float, npt.NDArray[np.int64]]] = []
    failures = 0
    # a few failed rounds (clutter) end the search, unless much of the cloud is still
    # unexplained: a large storey's last walls come after its table tops
    rest_needed = cfg.plane_search_rest_share * len(points)
    while (
        len(remaining) >= cfg.min_plane_points
        and len(out) < cfg.max_planes
        and failures < cfg.max_plane_failures
        and (failures < 5 or len(remaining) + len(deferred) > rest_needed)
    ):
        cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points[remaining]))
        model, inl = ransac_plane(cloud, cfg.ransac_distance_m, cfg.ransac_iterations)
        a, b, c, d = (float(x) for x in model)
        n = np.array([a, b, c])
        scale = float(np.linalg.norm(n))
        n = n / scale
        # inliers must also agree in normal: a strip of a crossing wall is not this plane
        agree = np.abs(normals[remaining[inl]] @ n) > cos_ok
        if int(agree.sum()) < cfg.min_plane_points:
            failures += 1
            if len(inl) >= cfg.min_plane_points:
                deferred = np.concatenate([deferred, remaining[inl]])
                remaining = np.delete(remaining, inl)
            continue
        pool = np.concatenate([remaining, deferred])
        near = np.abs(points[pool] @ n + d / scale) <= cfg.ransac_distance_m
        good = near & (np.abs(normals[pool] @ n) > cos_ok)
        out.append((n, -d / scale, np.sort(pool[good])))
        k = len(remaining)
        remaining, deferred = remaining[~good[:k]], deferred[~good[k:]]
    remaining = np.sort(np.concatenate([remaining, deferred]))
    if view_origins is not None and cfg.find_far_faces:
        from scenekit.scan.far_faces import far_faces

        more, remaining = far_faces(points, normals, remaining, out, view_origins, cfg)
        out += more
    return out


# a face this long [m] that rises above _ABOVE_FURNITURE_M [m] over the floor along most of
# its length is a wall even where no ceiling was seen over it (shelves are 0.8-1.2 m long)
_LONG_FACE_M = 2.5
_ABOVE_FURNITURE_M = 2.0


def _dominant_yaw(
    faces: list[tuple[F64, int]], tol: float = np.radians(6.0)
) -> tuple[float, float]:
    """Dominant wall axis angle [rad] in [0, pi/2) and the weight share near it.

    The axis most wall area agrees with (within ``tol``), then the weighted mean of the
    faces near it: a wing built at 28 deg to the main block must not pull the main axes off
    (a mean over every face would), nor be snapped onto them.
    """
    ang = np.array([np.arctan2(n[1], n[0]) for n, _ in faces]) % (np.pi / 2)
    w = np.array([c for _, c in faces], dtype=float)

    def gap(a: F64, b: float) -> F64:
        d = np.abs(a - b) % (np.pi / 2)
        result: F64 = np.minimum(d, np.pi / 2 - d)
        return result

    support = [float(w[gap(ang, a) < tol].sum()) for a in ang]
    best = float(ang[int(np.argmax(support))])
    near = gap(ang, best) < tol
    z = (w[near] * np.exp(4j * ang[near])).sum()
    yaw = float(np.angle(z) / 4.0) % (np.pi / 2)
    share = float(w[gap(ang, yaw) < tol].sum() / w.sum())
    return yaw, share


def _split_face(normal: F64, pts: F64, cfg: StructureConfig, origins: F64 | None) -> list[_Face]:
    """Split a vertical plane's points where they leave a gap, and by the side they were seen
    from (a surface is seen from one side: a thin wall's two faces can share one RANSAC band);
    each face's normal points towards its viewers."""
    u_axis = np.array([-normal[1], normal[0], 0.0])
    u = pts @ u_axis
    order = np.argsort(u)
    us = u[order]
    cuts = np.nonzero(np.diff(us) > cfg.wall_gap_m)[0]
    parts: list[tuple[npt.NDArray[np.int64], F64]] = []
    for idx in np.split(order, cuts + 1):
        if origins is None:
            parts.append((idx, normal.copy()))
            continue
        front = ((origins[idx] - pts[idx]) @ normal) >= 0
        parts += [(idx[front], normal.copy()), (idx[~front], -normal)]
    faces: list[_Face] = []
    for idx, n in parts:
        seg = pts[idx]
        if len(seg) < cfg.min_plane_points // 3:
            continue
        su = seg @ np.array([-n[1], n[0], 0.0])
        faces.append(
            _Face(
                normal=n,
                offset=float(np.median(seg @ n)),
                u0=float(np.percentile(su, 0.5)),
                u1=float(np.percentile(su, 99.5)),
                z0=float(np.percentile(seg[:, 2], 0.5)),
                z1=float(np.percentile(seg[:, 2], 99.5)),
                count=len(seg),
                points=seg,
                views=None if origins is None else origins[idx],
            )
        )
    return faces


def _is_exterior(wall: WallModel, floor: cKDTree | None, probe_m: float = 0.6) -> bool | None:
    """Floor on one side of the wall only (it bounds the building), or on both (interior).

    Probes ``probe_m`` [m] beyond each face at points along the wall look for observed floor
    within 0.3 m; a side with floor at under 20 % of its probes is outside. None when
    neither side has floor (nothing to decide from).
    """
    if floor is None or wall.length() <= 0:
        return None
    u = np.linspace(wall.u0, wall.u1, 12)[1:-1]
    sides = [float(np.mean(has)) for has in _floor_beside(wall, floor, u, (probe_m,))]
    if max(sides) < 0.2:
        return None
    return min(sides) < 0.2


def _floor_beside(
    wall: WallModel, floor: cKDTree, u: F64, depths: tuple[float, ...]
) -> tuple[npt.NDArray[np.bool_], npt.NDArray[np.bool_]]:
    """Whether observed floor lies within 0.3 m of a probe ``depth`` [m] beyond the +normal
    face and the -normal face of ``wall`` at each ``u`` along it (any of ``depths``)."""
    base = wall.origin[:2] + u[:, None] * wall.direction[:2]
    sides = []
    for sign in (1.0, -1.0):
        found = np.zeros(len(u), dtype=bool)
        for d in depths:
            probes = base + sign * (0.5 * wall.thickness + d) * wall.normal[:2]
            found |= np.asarray(floor.query_ball_point(probes, r=0.3, return_length=True)) > 0
        sides.append(found)
    return sides[0], sides[1]


def _split_at_shell(
    walls: list[WallModel],
    floor: cKDTree | None,
    cfg: StructureConfig,
    *,
    min_run_m: float = 1.5,
    step_m: float = 0.25,
    probe_m: float = 0.6,
) -> list[WallModel]:
    """Split a wall measured from both sides where an end of it runs on as the building's shell.

    A partition and the exterior wall in line with it (a corridor's side wall running on
    along a link, outdoors behind it) are one plane to the scan, and as one wall they get
    one material, the partition's. Where at least ``min_run_m`` [m] at one end (give or take
    the last half metre, whose probes may reach round a corner) has floor seen on one side
    only (probes ``probe_m`` and 2.5x that beyond each face, every ``step_m``) and most of
    the rest on both, that end is a wall of its own, seen from one side: its seen face stays,
    its thickness is ``default_wall_thickness_m`` (not measured). Only a wall measured
    thinner than that is split: a thin partition is not the shell, but a thick wall that
    bounds one room and divides two others is one wall, whose measured thickness holds for
    all of it.
    """
    if floor is None:
        return walls
    out: list[WallModel] = []
    for w in walls:
        n_steps = int(w.length() // step_m)
        thin = w.thickness < cfg.default_wall_thickness_m
        if not w.both_faces or not thin or w.length() < 2 * min_run_m or n_steps < 4:
            out.append(w)
            continue
        u = w.u0 + step_m * (np.arange(n_steps) + 0.5)
        # a side has floor if a probe finds some at probe_m or 2.5x as far (furniture in a
        # room's corner hides the floor next to the wall, not a metre beyond it)
        has = _floor_beside(w, floor, u, (probe_m, 2.5 * probe_m))
        both = has[0] & has[1]
        pieces = [w]
        for at_end in (True, False):
            order = np.arange(n_steps)[::-1] if at_end else np.arange(n_steps)
            for side, sign in ((0, 1.0), (1, -1.0)):
                only = has[side] & ~has[1 - side]
                # the last probes may reach round the corner into the next room's floor
                skip = next((k for k in range(3) if only[order[k]]), 3)
                tail = only[order[skip:]]
                run = skip + (int(np.argmin(tail)) if not tail.all() else len(tail))
                rest = order[run:]
                if run * step_m < min_run_m or not len(rest) or both[rest].mean() < 0.5:
                    continue
                cut = (
                    float(u[order[run - 1]] - 0.5 * step_m)
                    if at_end
                    else float(u[order[run - 1]] + 0.5 * step_m)
                )
                face = w.offset + sign * 0.5 * w.thickness  # the face the sensor saw
                shell = replace(
                    w,
                    offset=face - sign * 0.5 * cfg.default_wall_thickness_m,
                    thickness=cfg.default_wall_thickness_m,
                    both_faces=False,
                    u0=cut if at_end else w.u0,
                    u1=w.u1 if at_end else cut,
                    openings=[],
                    rooms=list(w.rooms),
                    closed=[],
                )
                if at_end:  # w keeps the rest
                    w.u1 = cut
                else:
                    w.u0 = cut
                pieces.append(shell)
                break
        out.extend(pieces)
    return out


def _end_xy(w: WallModel, u: float) -> F64:
    """The point of ``w``'s centre line at ``u`` [m], in plan (x, y)."""
    result: F64 = (w.origin + u * w.direction)[:2]
    return result


def _footprint(w: WallModel) -> F64:
    """``w``'s footprint in plan: the (4,2) rectangle of its extent and thickness [m]."""
    side = 0.5 * w.thickness * w.normal[:2]
    a, b = _end_xy(w, w.u0), _end_xy(w, w.u1)
    return np.array([a - side, b - side, b + side, a + side])


def _close_corners(
    walls: list[WallModel], floor: cKDTree | None, reach_m: float, free_m: float = 0.3
) -> int:
    """Extend free ends of the building's shell to the corner they were cut short of.

    The shell of a storey is closed, but its corners are the parts a scan sees worst (at
    grazing incidence, behind furniture, from far away): an exterior wall may stop a metre or
    two short of the wall it meets. An end of an exterior wall is free when no other wall's
    footprint lies within ``free_m`` [m] of it. It is extended to where its centre line meets
    that of a wall at 30 deg or more to it, when the meeting point lies at most ``reach_m``
    [m] beyond the free end and within or at most ``reach_m`` beyond the other wall's extent
    (which then reaches it too). The nearest such corner wins. The floor is no guide there:
    a corner is where a scan sees the least of it. Openings in the new part are found from
    the rays like anywhere else. Returns the ends extended.
    """
    if floor is None or reach_m <= 0:
        return 0
    extended = 0
    for w in walls:
        for end, sign in (("u0", -1.0), ("u1", 1.0)):
            u_end = float(getattr(w, end))
            p = _end_xy(w, u_end)[None, :]
            if any(polygon_distance(p, _footprint(o))[0] <= free_m for o in walls if o is not w):
                continue
            if _is_exterior(w, floor) is not True:
                continue
            best: tuple[float, WallModel, float, float] | None = None
            for o in walls:
                if o is w or abs(float(o.direction @ w.direction)) > np.cos(np.radians(30.0)):
                    continue
                u_hit = _meeting_u(w, o)
                s = 0.0 if u_hit is None else u_hit - u_end
                if not 0.0 < sign * s <= reach_m:
                    continue
                u_o = float(_end_xy(w, u_end + s) @ o.direction[:2])
                beyond = max(o.u0 - u_o, u_o - o.u1, 0.0)
                if beyond > reach_m:
                    continue
                if best is None or abs(s) < abs(best[0]):
                    best = (s, o, u_o, beyond)
            if best is None:
                continue
            s, o, u_o, beyond = best
            setattr(w, end, u_end + s)
            if beyond > 0:
                if u_o < o.u0:
                    o.u0 = u_o
                else:
                    o.u1 = u_o
            extended += 1
    return extended


def _levels(
    z_plane: float, idx: npt.NDArray[np.int64], points: F64, min_points: int, gap_m: float = 0.04
) -> list[tuple[float, npt.NDArray[np.int64]]]:
    """A horizontal RANSAC plane split into its height levels [m].

    A plane tilted within the tolerance can take inliers from two ceilings a few cm apart in
    rooms metres apart (3.10 m here, 3.35 m there); its inliers then fall into separate
    height clusters, each a level of its own at its median height. One cluster: unchanged.
    """
    z = points[idx, 2]
    order = np.argsort(z, kind="stable")
    cuts = np.flatnonzero(np.diff(z[order]) > gap_m) + 1
    middle = float(np.median(z))
    # the plane's height at the origin is its height only when it is level: a plane fitted
    # a degree off through a ceiling 10 m away is off by centimetres there
    level_z = z_plane if abs(middle - z_plane) <= 0.02 else middle
    if len(cuts) == 0:
        return [(level_z, idx)]
    parts = [p for p in np.split(order, cuts) if len(p) >= min_points]
    if len(parts) <= 1:
        return [(level_z, idx)]
    return [(float(np.median(z[p])), np.sort(idx[p])) for p in parts]


def _floor_height(
    big: list[tuple[float, npt.NDArray[np.int64]]],
    points: F64,
    sensor_z: float | None,
    view_origins: F64 | None,
) -> float:
    """The floor [m]: the plane below the sensor the robot stands on (most returns under its
    path), not merely the lowest one (terrain outside, seen through windows, can be lower)."""
    below = [(z, idx) for z, idx in big if sensor_z is None or z < sensor_z]
    if view_origins is None or len(below) == 1:
        return min(z for z, _ in below)
    path = cKDTree(np.unique(np.round(view_origins[:, :2], 1), axis=0))
    best: tuple[int, float] | None = None
    for z, idx in below:
        near = path.query(points[idx, :2], distance_upper_bound=1.0)[0]
        under = int(np.isfinite(near).sum())
        if best is None or under > best[0] or (under == best[0] and z < best[1]):
            best = (under, z)
    assert best is not None
    return best[1]


def _wall_top(
    points: F64,
    vertical: list[tuple[F64, npt.NDArray[np.int64]]],
    building: Footprint,
) -> float | None:
    """Highest wall return inside the building [m]: 99.5th percentile of vertical-plane points."""
    zs = [points[idx, 2] for _, idx in vertical]
    if not zs:
        return None
    pts = points[np.concatenate([idx for _, idx in vertical])]
    inside = building.contains(pts[:, :2])
    if inside.sum() < 10:
        return None
    return float(np.percentile(pts[inside, 2], 99.5))


def _ceiling(
    big: list[tuple[float, npt.NDArray[np.int64]]],
    floor_z: float,
    sensor_z: float | None,
    wall_top_z: float | None,
    cfg: StructureConfig,
) -> tuple[float, str | None]:
    """Ceiling height [m], and why it is inferred (None when a ceiling plane was observed).

    A ceiling is a large horizontal plane above the sensor path and not below the walls'
    observed tops (a table top seen from below is neither). When none is seen (a level
    LiDAR rarely reaches the ceiling), the ceiling is put at the higher of the wall tops and
    ``floor + storey_height_prior_m``.
    """
    from scenekit.errors import ScenekitError

    if not cfg.infer_ceiling:
        above = [z for z, _ in big if z > floor_z + 0.05]
        if not above:
            raise ScenekitError(
                "found no ceiling plane in the cloud",
                hint="set structure.infer_ceiling = true, or lower structure.min_plane_points",
            )
        return max(above), None
    lowest = floor_z + 0.5
    if sensor_z is not None:
        lowest = max(lowest, sensor_z + cfg.ceiling_above_sensor_m)
    if wall_top_z is not None:
        lowest = max(lowest, wall_top_z - 0.15)
    seen = [z for z, _ in big if z >= lowest]
    if seen:
        return max(seen), None
    prior = floor_z + cfg.storey_height_prior_m
    parts = [f"floor + storey_height_prior_m = {prior:.2f} m"]
    z = prior
    if wall_top_z is not None:
        parts.append(f"highest wall return {wall_top_z:.2f} m")
        z = max(z, wall_top_z)
    if sensor_z is not None:
        parts.append(f"sensor at {sensor_z:.2f} m")
        z = max(z, sensor_z + cfg.ceiling_above_sensor_m)
    why = f"no ceiling plane seen above the sensor; put at {z:.2f} m from " + ", ".join(parts)
    return z, why


def _local_ceiling(
    face: _Face, high: list[tuple[float, cKDTree]], need_top: float, cover_z: float
) -> tuple[float, float]:
    """(height a face must reach, height its top coverage is measured at) [m]: below the
    lowest ceiling plane seen within 0.6 m of the face; the storey-wide values otherwise."""
    if not high:
        return need_top, cover_z
    n = max(2, int(np.ceil((face.u1 - face.u0) / 0.5)) + 1)
    d = np.array([-face.normal[1], face.normal[0]])
    base = face.normal[:2] * face.offset
    line = base[None, :] + np.linspace(face.u0, face.u1, n)[:, None] * d[None, :]
    near = [z for z, tree in high if any(len(h) for h in tree.query_ball_point(line, 0.6))]
    if not near:
        return need_top, cover_z
    z = min(near)
    return min(need_top, z - 0.35), min(cover_z, z - 0.5)


def _top_coverage(face: _Face, z_top: float, bin_m: float = 0.2) -> float:
    """Share of the face's length with points above ``z_top`` (walls reach the ceiling)."""
    u = face.points @ np.array([-face.normal[1], face.normal[0], 0.0])
    bins = np.floor((u - face.u0) / bin_m).astype(np.int64)
    n = max(1, int(np.ceil((face.u1 - face.u0) / bin_m)))
    ok = (bins >= 0) & (bins < n)
    hit = np.zeros(n, dtype=bool)
    hit[bins[ok & (face.points[:, 2] >= z_top)]] = True
    return float(hit.mean())


def _union_find(n: int, pairs: list[tuple[int, int]]) -> list[int]:
    parent = list(range(n))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for a, b in pairs:
        ra, rb = find(a), find(b)
        if ra != rb:
            parent[rb] = ra
    return [find(i) for i in range(n)]


def _drop_shadowed(faces: list[_Face], cfg: StructureConfig) -> list[_Face]:
    """Drop faces lying a few cm behind a larger same-facing face (glass, recesses)."""
    keep = []
    for i, a in enumerate(faces):
        shadowed = False
        for j, b in enumerate(faces):
            if i == j or float(a.normal @ b.normal) < 0.98 or b.count < a.count:
                continue
            a_off, a_u0, a_u1 = a.along(b.normal)
            behind = (
                b.offset - a_off
            )  # a's plane lies this far behind b's (normals face the sensor)
            overlap = min(a_u1, b.u1) - max(a_u0, b.u0)
            if cfg.merge_offset_m <= behind <= cfg.max_wall_thickness_m and overlap > 0.5 * (
                a_u1 - a_u0
            ):
                shadowed = True
                break
        if not shadowed:
            keep.append(a)
    return keep


def _drop_fronts(walls: list[WallModel], depth_m: float = 0.8) -> list[WallModel]:
    """Drop one-face walls standing up to ``depth_m`` [m] in front of a longer parallel wall
    that it overlaps by 40 % of its length at least.

    Under an inferred ceiling a shelf's front rises above the sensor like a wall (the sensor
    never sees over it in a small room); it is shorter than the wall it stands against, in
    front of it, and only its front face is seen. Its points stay clutter.
    """
    keep = []
    for a in walls:
        front = False
        for b in walls:
            d = float(a.normal @ b.normal)
            if b is a or a.both_faces or abs(d) < 0.98 or b.length() <= a.length():
                continue
            off, u0, u1 = (a.offset, a.u0, a.u1) if d > 0 else (-a.offset, -a.u1, -a.u0)
            # a's seen face vs b's face on the same side (a's normal points at its viewers);
            # a one-face wall's slab is a default thickness and may overlap b's
            side = 1.0 if d > 0 else -1.0
            gap = side * ((off + side * 0.5 * a.thickness) - (b.offset + side * 0.5 * b.thickness))
            overlap = min(u1, b.u1) - max(u0, b.u0)
            if 0.02 <= gap <= depth_m and overlap > 0.4 * a.length():
                front = True
                break
        if not front:
            keep.append(a)
    return keep


def _adjacent_rooms(
    wall: WallModel, label_at: Any, names: dict[int, str], samples: int = 7
) -> list[str]:
    """Names of the rooms 0.3 m beyond either face of ``wall``, sampled along its length."""
    u = np.linspace(wall.u0, wall.u1, samples + 2)[1:-1]
    line = wall.origin[None, :] + u[:, None] * wall.direction[None, :]
    side = (0.5 * wall.thickness + 0.3) * wall.normal
    labels = label_at(np.concatenate([(line + side)[:, :2], (line - side)[:, :2]]))
    return sorted({names[int(k)] for k in labels if int(k) in names})


def _back_to_back(a: _Face, b: _Face, cfg: StructureConfig) -> bool:
    """Whether ``a`` and ``b`` are the two faces of one wall: opposite normals, ``b`` a
    plausible thickness behind ``a`` (away from ``a``'s viewers), overlapping by 20 cm."""
    if float(a.normal @ b.normal) > -0.98:
        return False
    b_off, b_u0, b_u1 = b.along(a.normal)
    overlap = min(a.u1, b_u1) - max(a.u0, b_u0)
    sep = a.offset - b_off
    return 0.02 < sep < cfg.max_wall_thickness_m and overlap > 0.2


def _continues(a: _Face, b: _Face, cfg: StructureConfig) -> bool:
    """Whether ``b`` lies in ``a``'s plane (same facing, within ``merge_offset_m``) and in
    line with it, at most ``doorway_max_width_m`` [m] beyond either end."""
    if float(a.normal @ b.normal) < 0.98:
        return False
    b_off, b_u0, b_u1 = b.along(a.normal)
    gap = max(b_u0 - a.u1, a.u0 - b_u1)
    return abs(a.offset - b_off) < cfg.merge_offset_m and gap <= cfg.doorway_max_width_m


def _local_thickness(
    side_a: list[_Face], side_b: list[_Face], ref: F64, bin_m: float = 0.5, min_points: int = 5
) -> float | None:
    """A wall's thickness [m] from where both its sides were seen: the median over ``bin_m``
    stretches along it of the gap between the two sides' median offsets (each stretch with
    ``min_points`` of both); None when no stretch has both.

    Measured side against side over the whole wall, a normal fitted half a degree off puts
    two sides seen at different places along the wall (the corridor side all along, the
    room side in one room) centimetres too far apart or too close: 4.5 cm on a 7.7 m
    plasterboard partition, enough to call it concrete.
    """
    axis = np.array([-ref[1], ref[0], 0.0])
    pa = np.concatenate([f.points for f in side_a])
    pb = np.concatenate([f.points for f in side_b])
    lo = float(min((pa @ axis).min(), (pb @ axis).min()))
    ba = np.floor((pa @ axis - lo) / bin_m).astype(np.int64)
    bb = np.floor((pb @ axis - lo) / bin_m).astype(np.int64)
    oa, ob = pa @ ref, pb @ ref
    ca, cb = np.bincount(ba), np.bincount(bb)
    common = [
        k for k in range(min(len(ca), len(cb))) if ca[k] >= min_points and cb[k] >= min_points
    ]
    if not common:
        return None
    return float(np.median([np.median(oa[ba == k]) - np.median(ob[bb == k]) for k in common]))


def _walls_from_faces(faces: list[_Face], cfg: StructureConfig) -> list[WallModel]:
    """Group faces into walls (opposite faces a wall thickness apart, or coplanar overlapping).

    A face lying a few centimetres *behind* a larger same-facing face it overlaps (glass set
    into the wall, a recess) is not a wall of its own and is dropped.
    """
    faces = _drop_shadowed(faces, cfg)
    pairs: list[tuple[int, int]] = []
    for i, a in enumerate(faces):
        for j in range(i + 1, len(faces)):
            b = faces[j]
            dot = float(a.normal @ b.normal)
            if abs(dot) < 0.98:
                continue
            if dot > 0:  # same facing: one face if coplanar and overlapping/adjacent
                b_off, b_u0, b_u1 = b.along(a.normal)  # b in a's frame
                overlap = min(a.u1, b_u1) - max(a.u0, b_u0)
                if abs(b_off - a.offset) < cfg.merge_offset_m and overlap > -cfg.wall_gap_m:
                    pairs.append((i, j))
            elif _back_to_back(a, b, cfg):
                pairs.append((i, j))
    roots = _union_find(len(faces), pairs)
    walls: list[WallModel] = []
    for root in sorted(set(roots)):
        members = [faces[i] for i, r in enumerate(roots) if r == root]
        ref = max(members, key=lambda f: f.count).normal
        # every face measured along the largest one's normal
        frames = {id(f): f.along(ref) for f in members}
        side_a = [f for f in members if f.normal @ ref > 0]
        side_b = [f for f in members if f.normal @ ref < 0]
        off_a = float(
            np.average([frames[id(f)][0] for f in side_a], weights=[f.count for f in side_a])
        )
        u0 = min(frames[id(f)][1] for f in members)
        u1 = max(frames[id(f)][2] for f in members)
        if side_b:
            off_b = float(
                np.average([frames[id(f)][0] for f in side_b], weights=[f.count for f in side_b])
            )
            local = _local_thickness(side_a, side_b, ref)
            thickness = abs(off_a - off_b if local is None else local)
            centre = 0.5 * (off_a + off_b)
            both = True
        else:
            thickness = cfg.default_wall_thickness_m
            centre = off_a - 0.5 * thickness
            both = False
        walls.append(
            WallModel(normal=ref, offset=centre, u0=u0, u1=u1, thickness=thickness, both_faces=both)
        )
    return walls


def _merge_doorways(walls: list[WallModel], cfg: StructureConfig) -> list[WallModel]:
    """Join collinear walls whose ends are at most ``doorway_max_width_m`` apart.

    A level LiDAR rarely sees the lintel above an open doorway, so the wall's face breaks
    there and becomes two walls; joined, the doorway is found as an opening of one wall.
    Collinear: normals within 2 deg, centre planes within ``merge_offset_m``. The joined wall
    is measured if either part was, and then has the measured parts' length-weighted
    thickness: a part seen from one side only has a default thickness, not evidence (its
    0.2 m on a third of a 0.15 m partition made it 0.166 m, over the plasterboard limit).
    A part seen from one side keeps its face where it was seen.
    """
    cos_tol = np.cos(np.radians(2.0))
    out: list[WallModel] = []
    for w in sorted(
        walls, key=lambda x: (round(float(np.arctan2(x.normal[1], x.normal[0])), 2), x.u0)
    ):
        merged = False
        for o in out:
            d = float(o.normal @ w.normal)
            if abs(d) < cos_tol:
                continue
            # w in o's frame (flip it when its normal points the other way)
            off, u0, u1 = (w.offset, w.u0, w.u1) if d > 0 else (-w.offset, -w.u1, -w.u0)
            if abs(off - o.offset) > cfg.merge_offset_m:
                continue
            gap = max(u0 - o.u1, o.u0 - u1)
            if gap > cfg.doorway_max_width_m:
                continue
            la, lb = o.length(), u1 - u0
            if o.both_faces == w.both_faces:
                t = (o.thickness * la + w.thickness * lb) / max(la + lb, 1e-9)
            else:
                t = o.thickness if o.both_faces else w.thickness
            # a one-sided part's seen face is half its thickness in front of its centre
            off += 0.0 if w.both_faces else np.sign(d) * 0.5 * (w.thickness - t)
            o_off = o.offset + (0.0 if o.both_faces else 0.5 * (o.thickness - t))
            o.thickness = t
            o.both_faces = o.both_faces or w.both_faces
            o.offset = (o_off * la + off * lb) / max(la + lb, 1e-9)
            o.u0, o.u1 = min(o.u0, u0), max(o.u1, u1)
            merged = True
            break
        if not merged:
            out.append(w)
    return out


def _wall_order(w: WallModel) -> tuple[float, float, float]:
    """Naming order: longest first, then by direction and offset, rounded to 1 cm / 1 deg so
    float noise cannot swap two walls of (nearly) equal length."""
    angle = float(np.degrees(np.arctan2(w.normal[1], w.normal[0]))) % 360.0
    return (-round(w.length(), 2), round(angle), round(w.offset, 2))


def _meeting_u(w: WallModel, o: WallModel) -> float | None:
    """Where ``w``'s centre line meets ``o``'s centre plane, as ``u`` along ``w`` [m] (None:
    parallel)."""
    denom = float(o.normal @ w.direction)
    if abs(denom) < 1e-6:
        return None
    return (o.offset - float(o.normal @ w.origin)) / denom


def _snap_ends(walls: list[WallModel], reach: float) -> None:
    """Extend/trim each wall end to the centre line of a perpendicular wall it meets."""
    for w in walls:
        for end in ("u0", "u1"):
            u = getattr(w, end)
            best: float | None = None
            for o in walls:
                if o is w or abs(float(o.normal @ w.normal)) > 0.2:
                    continue
                u_hit = _meeting_u(w, o)
                if u_hit is None or abs(u_hit - u) > reach:
                    continue
                # the meeting point must lie on o (within reach of its extent)
                v_on_o = float((w.origin + u_hit * w.direction) @ o.direction)
                if not (o.u0 - reach <= v_on_o <= o.u1 + reach):
                    continue
                if best is None or abs(u_hit - u) < abs(best - u):
                    best = u_hit
            if best is not None:
                setattr(w, end, best)


def _openings(
    wall: WallModel,
    cloud: F64,
    ray_origins: F64,
    z0: float,
    z1: float,
    cfg: StructureConfig,
    empty: tuple[F64, F64] | None = None,
) -> list[tuple[str, Rect]]:
    """Open regions of ``wall``: cells most crossing rays pass through (visibility reasoning).

    ``empty`` (origins, far ends) are rays that came back with nothing; one crossing the wall
    steeply (within 60 deg of its normal) is a ray the wall would have returned, so it
    votes "through". At grazing incidence a real wall returns nothing too: those do not vote.
    """
    from scipy import ndimage

    n, d = wall.normal, wall.offset
    do = ray_origins @ n - d
    dp = cloud @ n - d
    half = 0.5 * wall.thickness + 0.05
    u_axis = wall.direction
    g = cfg.grid_m
    nu = max(1, int(np.ceil(wall.length() / g)))
    nz = max(1, int(np.ceil((z1 - z0) / g)))
    through = np.zeros((nu, nz))
    hit = np.zeros((nu, nz))
    # rays that cross the centre plane and end well beyond the far face
    cross = (np.sign(do) != np.sign(dp)) & (np.abs(dp) > half) & (np.abs(do) > half)
    cu = np.zeros(0)
    cz = np.zeros(0)
    # where each passing ray is inside the slab: its extremes over both faces bound the
    # opening (a steep ray under a lintel touches it at one face, lower at the centre)
    reach = np.zeros((4, 0))  # u min, u max, z min, z max
    if cross.any():
        cu, cz, reach = _slab_reach(ray_origins[cross], cloud[cross], do[cross], dp[cross], wall)
        _vote(through, cu - wall.u0, cz - z0, g)
    if empty is not None and len(empty[0]):
        eo, ep = empty
        edo, edp = eo @ n - d, ep @ n - d
        ray = ep - eo
        steep = np.abs(ray @ n) >= 0.5 * np.linalg.norm(ray, axis=1)
        ecross = (np.sign(edo) != np.sign(edp)) & (np.abs(edo) > half) & steep
        if ecross.any():
            eu, ez, _ = _slab_reach(eo[ecross], ep[ecross], edo[ecross], edp[ecross], wall)
            _vote(through, eu - wall.u0, ez - z0, g)
            # they vote, but do not place the edges: dropouts make empty rays through solid
            # wall too (placing edges with them, window recall fell 0.2 -> 0 on seed 0)
    on = np.abs(dp) <= half
    hu = cloud[on] @ u_axis
    hz = cloud[on][:, 2]
    # returns well inside the slab, off both face planes: the reveal of an opening (jambs,
    # lintel soffit, sill), which lie on its edges
    hd = dp[on]
    reveal = np.abs(hd) < 0.5 * wall.thickness - FACE_CLEAR_M
    _vote(hit, hu - wall.u0, hz - z0, g)
    total = through + hit
    open_ = (total >= 2) & (through >= cfg.opening_min_through * np.maximum(total, 1))
    open_ = ndimage.binary_closing(open_, structure=np.ones((3, 3)), iterations=1)
    open_ = ndimage.binary_opening(open_, structure=np.ones((2, 2)))
    labels, _count = ndimage.label(open_)
    out: list[tuple[str, Rect]] = []
    for sl in ndimage.find_objects(labels):
        if sl is None:
            continue
        su, sz = sl
        rect = Rect(
            wall.u0 + su.start * g,
            wall.u0 + su.stop * g,
            z0 + sz.start * g,
            min(z1, z0 + sz.stop * g),
        )
        # sub-cell edges: the extreme crossings of see-through rays near the cell box
        m = 3 * g  # cells at the edge may lack the votes to be open: look 3 cells beyond
        near = (cu > rect.u0 - m) & (cu < rect.u1 + m) & (cz > rect.z0 - m) & (cz < rect.z1 + m)
        if near.sum() >= 20:
            lo_u = float(np.percentile(reach[0, near], 0.2))
            hi_u = float(np.percentile(reach[1, near], 99.8))
            lo_z = float(np.percentile(reach[2, near], 0.2))
            hi_z = float(np.percentile(reach[3, near], 99.8))
            # halfway to the nearest wall return beyond each edge (the sensor's sampling gap)
            rows = (hz > lo_z) & (hz < hi_z)
            # the lintel and sill are looked for away from the jambs (their returns line
            # the opening's sides at every height)
            inset = 0.1 * (hi_u - lo_u)
            cols = (hu > lo_u + inset) & (hu < hi_u - inset)
            m_lo_u = rows & (hu <= lo_u) & (hu > lo_u - 5 * g)
            m_hi_u = rows & (hu >= hi_u) & (hu < hi_u + 5 * g)
            m_lo_z = cols & (hz <= lo_z) & (hz > lo_z - 5 * g)
            m_hi_z = cols & (hz >= hi_z) & (hz < hi_z + 5 * g)
            t = wall.thickness
            lo_u = _halfway(lo_u, hu[m_lo_u], -1, _across(hu, hd, m_lo_u & reveal, t))
            hi_u = _halfway(hi_u, hu[m_hi_u], +1, _across(hu, hd, m_hi_u & reveal, t))
            lo_z = _halfway(lo_z, hz[m_lo_z], -1, _across(hz, hd, m_lo_z & reveal, t))
            hi_z = _halfway(hi_z, hz[m_hi_z], +1, _across(hz, hd, m_hi_z & reveal, t))
            cell_top = min(z1, z0 + sz.stop * g)
            if cell_top > hi_z + g:
                # above the highest returning ray, rays to the sky (empty) opened the cells:
                # the opening reaches their top when no wall return lies in between
                gap = cols & (hz > hi_z + 0.5 * g) & (hz < cell_top - 0.5 * g) & ~reveal
                if int(gap.sum()) < 10:
                    above = cols & (hz >= cell_top - 0.5 * g) & (hz < cell_top + 5 * g)
                    hi_z = _halfway(cell_top, hz[above], +1, _across(hz, hd, above & reveal, t))
            rect = Rect(float(lo_u), float(hi_u), float(max(lo_z, z0)), float(min(hi_z, z1)))
        else:  # no passing returns (open land behind): snap the cell edges onto a reveal
            rows = (hz > rect.z0) & (hz < rect.z1)
            inset = 0.1 * (rect.u1 - rect.u0)
            cols = (hu > rect.u0 + inset) & (hu < rect.u1 - inset)
            t = wall.thickness
            rect = Rect(
                _onto_reveal(rect.u0, hu, hd, rows & reveal, t, 2 * g),
                _onto_reveal(rect.u1, hu, hd, rows & reveal, t, 2 * g),
                max(z0, _onto_reveal(rect.z0, hz, hd, cols & reveal, t, 2 * g)),
                min(z1, _onto_reveal(rect.z1, hz, hd, cols & reveal, t, 2 * g)),
            )
        # a level sensor sees a doorway only up to its own visibility, never the lintel: an
        # opening on the floor with no wall return above it is a door of typical height
        inset = 0.1 * (rect.u1 - rect.u0)  # away from the jambs' stray returns
        cols = (hu > rect.u0 + inset) & (hu < rect.u1 - inset)
        top_unseen = int(np.sum(cols & (hz > rect.z1 + 0.05))) < 10
        # an opening cut off by the top of the sensor's view may show as a thin band only
        low = rect.z1 - rect.z0 < (2 * g if top_unseen else cfg.opening_min_height_m)
        if rect.u1 - rect.u0 < cfg.opening_min_width_m or low:
            continue
        # keep a margin from the wall ends (corners are not openings)
        if rect.u0 < wall.u0 + 0.05 or rect.u1 > wall.u1 - 0.05:
            continue
        on_floor = rect.z0 <= z0 + cfg.door_max_sill_m
        if not on_floor:  # a window: as far as its pane, where few rays reached
            bounds = Rect(wall.u0 + 0.05, wall.u1 - 0.05, z0 + cfg.door_max_sill_m, z1)
            rect = grown_to_pane(rect, hu, hz, hd, wall.thickness, bounds)
        if on_floor and rect.z1 - rect.z0 < cfg.door_min_height_m:
            # glass: above a doorway's open lower part, a pane inside the slab returns every
            # other ray, so the cells there do not read open; the pane's top is the door's
            pane = cols & reveal & (hz > rect.z1) & (hz < z0 + 2.6)
            above = cols & (hz > rect.z1) & (hz < z0 + 2.6)
            if int(pane.sum()) >= 20 and pane.sum() >= 0.6 * above.sum():
                rect = Rect(rect.u0, rect.u1, rect.z0, float(np.percentile(hz[pane], 98)))
        is_door = on_floor and (rect.z1 - rect.z0 >= cfg.door_min_height_m or top_unseen)
        if is_door:
            top = rect.z1
            if top_unseen:  # the rays went no higher, the doorway does
                top = max(top, min(z1, z0 + cfg.door_height_m))
            rect = Rect(rect.u0, rect.u1, z0, top)
        elif top_unseen and rect.z1 < z0 + cfg.door_height_m:
            # nor a window's head: it lines up with the doors' (the rays that reached the
            # opening's top saw no wall above it, so the top is higher than they went)
            rect = Rect(rect.u0, rect.u1, rect.z0, min(z1, z0 + cfg.door_height_m))
        out.append(("door" if is_door else "window", rect))
    return out


def _vote(grid: F64, u: F64, z: F64, cell_m: float) -> None:
    """Add one to ``grid``'s (u, z) cell of every (``u``, ``z``) [m, from the grid's corner]."""
    iu = np.floor(u / cell_m).astype(np.int64)
    iz = np.floor(z / cell_m).astype(np.int64)
    ok = (iu >= 0) & (iu < grid.shape[0]) & (iz >= 0) & (iz < grid.shape[1])
    np.add.at(grid, (iu[ok], iz[ok]), 1.0)


def _walked_through(
    wall: WallModel,
    openings: list[tuple[str, Rect]],
    path: F64,
    z0: float,
    z1: float,
    cfg: StructureConfig,
    width_m: float = 0.9,
) -> list[tuple[str, Rect]]:
    """Openings plus a door wherever the sensor path crosses the wall and none was found.

    Crossing a wall is the strongest evidence of a doorway there is; the rays may still have
    missed it (seen edge-on, at a distance, or never from the front). The added door is
    ``width_m`` [m] wide around the crossing, floor to ``cfg.door_height_m``; an opening on
    the floor the path goes through is a door even when its top was seen low.
    """
    side = path @ wall.normal - wall.offset
    flips = np.flatnonzero(np.sign(side[:-1]) * np.sign(side[1:]) < 0)
    out = list(openings)
    for i in flips:
        t = side[i] / (side[i] - side[i + 1])
        u = float((path[i] + t * (path[i + 1] - path[i])) @ wall.direction)
        if not wall.u0 + 0.3 < u < wall.u1 - 0.3:
            continue
        hit = [k for k, (_, r) in enumerate(out) if r.u0 - 0.15 <= u <= r.u1 + 0.15]
        if hit:
            for k in hit:
                kind, r = out[k]
                if kind == "window" and r.z0 <= z0 + cfg.door_max_sill_m:
                    out[k] = (
                        "door",
                        Rect(r.u0, r.u1, z0, max(r.z1, min(z1, z0 + cfg.door_height_m))),
                    )
            continue
        lo = max(wall.u0 + 0.05, u - 0.5 * width_m)
        hi = min(wall.u1 - 0.05, u + 0.5 * width_m)
        out.append(("door", Rect(lo, hi, z0, min(z1, z0 + cfg.door_height_m))))
    return sorted(out, key=lambda o: o[1].u0)


def _slab_reach(
    origins: F64, ends: F64, d_origin: F64, d_end: F64, wall: WallModel
) -> tuple[F64, F64, F64]:
    """Rays ``origins`` -> ``ends`` (M,3) crossing ``wall`` (signed distances ``d_origin``,
    ``d_end`` to its centre plane [m]): (u, z) where they cross the centre plane, and their
    extremes (u min, u max, z min, z max) over both faces of the slab, (4, M) [m]."""
    s = d_origin / (d_origin - d_end)
    x = origins + s[:, None] * (ends - origins)
    faces = []
    for face in (-0.5 * wall.thickness, 0.5 * wall.thickness):
        sf = (d_origin - face) / (d_origin - d_end)
        xf = origins + sf[:, None] * (ends - origins)
        faces.append((xf @ wall.direction, xf[:, 2]))
    (ua, za), (ub, zb) = faces
    reach = np.stack(
        [np.minimum(ua, ub), np.maximum(ua, ub), np.minimum(za, zb), np.maximum(za, zb)]
    )
    return x @ wall.direction, x[:, 2], reach


def _across(coord: F64, depth: F64, sel: npt.NDArray[np.bool_], thickness: float) -> F64 | None:
    """``coord`` of the selected in-slab returns when they spread across the wall's depth
    (a jamb, soffit or sill does; a glass pane or door leaf lies at one depth), else None."""
    if int(sel.sum()) < 3:
        return None
    p10, p90 = np.percentile(depth[sel], [10, 90])
    return coord[sel] if p90 - p10 >= max(0.04, 0.25 * thickness) else None


def _onto_reveal(
    edge: float, coord: F64, depth: F64, sel: npt.NDArray[np.bool_], thickness: float, reach: float
) -> float:
    """``edge`` [m] moved onto the reveal (jamb, soffit or sill) within ``reach`` [m] of it:
    the median ``coord`` of the selected in-slab returns there when they spread across the
    wall's depth (:func:`_across`); unchanged when there is none."""
    found = _across(coord, depth, sel & (np.abs(coord - edge) <= reach), thickness)
    return edge if found is None else float(np.median(found))


def _halfway(edge: float, beyond: F64, side: int, reveal: F64 | None = None) -> float:
    """Move an opening edge halfway to the closest wall return beyond it (if any); onto the
    closest ``reveal`` return when there is one (a jamb, soffit or sill is the edge itself:
    at least 3 returns, so one stray point does not decide)."""
    if reveal is not None and reveal.size >= 3:
        return float(np.sort(reveal)[-3] if side < 0 else np.sort(reveal)[2])
    if beyond.size == 0:
        return edge
    wall = float(beyond.max() if side < 0 else beyond.min())
    return 0.5 * (edge + wall)


def _clutter_boxes(
    points: F64,
    cfg: StructureConfig,
    yaw: float,
    floor_z: float,
    ceiling_z: float,
    origins: F64 | None = None,
) -> list[tuple[F64, I64, dict[str, float] | None]]:
    """DBSCAN clusters of the leftover points -> boxes aligned with the walls (``yaw`` [rad]),
    or (``cfg.clutter``) Poisson surfaces simplified to ``cfg.clutter_triangles``, with their
    simplification error (``hausdorff_m``, ``rms_m`` [m]) as the third item (None for boxes)."""
    from scenekit.o3d import import_open3d

    o3d = import_open3d()
    if len(points) < cfg.clutter_min_points:
        return []
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    labels = np.asarray(cloud.cluster_dbscan(eps=cfg.clutter_eps_m, min_points=8))
    c, s = np.cos(-yaw), np.sin(-yaw)
    rot = np.array([[c, -s], [s, c]])
    boxes: list[tuple[F64, I64, dict[str, float] | None]] = []
    flat: list[tuple[F64, F64, float, float]] = []  # box clusters, merged into objects below
    for lab in range(int(labels.max()) + 1 if labels.size else 0):
        sel = labels == lab
        pts = points[sel]
        if len(pts) < cfg.clutter_min_points:
            continue
        lo_z, hi_z = float(pts[:, 2].min()), float(pts[:, 2].max())
        if hi_z - floor_z < cfg.clutter_min_height_m:
            continue
        if lo_z < floor_z + 0.2:
            lo_z = floor_z
        xy = pts[:, :2] @ rot.T
        lo, hi = np.percentile(xy, 1, axis=0), np.percentile(xy, 99, axis=0)
        if np.any(hi - lo < 0.05):
            continue
        extent = max(float(np.max(hi - lo)), hi_z - lo_z)
        poisson = cfg.clutter == "poisson" or (
            cfg.clutter == "auto" and extent >= cfg.clutter_poisson_min_extent_m
        )
        if poisson and len(pts) >= cfg.clutter_poisson_min_points:
            from scenekit.scan.clutter import poisson_clutter

            mesh = poisson_clutter(
                pts,
                view_origins=None if origins is None else origins[sel],
                depth=cfg.clutter_poisson_depth,
                density_quantile=cfg.clutter_poisson_density_quantile,
                budget=cfg.clutter_triangles,
                seed=cfg.seed,
            )
            if mesh is not None:
                info = {
                    "triangles_before": float(mesh.triangles_before),
                    "triangles": float(len(mesh.faces)),
                    "hausdorff_m": mesh.hausdorff_m,
                    "rms_m": mesh.rms_m,
                }
                boxes.append((mesh.vertices, mesh.faces, info))
                continue
        flat.append((lo, hi, lo_z, min(hi_z, ceiling_z)))
    for lo, hi, lo_z, hi_z in _merge_parts(flat):
        centre = rot.T @ ((lo + hi) / 2)
        half = (hi - lo) / 2
        v, f = box_mesh(
            (centre[0] - half[0], centre[1] - half[1], lo_z),
            (centre[0] + half[0], centre[1] + half[1], hi_z),
            yaw=yaw,
        )
        boxes.append((v, f, None))
    return boxes


def _merge_parts(
    boxes: list[tuple[F64, F64, float, float]],
    inside: float = 0.7,
    adjacent_m: float = 0.1,
    compact: float = 1.3,
) -> list[tuple[F64, F64, float, float]]:
    """One object from its parts: a box whose footprint lies mostly (``inside``) within
    another's, one above the other, joins it (a table's legs under its top, a shelf's boards
    between its sides); so does a box beside another, at most ``adjacent_m`` [m] from it, when
    the two make one compact box (their bounding footprint at most ``compact`` times their
    footprints' sum: a level LiDAR sees a table as a leg block and, beside it, the part of the
    top its beams reached). Footprints (lo, hi) are in the wall frame [m]; heights [m].
    Objects keep the order of their first part."""
    out = [(k, *b) for k, b in enumerate(boxes)]
    merged = True
    while merged:
        merged = False
        by_size = sorted(range(len(out)), key=lambda i: -float(np.prod(out[i][2] - out[i][1])))
        for a in by_size:
            for b in by_size:
                if a == b:
                    continue
                ka, alo, ahi, az0, az1 = out[a]
                kb, blo, bhi, bz0, bz1 = out[b]
                overlap = np.clip(np.minimum(ahi, bhi) - np.maximum(alo, blo), 0.0, None)
                small = float(np.prod(bhi - blo))
                if float(np.prod(ahi - alo)) < small:
                    continue
                touching = bz0 <= az1 + 0.1 and az0 <= bz1 + 0.1
                apart = np.maximum(np.maximum(alo, blo) - np.minimum(ahi, bhi), 0.0)
                union = float(np.prod(np.maximum(ahi, bhi) - np.minimum(alo, blo)))
                beside = bool(np.all(apart <= adjacent_m)) and union <= compact * (
                    float(np.prod(ahi - alo)) + small
                )
                nested = float(np.prod(overlap)) >= inside * small
                if small > 0 and touching and (nested or beside):
                    out[a] = (
                        min(ka, kb),
                        np.minimum(alo, blo),
                        np.maximum(ahi, bhi),
                        min(az0, bz0),
                        max(az1, bz1),
                    )
                    del out[b]
                    merged = True
                    break
            if merged:
                break
    return [(lo, hi, z0, z1) for _, lo, hi, z0, z1 in sorted(out, key=lambda b: b[0])]


def _manhattan(
    vertical: list[tuple[F64, npt.NDArray[np.int64]]], cfg: StructureConfig
) -> tuple[bool, float, list[tuple[F64, npt.NDArray[np.int64]]]]:
    """(Manhattan?, dominant yaw [rad], vertical planes with snapped normals): the normals
    within ``manhattan_tol_deg`` of the dominant axes are snapped onto them when they hold
    ``manhattan_min_share`` of the wall points (non-Manhattan faces keep their own)."""
    manhattan = False
    yaw = 0.0
    if vertical:
        yaw, _ = _dominant_yaw([(n, len(idx)) for n, idx in vertical])
        tol = np.radians(cfg.manhattan_tol_deg)
        close = []
        for n, _idx in vertical:
            a = (np.arctan2(n[1], n[0]) - yaw) % (np.pi / 2)
            close.append(min(a, np.pi / 2 - a) < tol)
        share = sum(len(idx) for (n, idx), c in zip(vertical, close, strict=True) if c) / sum(
            len(idx) for _, idx in vertical
        )
        if share >= cfg.manhattan_min_share:
            manhattan = True
            snapped = []
            for (n, idx), c in zip(vertical, close, strict=True):
                if c:
                    a = np.arctan2(n[1], n[0])
                    k = np.round((a - yaw) / (np.pi / 2))
                    a2 = yaw + k * np.pi / 2
                    n = np.array([np.cos(a2), np.sin(a2), 0.0])
                snapped.append((n, idx))
            vertical = snapped
    return manhattan, yaw, vertical


def _wall_faces(
    vertical: list[tuple[F64, npt.NDArray[np.int64]]],
    points: F64,
    view_origins: F64 | None,
    used: npt.NDArray[np.bool_],
    cfg: StructureConfig,
    building: Footprint,
    high: list[tuple[float, cKDTree]],
    storey_top: tuple[float, float],
    floor_z: float,
) -> list[_Face]:
    """The faces of the vertical planes that are walls (their points marked in ``used``).

    A wall face stands inside the building, from near the floor up to the ceiling over it
    (``storey_top``: the height it must reach and the height its top coverage is measured
    at, unless a lower ceiling plane of ``high`` is seen next to it), long enough.
    """
    need_top, cover_z = storey_top
    faces: list[_Face] = []
    short: list[tuple[_Face, npt.NDArray[np.int64]]] = []  # low faces: walls' far sides?
    beyond: list[tuple[_Face, npt.NDArray[np.int64]]] = []  # off the floor seen: outdoors?
    for n, idx in vertical:
        for face in _split_face(
            n, points[idx], cfg, None if view_origins is None else view_origins[idx]
        ):
            face_top, face_cover = _local_ceiling(face, high, need_top, cover_z)
            tall = face.z1 >= face_top and face.z1 - face.z0 >= cfg.min_wall_height_m
            mid = np.median(face.points[:, :2], axis=0)
            inside = bool(building.contains(mid)[0])
            low = face.z0 <= floor_z + 1.0
            wall_like = tall and _top_coverage(face, face_cover) >= cfg.min_top_coverage
            if not wall_like and face.u1 - face.u0 >= _LONG_FACE_M:
                # a long face well above furniture height is a wall whose top was seen in
                # parts only (a tilted LiDAR under a room higher than the lowest ceiling)
                wall_like = (
                    face.z1 >= floor_z + _ABOVE_FURNITURE_M + 0.2
                    and _top_coverage(face, floor_z + _ABOVE_FURNITURE_M) >= cfg.min_top_coverage
                )
            if face.u1 - face.u0 < cfg.min_wall_length_m or not low:
                continue
            if not inside:
                if wall_like and face.views is not None:
                    beyond.append((face, idx))
            elif wall_like:
                faces.append(face)
                used[idx] = True
            else:
                short.append((face, idx))
    # off the floor seen, a face seen directly (not through an accepted wall) is a wall too:
    # the far end of a room whose floor a tilted-up LiDAR hardly saw
    bounds = [
        (f.normal, f.offset, f.u0, f.u1, f.z0, f.z1, column_bottoms(f.points, f.normal, f.u0))
        for f in (faces if beyond else [])
    ]
    for face, idx in beyond:
        assert face.views is not None
        if not seen_through(face.points, face.views, bounds):
            faces.append(face)
            used[idx] = True
    # a face too low to be a wall on its own is the far side of one (seen from a room only
    # up to the sensor's reach), or the rest of one seen lower (furniture or the sensor's
    # reach hid its top): coplanar with a wall's face, in line with it within a doorway
    tall_faces = list(faces)
    for face, idx in short:
        if any(_back_to_back(w, face, cfg) or _continues(w, face, cfg) for w in tall_faces):
            faces.append(face)
            used[idx] = True
    return faces


def _wall_objects(
    walls: list[WallModel],
    objects: dict[str, tuple[str, F64, I64]],
    cfg: StructureConfig,
    heights: tuple[float, float],
    floor_tree: cKDTree | None,
    rays: tuple[F64 | None, F64],
    empty_rays: tuple[F64, F64] | None,
    path: F64 | None,
) -> dict[str, WallModel]:
    """Name the walls (``wall_###`` in plan order), find their openings and closed doors,
    and add their meshes, windows and doors to ``objects``; name -> wall.

    ``heights`` are the floor and the storey's ceiling [m] (a wall without a room ceiling
    of its own rises to the latter); ``floor_tree`` the observed floor in XY (None: none),
    which tells exterior walls; ``rays`` the ray origins (None: no views) and points.
    """
    floor_z, ceiling_z = heights
    r_o, r_p = rays
    n_win = n_door = 0
    wall_names: dict[str, WallModel] = {}
    for k, w in enumerate(sorted(walls, key=_wall_order)):
        wall_names[f"wall_{k:03d}"] = w
        w.exterior = _is_exterior(w, floor_tree)
        top = ceiling_z if w.top_z is None else w.top_z
        if r_o is not None:
            w.openings = _openings(w, r_p, r_o, floor_z, top, cfg, empty_rays)
        if path is not None:
            w.openings = _walked_through(w, w.openings, path, floor_z, top, cfg)
        # the side of the one face seen (None: both seen)
        side = None if w.both_faces else seen_side(w.normal, w.offset, w.thickness, r_p)
        if side is not None and cfg.thickness_from_reveals and w.openings:
            _thicken_from_reveals(w, side, r_p, cfg)
        if cfg.find_closed_doors:
            w.closed = closed_doors(
                w.normal,
                w.offset,
                w.direction,
                (w.u0, w.u1),
                w.thickness,
                r_p,
                floor_z,
                top,
                cfg,
                [r for _, r in w.openings],
                side,
            )
            w.openings = sorted(w.openings + [("door", r) for r in w.closed], key=lambda o: o[1].u0)
        rects = wall_rectangles(w.u0, w.u1, floor_z, top, [r for _, r in w.openings])
        o = w.origin
        quads = [quad_mesh(wall_quad(o, w.direction, r)) for r in rects]
        objects[f"wall_{k:03d}"] = ("wall", *merge_meshes(quads))
        for kind, r in w.openings:
            if kind == "window":
                objects[f"window_{n_win:03d}"] = (
                    "window",
                    *quad_mesh(wall_quad(o, w.direction, r)),
                )
                n_win += 1
            elif cfg.doors_closed or any(r is c for c in w.closed):
                objects[f"door_{n_door:03d}"] = ("door", *quad_mesh(wall_quad(o, w.direction, r)))
                n_door += 1
    return wall_names


def _thicken_from_reveals(w: WallModel, side: float, points: F64, cfg: StructureConfig) -> None:
    """Give ``w``, seen from its ``side`` (+1/-1 along its normal) only, its openings'
    deepest jamb as thickness, where that is thicker than it has; its seen face stays."""
    face = w.offset + side * 0.5 * w.thickness
    rects = [r for _, r in w.openings]
    depth = reveal_depth(w.normal, face, side, w.direction, rects, points, cfg)
    if depth is None or depth <= w.thickness:
        return
    w.offset = face - side * 0.5 * depth
    w.thickness = depth
    w.thickness_from_reveals = True


def _clutter_points(
    points: F64,
    used: npt.NDArray[np.bool_],
    walls: list[WallModel],
    plan: RoomPlan,
    cfg: StructureConfig,
    heights: tuple[float, float],
    frame: tuple[F64, F64, F64],
) -> npt.NDArray[np.bool_]:
    """Mask of the clutter: points off the planes, off the wall slabs, above the floor and
    below the ceiling over them (``heights``: floor, storey ceiling [m]), inside the
    building's rectangle (``frame``: axes, lo, hi of the Manhattan frame)."""
    floor_z, ceiling_z = heights
    axes, lo, hi = frame
    rest = ~used
    m = cfg.clutter_margin_m
    rest &= (points[:, 2] > floor_z + m) & (points[:, 2] < ceiling_z - m)
    if plan.distinct:  # never above the room's own ceiling (a dropped ceiling is no furniture)
        cand = np.flatnonzero(rest)
        rest[cand] = points[cand, 2] < plan.ceiling_at(points[cand, :2], ceiling_z) - m
    for w in walls:
        dist = np.abs(points @ w.normal - w.offset)
        u = points @ w.direction
        rest &= ~((dist < 0.5 * w.thickness + m) & (u > w.u0 - m) & (u < w.u1 + m))
    inside = points[:, :2] @ axes.T
    rest &= np.all((inside > lo + 0.05) & (inside < hi - 0.05), axis=1)
    return rest


def _room_ceilings(
    plan: RoomPlan,
    walls: list[WallModel],
    horizontal: list[tuple[float, npt.NDArray[np.int64]]],
    used: npt.NDArray[np.bool_],
    objects: dict[str, tuple[str, F64, I64]],
    storey: tuple[float, str | None],
) -> tuple[list[tuple[str, RoomModel]], float, str | None]:
    """Rooms of their own heights: one ``ceiling_###`` each (added to ``objects``), every wall
    up to the higher ceiling of its two sides and told its rooms. Returns the rooms (none
    when the storey has one height), the storey's ceiling [m] (the highest room's) and why
    it is inferred (None when observed, or per room: see :attr:`Structure.rooms`)."""
    ceiling_z, ceiling_inferred = storey
    rooms: list[tuple[str, RoomModel]] = []
    if not plan.distinct:
        # one height: the storey's, unless a mounted device raised every room's over it
        raised = [r for r in plan.rooms if r.raised_by_device and r.ceiling_z > ceiling_z]
        if raised:
            ceiling_z, ceiling_inferred = raised[0].ceiling_z, raised[0].inferred
        return rooms, ceiling_z, ceiling_inferred
    for k, (room, v, f) in enumerate(plan.ceiling_meshes()):
        objects[f"ceiling_{k:03d}"] = ("ceiling", v, f)
        rooms.append((f"ceiling_{k:03d}", room))
    for z, idx in horizontal:
        if any(abs(z - r.ceiling_z) < 0.05 for _, r in rooms):
            used[idx] = True
    for w in walls:
        mid = w.origin + 0.5 * (w.u0 + w.u1) * w.direction
        side = (0.5 * w.thickness + 0.3) * w.normal
        probe = np.array([(mid + side)[:2], (mid - side)[:2]])
        tops = plan.room_ceiling_at(probe)
        w.top_z = float(np.nanmax(tops)) if np.isfinite(tops).any() else ceiling_z
    names = {room.label: name for name, room in rooms}
    for w in walls:
        w.rooms = _adjacent_rooms(w, plan.label_at, names)
    observed = [r.ceiling_z for _, r in rooms if r.inferred is None]
    ceiling_z = max(r.ceiling_z for _, r in rooms)
    inferred = [r for _, r in rooms if r.inferred is not None]
    if not inferred:
        ceiling_inferred = None
    elif not observed:
        ceiling_inferred = inferred[0].inferred
    else:
        ceiling_inferred = None  # per room: see Structure.rooms
    return rooms, ceiling_z, ceiling_inferred


def extract_structure(
    points: F64,
    cfg: StructureConfig,
    *,
    view_origins: F64 | None = None,
    ray_origins: F64 | None = None,
    ray_points: F64 | None = None,
    empty_rays: tuple[F64, F64] | None = None,
    path: F64 | None = None,
) -> Structure:
    """Find floor, ceiling, walls, openings and clutter in ``points`` (world frame, Z up) [m].

    ``view_origins`` (N,3) is the sensor position that saw each point (orients wall faces);
    ``ray_origins``/``ray_points`` (M,3) are rays for the opening test (defaults: the same);
    ``empty_rays`` (origins, far ends) rays that returned nothing (organised scans);
    ``path`` (K,3) the sensor positions in scan order: where it crosses a wall, there is a
    doorway (the robot walked through it), found by the rays or not.
    """
    from scenekit.errors import ScenekitError

    planes = _ransac_planes(points, cfg, view_origins)
    cos_v = np.cos(np.radians(cfg.vertical_tol_deg))
    sin_v = np.sin(np.radians(cfg.vertical_tol_deg))
    horizontal: list[tuple[float, npt.NDArray[np.int64]]] = []
    vertical: list[tuple[F64, npt.NDArray[np.int64]]] = []
    used = np.zeros(len(points), dtype=bool)
    for n, off, idx in planes:
        if abs(n[2]) > cos_v:
            horizontal.extend(_levels(off / n[2], idx, points, cfg.min_plane_points // 3))
        elif abs(n[2]) < sin_v:
            vertical.append((_horizontal(n), idx))
    big = [(z, idx) for z, idx in horizontal if len(idx) >= 3 * cfg.min_plane_points]
    sensor_z = float(view_origins[:, 2].max()) if view_origins is not None else None
    below = [z for z, _ in big if sensor_z is None or z < sensor_z]
    if not below:
        raise ScenekitError(
            "found no floor plane below the sensor in the cloud",
            hint="is Z up? lower structure.min_plane_points",
        )
    floor_z = _floor_height(big, points, sensor_z, view_origins)
    floor_pts = np.concatenate([points[idx] for z, idx in horizontal if abs(z - floor_z) < 0.05])
    # the building: where its floor is (outdoor returns seen through windows are not walls)
    building = Footprint(
        floor_pts[:, :2], None if view_origins is None else np.unique(view_origins[:, :2], axis=0)
    )
    wall_top_z = _wall_top(points, vertical, building)
    ceiling_z, ceiling_inferred = _ceiling(big, floor_z, sensor_z, wall_top_z, cfg)
    for z, idx in horizontal:
        if abs(z - floor_z) < 0.05 or abs(z - ceiling_z) < 0.05:
            used[idx] = True
    # walls must reach the ceiling over them; under an inferred one, rise well above the
    # sensor instead. Rooms differ in height: a face is held to the lowest ceiling plane
    # seen next to it (a corridor's dropped ceiling), not to the storey's highest.
    if ceiling_inferred is None or sensor_z is None:
        need_top, cover_z = ceiling_z - 0.35, ceiling_z - 0.5
    else:
        need_top = sensor_z + cfg.ceiling_above_sensor_m
        cover_z = sensor_z
    high = [
        (z, cKDTree(points[idx, :2]))
        for z, idx in big
        if z > floor_z + 2.1 and (sensor_z is None or z >= sensor_z + cfg.ceiling_above_sensor_m)
    ]
    manhattan, yaw, vertical = _manhattan(vertical, cfg)
    faces = _wall_faces(
        vertical, points, view_origins, used, cfg, building, high, (need_top, cover_z), floor_z
    )
    r_o = view_origins if ray_origins is None else ray_origins
    r_p = points if ray_points is None else ray_points
    walls = _merge_doorways(_walls_from_faces(faces, cfg), cfg)
    if ceiling_inferred is not None:
        walls = _drop_fronts(walls)
    walls = [w for w in walls if w.length() >= cfg.min_wall_length_m]
    _snap_ends(walls, reach=cfg.corner_snap_m)
    walls = [w for w in walls if w.length() >= cfg.min_wall_length_m]  # snapping can shorten
    floor_tree = cKDTree(floor_pts[:, :2]) if len(floor_pts) else None
    walls = _split_at_shell(walls, floor_tree, cfg)
    _close_corners(walls, floor_tree, cfg.shell_corner_m)
    objects: dict[str, tuple[str, F64, I64]] = {}
    # floor and ceiling: the walls' bounding rectangle in the Manhattan frame
    c, s = np.cos(yaw), np.sin(yaw)
    axes = np.array([[c, s], [-s, c]])
    ends = (
        np.array([(w.origin + u * w.direction)[:2] for w in walls for u in (w.u0, w.u1)])
        if walls
        else points[:, :2]
    )
    local = ends @ axes.T
    lo, hi = local.min(axis=0), local.max(axis=0)
    corners2 = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]]) @ axes
    floor_v = np.column_stack([corners2, np.full(4, floor_z)])
    objects["floor_000"] = ("floor", *quad_mesh(floor_v))
    plan = room_plan(
        floor_pts[:, :2],
        [(w.origin, w.direction, w.u0, w.u1, w.thickness) for w in walls],
        axes,
        lo,
        hi,
        [(z, points[idx]) for z, idx in horizontal],
        np.concatenate([points[idx] for _, idx in vertical]) if vertical else np.zeros((0, 3)),
        None if view_origins is None else np.unique(view_origins, axis=0),
        floor_z,
        points,
        (ceiling_z, ceiling_inferred),
        lowest_above_sensor_m=cfg.ceiling_above_sensor_m,
        storey_prior_m=cfg.storey_height_prior_m,
        vertical_views=(
            np.concatenate([view_origins[idx] for _, idx in vertical])
            if vertical and view_origins is not None
            else None
        ),
        devices=np.array(cfg.mounted_devices_m, dtype=np.float64).reshape(-1, 3),
        device_clearance_m=cfg.device_clearance_m,
    )
    rooms, ceiling_z, ceiling_inferred = _room_ceilings(
        plan, walls, horizontal, used, objects, (ceiling_z, ceiling_inferred)
    )
    if not plan.distinct:
        ceil_v = np.column_stack([corners2[::-1], np.full(4, ceiling_z)])
        objects["ceiling_000"] = ("ceiling", *quad_mesh(ceil_v))
        rooms = [
            (
                "ceiling_000",
                RoomModel(
                    0,
                    float(np.prod(hi - lo)),
                    ceiling_z,
                    ceiling_inferred,
                    1.0,
                    sensor_z,
                    wall_top_z,
                ),
            )
        ]
    wall_names = _wall_objects(
        walls, objects, cfg, (floor_z, ceiling_z), floor_tree, (r_o, r_p), empty_rays, path
    )
    walls_sorted = sorted(walls, key=_wall_order)
    rest = _clutter_points(points, used, walls, plan, cfg, (floor_z, ceiling_z), (axes, lo, hi))
    boxes = _clutter_boxes(
        points[rest],
        cfg,
        yaw,
        floor_z,
        ceiling_z,
        None if view_origins is None else view_origins[rest],
    )
    clutter_meshes: dict[str, dict[str, float]] = {}
    for i, (v, f, info) in enumerate(boxes):
        objects[f"furniture_{i:03d}"] = ("furniture", v, f)
        if info is not None:
            clutter_meshes[f"furniture_{i:03d}"] = info
    return Structure(
        objects=objects,
        walls=walls_sorted,
        wall_names=wall_names,
        floor_z=floor_z,
        ceiling_z=ceiling_z,
        manhattan=manhattan,
        yaw_deg=float(np.degrees(yaw)),
        planes=len(planes),
        clutter_points=int(rest.sum()),
        clutter_meshes=clutter_meshes,
        ceiling_inferred=ceiling_inferred,
        sensor_z=sensor_z,
        wall_top_z=wall_top_z,
        rooms=rooms,
    )
