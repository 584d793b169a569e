"""Scene side of ``simulate``: resolve the input, check it before Sionna, load it, probe geometry."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from scenekit.errors import SceneFormatError
from scenekit.materials.validity import check_scene_materials
from scenekit.rt.backend import import_mitsuba, import_sionna_rt
from scenekit.rt.config import AntennaArrayConfig, SimulationConfig
from scenekit.scene.model import Scene

__all__ = [
    "SceneSource",
    "check_scene_materials",
    "devices_inside",
    "load_sionna_scene",
    "make_array",
    "resolve_scene",
    "scene_meshes",
]


@dataclass(frozen=True)
class SceneSource:
    """A scene to simulate: its XML file, model, and a hash of every file it reads."""

    xml: Path
    model: Scene
    sha256: str
    files: tuple[Path, ...]


def resolve_scene(path: Path) -> SceneSource:
    """A scene dir (``scene.json`` + ``scene.xml``) or a Mitsuba XML file."""
    from scenekit.scene.scenedir import SCENE_JSON, SCENE_XML, read_scene_dir, scene_sha256

    path = Path(path)
    if path.is_dir():
        if not (path / SCENE_JSON).is_file() and (path / SCENE_XML).is_file():
            return resolve_scene(path / SCENE_XML)
        model = read_scene_dir(path)
        xml = path / SCENE_XML
        if not xml.is_file():
            raise SceneFormatError(f"{path} has no {SCENE_XML}", path=path)
        files = [xml, path / SCENE_JSON, *(path / o.mesh for o in model.objects)]
        return SceneSource(xml, model, scene_sha256(path, files), tuple(files))
    if not path.is_file():
        raise SceneFormatError(f"scene not found: {path}", hint="pass a scene dir or a .xml file")
    from scenekit.scene.from_xml import xml_to_scene
    from scenekit.scene.mitsuba_xml import read_mitsuba_xml

    xml_scene = read_mitsuba_xml(path)
    model, _, _ = xml_to_scene(xml_scene, allow_unassigned=True)
    files = [path, *(s.mesh_path for s in xml_scene.shapes if s.mesh_path is not None)]
    return SceneSource(path, model, scene_sha256(path.parent, files), tuple(files))


def make_array(rt: Any, cfg: AntennaArrayConfig) -> Any:
    """A Sionna ``PlanarArray`` (keyword-only arguments, pattern and polarization given)."""
    return rt.PlanarArray(
        num_rows=int(cfg.num_rows),
        num_cols=int(cfg.num_cols),
        vertical_spacing=float(cfg.vertical_spacing),
        horizontal_spacing=float(cfg.horizontal_spacing),
        pattern=cfg.pattern,
        polarization=cfg.polarization,
    )


def _vec(v: Sequence[float]) -> list[float]:
    return [float(x) for x in v]


def load_sionna_scene(src: SceneSource, cfg: SimulationConfig) -> Any:
    """Load with object names kept, set carrier, bandwidth, arrays and transmitters."""
    rt = import_sionna_rt()
    scene = rt.load_scene(str(src.xml), merge_shapes=False)
    scene.frequency = float(cfg.frequency_hz)
    scene.bandwidth = float(cfg.bandwidth_hz)
    scene.temperature = float(cfg.temperature_k)
    scene.tx_array = make_array(rt, cfg.tx_array)
    scene.rx_array = make_array(rt, cfg.rx_array)
    for t in cfg.transmitters:
        kwargs: dict[str, Any] = {
            "position": _vec(t.position_m),
            "power_dbm": float(t.power_dbm),
            "velocity": _vec(t.velocity_m_per_s),
        }
        if t.orientation_rad is not None:
            kwargs["orientation"] = _vec(t.orientation_rad)
        elif t.look_at_m is not None:
            kwargs["look_at"] = _vec(t.look_at_m)
        scene.add(rt.Transmitter(t.name, **kwargs))
    return scene


def object_names(scene: Any) -> dict[int, str]:
    """Sionna object id -> object name."""
    return {int(o.object_id): name for name, o in scene.objects.items()}


def scene_meshes(scene: Any) -> dict[str, tuple[npt.NDArray[np.float32], npt.NDArray[np.int64]]]:
    """World-space triangles of every object: name -> (vertices [N, 3] m, faces [M, 3])."""
    out = {}
    for name, obj in scene.objects.items():
        mesh = obj.mi_mesh
        v = np.asarray(mesh.vertex_positions_buffer(), dtype=np.float32).reshape(-1, 3)
        f = np.asarray(mesh.faces_buffer(), dtype=np.int64).reshape(-1, 3)
        out[name] = (v, f)
    return out


def _watertight(faces: npt.NDArray[np.int64], vertices: npt.NDArray[np.float32]) -> bool:
    """Every edge (after welding duplicate vertices) is shared by exactly two triangles."""
    if len(faces) < 4:
        return False
    _, weld = np.unique(np.round(vertices.astype(np.float64), 5), axis=0, return_inverse=True)
    f = weld.reshape(-1)[faces]
    edges = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    return bool((counts == 2).all())


def devices_inside(
    scene: Any, points: npt.NDArray[np.float64], max_hits: int = 64
) -> list[tuple[int, str]]:
    """Points [m] inside a closed (watertight) object: ``(point index, object name)``.

    Casts one slightly tilted ray per point and counts crossings per object (odd = inside).
    Open surfaces (single-sided walls, floors) cannot contain a point and are ignored.
    """
    if len(points) == 0:
        return []
    mi = import_mitsuba()
    import drjit as dr

    meshes = scene_meshes(scene)
    closed = {
        int(o.object_id): name
        for name, o in scene.objects.items()
        if _watertight(meshes[name][1], meshes[name][0])
    }
    if not closed:
        return []
    d = np.array([0.0123, 0.0371, 1.0])
    d /= np.linalg.norm(d)
    n = len(points)
    origin = points.astype(np.float64).copy()
    alive = np.ones(n, dtype=bool)
    counts: dict[int, npt.NDArray[np.int64]] = {k: np.zeros(n, dtype=np.int64) for k in closed}
    for _ in range(max_hits):
        if not alive.any():
            break
        ray = mi.Ray3f(
            mi.Point3f(origin[:, 0], origin[:, 1], origin[:, 2]),
            mi.Vector3f(float(d[0]), float(d[1]), float(d[2])),
        )
        si = scene.mi_scene.ray_intersect(ray)
        valid = np.asarray(si.is_valid(), dtype=bool) & alive
        ids = np.asarray(dr.reinterpret_array(mi.UInt32, si.shape), dtype=np.int64)
        t = np.asarray(si.t, dtype=np.float64)
        for k in closed:
            counts[k] += valid & (ids == k)
        alive = valid
        t = np.where(valid, t, 0.0)
        origin = origin + (t[:, None] + 1e-4) * d
    out = []
    for k, name in closed.items():
        for i in np.nonzero(counts[k] % 2 == 1)[0]:
            out.append((int(i), name))
    return sorted(out)
