"""On-disk answer cache: one small JSON file per (prompt, checker, model, class, table).

A re-run with the same prompt version and templates, checker, model, class text, ITU
table, naming rules and frequency costs no requests. Entries hold validated proposals
only; they are validated again when read, and an unreadable entry is a miss.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from scenekit.atomic import write_text_atomic
from scenekit.errors import ConfigError
from scenekit.materials.itu import ItuTable

__all__ = ["CACHE_ENV", "AnswerCache", "CacheKey", "default_cache_dir", "table_sha256"]

CACHE_ENV = "SCENEKIT_CHECKER_CACHE"
"""Environment variable that overrides the default cache folder."""
CACHE_FORMAT = 1


def default_cache_dir() -> Path:
    """``$SCENEKIT_CHECKER_CACHE``, else ``$XDG_CACHE_HOME/scenekit/checker``, else ``~/.cache/...``."""
    env = os.environ.get(CACHE_ENV)
    if env:
        return Path(env).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "scenekit" / "checker"


def table_sha256(table: ItuTable) -> str:
    """SHA-256 of the table's content (materials, bands, order), independent of its path."""
    data = [
        [name, [[b.f_min_hz, b.f_max_hz, b.a, b.b, b.c, b.d] for b in table.get(name).bands]]
        for name in table.names()
    ]
    blob = json.dumps([table.version, data], separators=(",", ":"))
    return hashlib.sha256(blob.encode("utf-8")).hexdigest()


@dataclass(frozen=True)
class CacheKey:
    """What an answer depends on."""

    prompt_version: str
    prompt_sha256: str
    checker: str
    model: str
    endpoint: str
    """The server asked (another server running the "same" model may answer otherwise)."""
    class_text: str
    table_version: str
    table_sha256: str
    rules_sha256: str
    frequency_hz: float

    def digest(self) -> str:
        """Hex SHA-256 of the key (the entry's file name)."""
        blob = json.dumps([CACHE_FORMAT, *self.__dict__.values()], ensure_ascii=False)
        return hashlib.sha256(blob.encode("utf-8")).hexdigest()


class AnswerCache:
    """A folder of ``<digest>.json`` entries."""

    def __init__(self, folder: Path) -> None:
        self.folder = Path(folder)

    def _path(self, key: CacheKey) -> Path:
        digest = key.digest()
        return self.folder / digest[:2] / f"{digest}.json"

    def get(self, key: CacheKey) -> dict[str, Any] | None:
        """The stored proposal for ``key`` (a plain dict), or None."""
        try:
            raw = json.loads(self._path(key).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return None
        if not isinstance(raw, dict) or raw.get("format") != CACHE_FORMAT:
            return None
        if raw.get("key") != key.__dict__:
            return None  # a digest collision or a hand-edited entry
        proposal = raw.get("proposal")
        return proposal if isinstance(proposal, dict) else None

    def put(self, key: CacheKey, proposal: dict[str, Any]) -> None:
        """Store ``proposal`` for ``key`` (atomically)."""
        path = self._path(key)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            doc = {"format": CACHE_FORMAT, "key": key.__dict__, "proposal": proposal}
            write_text_atomic(path, json.dumps(doc, ensure_ascii=False, indent=1) + "\n")
        except OSError as exc:
            raise ConfigError(
                f"cannot write the checker cache: {exc.strerror or exc}",
                path=path,
                hint="pass --cache-dir DIR or --no-cache",
            ) from None
