"""What every rule family sees: the parsed file, exact positions, and the scene's structure.

The structure mirrors how Sionna RT 2.2 reads a scene (``scene_utils.process_xml``): the
bsdfs it processes are the top-level ones and those nested directly in a shape; a bsdf whose
id (minus ``mat-``) starts with ``itu_`` / ``itu-`` is rebuilt as an ITU material from its
type, thickness and colour only.
"""

from __future__ import annotations

import functools
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from lxml import etree

from scenekit.lint.findings import Finding, Fix
from scenekit.lint.locator import Locator, Tag
from scenekit.scene.mitsuba_xml import (
    MITSUBA_ATTRIBUTES,
    known_markup,
    legacy_itu_type,
    material_name,
    object_name,
)

if TYPE_CHECKING:
    from scenekit.materials.itu import ItuTable

RADIO_TYPES = ("itu-radio-material", "radio-material", "absorber-radio-material")
PARAM_RE = re.compile(r"\$([A-Za-z_][A-Za-z0-9_]*)")
COLOR_NAMES = ("color", "reflectance", "base_color")


@dataclass(slots=True, eq=False)
class Material:
    """A bsdf Sionna RT processes (top level or directly inside a shape); compared (and
    hashed) by identity, like the element it stands for."""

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


@dataclass(slots=True)
class Shape:
    """A ``<shape>`` element and the material it ends up with."""

    elem: etree._Element
    id: str | None
    type: str
    material: Material | None
    material_elem: etree._Element | None  # the <ref> or nested <bsdf> that gives it
    dangling: bool  # its <ref> points nowhere

    @property
    def label(self) -> str:
        """How messages name it: ``"mesh-wall"``, or ``<shape type="obj">`` without an id."""
        return f'"{self.id}"' if self.id else f'<shape type="{self.type}">'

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
    allow_outside: tuple[Path, ...] = ()  # further folders paths may lead to (shared meshes)


@dataclass
class Doc:
    """One parsed file of a scene: the main file or a fragment it includes."""

    path: Path
    data: bytes
    root: etree._Element
    locator: Locator
    _index: dict[etree._Element, int] | None = field(default=None, repr=False)

    @property
    def index(self) -> dict[etree._Element, int]:
        """Each element's position in document order (built on first use: positions are
        needed only for findings)."""
        if self._index is None:
            self._index = {e: i for i, e in enumerate(self.root.iter(etree.Element))}
        return self._index

    @functools.cached_property
    def known_markup(self) -> bool:
        """No namespace, and only elements and attributes Mitsuba accepts (SK010/SK011
        cannot fire here, and only object elements carry ids)."""
        return b"xmlns" not in self.data and known_markup(self.root)

    @functools.cached_property
    def may_have_params(self) -> bool:
        """Whether an attribute value may hold a ``$`` (written, or as a character reference)."""
        data = self.data
        return b"$" in data or (b"&" in data and b"&#" in data)  # one-byte searches are fast


@dataclass
class Context:
    """One scene being linted, as Mitsuba assembles it from its file and its includes.

    ``path``/``data``/``root``/``locator`` are the main file's; ``elements`` is the assembled
    scene in document order, each ``<include>`` followed by the included file's elements
    (the fragment's own ``<scene>`` root left out). Findings land in the file an element is in.
    """

    path: Path
    data: bytes
    root: etree._Element
    locator: Locator
    settings: Settings
    findings: list[Finding] = field(default_factory=list)
    defaults: dict[str, str] = field(default_factory=dict)
    ids: dict[str, list[etree._Element]] = field(default_factory=dict)
    materials: list[Material] = field(default_factory=list)
    shapes: list[Shape] = field(default_factory=list)
    referenced: set[str] = field(default_factory=set)
    refs: list[etree._Element] = field(default_factory=list)  # every <ref>, assembled order
    bare_refs: list[etree._Element] = field(default_factory=list)  # the refs without an id
    has_includes: bool = False  # an <include> could not be resolved: ids may be missing
    enabled: frozenset[str] | None = None  # the codes this file reports (None: every rule)
    docs: list[Doc] = field(default_factory=list)
    search_dirs: list[Path] = field(default_factory=list)  # <path> folders, searched first
    _doc_of: dict[etree._Element, Doc] = field(default_factory=dict)
    _included: dict[etree._Element, etree._Element] = field(default_factory=dict)
    _parent: dict[etree._Element, etree._Element] = field(default_factory=dict)
    _elements: list[etree._Element] | None = None

    def wants(self, code: str) -> bool:
        """Whether ``code`` is reported for this file (to skip work nobody reads)."""
        return self.enabled is None or code in self.enabled

    def __post_init__(self) -> None:
        self.docs = [Doc(self.path, self.data, self.root, self.locator)]

    @property
    def elements(self) -> list[etree._Element]:
        """The assembled scene's elements in document order (listed on first use)."""
        if self._elements is None:
            self._elements = list(self.root.iter(etree.Element))
        return self._elements

    @elements.setter
    def elements(self, value: list[etree._Element]) -> None:
        self._elements = value

    @property
    def plain(self) -> bool:
        """No fragment spliced in, no ``$``, and only markup Mitsuba accepts: the structure
        can be read from the object elements alone, values as written (see
        :func:`build_structure`)."""
        main = self.docs[0]
        return not self._included and not main.may_have_params and main.known_markup

    @property
    def main(self) -> Doc:
        """The file the user named."""
        return self.docs[0]

    @functools.cached_property
    def scene_dir(self) -> Path:
        """Folder that relative mesh paths resolve against (the main file's, in fragments too:
        Mitsuba resolves them with the scene's file resolver)."""
        return self.path.parent

    @functools.cached_property
    def scene_dir_str(self) -> str:
        """``str(scene_dir)``, made once (mesh paths are joined to it as strings)."""
        return str(self.scene_dir)

    def resolve(self, rel: Path) -> Path:
        """Where Mitsuba finds a relative resource: ``<path>`` folders, then the scene's."""
        if rel.is_absolute():
            return rel
        for folder in self.search_dirs:
            if (folder / rel).exists():
                return folder / rel
        return self.scene_dir / rel

    # -- assembly ---------------------------------------------------------------------

    def add_fragment(self, include: etree._Element, doc: Doc) -> list[etree._Element]:
        """Splice ``doc`` in at ``include``; returns its elements in assembled order."""
        self.docs.append(doc)
        for e in doc.index:
            self._doc_of[e] = doc
        self._included[include] = doc.root
        parent = self.parent(include)
        if doc.root.tag == "scene":
            tops = [c for c in doc.root if isinstance(c.tag, str)]
            elements = [e for e in doc.index if e is not doc.root]
        else:
            tops = [doc.root]
            elements = list(doc.index)
        if parent is not None:
            for c in tops:
                self._parent[c] = parent
        return elements

    def doc(self, elem: etree._Element | None) -> Doc:
        """The file ``elem`` comes from (the main file for None)."""
        if elem is None or not self._doc_of:
            return self.docs[0]
        return self._doc_of.get(elem, self.docs[0])

    def in_main(self, elem: etree._Element) -> bool:
        """Whether ``elem`` is in the main file (the only file ``--fix`` edits)."""
        return self.doc(elem) is self.docs[0]

    def parent(self, elem: etree._Element) -> etree._Element | None:
        """Parent in the assembled scene (a fragment's top elements hang under the include's)."""
        return self._parent.get(elem, elem.getparent())

    def is_top(self, elem: etree._Element) -> bool:
        """Whether ``elem`` sits directly under the assembled ``<scene>``."""
        return self.parent(elem) is self.root

    def children(self, elem: etree._Element) -> list[etree._Element]:
        """Child elements in the assembled scene (``<include>``s replaced by what they bring)."""
        if not self._included:
            return list(elem.iterchildren(etree.Element))
        out: list[etree._Element] = []
        for c in elem:
            if not isinstance(c.tag, str):
                continue
            inc = self._included.get(c) if c.tag == "include" else None
            if inc is None:
                out.append(c)
            elif inc.tag == "scene":
                out.extend(self.children(inc))
            else:
                out.append(inc)
        return out

    def where(self, elem: etree._Element) -> str:
        """``line N`` in the main file, ``FILE line N`` in another."""
        doc = self.doc(elem)
        line = doc.locator.position(self.span(elem)[0]).line
        if doc is self.docs[0]:
            return f"line {line}"
        try:
            rel = doc.path.relative_to(self.scene_dir).as_posix()
        except ValueError:
            rel = doc.path.as_posix()
        return f"{rel} line {line}"

    # -- positions --------------------------------------------------------------------

    def tag(self, elem: etree._Element) -> Tag | None:
        """The locator's record of ``elem``'s start tag."""
        doc = self.doc(elem)
        i = doc.index.get(elem)
        if i is None:
            return None
        tags = doc.locator.tags
        if len(tags) != len(doc.index):  # pragma: no cover - the scan always aligns with lxml
            raise AssertionError(
                f"{doc.path}: locator found {len(tags)} tags, lxml {len(doc.index)}"
            )
        return tags[i]

    def span(self, elem: etree._Element, attr: str | None = None) -> tuple[int, int]:
        """Byte span (in its own file) of an element's start tag, or of one attribute's value."""
        tag = self.tag(elem)
        locator = self.doc(elem).locator
        if tag is None:  # pragma: no cover - the locator always aligns with lxml
            line = elem.sourceline or 1
            return locator.line_span(line)
        if attr is not None:
            found = locator.attr_span(tag, attr)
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
        """Record a finding at ``elem`` (or ``attr`` of it, or an explicit byte span), in the
        file ``elem`` is in."""
        if span is None:
            span = self.span(elem, attr) if elem is not None else (0, 0)
        start, end = span
        doc = self.doc(elem)
        locator = doc.locator
        self.findings.append(
            Finding(
                code=code,
                message=message,
                path=doc.path,
                start=locator.position(start),
                end=locator.position(end) if end > start else locator.position(start),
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


STRUCTURE_TAGS: tuple[str, ...] = (
    *(tag for tag, allowed in MITSUBA_ATTRIBUTES.items() if "id" in allowed),
    "default",
)
"""The elements the structure is made of: those that may carry an id (objects, ``<ref>``,
``<alias>``, ``<scene>``) and ``<default>``. In a file of :attr:`Doc.known_markup` no other
element has an id, so the structure pass skips the properties (most of a scene)."""

_getparent: Callable[[etree._Element], etree._Element | None] = etree._Element.getparent


@dataclass
class _Collected:
    """What the pass over the structure elements finds (besides ``ctx.ids`` & co.)."""

    shapes: list[etree._Element] = field(default_factory=list)
    shape_ids: list[str | None] = field(default_factory=list)
    """Each shape's id as written."""
    top_bsdfs: list[etree._Element] = field(default_factory=list)
    nested: dict[etree._Element, list[etree._Element]] = field(default_factory=dict)
    """The bsdfs directly in a shape, by shape."""
    first_ref: dict[etree._Element, tuple[etree._Element, str | None]] = field(default_factory=dict)
    """The first ``<ref name="bsdf">`` child and its id as written, by (assembled) parent."""


def _collect(ctx: Context) -> _Collected:
    """One pass in document order: fill ``ctx.ids``, ``defaults``, ``refs`` (and
    ``bare_refs``) and ``referenced``; collect the shapes, the bsdfs at the top level and
    directly in a shape, and each element's first ``<ref name="bsdf">`` child.

    A :attr:`Context.plain` scene is read from its :data:`STRUCTURE_TAGS` elements only (no
    other element has an id there); parents are the assembled ones (:meth:`Context.parent`),
    so a shape's children are those :meth:`Context.children` lists.
    """
    out = _Collected()
    root, ids, value, defaults = ctx.root, ctx.ids, ctx.value, ctx.defaults
    first_ref, add_ref, add_referenced = out.first_ref, ctx.refs.append, ctx.referenced.add
    add_shape, add_shape_id = out.shapes.append, out.shape_ids.append
    parent_of = ctx.parent if ctx._parent else _getparent
    for elem in ctx.root.iter(*STRUCTURE_TAGS) if ctx.plain else ctx.elements:
        tag = elem.tag
        raw = eid = elem.get("id")
        if eid is not None and "$" in eid:
            eid = value(elem, "id") or eid
        if tag == "ref":
            add_ref(elem)
            if eid is not None:
                add_referenced(eid)
            else:
                ctx.bare_refs.append(elem)
            if elem.get("name", "bsdf") == "bsdf":
                parent = parent_of(elem)
                if parent is not None and parent not in first_ref:
                    first_ref[parent] = (elem, raw)
            continue
        if eid is not None:
            same = ids.get(eid)
            if same is None:
                ids[eid] = [elem]
            else:
                same.append(elem)
        if tag == "shape":
            add_shape(elem)
            add_shape_id(raw)
        elif tag == "bsdf":
            parent = parent_of(elem)
            if parent is root:
                out.top_bsdfs.append(elem)
            elif parent is not None and parent.tag == "shape":
                out.nested.setdefault(parent, []).append(elem)
        elif tag == "default" and parent_of(elem) is root:
            name = elem.get("name")
            if name is not None and name not in defaults:
                defaults[name] = elem.get("value", "")
    return out


def _material_child(ctx: Context, shape: etree._Element) -> etree._Element | None:
    """The shape's first ``<bsdf>`` or ``<ref name="bsdf">`` child: what gives its material."""
    for c in ctx.children(shape):
        tag = c.tag
        if tag == "bsdf" or (tag == "ref" and c.get("name", "bsdf") == "bsdf"):
            return c
    return None


class _Materials:
    """The :class:`Material` of each bsdf element, made once (and registered in
    ``ctx.materials`` unless asked not to)."""

    def __init__(self, ctx: Context) -> None:
        self.ctx = ctx
        self.by_elem: dict[etree._Element, Material] = {}

    def get(self, elem: etree._Element, top: bool, register: bool = True) -> Material:
        """The material ``elem`` defines (``top``: directly under ``<scene>``)."""
        got = self.by_elem.get(elem)
        if got is not None:
            return got
        ctx = self.ctx
        raw_id = elem.get("id")
        mid = ctx.value(elem, "id") if raw_id is not None else None
        btype = ctx.value(elem, "type") or ""
        legacy = mid is not None and legacy_itu_type(mid) is not None and ctx.in_main(elem)
        itu_type: str | None = None
        type_elem = find_prop(elem, "type", ("string",)) if legacy else find_prop(elem, "type")
        if legacy:
            itu_type = ctx.value(type_elem) if type_elem is not None else legacy_itu_type(mid or "")
        elif btype == "itu-radio-material" and type_elem is not None:
            itu_type = ctx.value(type_elem)
        mat = Material(elem, mid, btype, top, legacy, itu_type, type_elem)
        if register:
            self.by_elem[elem] = mat
            ctx.materials.append(mat)
        return mat


def build_structure(ctx: Context) -> None:
    """Fill ``ctx.defaults``, ``ids``, ``refs``, ``materials``, ``shapes`` and ``referenced``.

    Sionna's ``process_xml`` sees the main file's text only: the legacy ``mat-itu_*`` rewrite
    and its "bsdf without id" check apply there; a fragment's bsdfs reach Mitsuba as written.
    """
    found = _collect(ctx)
    mats = _Materials(ctx)
    for elem in found.top_bsdfs:
        mats.get(elem, True)
    for shape in found.shapes if found.nested else ():
        for elem in found.nested.get(shape, ()):
            mats.get(elem, False)
    by_id = {m.id: m for m in ctx.materials if m.id is not None and m.top_level}
    value, add, first_ref, nested = ctx.value, ctx.shapes.append, found.first_ref, found.nested
    for shape, sid in zip(found.shapes, found.shape_ids, strict=True):
        child, rid = first_ref.get(shape, _NO_REF)
        mat = by_id.get(rid) if rid is not None and not nested and "$" not in rid else None
        if mat is not None:  # the usual shape: <ref name="bsdf" id=...> to a top-level bsdf
            dangling = False
        else:
            mat, child, dangling = _material_of(ctx, found, mats, by_id, shape)
        if sid is not None and "$" in sid:
            sid = value(shape, "id")
        stype = shape.get("type")
        if stype is not None and "$" in stype:
            stype = value(shape, "type")
        add(Shape(shape, sid, stype or "", mat, child, dangling))


def _material_of(
    ctx: Context,
    found: _Collected,
    mats: _Materials,
    by_id: dict[str, Material],
    shape: etree._Element,
) -> tuple[Material | None, etree._Element | None, bool]:
    """A shape's material, the child that gives it, and whether that ``<ref>`` dangles."""
    if shape in found.nested:  # a bsdf child may come before the ref
        child = _material_child(ctx, shape)
        if child is not None and child.tag == "bsdf":
            return mats.by_elem[child], child, False
        rid = child.get("id") if child is not None else None
    else:
        child, rid = found.first_ref.get(shape, _NO_REF)
    if child is None:
        return None, None, False
    if rid is not None and "$" in rid:
        rid = ctx.value(child, "id")
    if rid is None:
        return None, child, True
    if rid in by_id:
        return by_id[rid], child, False
    target = ctx.ids.get(rid)
    if target is None:
        return None, child, True
    return (
        (mats.get(target[0], False, register=False) if target[0].tag == "bsdf" else None),
        child,
        False,
    )


_NO_REF: tuple[None, None] = (None, None)


Check = Callable[[Context], None]
