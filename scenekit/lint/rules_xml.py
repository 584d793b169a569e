"""SK0xx: structure rules that need only the XML (versions, ids, refs, parameters, includes)."""

from __future__ import annotations

import re

from lxml import etree

from scenekit.lint.context import PARAM_RE, Context, Material
from scenekit.scene.mitsuba_xml import MITSUBA_ATTRIBUTES as ATTRIBUTES
from scenekit.scene.mitsuba_xml import object_name

_VERSION = re.compile(r"^\s*\d+\.\d+\.\d+\s*$")


def check(ctx: Context) -> None:
    """Run every SK0xx rule that works on a parsed scene."""
    _check_version(ctx)
    _check_duplicate_ids(ctx)
    if (ctx.wants("SK010") or ctx.wants("SK011")) and not all(d.known_markup for d in ctx.docs):
        namespaces = any(b"xmlns" in d.data for d in ctx.docs)
        for elem in ctx.elements:
            allowed = ATTRIBUTES.get(elem.tag)
            if allowed is None or namespaces or not allowed.issuperset(elem.keys()):
                _check_element(ctx, elem)
    if any(d.may_have_params for d in ctx.docs):
        for elem in ctx.elements:
            _check_params(ctx, elem)
    _check_refs(ctx)
    _check_name_collisions(ctx)


def _check_version(ctx: Context) -> None:
    """SK004: ``<scene version="MAJOR.MINOR.PATCH">``."""
    root = ctx.root
    version = root.get("version")
    if version is None:
        ctx.report("SK004", root, '<scene> has no version attribute; write version="2.1.0"')
    elif not _VERSION.match(version):
        ctx.report(
            "SK004",
            root,
            f"scene version {version!r} is not MAJOR.MINOR.PATCH (e.g. 2.1.0)",
            attr="version",
        )


def _check_duplicate_ids(ctx: Context) -> None:
    """SK005: an id given to two elements (each later one is reported)."""
    for eid, elems in ctx.ids.items():
        if len(elems) > 1:
            first = ctx.where(elems[0])
            for dup in elems[1:]:
                ctx.report(
                    "SK005",
                    dup,
                    f'duplicate id "{eid}" (first defined at {first})',
                    attr="id",
                )


def _check_params(ctx: Context, elem: etree._Element) -> None:
    """SK007: ``$name`` in an attribute with no ``<default name="name">``."""
    for key, raw in elem.attrib.items():
        if "$" in raw:
            for m in PARAM_RE.finditer(raw):
                if m.group(1) not in ctx.defaults:
                    ctx.report(
                        "SK007",
                        elem,
                        f'${m.group(1)} is not defined; add <default name="{m.group(1)}" '
                        'value="..."/> under <scene>',
                        attr=str(key),
                    )


def _check_refs(ctx: Context) -> None:
    """SK006: a ``<ref>`` without an id, or whose id names no element (with a did-you-mean)."""
    known_bsdfs: list[str] | None = None  # for did-you-mean; built once, not per bad <ref>
    ids, plain = ctx.ids, ctx.plain
    todo = ctx.refs
    if plain and ctx.referenced <= ids.keys():
        todo = ctx.bare_refs  # every id as written names an element: only these can fire
    for elem in todo:
        rid = elem.get("id") if plain else ctx.value(elem, "id")
        if rid is None:
            if elem.attrib:  # a bare <ref/> has never been reported (kept as it was)
                ctx.report("SK006", elem, "<ref> has no id attribute")
        elif rid not in ids and not ctx.unresolved(rid) and not ctx.has_includes:
            if known_bsdfs is None:
                known_bsdfs = sorted(i for i, e in ids.items() if e[0].tag == "bsdf")
            hint = _closest(rid, known_bsdfs)
            ctx.report(
                "SK006",
                elem,
                f'<ref id="{rid}"> points to no element'
                + (f'; did you mean "{hint}"?' if hint else ""),
                attr="id",
            )


def _check_element(ctx: Context, elem: etree._Element) -> None:
    """SK010 for elements Mitsuba does not know, SK011 for attributes it does not take."""
    tag = elem.tag
    allowed = ATTRIBUTES.get(tag) if isinstance(tag, str) else None
    if allowed is None:
        qname = etree.QName(elem)
        shown = f"{elem.prefix}:{qname.localname}" if elem.prefix else qname.localname
        hint = _closest(qname.localname, sorted(ATTRIBUTES))
        extra = (
            "; XInclude is not expanded: remove it (use <include filename=...>)"
            if qname.namespace == "http://www.w3.org/2001/XInclude"
            else (f"; did you mean <{hint}>?" if hint else "")
        )
        ctx.report(
            "SK010", elem, f"<{shown}> is not a Mitsuba element; Mitsuba refuses the scene{extra}"
        )
        return
    parent = elem.getparent()
    declared = set(elem.nsmap.items()) - set(parent.nsmap.items() if parent is not None else ())
    for prefix, _ in sorted(declared, key=lambda kv: kv[0] or ""):
        name = f"xmlns:{prefix}" if prefix else "xmlns"
        ctx.report(
            "SK011", elem, f"<{tag}> declares {name}; Mitsuba refuses namespace declarations"
        )
    for key in elem.attrib:
        name = str(key)
        if name not in allowed:
            ctx.report(
                "SK011",
                elem,
                f'<{tag}> has attribute "{name}", which Mitsuba does not accept there '
                f"(allowed: {', '.join(sorted(allowed))})",
                attr=name if name.isidentifier() else None,
            )


def _closest(name: str, choices: list[str]) -> str | None:
    import difflib

    found = difflib.get_close_matches(name, choices, n=1, cutoff=0.6)
    return found[0] if found else None


def _check_name_collisions(ctx: Context) -> None:
    """Objects and used materials share one namespace in Sionna RT."""
    used: dict[str, Material] = {}
    for shape in ctx.shapes:
        m = shape.material
        if m is not None and m.id is not None:  # (a material with an id has a name)
            used.setdefault(m.id, m)
    seen: dict[str, str] = {}
    for m in used.values():
        assert m.name is not None
        if m.name in seen:
            ctx.report(
                "SK008",
                m.elem,
                f'material "{m.id}" is named "{m.name}" in Sionna RT, like {seen[m.name]}; '
                "rename one of them",
                attr="id",
            )
        else:
            seen[m.name] = f'material "{m.id}"'
    ids = ctx.ids
    names = [object_name(s.id) for s in ctx.shapes if s.id is not None]
    if len(set(names)) == len(names) and seen.keys().isdisjoint(names):
        return  # every name differs from the others and from the materials'
    for shape in ctx.shapes:
        sid = shape.id
        if sid is None or len(ids.get(sid, ())) > 1:
            continue  # duplicate ids are SK005
        name = object_name(sid)
        other = seen.get(name)
        if other is not None:
            ctx.report(
                "SK008",
                shape.elem,
                f'object "{name}" has the same name as {other}; Sionna RT refuses that '
                "(always with merge_shapes=False): rename one of them",
                attr="id",
            )
        else:
            seen[name] = f'object "{sid}"'
