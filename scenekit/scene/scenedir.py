"""Scene dirs: ``scene.xml`` + ``meshes/<name>.ply`` + ``scene.json``, written atomically.

The XML uses explicit ``itu-radio-material`` / ``radio-material`` /
``absorber-radio-material`` bsdfs and shape ids ``mesh-<name>``, so Sionna RT 2.2 loads
it with ``merge_shapes=False`` and keeps every object name.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

from lxml import etree

from scenekit._version import __version__
from scenekit.atomic import atomic_dir
from scenekit.confine import confined
from scenekit.errors import OutputExistsError, SceneFormatError
from scenekit.scene.mesh_io import Faces, Vertices, read_ply_header, write_ply
from scenekit.scene.mitsuba_xml import legacy_itu_type, material_name
from scenekit.scene.model import RadioMaterialSpec, Scene
from scenekit.tomlfile import validate_model

SCENE_XML = "scene.xml"
SCENE_JSON = "scene.json"
MESH_DIR = "meshes"
XML_VERSION = "2.1.0"
VACUUM_COLOR = (0.9, 0.9, 0.9)  # Sionna 2.2 has no display colour for vacuum and fails without one

MeshSource = Path | tuple[Vertices, Faces] | Callable[[], tuple[Vertices, Faces]]
"""A mesh to put in a scene dir: a PLY to copy, arrays, or a loader called when needed."""


def _clean_id(raw: str) -> str:
    """A bsdf id that Sionna will not reinterpret (no ``mat-``/``itu_`` legacy prefixes)."""
    name = material_name(raw)
    legacy = legacy_itu_type(raw)
    if legacy is not None:
        name = legacy
    return name or "material"


def material_ids(scene: Scene) -> dict[RadioMaterialSpec, str]:
    """One stable, unique bsdf id per distinct material spec, in object order."""
    groups: dict[RadioMaterialSpec, list[str | None]] = {}
    for obj in scene.objects:
        if obj.material is not None:
            groups.setdefault(obj.material, []).append(obj.material_name)
    taken = set(scene.names())
    ids: dict[RadioMaterialSpec, str] = {}
    for spec, preferred in groups.items():
        named = {p for p in preferred if p}
        base = _clean_id(named.pop()) if len(named) == 1 else (spec.itu_type or spec.kind)
        candidates = [base, f"{base}-{spec.thickness_m * 1000:g}mm"]
        candidates += [f"{base}-{i}" for i in range(2, len(groups) + 2)]
        choice = next(c for c in candidates if c not in taken)
        taken.add(choice)
        ids[spec] = choice
    return ids


def _prop(parent: etree._Element, tag: str, name: str, value: str) -> None:
    etree.SubElement(parent, tag, name=name, value=value)


def _fmt(x: float) -> str:
    return repr(float(x))


def scene_xml_bytes(scene: Scene) -> bytes:
    """The Mitsuba XML for ``scene`` (objects without a material are an error)."""
    missing = [o.name for o in scene.objects if o.material is None]
    if missing:
        raise SceneFormatError(
            f"{len(missing)} objects have no material: {', '.join(missing[:5])}"
            + (" ..." if len(missing) > 5 else ""),
            hint="run `scenekit materials assign` or pass --default-material",
        )
    root = etree.Element("scene", version=XML_VERSION)
    root.text = "\n"
    ids = material_ids(scene)
    for spec, bsdf_id in ids.items():
        if spec.kind == "itu":
            bsdf = etree.SubElement(root, "bsdf", type="itu-radio-material", id=bsdf_id)
            _prop(bsdf, "string", "type", spec.itu_type or "")
        elif spec.kind == "custom":
            bsdf = etree.SubElement(root, "bsdf", type="radio-material", id=bsdf_id)
            _prop(bsdf, "float", "relative_permittivity", _fmt(spec.relative_permittivity or 1.0))
            _prop(bsdf, "float", "conductivity", _fmt(spec.conductivity_s_per_m or 0.0))
        else:
            bsdf = etree.SubElement(root, "bsdf", type="absorber-radio-material", id=bsdf_id)
        if spec.kind != "absorber":
            _prop(bsdf, "float", "thickness", _fmt(spec.thickness_m))
            if spec.scattering_coefficient:
                _prop(bsdf, "float", "scattering_coefficient", _fmt(spec.scattering_coefficient))
            if spec.xpd_coefficient:
                _prop(bsdf, "float", "xpd_coefficient", _fmt(spec.xpd_coefficient))
        color = spec.color or (VACUUM_COLOR if spec.itu_type == "vacuum" else None)
        if color is not None:
            _prop(bsdf, "rgb", "color", " ".join(_fmt(c) for c in color))
    for obj in scene.objects:
        assert obj.material is not None
        shape = etree.SubElement(root, "shape", type="ply", id=f"mesh-{obj.name}")
        _prop(shape, "string", "filename", obj.mesh)
        _prop(shape, "boolean", "face_normals", "true")
        etree.SubElement(shape, "ref", id=ids[obj.material], name="bsdf")
    etree.indent(root, space="    ")
    xml: bytes = etree.tostring(root, encoding="utf-8", xml_declaration=False)
    return xml + b"\n"


def scene_json_bytes(scene: Scene) -> bytes:
    """``scene.json``: the scene model, with each object's thickness spelled out."""
    data = scene.model_dump(mode="json", exclude_none=True)
    data["generator"] = f"scenekit {__version__}"
    return (json.dumps(data, indent=2, ensure_ascii=False) + "\n").encode("utf-8")


def _is_scene_dir(path: Path) -> bool:
    return (path / SCENE_JSON).is_file() or (path / SCENE_XML).is_file()


def write_scene_dir(
    scene: Scene,
    meshes: Mapping[str, MeshSource],
    out: Path,
    *,
    overwrite: bool = False,
    progress: Callable[[], None] | None = None,
) -> None:
    """Write ``scene`` into ``out`` as a whole: nothing of ``out`` changes unless all succeeds.

    ``meshes`` maps each object name to its mesh: an existing PLY file to copy byte for
    byte, arrays, or a loader (called one object at a time, so memory stays small).
    Each object's ``mesh`` field must be ``meshes/<file>.ply``. ``progress`` is called
    after each object.
    """
    out = Path(out)
    if out.exists():
        if not out.is_dir():
            raise OutputExistsError(f"{out} exists and is not a folder")
        if any(out.iterdir()) and not _is_scene_dir(out):
            raise OutputExistsError(
                f"{out} is a non-empty folder that is not a scene dir; refusing to replace it",
                hint="choose another -o",
            )
        if any(out.iterdir()) and not overwrite:
            raise OutputExistsError(f"{out} already exists", hint="pass --force to replace it")
    xml = scene_xml_bytes(scene)  # before any file is touched: fails on missing materials
    with atomic_dir(out) as stage:
        (stage / MESH_DIR).mkdir()
        for obj in scene.objects:
            rel = Path(obj.mesh)
            if rel.parts[:1] != (MESH_DIR,) or len(rel.parts) != 2 or rel.suffix != ".ply":
                raise SceneFormatError(
                    f"object {obj.name!r}: mesh must be {MESH_DIR}/<file>.ply, not {obj.mesh!r}"
                )
            src = meshes[obj.name]
            if isinstance(src, Path):
                read_ply_header(src)
                shutil.copyfile(src, stage / rel)
            else:
                vertices, faces = src() if callable(src) else src
                write_ply(stage / rel, vertices, faces, atomic=False)
            if progress is not None:
                progress()
        (stage / SCENE_XML).write_bytes(xml)
        (stage / SCENE_JSON).write_bytes(scene_json_bytes(scene))


def read_scene_dir(path: Path) -> Scene:
    """Load and validate ``scene.json`` of a scene dir (meshes must exist, inside the dir)."""
    path = Path(path)
    sidecar = path / SCENE_JSON
    if not sidecar.is_file():
        raise SceneFormatError(
            f"{path} is not a scene dir (no {SCENE_JSON})",
            hint="create one with `scenekit convert SCENE.xml -o DIR`",
        )
    try:
        raw = json.loads(sidecar.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        line = getattr(exc, "lineno", None)
        raise SceneFormatError(f"invalid JSON: {exc}", path=sidecar, line=line) from None
    scene = validate_model(raw, Scene, path=sidecar, error=SceneFormatError)
    for obj in scene.objects:
        full = confined(path, obj.mesh)
        if full is None:
            raise SceneFormatError(
                f"object {obj.name!r}: mesh path {obj.mesh!r} escapes the scene dir", path=sidecar
            )
        if not full.is_file():
            raise SceneFormatError(
                f"object {obj.name!r}: mesh {obj.mesh!r} not found", path=sidecar
            )
    return scene


def mesh_sources(scene: Scene, folder: Path) -> dict[str, MeshSource]:
    """The existing mesh files of a scene dir, for copying into a new one."""
    return {o.name: Path(folder) / o.mesh for o in scene.objects}


def scene_sha256(root: Path, files: Sequence[Path]) -> str:
    """The scene's identity: sha256 over its files' paths (relative to ``root``) and contents
    (``scenekit simulate`` stores it as ``scene_sha256``; exports check it)."""
    import hashlib

    digest = hashlib.sha256()
    for path in sorted(set(files)):
        try:
            rel = path.resolve().relative_to(root.resolve()).as_posix()
        except ValueError:
            rel = path.name
        digest.update(rel.encode() + b"\0")
        digest.update(hashlib.sha256(path.read_bytes()).digest())
    return digest.hexdigest()
