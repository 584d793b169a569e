"""The lint's short cuts give the answers of the long way round (docs/lint.md, "Speed").

Each fast path (the plain-scene structure pass, the DTD markup check, the literal prefilter
of SK301, PLY header layouts, folder listings for mesh files) is compared with the general
code it stands in for, on the rule fixtures and on generated inputs.
"""

from __future__ import annotations

import functools
import os
import re
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from lxml import etree

from scenekit.lint import literals, meshfiles, rules_naming
from scenekit.lint.context import Context, Doc, Settings, build_structure
from scenekit.lint.engine import clear_caches, lint_file
from scenekit.lint.locator import Locator
from scenekit.lint.parse import parse_findings, too_deep
from scenekit.lint.runconfig import CliOverrides
from scenekit.materials.rules import load_naming_rules, name_keys
from scenekit.scene import ply
from scenekit.scene.mitsuba_xml import MITSUBA_ATTRIBUTES, known_markup, object_name
from scenekit.scene.xmlsafe import make_parser

from ..fuzz.test_fuzz_xml import scene_xml
from .helpers import QUAD, RULE_FIXTURES, make_meshes, run_settings, write_ply

# -- the structure of a plain scene ---------------------------------------------------------


def _structure(path: Path, data: bytes, plain: bool | None) -> tuple[object, ...]:
    """What build_structure finds, as comparable data (``plain=False`` forces the general
    pass; None lets the scene decide)."""
    root, _ = parse_findings(data, path)
    assert root is not None
    ctx = Context(path=path, data=data, root=root, locator=Locator(data), settings=Settings())
    if plain is False:
        ctx.docs[0].__dict__["known_markup"] = False
    build_structure(ctx)
    index = {e: i for i, e in enumerate(root.iter(etree.Element))}

    def at(e: etree._Element | None) -> int | None:
        return None if e is None else index[e]

    return (
        {k: [at(e) for e in v] for k, v in ctx.ids.items()},
        [
            (
                at(s.elem),
                s.id,
                s.type,
                at(s.material.elem) if s.material else None,
                at(s.material_elem),
                s.dangling,
            )
            for s in ctx.shapes
        ],
        [(at(m.elem), m.id, m.type, m.top_level, m.itu_type) for m in ctx.materials],
        sorted(ctx.referenced),
        [at(e) for e in ctx.refs],
        [at(e) for e in ctx.bare_refs],
        ctx.defaults,
    )


def _parses_as_scene(path: Path) -> bool:
    root, _ = parse_findings(path.read_bytes(), path)
    return root is not None and root.tag == "scene" and not too_deep(root)


@pytest.mark.parametrize(
    "fixture", [p for p in RULE_FIXTURES if _parses_as_scene(p)], ids=lambda p: p.stem
)
def test_plain_structure_matches_the_general_pass(fixture: Path) -> None:
    data = fixture.read_bytes()
    assert _structure(fixture, data, None) == _structure(fixture, data, False)


@given(data=scene_xml())
@settings(max_examples=150, deadline=None)
def test_plain_structure_matches_on_generated_scenes(data: bytes) -> None:
    path = Path("generated.xml")
    root, _ = parse_findings(data, path)
    if root is None or root.tag != "scene" or too_deep(root):
        return
    assert _structure(path, data, None) == _structure(path, data, False)


# -- markup Mitsuba knows: one DTD validation ----------------------------------------------


def _known_by_hand(root: etree._Element) -> bool:
    for elem in root.iter(etree.Element):
        allowed = MITSUBA_ATTRIBUTES.get(elem.tag)  # type: ignore[arg-type]
        if allowed is None or not allowed.issuperset(elem.keys()) or elem.nsmap:
            return False
    return True


@given(data=scene_xml())
@settings(max_examples=200, deadline=None)
def test_known_markup_never_says_yes_wrongly(data: bytes) -> None:
    try:
        root = etree.fromstring(data, make_parser())
    except etree.XMLSyntaxError:
        return
    doc = Doc(Path("x.xml"), data, root, Locator(data))
    if doc.known_markup:
        assert _known_by_hand(root)


@pytest.mark.parametrize(
    "xml, known",
    [
        ('<scene version="2.1.0"><shape type="ply" id="a"/></scene>', True),
        ('<scene version="2.1.0"><foo/></scene>', False),
        ('<scene version="2.1.0"><shape bogus="1"/></scene>', False),
        ('<scene version="2.1.0"><string id="x" name="a" value="b"/></scene>', False),
        ('<scene version="2.1.0"><shape xml:id="x"/></scene>', False),
        ('<scene xmlns="urn:x" version="2.1.0"/>', False),
        ('<scene xmlns:a="urn:x" version="2.1.0"><a:shape/></scene>', False),
    ],
)
def test_known_markup_cases(xml: str, known: bool) -> None:
    assert known_markup(etree.fromstring(xml.encode(), make_parser())) is known


# -- SK301: literals a pattern needs ---------------------------------------------------------


@functools.cache
def _default_patterns() -> list[str]:
    return sorted({p for r in load_naming_rules() for p in r.patterns})


@given(
    words=st.lists(
        st.one_of(
            st.sampled_from(["window", "door", "glas", "tor", "itu_", "frame", "tuer", "pane"]),
            st.text("abcdefghijklmnopqrstuvwxyz_0123456789", max_size=6),
        ),
        max_size=5,
    )
)
@settings(max_examples=300, deadline=None)
def test_required_literals_are_in_every_match(words: list[str]) -> None:
    text = "_".join(words)
    for pattern in _default_patterns():
        if re.search(pattern, text, re.IGNORECASE):
            needed = literals.required(pattern)
            assert needed is None or any(s in text for s in needed), pattern


@pytest.mark.parametrize(
    "pattern, needed",
    [
        ("(?<![a-z])itu_brick(?![a-z])", {"itu_brick"}),
        ("t(?:ü|ue)r(?:e|en)?(?!k)", {"tür", "tuer"}),
        ("(?:window|fenster).*frames?", {"window", "fenster"}),
        (r"\d+", None),
        ("a|b*", None),
        ("\u212a", None),  # the Kelvin sign matches "k": it cannot stand for itself
    ],
)
def test_required_literals(pattern: str, needed: set[str] | None) -> None:
    found = literals.required(pattern)
    assert (set(found) if found is not None else None) == needed


NAMES = st.lists(
    st.sampled_from(
        [
            "Window",
            "door",
            "Tür",
            "glass",
            "Glas",
            "itu_brick",
            "itu-metal",
            "frame",
            "门",
            "HVACUnit",
            "pane",
            "Storage",
            "tor",
            "K",
            "\u212a",
            "mesh-",
            "12",
            "_",
            ".",
            " ",
        ]
    ),
    min_size=1,
    max_size=5,
).map("".join)


@given(
    names=st.lists(NAMES, min_size=1, max_size=8),
    material=st.sampled_from(["concrete", "glass", "metal", "wood", "brick", "marble"]),
)
@settings(max_examples=200, deadline=None)
def test_naming_prefilter_keeps_every_name_a_pattern_matches(
    names: list[str], material: str
) -> None:
    rules = load_naming_rules()
    refusing = rules_naming._refusing(rules, material)
    passed = rules_naming._filtered(refusing, names)
    for name, ok in zip(names, passed, strict=True):
        short, full = name_keys(object_name(name))
        hit = any(re.search(p, k, re.IGNORECASE) for p in refusing.every for k in {short, full})
        if hit:
            assert ok and rules_naming._may_flag_name(refusing, object_name(name)), name


# -- PLY header layouts ----------------------------------------------------------------------

HEADER_LINES = st.sampled_from(
    [
        b"element vertex 3\n",
        b"element face 007\n",
        b"element face -1\n",
        b"element edge 2\n",
        b"element  face 2\n",
        b"element\tface 2\n",
        b"property float x\n",
        b"property float y\n",
        b"property list uchar int vertex_indices\n",
        b"property bogus z\n",
        b"comment 12\n",
        b"format ascii 1.0\n",
        b"format binary_big_endian 1.0\n",
        b"\r\n",
        b"obj_info a 1\n",
        b"element vertex 99999999999999999999\n",
    ]
)


@given(lines=st.lists(HEADER_LINES, max_size=9))
@settings(max_examples=400, deadline=None)
def test_header_layouts_read_like_the_parser(lines: list[bytes]) -> None:
    data = b"ply\nformat binary_little_endian 1.0\n" + b"".join(lines) + b"end_header\n"
    head = data[: data.find(b"end_header")]
    try:
        slow = ply._parse_header(head, len(data))
        want: object = (slow.format, [(e.name, e.count, e.props) for e in slow.elements])
        vert, face = slow.element("vertex"), slow.element("face")
        counts: object = (vert.count if vert else 0, face.count if face else 0)
    except ply.PlyError as exc:
        want = counts = str(exc)
    try:
        fast = ply.read_header(data)
        got: object = (fast.format, [(e.name, e.count, e.props) for e in fast.elements])
    except ply.PlyError as exc:
        got = str(exc)
    try:
        got_counts: object = ply.element_counts(data)
    except ply.PlyError as exc:
        got_counts = str(exc)
    assert (got, got_counts) == (want, counts)


def test_read_head_reads_past_the_first_chunk(tmp_path: Path) -> None:
    path = tmp_path / "long.ply"
    write_ply(path, QUAD, [[0, 1, 2]])
    data = path.read_bytes()
    long = data.replace(b"ply\n", b"ply\n" + b"comment " + b"x" * 5000 + b"\n", 1)
    path.write_bytes(long)
    assert ply.read_head(str(path)) == long[: ply.MAX_HEADER]
    assert ply.element_counts(ply.read_head(str(path))) == (4, 1)


# -- mesh files: folder listings -------------------------------------------------------------


def test_folder_listings_give_the_findings_of_one_stat_each(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    scene = tmp_path / "scene"
    make_meshes(scene)
    meshes = scene / "meshes"
    for i in range(12):
        write_ply(meshes / f"n{i}.ply", QUAD, [[0, 1, 2]])
    (meshes / "link_in.ply").symlink_to("tri.ply")
    (meshes / "link_out.ply").symlink_to(tmp_path / "outside.ply")
    (meshes / "broken.ply").symlink_to("nowhere.ply")
    os.mkfifo(meshes / "fifo.ply")
    (meshes / "dir.ply").mkdir()
    write_ply(tmp_path / "outside.ply", QUAD, [[0, 1, 2]])
    names = [f"n{i}.ply" for i in range(12)] + [
        "tri.ply",
        "link_in.ply",
        "link_out.ply",
        "broken.ply",
        "fifo.ply",
        "dir.ply",
        "missing.ply",
        "TRI.ply",
        "empty.ply",
        "garbage.ply",
        "n1.ply",
    ]
    shapes = "".join(
        f'<shape type="ply" id="mesh-s{i}"><string name="filename" value="meshes/{n}"/>'
        '<ref id="c" name="bsdf"/></shape>'
        for i, n in enumerate(names)
    )
    path = scene / "scene.xml"
    path.write_text(
        '<scene version="2.1.0"><bsdf type="itu-radio-material" id="c">'
        f'<string name="type" value="concrete"/></bsdf>{shapes}</scene>'
    )
    run = run_settings(CliOverrides(check_mesh_data=False))

    def findings() -> list[tuple[str, int, str]]:
        clear_caches()
        result = lint_file(path, run)
        assert result is not None
        return [(f.code, f.offset, f.message) for f in result.findings]

    listed = findings()
    monkeypatch.setattr(meshfiles, "LIST_AFTER", 10**9)
    assert listed == findings()
    assert {code for code, _, _ in listed} >= {"SK401", "SK402", "SK405", "SK406"}
