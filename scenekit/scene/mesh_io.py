"""Triangle mesh files: read PLY / OBJ / Mitsuba ``.serialized``, write binary PLY.

Meshes are ``(vertices, faces)``: float32 ``[N, 3]`` positions in metres and int64
``[M, 3]`` triangle indices. Every reader checks what Sionna RT would choke on (no
triangles, NaN/inf vertices, indices out of range) and raises :class:`MeshError`.
"""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import numpy.typing as npt

from scenekit.atomic import atomic_open
from scenekit.errors import MeshError

Vertices = npt.NDArray[np.float32]
Faces = npt.NDArray[np.int64]

MESH_SUFFIXES = (".ply", ".obj", ".serialized")


@dataclass(frozen=True)
class PlyHeader:
    """What a PLY header says, read without loading the body."""

    format: str  # "ascii", "binary_little_endian" or "binary_big_endian"
    vertex_count: int
    face_count: int
    properties: dict[str, list[str]] = field(default_factory=dict)  # element -> property names
    header_bytes: int = 0


def read_ply_header(path: Path) -> PlyHeader:
    """Parse only the header of a PLY file (cheap: reads at most 64 KiB)."""
    try:
        with path.open("rb") as fh:
            head = fh.read(65536)
    except FileNotFoundError:
        raise MeshError("mesh file not found", path=path) from None
    except OSError as exc:
        raise MeshError(f"cannot read mesh: {exc.strerror}", path=path) from None
    if not head.startswith(b"ply"):
        raise MeshError("not a PLY file (missing 'ply' magic)", path=path)
    end = head.find(b"end_header")
    if end < 0:
        raise MeshError("PLY header has no 'end_header' in its first 64 KiB", path=path)
    nl = head.find(b"\n", end)
    header_bytes = (nl + 1) if nl >= 0 else len(head)
    fmt = ""
    counts: dict[str, int] = {}
    props: dict[str, list[str]] = {}
    current = ""
    for raw in head[:end].decode("ascii", "replace").splitlines()[1:]:
        parts = raw.split()
        if not parts or parts[0] in ("comment", "obj_info"):
            continue
        if parts[0] == "format" and len(parts) >= 2:
            fmt = parts[1]
        elif parts[0] == "element" and len(parts) >= 3:
            current = parts[1]
            try:
                counts[current] = int(parts[2])
            except ValueError:
                raise MeshError(f"bad PLY element count {parts[2]!r}", path=path) from None
            props[current] = []
        elif parts[0] == "property" and current:
            props[current].append(parts[-1])
    if fmt not in ("ascii", "binary_little_endian", "binary_big_endian"):
        raise MeshError(f"unknown PLY format {fmt!r}", path=path)
    return PlyHeader(
        format=fmt,
        vertex_count=counts.get("vertex", 0),
        face_count=counts.get("face", 0),
        properties=props,
        header_bytes=header_bytes,
    )


def validate_mesh(vertices: Vertices, faces: Faces, path: Path | None = None) -> None:
    """Raise :class:`MeshError` unless the mesh is a finite, non-empty triangle mesh."""
    if vertices.ndim != 2 or vertices.shape[1] != 3 or len(vertices) == 0:
        raise MeshError("mesh has no vertices", path=path)
    if faces.ndim != 2 or faces.shape[1] != 3 or len(faces) == 0:
        raise MeshError("mesh has no triangles", path=path, hint="Sionna RT traces triangles only")
    bad = ~np.isfinite(vertices).all(axis=1)
    if bad.any():
        first = int(np.flatnonzero(bad)[0])
        raise MeshError(
            f"{int(bad.sum())} vertices are NaN or infinite (first: vertex {first})",
            path=path,
            hint="clean the mesh (remove or fix those vertices) before export",
        )
    if faces.min() < 0 or faces.max() >= len(vertices):
        raise MeshError(f"triangle indices out of range (0..{len(vertices) - 1})", path=path)


def _read_with_trimesh(path: Path) -> tuple[Vertices, Faces]:
    import trimesh

    try:
        loaded = trimesh.load(path, process=False, force="mesh")
    except Exception as exc:  # trimesh raises many types for bad files
        raise MeshError(f"cannot read mesh: {exc}", path=path) from None
    if not isinstance(loaded, trimesh.Trimesh):
        raise MeshError("file holds no triangle mesh", path=path)
    vertices = np.asarray(loaded.vertices, dtype=np.float32).reshape(-1, 3)
    faces = np.asarray(loaded.faces, dtype=np.int64).reshape(-1, 3)
    return vertices, faces


_PLY_TYPES = {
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


def _read_binary_ply(path: Path) -> tuple[Vertices, Faces] | None:
    """Fast path for binary PLYs with scalar vertex properties and one face list property.

    Returns None for layouts it does not handle (the caller falls back to trimesh).
    """
    data = path.read_bytes()
    end = data.find(b"end_header")
    if end < 0:
        return None
    body_start = data.find(b"\n", end) + 1
    lines = data[:end].decode("ascii", "replace").splitlines()
    fmt = ""
    elements: list[tuple[str, int, list[tuple[str, str | tuple[str, str]]]]] = []
    for raw in lines[1:]:
        parts = raw.split()
        if not parts or parts[0] in ("comment", "obj_info"):
            continue
        if parts[0] == "format":
            fmt = parts[1]
        elif parts[0] == "element":
            elements.append((parts[1], int(parts[2]), []))
        elif parts[0] == "property" and elements:
            if parts[1] == "list":
                elements[-1][2].append((parts[4], (parts[2], parts[3])))
            else:
                elements[-1][2].append((parts[2], parts[1]))
    if fmt not in ("binary_little_endian", "binary_big_endian"):
        return None
    order = "<" if fmt == "binary_little_endian" else ">"
    pos = body_start
    vertices: Vertices | None = None
    faces: Faces | None = None
    for name, count, props in elements:
        if all(isinstance(t, str) for _, t in props):
            try:
                dtype = np.dtype([(p, order + _PLY_TYPES[str(t)]) for p, t in props])
            except KeyError:
                return None
            block = np.frombuffer(data, dtype, count, pos)
            pos += dtype.itemsize * count
            if name == "vertex":
                if not {"x", "y", "z"} <= set(block.dtype.names or ()):
                    return None
                vertices = np.stack([block["x"], block["y"], block["z"]], axis=1).astype(np.float32)
        elif name == "face" and len(props) == 1 and isinstance(props[0][1], tuple):
            count_t, item_t = props[0][1]
            ct, it = np.dtype(order + _PLY_TYPES[count_t]), np.dtype(order + _PLY_TYPES[item_t])
            if count == 0:
                faces = np.zeros((0, 3), np.int64)
                continue
            tri = np.dtype([("n", ct), ("i", it, (3,))])
            block = np.frombuffer(data, tri, count, pos)  # valid only if every face is a triangle
            if not (block["n"] == 3).all():
                return None
            faces = block["i"].astype(np.int64)
            pos += tri.itemsize * count
        else:
            return None
    if vertices is None or faces is None:
        return None
    return vertices, faces


def read_mesh(path: Path, shape_index: int = 0) -> tuple[Vertices, Faces]:
    """Read a PLY, OBJ or Mitsuba ``.serialized`` mesh and validate it."""
    path = Path(path)
    if not path.is_file():
        raise MeshError("mesh file not found", path=path)
    suffix = path.suffix.lower()
    if suffix == ".serialized":
        vertices, faces = read_serialized(path, shape_index)
    elif suffix in (".ply", ".obj"):
        fast = None
        if suffix == ".ply":
            read_ply_header(path)  # clear errors for non-PLY bytes before trimesh guesses
            try:
                fast = _read_binary_ply(path)
            except (ValueError, KeyError, IndexError):
                fast = None  # truncated or unusual: let trimesh have a go and report
        vertices, faces = fast if fast is not None else _read_with_trimesh(path)
    else:
        raise MeshError(
            f"unsupported mesh format {suffix!r}", path=path, hint="use .ply, .obj or .serialized"
        )
    validate_mesh(vertices, faces, path)
    return vertices, faces


# --- Mitsuba .serialized ------------------------------------------------------------------

_SER_MAGIC = 0x041C
_HAS_NORMALS, _HAS_TEXCOORDS, _HAS_COLORS = 0x0001, 0x0002, 0x0008
_SINGLE, _DOUBLE = 0x1000, 0x2000


def read_serialized(path: Path, shape_index: int = 0) -> tuple[Vertices, Faces]:
    """Read mesh ``shape_index`` of a Mitsuba 3 ``.serialized`` file (format versions 3 and 4)."""
    data = path.read_bytes()
    if len(data) < 4 or struct.unpack_from("<H", data, 0)[0] != _SER_MAGIC:
        raise MeshError("not a Mitsuba .serialized file (bad magic)", path=path)
    offsets = [0]
    if shape_index > 0:  # the file ends with a table of mesh offsets and a count
        count = struct.unpack_from("<I", data, len(data) - 4)[0]
        if shape_index >= count:
            raise MeshError(f"shape_index {shape_index} out of range ({count} meshes)", path=path)
        version = struct.unpack_from("<H", data, 2)[0]
        width, code = (8, "<Q") if version >= 4 else (4, "<I")
        table = len(data) - 4 - count * width
        offsets = [struct.unpack_from(code, data, table + i * width)[0] for i in range(count)]
    start = offsets[shape_index if shape_index > 0 else 0]
    magic, version = struct.unpack_from("<HH", data, start)
    if magic != _SER_MAGIC:
        raise MeshError(f"mesh {shape_index}: bad magic", path=path)
    try:
        body = zlib.decompressobj().decompress(data[start + 4 :])
    except zlib.error as exc:
        raise MeshError(f"mesh {shape_index}: corrupt zlib stream ({exc})", path=path) from None
    try:
        pos = 0
        flags = struct.unpack_from("<I", body, pos)[0]
        pos += 4
        if version >= 4:
            end = body.index(b"\0", pos)
            pos = end + 1
        n_vert, n_tri = struct.unpack_from("<QQ", body, pos)
        pos += 16
        real = np.float64 if flags & _DOUBLE else np.float32
        size = np.dtype(real).itemsize
        vertices = np.frombuffer(body, real, n_vert * 3, pos).reshape(-1, 3).astype(np.float32)
        pos += n_vert * 3 * size
        for flag, width in ((_HAS_NORMALS, 3), (_HAS_TEXCOORDS, 2), (_HAS_COLORS, 3)):
            if flags & flag:
                pos += n_vert * width * size
        index = np.uint64 if n_vert > 0xFFFFFFFF else np.uint32
        faces = np.frombuffer(body, index, n_tri * 3, pos).reshape(-1, 3).astype(np.int64)
    except (struct.error, ValueError) as exc:
        raise MeshError(
            f"mesh {shape_index}: truncated .serialized data ({exc})", path=path
        ) from None
    return vertices, faces


def write_serialized(path: Path, vertices: Vertices, faces: Faces, name: str = "mesh") -> None:
    """Write one mesh as a Mitsuba ``.serialized`` file (version 4, float32, no attributes)."""
    v = np.ascontiguousarray(vertices, dtype="<f4")
    f = np.ascontiguousarray(faces, dtype="<u4")
    body = (
        struct.pack("<I", _SINGLE)
        + name.encode()
        + b"\0"
        + struct.pack("<QQ", len(v), len(f))
        + v.tobytes()
        + f.tobytes()
    )
    with atomic_open(path) as fh:
        fh.write(struct.pack("<HH", _SER_MAGIC, 4) + zlib.compress(body))


# --- PLY writer ---------------------------------------------------------------------------


def ply_bytes(vertices: Vertices, faces: Faces) -> bytes:
    """Binary little-endian PLY with float32 x, y, z and uchar/int triangle lists."""
    v = np.ascontiguousarray(vertices, dtype="<f4").reshape(-1, 3)
    f = np.asarray(faces).reshape(-1, 3)
    header = (
        "ply\nformat binary_little_endian 1.0\ncomment written by scenekit\n"
        f"element vertex {len(v)}\nproperty float x\nproperty float y\nproperty float z\n"
        f"element face {len(f)}\nproperty list uchar int vertex_indices\nend_header\n"
    ).encode("ascii")
    rec = np.empty(len(f), dtype=[("n", "u1"), ("i", "<i4", (3,))])
    rec["n"] = 3
    rec["i"] = f
    return header + v.tobytes() + rec.tobytes()


def write_ply(path: Path, vertices: Vertices, faces: Faces, *, atomic: bool = True) -> None:
    """Validate and write a mesh as binary PLY (atomically unless inside a staging folder)."""
    validate_mesh(np.asarray(vertices, np.float32), np.asarray(faces, np.int64), path)
    if atomic:
        with atomic_open(path) as fh:
            fh.write(ply_bytes(vertices, faces))
    else:
        path.write_bytes(ply_bytes(vertices, faces))
