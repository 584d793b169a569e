"""Checkers by name: the built-ins and those of installed packages (entry points).

A package adds a checker by declaring, in its ``pyproject.toml``::

    [project.entry-points."scenekit.checkers"]
    mychecker = "my_package.checker:MyChecker"

The object is called with a :class:`~scenekit.materials.checkers.base.CheckerConfig` and
must return a :class:`~scenekit.materials.checkers.base.Checker` (a class whose
``__init__`` takes the config works, as does a factory function). Built-in names
(``none``, ``openai``) cannot be replaced.
"""

from __future__ import annotations

from collections.abc import Callable
from importlib.metadata import EntryPoint, entry_points

from scenekit.errors import ConfigError
from scenekit.materials.checkers.base import Checker, CheckerConfig

__all__ = ["BUILTIN", "ENTRY_POINT_GROUP", "CheckerFactory", "available_checkers", "create_checker"]

ENTRY_POINT_GROUP = "scenekit.checkers"

CheckerFactory = Callable[[CheckerConfig], Checker]


def _none(config: CheckerConfig) -> Checker:
    from scenekit.materials.checkers.none import NoneChecker

    return NoneChecker.from_config(config)


def _openai(config: CheckerConfig) -> Checker:
    from scenekit.materials.checkers.openai_chat import OpenAIChecker

    return OpenAIChecker.from_config(config)


BUILTIN: dict[str, CheckerFactory] = {"none": _none, "openai": _openai}


def _entry_points() -> dict[str, EntryPoint]:
    found: dict[str, EntryPoint] = {}
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        if ep.name not in BUILTIN:
            found.setdefault(ep.name, ep)
    return found


def available_checkers() -> dict[str, str]:
    """Checker name -> where it comes from (``built-in`` or the entry point's value)."""
    out = {name: "built-in" for name in BUILTIN}
    out.update({name: ep.value for name, ep in sorted(_entry_points().items())})
    return out


def create_checker(config: CheckerConfig) -> Checker:
    """The checker called ``config.name``, built from ``config``; ConfigError if unknown."""
    factory: CheckerFactory | None = BUILTIN.get(config.name)
    if factory is None:
        ep = _entry_points().get(config.name)
        if ep is None:
            raise ConfigError(
                f'unknown checker "{config.name}"',
                hint=f"available: {', '.join(available_checkers())}",
            )
        try:
            factory = ep.load()
        except Exception as exc:  # a broken plug-in is the user's environment, not our bug
            raise ConfigError(
                f'cannot load checker "{config.name}" ({ep.value}): {type(exc).__name__}: {exc}'
            ) from None
        if not callable(factory):
            raise ConfigError(f'checker "{config.name}" ({ep.value}) is not callable')
    checker = factory(config)
    if not isinstance(checker, Checker):
        raise ConfigError(
            f'checker "{config.name}" did not return a checker (needs name, model and ask())'
        )
    return checker
