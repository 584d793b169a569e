"""Fuzz the Mitsuba XML reader and the linter: generated scene trees and mutated real scenes.

Every input must end in a result (a scene, lint findings, or ``None`` for "not a scene") or a
one-line :class:`~scenekit.errors.ScenekitError`; never another exception or a hang.
"""

from __future__ import annotations

import functools
from pathlib import Path
from xml.sax.saxutils import escape, quoteattr

import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from scenekit.lint.engine import RunSettings, lint_bytes, lint_file
from scenekit.scene.mitsuba_xml import read_mitsuba_xml

from ..lint.helpers import RULE_FIXTURES, make_meshes, run_settings
from .support import budget, outcome

SCENE = "fuzz.xml"

# --- values -------------------------------------------------------------------------------


def mostly(valid: list[str], hostile: st.SearchStrategy[str]) -> st.SearchStrategy[str]:
    """A valid value 11 times in 12, else a hostile one (so most inputs get past the first check)."""
    return st.integers(0, 11).flatmap(lambda i: hostile if i == 5 else st.sampled_from(valid))


TEXT = st.text(st.characters(exclude_categories=["Cs"]), max_size=40)
# fmt: off
NUMBERS = mostly(
    ["0", "1", "0.1", "0.2", "2", "90", "-1", "5", "1e9"],
    st.one_of(
        st.sampled_from([
            "nan", "NaN", "inf", "-inf", "1e999", "-1e999", "1e-320", "9" * 400, "0x10",
            "1_000", "", " ", "abc", "$p", "$missing", "1,2", "-0",
        ]),
        st.floats(allow_nan=True, allow_infinity=True).map(repr),
        st.integers(min_value=-(2**70), max_value=2**70).map(str),
    ),
)
VECTORS = mostly(
    ["0 0 0", "1 2 3", "0 0 1", "1, 2, 3", "0.5", "1 0 0", "0 1 0"],
    st.one_of(
        st.lists(NUMBERS, min_size=0, max_size=17).map(" ".join),
        st.sampled_from(["1 2", "nan nan nan", "1 2 3 4", "", "0 0 0 0 0 0 0 0 0"]),
    ),
)
IDS = mostly(
    ["concrete", "mat-itu_concrete", "mat-itu_glass", "itu_wood", "wood", "m", "c",
     "mesh-wall", "mesh-floor", "floor"],
    st.one_of(st.sampled_from(["", "$p", "mat-itu_", "mat-itu_nonsense", "mesh-"]), TEXT),
)
MESH_FILES = mostly(
    ["meshes/tri.ply", "meshes/ascii.ply", "meshes/tri.ply", "meshes/quad.ply"],
    st.one_of(
        st.sampled_from([
            "meshes/empty.ply", "meshes/nan.ply", "meshes/degenerate.ply",
            "meshes/badindex.ply", "meshes/garbage.ply", "meshes/missing.ply",
            "meshes/tri.obj", "meshes/x.serialized", "../outside.ply", "/etc/passwd",
            "meshes", "meshes/../meshes/tri.ply", "meshes\\tri.ply", "file:///etc/passwd",
            "$p", "a" * 300 + ".ply", "meshes/" + "b/" * 40 + "c.ply", "meshes/tri.ply\x7f",
        ]),
        TEXT,
    ),
)
ITU_TYPES = mostly(
    ["concrete", "glass", "wood", "metal", "brick", "marble"],
    st.one_of(st.sampled_from(["bogus", "", "Concrete", "vacuum"]), TEXT),
)
BSDF_TYPES = mostly(
    ["itu-radio-material", "radio-material", "diffuse", "twosided", "itu-radio-material"],
    st.sampled_from(["absorber-radio-material", "principled", "conductor", "bogus", ""]),
)
SHAPE_TYPES = mostly(
    ["ply", "ply", "obj", "cube", "rectangle"],
    st.sampled_from(["serialized", "sphere", "disk", "cylinder", "foo", ""]),
)
FLOAT_NAMES = mostly(
    ["thickness", "conductivity", "relative_permittivity", "scattering_coefficient",
     "xpd_coefficient"],
    st.sampled_from(["shape_index", "alpha", "x", ""]),
)
# fmt: on


def attrs(pairs: list[tuple[str, str | None]]) -> str:
    """``name="value"`` pairs (None values left out), escaped for XML."""
    return "".join(f" {k}={quoteattr(v)}" for k, v in pairs if v is not None)


def opt(values: st.SearchStrategy[str]) -> st.SearchStrategy[str | None]:
    """Mostly a value, sometimes no attribute at all."""
    return st.integers(0, 11).flatmap(lambda i: st.none() if i == 5 else values)


@st.composite
def transform(draw: st.DrawFn) -> str:
    """A ``<transform>`` with translate/scale/rotate/matrix/lookat steps."""
    vectors = st.one_of(VECTORS, st.sampled_from(["1 2", "0 0", "1", "1 2 3 4", "1e308 1e308 1"]))
    ops: list[str] = []
    for _ in range(draw(st.integers(0, 4))):
        tag = draw(st.sampled_from(["translate", "scale", "rotate", "matrix", "lookat", "skew"]))
        if tag == "lookat":
            pairs = [(k, draw(opt(vectors))) for k in ("origin", "target", "up")]
        elif tag == "rotate":
            pairs = [("value", draw(opt(vectors))), ("angle", draw(opt(NUMBERS)))]
            pairs += [(k, draw(opt(NUMBERS))) for k in ("x", "y", "z")]
        else:
            pairs = [("value", draw(opt(vectors)))]
            pairs += [(k, draw(opt(NUMBERS))) for k in ("x", "y", "z")]
        ops.append(f"<{tag}{attrs(pairs)}/>")
    name = draw(st.sampled_from(["to_world", "toWorld", "to_world", "other"]))
    return f"<transform{attrs([('name', name)])}>{''.join(ops)}</transform>"


def prop(
    tag: str, name: st.SearchStrategy[str], value: st.SearchStrategy[str]
) -> st.SearchStrategy[str]:
    """A ``<tag name=... value=.../>`` property."""
    return st.tuples(opt(name), opt(value)).map(
        lambda nv: f"<{tag}{attrs([('name', nv[0]), ('value', nv[1])])}/>"
    )


PROPS = st.one_of(
    prop("string", st.sampled_from(["type", "filename", "name"]), st.one_of(ITU_TYPES, MESH_FILES)),
    prop("float", FLOAT_NAMES, NUMBERS),
    prop("integer", st.just("shape_index"), NUMBERS),
    prop("rgb", st.sampled_from(["reflectance", "color", "base_color"]), VECTORS),
    prop("boolean", st.just("face_normals"), st.sampled_from(["true", "false", "maybe"])),
    st.builds(lambda i: f"<ref{attrs([('id', i)])}/>", opt(IDS)),
)


@st.composite
def bsdf(draw: st.DrawFn, depth: int = 0) -> str:
    """A ``<bsdf>`` with properties and maybe a nested bsdf."""
    children = draw(st.lists(PROPS, max_size=4))
    if depth < 2 and draw(st.booleans()):
        children.append(draw(bsdf(depth + 1)))
    pairs = [("type", draw(opt(BSDF_TYPES))), ("id", draw(opt(IDS))), ("name", draw(opt(IDS)))]
    return f"<bsdf{attrs(pairs)}>{''.join(children)}</bsdf>"


@st.composite
def shape(draw: st.DrawFn) -> str:
    """A ``<shape>`` with a filename, a bsdf or ref, a transform, other properties."""
    children = [
        f"<string{attrs([('name', 'filename'), ('value', draw(MESH_FILES))])}/>"
        if draw(st.integers(0, 11)) != 5
        else ""
    ]
    children += draw(st.lists(st.one_of(PROPS, bsdf(), transform()), max_size=4))
    pairs = [("type", draw(opt(SHAPE_TYPES))), ("id", draw(opt(IDS)))]
    return f"<shape{attrs(pairs)}>{''.join(children)}</shape>"


TOP_LEVEL = st.one_of(
    bsdf(),
    shape(),
    shape(),
    st.builds(
        lambda n, v: f"<default{attrs([('name', n), ('value', v)])}/>",
        opt(st.sampled_from(["p", "file", "x", ""])),
        opt(st.one_of(NUMBERS, MESH_FILES, IDS)),
    ),
    st.builds(
        lambda f: f"<include{attrs([('filename', f)])}/>",
        opt(
            mostly(
                ["parts/materials.xml"],
                st.sampled_from([SCENE, "missing.xml", "../x.xml", "/etc/passwd", "meshes"]),
            )
        ),
    ),
    PROPS,
    transform(),
    st.builds(lambda t, i: f"<emitter{attrs([('type', t), ('id', i)])}/>", opt(TEXT), opt(IDS)),
    st.builds(lambda t: f"<integrator{attrs([('type', t)])}/>", opt(TEXT)),
    st.builds(lambda c: f"<!--{c.replace('-', '')}-->", TEXT),
    st.builds(lambda c: escape(c), TEXT),
)


@st.composite
def scene_xml(draw: st.DrawFn) -> bytes:
    """A scene document from the grammar above (sometimes with an XML declaration or no version)."""
    version = draw(opt(mostly(["2.1.0", "3.0.0"], st.sampled_from(["0.5.0", "", "$p", "x"]))))
    root = draw(mostly(["scene"], st.sampled_from(["html", "Scene", "svg:scene"])))
    body = "".join(draw(st.lists(TOP_LEVEL, max_size=8)))
    decl = draw(st.sampled_from(["", "", '<?xml version="1.0" encoding="utf-8"?>\n']))
    return f"{decl}<{root}{attrs([('version', version)])}>{body}</{root}>".encode()


# --- mutations of the real rule fixtures --------------------------------------------------

INJECTIONS = [
    b'<!DOCTYPE scene [<!ENTITY x "lol">]>',
    b'<!DOCTYPE scene SYSTEM "http://198.51.100.7/evil.dtd">',
    b'<!ENTITY x SYSTEM "file:///etc/passwd">',
    b"&x;",
    b"&lt;",
    b"&#0;",
    b"&#x110000;",
    b'<xi:include xmlns:xi="http://www.w3.org/2001/XInclude" href="file:///etc/passwd" parse="text"/>',
    b'<include filename="../../../../etc/passwd"/>',
    b'<include filename="fuzz.xml"/>',
    b'<float name="thickness" value="1e999999"/>',
    b'<float name="thickness" value="nan"/>',
    b'<float name="conductivity" value="-inf"/>',
    b'<rgb name="reflectance" value="nan 1e400 -0"/>',
    b'<integer name="shape_index" value="' + b"9" * 5000 + b'"/>',
    b"<a>" * 70 + b"</a>" * 70,
    b"<![CDATA[<scene>]]>",
    b"<?pi data?>",
    b"\xef\xbb\xbf",
    b"\xff\xfe",
    b"\x00",
    b'<?xml version="1.0" encoding="utf-16"?>',
    b'<?xml version="1.0" encoding="bogus"?>',
    b'<transform name="to_world"><lookat origin="0 0 0" target="0 0 0"/></transform>',
    b'<transform name="to_world"><rotate value="0 0" angle="90"/><scale value="1 2"/></transform>',
    b'<shape type="ply"><string name="filename" value="meshes/tri.ply"/><ref id="nope"/></shape>',
    b"\n" * 3 + b" " * 5000,
]


@st.composite
def mutated_fixture(draw: st.DrawFn) -> bytes:
    """A real rule fixture with byte flips, truncation, deletions and hostile injections."""
    data = bytearray(draw(st.sampled_from(RULE_FIXTURES)).read_bytes())
    for _ in range(draw(st.integers(1, 4))):
        op = draw(st.sampled_from(["flip", "truncate", "inject", "inject", "delete", "repeat"]))
        at = draw(st.integers(0, len(data)))
        if op == "flip" and data:
            i = min(at, len(data) - 1)
            data[i] ^= 1 << draw(st.integers(0, 7))
        elif op == "truncate":
            del data[at:]
        elif op == "inject":
            snippet = draw(st.one_of(st.sampled_from(INJECTIONS), st.binary(max_size=16)))
            data[at:at] = snippet
        elif op == "delete":
            del data[at : at + draw(st.integers(1, 40))]
        else:
            data[at:at] = data[at : at + draw(st.integers(1, 200))] * draw(st.integers(1, 20))
    return bytes(data)


# --- the targets --------------------------------------------------------------------------


@pytest.fixture(scope="module")
def scene_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A scene folder with the lint fixtures' meshes and include fragment."""
    folder = tmp_path_factory.mktemp("fuzz") / "scene"
    make_meshes(folder)
    return folder


@functools.cache
def lint_run() -> RunSettings:
    """Default lint settings (the real ITU table and naming rules), built once.

    A function rather than a fixture: hypothesis prints fixtures in its failure reports.
    """
    return run_settings()


def _exercise(data: bytes, folder: Path, run: RunSettings, fix: bool) -> None:
    """Read ``data`` as a scene with the XML reader and the linter (bytes and file)."""
    path = folder / SCENE
    path.write_bytes(data)
    outcome("mitsuba_xml.read_mitsuba_xml", lambda: read_mitsuba_xml(path))
    outcome("mitsuba_xml.read_mitsuba_xml", lambda: read_mitsuba_xml(path, copy_external=True))
    outcome("lint.lint_bytes", lambda: lint_bytes(data, path, run))
    outcome("lint.lint_file", lambda: lint_file(path, run, fix=fix))


@given(data=scene_xml(), fix=st.booleans())
@budget(0.5)
def test_generated_scenes(data: bytes, fix: bool, scene_dir: Path) -> None:
    """Scene trees from a small grammar of real Mitsuba tags and attributes."""
    _exercise(data, scene_dir, lint_run(), fix)


@given(data=mutated_fixture(), fix=st.booleans())
@budget(0.5)
@example(data=b'<scene version="2.1.0"><shape type="ply"/></scene>', fix=False)
def test_mutated_fixtures(data: bytes, fix: bool, scene_dir: Path) -> None:
    """The rule fixtures of tests/lint with byte flips, truncation and hostile injections."""
    _exercise(data, scene_dir, lint_run(), fix)
