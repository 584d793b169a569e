"""Which API key may go to which server: a key leaves only for a host the user named.

A checker config can come from anywhere (someone else's ``pipeline.toml``), so naming a key
variable there is not enough to send that key. The key for a checker at ``base_url`` is:

* with no ``api_key_env``: ``$OPENAI_API_KEY``, and only to the official
  ``https://api.openai.com`` (any other server gets no key);
* with ``api_key_env = VAR``: ``$VAR``, only if the user *granted* VAR for that server,
  either on the command line (``--api-key-env VAR``: :func:`granted` around the run) or in
  their own ``$XDG_CONFIG_HOME/scenekit/keys.toml`` (``~/.config/...``)::

      [[grant]]
      env = "MY_PROVIDER_KEY"
      base_url = "https://api.example.com/v1"

  otherwise a one-line :class:`ConfigError` says how to grant it.

A key is never sent over plain ``http://`` except to a loopback server.
"""

from __future__ import annotations

import contextlib
import os
import urllib.parse
from collections.abc import Iterator
from contextvars import ContextVar
from dataclasses import dataclass
from pathlib import Path

from scenekit.errors import ConfigError
from scenekit.tomlfile import load_toml

__all__ = ["DEFAULT_KEY_ENV", "Grant", "granted", "resolve_key", "user_grants_path"]

DEFAULT_KEY_ENV = "OPENAI_API_KEY"
OFFICIAL = ("https", "api.openai.com")
LOOPBACK = frozenset({"127.0.0.1", "localhost", "::1"})


@dataclass(frozen=True)
class Grant:
    """The user lets the key in ``env`` go to the server at ``base_url`` (scheme + host + port)."""

    env: str
    base_url: str

    def covers(self, env: str, base_url: str) -> bool:
        """Whether this grant is for ``env`` and the same scheme, host and port as ``base_url``
        (``base_url = "*"``: whatever server this command's checker uses)."""
        if env != self.env:
            return False
        return self.base_url == "*" or _origin(base_url) == _origin(self.base_url)


_CLI_GRANTS: ContextVar[tuple[Grant, ...]] = ContextVar("scenekit_key_grants", default=())


def _origin(url: str) -> tuple[str, str, int | None]:
    parts = urllib.parse.urlsplit(url)
    return parts.scheme.lower(), (parts.hostname or "").lower(), parts.port


@contextlib.contextmanager
def granted(env: str | None, base_url: str = "*") -> Iterator[None]:
    """Within the block, the key in ``env`` may go to ``base_url`` (the user named it on the CLI).

    ``"*"``: to the server of this command's checker config (``scenekit run --api-key-env``).
    """
    if env is None:
        yield
        return
    token = _CLI_GRANTS.set((*_CLI_GRANTS.get(), Grant(env, base_url)))
    try:
        yield
    finally:
        _CLI_GRANTS.reset(token)


def user_grants_path() -> Path:
    """``$XDG_CONFIG_HOME/scenekit/keys.toml`` (default ``~/.config/scenekit/keys.toml``)."""
    base = os.environ.get("XDG_CONFIG_HOME") or str(Path.home() / ".config")
    return Path(base) / "scenekit" / "keys.toml"


def _user_grants() -> tuple[Grant, ...]:
    path = user_grants_path()
    if not path.is_file():
        return ()
    doc = load_toml(path, "key grants")
    out = []
    for i, item in enumerate(doc.get("grant", [])):
        if not (
            isinstance(item, dict)
            and isinstance(item.get("env"), str)
            and isinstance(item.get("base_url"), str)
        ):
            raise ConfigError(
                f"grant #{i + 1} needs env and base_url strings",
                path=path,
                hint='[[grant]] env = "MY_KEY" base_url = "https://api.example.com/v1"',
            )
        out.append(Grant(item["env"], item["base_url"]))
    return tuple(out)


def resolve_key(api_key_env: str | None, base_url: str) -> str | None:
    """The API key to send to ``base_url``, or None; ConfigError where sending would leak it."""
    scheme, host, _ = _origin(base_url)
    if api_key_env is None:
        if (scheme, host) != OFFICIAL:
            return None  # the default key only ever goes to the official API
        return os.environ.get(DEFAULT_KEY_ENV) or None
    if not any(g.covers(api_key_env, base_url) for g in (*_CLI_GRANTS.get(), *_user_grants())):
        raise ConfigError(
            f"the checker config asks to send ${api_key_env} to {base_url}, which you have not "
            "granted (a config file alone never sends a key)",
            hint=f"pass --api-key-env {api_key_env} on the command line, or add "
            f'[[grant]] env = "{api_key_env}" base_url = "{base_url}" to {user_grants_path()}',
        )
    if scheme != "https" and host not in LOOPBACK:
        raise ConfigError(
            f"refusing to send ${api_key_env} in clear text to {base_url}",
            hint="use an https:// base URL (plain http only for 127.0.0.1/localhost)",
        )
    key = os.environ.get(api_key_env)
    if not key:
        raise ConfigError(
            f"environment variable {api_key_env} (the checker API key) is not set",
            hint="export it, or leave out --api-key-env for a server without keys",
        )
    return key
