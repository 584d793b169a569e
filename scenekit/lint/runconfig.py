"""Turn the config file plus command-line overrides into one :class:`RunSettings`."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from scenekit.errors import ConfigError, ScenekitError
from scenekit.lint.config import LintConfig, find_config, load_config
from scenekit.lint.context import Settings
from scenekit.lint.engine import RunSettings, check_selectors, glob_to_regex, resolve_selection
from scenekit.lint.findings import Severity
from scenekit.lint.registry import lookup


@dataclass
class CliOverrides:
    """What the command line says (``None`` / empty: not given)."""

    select: list[str] | None = None
    extend_select: list[str] = field(default_factory=list)
    ignore: list[str] = field(default_factory=list)
    frequency_hz: float | None = None
    band_hz: tuple[float, float] | None = None
    fail_on: str | None = None
    rules: list[Path] = field(default_factory=list)
    check_mesh_data: bool | None = None
    unsafe_fixes: bool | None = None
    allow_outside: list[Path] = field(default_factory=list)


def _start(paths: Sequence[Path]) -> Path:
    if not paths:
        return Path.cwd()
    resolved = [p.resolve() for p in paths]
    common = resolved[0] if len(resolved) == 1 else Path(*_common_parts(resolved))
    return common


def _common_parts(paths: list[Path]) -> list[str]:
    parts = list(paths[0].parts)
    for p in paths[1:]:
        n = 0
        for a, b in zip(parts, p.parts, strict=False):
            if a != b:
                break
            n += 1
        parts = parts[:n]
    return parts or ["/"]


def build_run(
    paths: Sequence[Path], config_path: Path | None, cli: CliOverrides
) -> tuple[RunSettings, Severity]:
    """Settings for linting ``paths`` and the fail threshold."""
    from scenekit.materials.itu import load_itu_table

    source = config_path if config_path is not None else find_config(_start(paths))
    cfg, base = load_config(source)
    return run_from_config(cfg, base, cli, table=load_itu_table())


def run_from_config(
    cfg: LintConfig, base: Path, cli: CliOverrides | None = None, *, table: object | None = None
) -> tuple[RunSettings, Severity]:
    """Combine a config (whose relative paths are relative to ``base``) with overrides."""
    cli = cli or CliOverrides()
    check_selectors(cli.select or [], "--select")
    check_selectors(cli.extend_select, "--extend-select")
    check_selectors(cli.ignore, "--ignore")
    select = cli.select if cli.select is not None else cfg.select
    extend = [*cfg.extend_select, *cli.extend_select]
    ignore = [*cfg.ignore, *cli.ignore]
    severity: dict[str, Severity] = {}
    off: list[str] = []
    for key, level in cfg.severity.items():
        rule = lookup(key)
        assert rule is not None  # validated by LintConfig
        if level == "off":
            off.append(rule.code)
        else:
            severity[rule.code] = Severity(level)
    enabled = resolve_selection(select, extend, ignore) - frozenset(off)
    per_file = [
        (glob_to_regex(pattern), resolve_selection(codes, [], []))
        for pattern, codes in cfg.per_file_ignores.items()
    ]
    rule_files = [base / p for p in cfg.naming_rules] + list(cli.rules)
    naming = _naming(rule_files, cfg.default_naming_rules, table)
    settings = Settings(
        frequency_hz=cli.frequency_hz if cli.frequency_hz is not None else cfg.frequency_hz,
        band_hz=cli.band_hz if cli.band_hz is not None else cfg.band_hz,
        check_mesh_data=cli.check_mesh_data
        if cli.check_mesh_data is not None
        else cfg.check_mesh_data,
        naming_rules=naming,
        itu_table=table,  # type: ignore[arg-type]
        allow_outside=tuple(
            _allowed_dir(p) for p in [*(base / d for d in cfg.allow_outside), *cli.allow_outside]
        ),
    )
    run = RunSettings(
        settings=settings,
        enabled=enabled,
        severity=severity,
        per_file_ignores=per_file,
        base_dir=base,
        allow_suppressions=cfg.allow_suppressions,
        exclude=[glob_to_regex(p) for p in cfg.exclude],
        unsafe_fixes=cli.unsafe_fixes if cli.unsafe_fixes is not None else cfg.unsafe_fixes,
    )
    return run, Severity(cli.fail_on or cfg.fail_on)


def _allowed_dir(path: Path) -> Path:
    """A folder named by allow-outside, resolved; it must exist (a typo would allow nothing)."""
    if not path.is_dir():
        raise ConfigError(
            f"allow-outside: {path} is not a folder",
            hint="name the folder that holds the shared meshes (e.g. ../meshes)",
        )
    return path.resolve()


def _naming(files: list[Path], include_default: bool, table: object | None) -> object | None:
    try:
        from scenekit.materials.rules import load_naming_rules
    except ImportError:  # pragma: no cover - the module ships with scenekit
        return None
    try:
        return load_naming_rules(files, include_default=include_default, table=table)  # type: ignore[arg-type]
    except ScenekitError:
        raise
