"""Read small data and config files (TOML, also YAML/JSON configs) with one-line errors."""

from __future__ import annotations

import json
import re
import tomllib
import types
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Annotated, Any, Literal, TypeVar, Union, get_args, get_origin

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


def load_config_mapping(path: Path, what: str = "config file") -> dict[str, Any]:
    """A ``.toml``, ``.yaml``/``.yml`` or ``.json`` config file as a mapping (ConfigError otherwise)."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".toml", ".yaml", ".yml", ".json"):
        raise ConfigError(
            f"unknown config format {suffix!r}", path=path, hint="use .toml, .yaml or .json"
        )
    text = read_limited_text(path, what)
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
    path: Path | str | None,
    section: str | None = None,
    error: type[ScenekitError] = ConfigError,
) -> ScenekitError:
    """The first problem of a pydantic ``ValidationError`` as one line; ``fields`` are the
    valid keys where an unknown key was found (see :func:`validate_model`, which finds them)."""
    err = exc.errors()[0]
    return _problem(err, list(err["loc"]), list(fields), {}, path, section, error)


def validate_model(
    data: Any,
    model: type[M],
    *,
    path: Path | str | None,
    section: str | None = None,
    error: type[ScenekitError] = ConfigError,
    hints: Mapping[str, str] | None = None,
) -> M:
    """``data`` validated as ``model``; else ``error`` with its first problem as one line:
    where (``section``, the dotted key path), what, and for an unknown key the closest valid
    key at that level (did you mean). ``hints`` maps a dotted key to the hint shown when it is
    missing."""
    from pydantic import ValidationError

    try:
        return model.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        shown, keys = _locate(model, err["loc"])
        raise _problem(err, shown, keys, hints or {}, path, section, error) from None


def load_model(
    path: Path,
    model: type[M],
    *,
    what: str = "config file",
    section: str | None = None,
) -> M:
    """Read config file ``path`` (TOML, or YAML/JSON by their suffix; bounded, UTF-8, one-line
    syntax errors) and validate it as ``model`` (:func:`validate_model`): the one config loader."""
    path = Path(path)
    if path.suffix.lower() in _OTHER_FORMATS:
        data = load_config_mapping(path, what)
    else:
        data = load_toml(path, what)
    return validate_model(data, model, path=path, section=section)


_OTHER_FORMATS = (".yaml", ".yml", ".json")
_GOT_CHARS = 60
"""Longest echo of a bad value in an error message [characters]."""


def _problem(
    err: Mapping[str, Any],
    loc: list[Any],
    keys: list[str],
    hints: Mapping[str, str],
    path: Path | str | None,
    section: str | None,
    error: type[ScenekitError],
) -> ScenekitError:
    """One pydantic error as ``error``: unknown key, missing key, or ``key: problem (got x)``."""
    import difflib

    where = f"[{section}] " if section else ""
    dotted = key_path(loc)
    if err["type"] == "extra_forbidden":
        names = sorted(keys)
        guess = difflib.get_close_matches(str(loc[-1]) if loc else "", names, n=1)
        hint = f'did you mean "{guess[0]}"?' if guess else f"valid keys: {', '.join(names)}"
        return error(f'{where}unknown key "{dotted}"', path=path, hint=hint)
    if err["type"] == "missing":
        return error(f'{where}missing key "{dotted}"', path=path, hint=hints.get(dotted))
    msg = str(err["msg"]).removeprefix("Value error, ")
    got = err.get("input")
    if got is not None and not isinstance(got, dict | list | tuple):
        text = repr(got)
        msg += f" (got {text if len(text) <= _GOT_CHARS else text[: _GOT_CHARS - 3] + '...'})"
    return error(f"{where}{dotted}: {msg}" if dotted else f"{where}{msg}", path=path)


def _locate(model: type[BaseModel], loc: Iterable[Any]) -> tuple[list[Any], list[str]]:
    """A pydantic error location as the keys a user wrote (union tags such as a receiver
    set's ``kind`` left out) and the valid keys of the table holding the last one."""
    shown: list[Any] = []
    keys = _field_keys(model)
    ann: Any = model
    for part in loc:
        ann = _strip(ann)
        members = _union_models(ann)
        if members:
            tagged = next((m for m, tags in members if part in tags), None)
            if tagged is not None:  # pydantic's name for the member: not a key
                ann = tagged
                continue
            ann = next((m for m, _ in members if _field(m, part) is not None), members[0][0])
        shown.append(part)
        if isinstance(ann, type) and issubclass(ann, BaseModel):
            keys = _field_keys(ann)
            info = _field(ann, part)
            ann = info.annotation if info is not None else None
            continue
        args = get_args(ann)
        origin = get_origin(ann)
        if isinstance(origin, type) and issubclass(origin, Mapping) and len(args) == 2:
            ann = args[1]
        elif isinstance(origin, type) and issubclass(origin, Iterable) and args:
            ann = args[0]
        else:
            ann = None
    return shown, keys


def _strip(ann: Any) -> Any:
    """``ann`` without ``Annotated[...]`` metadata."""
    while get_origin(ann) is Annotated:
        ann = get_args(ann)[0]
    return ann


def _union_models(ann: Any) -> list[tuple[type[BaseModel], set[Any]]]:
    """The models of union ``ann`` with the names pydantic gives them in error locations
    (class name, discriminator value, ``Tag``); empty when ``ann`` is no union of models."""
    if get_origin(ann) not in (Union, types.UnionType):
        return []
    found = []
    for arg in get_args(ann):
        tags: set[Any] = set()
        if get_origin(arg) is Annotated:
            tags |= {getattr(m, "tag", None) for m in get_args(arg)[1:]} - {None}
        arg = _strip(arg)
        if isinstance(arg, type) and issubclass(arg, BaseModel):
            tags.add(arg.__name__)
            for info in arg.model_fields.values():
                values = get_args(info.annotation) if get_origin(info.annotation) is Literal else ()
                if len(values) == 1:
                    tags.add(values[0])
            found.append((arg, tags))
    return found


def _field(model: type[BaseModel], key: Any) -> Any:
    """The field of ``model`` named (or aliased) ``key``, or None."""
    for name, info in model.model_fields.items():
        if key in (name, info.alias):
            return info
    return None


def _field_keys(model: type[BaseModel]) -> list[str]:
    """The keys a file may use for ``model``'s fields (aliases where they have one)."""
    return [info.alias or name for name, info in model.model_fields.items()]
