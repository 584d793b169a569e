"""The one safe XML parser factory: no entities, no DTDs, no network, bounded size and depth.

Every scenekit module that reads XML goes through :func:`make_parser` and
:func:`parse_xml_bytes`. A DOCTYPE (and so any entity declaration) is refused outright:
Mitsuba scenes never need one, and refusing it closes the billion-laughs and external
entity (XXE) holes without relying on parser flags alone.
"""

from __future__ import annotations

from pathlib import Path

from lxml import etree

from scenekit.errors import SceneFormatError, UnsafeSceneError

MAX_XML_BYTES = 256 * 1024 * 1024
"""Largest scene file we read [bytes] (munich.xml is about 0.5 MB)."""

MAX_DEPTH = 64
"""Deepest element nesting we accept; Mitsuba scenes are a handful of levels deep."""


def make_parser() -> etree.XMLParser:
    """A parser with entities, DTDs, network access and huge trees off; comments kept."""
    return etree.XMLParser(
        resolve_entities=False,
        no_network=True,
        load_dtd=False,
        dtd_validation=False,
        huge_tree=False,
        recover=False,
        remove_comments=False,
        remove_pis=False,
        collect_ids=False,
    )


def read_xml_file(path: Path) -> bytes:
    """Read a scene file's bytes, refusing missing, unreadable and oversized files."""
    try:
        size = path.stat().st_size
    except FileNotFoundError:
        raise SceneFormatError("file not found", path=path) from None
    except OSError as exc:
        raise SceneFormatError(f"cannot read file: {exc.strerror}", path=path) from None
    if size > MAX_XML_BYTES:
        raise SceneFormatError(
            f"file is {size / 2**20:.0f} MiB, larger than the {MAX_XML_BYTES // 2**20} MiB limit",
            path=path,
        )
    try:
        return path.read_bytes()
    except OSError as exc:
        raise SceneFormatError(f"cannot read file: {exc.strerror}", path=path) from None


def _check_depth(root: etree._Element, path: Path | None) -> None:
    stack: list[tuple[etree._Element, int]] = [(root, 1)]
    while stack:
        elem, depth = stack.pop()
        if depth > MAX_DEPTH:
            raise UnsafeSceneError(
                f"elements nested more than {MAX_DEPTH} deep", path=path, line=elem.sourceline
            )
        stack.extend((child, depth + 1) for child in elem)


def parse_xml_bytes(data: bytes, path: Path | None = None) -> etree._ElementTree:
    """Parse ``data`` safely; syntax errors and DOCTYPE/entities become one-line errors."""
    try:
        tree = etree.ElementTree(etree.fromstring(data, make_parser()))
    except etree.XMLSyntaxError as exc:
        line, col = exc.position if exc.position else (None, None)
        msg = exc.msg or str(exc)
        # lxml appends ", line N, column M"; the location is printed separately. Some of
        # libxml2's messages end in a newline: the error is one line.
        msg = " ".join(msg.split(", line ")[0].split())
        raise SceneFormatError(
            f"malformed XML: {msg}",
            path=path,
            line=line,
            column=col,
            hint="fix the XML syntax (a linter or editor shows the exact spot)",
        ) from None
    except ValueError as exc:  # e.g. a str with an encoding declaration
        raise SceneFormatError(f"malformed XML: {' '.join(str(exc).split())}", path=path) from None
    docinfo = tree.docinfo
    if docinfo.doctype or docinfo.internalDTD is not None:
        raise UnsafeSceneError(
            "the file declares a DOCTYPE (entities/DTDs are refused for safety)",
            path=path,
            line=1,
            hint="Mitsuba scenes need no DOCTYPE: delete it and any &entity; references",
        )
    for node in tree.iter(etree.Entity):
        raise UnsafeSceneError(
            f"entity reference &{node.name}; is not allowed",
            path=path,
            line=node.sourceline,
            hint="write the text out instead of using an entity",
        )
    _check_depth(tree.getroot(), path)
    return tree


def parse_xml_file(path: Path) -> etree._ElementTree:
    """Read and safely parse an XML file."""
    return parse_xml_bytes(read_xml_file(path), path)
