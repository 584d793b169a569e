"""A start-tag locator on the raw bytes: exact positions and spans for every element.

lxml gives ``sourceline`` only (the line where a start tag *ends*, off by one past line
65534) and nothing for attributes. One linear regex scan of the bytes instead records,
in document order, each start tag's byte span, its element's full span (up to the end
of its closing tag), its nesting depth, and each comment's span and text. The caller
zips the start tags with ``root.iter()`` elements, which come in the same order.

The scan assumes a document lxml already accepted (well-formed, no DOCTYPE).
"""

from __future__ import annotations

import bisect
import re
from dataclasses import dataclass

from scenekit.lint.findings import Position

_TOKEN = re.compile(
    rb"<!--(?P<comment>.*?)-->"
    rb"|<\?.*?\?>"
    rb"|<!\[CDATA\[.*?\]\]>"
    rb"|<!(?P<decl>[A-Za-z])[^>\[]*(?:\[.*?\])?\s*>"
    rb"|</(?P<end>[^\s>]+)\s*>"
    rb"|<(?P<start>[^\s/>!?]+)(?P<attrs>(?:\s+[^\s=/>]+\s*=\s*(?:\"[^\"]*\"|'[^']*'))*)\s*(?P<close>/?)>",
    re.S,
)
_DIRECTIVE_HINT = re.compile(rb"<!--\s*scenekit", re.I)
_ATTR = re.compile(rb"([^\s=/>]+)\s*=\s*(?:\"([^\"]*)\"|'([^']*)')")


@dataclass(slots=True)
class Tag:
    """One start tag: ``[start, tag_end)`` is the tag, ``[start, end)`` the whole element."""

    start: int
    tag_end: int
    end: int
    depth: int
    attrs_start: int
    attrs_end: int


@dataclass(frozen=True)
class Comment:
    """One comment: ``[start, end)`` spans ``<!-- ... -->``; ``text`` is what is inside."""

    start: int
    end: int
    text: str
    depth: int
    own_line: bool
    next_tag: int | None  # index of the next sibling element's Tag, if any
    line_tag: int | None  # index of the first element starting on the comment's line


class Locator:
    """Byte offsets to lines and columns, plus the start tags and comments of a document."""

    def __init__(self, data: bytes) -> None:
        self.data = data
        self._ascii = data.isascii()  # then a column is a byte count: no slice per finding
        self._starts: list[int] | None = None
        self._tags: list[Tag] | None = None
        self._comments: list[Comment] = []

    # The scan is lazy: a clean scene without suppression comments never needs positions,
    # and scanning costs about 3x the parse.

    @property
    def _line_starts(self) -> list[int]:
        if self._starts is None:
            self._starts = [0]
            self._starts.extend(m.end() for m in re.finditer(rb"\n", self.data))
        return self._starts

    @property
    def tags(self) -> list[Tag]:
        """Every start tag, in document order (``root.iter()`` order)."""
        if self._tags is None:
            self._tags = []
            self._scan()
        return self._tags

    @property
    def comments(self) -> list[Comment]:
        """Every comment, in document order."""
        if self._tags is None:
            _ = self.tags
        return self._comments

    def has_directives(self) -> bool:
        """Whether any comment may be a ``scenekit:`` directive (cheap: no scan; the few
        comments a scene has are looked at one by one, many at once with one regex)."""
        data = self.data
        at = data.find(b"<!--")
        for _ in range(64):
            if at < 0:
                return False
            if _DIRECTIVE_HINT.match(data, at):
                return True
            at = data.find(b"<!--", at + 4)
        return _DIRECTIVE_HINT.search(data, at) is not None

    def _scan(self) -> None:
        data = self.data
        assert self._tags is not None
        tags = self._tags
        append = tags.append
        stack: list[int] = []
        pending: list[tuple[int, int]] = []  # (comment index, depth) awaiting a sibling
        next_tag: dict[int, int] = {}
        raw: list[tuple[int, int, str, int, bool]] = []
        for m in _TOKEN.finditer(data):
            name = m.group("start")
            if name is not None:
                depth = len(stack)
                idx = len(tags)
                end = m.end()
                append(Tag(m.start(), end, end, depth, m.start("attrs"), m.end("attrs")))
                if pending:
                    keep = []
                    for ci, d in pending:
                        if d == depth:
                            next_tag[ci] = idx
                        else:
                            keep.append((ci, d))
                    pending = keep
                if not m.group("close"):
                    stack.append(idx)
            elif m.group("end") is not None:
                if stack:
                    tags[stack.pop()].end = m.end()
                if pending:
                    depth = len(stack)
                    pending = [p for p in pending if p[1] <= depth]
            elif m.group("comment") is not None:
                text = m.group("comment").decode("utf-8", "replace")
                start = m.start()
                line_start = self._line_starts[self.line_of(start) - 1]
                own_line = data[line_start:start].strip() == b""
                pending.append((len(raw), len(stack)))
                raw.append((start, m.end(), text, len(stack), own_line))
        starts = [t.start for t in tags]
        for ci, (start, end, text, depth, own_line) in enumerate(raw):
            line_tag = None
            if not own_line:
                line_start = self._line_starts[self.line_of(start) - 1]
                first = bisect.bisect_left(starts, line_start)
                if first < len(tags) and tags[first].start < start:
                    line_tag = first
            self._comments.append(
                Comment(start, end, text, depth, own_line, next_tag.get(ci), line_tag)
            )

    # -- positions -------------------------------------------------------------------

    def line_of(self, offset: int) -> int:
        """1-based line of a byte offset."""
        return bisect.bisect_right(self._line_starts, offset)

    def position(self, offset: int) -> Position:
        """1-based line and character column of a byte offset."""
        line = self.line_of(offset)
        start = self._line_starts[line - 1]
        if self._ascii:
            return Position(line, offset - start + 1)
        prefix = self.data[start:offset]
        col = len(prefix) if prefix.isascii() else len(prefix.decode("utf-8", "replace"))
        return Position(line, col + 1)

    def line_span(self, line: int) -> tuple[int, int]:
        """Byte span of a 1-based line, including its newline."""
        start = self._line_starts[line - 1]
        end = self._line_starts[line] if line < len(self._line_starts) else len(self.data)
        return start, end

    def attr_span(self, tag: Tag, name: str) -> tuple[int, int] | None:
        """Byte span of attribute ``name``'s value (inside the quotes), if present."""
        chunk = self.data[tag.attrs_start : tag.attrs_end]
        key = name.encode()
        for m in _ATTR.finditer(chunk):
            if m.group(1) == key:
                g = 2 if m.group(2) is not None else 3
                return tag.attrs_start + m.start(g), tag.attrs_start + m.end(g)
        return None
