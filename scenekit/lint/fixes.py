"""Fixes as minimal byte edits; the rest of the file stays byte-identical.

Most are safe (the physics cannot change); :func:`halve_thickness_fix` (SK411) is unsafe and
the engine offers it only with ``--unsafe-fixes``.

A fix never re-serialises the tree. Edits are located with the start-tag locator; an
element is deleted together with its own line(s) when nothing else shares them.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import TYPE_CHECKING

from lxml import etree

from scenekit.lint.findings import Edit, Fix

if TYPE_CHECKING:
    from scenekit.lint.context import Context, Material

DEFAULT_THICKNESS_M = "0.1"
"""Sionna RT's ``DEFAULT_THICKNESS`` [m], used when a legacy bsdf gives none."""


def _newline(data: bytes) -> bytes:
    return b"\r\n" if b"\r\n" in data[:65536] else b"\n"


def whole_lines_span(data: bytes, start: int, end: int) -> tuple[int, int]:
    """Widen ``[start, end)`` to whole lines when only whitespace shares them."""
    line_start = data.rfind(b"\n", 0, start) + 1
    nl = data.find(b"\n", end)
    line_end = len(data) if nl < 0 else nl + 1
    if data[line_start:start].strip() == b"" and data[end:line_end].strip() == b"":
        return line_start, line_end
    return start, end


def delete_span_fix(ctx: Context, start: int, end: int, description: str) -> Fix:
    """Delete ``[start, end)`` (and its lines, when it stands alone on them)."""
    s, e = whole_lines_span(ctx.data, start, end)
    return Fix(description, (Edit(s, e, b""),))


def delete_element_edit(ctx: Context, elem: etree._Element) -> Fix | None:
    """A fix deleting ``elem`` entirely; None if it holds comments (suppressions would go)."""
    tag = ctx.tag(elem)
    if tag is None or not ctx.in_main(elem):
        return None
    if _directives_inside(ctx, tag.start, tag.end):
        return None
    return delete_span_fix(
        ctx, tag.start, tag.end, f'remove unused <{elem.tag} id="{elem.get("id")}">'
    )


def _directives_inside(ctx: Context, start: int, end: int) -> bool:
    return any(
        start < c.start < end and c.text.lstrip().lower().startswith("scenekit")
        for c in ctx.locator.comments
    )


def _indent_of(data: bytes, offset: int) -> bytes:
    line_start = data.rfind(b"\n", 0, offset) + 1
    prefix = data[line_start:offset]
    return prefix if prefix.strip() == b"" else b""


def legacy_rewrite_fix(ctx: Context, mat: Material) -> Fix | None:
    """Rewrite a legacy ``mat-itu_*`` visual bsdf as the itu-radio-material Sionna builds.

    Sionna's ``process_xml`` keeps: the id; the type from a direct ``<string name="type">``
    child or else from the id; the thickness from a direct ``<float name="thickness">``
    (default 0.1 m); the colour from the first ``<rgb>`` descendant named color,
    reflectance or base_color (searched in that order). The rewrite writes exactly these,
    so Sionna builds the same material from the new text.
    """
    elem = mat.elem
    tag = ctx.tag(elem)
    if (
        tag is None
        or not ctx.in_main(elem)
        or mat.itu_type is None
        or mat.id is None
        or "$" in (elem.get("id") or "")
    ):
        return None
    data = ctx.data
    if _directives_inside(ctx, tag.start, tag.end):
        return None
    kept = [data[c.start : c.end] for c in ctx.locator.comments if tag.start < c.start < tag.end]
    id_span = ctx.locator.attr_span(tag, "id")
    if id_span is None:
        return None
    raw_id = data[id_span[0] : id_span[1]]
    type_elem = mat.itu_type_elem
    itu_type = (type_elem.get("value") or "") if type_elem is not None else mat.itu_type
    thickness_elem = next(
        (c for c in elem if c.tag == "float" and c.get("name") == "thickness"), None
    )
    thickness = (
        thickness_elem.get("value", DEFAULT_THICKNESS_M)
        if thickness_elem is not None
        else DEFAULT_THICKNESS_M
    )
    color: str | None = None
    for pname in ("color", "reflectance", "base_color"):
        found = elem.find(f".//rgb[@name='{pname}']")
        if found is not None:
            color = found.get("value")
            break
    nl = _newline(data)
    indent = _indent_of(data, tag.start)
    unit = b"\t" if indent.startswith(b"\t") else b"    "
    children = [c for c in elem if isinstance(c.tag, str)]
    if children:
        first = ctx.tag(children[0])
        if first is not None:
            child_indent = _indent_of(data, first.start)
            if child_indent.startswith(indent) and len(child_indent) > len(indent):
                unit = child_indent[len(indent) :]
    inner = indent + unit
    quote = data[id_span[0] - 1 : id_span[0]]
    lines = [
        b'<bsdf type="itu-radio-material" id=' + quote + raw_id + quote + b">",
        *(inner + c for c in kept),
        inner + b'<string name="type" value="' + _esc(itu_type) + b'"/>',
        inner + b'<float name="thickness" value="' + _esc(thickness) + b'"/>',
    ]
    if color is not None:
        lines.append(inner + b'<rgb name="color" value="' + _esc(color) + b'"/>')
    lines.append(indent + b"</bsdf>")
    text = nl.join(lines)
    return Fix(
        f'rewrite "{mat.id}" as an explicit itu-radio-material of type "{itu_type}"',
        (Edit(tag.start, tag.end, text),),
    )


def halve_thickness_fix(
    ctx: Context, mat: Material, thickness: float, elem: etree._Element | None
) -> Fix | None:
    """An *unsafe* fix: write half of ``thickness`` [m] into ``mat`` (SK411).

    ``elem`` is the material's ``<float name="thickness">``; without one (Sionna's default
    thickness applies) a new one is inserted as the first child, on its own line. None when
    the value is a ``$parameter`` or the bsdf has no child to line the new element up with.
    """
    if not ctx.in_main(mat.elem):
        return None  # never edit an included file: other scenes may include it
    half = f"{thickness / 2:.6g}".encode()
    label = f'halve the thickness of "{mat.id}" ({thickness:g} m -> {half.decode()} m)'
    if elem is not None:
        tag = ctx.tag(elem)
        span = ctx.locator.attr_span(tag, "value") if tag is not None else None
        if span is None or b"$" in ctx.data[span[0] : span[1]]:
            return None
        return Fix(label, (Edit(span[0], span[1], half),), applicability="unsafe")
    children = [c for c in mat.elem if isinstance(c.tag, str)]
    first = ctx.tag(children[0]) if children else None
    if first is None:
        return None
    indent = _indent_of(ctx.data, first.start)
    if not indent:
        return None
    text = b'<float name="thickness" value="' + half + b'"/>' + _newline(ctx.data) + indent
    return Fix(label, (Edit(first.start, first.start, text),), applicability="unsafe")


def _esc(value: str) -> bytes:
    return value.replace("&", "&amp;").replace('"', "&quot;").replace("<", "&lt;").encode("utf-8")


def apply_edits(data: bytes, fixes: Iterable[Fix]) -> tuple[bytes, int]:
    """Apply the fixes whose edits do not overlap an earlier one; returns (data, applied)."""
    chosen: list[Edit] = []
    applied = 0
    for fix in sorted(fixes, key=lambda f: min(e.start for e in f.edits)):
        edits = sorted(fix.edits, key=lambda e: e.start)
        if any(_overlaps(e, c) for e in edits for c in chosen):
            continue
        chosen.extend(edits)
        applied += 1
    out = data
    for e in sorted(chosen, key=lambda e: e.start, reverse=True):
        out = out[: e.start] + e.text + out[e.end :]
    return out, applied


def _overlaps(a: Edit, b: Edit) -> bool:
    return (a.start < b.end and b.start < a.end) or (a.start == b.start and a.end == b.end)
