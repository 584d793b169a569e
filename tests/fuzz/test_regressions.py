"""The crashes the fuzzers found, one plain test each (PLY and bundle cases live with their
fuzzers): each input is now a one-line ScenekitError (or AnswerRejected) saying what is wrong."""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

import pytest

from scenekit.errors import ConfigError, MeshError, SceneFormatError, ScenekitError
from scenekit.lint.config import load_config as load_lint_config
from scenekit.lint.config import parse_config as parse_lint_config
from scenekit.materials.checkers.answer import AnswerRejected, parse_answer
from scenekit.materials.checkers.config import load_checker_config
from scenekit.pipeline import load_pipeline_config, parse_pipeline_config
from scenekit.rt.config import parse_config as parse_sim_config
from scenekit.scan.config import load_config as load_recon_config
from scenekit.scene.mesh_io import read_mesh
from scenekit.scene.mitsuba_xml import read_mitsuba_xml

from .support import check_one_line, outcome
from .test_fuzz_answer import CLASSES, F_HZ, TABLE

TRANSFORMS = {
    '<translate value="1 2"/>': "has 2 numbers, not 3",
    '<scale value="1 2"/>': "has 2 numbers, not 3",
    '<rotate value="1 0" angle="90"/>': "has 2 numbers, not 3",
    '<translate x="abc"/>': 'x="abc" is not a number',
    '<translate x="nan"/>': 'x="nan" is not finite',
    '<lookat origin="0 0 0" target="0 0 0"/>': "lookat target is the origin",
    '<lookat origin="0 0" target="0 0 1"/>': "has 2 numbers, not 3",
    '<lookat origin="0 0 0" target="0 0 1" up="0 0 1"/>': "parallel to the view direction",
    '<lookat origin="-1e308 0 0" target="1e308 0 0"/>': "lookat target is the origin",
    '<scale value="1e300"/><scale value="1e300"/>': "makes the transform overflow",
    '<rotate value="1e308 1e308 0" angle="1"/>': "rotate axis is zero (or overflows)",
}


def _scene(tmp_path: Path, body: str) -> Path:
    path = tmp_path / "scene.xml"
    path.write_bytes(f'<scene version="2.1.0">{body}</scene>'.encode())
    return path


@pytest.mark.parametrize("op", sorted(TRANSFORMS))
def test_bad_transform(op: str, tmp_path: Path) -> None:
    """Short vectors, non-numbers, NaN, degenerate lookat and overflow: ValueError or NaN
    matrices before, a SceneFormatError naming the element now."""
    path = _scene(
        tmp_path, f'<shape type="cube" id="c"><transform name="to_world">{op}</transform></shape>'
    )
    with pytest.raises(
        SceneFormatError, match=TRANSFORMS[op].replace("(", r"\(").replace(")", r"\)")
    ) as info:
        read_mitsuba_xml(path)
    check_one_line(info.value)


def test_good_transforms_still_read(tmp_path: Path) -> None:
    """A one-number scale and a proper lookat are still accepted."""
    path = _scene(
        tmp_path,
        '<shape type="cube" id="c"><transform name="to_world"><scale value="2"/>'
        '<lookat origin="0 0 0" target="0 0 1"/></transform></shape>',
    )
    m = read_mitsuba_xml(path).shapes[0].to_world
    assert m is not None and m[0, 0] == pytest.approx(2.0)


def test_nul_byte_message_is_one_line(tmp_path: Path) -> None:
    """libxml2's "Char 0x0 out of allowed range" message ends in a newline; it is one line now."""
    path = tmp_path / "scene.xml"
    path.write_bytes(b"<scene><!--\x00--></scene>")
    exc = outcome("regressions", lambda: read_mitsuba_xml(path))
    assert isinstance(exc, SceneFormatError) and "out of allowed range" in str(exc)


def test_mesh_name_too_long(tmp_path: Path) -> None:
    """A mesh file name longer than the OS allows was an OSError (ENAMETOOLONG)."""
    path = _scene(
        tmp_path,
        f'<shape type="ply" id="c"><string name="filename" value="{"a" * 300}.ply"/></shape>',
    )
    with pytest.raises(MeshError, match="not found"):
        read_mitsuba_xml(path)


@pytest.mark.parametrize("value", ["-1", "1.5"])
def test_bad_shape_index(value: str, tmp_path: Path) -> None:
    """A negative or fractional shape_index was taken as is (and crashed the reader later)."""
    (tmp_path / "m.ply").write_bytes(b"")
    path = _scene(
        tmp_path,
        '<shape type="ply" id="c"><string name="filename" value="m.ply"/>'
        f'<integer name="shape_index" value="{value}"/></shape>',
    )
    with pytest.raises(SceneFormatError, match="is not a whole number >= 0"):
        read_mitsuba_xml(path)


def _serialized(tail: bytes) -> bytes:
    body = struct.pack("<I", 0x1000) + b"m\0" + struct.pack("<QQ", 3, 1)
    body += struct.pack("<9f", 0, 0, 0, 1, 0, 0, 0, 1, 0) + struct.pack("<3I", 0, 1, 2)
    return struct.pack("<HH", 0x041C, 4) + zlib.compress(body) + tail


@pytest.mark.parametrize(
    ("tail", "index", "message"),
    [
        (b"\xff\xff\xff\xff", 1, "does not fit in the file"),  # a count of 2**32 - 1 meshes
        (struct.pack("<QI", 10**9, 2), 1, "past the end of the file"),  # offset far away
        (b"", -1, "is negative"),
    ],
)
def test_serialized_offsets(tail: bytes, index: int, message: str, tmp_path: Path) -> None:
    """A .serialized offset table that does not fit, or points past the end: struct.error before."""
    path = tmp_path / "m.serialized"
    path.write_bytes(_serialized(tail))
    with pytest.raises(MeshError, match=message):
        read_mesh(path, index)


def test_serialized_counts_too_large(tmp_path: Path) -> None:
    """A vertex count of 2**63 overflowed numpy (OverflowError); now it is truncated data."""
    body = struct.pack("<I", 0x1000) + b"m\0" + struct.pack("<QQ", 2**63, 1)
    path = tmp_path / "m.serialized"
    path.write_bytes(struct.pack("<HH", 0x041C, 4) + zlib.compress(body))
    with pytest.raises(MeshError, match="do not fit"):
        read_mesh(path)


@pytest.mark.parametrize(
    "text",
    [
        "[" * 100_000 + "]" * 100_000,
        '{"classes": [{"class_id": "c1", "material": "concrete", "thickness_m": '
        + str(10**400)
        + ', "category": "wall", "confidence": 1, "reason": ""}]}',
    ],
    ids=["nested-100000-deep", "int-too-large-for-float"],
)
def test_answer_rejected(text: str) -> None:
    """RecursionError and (inside pydantic) OverflowError before; a rejected answer now."""
    with pytest.raises(AnswerRejected) as info:
        parse_answer(text, CLASSES, TABLE, F_HZ)
    assert info.value.kind == "invalid-json"
    check_one_line(info.value)


def test_pipeline_error_str_names_the_file(tmp_path: Path) -> None:
    """``str()`` of a pipeline config error named the folder (the path was set afterwards)."""
    path = tmp_path / "pipeline.toml"
    path.write_text("bogus = 1\n")
    with pytest.raises(ConfigError) as info:
        load_pipeline_config(path)
    assert str(info.value) == info.value.one_line()
    assert str(info.value).startswith(str(path))


def test_lint_config_not_utf8(tmp_path: Path) -> None:
    """A lint config that is not UTF-8 raises UnicodeDecodeError (tomllib) instead of ConfigError."""
    path = tmp_path / "lint.toml"
    path.write_bytes(b'select = ["SK1"]\n# \xc2\n')
    with pytest.raises(ScenekitError):
        load_lint_config(path)


def test_control_characters_in_unknown_keys(tmp_path: Path) -> None:
    """An unknown key ``"\\r"`` was echoed raw, breaking the one-line message."""
    checker = tmp_path / "checker.toml"
    checker.write_text('[checker]\n"\\r" = 1\n')
    for call in (
        lambda: parse_sim_config({"\r": 1}, "sim.toml"),
        lambda: parse_pipeline_config({"schema_version": 1, "\n": 1}, tmp_path),
        lambda: load_checker_config(checker),
    ):
        with pytest.raises(ConfigError) as info:
            call()
        check_one_line(info.value)


def test_pipeline_reference_to_a_folder(tmp_path: Path) -> None:
    """``reconstruct = ""`` named the config's own folder: IsADirectoryError in the scan loader."""
    with pytest.raises(ConfigError, match="names a folder"):
        parse_pipeline_config({"schema_version": 1, "reconstruct": ""}, tmp_path)


def test_lint_config_control_character_key() -> None:
    """A lint config key ``"\\r"`` is echoed raw into the error (two lines on a terminal)."""
    with pytest.raises(ConfigError) as info:
        parse_lint_config({"\r": 1}, Path("pyproject.toml"))
    check_one_line(info.value)


@pytest.mark.parametrize("case", ["folder", "name-too-long", "control-character-key"])
def test_reconstruct_config_crashes(case: str, tmp_path: Path) -> None:
    """The reconstruct config loader: IsADirectoryError, OSError ENAMETOOLONG, a raw "\\r"."""
    path = {"folder": tmp_path, "name-too-long": tmp_path / ("a" * 300 + ".toml")}.get(case)
    if path is None:
        path = tmp_path / "recon.toml"
        path.write_text('"\\r" = 1\n')
    with pytest.raises(ConfigError) as info:
        load_recon_config(path)
    check_one_line(info.value)
