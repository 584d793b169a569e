"""Name classes: objects grouped by their normalised name stem, with geometry hints.

One class per stem (``Wall.001``, ``wall_002`` -> ``wall``), holding the count, a few
example names, the current materials and who decided them, and geometry hints from a
sample of the meshes (orientation from the face normals, area, height, bounding-box
thickness). The checker sees classes, never single objects, so the number of requests
grows with the number of distinct classes, not with the number of objects.
"""

from __future__ import annotations

import json
import re
import statistics
import unicodedata
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from scenekit.errors import ScenekitError
from scenekit.materials.rules import normalise_name
from scenekit.scene.model import Evidence, Scene, SceneObject

__all__ = [
    "MAX_NAME_CHARS",
    "GeometryHints",
    "MeshLoader",
    "NameClass",
    "build_classes",
    "clean_text",
    "geometry_of",
    "quote_name",
]

MAX_NAME_CHARS = 48
"""Object names and stems are cut to this many characters in prompts."""
MAX_EXAMPLES = 3
GEOMETRY_SAMPLE = 16
"""At most this many meshes per class are read for the geometry hints."""

_CONTROL_RE = re.compile(r"[\x00-\x1f\x7f-\x9f\u200b-\u200f\u2028-\u202e\u2066-\u2069\ufeff]")
_PLAIN_NAME_RE = re.compile(r"^[\w .\-()#+]{1,48}$")
_MAX_PLAIN_TOKENS = 4

Orientation = Literal["horizontal-up", "horizontal-down", "horizontal", "vertical", "mixed"]
MeshLoader = Callable[[str], tuple[np.ndarray, np.ndarray] | None]
"""Object name -> (vertices [N,3] [m], faces [M,3]) or None when the mesh is unavailable."""


def clean_text(text: str, limit: int = MAX_NAME_CHARS) -> str:
    """``text`` without control or bidi characters, NFKC-normalised, cut to ``limit`` chars."""
    text = _CONTROL_RE.sub(" ", unicodedata.normalize("NFKC", text))
    text = " ".join(text.split())
    return text if len(text) <= limit else text[: limit - 1] + "…"


def quote_name(name: str) -> str:
    """An untrusted name as a JSON string literal: cleaned, cut, quoted, escaped."""
    return json.dumps(clean_text(name), ensure_ascii=False)


@dataclass(frozen=True)
class GeometryHints:
    """Geometry of a class, from a sample of its meshes (lengths [m], areas [m^2])."""

    orientation: Orientation
    area_m2: float
    """median surface area of one object [m^2]"""
    z_min_m: float
    z_max_m: float
    thickness_m: float
    """median smallest axis-aligned bounding-box extent [m]"""
    sampled: int

    def as_dict(self) -> dict[str, object]:
        """Rounded values for the prompt."""
        return {
            "orientation": self.orientation,
            "area_m2": round(self.area_m2, 2),
            "height_m": [round(self.z_min_m, 2), round(self.z_max_m, 2)],
            "bbox_thickness_m": round(self.thickness_m, 3),
        }


@dataclass(frozen=True)
class _ObjectGeometry:
    orientation: Orientation
    area: float
    z_min: float
    z_max: float
    thickness: float


def geometry_of(vertices: np.ndarray, faces: np.ndarray) -> _ObjectGeometry | None:
    """Orientation, area, height range and bounding-box thickness of one mesh."""
    if len(vertices) == 0 or len(faces) == 0:
        return None
    v = np.asarray(vertices, dtype=np.float64)
    tri = v[np.asarray(faces, dtype=np.int64)]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    double_area = np.linalg.norm(cross, axis=1)
    total = float(double_area.sum())
    if not np.isfinite(total) or total <= 0.0:
        return None
    nz = np.divide(cross[:, 2], double_area, out=np.zeros(len(faces)), where=double_area > 0)
    flat = np.abs(nz) > 0.9
    upright = np.abs(nz) < 0.2
    orientation: Orientation = "mixed"
    if double_area[flat].sum() > 0.6 * total:
        up = float((double_area * nz)[flat].sum() / double_area[flat].sum())
        orientation = (
            "horizontal-up" if up > 0.5 else "horizontal-down" if up < -0.5 else "horizontal"
        )
    elif double_area[upright].sum() > 0.6 * total:
        orientation = "vertical"
    extent = v.max(axis=0) - v.min(axis=0)
    return _ObjectGeometry(
        orientation=orientation,
        area=total / 2.0,
        z_min=float(v[:, 2].min()),
        z_max=float(v[:, 2].max()),
        thickness=float(extent.min()),
    )


def _combine(parts: Sequence[_ObjectGeometry]) -> GeometryHints | None:
    if not parts:
        return None
    kinds = [p.orientation for p in parts]
    top = max(dict.fromkeys(kinds), key=kinds.count)
    orientation: Orientation = top if kinds.count(top) * 2 > len(kinds) else "mixed"
    return GeometryHints(
        orientation=orientation,
        area_m2=statistics.median(p.area for p in parts),
        z_min_m=min(p.z_min for p in parts),
        z_max_m=max(p.z_max for p in parts),
        thickness_m=statistics.median(p.thickness for p in parts),
        sampled=len(parts),
    )


@dataclass(frozen=True)
class NameClass:
    """Objects sharing one normalised name stem (``id`` is ``c1``, ``c2``, ... in scene order)."""

    id: str
    stem: str
    members: tuple[str, ...]
    materials: tuple[tuple[str, int], ...]
    """current material labels (``concrete 0.2 m``, ``none``) with their counts"""
    decided_by: tuple[str, ...]
    """who decided the current materials: ``rule:<id>``, ``user``, ``default``, ..."""
    categories: tuple[str, ...]
    geometry: GeometryHints | None
    evidence: dict[str, object] | None = None
    """What the scan measured about the members (``evidence_summary``); None: nothing."""

    @property
    def count(self) -> int:
        """Number of objects in the class."""
        return len(self.members)

    @property
    def examples(self) -> tuple[str, ...]:
        """The first few member names."""
        return self.members[:MAX_EXAMPLES]

    @property
    def needs_isolation(self) -> bool:
        """Whether a name looks like more than a name (sentences, punctuation, very long).

        Such a class is sent in a request of its own, so whatever its names say can only
        influence the answer about that class.
        """
        if len(self.stem.split("_")) > _MAX_PLAIN_TOKENS or len(self.stem) > MAX_NAME_CHARS:
            return True
        return not all(_PLAIN_NAME_RE.match(name) for name in self.members)

    def describe(self) -> dict[str, object]:
        """The class as the prompt shows it (without ``id``); names are cleaned and cut."""
        out: dict[str, object] = {
            "stem": clean_text(self.stem),
            "count": self.count,
            "examples": [clean_text(n) for n in self.examples],
            "current": [f"{label} x{n}" for label, n in self.materials],
            "decided_by": list(self.decided_by),
        }
        if self.categories:
            out["category"] = list(self.categories)
        if self.geometry is not None:
            out["geometry"] = self.geometry.as_dict()
        if self.evidence is not None:
            out["evidence"] = self.evidence
        return out

    def text(self) -> str:
        """Canonical JSON of :meth:`describe` (the cache key's class text)."""
        return json.dumps(self.describe(), ensure_ascii=False, sort_keys=True)

    def prompt_line(self) -> str:
        """One JSON line for the prompt: ``{"id": "c1", ...}`` with names JSON-escaped."""
        return json.dumps({"id": self.id, **self.describe()}, ensure_ascii=False)


def _decided(obj: SceneObject) -> str:
    prov = obj.provenance
    if prov is None:
        return "none"
    if prov.decided_by in ("rule", "evidence", "checker") and prov.rule:
        return f"{prov.decided_by}:{clean_text(prov.rule, 64)}"
    return prov.decided_by


def _stem(name: str) -> str:
    return normalise_name(name) or normalise_name(name, strip_suffix=False) or clean_text(name)


def mesh_loader(meshes: Mapping[str, object]) -> MeshLoader:
    """A :data:`MeshLoader` over scene-dir mesh sources (PLY paths, arrays or loaders)."""
    from scenekit.scene.mesh_io import read_mesh

    def load(name: str) -> tuple[np.ndarray, np.ndarray] | None:
        src = meshes.get(name)
        try:
            if isinstance(src, Path):
                return read_mesh(src)
            if callable(src):
                got = src()
            elif isinstance(src, tuple):
                got = src
            else:
                return None
            return np.asarray(got[0]), np.asarray(got[1])
        except ScenekitError:
            return None

    return load


def evidence_band(ev: Evidence | None) -> str:
    """The evidence group of an object: side and measured thickness (``""`` without evidence).

    Numbered objects (``wall_###``) share one name stem; split by this band, the checker
    judges thin interior partitions and thick exterior walls as separate classes.
    """
    if ev is None or (ev.exterior is None and ev.thickness_m is None):
        return ""
    side = {True: "exterior", False: "interior", None: "side unknown"}[ev.exterior]
    t = ev.measured_thickness_m
    if t is None:
        thick = "thickness not measured"
    else:
        thick = "under 16 cm" if t < 0.16 else "16-25 cm" if t < 0.25 else "25 cm or more"
    return f"{side}, {thick}"


def evidence_summary(objs: Sequence[SceneObject]) -> dict[str, object] | None:
    """Median/total evidence of a class's members, as the prompt shows it (None: none)."""
    evs = [o.evidence for o in objs if o.evidence is not None]
    if not evs or not evidence_band(evs[0]):
        return None
    out: dict[str, object] = {"group": evidence_band(evs[0])}
    measured = [e.measured_thickness_m for e in evs if e.measured_thickness_m is not None]
    if measured:
        out["measured_thickness_m"] = round(statistics.median(measured), 3)
    inten = [e.intensity_rel for e in evs if e.intensity_rel is not None]
    if inten:
        level = statistics.median(inten)
        band = "dark" if level < 0.8 else "bright" if level > 1.2 else "average"
        out["lidar_intensity"] = f"{band} ({level:.2f} x the building's walls)"
    area = [e.area_m2 for e in evs if e.area_m2 is not None]
    if area:
        out["area_m2"] = round(sum(area), 1)
    heights = [e.height_m for e in evs if e.height_m is not None]
    if heights:
        out["height_m"] = round(statistics.median(heights), 2)
    return out


def build_classes(scene: Scene, load_mesh: MeshLoader | None = None) -> list[NameClass]:
    """Group the scene's objects into name classes, in order of first appearance.

    Objects with reconstruction evidence are split further by :func:`evidence_band`.
    """
    groups: dict[tuple[str, str], list[SceneObject]] = {}
    for obj in scene.objects:
        groups.setdefault((_stem(obj.name), evidence_band(obj.evidence)), []).append(obj)
    out: list[NameClass] = []
    for i, ((stem, _band), objs) in enumerate(groups.items(), 1):
        labels = [o.material.label() if o.material else "none" for o in objs]
        deciders = [_decided(o) for o in objs]
        categories = [o.category for o in objs if o.category]
        parts: list[_ObjectGeometry] = []
        if load_mesh is not None:
            for obj in objs[:GEOMETRY_SAMPLE]:
                mesh = load_mesh(obj.name)
                geo = geometry_of(*mesh) if mesh is not None else None
                if geo is not None:
                    parts.append(geo)
        out.append(
            NameClass(
                id=f"c{i}",
                stem=stem,
                members=tuple(o.name for o in objs),
                materials=tuple((lab, labels.count(lab)) for lab in dict.fromkeys(labels)),
                decided_by=tuple(dict.fromkeys(deciders)),
                categories=tuple(dict.fromkeys(categories)),
                geometry=_combine(parts),
                evidence=evidence_summary(objs),
            )
        )
    return out
