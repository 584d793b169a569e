"""Fuzz the PLY parser and the mesh reader: random headers, counts, types, ascii and binary
bodies, truncation; also Mitsuba ``.serialized`` and OBJ files through ``read_mesh``.

``scenekit.scene.ply`` raises its own :class:`~scenekit.scene.ply.PlyError` (the mesh reader
and the linter turn it into a :class:`~scenekit.errors.MeshError` or a finding); every other
reader must end in a result or a one-line :class:`~scenekit.errors.ScenekitError`.
"""

from __future__ import annotations

import functools
import struct
import zlib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from scenekit.lint.engine import RunSettings, lint_file
from scenekit.scene import ply
from scenekit.scene.mesh_io import read_mesh, read_ply_header

from ..lint.helpers import run_settings
from .support import budget, outcome

TYPES = [*ply._TYPES, "bogus", "list"]
FORMATS = ["ascii", "binary_little_endian", "binary_big_endian", "binary_little_endian", "x"]
COUNTS = st.one_of(
    st.integers(0, 6),
    st.integers(0, 6),
    st.sampled_from([100, 2**31, 2**32 + 3, 2**63, 10**11, 10**30]),
).map(str) | st.sampled_from(["-1", "abc", "1e3", "0x10", ""])
NAMES = st.sampled_from(["x", "y", "z", "nx", "red", "vertex_indices", "vertex_index", "i"])


@st.composite
def element(draw: st.DrawFn) -> tuple[str, str, list[str]]:
    """(name, count, property lines) of one ``element``."""
    name = draw(st.sampled_from(["vertex", "vertex", "face", "face", "edge", "material"]))
    props: list[str] = []
    if name == "vertex" and draw(st.booleans()):
        props = ["property float x", "property float y", "property float z"]
    elif name == "face" and draw(st.booleans()):
        props = ["property list uchar int vertex_indices"]
    for _ in range(draw(st.integers(0, 3))):
        if draw(st.booleans()):
            count_t, item_t = draw(st.sampled_from(TYPES)), draw(st.sampled_from(TYPES))
            props.insert(
                draw(st.integers(0, len(props))), f"property list {count_t} {item_t} {draw(NAMES)}"
            )
        else:
            props.insert(
                draw(st.integers(0, len(props))),
                f"property {draw(st.sampled_from(TYPES))} {draw(NAMES)}",
            )
    return name, draw(COUNTS), props


@st.composite
def ply_file(draw: st.DrawFn) -> bytes:
    """A PLY header from the grammar, then a body that may or may not fit it."""
    fmt = draw(st.sampled_from(FORMATS))
    lines = ["ply", f"format {fmt} 1.0"]
    if draw(st.booleans()):
        lines.append("comment fuzz")
    for name, count, props in draw(st.lists(element(), max_size=4)):
        lines.append(f"element {name} {count}")
        lines += props
    if draw(st.integers(0, 9)) == 0:
        lines.insert(draw(st.integers(1, len(lines))), draw(st.text(max_size=20)))
    header = ("\n".join(lines) + "\nend_header\n").encode("utf-8", "replace")
    if fmt == "ascii":
        row = st.lists(
            st.one_of(
                st.integers(-5, 10).map(str),
                st.floats(allow_nan=True, allow_infinity=True).map(repr),
                st.sampled_from(["3", "4", "x", "", "1e999", "-0"]),
            ),
            max_size=8,
        ).map(" ".join)
        body = "\n".join(draw(st.lists(row, max_size=20))).encode()
    else:
        body = draw(
            st.one_of(
                st.binary(max_size=300),
                st.lists(
                    st.one_of(
                        st.just(b"\x03"),
                        st.just(struct.pack("<3i", 0, 1, 2)),
                        st.just(struct.pack(">3i", 0, 1, 2)),
                        st.just(struct.pack("<3f", 0.0, 1.0, float("nan"))),
                        st.just(b"\xff"),
                        st.binary(min_size=1, max_size=12),
                    ),
                    max_size=30,
                ).map(b"".join),
            )
        )
    data = header + body
    if draw(st.integers(0, 4)) == 0:
        data = data[: draw(st.integers(0, len(data)))]
    return data


GOOD_PLY = (
    b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
    b"property float y\nproperty float z\nelement face 1\n"
    b"property list uchar int vertex_indices\nend_header\n"
    + struct.pack("<9f", 0, 0, 0, 1, 0, 0, 0, 1, 0)
    + b"\x03"
    + struct.pack("<3i", 0, 1, 2)
)

REGRESSIONS = [
    # the 200-byte PLY of issue 15: a face count that no file can hold
    GOOD_PLY.replace(b"element face 1", b"element face 100000000000"),
    GOOD_PLY.replace(b"element vertex 3", b"element vertex 100000000000"),
    # an element with no properties: zero-size records
    b"ply\nformat binary_little_endian 1.0\nelement edge 5\nend_header\n",
    # two properties of one name
    b"ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty float x\n"
    b"property float x\nend_header\n" + b"\0" * 8,
    # an ascii face element without a list property
    b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
    b"property float z\nelement face 1\nproperty int i\nend_header\n0 0 0\n1\n",
    # a negative ascii list count
    b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
    b"property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
    b"end_header\n0 0 0\n-2 0 0\n",
]


@pytest.fixture(scope="module")
def work_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A scratch folder for the mesh files (rewritten by every input)."""
    return tmp_path_factory.mktemp("fuzz-mesh")


@functools.cache
def lint_run() -> RunSettings:
    """Default lint settings (the real ITU table and naming rules), built once.

    A function rather than a fixture: hypothesis prints fixtures in its failure reports.
    """
    return run_settings()


def _parse(data: bytes) -> ply.MeshData:
    return ply.read_body(data, ply.read_header(data))


def _scene(folder: Path, mesh: str) -> Path:
    scene = folder / "scene.xml"
    scene.write_text(
        '<scene version="2.1.0"><bsdf type="itu-radio-material" id="concrete">'
        '<string name="type" value="concrete"/></bsdf>'
        f'<shape type="{Path(mesh).suffix[1:]}" id="mesh-wall">'
        f'<string name="filename" value="{mesh}"/><ref id="concrete"/></shape></scene>'
    )
    return scene


def _exercise_ply(data: bytes, folder: Path, run: RunSettings) -> None:
    outcome("ply.read_header+read_body", lambda: _parse(data), (ply.PlyError,))
    path = folder / "mesh.ply"
    path.write_bytes(data)
    outcome("mesh_io.read_ply_header", lambda: read_ply_header(path))
    outcome("mesh_io.read_mesh", lambda: read_mesh(path))
    outcome("lint.lint_file(mesh)", lambda: lint_file(_scene(folder, "mesh.ply"), run))


@given(data=ply_file())
@budget(0.7)
def test_ply_from_grammar(data: bytes, work_dir: Path) -> None:
    """Random headers (counts, types, list properties) with fitting or unfitting bodies."""
    _exercise_ply(data, work_dir, lint_run())


@given(
    data=st.sampled_from([*REGRESSIONS, GOOD_PLY]),
    cut=st.integers(0, 400),
    flip=st.integers(0, 400),
)
@budget(0.3)
def test_ply_mutations(data: bytes, cut: int, flip: int, work_dir: Path) -> None:
    """Known-hostile and good PLYs, truncated and with one byte flipped."""
    buf = bytearray(data[: max(cut, 0)] if cut < len(data) else data)
    if buf and flip < len(buf):
        buf[flip] ^= 0x5A
    _exercise_ply(bytes(buf), work_dir, lint_run())


@pytest.mark.parametrize("data", REGRESSIONS)
def test_ply_regressions(data: bytes, tmp_path: Path) -> None:
    """Crashes the fuzzer found once: each is now a PlyError / MeshError / finding."""
    _exercise_ply(data, tmp_path, lint_run())


def _serialized(flags: int, n_vert: int, n_tri: int, payload: bytes, version: int) -> bytes:
    body = struct.pack("<I", flags) + (b"mesh\0" if version >= 4 else b"")
    body += struct.pack("<QQ", n_vert, n_tri) + payload
    return struct.pack("<HH", 0x041C, version) + zlib.compress(body)


@given(
    flags=st.sampled_from([0x1000, 0x2000, 0x1001, 0x100B, 0]),
    n_vert=st.sampled_from([0, 1, 3, 2**32, 2**63]),
    n_tri=st.sampled_from([0, 1, 2**40]),
    payload=st.binary(max_size=80),
    version=st.sampled_from([3, 4, 5]),
    tail=st.binary(max_size=24),
    shape_index=st.integers(0, 3),
    cut=st.integers(0, 200),
)
@budget(0.25)
@example(
    flags=0x1000,
    n_vert=3,
    n_tri=1,
    payload=b"",
    version=4,
    tail=b"\xff" * 4,
    shape_index=1,
    cut=200,
)
def test_serialized(
    flags: int,
    n_vert: int,
    n_tri: int,
    payload: bytes,
    version: int,
    tail: bytes,
    shape_index: int,
    cut: int,
    work_dir: Path,
) -> None:
    """Mitsuba ``.serialized`` meshes: bad flags, counts, short data, offset tables, shape_index."""
    data = _serialized(flags, n_vert, n_tri, payload, version) + tail
    path = work_dir / "mesh.serialized"
    path.write_bytes(data[:cut] if cut < len(data) else data)
    outcome("mesh_io.read_mesh", lambda: read_mesh(path, shape_index))


@given(
    text=st.lists(
        st.one_of(
            st.sampled_from(
                [
                    "v 0 0 0",
                    "v 1 0 0",
                    "v 0 1 0",
                    "f 1 2 3",
                    "f 1 2 9",
                    "f 0 0 0",
                    "f -1 -2 -3",
                    "vn 0 0 1",
                    "o x",
                    "mtllib m.mtl",
                    "v nan 0 0",
                    "f 1/1/1 2/2/2 3/3/3",
                ]
            ),
            st.text(max_size=20),
        ),
        max_size=12,
    ).map("\n".join)
)
@budget(0.05)
def test_obj(text: str, work_dir: Path) -> None:
    """OBJ files through trimesh: every failure is a MeshError."""
    path = work_dir / "mesh.obj"
    path.write_bytes(text.encode("utf-8", "replace"))
    outcome("mesh_io.read_mesh", lambda: read_mesh(path))


def test_good_ply_reads() -> None:
    """The harness's reference PLY is a real triangle (the mutations start from valid data)."""
    body = _parse(GOOD_PLY)
    assert body.triangles.tolist() == [[0, 1, 2]]
    assert np.allclose(body.vertices[1], [1, 0, 0])
