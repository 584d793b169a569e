"""Fuzz the material checker's answer parser (``materials.checkers.answer.parse_answer``).

The answer is untrusted model output: every text must end in validated proposals or one
:class:`~scenekit.materials.checkers.answer.AnswerRejected` with a one-line reason (what the
review reports), never another exception.
"""

from __future__ import annotations

import json
from typing import Any

from hypothesis import example, given
from hypothesis import strategies as st

from scenekit.materials.checkers.answer import AnswerRejected, parse_answer
from scenekit.materials.checkers.classes import NameClass
from scenekit.materials.itu import load_itu_table
from scenekit.materials.rules import CATEGORIES

from .support import budget, outcome

TABLE = load_itu_table()
F_HZ = 28e9
CLASSES = [
    NameClass(
        id=f"c{i}",
        stem=stem,
        members=(stem,),
        materials=(("none", 1),),
        decided_by=("default",),
        categories=("unknown",),
        geometry=None,
    )
    for i, stem in enumerate(["wall", "window", "desk"], 1)
]


def mostly(
    valid: st.SearchStrategy[Any], hostile: st.SearchStrategy[Any]
) -> st.SearchStrategy[Any]:
    """A valid value 7 times in 8, else a hostile one."""
    return st.integers(0, 7).flatmap(lambda i: hostile if i == 3 else valid)


HOSTILE: st.SearchStrategy[Any] = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(2**70), 2**70),
    st.sampled_from([10**400, -(10**400), 2**1023 * 2, "", "<script>", "c1\n", "\u202e1c"]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=30),
    st.lists(st.integers(), max_size=3),
    st.dictionaries(st.text(max_size=5), st.integers(), max_size=2),
)
ITEM = st.fixed_dictionaries(
    {
        "class_id": mostly(st.sampled_from(["c1", "c2", "c3"]), HOSTILE),
        "material": mostly(st.sampled_from(sorted(TABLE.names())), HOSTILE),
        "thickness_m": mostly(st.floats(0.001, 5.0), HOSTILE),
        "category": mostly(st.sampled_from(sorted(CATEGORIES)), HOSTILE),
        "confidence": mostly(st.floats(0.0, 1.0), HOSTILE),
        "reason": mostly(st.text(max_size=60), st.one_of(HOSTILE, st.just("x" * 5000))),
    },
    optional={"extra": HOSTILE},
)


@st.composite
def answer_text(draw: st.DrawFn) -> str:
    """A JSON answer (mostly schema-shaped), maybe fenced, maybe flipped or cut."""
    items = draw(st.lists(ITEM, max_size=4))
    doc: Any = {"classes": items}
    if draw(st.integers(0, 9)) == 0:
        doc = draw(st.one_of(HOSTILE, st.just(items), st.just({"classes": items, "x": 1})))
    try:
        text = json.dumps(doc, ensure_ascii=draw(st.booleans()))
    except ValueError:  # an int too long for str(): send it as digits anyway
        text = '{"classes": [{"thickness_m": ' + "9" * 5000 + "}]}"
    fence = draw(st.sampled_from(["", "", "", "```json\n{}\n```", "```\n{}\n```", "Sure! {}"]))
    if fence:
        text = fence.replace("{}", text)
    if draw(st.integers(0, 5)) == 0:
        cut = draw(st.integers(0, len(text)))
        text = text[:cut] + draw(st.sampled_from(["", "}", "]", '"', "NaN", "\x00"])) + text[cut:]
    return text


NESTED = "[" * 100_000 + "]" * 100_000


@given(text=answer_text())
@budget(0.8)
@example(text=NESTED)
@example(text='{"classes": [' * 50_000)
@example(
    text='{"classes": [{"class_id": "c1", "material": "concrete", "thickness_m": 1e400, '
    '"category": "wall", "confidence": 1, "reason": ""}]}'
)
@example(
    text='{"classes": [{"class_id": "c1", "material": "concrete", "thickness_m": '
    + str(10**400)
    + ', "category": "wall", "confidence": 1, "reason": ""}]}'
)
@example(
    text='{"classes": [{"class_id": "c1", "material": "concrete", "thickness_m": 0.2, '
    '"category": "wall", "confidence": ' + str(10**400) + ', "reason": ""}]}'
)
def test_answer(text: str) -> None:
    """Generated answers against a batch of three classes at 28 GHz."""
    outcome(
        "checker.parse_answer", lambda: parse_answer(text, CLASSES, TABLE, F_HZ), (AnswerRejected,)
    )


@given(text=st.text(max_size=300))
@budget(0.2)
def test_answer_any_text(text: str) -> None:
    """Any text at all."""
    outcome(
        "checker.parse_answer", lambda: parse_answer(text, CLASSES, TABLE, F_HZ), (AnswerRejected,)
    )
