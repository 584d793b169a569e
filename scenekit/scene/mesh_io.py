"""Triangle mesh files: read PLY / OBJ / Mitsuba ``.serialized``, write binary PLY.

Meshes are ``(vertices, faces)``: float32 ``[N, 3]`` positions in metres and int64
``[M, 3]`` triangle indices. Every reader checks what Sionna RT would choke on (no
triangles, NaN/inf vertices, indices out of range) and raises :class:`MeshError`.
"""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

import numpy as np
import numpy.typing as npt

from scenekit.atomic import atomic_open
from scenekit.errors import MeshError
from scenekit.scene import ply

Vertices = npt.NDArray[np.float32]
Faces = npt.NDArray[np.int64]

MESH_SUFFIXES = (".ply", ".obj", ".serialized")


def read_ply_header(path: Path) -> ply.Header:
    """Parse only the header of a PLY file (cheap: reads at most 64 KiB)."""
    try:
        with path.open("rb") as fh:
            head = fh.read(ply.MAX_HEADER)
    except FileNotFoundError:
        raise MeshError("mesh file not found", path=path) from None
    except OSError as exc:
        raise MeshError(f"cannot read mesh: {exc.strerror}", path=path) from None
    try:
        return ply.read_header(head)
    except ply.PlyError as exc:
        raise MeshError(str(exc), path=path) from None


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


def _read_ply(path: Path) -> tuple[Vertices, Faces] | None:
    """Triangle PLYs through :mod:`scenekit.scene.ply`; None for polygons (trimesh splits them)."""
    data = path.read_bytes()
    try:
        body = ply.read_body(data, ply.read_header(data))
    except ply.PlyError as exc:
        if "layout" in str(exc):
            return None
        raise MeshError(str(exc), path=path) from None
    if body.face_sizes is not None:
        return None
    return body.vertices.astype(np.float32), body.triangles


def read_mesh(path: Path, shape_index: int = 0) -> tuple[Vertices, Faces]:
    """Read a PLY, OBJ or Mitsuba ``.serialized`` mesh and validate it."""
    path = Path(path)
    if not path.is_file():
        raise MeshError("mesh file not found", path=path)
    suffix = path.suffix.lower()
    if suffix == ".serialized":
        vertices, faces = read_serialized(path, shape_index)
    elif suffix in (".ply", ".obj"):
        fast = _read_ply(path) if suffix == ".ply" else None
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
MAX_SERIALIZED_BYTES = 1 << 30
"""Largest inflated mesh [bytes] read from a .serialized file (deflate inflates up to ~1000x)."""
_SINGLE, _DOUBLE = 0x1000, 0x2000


def read_serialized(path: Path, shape_index: int = 0) -> tuple[Vertices, Faces]:
    """Read mesh ``shape_index`` of a Mitsuba 3 ``.serialized`` file (format versions 3 and 4)."""
    data = path.read_bytes()
    if len(data) < 4 or struct.unpack_from("<H", data, 0)[0] != _SER_MAGIC:
        raise MeshError("not a Mitsuba .serialized file (bad magic)", path=path)
    if shape_index < 0:
        raise MeshError(f"shape_index {shape_index} is negative", path=path)
    start = 0
    if shape_index > 0:  # the file ends with a table of mesh offsets and a count
        count = struct.unpack_from("<I", data, len(data) - 4)[0]
        if shape_index >= count:
            raise MeshError(f"shape_index {shape_index} out of range ({count} meshes)", path=path)
        version = struct.unpack_from("<H", data, 2)[0]
        width, code = (8, "<Q") if version >= 4 else (4, "<I")
        table = len(data) - 4 - count * width
        if table < 4:
            raise MeshError(
                f"the table of {count} mesh offsets at the end does not fit in the file",
                path=path,
                hint="the file is truncated or holds one mesh: use shape_index 0",
            )
        start = struct.unpack_from(code, data, table + shape_index * width)[0]
    if start > len(data) - 4:
        raise MeshError(
            f"mesh {shape_index}: offset {start} is past the end of the file", path=path
        )
    magic, version = struct.unpack_from("<HH", data, start)
    if magic != _SER_MAGIC:
        raise MeshError(f"mesh {shape_index}: bad magic", path=path)
    inflate = zlib.decompressobj()
    try:
        body = inflate.decompress(data[start + 4 :], MAX_SERIALIZED_BYTES)
    except zlib.error as exc:
        raise MeshError(f"mesh {shape_index}: corrupt zlib stream ({exc})", path=path) from None
    if inflate.unconsumed_tail:  # more to inflate than the cap: a zlib bomb or a huge mesh
        raise MeshError(
            f"mesh {shape_index} inflates to more than {MAX_SERIALIZED_BYTES >> 20} MiB",
            path=path,
            hint="split the mesh, or raise scenekit.scene.mesh_io.MAX_SERIALIZED_BYTES",
        )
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
        if n_vert * 3 * size + n_tri * 3 * 4 > len(body) - pos:
            raise ValueError(f"{n_vert} vertices and {n_tri} triangles do not fit")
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
