"""Fuzz the config loaders: TOML/JSON/YAML files, and the lint, simulate, pipeline and checker
config validators, from the shipped samples with values replaced, keys dropped or added, and
the raw text flipped and cut.

Every input must end in a config or a one-line :class:`~scenekit.errors.ScenekitError`.
"""

from __future__ import annotations

import copy
import json
import tomllib
from pathlib import Path
from typing import Any

import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from scenekit.lint.config import LintConfig
from scenekit.lint.config import load_config as load_lint_config
from scenekit.lint.config import parse_config as parse_lint_config
from scenekit.lint.runconfig import run_from_config
from scenekit.materials.checkers.config import load_checker_config
from scenekit.materials.itu import load_itu_table
from scenekit.pipeline import load_pipeline_config, parse_pipeline_config
from scenekit.rt.config import load_config as load_sim_config
from scenekit.rt.config import parse_config as parse_sim_config
from scenekit.scan.config import load_config as load_recon_config
from scenekit.tomlfile import load_config_mapping, load_toml, parse_toml

from .support import budget, outcome, toml_text

SAMPLES = Path(__file__).resolve().parents[2] / "samples"
SIM_SAMPLES = sorted([*(SAMPLES / "sim").glob("*.toml"), *(SAMPLES / "scenarios").glob("*.toml")])
PIPELINE = tomllib.loads((SAMPLES / "pipeline.toml").read_text())
SIMS = [tomllib.loads(p.read_text()) for p in SIM_SAMPLES]
LINT: dict[str, Any] = {
    "select": ["SK0", "SK1"],
    "extend-select": ["SK4"],
    "ignore": ["SK101"],
    "per-file-ignores": {"legacy/*.xml": ["SK102"], "**/x.xml": ["SK4"]},
    "severity": {"SK101": "warning", "SK401": "off"},
    "fail-on": "error",
    "frequency-hz": 28e9,
    "band-hz": [24e9, 30e9],
    "naming-rules": [],
    "default-naming-rules": True,
    "check-mesh-data": True,
    "allow-suppressions": True,
    "exclude": ["build/**", "*.tmp.xml"],
    "allow-outside": ["../shared"],
    "unsafe-fixes": False,
}
CHECKER: dict[str, Any] = {
    "checker": {"name": "openai", "base_url": "http://127.0.0.1:11434/v1", "model": "qwen2.5:7b"}
}

SCALARS: st.SearchStrategy[Any] = st.one_of(
    st.integers(-(2**70), 2**70),
    st.sampled_from([0, -1, 1, 10**400, 2**63, -(2**63)]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12),
    st.sampled_from(["", "SK", "SK9999", "**[", "[", "\\\\", "../../etc", "/", "nan", "error"]),
    st.booleans(),
)
VALUES: st.SearchStrategy[Any] = st.recursive(
    SCALARS,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=8), inner, max_size=3)
    ),
    max_leaves=10,
)


def _paths(doc: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """Every key / index path into ``doc`` (the root included)."""
    out = [prefix]
    if isinstance(doc, dict):
        for k, v in doc.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            out += _paths(v, (*prefix, i))
    return out


@st.composite
def mutated(draw: st.DrawFn, base: dict[str, Any]) -> dict[str, Any]:
    """``base`` with a few values replaced, keys deleted or unknown keys added."""
    doc = copy.deepcopy(base)
    for _ in range(draw(st.integers(1, 4))):
        paths = _paths(doc)
        path = draw(st.sampled_from(paths))
        parent: Any = doc
        for part in path[:-1]:
            parent = parent[part]
        op = draw(st.sampled_from(["replace", "replace", "replace", "delete", "add"]))
        if not path:  # the root: add a key
            doc[draw(st.text(max_size=8))] = draw(VALUES)
        elif op == "replace":
            parent[path[-1]] = draw(VALUES)
        elif op == "delete":
            del parent[path[-1]]
        elif isinstance(parent, dict):
            parent[draw(st.text(max_size=8))] = draw(VALUES)
    return doc


def _dump(doc: dict[str, Any], fmt: str) -> bytes:
    """``doc`` as TOML, JSON or YAML text (JSON is YAML too)."""
    if fmt == "toml":
        return toml_text(doc).encode("utf-8", "surrogatepass")
    return json.dumps(doc).encode()


@st.composite
def config_file(draw: st.DrawFn, base: dict[str, Any]) -> tuple[str, bytes]:
    """(suffix, bytes) of a mutated config file, its text sometimes flipped or cut."""
    suffix = draw(st.sampled_from([".toml", ".toml", ".json", ".yaml", ".yml", ".txt", ""]))
    doc = draw(mutated(base))
    try:
        data = _dump(doc, "toml" if suffix in (".toml", ".txt", "") else "json")
    except (TypeError, ValueError):  # e.g. JSON of a NaN key: write TOML instead
        data = _dump(doc, "toml")
    buf = bytearray(data)
    for _ in range(draw(st.integers(0, 2))):
        at = draw(st.integers(0, len(buf)))
        op = draw(st.sampled_from(["flip", "cut", "insert"]))
        if op == "flip" and at < len(buf):
            buf[at] ^= 1 << draw(st.integers(0, 7))
        elif op == "cut":
            del buf[at:]
        else:
            buf[at:at] = draw(st.sampled_from([b"\x00", b"\xff", b"[[", b"=", b"\n[a]\n", b'"""']))
    return suffix, bytes(buf)


@pytest.fixture(scope="module")
def work_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A scratch folder for the config files (rewritten by every input)."""
    return tmp_path_factory.mktemp("fuzz-config")


def _write(folder: Path, suffix: str, data: bytes, stem: str = "config") -> Path:
    path = folder / f"{stem}{suffix}"
    path.write_bytes(data)
    return path


# --- tomlfile ------------------------------------------------------------------------------


@given(text=st.text(max_size=200), suffix=st.sampled_from([".toml", ".json", ".yaml", ".yml"]))
@budget(0.5)
@example(text="a = [1,\n", suffix=".toml")
@example(text="{\n", suffix=".yaml")
def test_tomlfile_text(text: str, suffix: str, work_dir: Path) -> None:
    """Arbitrary text as a TOML/JSON/YAML config."""
    outcome("tomlfile", lambda: parse_toml(text, None))
    path = _write(work_dir, suffix, text.encode("utf-8", "surrogatepass"))
    outcome("tomlfile", lambda: load_toml(path, "config file"))
    outcome("tomlfile", lambda: load_config_mapping(path))


@given(file=config_file(PIPELINE))
@budget(0.5)
def test_tomlfile_mutated(file: tuple[str, bytes], work_dir: Path) -> None:
    """Mutated real config files through the generic loaders."""
    path = _write(work_dir, *file)
    outcome("tomlfile", lambda: load_toml(path, "config file"))
    outcome("tomlfile", lambda: load_config_mapping(path))


# --- lint config ---------------------------------------------------------------------------

_TABLE = load_itu_table()


def _lint_from_table(table: dict[str, Any], source: Path) -> object:
    cfg = parse_lint_config(table, source)
    return run_from_config(cfg, source.parent, table=_TABLE)


LINT_KNOWN_CRASHES: frozenset[tuple[str, str]] = frozenset(
    {
        ("UnicodeDecodeError", "scenekit.lint.config._read_toml"),
        ("multi-line ConfigError", "scenekit.lint.config.parse_config"),
    }
)
"""Lint crashes found here and reported, not fixed (scenekit/lint is edited in another change);
the reproducers are in tests/fuzz/test_regressions.py (xfail until fixed)."""
SCAN_KNOWN_CRASHES: frozenset[tuple[str, str]] = frozenset(
    {
        ("IsADirectoryError", "scenekit.scan.config.load_config"),
        ("OSError", "scenekit.scan.config.load_config"),
        ("multi-line ConfigError", "scenekit.scan.config.load_config"),
    }
)
"""The same for the reconstruct config loader (scenekit/scan is rewritten in another change)."""


def _lint_from_file(path: Path) -> object:
    cfg, base = load_lint_config(path)
    return run_from_config(cfg, base, table=_TABLE)


@given(table=mutated(LINT))
@budget(0.5)
def test_lint_config_table(table: dict[str, Any], work_dir: Path) -> None:
    """``[tool.scenekit.lint]`` tables with odd values, then the run settings built from them."""
    outcome(
        "lint.config",
        lambda: _lint_from_table(table, work_dir / "pyproject.toml"),
        known=LINT_KNOWN_CRASHES,
    )


@given(file=config_file({"tool": {"scenekit": {"lint": LINT}}}), pyproject=st.booleans())
@budget(0.5)
def test_lint_config_file(file: tuple[str, bytes], pyproject: bool, work_dir: Path) -> None:
    """pyproject.toml / standalone lint config files, mutated."""
    path = work_dir / "pyproject.toml" if pyproject else _write(work_dir, *file, stem="lint")
    path.write_bytes(file[1])
    outcome("lint.config", lambda: _lint_from_file(path), known=LINT_KNOWN_CRASHES)


def test_lint_config_default() -> None:
    """The unmutated table is valid (so the mutations start from a real config)."""
    assert isinstance(parse_lint_config(LINT, Path("pyproject.toml")), LintConfig)


# --- simulate / pipeline / reconstruct configs ---------------------------------------------


@given(doc=st.sampled_from(SIMS).flatmap(mutated))
@budget(0.5)
def test_sim_config_mapping(doc: dict[str, Any]) -> None:
    """Simulate configs (the samples) with values replaced, keys dropped or added."""
    outcome("rt.config", lambda: parse_sim_config(doc, "sim.toml"))


@given(file=st.sampled_from(SIMS).flatmap(config_file))
@budget(0.5)
def test_sim_config_file(file: tuple[str, bytes], work_dir: Path) -> None:
    """Simulate config files (TOML/JSON/YAML), mutated."""
    path = _write(work_dir, *file, stem="sim")
    outcome("rt.config", lambda: load_sim_config(path))


@given(doc=mutated(PIPELINE))
@budget(0.5)
@example(doc={**PIPELINE, "simulate": "sim/missing.toml"})
@example(doc={**PIPELINE, "simulate": "sim/" + "a" * 300 + ".toml"})
def test_pipeline_config_mapping(doc: dict[str, Any], work_dir: Path) -> None:
    """Pipeline configs with values replaced, keys dropped or added."""
    outcome(
        "pipeline.config", lambda: parse_pipeline_config(doc, work_dir), known=SCAN_KNOWN_CRASHES
    )


@given(file=config_file(PIPELINE))
@budget(0.5)
def test_pipeline_config_file(file: tuple[str, bytes], work_dir: Path) -> None:
    """Pipeline config files, mutated (file references resolved next to them)."""
    path = _write(work_dir, *file, stem="pipeline")
    outcome("pipeline.config", lambda: load_pipeline_config(path), known=SCAN_KNOWN_CRASHES)


@given(file=config_file(PIPELINE.get("reconstruct", {}) | {"voxel_m": 0.05}))
@budget(1.0)
def test_reconstruct_config_file(file: tuple[str, bytes], work_dir: Path) -> None:
    """Reconstruct config files (``scenekit.scan.config``), mutated."""
    path = _write(work_dir, *file, stem="recon")
    outcome("scan.config", lambda: load_recon_config(path), known=SCAN_KNOWN_CRASHES)


# --- checker config ------------------------------------------------------------------------


@given(
    file=config_file(CHECKER),
    overrides=st.dictionaries(
        st.sampled_from(
            ["name", "model", "base_url", "api_key_env", "timeout_s", "batch_size", "x"]
        ),
        SCALARS,
        max_size=2,
    ),
)
@budget(1.0)
def test_checker_config_file(
    file: tuple[str, bytes], overrides: dict[str, Any], work_dir: Path
) -> None:
    """``[checker]`` files, mutated, merged with command-line overrides."""
    path = _write(work_dir, ".toml", file[1], stem="checker")
    outcome("checker.config", lambda: load_checker_config(path, overrides))
