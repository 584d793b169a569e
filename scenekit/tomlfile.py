"""Read small data and config files (TOML, also YAML/JSON configs) with one-line errors."""

from __future__ import annotations

import json
import re
import tomllib
from collections.abc import Iterable
from pathlib import Path
from typing import Any, TypeVar

from pydantic import BaseModel

from scenekit.errors import ConfigError, ScenekitError

M = TypeVar("M", bound=BaseModel)

MAX_TOML_BYTES = 1024 * 1024
"""Largest data file we parse [bytes]; ours are a few KiB."""

_POS = re.compile(r"\s*\(at line (\d+), column (\d+)\)\s*$")
_EOF = "(at end of document)"


def read_limited_text(
    path: Path, what: str, error: type[ScenekitError] = ConfigError, max_bytes: int = MAX_TOML_BYTES
) -> str:
    """The UTF-8 text of ``path``; ``error`` (naming ``what``) if missing, a folder, too big."""
    try:
        with path.open("rb") as fh:
            raw = fh.read(max_bytes + 1)
    except FileNotFoundError:
        raise error(f"{what} not found", path=path) from None
    except IsADirectoryError:
        raise error(f"{what} path is a folder, not a file", path=path) from None
    except OSError as exc:
        raise error(f"cannot read {what}: {exc.strerror or exc}", path=path) from None
    if len(raw) > max_bytes:
        raise error(f"{what} is larger than {max_bytes} bytes; refusing to parse it", path=path)
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"{what} is not UTF-8 (byte {exc.start})", path=path) from None


def parse_toml(
    text: str, path: Path | None, error: type[ScenekitError] = ConfigError
) -> dict[str, Any]:
    """Parse TOML text; syntax errors become ``error`` with line and column."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        msg = str(exc)
        line: int | None = getattr(exc, "lineno", None)
        column: int | None = getattr(exc, "colno", None)
        pos = _POS.search(msg)
        if pos:
            line, column = line or int(pos.group(1)), column or int(pos.group(2))
        elif msg.endswith(_EOF):
            line = line or text.count("\n") + 1
            column = column or len(text) - text.rfind("\n")
        msg = _POS.sub("", msg).removesuffix(_EOF).rstrip()
        raise error(f"malformed TOML: {msg}", path=path, line=line, column=column) from None


def load_toml(
    path: Path, what: str, error: type[ScenekitError] = ConfigError, max_bytes: int = MAX_TOML_BYTES
) -> dict[str, Any]:
    """Read and parse a TOML file (see :func:`read_limited_text` and :func:`parse_toml`)."""
    return parse_toml(read_limited_text(path, what, error, max_bytes), path, error)


def load_config_mapping(path: Path) -> dict[str, Any]:
    """A ``.toml``, ``.yaml``/``.yml`` or ``.json`` config file as a mapping (ConfigError otherwise)."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".toml", ".yaml", ".yml", ".json"):
        raise ConfigError(
            f"unknown config format {suffix!r}", path=path, hint="use .toml, .yaml or .json"
        )
    text = read_limited_text(path, "config file")
    if suffix == ".toml":
        return parse_toml(text, path)
    try:
        if suffix == ".json":
            import json

            data: Any = json.loads(text)
        else:
            try:
                import yaml
            except ImportError:
                raise ConfigError(
                    "YAML configs need PyYAML", path=path, hint="pip install pyyaml, or use TOML"
                ) from None
            data = yaml.safe_load(text)
    except ConfigError:
        raise
    except Exception as exc:  # json / yaml syntax errors
        raise ConfigError(f"cannot parse config: {exc}".splitlines()[0], path=path) from None
    if not isinstance(data, dict):
        raise ConfigError("the config must be a table/mapping at the top level", path=path)
    return data


def key_path(loc: Iterable[object]) -> str:
    """A validation error's location as ``a.b.0.c``; keys with control characters (a key
    ``"\\r"`` in a hostile file) are quoted and escaped, so error messages stay one line."""
    parts = []
    for part in loc:
        text = str(part)
        parts.append(text if text.isprintable() and text else json.dumps(text))
    return ".".join(parts)


def validation_error(
    exc: Any,
    fields: Iterable[str],
    *,
    path: Path | None,
    section: str | None = None,
    error: type[ScenekitError] = ConfigError,
) -> ScenekitError:
    """The first problem of a pydantic ``ValidationError`` as one line: where (``section``
    and the key path), what, and for an unknown key the closest valid one (did you mean)."""
    import difflib

    err = exc.errors()[0]
    loc = key_path(err["loc"])
    where = f"[{section}] " if section else ""
    if err["type"] == "extra_forbidden":
        names = sorted(fields)
        guess = difflib.get_close_matches(str(err["loc"][-1]), names, n=1)
        hint = f'did you mean "{guess[0]}"?' if guess else f"valid keys: {', '.join(names)}"
        return error(f'{where}unknown key "{loc}"', path=path, hint=hint)
    msg = str(err["msg"]).removeprefix("Value error, ")
    return error(f"{where}{loc}: {msg}", path=path)


def load_model(
    path: Path,
    model: type[M],
    *,
    what: str = "config file",
    section: str | None = None,
) -> M:
    """Read TOML ``path`` (bounded, UTF-8, one-line syntax errors) and validate it as
    ``model``; the one config loader (lint, reconstruct, simulate, pipeline, checker)."""
    from pydantic import ValidationError

    data = load_toml(Path(path), what)
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        loc = exc.errors()[0]["loc"]
        keys = _model_keys(model, [str(p) for p in loc[:-1]])
        raise validation_error(exc, keys, path=Path(path), section=section) from None


def _model_keys(model: type[BaseModel], parents: list[str]) -> list[str]:
    """The valid keys of the (nested) table at ``parents`` of ``model``."""
    for part in parents:
        field = model.model_fields.get(part)
        sub = getattr(field, "annotation", None) if field is not None else None
        if not (isinstance(sub, type) and issubclass(sub, BaseModel)):
            break
        model = sub
    return [info.alias or name for name, info in model.model_fields.items()]
