"""The one PLY parser: header with types, then numpy views of the body (lint and mesh I/O).

It reads what the mesh rules need: vertex positions and face index lists, from any element
layout Mitsuba's reader takes (per-face properties of any type, before or after the index
list; extra elements such as ``edge`` skipped). Binary files with triangle-only faces are read
with one ``np.frombuffer`` each; anything else takes a slower path that still never loads more
than the file.
"""

from __future__ import annotations

import os
import re
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

_TYPES = {
    "char": "i1",
    "int8": "i1",
    "uchar": "u1",
    "uint8": "u1",
    "short": "i2",
    "int16": "i2",
    "ushort": "u2",
    "uint16": "u2",
    "int": "i4",
    "int32": "i4",
    "uint": "u4",
    "uint32": "u4",
    "float": "f4",
    "float32": "f4",
    "double": "f8",
    "float64": "f8",
}
MAX_HEADER = 65536
_XYZ_F32: list[tuple[str, str | tuple[str, str, str]]] = [
    ("x", "float"),
    ("y", "float"),
    ("z", "float"),
]


class PlyError(Exception):
    """The file is not a PLY we can read (message says why)."""


Prop = tuple[str, str | tuple[str, str, str]]
"""A property: (name, type) or (name, ("list", count type, item type))."""


@dataclass
class Element:
    """One ``element`` line and its properties: (name, type) or (name, ("list", count, item))."""

    name: str
    count: int
    props: list[Prop] = field(default_factory=list)


@dataclass
class Header:
    """A parsed PLY header."""

    format: str
    elements: list[Element]
    size: int  # bytes up to and including the end_header line

    def element(self, name: str) -> Element | None:
        """The element called ``name``."""
        return next((e for e in self.elements if e.name == name), None)


@dataclass
class MeshData:
    """Positions and faces; ``face_sizes`` is None when every face is a triangle."""

    vertices: npt.NDArray[np.float64]
    triangles: npt.NDArray[np.int64]
    face_sizes: npt.NDArray[np.int64] | None


HEAD_CHUNK = 4096
"""What :func:`read_head` reads first: every usual header fits."""


def _read(path: str, first: int | None, more: Callable[[bytes, int], int]) -> bytes:
    """``path`` read with bare ``os`` calls (no buffering, no ``isatty`` probe): ``first``
    bytes (None: its size when opened + 1), then ``more(data, size)`` bytes at a time while
    that is positive and the file has more (``size`` [bytes]: -1 unless ``first`` is None)."""
    fd = os.open(path, os.O_RDONLY | os.O_CLOEXEC)
    try:
        size = os.fstat(fd).st_size if first is None else -1
        data = os.read(fd, size + 1 if first is None else first)
        while (n := more(data, size)) > 0:
            chunk = os.read(fd, n)
            if not chunk:
                break
            data += chunk
        return data
    finally:
        os.close(fd)


def _head_wanted(data: bytes, _size: int) -> int:
    if data and len(data) < MAX_HEADER and b"end_header" not in data:
        return MAX_HEADER - len(data)
    return 0


def read_head(path: str) -> bytes:
    """The start of a file, for :func:`read_header` alone: what ``read(MAX_HEADER)`` gives,
    or just the first ``HEAD_CHUNK`` bytes when ``end_header`` is in them (one small read;
    :attr:`Header.size` may then stop short, so the body needs the whole file)."""
    return _read(path, HEAD_CHUNK, _head_wanted)


def _rest_wanted(data: bytes, size: int) -> int:
    return 1 << 20 if len(data) > size else 0  # it grew: read on to the end, as read() does


def read_all(path: str) -> bytes:
    """The whole file, as ``open(path, "rb").read()`` gives it, in as few system calls."""
    return _read(path, None, _rest_wanted)


def read_header(data: bytes) -> Header:
    """Parse the header at the start of ``data``."""
    head, size = _head(data)
    key = _layout_key(head)
    if key is None:
        return _parse_header(head, size)
    layout = _layout(key[0])
    return Header(
        layout.format,
        [
            Element(name, int(n), list(props))
            for (name, props), n in zip(layout.elements, key[1], strict=True)
        ],
        size,
    )


def element_counts(data: bytes) -> tuple[int, int]:
    """``(vertices, faces)`` as :func:`read_header` gives them (0 for a missing element;
    the same :class:`PlyError` for a bad header), without building the header."""
    head, size = _head(data)
    key = _layout_key(head)
    if key is None:
        header = _parse_header(head, size)
        vert, face = header.element("vertex"), header.element("face")
        return (vert.count if vert else 0), (face.count if face else 0)
    layout = _layout(key[0])
    counts = key[1]
    return (
        int(counts[layout.vertex]) if layout.vertex is not None else 0,
        int(counts[layout.face]) if layout.face is not None else 0,
    )


def _head(data: bytes) -> tuple[bytes, int]:
    """The header's bytes before ``end_header``, and the header's size."""
    if not data.startswith(b"ply"):
        raise PlyError("not a PLY file (no 'ply' magic)")
    end = data.find(b"end_header", 0, MAX_HEADER)
    if end < 0:
        raise PlyError("PLY header has no end_header")
    nl = data.find(b"\n", end)
    return data[:end], (nl + 1 if nl >= 0 else len(data))


@dataclass(frozen=True)
class _Layout:
    """A header parsed with its element counts zeroed; ``vertex``/``face``: the first
    element of that name, as an index (None: there is none)."""

    format: str
    elements: list[tuple[str, list[Prop]]]
    vertex: int | None
    face: int | None


_PLAIN_BYTES = bytes(range(0x20, 0x7F)) + b"\n"
_layouts: dict[bytes, _Layout | str] = {}
"""Layouts (or the error their header raises) by zeroed header text."""


_VERTEX_FACE = re.compile(
    rb"((?:[ -~]*\n)*?element vertex )(\d{1,18})(\n(?:property [ -~]*\n)*element face )"
    rb"(\d{1,18})(\n(?:property [ -~]*\n)*)"
)
"""The usual header, in one match: a vertex element, then a face element."""


def _layout_key(head: bytes) -> tuple[bytes, list[bytes]] | None:
    """The header with its element counts zeroed, and the counts, for a header of
    printable ASCII lines whose every ``element`` line is ``element NAME COUNT``: meshes of
    one exporter share the zeroed text, so it is parsed once. None for any other header."""
    usual = _VERTEX_FACE.fullmatch(head)
    if usual is not None and head.count(b"\nelement") == 2:
        before, vertices, between, faces, after = usual.groups()
        return before + b"0" + between + b"0" + after, [vertices, faces]
    if head.translate(None, _PLAIN_BYTES):
        return None  # a tab, CR or other byte: lines may split differently
    pieces = head.split(b"\nelement ")
    if len(pieces) - 1 != head.count(b"\nelement"):
        return None
    counts: list[bytes] = []
    for i in range(1, len(pieces)):
        line, nl, rest = pieces[i].partition(b"\n")
        name, _, count = line.partition(b" ")
        if not name or b" " in count or not count.isdigit() or len(count) > 18:
            return None
        counts.append(count)
        pieces[i] = name + b" 0" + nl + rest
    return b"\nelement ".join(pieces), counts


def clear_cache() -> None:
    """Forget the header layouts seen so far."""
    _layouts.clear()


def _layout(key: bytes) -> _Layout:
    """The layout of a zeroed header text (parsed once; its :class:`PlyError` raised)."""
    found = _layouts.get(key)
    if found is None:
        try:
            parsed = _parse_header(key, 0)
            names = [el.name for el in parsed.elements]
            found = _Layout(
                parsed.format,
                [(el.name, el.props) for el in parsed.elements],
                names.index("vertex") if "vertex" in names else None,
                names.index("face") if "face" in names else None,
            )
        except PlyError as exc:
            found = str(exc)
        if len(_layouts) > 1024:
            _layouts.clear()
        _layouts[key] = found
    if isinstance(found, str):
        raise PlyError(found)
    return found


def _parse_header(head: bytes, size: int) -> Header:
    """Parse the header lines (``head``: the bytes before ``end_header``)."""
    fmt = ""
    elements: list[Element] = []
    for raw in head.decode("ascii", "replace").splitlines()[1:]:
        parts = raw.split()
        if not parts or parts[0] in ("comment", "obj_info"):
            continue
        if parts[0] == "format" and len(parts) >= 2:
            fmt = parts[1]
        elif parts[0] == "element" and len(parts) == 3:
            try:
                count = int(parts[2])
            except ValueError:
                raise PlyError(f"bad element count {parts[2]!r}") from None
            if count < 0:
                raise PlyError(f"negative element count {count}")
            elements.append(Element(parts[1], count))
        elif parts[0] == "property" and elements:
            if len(parts) == 5 and parts[1] == "list":
                if parts[2] not in _TYPES or parts[3] not in _TYPES:
                    raise PlyError(f"unknown property type in {raw.strip()!r}")
                elements[-1].props.append((parts[4], ("list", parts[2], parts[3])))
            elif len(parts) == 3 and parts[1] in _TYPES:
                elements[-1].props.append((parts[2], parts[1]))
            else:
                raise PlyError(f"bad property line {raw.strip()!r}")
        else:
            raise PlyError(f"unexpected header line {raw.strip()!r}")
    if fmt not in ("ascii", "binary_little_endian", "binary_big_endian"):
        raise PlyError(f"unknown PLY format {fmt!r}")
    for el in elements:
        names = [n for n, _ in el.props]
        twice = next((n for n in names if names.count(n) > 1), None)
        if twice is not None:
            raise PlyError(f"element {el.name!r} has two properties named {twice!r}")
    return Header(fmt, elements, size)


def read_body(data: bytes, header: Header) -> MeshData:
    """Vertices ``[N, 3]`` and triangles ``[M, 3]`` (faces other than triangles counted)."""
    if header.format == "ascii":
        return _read_ascii(data, header)
    order = "<" if header.format == "binary_little_endian" else ">"
    pos = header.size
    vertices: npt.NDArray[np.float64] | None = None
    tris: npt.NDArray[np.int64] | None = None
    sizes: npt.NDArray[np.int64] | None = None
    for el in header.elements:
        if el.name == "vertex" and [(n, t) for n, t in el.props] == _XYZ_F32:
            nbytes = 12 * el.count
            if pos + nbytes > len(data):
                raise PlyError("file is truncated in element 'vertex'")
            flat = np.frombuffer(data, order + "f4", 3 * el.count, pos)
            vertices = flat.reshape(-1, 3).astype(np.float64)
            pos += nbytes
        elif all(isinstance(t, str) for _, t in el.props):
            dtype = np.dtype([(n, order + _TYPES[str(t)]) for n, t in el.props])
            if dtype.itemsize == 0:  # no properties: records of no bytes, nothing to read
                if el.name == "vertex":
                    raise PlyError("vertex element has no x, y, z")
                continue
            nbytes = dtype.itemsize * el.count
            if pos + nbytes > len(data):
                raise PlyError(f"file is truncated in element {el.name!r}")
            arr = np.frombuffer(data, dtype, el.count, pos)
            pos += nbytes
            if el.name == "vertex":
                names = dtype.names or ()
                if not all(k in names for k in ("x", "y", "z")):
                    raise PlyError("vertex element has no x, y, z")
                vertices = np.stack([arr["x"], arr["y"], arr["z"]], axis=1).astype(np.float64)
        elif el.name == "vertex":
            raise PlyError("vertex element has list properties; Mitsuba cannot read it either")
        else:  # list properties (face indices, maybe per-face data in any order)
            idx = _index_prop(el)
            rec = _fixed_record(el, order)
            nbytes = rec.itemsize * el.count
            fixed = None
            if pos + nbytes <= len(data):
                fixed = np.frombuffer(data, rec, el.count, pos)
            lists = [k for k, (_, t) in enumerate(el.props) if not isinstance(t, str)]
            if fixed is not None and all(bool((fixed[f"n{k}"] == 3).all()) for k in lists):
                if el.name == "face":
                    tris = fixed[f"l{idx}"].astype(np.int64)
                pos += nbytes
            else:
                found, found_sizes, pos = _walk_records(data, pos, el, order, idx)
                if el.name == "face":
                    tris, sizes = found, found_sizes
    if vertices is None:
        raise PlyError("no vertex element")
    return MeshData(vertices, tris if tris is not None else np.zeros((0, 3), np.int64), sizes)


def _index_prop(el: Element) -> int:
    """Which list property holds the vertex indices (``vertex_indices``/``vertex_index``)."""
    lists = [k for k, (_, t) in enumerate(el.props) if not isinstance(t, str)]
    named = [k for k in lists if el.props[k][0] in ("vertex_indices", "vertex_index")]
    if not lists:
        raise PlyError(f"element {el.name!r} has no list property (the vertex indices)")
    return (named or lists)[0]


def _fixed_record(el: Element, order: str) -> np.dtype[np.void]:
    """The record layout when every list holds 3 items (the triangle fast path)."""
    fields: list[tuple[str, str] | tuple[str, str, tuple[int]]] = []
    for k, (_, t) in enumerate(el.props):
        if isinstance(t, str):
            fields.append((f"p{k}", order + _TYPES[t]))
        else:
            _, ctype, itype = t
            fields.append((f"n{k}", order + _TYPES[ctype]))
            fields.append((f"l{k}", order + _TYPES[itype], (3,)))
    return np.dtype(fields)


def _walk_records(
    data: bytes, pos: int, el: Element, order: str, idx: int
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64], int]:
    """Record by record (lists of any length, other properties skipped); returns the
    triangles of list ``idx``, every record's list length, and the end offset."""
    steps: list[tuple[int, np.dtype[np.generic] | None, np.dtype[np.generic] | None]] = []
    least = 0
    for _, t in el.props:
        if isinstance(t, str):
            size = np.dtype(_TYPES[t]).itemsize
            steps.append((size, None, None))
            least += size
        else:
            cdt, idt = np.dtype(order + _TYPES[t[1]]), np.dtype(order + _TYPES[t[2]])
            steps.append((0, cdt, idt))
            least += cdt.itemsize
    room = (len(data) - pos) // max(least, 1)  # every record takes at least this much
    if el.count > room:
        raise PlyError(
            f"header declares {el.count} {el.name}{'s' if el.name == 'face' else ' records'}, "
            f"but the file has room for at most {room}: truncated or corrupt"
        )
    sizes = np.empty(el.count, np.int64)
    tris: list[npt.NDArray[np.int64]] = []
    end = len(data)
    for r in range(el.count):
        for k, (size, count_t, item_t) in enumerate(steps):
            if count_t is None or item_t is None:
                pos += size
                continue
            cdt, idt = count_t, item_t
            if pos + cdt.itemsize > end:
                raise PlyError(f"file is truncated in element {el.name!r}")
            n = int(np.frombuffer(data, cdt, 1, pos)[0])
            pos += cdt.itemsize
            if n < 0 or pos + n * idt.itemsize > end:
                raise PlyError(f"file is truncated in element {el.name!r}")
            if k == idx:
                sizes[r] = n
                if n == 3:
                    tris.append(np.frombuffer(data, idt, 3, pos).astype(np.int64))
            pos += n * idt.itemsize
        if pos > end:
            raise PlyError(f"file is truncated in element {el.name!r}")
    arr = np.stack(tris) if tris else np.zeros((0, 3), np.int64)
    return arr, sizes, pos


def _ascii_list(tokens: list[bytes], el: Element, idx: int) -> list[int]:
    """List property ``idx`` of one ASCII record (other properties, of any kind, skipped)."""
    if not tokens:
        raise PlyError("empty face line")
    at = 0
    try:
        for k, (_, t) in enumerate(el.props):
            if isinstance(t, str):
                at += 1
                continue
            n = int(tokens[at])
            if n < 0:
                raise PlyError(f"bad face line (a list count is negative: {n})")
            items = tokens[at + 1 : at + 1 + n]
            if len(items) < n:
                raise PlyError("bad face line (a list is shorter than its count)")
            if k == idx:
                return [int(x) for x in items]
            at += 1 + n
    except (ValueError, IndexError):
        raise PlyError("bad face line") from None
    raise PlyError("face element has no list property")


def _read_ascii(data: bytes, header: Header) -> MeshData:
    lines = data[header.size :].split(b"\n")
    i = 0
    vertices = np.zeros((0, 3))
    tris: list[list[int]] = []
    sizes: list[int] = []
    for el in header.elements:
        rows = lines[i : i + el.count]
        if len(rows) < el.count:
            raise PlyError(f"file is truncated in element {el.name!r}")
        i += el.count
        if el.name == "vertex":
            names = [n for n, _ in el.props]
            try:
                cols = [names.index(k) for k in ("x", "y", "z")]
                vals = [[float(r.split()[c]) for c in cols] for r in rows]
            except (ValueError, IndexError):
                raise PlyError("bad vertex line") from None
            vertices = np.asarray(vals, np.float64).reshape(-1, 3)
        elif el.name == "face" and any(not isinstance(t, str) for _, t in el.props):
            idx = _index_prop(el)  # (without a list property it holds no faces, as in binary)
            for r in rows:
                face = _ascii_list(r.split(), el, idx)
                sizes.append(len(face))
                if len(face) == 3:
                    tris.append(face)
    all3 = all(s == 3 for s in sizes)
    return MeshData(
        vertices,
        np.asarray(tris, np.int64).reshape(-1, 3),
        None if all3 else np.asarray(sizes, np.int64),
    )
