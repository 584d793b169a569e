"""What every rule family sees: the parsed file, exact positions, and the scene's structure.

The structure mirrors how Sionna RT 2.2 reads a scene (``scene_utils.process_xml``): the
bsdfs it processes are the top-level ones and those nested directly in a shape; a bsdf whose
id (minus ``mat-``) starts with ``itu_`` / ``itu-`` is rebuilt as an ITU material from its
type, thickness and colour only.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from lxml import etree

from scenekit.lint.findings import Finding, Fix
from scenekit.lint.locator import Locator, Tag
from scenekit.scene.mitsuba_xml import legacy_itu_type, material_name, object_name

if TYPE_CHECKING:
    from scenekit.materials.itu import ItuTable

RADIO_TYPES = ("itu-radio-material", "radio-material", "absorber-radio-material")
PARAM_RE = re.compile(r"\$([A-Za-z_][A-Za-z0-9_]*)")
COLOR_NAMES = ("color", "reflectance", "base_color")


@dataclass
class Material:
    """A bsdf Sionna RT processes (top level or directly inside a shape)."""

    elem: etree._Element
    id: str | None
    type: str
    top_level: bool
    legacy: bool  # id-based rewrite applies (mat-itu_* / itu_* / itu-*)
    itu_type: str | None  # resolved ITU type for itu-radio-material or legacy ids
    itu_type_elem: etree._Element | None

    @property
    def name(self) -> str | None:
        """Sionna's material name (id without ``mat-``)."""
        return material_name(self.id) if self.id is not None else None

    @property
    def is_itu(self) -> bool:
        """Whether Sionna builds an ITU material from it."""
        return self.legacy or self.type == "itu-radio-material"

    @property
    def is_radio(self) -> bool:
        """Whether Sionna accepts it on a shape."""
        return self.legacy or self.type in RADIO_TYPES


@dataclass
class Shape:
    """A ``<shape>`` element and the material it ends up with."""

    elem: etree._Element
    id: str | None
    type: str
    material: Material | None
    material_elem: etree._Element | None  # the <ref> or nested <bsdf> that gives it
    dangling: bool  # its <ref> points nowhere

    @property
    def object_name(self) -> str | None:
        """Sionna's object name (id without ``mesh-``)."""
        return object_name(self.id) if self.id is not None else None


@dataclass
class Settings:
    """Resolved, per-run settings the rules need (no selection logic here)."""

    frequency_hz: float | None = None
    band_hz: tuple[float, float] | None = None
    check_mesh_data: bool = True
    naming_rules: object | None = None  # scenekit.materials.rules.NamingRules
    itu_table: ItuTable | None = None
    root: Path | None = None  # folder scene paths may not leave (default: the scene's folder)


@dataclass
class Context:
    """One file being linted."""

    path: Path
    data: bytes
    root: etree._Element
    locator: Locator
    settings: Settings
    elements: list[etree._Element]
    findings: list[Finding] = field(default_factory=list)
    _index: dict[etree._Element, int] = field(default_factory=dict)
    defaults: dict[str, str] = field(default_factory=dict)
    ids: dict[str, list[etree._Element]] = field(default_factory=dict)
    materials: list[Material] = field(default_factory=list)
    shapes: list[Shape] = field(default_factory=list)
    referenced: set[str] = field(default_factory=set)
    has_includes: bool = False
    enabled: frozenset[str] | None = None  # the codes this file reports (None: every rule)

    def wants(self, code: str) -> bool:
        """Whether ``code`` is reported for this file (to skip work nobody reads)."""
        return self.enabled is None or code in self.enabled

    def __post_init__(self) -> None:
        self._index = {e: i for i, e in enumerate(self.elements)}

    @property
    def scene_dir(self) -> Path:
        """Folder that relative mesh paths resolve against."""
        return self.path.parent

    # -- positions --------------------------------------------------------------------

    def tag(self, elem: etree._Element) -> Tag | None:
        """The locator's record of ``elem``'s start tag."""
        i = self._index.get(elem)
        return self.locator.tags[i] if i is not None else None

    def span(self, elem: etree._Element, attr: str | None = None) -> tuple[int, int]:
        """Byte span of an element's start tag, or of one attribute's value."""
        tag = self.tag(elem)
        if tag is None:  # pragma: no cover - the locator always aligns with lxml
            line = elem.sourceline or 1
            return self.locator.line_span(line)
        if attr is not None:
            found = self.locator.attr_span(tag, attr)
            if found is not None:
                return found
        return tag.start, tag.tag_end

    def report(
        self,
        code: str,
        elem: etree._Element | None,
        message: str,
        *,
        attr: str | None = None,
        fix: Fix | None = None,
        span: tuple[int, int] | None = None,
    ) -> None:
        """Record a finding at ``elem`` (or ``attr`` of it, or an explicit byte span)."""
        if span is None:
            span = self.span(elem, attr) if elem is not None else (0, 0)
        start, end = span
        self.findings.append(
            Finding(
                code=code,
                message=message,
                path=self.path,
                start=self.locator.position(start),
                end=self.locator.position(end) if end > start else self.locator.position(start),
                offset=start,
                fix=fix,
            )
        )

    # -- values -----------------------------------------------------------------------

    def value(self, elem: etree._Element, attr: str = "value") -> str | None:
        """An attribute with ``$param`` substituted from ``<default>``s (unknown ones kept)."""
        raw = elem.get(attr)
        if raw is None or "$" not in raw:
            return raw
        return PARAM_RE.sub(lambda m: self.defaults.get(m.group(1), m.group(0)), raw)

    def unresolved(self, text: str) -> bool:
        """Whether a substituted value still holds a ``$param``."""
        return PARAM_RE.search(text) is not None


def props(elem: etree._Element) -> list[etree._Element]:
    """Direct child elements carrying a ``name`` attribute (Mitsuba properties)."""
    return [c for c in elem if isinstance(c.tag, str) and c.get("name") is not None]


def find_prop(
    elem: etree._Element, name: str, tags: Sequence[str] | None = None
) -> etree._Element | None:
    """First direct child property called ``name`` (optionally of one of ``tags``)."""
    for c in elem:
        if isinstance(c.tag, str) and c.get("name") == name and (tags is None or c.tag in tags):
            return c
    return None


def build_structure(ctx: Context) -> None:
    """Fill ``ctx.defaults``, ``ids``, ``materials``, ``shapes`` and ``referenced``."""
    root = ctx.root
    for elem in ctx.elements:
        eid = elem.get("id")
        if eid is not None and elem.tag != "ref":
            ctx.ids.setdefault(ctx.value(elem, "id") or eid, []).append(elem)
        if elem.tag == "default" and elem.getparent() is root:
            name = elem.get("name")
            if name is not None and name not in ctx.defaults:
                ctx.defaults[name] = elem.get("value", "")
        elif elem.tag == "include":
            ctx.has_includes = True
        elif elem.tag == "ref":
            rid = elem.get("id")
            if rid is not None:
                ctx.referenced.add(ctx.value(elem, "id") or rid)
    by_elem: dict[etree._Element, Material] = {}

    def material(elem: etree._Element, top: bool, register: bool = True) -> Material:
        found = by_elem.get(elem)
        if found is not None:
            return found
        raw_id = elem.get("id")
        mid = ctx.value(elem, "id") if raw_id is not None else None
        btype = ctx.value(elem, "type") or ""
        legacy = mid is not None and legacy_itu_type(mid) is not None
        itu_type: str | None = None
        type_elem = find_prop(elem, "type", ("string",)) if legacy else find_prop(elem, "type")
        if legacy:
            itu_type = ctx.value(type_elem) if type_elem is not None else legacy_itu_type(mid or "")
        elif btype == "itu-radio-material" and type_elem is not None:
            itu_type = ctx.value(type_elem)
        mat = Material(elem, mid, btype, top, legacy, itu_type, type_elem)
        if register:
            by_elem[elem] = mat
            ctx.materials.append(mat)
        return mat

    for child in root:
        if child.tag == "bsdf":
            material(child, True)
    for shape in root.iter("shape"):
        for child in shape:
            if child.tag == "bsdf":
                material(child, False)
    mats_by_id = {m.id: m for m in ctx.materials if m.id is not None and m.top_level}
    for shape in root.iter("shape"):
        mat: Material | None = None
        mat_elem: etree._Element | None = None
        dangling = False
        for child in shape:
            if child.tag == "bsdf":
                mat, mat_elem = by_elem[child], child
                break
            if child.tag == "ref" and child.get("name", "bsdf") == "bsdf":
                rid = ctx.value(child, "id")
                mat_elem = child
                if rid in mats_by_id:
                    mat = mats_by_id[rid]
                elif rid in ctx.ids:
                    target = ctx.ids[rid][0]
                    if target.tag == "bsdf":
                        mat = material(target, False, register=False)
                else:
                    dangling = True
                break
        sid = ctx.value(shape, "id") if shape.get("id") is not None else None
        ctx.shapes.append(
            Shape(shape, sid, ctx.value(shape, "type") or "", mat, mat_elem, dangling)
        )


Check = Callable[[Context], None]
