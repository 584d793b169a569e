"""Mesh rules on the formats people have: PLY variants, OBJ and Mitsuba .serialized."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from scenekit.lint.engine import lint_file
from scenekit.lint.runconfig import CliOverrides
from scenekit.scene.mesh_io import write_serialized

from .helpers import QUAD, run_settings, write_ply

SCENE = """<scene version="2.1.0">
    <bsdf type="itu-radio-material" id="concrete">
        <string name="type" value="concrete"/>
    </bsdf>
    <shape type="{t}" id="mesh-wall">
        <string name="filename" value="{f}"/>
        <ref id="concrete" name="bsdf"/>
    </shape>
</scene>
"""


def _codes(tmp: Path, shape_type: str, mesh: str, **cli: object) -> list[str]:
    p = tmp / "s.xml"
    p.write_text(SCENE.format(t=shape_type, f=mesh))
    r = lint_file(p, run_settings(CliOverrides(**cli)))  # type: ignore[arg-type]
    assert r is not None
    return [f.code for f in r.findings]


def _ply(
    path: Path, header_props: str, vertex_bytes: bytes, faces: bytes, nv: int, nf: int, fmt: str
) -> None:
    header = (
        f"ply\nformat {fmt} 1.0\ncomment made by a test\nelement vertex {nv}\n{header_props}"
        f"element face {nf}\nproperty list uchar uint vertex_indices\nend_header\n"
    )
    path.write_bytes(header.encode() + vertex_bytes + faces)


def test_ply_variants(tmp_path: Path) -> None:
    v = np.asarray(QUAD, np.float32)
    normals = np.zeros_like(v)
    props = "".join(f"property float {n}\n" for n in ("x", "y", "z", "nx", "ny", "nz"))
    for fmt, o in (("binary_little_endian", "<"), ("binary_big_endian", ">")):
        vb = np.hstack([v, normals]).astype(o + "f4").tobytes()
        fb = b"".join(
            np.array([3], "u1").tobytes() + np.array(f, o + "u4").tobytes()
            for f in ([0, 1, 2], [1, 3, 2])
        )
        _ply(tmp_path / "m.ply", props, vb, fb, 4, 2, fmt)
        assert _codes(tmp_path, "ply", "m.ply") == [], fmt
        fb_nan = b"".join(
            np.array([3], "u1").tobytes() + np.array(f, o + "u4").tobytes() for f in ([0, 1, 1],)
        )
        _ply(tmp_path / "m.ply", props, vb, fb_nan, 4, 1, fmt)
        assert _codes(tmp_path, "ply", "m.ply") == ["SK409"], fmt
    write_ply(tmp_path / "q.ply", QUAD, [[0, 1, 3, 2]], fmt="ascii")
    assert _codes(tmp_path, "ply", "q.ply") == ["SK407"]
    (tmp_path / "t.ply").write_bytes((tmp_path / "m.ply").read_bytes()[:-5])
    assert _codes(tmp_path, "ply", "t.ply") == ["SK405"]


def test_header_only_mode(tmp_path: Path) -> None:
    write_ply(tmp_path / "n.ply", [[0, 0, 0], [np.nan, 0, 0], [0, 1, 0]], [[0, 1, 2]])
    assert _codes(tmp_path, "ply", "n.ply") == ["SK408"]
    assert _codes(tmp_path, "ply", "n.ply", check_mesh_data=False) == []
    write_ply(tmp_path / "e.ply", np.zeros((0, 3)), [])
    assert _codes(tmp_path, "ply", "e.ply", check_mesh_data=False) == ["SK406"]


def test_obj_and_serialized(tmp_path: Path) -> None:
    (tmp_path / "m.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    assert _codes(tmp_path, "obj", "m.obj") == []
    (tmp_path / "e.obj").write_text("# nothing\n")
    assert _codes(tmp_path, "obj", "e.obj") == ["SK406"]
    write_serialized(tmp_path / "m.serialized", np.asarray(QUAD, np.float32), np.array([[0, 1, 2]]))
    assert _codes(tmp_path, "serialized", "m.serialized") == []
    assert _codes(tmp_path, "obj", "missing.obj") == ["SK401"]
    assert _codes(tmp_path, "obj", "/etc/passwd") == ["SK402"]
