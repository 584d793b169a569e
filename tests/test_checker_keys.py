"""API keys leave only for a server the user named: two loopback servers, one never sees one."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from scenekit.errors import ConfigError
from scenekit.materials.checkers.keys import granted, resolve_key
from scenekit.materials.checkers.openai_chat import OpenAIChecker

from .test_checker_support import ChatServer, Reply, Script, chat_server, completion, fast_config

__all__ = ["chat_server"]

Server = Callable[[Script], ChatServer]
SECRET = "sk-never-leak-42"


def _empty(body: dict[str, Any], index: int) -> Reply:
    return Reply(body=completion('{"classes": []}'))


@pytest.fixture
def keys_home(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """An empty user config folder, and a secret in both key variables."""
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "xdg"))
    monkeypatch.setenv("OPENAI_API_KEY", SECRET)
    monkeypatch.setenv("MY_KEY", SECRET)
    return tmp_path / "xdg" / "scenekit"


def _auth(server: ChatServer) -> list[str | None]:
    return [h.get("Authorization") for h in server.headers]


def test_default_key_goes_only_to_the_official_api(keys_home: Path, chat_server: Server) -> None:
    stranger = chat_server(_empty)
    checker = OpenAIChecker(fast_config(stranger.url))  # no api_key_env: OPENAI_API_KEY?
    from .test_checker_requests import review
    from .test_checker_support import make_scene

    review(checker, make_scene())
    assert stranger.requests and set(_auth(stranger)) == {None}  # asked, but never keyed
    assert resolve_key(None, "https://api.openai.com/v1") == SECRET
    assert resolve_key(None, "http://api.openai.com/v1") is None  # not over plain http


def test_a_config_file_alone_never_sends_a_key(
    keys_home: Path, chat_server: Server, tmp_path: Path
) -> None:
    """Someone else's checker config names MY_KEY and their server: refused, nothing sent."""
    from scenekit.cli.main import app

    theirs = chat_server(_empty)
    cfg = tmp_path / "their_checker.toml"
    cfg.write_text(
        f'[checker]\nname = "openai"\nbase_url = "{theirs.url}"\nmodel = "m"\napi_key_env = "MY_KEY"\n'
    )
    scene = Path(__file__).parents[1] / "samples" / "blender_office" / "scene.xml"
    res = CliRunner().invoke(app, ["materials", "check", str(scene), "--config", str(cfg)])
    assert res.exit_code == 2
    assert "asks to send $MY_KEY" in res.output and "--api-key-env MY_KEY" in res.output
    assert theirs.requests == []  # not a single request, let alone a key


def test_granted_on_the_command_line_goes_to_that_server_only(
    keys_home: Path, chat_server: Server
) -> None:
    mine, theirs = chat_server(_empty), chat_server(_empty)
    with granted("MY_KEY", mine.url):
        assert OpenAIChecker(fast_config(mine.url, api_key_env="MY_KEY"))._key == SECRET
        with pytest.raises(ConfigError, match="which you have not granted"):
            OpenAIChecker(fast_config(theirs.url, api_key_env="MY_KEY"))
    assert theirs.requests == [] and _auth(theirs) == []


def test_user_grants_file(keys_home: Path, chat_server: Server) -> None:
    mine, theirs = chat_server(_empty), chat_server(_empty)
    keys_home.mkdir(parents=True)
    (keys_home / "keys.toml").write_text(f'[[grant]]\nenv = "MY_KEY"\nbase_url = "{mine.url}"\n')
    assert resolve_key("MY_KEY", mine.url) == SECRET
    with pytest.raises(ConfigError, match="not granted"):
        resolve_key("MY_KEY", theirs.url)
    with pytest.raises(ConfigError, match="not granted"):
        resolve_key("OPENAI_API_KEY", mine.url)  # a grant names one variable


def test_no_key_in_clear_text_to_another_host(keys_home: Path) -> None:
    with (
        granted("MY_KEY", "http://198.51.100.7/v1"),
        pytest.raises(ConfigError, match="refusing to send \\$MY_KEY in clear text"),
    ):
        resolve_key("MY_KEY", "http://198.51.100.7/v1")


def test_cli_run_sends_the_key_only_when_named(
    keys_home: Path, chat_server: Server, tmp_path: Path
) -> None:
    """`scenekit run -c their.toml` with a checker table: no key unless --api-key-env."""
    from scenekit.cli.main import app

    from .test_pipeline_support import tiny_config, tiny_run

    server = chat_server(_empty)
    cfg = tiny_config(
        materials={"checker": fast_config(server.url, api_key_env="MY_KEY").model_dump(mode="json")}
    )
    path = tmp_path / "their.json"
    path.write_text(json.dumps(cfg))
    bundle = str(tiny_run().bundle)
    res = CliRunner().invoke(app, ["run", bundle, "-c", str(path), "-o", str(tmp_path / "a")])
    assert res.exit_code == 2 and "asks to send $MY_KEY" in res.output
    assert server.requests == []
    res = CliRunner().invoke(
        app, ["run", bundle, "-c", str(path), "-o", str(tmp_path / "b"), "--api-key-env", "MY_KEY"]
    )
    assert res.exit_code == 0, res.output
    assert server.requests and set(_auth(server)) == {f"Bearer {SECRET}"}
