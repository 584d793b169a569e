"""Request counting, the cache, structured-output fallback and answer edge cases."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from scenekit.materials.checkers.base import CheckerConfig, CheckerError
from scenekit.materials.checkers.cache import AnswerCache
from scenekit.materials.checkers.openai_chat import OpenAIChecker
from scenekit.materials.checkers.prompt import PromptTemplates, load_prompts
from scenekit.materials.checkers.registry import create_checker
from scenekit.materials.checkers.review import apply_review, review_scene
from scenekit.materials.itu import load_itu_table
from scenekit.materials.rules import load_naming_rules
from scenekit.scene.model import Provenance, RadioMaterialSpec, Scene, SceneObject

from .test_checker_support import (
    ChatServer,
    Reply,
    Script,
    chat_server,
    classes_in,
    completion,
    error_body,
    fast_config,
    good_answer,
    good_script,
    make_scene,
)

__all__ = ["chat_server"]

F_HZ = 3.5e9
Server = Callable[[Script], ChatServer]
TABLE = load_itu_table()
RULES = load_naming_rules()

STEMS_12 = [
    "wall", "floor", "ceiling", "window", "door", "table", "chair", "cabinet",
    "glazing_panel", "fenster_links", "obj", "column",
]  # fmt: skip


def big_scene(n: int = 2000) -> Scene:
    """``n`` objects in the 12 name classes of STEMS_12 (``wall_0000`` ...)."""
    objects = []
    for i in range(n):
        stem = STEMS_12[i % len(STEMS_12)]
        objects.append(
            SceneObject(
                name=f"{stem}_{i:04d}",
                mesh=f"meshes/{stem}_{i:04d}.ply",
                material=RadioMaterialSpec(itu_type="concrete", thickness_m=0.1),
                provenance=Provenance(decided_by="default"),
            )
        )
    return Scene(objects=tuple(objects))


def quad(name: str) -> tuple[np.ndarray, np.ndarray]:
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=np.float32)
    return v, np.array([[0, 1, 2], [0, 2, 3]], dtype=np.int64)


def answer_all(body: dict[str, Any], index: int) -> Reply:
    items = [
        {"class_id": cid, "material": "wood", "thickness_m": 0.04, "category": "other",
         "confidence": 0.9, "reason": f"class {d['stem']}"}
        for cid, d in classes_in(body).items()
    ]  # fmt: skip
    return Reply(body=completion(json.dumps({"classes": items})))


def review(checker: Any, scene: Scene, **kw: Any) -> Any:
    return review_scene(scene, checker, table=TABLE, rules=RULES, frequency_hz=F_HZ, **kw)


def test_2000_objects_in_12_classes_need_at_most_2_requests(
    chat_server: Server, tmp_path: Path
) -> None:
    server = chat_server(answer_all)
    scene = big_scene()
    checker = OpenAIChecker(fast_config(server.url))
    result = review(checker, scene, load_mesh=quad, cache=AnswerCache(tmp_path / "cache"))
    assert len(server.requests) <= 2
    assert result.batches == len(server.requests) == 1
    assert len(result.classes) == 12 and {c.cls.count for c in result.classes} == {
        2000 // 12,
        2000 // 12 + 1,
    }
    assert result.problems == []
    new = apply_review(scene, result)
    assert all(o.material is not None and o.material.itu_type == "wood" for o in new.objects)
    assert sum(c.changed for c in result.classes) == 2000
    # a re-run is answered from the cache: no request at all, the same proposals
    again = review(
        OpenAIChecker(fast_config(server.url)),
        scene,
        load_mesh=quad,
        cache=AnswerCache(tmp_path / "cache"),
    )
    assert len(server.requests) == 1 and again.batches == 0 and again.cache_hits == 12
    assert [c.proposal for c in again.classes] == [c.proposal for c in result.classes]
    assert all(c.cached for c in again.classes)


def test_cache_key_covers_model_and_prompt_version(chat_server: Server, tmp_path: Path) -> None:
    server = chat_server(good_script)
    cache = AnswerCache(tmp_path / "cache")
    scene = make_scene()
    review(OpenAIChecker(fast_config(server.url)), scene, cache=cache)
    assert len(server.requests) == 2
    review(OpenAIChecker(fast_config(server.url)), scene, cache=cache)
    assert len(server.requests) == 2
    review(OpenAIChecker(fast_config(server.url, model="other-model")), scene, cache=cache)
    assert len(server.requests) == 4
    other = chat_server(good_script)  # the same model name on another server: asked again
    review(OpenAIChecker(fast_config(other.url)), scene, cache=cache)
    assert len(other.requests) == 2
    p = load_prompts()
    bumped = PromptTemplates(version="material-check-3", system=p.system, user=p.user)
    review(OpenAIChecker(fast_config(server.url)), scene, cache=cache, prompts=bumped)
    assert len(server.requests) == 6
    # failures are never cached
    bad = chat_server(lambda body, i: Reply(status=500, body=error_body("down")))
    review(OpenAIChecker(fast_config(bad.url, model="m3", retries=0)), scene, cache=cache)
    review(OpenAIChecker(fast_config(bad.url, model="m3", retries=0)), scene, cache=cache)
    assert len(bad.requests) == 4


def test_falls_back_when_json_schema_is_refused(chat_server: Server) -> None:
    def script(body: dict[str, Any], index: int) -> Reply:
        fmt = body.get("response_format", {}).get("type")
        if fmt in ("json_schema", "json_object"):
            return Reply(
                status=400,
                body=error_body(f"response_format {fmt} is not supported", "invalid_request_error"),
            )
        return Reply(body=completion("```json\n" + good_answer(body) + "\n```"))

    server = chat_server(script)
    checker = OpenAIChecker(fast_config(server.url))
    result = review(checker, make_scene())
    assert result.problems == []
    kinds = [b.get("response_format", {}).get("type") for b in server.requests]
    assert kinds == ["json_schema", "json_object", None, None]  # remembered for the 2nd batch
    assert {c.cls.stem: c.status for c in result.classes}["obj"] == "proposed"


def test_explicit_json_object_mode(chat_server: Server) -> None:
    server = chat_server(good_script)
    review(OpenAIChecker(fast_config(server.url, structured="json_object")), make_scene())
    assert server.requests[0]["response_format"] == {"type": "json_object"}


@pytest.mark.parametrize(
    ("content", "finish", "kind", "message"),
    [
        ('{"classes": [', "length", "truncated", "answer was cut off (finish_reason: length)"),
        ("Sure! Here is the JSON: {}", "stop", "invalid-json", "answer is not valid JSON"),
        ('{"classes": [], "note": "x"}', "stop", "schema", "note: Extra inputs are not permitted"),
        (
            '{"classes": [{"class_id": "c4"}]}',
            "stop",
            "schema",
            "classes.0.material: Field required",
        ),
        ('{"classes": [], "classes": []}', "stop", "invalid-json", "duplicate key 'classes'"),
    ],
)
def test_bad_answers_change_nothing(
    chat_server: Server, content: str, finish: str, kind: str, message: str
) -> None:
    server = chat_server(lambda body, i: Reply(body=completion(content, finish_reason=finish)))
    scene = make_scene()
    result = review(OpenAIChecker(fast_config(server.url)), scene)
    assert [p.kind for p in result.problems] == [kind, kind]
    assert message in result.problems[0].message
    assert apply_review(scene, result) == scene


def test_thickness_and_confidence_bounds(chat_server: Server) -> None:
    def script(body: dict[str, Any], index: int) -> Reply:
        items = [{"class_id": c, "material": "wood", "thickness_m": 12.0, "category": "other",
                  "confidence": 0.9, "reason": "x"} for c in classes_in(body)]  # fmt: skip
        return Reply(body=completion(json.dumps({"classes": items})))

    server = chat_server(script)
    scene = make_scene()
    result = review(OpenAIChecker(fast_config(server.url)), scene)
    assert [p.kind for p in result.problems] == ["bad-value", "bad-value"]
    assert "thickness 12 m is outside 0.001..5 m" in result.problems[0].message
    assert apply_review(scene, result) == scene


def test_low_confidence_is_shown_not_applied(chat_server: Server) -> None:
    server = chat_server(good_script)
    scene = make_scene()
    result = review(OpenAIChecker(fast_config(server.url)), scene, min_confidence=0.85)
    status = {c.cls.stem: c.status for c in result.classes}
    assert status["obj"] == "low-confidence"  # 0.8 < 0.85
    new = apply_review(scene, result)
    assert new.object("obj_17") == scene.object("obj_17")


def test_api_key_is_sent_from_the_named_variable(
    chat_server: Server, monkeypatch: pytest.MonkeyPatch
) -> None:
    from scenekit.materials.checkers.keys import granted

    server = chat_server(good_script)
    monkeypatch.setenv("MY_LLM_KEY", "sk-test-123")
    with granted("MY_LLM_KEY", server.url):  # as `--api-key-env MY_LLM_KEY` does
        checker = OpenAIChecker(fast_config(server.url, api_key_env="MY_LLM_KEY"))
    review(checker, make_scene())
    assert server.headers[0]["Authorization"] == "Bearer sk-test-123"
    monkeypatch.delenv("MY_LLM_KEY")
    with granted("MY_LLM_KEY", server.url), pytest.raises(Exception, match="MY_LLM_KEY"):
        OpenAIChecker(fast_config(server.url, api_key_env="MY_LLM_KEY"))


def test_connection_refused_is_a_reported_failure() -> None:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]  # closed again before use: nothing listens there
    checker = OpenAIChecker(fast_config(f"http://127.0.0.1:{port}/v1", retries=1))
    scene = make_scene()
    result = review(checker, scene)
    assert [p.kind for p in result.problems] == ["connection", "connection"]
    assert apply_review(scene, result) == scene


def test_none_checker_sends_nothing() -> None:
    checker = create_checker(CheckerConfig(name="none"))
    scene = make_scene()
    result = review(checker, scene)
    assert result.batches == 0 and result.problems == []
    assert {c.status for c in result.classes} == {"not-asked"}
    assert apply_review(scene, result) == scene


def test_retry_gives_up_within_total_budget(chat_server: Server) -> None:
    server = chat_server(
        lambda body, i: Reply(status=503, body=error_body("busy"), headers={"Retry-After": "0.2"})
    )
    checker = OpenAIChecker(fast_config(server.url, retries=10, max_total_s=0.5))
    with pytest.raises(CheckerError) as err:
        checker.ask(review_request())
    assert err.value.kind == "http" and "exceed the time budget of 0.5 s" in err.value.message
    assert 2 <= len(server.requests) <= 3


def review_request() -> Any:
    from scenekit.materials.checkers.classes import build_classes
    from scenekit.materials.checkers.prompt import build_request

    return build_request(load_prompts(), build_classes(make_scene())[:2], TABLE, RULES, F_HZ)


def test_redirects_are_not_followed(chat_server: Server) -> None:
    target = chat_server(good_script)
    server = chat_server(
        lambda body, i: Reply(
            status=307,
            body=error_body("moved"),
            headers={"Location": target.url + "/chat/completions"},
        )
    )
    scene = make_scene()
    result = review(OpenAIChecker(fast_config(server.url)), scene)
    assert [p.kind for p in result.problems] == ["http", "http"]
    assert result.problems[0].message == "HTTP 307: moved"
    assert target.requests == []


def test_cli_rerun_costs_no_requests_and_updates_in_place(
    chat_server: Server, tmp_path: Path
) -> None:
    from typer.testing import CliRunner

    from scenekit.cli.main import app
    from scenekit.scene.scenedir import read_scene_dir, write_scene_dir

    from .test_checker_support import SCENE_OBJECTS

    scene = tmp_path / "scene"
    write_scene_dir(make_scene(), {o.name: m for o, m in SCENE_OBJECTS}, scene)
    server = chat_server(good_script)
    args = ["materials", "check", str(scene), "-c", "openai", "--base-url", server.url,
            "-m", "test-model", "--cache-dir", str(tmp_path / "cache")]  # fmt: skip
    first = CliRunner().invoke(app, [*args, "--report", str(tmp_path / "r.json")])
    assert first.exit_code == 0, first.stderr
    assert "2 requests, 0 cached classes" in first.stderr
    assert json.loads((tmp_path / "r.json").read_text())["requests"] == 2
    assert read_scene_dir(scene) == make_scene().model_copy(
        update={"generator": read_scene_dir(scene).generator}
    )
    second = CliRunner().invoke(app, [*args, "--apply", "-o", str(scene)])
    assert second.exit_code == 0, second.stderr
    assert "0 requests, 5 cached classes" in second.stderr
    assert len(server.requests) == 2
    after = read_scene_dir(scene)
    assert after.object("obj_17").material == RadioMaterialSpec(
        itu_type="chipboard", thickness_m=0.02
    )
    assert after.object("Wall.001") == make_scene().object("Wall.001")
