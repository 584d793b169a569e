"""The one PLY parser: header with types, then numpy views of the body (lint and mesh I/O).

It reads what the mesh rules need: vertex positions and face index lists. Binary files with
triangle-only faces are read with one ``np.frombuffer`` each; anything else takes a slower
path that still never loads more than the file.
"""

from __future__ import annotations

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


@dataclass
class Element:
    """One ``element`` line and its properties: (name, type) or (name, ("list", count, item))."""

    name: str
    count: int
    props: list[tuple[str, str | tuple[str, str, str]]] = field(default_factory=list)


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


def read_header(data: bytes) -> Header:
    """Parse the header at the start of ``data``."""
    if not data.startswith(b"ply"):
        raise PlyError("not a PLY file (no 'ply' magic)")
    end = data.find(b"end_header", 0, MAX_HEADER)
    if end < 0:
        raise PlyError("PLY header has no end_header")
    nl = data.find(b"\n", end)
    size = nl + 1 if nl >= 0 else len(data)
    fmt = ""
    elements: list[Element] = []
    for raw in data[:end].decode("ascii", "replace").splitlines()[1:]:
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
        elif el.name == "face" and len(el.props) == 1:
            spec = el.props[0][1]
            if isinstance(spec, str):  # pragma: no cover - excluded by the branch above
                raise PlyError("face element has no list property")
            _, ctype, itype = spec
            cdt, idt = np.dtype(order + _TYPES[ctype]), np.dtype(order + _TYPES[itype])
            rec = np.dtype([("n", cdt), ("i", idt, (3,))])
            nbytes = rec.itemsize * el.count
            fixed = None
            if pos + nbytes <= len(data):
                fixed = np.frombuffer(data, rec, el.count, pos)
            if fixed is not None and bool((fixed["n"] == 3).all()):
                tris = fixed["i"].astype(np.int64)
                pos += nbytes
            else:
                tris, sizes, pos = _walk_faces(data, pos, el.count, cdt, idt)
        else:
            raise PlyError(f"element {el.name!r} has a layout this reader does not handle")
    if vertices is None:
        raise PlyError("no vertex element")
    return MeshData(vertices, tris if tris is not None else np.zeros((0, 3), np.int64), sizes)


def _walk_faces(
    data: bytes, pos: int, count: int, cdt: np.dtype[np.generic], idt: np.dtype[np.generic]
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64], int]:
    csz, isz = cdt.itemsize, idt.itemsize
    room = (len(data) - pos) // csz  # every face takes at least its count field
    if count > room:
        raise PlyError(
            f"header declares {count} faces, but the file has room for at most {room}: "
            "truncated or corrupt"
        )
    sizes = np.empty(count, np.int64)
    tris: list[npt.NDArray[np.int64]] = []
    for k in range(count):
        if pos + csz > len(data):
            raise PlyError("file is truncated in element 'face'")
        n = int(np.frombuffer(data, cdt, 1, pos)[0])
        pos += csz
        if pos + n * isz > len(data):
            raise PlyError("file is truncated in element 'face'")
        idx = np.frombuffer(data, idt, n, pos).astype(np.int64)
        pos += n * isz
        sizes[k] = n
        if n == 3:
            tris.append(idx)
    arr = np.stack(tris) if tris else np.zeros((0, 3), np.int64)
    return arr, sizes, pos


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
        elif el.name == "face":
            for r in rows:
                try:
                    nums = [int(x) for x in r.split()]
                except ValueError:
                    raise PlyError("bad face line") from None
                if not nums:
                    raise PlyError("empty face line")
                sizes.append(nums[0])
                if nums[0] == 3 and len(nums) >= 4:
                    tris.append(nums[1:4])
    all3 = all(s == 3 for s in sizes)
    return MeshData(
        vertices,
        np.asarray(tris, np.int64).reshape(-1, 3),
        None if all3 else np.asarray(sizes, np.int64),
    )
