"""Assemble a scene from its ``<include>``s the way Mitsuba 3 does, so it is linted as a whole.

Mitsuba resolves ``<include filename>`` first against the including file's folder, then with
the scene's file resolver (the main file's folder); an included ``<scene>`` contributes its
children at the include, any other root element itself. Paths *inside* a fragment (meshes,
further resources) resolve with the scene's resolver, i.e. against the main file's folder.
Every problem is a finding (SK009, or SK001-SK003 in the fragment's own file), never an
exception: a fragment that cannot be read leaves the include unresolved, and rules that need
every id (SK006, SK116) then stay quiet rather than guess.
"""

from __future__ import annotations

import os
from pathlib import Path

from lxml import etree

from scenekit.lint.context import Context, Doc
from scenekit.lint.locator import Locator
from scenekit.lint.parse import parse_findings, too_deep
from scenekit.scene.xmlsafe import MAX_XML_BYTES

MAX_INCLUDE_DEPTH = 15
"""Mitsuba's ``MI_XML_INCLUDE_MAX_RECURSION``."""


def assemble(ctx: Context) -> None:
    """Splice every resolvable include into ``ctx.elements`` (recursively, in order), then
    collect the ``<path>`` search folders."""
    has_include = _has(ctx, "include")
    if has_include:
        _splice(ctx)
    if has_include or _has(ctx, "path"):
        for elem in ctx.elements:
            if elem.tag == "path":
                _search_path(ctx, elem)


def _has(ctx: Context, tag: str) -> bool:
    """Whether the main file has a ``<tag>`` element (free when none has: lxml knows the
    document's tag names)."""
    return next(ctx.root.iter(tag), None) is not None


def _search_path(ctx: Context, elem: etree._Element) -> None:
    """``<path value>``: Mitsuba adds a folder to its resolver, and stops loading when it is
    not there (tried against the file's own folder, then the scene's)."""
    from scenekit.lint.meshfiles import inside

    raw = ctx.value(elem)
    if raw is None:
        ctx.report("SK009", elem, "<path> has no value attribute")
        return
    if ctx.unresolved(raw):
        return
    name = Path(raw.replace("\\", "/"))
    here = ctx.doc(elem).path.parent
    candidates = [name] if name.is_absolute() else [here / name, ctx.scene_dir / name]
    folder = next((c for c in candidates if c.is_dir()), None)
    if folder is None:
        ctx.report(
            "SK009",
            elem,
            f'<path> folder "{raw}" not found; Mitsuba stops loading the scene (remove the '
            "<path>, or create the folder)",
            attr="value",
        )
    elif inside(ctx, folder):
        ctx.search_dirs.insert(0, Path(os.path.normpath(folder)))  # Mitsuba prepends it


def _splice(ctx: Context) -> None:
    for child in ctx.root:  # filenames may use $parameters from the main file's defaults
        if child.tag == "default" and child.get("name") is not None:
            ctx.defaults.setdefault(child.get("name", ""), child.get("value", ""))
    out: list[etree._Element] = []

    def walk(elements: list[etree._Element], doc: Doc, stack: tuple[str, ...]) -> None:
        for elem in elements:
            out.append(elem)
            if elem.tag != "include":
                continue
            frag = _load(ctx, elem, doc, stack)
            if frag is None:
                ctx.has_includes = True
                continue
            walk(ctx.add_fragment(elem, frag), frag, (*stack, os.path.realpath(frag.path)))

    walk(ctx.elements, ctx.main, (os.path.realpath(ctx.path),))
    ctx.elements = out
    ctx.defaults.clear()  # build_structure collects them from the assembled scene


def included_files(path: Path, data: bytes) -> list[Path]:
    """Files ``path`` includes, directly or not (best effort, for folder scans: a file
    another scene includes is linted only as part of that scene)."""

    found: list[Path] = []
    seen = {os.path.realpath(path)}
    todo: list[tuple[Path, bytes, int]] = [(path, data, 0)]
    scene_dir = path.parent
    while todo:
        here, text, depth = todo.pop()
        root, _ = parse_findings(text, here)
        if root is None or depth >= MAX_INCLUDE_DEPTH:
            continue
        for inc in root.iter("include"):
            raw = inc.get("filename")
            if not raw or "$" in raw:
                continue
            target = _resolve(raw, here.parent, scene_dir)
            if target is None or os.path.realpath(target) in seen:
                continue
            seen.add(os.path.realpath(target))
            found.append(target)
            try:
                if target.stat().st_size <= MAX_XML_BYTES:
                    todo.append((target, target.read_bytes(), depth + 1))
            except OSError:
                continue
    return found


def _resolve(raw: str, here: Path, scene_dir: Path) -> Path | None:
    """The included file as Mitsuba finds it, or None when it is nowhere."""
    name = Path(raw.replace("\\", "/"))
    candidates = [name] if name.is_absolute() else [here / name, scene_dir / name]
    for c in candidates:
        if c.is_file():
            return Path(os.path.normpath(c))
    return None


def _load(ctx: Context, elem: etree._Element, doc: Doc, stack: tuple[str, ...]) -> Doc | None:
    from scenekit.lint.meshfiles import inside

    raw = ctx.value(elem, "filename")
    if raw is None:
        ctx.report("SK009", elem, "<include> has no filename attribute")
        return None
    if ctx.unresolved(raw):
        return None
    target = _resolve(raw, doc.path.parent, ctx.scene_dir)
    if target is None:
        ctx.report(
            "SK009",
            elem,
            f'included file "{raw}" not found (looked in {_folder(doc.path.parent)}'
            + (f" and {_folder(ctx.scene_dir)})" if doc is not ctx.main else ")"),
            attr="filename",
        )
        return None
    if not inside(ctx, target):
        ctx.report(
            "SK009",
            elem,
            f'included file "{raw}" lies outside the scene folder; move it in, or allow its '
            "folder with --allow-outside",
            attr="filename",
        )
        return None
    real = os.path.realpath(target)
    if real in stack:
        ctx.report(
            "SK009",
            elem,
            f'included file "{raw}" includes itself (an include cycle)',
            attr="filename",
        )
        return None
    if len(stack) > MAX_INCLUDE_DEPTH:
        ctx.report(
            "SK009",
            elem,
            f"includes are nested more than {MAX_INCLUDE_DEPTH} deep (Mitsuba's limit)",
            attr="filename",
        )
        return None
    try:
        if target.stat().st_size > MAX_XML_BYTES:
            ctx.report(
                "SK009",
                elem,
                f'included file "{raw}" is larger than the {MAX_XML_BYTES // 2**20} MiB a '
                "scene may be",
                attr="filename",
            )
            return None
        data = target.read_bytes()
    except OSError as exc:
        ctx.report(
            "SK009", elem, f'included file "{raw}" cannot be read: {exc.strerror}', attr="filename"
        )
        return None
    root, early = parse_findings(data, target)
    ctx.findings.extend(early)  # SK001-SK003, at the fragment's own file and line
    if root is None:
        return None
    locator = Locator(data)
    if too_deep(root):
        ctx.report(
            "SK009", elem, f'included file "{raw}" is nested too deep to read', attr="filename"
        )
        return None
    return Doc(target, data, root, locator)


def _folder(path: Path) -> str:
    return (path.as_posix() or ".") + "/"
