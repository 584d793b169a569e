"""Top-down PNG of an OSM scene: footprints (courtyards as holes), roads and the bbox."""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence
from typing import Any, Protocol


class Drawable(Protocol):
    """What the plot reads of an :class:`scenekit.osm.scene.OsmScene` (no import: no cycle)."""

    @property
    def report(self) -> Any: ...
    @property
    def area(self) -> Any: ...
    @property
    def roads(self) -> Mapping[str, Any]: ...
    @property
    def footprints(self) -> Sequence[Any]: ...


def footprint_png_bytes(result: Drawable, *, dpi: int = 110) -> bytes:
    """A PNG (bytes) of ``result``'s footprint map in the local frame [m], Agg backend."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure
    from matplotlib.patches import PathPatch
    from matplotlib.path import Path as MplPath

    def patch_path(geoms: object) -> MplPath:
        verts: list[tuple[float, float]] = []
        codes: list[int] = []
        move, line, close = int(MplPath.MOVETO), int(MplPath.LINETO), int(MplPath.CLOSEPOLY)
        for poly in geoms.geoms:  # type: ignore[attr-defined]
            for ring in (poly.exterior, *poly.interiors):
                pts = list(ring.coords)
                verts.extend((float(x), float(y)) for x, y in pts)
                codes.extend([move] + [line] * (len(pts) - 2) + [close])
        return MplPath(verts, codes)

    xmin, ymin, xmax, ymax = result.report.extent_m
    aspect = (ymax - ymin) / max(xmax - xmin, 1e-9)
    fig = Figure(figsize=(8.0, min(max(8.0 * aspect, 4.0), 14.0)), layout="constrained")
    ax = fig.add_subplot(1, 1, 1)
    for surface in result.roads.values():
        ax.add_patch(PathPatch(patch_path(surface), facecolor="0.75", edgecolor="none"))
    for fp in result.footprints:
        ax.add_patch(
            PathPatch(patch_path(fp.geometry), facecolor="tab:orange", edgecolor="k", lw=0.3)
        )
    x, y = result.area.exterior.xy
    ax.plot(x, y, "b--", lw=0.8, label="bbox")
    ax.set_xlim(xmin, xmax)
    ax.set_ylim(ymin, ymax)
    ax.set_aspect("equal")
    ax.set_xlabel("east [m]")
    ax.set_ylabel("north [m]")
    o = result.report.origin
    ax.set_title(
        f"{result.report.buildings} buildings, {result.report.roads} roads; "
        f"origin {o.lat_deg:.6f}, {o.lon_deg:.6f}",
        fontsize=9,
    )
    ax.legend(loc="upper right", fontsize=8)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()
