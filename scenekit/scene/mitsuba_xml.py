"""Read Mitsuba 3 XML scenes the way Sionna RT 2.2 reads them, safely.

Accepts what people have: Sionna's bundled scenes, Blender / Mitsuba add-on exports with
``mat-itu_*`` visual bsdfs, ``radio-material`` custom bsdfs, ply/obj/serialized meshes,
``cube``/``rectangle`` primitives, ``to_world`` transforms, ``<default>``/``$param``
substitution, ``<include>`` and ``<ref>``. Everything that Sionna would reject, or that is
unsafe (paths escaping the scene folder, DTDs, entities), is a :class:`ScenekitError`
naming the file and line.
"""

from __future__ import annotations

import functools
import io
import math
import os
import re
import stat as stat_mod
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import numpy.typing as npt
from lxml import etree

from scenekit.errors import (
    MaterialError,
    MeshError,
    SceneFormatError,
    ScenekitError,
    UnsafeSceneError,
)
from scenekit.scene.mesh_io import MESH_SUFFIXES
from scenekit.scene.model import RadioMaterialSpec
from scenekit.scene.xmlsafe import parse_xml_file

RADIO_BSDFS = ("itu-radio-material", "radio-material", "absorber-radio-material")
MESH_SHAPES = ("ply", "obj", "serialized")
PRIMITIVE_SHAPES = ("cube", "rectangle")
ANALYTIC_SHAPES = ("sphere", "disk", "cylinder")
MAX_INCLUDE_DEPTH = 8
_PARAM = re.compile(r"\$([A-Za-z_][A-Za-z0-9_]*)")

Matrix = npt.NDArray[np.float64]

_OBJECT = frozenset({"type", "id", "name"})
_PROPERTY = frozenset({"name", "value"})
_STEP = frozenset({"value", "x", "y", "z"})
MITSUBA_ATTRIBUTES: dict[str, frozenset[str]] = {
    # what Mitsuba 3.9's parser accepts on each element (probed one attribute at a time)
    "scene": _OBJECT | {"version"},
    **{
        t: _OBJECT
        for t in (
            "shape",
            "bsdf",
            "texture",
            "emitter",
            "sensor",
            "film",
            "rfilter",
            "sampler",
            "integrator",
            "medium",
            "volume",
            "phase",
        )
    },
    **{t: _PROPERTY for t in ("float", "integer", "boolean", "string", "rgb", "default")},
    "spectrum": _PROPERTY | {"filename"},
    "point": _PROPERTY | {"x", "y", "z"},
    "vector": _PROPERTY | {"x", "y", "z"},
    "transform": frozenset({"name"}),
    "translate": _STEP,
    "scale": _STEP,
    "rotate": _STEP | {"angle"},
    "matrix": frozenset({"value"}),
    "lookat": frozenset({"origin", "target", "up"}),
    "ref": frozenset({"id", "name"}),
    "include": frozenset({"filename"}),
    "path": frozenset({"value"}),
    "alias": frozenset({"id", "as"}),
}
"""Every element Mitsuba 3 knows, and the attributes it accepts there (others: refused)."""


@functools.cache
def _markup_dtd() -> etree.DTD:
    """A DTD declaring exactly :data:`MITSUBA_ATTRIBUTES` (any content, optional attributes)."""
    decls = [
        f"<!ELEMENT {tag} ANY><!ATTLIST {tag} "
        + " ".join(f"{name} CDATA #IMPLIED" for name in sorted(allowed))
        + ">"
        for tag, allowed in MITSUBA_ATTRIBUTES.items()
    ]
    return etree.DTD(io.StringIO("".join(decls)))


def known_markup(root: etree._Element) -> bool:
    """Whether every element under ``root`` (itself included) is one Mitsuba knows and has
    only attributes it accepts there (:data:`MITSUBA_ATTRIBUTES`), checked in one C pass.

    A namespaced tag or attribute (``xml:id`` too) counts as unknown. False means: look
    element by element.
    """
    return bool(_markup_dtd().validate(root))


@dataclass
class XmlMaterial:
    """A top-level or shape-nested bsdf, as Sionna will interpret it."""

    id: str
    bsdf_type: str
    line: int
    spec: RadioMaterialSpec | None  # None: not a radio material and no ITU naming
    notes: list[str] = field(default_factory=list)

    @property
    def label(self) -> str:
        """How messages name it: ``bsdf "wood"``, or ``an unnamed twosided bsdf``."""
        return f'bsdf "{self.id}"' if self.id else f"an unnamed {self.bsdf_type} bsdf"


@dataclass
class XmlShape:
    """One ``<shape>``: its object name, geometry source and material."""

    name: str
    shape_id: str | None
    shape_type: str
    line: int
    mesh_path: Path | None = None  # absolute, inside the scene folder
    mesh_ref: str | None = None  # as written in the XML
    shape_index: int = 0
    to_world: Matrix | None = None
    material: XmlMaterial | None = None


@dataclass
class XmlScene:
    """A parsed scene file."""

    path: Path
    version: str
    materials: dict[str, XmlMaterial]
    shapes: list[XmlShape]
    changes: list[str] = field(default_factory=list)


def object_name(shape_id: str) -> str:
    """Sionna's object name for a shape id: the id without a ``mesh-`` prefix."""
    return shape_id[5:] if shape_id.startswith("mesh-") else shape_id


def material_name(bsdf_id: str) -> str:
    """Sionna's material name for a bsdf id: the id without a ``mat-`` prefix."""
    return bsdf_id[4:] if bsdf_id.startswith("mat-") else bsdf_id


def legacy_itu_type(bsdf_id: str) -> str | None:
    """The ITU type encoded in a legacy id (``mat-itu_concrete`` -> ``concrete``), if any."""
    name = material_name(bsdf_id)
    if name.startswith(("itu_", "itu-")):
        return name[4:]
    return None


def rotation_3x3(axis: npt.NDArray[np.float64], angle_rad: float) -> Matrix:
    """Mitsuba's ``<rotate>``: the rotation by ``angle_rad`` [rad] about the unit vector
    ``axis`` (Rodrigues' formula), as a 3x3 matrix."""
    x, y, z = axis
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    k = np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]])
    rot: Matrix = c * np.eye(3) + s * k + (1 - c) * np.outer([x, y, z], [x, y, z])
    return rot


def lookat_4x4(
    origin: npt.NDArray[np.float64], forward: npt.NDArray[np.float64], left: npt.NDArray[np.float64]
) -> Matrix:
    """Mitsuba's ``<lookat>`` frame from ``origin`` [m] and the unit view direction
    ``forward`` and unit ``left`` (``up x forward``, normalised): columns left, up, forward,
    origin."""
    step = np.eye(4)
    step[:3, 0], step[:3, 1], step[:3, 2], step[:3, 3] = (
        left,
        np.cross(forward, left),
        forward,
        origin,
    )
    return step


class _Reader:
    def __init__(self, path: Path, params: Mapping[str, str], copy_external: bool) -> None:
        self.path = path
        self.folder = path.parent.resolve()
        self.cli_params = dict(params)
        self.params: dict[str, str] = {}
        self.materials: dict[str, XmlMaterial] = {}
        self.shapes: list[XmlShape] = []
        self.changes: list[str] = []
        self.file = path
        self.copy_external = copy_external
        self.external: list[str] = []  # mesh paths outside the folder, read with consent
        self.other_ids: dict[str, str] = {}  # id -> tag of emitters, textures, ...
        self.pending: list[tuple[XmlShape, str, etree._Element, Path]] = []  # forward <ref>s

    # -- helpers ------------------------------------------------------------------------
    def err(
        self, cls: type[ScenekitError], msg: str, elem: etree._Element, hint: str = ""
    ) -> ScenekitError:
        return cls(msg, path=self.file, line=elem.sourceline, hint=hint or None)

    def attr(self, elem: etree._Element, name: str) -> str | None:
        raw = elem.get(name)
        if raw is None:
            return None

        def sub(m: re.Match[str]) -> str:
            key = m.group(1)
            if key in self.cli_params:
                return self.cli_params[key]
            if key in self.params:
                return self.params[key]
            raise self.err(
                SceneFormatError,
                f'unresolved parameter ${key} in {elem.tag} {name}="{raw}"',
                elem,
                hint=f'add <default name="{key}" value="..."/> or pass --param {key}=VALUE',
            )

        return _PARAM.sub(sub, raw)

    def req(self, elem: etree._Element, name: str) -> str:
        value = self.attr(elem, name)
        if value is None:
            raise self.err(SceneFormatError, f"<{elem.tag}> lacks the '{name}' attribute", elem)
        return value

    def number(self, elem: etree._Element, name: str = "value") -> float:
        text = self.req(elem, name)
        try:
            value = float(text)
        except ValueError:
            raise self.err(SceneFormatError, f'{name}="{text}" is not a number', elem) from None
        if not math.isfinite(value):
            raise self.err(SceneFormatError, f'{name}="{text}" is not finite', elem)
        return value

    def vector(self, elem: etree._Element, name: str = "value") -> list[float]:
        text = self.req(elem, name)
        try:
            values = [float(v) for v in text.replace(",", " ").split()]
        except ValueError:
            raise self.err(
                SceneFormatError, f'{name}="{text}" is not a list of numbers', elem
            ) from None
        if not all(math.isfinite(v) for v in values):
            raise self.err(SceneFormatError, f'{name}="{text}" has non-finite numbers', elem)
        return values

    def props(self, elem: etree._Element) -> dict[str, tuple[str, etree._Element]]:
        """Named property children: name -> (tag, element)."""
        out: dict[str, tuple[str, etree._Element]] = {}
        for child in elem:
            if isinstance(child.tag, str) and child.get("name") is not None:
                out[self.req(child, "name")] = (child.tag, child)
        return out

    def inside(self, ref: str, elem: etree._Element, what: str) -> Path:
        """Resolve ``ref`` against the scene folder; refuse anything that escapes it.

        With ``copy_external`` a *mesh* outside the folder is accepted when it is a regular
        file of a mesh type owned by the user running scenekit (their own shared
        ``meshes/``); ``convert`` then writes it into the new scene dir. Includes never leave.
        """
        candidate = Path(ref.replace("\\", "/"))
        if candidate.is_absolute():
            full = candidate.resolve()
        elif what == "include":  # Mitsuba: the including file's folder, then the scene's
            local = (self.file.parent / candidate).resolve()
            full = local if _is_file(local) else (self.folder / candidate).resolve()
        else:
            full = (self.folder / candidate).resolve()
        if full.is_relative_to(self.folder):
            return full
        if what == "mesh" and self.copy_external and _own_mesh_file(full):
            self.external.append(ref)
            return full
        hint = "keep meshes and includes inside the scene's folder"
        if what == "mesh":
            hint = (
                "copy the mesh into the scene folder, or convert with --copy-external "
                "(meshes you own are then written into the new scene dir)"
            )
        raise self.err(
            UnsafeSceneError,
            f'{what} path "{ref}" escapes the scene folder {self.folder}',
            elem,
            hint=hint,
        )

    # -- materials ----------------------------------------------------------------------
    def material(self, elem: etree._Element, nested: bool = False) -> XmlMaterial:
        bsdf_type = self.req(elem, "type")
        bsdf_id = self.attr(elem, "id") or self.attr(elem, "name")
        if not bsdf_id and nested and bsdf_type not in RADIO_BSDFS:
            # a shape's own visual bsdf: not a radio material, so --default-material covers it
            return XmlMaterial("", bsdf_type, elem.sourceline or 0, None)
        if not bsdf_id:
            raise self.err(
                SceneFormatError,
                "bsdf without an id",
                elem,
                hint='Sionna RT requires an id on every bsdf, e.g. id="concrete"',
            )
        props = self.props(elem)
        notes: list[str] = []

        def fnum(key: str, default: float) -> float:
            if key not in props:
                return default
            return self.number(props[key][1])

        color: tuple[float, float, float] | None = None
        for key in ("color", "reflectance", "base_color"):
            found = elem.find(f".//rgb[@name='{key}']")
            if found is not None:
                rgb = self.vector(found)
                if len(rgb) == 1:
                    rgb = rgb * 3
                if len(rgb) == 3:
                    color = (rgb[0], rgb[1], rgb[2])
                break
        legacy = legacy_itu_type(bsdf_id)
        spec: RadioMaterialSpec | None
        try:
            if legacy is not None:
                itu_type = legacy
                if "type" in props and props["type"][0] == "string":
                    itu_type = self.req(props["type"][1], "value")
                if bsdf_type != "itu-radio-material":
                    notes.append(
                        f"legacy name: {bsdf_type} bsdf becomes itu-radio-material {itu_type}"
                    )
                if "scattering_coefficient" in props:
                    notes.append("scattering_coefficient dropped (Sionna ignores it on legacy ids)")
                spec = RadioMaterialSpec(
                    kind="itu", itu_type=itu_type, thickness_m=fnum("thickness", 0.1), color=color
                )
            elif bsdf_type == "itu-radio-material":
                if "type" not in props:
                    raise self.err(
                        MaterialError,
                        f'itu-radio-material "{bsdf_id}" has no <string name="type">',
                        elem,
                        hint='add e.g. <string name="type" value="concrete"/>',
                    )
                spec = RadioMaterialSpec(
                    kind="itu",
                    itu_type=self.req(props["type"][1], "value"),
                    thickness_m=fnum("thickness", 0.1),
                    scattering_coefficient=fnum("scattering_coefficient", 0.0),
                    xpd_coefficient=fnum("xpd_coefficient", 0.0),
                    color=color,
                )
            elif bsdf_type == "radio-material":
                spec = RadioMaterialSpec(
                    kind="custom",
                    relative_permittivity=fnum("relative_permittivity", 1.0),
                    conductivity_s_per_m=fnum("conductivity", 0.0),
                    thickness_m=fnum("thickness", 0.1),
                    scattering_coefficient=fnum("scattering_coefficient", 0.0),
                    xpd_coefficient=fnum("xpd_coefficient", 0.0),
                    color=color,
                )
            elif bsdf_type == "absorber-radio-material":
                spec = RadioMaterialSpec(kind="absorber", color=color)
            else:
                spec = None
        except ValueError as exc:  # pydantic range checks
            first = exc.errors()[0] if hasattr(exc, "errors") else {"msg": str(exc), "loc": ()}
            where = ".".join(str(p) for p in first.get("loc", ()))
            raise self.err(
                MaterialError, f'bsdf "{bsdf_id}": {where} {first["msg"]}'.replace("  ", " "), elem
            ) from None
        return XmlMaterial(
            id=bsdf_id, bsdf_type=bsdf_type, line=elem.sourceline or 0, spec=spec, notes=notes
        )

    # -- transforms ---------------------------------------------------------------------
    def xyz(
        self, op: etree._Element, name: str = "value", *, broadcast: bool = False
    ) -> list[float]:
        """Three numbers from ``name`` (one is repeated when ``broadcast``)."""
        v = self.vector(op, name)
        if broadcast and len(v) == 1:
            v = v * 3
        if len(v) != 3:
            raise self.err(
                SceneFormatError,
                f'<{op.tag}> {name}="{op.get(name)}" has {len(v)} numbers, not 3',
                op,
                hint=f'write {name}="x y z"',
            )
        return v

    def scalar(self, op: etree._Element, name: str, default: float) -> float:
        """An optional finite number attribute (``x``, ``y``, ``z``), ``default`` when absent."""
        return default if op.get(name) is None else self.number(op, name)

    def transform(self, elem: etree._Element) -> Matrix:
        m = np.eye(4)
        for op in elem:
            if not isinstance(op.tag, str):
                continue
            step = np.eye(4)
            if op.tag == "translate":
                if op.get("value") is not None:
                    v = self.xyz(op)
                else:
                    v = [self.scalar(op, k, 0.0) for k in ("x", "y", "z")]
                step[:3, 3] = v
            elif op.tag == "scale":
                if op.get("value") is not None:
                    v = self.xyz(op, broadcast=True)
                else:
                    v = [self.scalar(op, k, 1.0) for k in ("x", "y", "z")]
                step[:3, :3] = np.diag(v)
            elif op.tag == "rotate":
                if op.get("value") is not None:
                    axis = np.array(self.xyz(op))
                else:
                    axis = np.array([self.scalar(op, k, 0.0) for k in ("x", "y", "z")])
                angle = math.radians(self.number(op, "angle"))
                with np.errstate(over="ignore"):
                    n = float(np.linalg.norm(axis))
                if not 0 < n < math.inf:
                    raise self.err(SceneFormatError, "rotate axis is zero (or overflows)", op)
                step[:3, :3] = rotation_3x3(axis / n, angle)
            elif op.tag == "matrix":
                v = self.vector(op)
                if len(v) == 9:
                    step[:3, :3] = np.array(v).reshape(3, 3)
                elif len(v) == 16:
                    step = np.array(v).reshape(4, 4)
                else:
                    raise self.err(SceneFormatError, "matrix needs 9 or 16 values", op)
            elif op.tag == "lookat":
                step = self.lookat(op)
            else:
                raise self.err(SceneFormatError, f"unknown transform <{op.tag}>", op)
            with np.errstate(over="ignore", invalid="ignore"):
                m = step @ m
            if not np.isfinite(m).all():
                raise self.err(
                    SceneFormatError,
                    f"<{op.tag}> makes the transform overflow (numbers too large)",
                    op,
                    hint="use metres and scales of sensible size",
                )
        return m

    def lookat(self, op: etree._Element) -> Matrix:
        """The camera-style frame of ``<lookat origin target up>``."""
        origin = np.array(self.xyz(op, "origin"))
        target = np.array(self.xyz(op, "target"))
        up = np.array(self.xyz(op, "up")) if op.get("up") else np.array([0, 1.0, 0])
        with np.errstate(over="ignore", invalid="ignore"):
            d = target - origin
            dn = float(np.linalg.norm(d))
        if not 0 < dn < math.inf:
            raise self.err(SceneFormatError, "lookat target is the origin (no view direction)", op)
        d /= dn
        with np.errstate(over="ignore", invalid="ignore"):
            left = np.cross(up, d)
            ln = float(np.linalg.norm(left))
        if not ln > 1e-12 * max(1.0, float(np.linalg.norm(up))) or not math.isfinite(ln):
            raise self.err(
                SceneFormatError,
                "lookat up is zero or parallel to the view direction",
                op,
                hint='give an up="x y z" that is not along target - origin',
            )
        left /= ln
        return lookat_4x4(origin, d, left)

    # -- shapes -------------------------------------------------------------------------
    def shape(self, elem: etree._Element, index: int) -> XmlShape:
        shape_type = self.req(elem, "type")
        shape_id = self.attr(elem, "id")
        name = object_name(shape_id) if shape_id else f"shape_{index:03d}"
        line = elem.sourceline or 0
        if shape_type in ANALYTIC_SHAPES:
            raise self.err(
                MeshError,
                f'shape "{name}" is an analytic {shape_type}; Sionna RT traces only triangle meshes',
                elem,
                hint="export it as a ply/obj mesh",
            )
        if shape_type not in MESH_SHAPES + PRIMITIVE_SHAPES:
            raise self.err(
                MeshError,
                f'shape "{name}" has unsupported type "{shape_type}"',
                elem,
                hint=f"use one of {', '.join(MESH_SHAPES + PRIMITIVE_SHAPES)}",
            )
        shape = XmlShape(name=name, shape_id=shape_id, shape_type=shape_type, line=line)
        props = self.props(elem)
        if shape_type in MESH_SHAPES:
            if "filename" not in props:
                raise self.err(MeshError, f'shape "{name}" has no filename', elem)
            ref = self.req(props["filename"][1], "value")
            full = self.inside(ref, props["filename"][1], "mesh")
            if not _is_file(full):
                raise self.err(
                    MeshError,
                    f'mesh file "{ref}" of shape "{name}" not found',
                    props["filename"][1],
                    hint=f"looked for {full}",
                )
            if full.suffix.lower() not in MESH_SUFFIXES:
                raise self.err(MeshError, f'mesh "{ref}" is not .ply/.obj/.serialized', elem)
            shape.mesh_path, shape.mesh_ref = full, ref
            if "shape_index" in props:
                index_elem = props["shape_index"][1]
                value = self.number(index_elem)
                if value < 0 or value != int(value):
                    raise self.err(
                        SceneFormatError,
                        f'shape "{name}": shape_index {value:g} is not a whole number >= 0',
                        index_elem,
                    )
                shape.shape_index = int(value)
        for child in elem:
            if not isinstance(child.tag, str):
                continue
            if child.tag == "transform" and self.attr(child, "name") in ("to_world", "toWorld"):
                shape.to_world = self.transform(child)
            elif child.tag == "bsdf" and shape.material is None:
                mat = self.material(child, nested=True)
                if mat.id:
                    self.materials.setdefault(mat.id, mat)
                shape.material = mat
            elif child.tag == "ref":
                # resolved after the whole scene is read: Mitsuba allows forward references,
                # and a <ref> may name an emitter or texture rather than the bsdf
                self.pending.append((shape, self.req(child, "id"), child, self.file))
        return shape

    def resolve_refs(self) -> None:
        """Give each shape the bsdf its first bsdf ``<ref>`` names (any order in the file)."""
        for shape, ref_id, elem, file in self.pending:
            if ref_id in self.materials:
                if shape.material is None:
                    shape.material = self.materials[ref_id]
            elif ref_id not in self.other_ids:
                raise SceneFormatError(
                    f'shape "{shape.name}" refers to undefined id "{ref_id}"',
                    path=file,
                    line=elem.sourceline,
                    hint="define a <bsdf> (or <emitter>) with that id, or fix the <ref>",
                )

    # -- document -----------------------------------------------------------------------
    def children(self, root: etree._Element, depth: int) -> None:
        for elem in root:
            if not isinstance(elem.tag, str):
                continue  # comments, processing instructions
            if elem.tag == "default":
                key = self.req(elem, "name")
                self.params.setdefault(key, self.req(elem, "value"))
            elif elem.tag == "bsdf":
                mat = self.material(elem)
                if mat.id in self.materials:
                    raise self.err(SceneFormatError, f'duplicate bsdf id "{mat.id}"', elem)
                self.materials[mat.id] = mat
            elif elem.tag == "shape":
                self.shapes.append(self.shape(elem, len(self.shapes)))
            elif elem.get("id") is not None:
                self.other_ids[self.attr(elem, "id") or ""] = str(elem.tag)
            elif elem.tag == "include":
                if depth >= MAX_INCLUDE_DEPTH:
                    raise self.err(UnsafeSceneError, "includes nested too deep", elem)
                target = self.inside(self.req(elem, "filename"), elem, "include")
                outer = self.file
                self.file = target
                inc_root = parse_xml_file(target).getroot()
                self.known_elements(inc_root)
                self.children(inc_root, depth + 1)
                self.file = outer
            # integrators, sensors, emitters, ... are ignored: Sionna does not use them

    def known_elements(self, root: etree._Element) -> None:
        """Mitsuba refuses elements it does not know; so do we (an <xi:include> is never
        expanded, so nothing it names is read)."""
        for elem in root.iter(etree.Element):
            if not isinstance(elem.tag, str) or elem.tag not in MITSUBA_ATTRIBUTES:
                qname = etree.QName(elem)
                shown = f"{elem.prefix}:{qname.localname}" if elem.prefix else qname.localname
                raise self.err(
                    SceneFormatError,
                    f"<{shown}> is not a Mitsuba element (Mitsuba and Sionna refuse the scene)",
                    elem,
                    hint="remove it; `scenekit lint` (SK010) lists every such element",
                )

    def read(self) -> XmlScene:
        tree = parse_xml_file(self.path)
        root = tree.getroot()
        self.known_elements(root)
        if root.tag != "scene":
            raise self.err(SceneFormatError, f"root element is <{root.tag}>, not <scene>", root)
        version = root.get("version")
        if not version:
            raise self.err(
                SceneFormatError,
                "<scene> has no version attribute",
                root,
                hint='Mitsuba needs it: <scene version="2.1.0">',
            )
        self.children(root, 0)
        self.resolve_refs()
        if self.external:
            shown = ", ".join(f'"{r}"' for r in self.external[:3])
            more = ", ..." if len(self.external) > 3 else ""
            self.changes.append(
                f"{len(self.external)} mesh file(s) outside the scene folder copied in "
                f"({shown}{more})"
            )
        seen: dict[str, XmlShape] = {}
        for shape in self.shapes:
            if shape.name in seen:
                raise SceneFormatError(
                    f'two shapes are both named "{shape.name}" (lines {seen[shape.name].line} and {shape.line})',
                    path=self.path,
                    line=shape.line,
                    hint="give every shape a unique id",
                )
            seen[shape.name] = shape
        for mat in self.materials.values():
            self.changes.extend(f'bsdf "{mat.id}": {n}' for n in mat.notes)
        return XmlScene(
            path=self.path,
            version=version,
            materials=self.materials,
            shapes=self.shapes,
            changes=self.changes,
        )


def read_mitsuba_xml(
    path: Path | str, params: Mapping[str, str] | None = None, *, copy_external: bool = False
) -> XmlScene:
    """Parse a Mitsuba 3 scene file; ``params`` override its ``<default>`` values.

    ``copy_external`` accepts meshes outside the scene folder that the user owns (see
    ``_Reader.inside``); off, any path leaving the folder is an :class:`UnsafeSceneError`.
    """
    return _Reader(Path(path), params or {}, copy_external).read()


def _is_file(path: Path) -> bool:
    """``path.is_file()``, False for names the OS refuses (too long, ...) rather than OSError."""
    try:
        return path.is_file()
    except OSError:
        return False


def _own_mesh_file(path: Path) -> bool:
    """A regular mesh file owned by the user running scenekit."""
    try:
        st = path.stat()
    except OSError:
        return False
    return (
        stat_mod.S_ISREG(st.st_mode)
        and path.suffix.lower() in MESH_SUFFIXES
        and st.st_uid == os.getuid()
    )
