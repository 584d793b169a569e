"""Helpers shared by the lint tests: meshes written on the fly, fixture expectations."""

from __future__ import annotations

import re
import shutil
import struct
from pathlib import Path

import numpy as np

from scenekit.lint.config import LintConfig
from scenekit.lint.context import Settings
from scenekit.lint.engine import FileResult, RunSettings, lint_file
from scenekit.lint.runconfig import CliOverrides, run_from_config
from scenekit.materials.itu import load_itu_table

FIXTURES = Path(__file__).parent / "fixtures"
RULE_FIXTURES = sorted((FIXTURES / "rules").glob("*.xml"))
_EXPECT = re.compile(r"<!-- expect: ([A-Z0-9, ]+) -->")
_SETTINGS = re.compile(r"<!-- fixture: (.*?) -->")


def write_ply(
    path: Path, vertices: object, faces: list[list[int]], fmt: str = "binary_little_endian"
) -> None:
    """A PLY with float x, y, z and uchar/int face lists (any face size)."""
    v = np.asarray(vertices, dtype=np.float32).reshape(-1, 3)
    header = (
        f"ply\nformat {fmt} 1.0\nelement vertex {len(v)}\nproperty float x\nproperty float y\n"
        f"property float z\nelement face {len(faces)}\nproperty list uchar int vertex_indices\n"
        "end_header\n"
    ).encode()
    if fmt == "ascii":
        body = "".join(" ".join(repr(float(x)) for x in p) + "\n" for p in v)
        body += "".join(f"{len(f)} " + " ".join(map(str, f)) + "\n" for f in faces)
        data = header + body.encode()
    else:
        data = header + v.astype("<f4").tobytes()
        for f in faces:
            data += struct.pack("<B", len(f)) + struct.pack(f"<{len(f)}i", *f)
    path.write_bytes(data)


QUAD = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]]


def make_meshes(folder: Path) -> None:
    """The meshes the rule fixtures refer to."""
    m = folder / "meshes"
    m.mkdir(parents=True, exist_ok=True)
    write_ply(m / "tri.ply", QUAD, [[0, 1, 2], [1, 3, 2]])
    write_ply(m / "ascii.ply", QUAD, [[0, 1, 2], [1, 3, 2]], fmt="ascii")
    write_ply(m / "quad.ply", QUAD, [[0, 1, 3, 2]])
    write_ply(m / "empty.ply", np.zeros((0, 3)), [])
    write_ply(m / "nan.ply", [[0, 0, 0], [np.nan, 0, 0], [0, 1, 0]], [[0, 1, 2]])
    write_ply(m / "degenerate.ply", [*QUAD, [2, 0, 0]], [[0, 1, 2], [0, 1, 4]])
    write_ply(m / "badindex.ply", QUAD, [[0, 1, 2], [1, 3, 9]])
    (m / "garbage.ply").write_bytes(b"\x00\x01garbage, not a mesh\xff" * 10)
    write_ply(folder.parent / "outside.ply", QUAD, [[0, 1, 2]])
    parts = folder / "parts"
    parts.mkdir(exist_ok=True)
    (parts / "materials.xml").write_text(
        '<scene version="2.1.0">\n    <bsdf type="itu-radio-material" id="concrete">\n'
        '        <string name="type" value="concrete"/>\n    </bsdf>\n</scene>\n'
    )


def fixture_settings(text: str) -> CliOverrides:
    """``<!-- fixture: frequency_hz=60e9 band_hz=24e9:50e9 -->`` to overrides."""
    cli = CliOverrides()
    m = _SETTINGS.search(text)
    if m:
        for item in m.group(1).split():
            key, _, value = item.partition("=")
            if key == "frequency_hz":
                cli.frequency_hz = float(value)
            elif key == "band_hz":
                lo, hi = value.split(":")
                cli.band_hz = (float(lo), float(hi))
    return cli


def expected(text: str) -> set[tuple[int, str]]:
    """(line, code) pairs from ``<!-- expect: SKnnn -->`` markers."""
    out = set()
    for i, line in enumerate(text.splitlines(), 1):
        for m in _EXPECT.finditer(line):
            for code in m.group(1).split(","):
                out.add((i, code.strip()))
    return out


def run_settings(cli: CliOverrides | None = None, cfg: LintConfig | None = None) -> RunSettings:
    """Default run settings with the real ITU table and naming rules."""
    run, _ = run_from_config(cfg or LintConfig(), Path.cwd(), cli, table=load_itu_table())
    return run


def stage(fixture: Path, tmp: Path) -> Path:
    """Copy a fixture into ``tmp/scene/`` next to its meshes; returns the copy."""
    folder = tmp / "scene"
    if not (folder / "meshes").exists():
        make_meshes(folder)
    dest = folder / fixture.name
    shutil.copyfile(fixture, dest)
    return dest


def lint_fixture(fixture: Path, tmp: Path) -> tuple[Path, FileResult, CliOverrides]:
    """Stage and lint one fixture with the settings it asks for."""
    path = stage(fixture, tmp)
    cli = fixture_settings(path.read_text())
    result = lint_file(path, run_settings(cli))
    assert result is not None
    return path, result, cli


__all__ = [
    "RULE_FIXTURES",
    "Settings",
    "expected",
    "lint_fixture",
    "make_meshes",
    "run_settings",
    "stage",
]
