"""Parse one file safely; what stops a parse (size, encoding, DTD, syntax, depth) is a finding.

Shared by the engine and the include resolver: a fragment is parsed exactly like a scene.
"""

from __future__ import annotations

import re
from pathlib import Path

from lxml import etree

from scenekit.lint.findings import Finding, Position
from scenekit.scene.xmlsafe import MAX_DEPTH, MAX_XML_BYTES, make_parser

__all__ = ["finding", "parse_findings", "sniff_root", "too_deep"]


def finding(code: str, path: Path, message: str, line: int = 1, col: int = 1) -> Finding:
    pos = Position(max(line, 1), max(col, 1))
    return Finding(code, " ".join(message.split()), path, pos, pos)  # one line, always


def _utf8_error(data: bytes) -> tuple[int, str] | None:
    try:
        data.decode("utf-8")
    except UnicodeDecodeError as exc:
        return exc.start, exc.reason
    return None


def _offset_position(data: bytes, offset: int) -> Position:
    line = data.count(b"\n", 0, offset) + 1
    start = data.rfind(b"\n", 0, offset) + 1
    return Position(line, len(data[start:offset].decode("utf-8", "replace")) + 1)


def sniff_root(data: bytes) -> str | None:
    """The root element's tag from the first bytes, without parsing (None: can't tell)."""
    pos = _skip_prolog(data)
    if data.startswith(b"<!DOCTYPE", pos):
        end = data.find(b">", pos)
        bracket = data.find(b"[", pos, end if end > 0 else len(data))
        if bracket > 0:
            close = data.find(b"]", bracket)
            end = data.find(b">", close) if close > 0 else -1
        pos = _skip_prolog(data, end + 1) if end > 0 else len(data)
    m = re.compile(rb"<([^\s/>!?]+)").match(data, pos)
    if m is None:
        return None
    try:
        return m.group(1).decode("ascii")
    except UnicodeDecodeError:
        return None


def parse_findings(data: bytes, path: Path) -> tuple[etree._Element | None, list[Finding]]:
    """Parse ``data`` safely; problems come back as SK001/SK002/SK003 findings."""
    if len(data) > MAX_XML_BYTES:
        return None, [
            finding(
                "SK001",
                path,
                f"file is {len(data) / 2**20:.0f} MiB, larger than the "
                f"{MAX_XML_BYTES // 2**20} MiB a scene may be",
            )
        ]
    body = data[3:] if data.startswith(b"\xef\xbb\xbf") else data
    bad = _utf8_error(body)
    if bad is not None:
        off = bad[0] + (len(data) - len(body))
        pos = _offset_position(data, off)
        return None, [
            Finding(
                "SK003",
                f"file is not UTF-8 (byte 0x{data[off]:02x} at offset {off}: {bad[1]}); "
                "save it as UTF-8",
                path,
                pos,
                pos,
                off,
            )
        ]
    doctype = _prolog_doctype(data)
    if doctype is not None:
        return None, [_doctype(data, path, doctype)]
    try:
        root = etree.fromstring(data, make_parser())
    except etree.XMLSyntaxError as exc:
        line, col = exc.position if exc.position else (1, 1)
        msg = (exc.msg or str(exc)).split(", line ")[0]
        return None, [finding("SK001", path, f"malformed XML: {msg}", line, col)]
    except ValueError as exc:
        return None, [finding("SK001", path, f"malformed XML: {exc}")]
    if root is None:  # pragma: no cover - lxml raises instead
        return None, [finding("SK001", path, "empty document")]
    tree = root.getroottree()
    docinfo = tree.docinfo
    if docinfo.doctype or docinfo.internalDTD is not None:
        return None, [_doctype(data, path, max(data.find(b"<!DOCTYPE"), 0))]
    for node in root.iter(etree.Entity) if b"&" in data else ():  # (no "&": no entity)
        return None, [
            finding(
                "SK002",
                path,
                f"entity reference &{node.name}; is not allowed; write the text out",
                node.sourceline or 1,
            )
        ]
    return root, []


def _doctype(data: bytes, path: Path, offset: int) -> Finding:
    pos = _offset_position(data, offset)
    return Finding(
        "SK002",
        "the file declares a DOCTYPE; scenekit refuses DTDs and entities (delete the "
        "DOCTYPE and write values out)",
        path,
        pos,
        pos,
        offset,
    )


_PROLOG_ITEM = re.compile(rb"\s+|<\?.*?\?>|<!--.*?-->", re.S)


def _skip_prolog(data: bytes, pos: int = 0) -> int:
    """Offset after the BOM, whitespace, comments and processing instructions at ``pos``."""
    if pos == 0 and data.startswith(b"\xef\xbb\xbf"):
        pos = 3
    while True:
        m = _PROLOG_ITEM.match(data, pos)
        if m is None or m.end() == pos:
            return pos
        pos = m.end()


def _prolog_doctype(data: bytes) -> int | None:
    """Offset of a ``<!DOCTYPE`` in the prolog (before the root element), if any."""
    pos = _skip_prolog(data)
    return pos if data.startswith(b"<!DOCTYPE", pos) else None


_TOO_DEEP = etree.XPath("boolean(" + "/*" * (MAX_DEPTH + 1) + ")")


def too_deep(root: etree._Element) -> bool:
    """Whether elements nest deeper than ``MAX_DEPTH`` (one XPath in C, no Python walk)."""
    return bool(_TOO_DEEP(root.getroottree()))
