"""A parsed Mitsuba XML scene (:mod:`scenekit.scene.mitsuba_xml`) -> the scene model and its
meshes, in world coordinates [m]; no material tables (``scenekit.convert`` checks those)."""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np

from scenekit.errors import MaterialError
from scenekit.scene.mesh_io import Faces, Vertices, read_mesh, validate_mesh
from scenekit.scene.mitsuba_xml import XmlScene, XmlShape, read_mitsuba_xml
from scenekit.scene.model import Provenance, RadioMaterialSpec, Scene, SceneObject
from scenekit.scene.scenedir import MESH_DIR, MeshSource, mesh_sources, read_scene_dir

__all__ = ["load_scene_input", "shape_geometry", "xml_to_scene"]

_CUBE_V = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=np.float32)
_CUBE_F = np.array(
    [
        [0, 1, 3],
        [0, 3, 2],
        [4, 6, 7],
        [4, 7, 5],
        [0, 4, 5],
        [0, 5, 1],
        [2, 3, 7],
        [2, 7, 6],
        [0, 2, 6],
        [0, 6, 4],
        [1, 5, 7],
        [1, 7, 3],
    ],
    dtype=np.int64,
)
_RECT_V = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], dtype=np.float32)
_RECT_F = np.array([[0, 1, 2], [0, 2, 3]], dtype=np.int64)


def shape_geometry(shape: XmlShape) -> tuple[Vertices, Faces]:
    """The shape's triangles in world coordinates [m] (``to_world`` applied)."""
    if shape.shape_type == "cube":
        vertices, faces = _CUBE_V.copy(), _CUBE_F.copy()
    elif shape.shape_type == "rectangle":
        vertices, faces = _RECT_V.copy(), _RECT_F.copy()
    else:
        assert shape.mesh_path is not None
        vertices, faces = read_mesh(shape.mesh_path, shape.shape_index)
    if shape.to_world is not None:
        m = shape.to_world
        vertices = (vertices.astype(np.float64) @ m[:3, :3].T + m[:3, 3]).astype(np.float32)
        if np.linalg.det(m[:3, :3]) < 0:  # a mirror flips the winding; keep normals outward
            faces = faces[:, ::-1].copy()
    validate_mesh(vertices, faces, shape.mesh_path)
    return vertices, faces


def _few(names: list[str]) -> str:
    shown = ", ".join(f'"{n}"' for n in names[:3]) + (", ..." if len(names) > 3 else "")
    return f"{len(names)} shape{'s' if len(names) != 1 else ''} ({shown})"


def xml_to_scene(
    xml: XmlScene,
    default_material: RadioMaterialSpec | None = None,
    *,
    allow_unassigned: bool = False,
) -> tuple[Scene, dict[str, MeshSource], list[str]]:
    """Build the scene model and the meshes from a parsed XML scene.

    Shapes without a radio material get ``default_material``; without one they are an
    error, unless ``allow_unassigned`` (they are then left without a material, for the
    naming rules to fill in).
    """
    objects: list[SceneObject] = []
    meshes: dict[str, MeshSource] = {}
    changes = list(xml.changes)
    unassigned: list[XmlShape] = []
    rewritten: dict[str, list[str]] = {}  # shape type -> names baked into PLY
    defaulted: dict[str, list[str]] = {}  # why -> names given the default material
    for shape in xml.shapes:
        spec = shape.material.spec if shape.material is not None else None
        if spec is not None and shape.material is not None:
            provenance = Provenance(
                decided_by="source",
                rule=shape.material.id,
                detail=f'bsdf "{shape.material.id}" in {xml.path.name}',
            )
            preferred: str | None = shape.material.id
        elif default_material is not None:
            spec, preferred = default_material, None
            what = f"non-radio {shape.material.label}" if shape.material else "no bsdf"
            provenance = Provenance(
                decided_by="default", detail=f"{what} in {xml.path.name}; --default-material"
            )
            defaulted.setdefault(what, []).append(shape.name)
        else:
            unassigned.append(shape)
            if not allow_unassigned:
                continue
            provenance, preferred = None, None
        if shape.shape_type != "ply" or shape.to_world is not None:
            rewritten.setdefault(shape.shape_type, []).append(shape.name)
        meshes[shape.name] = functools.partial(shape_geometry, shape)
        objects.append(
            SceneObject(
                name=shape.name,
                mesh=f"{MESH_DIR}/{shape.name}.ply",
                material=spec,
                material_name=preferred,
                provenance=provenance,
            )
        )
    for what, names in defaulted.items():
        assert default_material is not None
        changes.append(
            f"{_few(names)} with {what}: given the default material {default_material.label()}"
        )
    for kind, names in rewritten.items():
        changes.append(f"{_few(names)}: {kind} geometry written as PLY in world coordinates")
    if unassigned and not allow_unassigned:
        first = unassigned[0]
        what = (
            f"non-radio {first.material.label} ({first.material.bsdf_type})"
            if first.material
            else "no bsdf"
        )
        raise MaterialError(
            f'{len(unassigned)} shapes have no radio material; first: "{first.name}" with {what}',
            path=xml.path,
            line=first.line,
            hint="Sionna RT rejects them: name the bsdf mat-itu_<type>, use an itu-radio-material, "
            "or pass --default-material concrete and refine with `scenekit materials assign`",
        )
    return Scene(source=str(xml.path), objects=tuple(objects)), meshes, changes


def load_scene_input(path: Path) -> tuple[Scene, dict[str, MeshSource]]:
    """A scene dir, or a Mitsuba XML file read as one (shapes may lack a material).

    Returns the scene model and where each object's mesh comes from, ready for
    :func:`scenekit.scene.scenedir.write_scene_dir`.
    """
    path = Path(path)
    if path.is_file() and path.suffix.lower() == ".xml":
        scene, meshes, _ = xml_to_scene(read_mitsuba_xml(path), allow_unassigned=True)
        return scene, meshes
    scene = read_scene_dir(path)
    return scene, mesh_sources(scene, path)
