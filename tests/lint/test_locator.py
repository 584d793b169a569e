"""The raw-byte start-tag locator: exact lines, columns and spans, aligned with lxml."""

from __future__ import annotations

from lxml import etree

from scenekit.lint.locator import Locator
from scenekit.scene.xmlsafe import make_parser


def test_tags_align_with_lxml_and_spans_are_exact() -> None:
    data = (
        b'<?xml version="1.0"?>\n<!-- <fake attr="x"> -->\n<scene version="2.1.0">\n'
        b'  <bsdf type="a" id=\'q>"\'\n        name="n"><![CDATA[<nope/>]]>\n'
        b'    <float name="t" value="0"/>\n  </bsdf><shape/>\n</scene>\n'
    )
    root = etree.fromstring(data, make_parser())
    loc = Locator(data)
    elems = list(root.iter(etree.Element))
    assert [e.tag for e in elems] == ["scene", "bsdf", "float", "shape"]
    assert len(loc.tags) == len(elems)
    bsdf = loc.tags[1]
    assert data[bsdf.start : bsdf.end].startswith(b"<bsdf") and data[
        bsdf.start : bsdf.end
    ].endswith(b"</bsdf>")
    assert loc.position(bsdf.start).line == 4  # lxml's sourceline says 5 (where the tag ends)
    assert elems[1].sourceline == 5
    span = loc.attr_span(bsdf, "id")
    assert span is not None and data[span[0] : span[1]] == b'q>"'
    float_value = loc.attr_span(loc.tags[2], "value")
    assert float_value is not None and loc.position(float_value[0]).column == 28
    assert loc.tags[3].depth == 1 and loc.tags[2].depth == 2
    assert loc.comments[0].text == ' <fake attr="x"> ' and loc.comments[0].next_tag == 0


def test_lines_past_65535_are_exact() -> None:
    """lxml 6.2 reports sourceline + 1 from line 65535 on; the locator does not."""
    lines = (
        ['<scene version="2.1.0">'] + ["<!-- pad -->"] * 70_000 + ['<shape id="x"/>', "</scene>"]
    )
    data = "\n".join(lines).encode()
    loc = Locator(data)
    assert loc.position(loc.tags[1].start).line == 70_002


def test_columns_count_characters() -> None:
    data = '<scene version="2.1.0"><!-- ü --><bsdf id="é" type="ä"/></scene>'.encode()
    loc = Locator(data)
    span = loc.attr_span(loc.tags[1], "type")
    assert span is not None
    assert loc.position(span[0]).column == len(data[: span[0]].decode()) + 1 < span[0] + 1
