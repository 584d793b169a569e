"""The ``none`` checker: rules only, no requests, no proposals."""

from __future__ import annotations

from scenekit.materials.checkers.base import CheckerConfig, CheckRequest


class NoneChecker:
    """Proposes nothing: the scene keeps what the naming rules decided."""

    name = "none"
    model = "none"
    cacheable = False
    asks = False

    def __init__(self, config: CheckerConfig | None = None) -> None:
        """Nothing to set up; ``config`` is accepted like any checker factory's."""

    @classmethod
    def from_config(cls, config: CheckerConfig) -> NoneChecker:
        """Build from settings (there are none to use)."""
        return cls(config)

    def ask(self, request: CheckRequest) -> str:
        """An answer with no proposals."""
        return '{"classes": []}'
