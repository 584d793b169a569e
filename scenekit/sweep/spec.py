"""``SWEEP.toml``: which scenes, transmitter placements and simulate configs a sweep crosses.

::

    schema_version = 1
    mode = "product"          # every scene x placement x config; "list": the [[cells]] only
    seed = 0                  # placement sampling seed (a placement may set its own)

    [[scenes]]                # kind = "scene" (default): a scene dir or Mitsuba XML
    name = "office"
    path = "scenes/office"

    [[scenes]]                # an OpenStreetMap extract, built into DIR/scenes/<name>
    name = "block"
    kind = "osm"
    path = "maps/helsinki.osm.pbf"
    bbox_deg = [60.165, 24.935, 60.175, 24.950]   # south, west, north, east; default: whole file

    [[scenes]]                # a scan bundle through `scenekit run`; its twin is simulated
    name = "lab"
    kind = "bundle"
    path = "bundles/lab"
    pipeline = "pipeline.toml"

    [[placements]]            # explicit positions [m]
    name = "ap"
    kind = "points"
    positions_m = [[2.0, 1.0, 2.3]]

    [[placements]]            # a horizontal grid; points inside geometry are dropped
    name = "grid"
    kind = "grid"
    center_m = [0.0, 0.0, 2.5]
    size_m = [10.0, 10.0]
    spacing_m = [5.0, 5.0]

    [[placements]]            # sampled on floors or ceilings (by category or object name)
    name = "ceiling"
    kind = "sampled"
    surface = "ceiling"
    count = 8
    offset_m = 0.3            # from the surface into the room

    [[configs]]               # a `scenekit simulate` config with one transmitter: the template
    name = "base"
    path = "sim.toml"

Relative paths are relative to the sweep file. Names become folder names
(``runs/<scene>/<config>/<placement>-<index>``).
"""

from __future__ import annotations

import difflib
import hashlib
import json
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    Tag,
    ValidationError,
    model_validator,
)

from scenekit.errors import ConfigError
from scenekit.rt.config import GridReceivers, SimulationConfig, load_config
from scenekit.tomlfile import load_model, validate_model

__all__ = [
    "BundleScene",
    "CellEntry",
    "ConfigEntry",
    "GridPlacement",
    "OsmScene",
    "PointsPlacement",
    "SampledPlacement",
    "SceneDir",
    "SweepSpec",
    "load_sweep",
    "parse_sweep",
]

SCHEMA_VERSION = 1
NAME = r"^[A-Za-z0-9][A-Za-z0-9_-]*$"
Vec3 = tuple[float, float, float]
Vec2 = tuple[float, float]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class SceneDir(_Model):
    """A scene dir (``scene.xml`` + ``scene.json``) or a Mitsuba XML file, used as is."""

    kind: Literal["scene"] = "scene"
    name: str = Field(pattern=NAME, max_length=64)
    path: Path


class OsmScene(_Model):
    """An OpenStreetMap file (.osm / .osm.pbf) built into ``DIR/scenes/<name>``."""

    kind: Literal["osm"]
    name: str = Field(pattern=NAME, max_length=64)
    path: Path
    bbox_deg: tuple[float, float, float, float] | None = Field(
        None, description="[deg] south, west, north, east; None: the whole file"
    )
    frequency_hz: float | None = Field(
        None, gt=0, description="[Hz] materials valid here; None: the first config's carrier"
    )
    roads: Literal["all", "vehicle", "none"] = "all"
    ground: Literal["medium_dry", "wet", "very_dry", "concrete"] | None = None


class BundleScene(_Model):
    """A scan bundle through ``scenekit run`` (into ``DIR/scenes/<name>``); its twin is used."""

    kind: Literal["bundle"]
    name: str = Field(pattern=NAME, max_length=64)
    path: Path
    pipeline: Path = Field(description="the pipeline config of `scenekit run`")


def _scene_kind(value: Any) -> str:
    """Scenes are scene dirs unless ``kind`` says otherwise."""
    if isinstance(value, dict):
        return str(value.get("kind", "scene"))
    return str(getattr(value, "kind", "scene"))


SceneEntry = Annotated[
    Annotated[SceneDir, Tag("scene")]
    | Annotated[OsmScene, Tag("osm")]
    | Annotated[BundleScene, Tag("bundle")],
    Discriminator(_scene_kind),
]


class PointsPlacement(_Model):
    """Transmitters at explicit positions [m] (a position inside geometry fails its cells)."""

    kind: Literal["points"]
    name: str = Field(pattern=NAME, max_length=64)
    positions_m: list[Vec3] = Field(min_length=1)


class GridPlacement(_Model):
    """A horizontal grid of positions (``center_m`` z is the height) [m]; points inside
    geometry are dropped (and listed in ``placements.csv``)."""

    kind: Literal["grid"]
    name: str = Field(pattern=NAME, max_length=64)
    center_m: Vec3
    size_m: Vec2
    spacing_m: Vec2

    def grid(self) -> GridReceivers:
        """The same grid as a receiver set (one definition of a grid)."""
        return GridReceivers(
            kind="grid",
            name=self.name,
            center_m=self.center_m,
            size_m=self.size_m,
            spacing_m=self.spacing_m,
        )

    @model_validator(mode="after")
    def _check(self) -> GridPlacement:
        try:
            self.grid()
        except ValidationError as exc:
            raise ValueError(str(exc.errors()[0]["msg"]).removeprefix("Value error, ")) from None
        return self


class SampledPlacement(_Model):
    """``count`` positions drawn uniformly (by area) on floor, ceiling or ground surfaces,
    ``offset_m`` [m] into the room, none inside geometry; reproducible from the seed."""

    kind: Literal["sampled"]
    name: str = Field(pattern=NAME, max_length=64)
    surface: Literal["floor", "ceiling", "ground"]
    count: int = Field(ge=1, le=100_000)
    offset_m: float = Field(0.3, gt=0, le=100, description="[m] from the surface")
    objects: list[str] = Field(
        default_factory=list,
        description="sample on these objects; default: objects of category `surface` "
        "(or named `surface*`)",
    )
    seed: int | None = Field(None, ge=0, le=2**63 - 1, description="None: the sweep's seed")


PlacementEntry = Annotated[
    PointsPlacement | GridPlacement | SampledPlacement, Field(discriminator="kind")
]


class ConfigEntry(_Model):
    """A ``scenekit simulate`` config file; its one transmitter is moved to each placement."""

    name: str = Field(pattern=NAME, max_length=64)
    path: Path


class CellEntry(_Model):
    """One scene x placement x config of a ``mode = "list"`` sweep (names of the entries)."""

    scene: str
    placement: str
    config: str


class SweepSpec(_Model):
    """The whole sweep file."""

    schema_version: int = SCHEMA_VERSION
    mode: Literal["product", "list"] = "product"
    seed: int = Field(0, ge=0, le=2**63 - 1)
    scenes: list[SceneEntry] = Field(min_length=1)
    placements: list[PlacementEntry] = Field(min_length=1)
    configs: list[ConfigEntry] = Field(min_length=1)
    cells: list[CellEntry] = Field(default_factory=list)

    @model_validator(mode="after")
    def _check(self) -> SweepSpec:
        if self.schema_version != SCHEMA_VERSION:
            raise ValueError(f"schema_version {self.schema_version} is not {SCHEMA_VERSION}")
        for what, names in (
            ("scene", [s.name for s in self.scenes]),
            ("placement", [p.name for p in self.placements]),
            ("config", [c.name for c in self.configs]),
        ):
            dup = sorted({n for n in names if names.count(n) > 1})
            if dup:
                raise ValueError(f"duplicate {what} names: {', '.join(dup)}")
        if self.mode == "product" and self.cells:
            raise ValueError('[[cells]] are for mode = "list"; a product sweep crosses everything')
        if self.mode == "list":
            if not self.cells:
                raise ValueError('mode = "list" needs [[cells]] (scene, placement, config)')
            known: dict[str, set[str]] = {
                "scene": {s.name for s in self.scenes},
                "placement": {p.name for p in self.placements},
                "config": {c.name for c in self.configs},
            }
            for i, cell in enumerate(self.cells):
                for key, valid in known.items():
                    value = getattr(cell, key)
                    if value not in valid:
                        close = difflib.get_close_matches(value, sorted(valid), n=1)
                        guess = f" (did you mean {close[0]!r}?)" if close else ""
                        raise ValueError(f"cells.{i}.{key}: no {key} named {value!r}{guess}")
        return self

    def resolved(self, base: Path) -> SweepSpec:
        """The spec with every relative path made absolute against ``base``."""

        def fix(p: Path) -> Path:
            return p if p.is_absolute() else (base / p).resolve()

        scenes: list[Any] = []
        for s in self.scenes:
            update: dict[str, Any] = {"path": fix(s.path)}
            if isinstance(s, BundleScene):
                update["pipeline"] = fix(s.pipeline)
            scenes.append(s.model_copy(update=update))
        configs = [c.model_copy(update={"path": fix(c.path)}) for c in self.configs]
        return self.model_copy(update={"scenes": scenes, "configs": configs})

    def to_json(self) -> str:
        """Canonical JSON (sorted keys)."""
        return json.dumps(self.model_dump(mode="json"), sort_keys=True, separators=(",", ":"))

    def sha256(self) -> str:
        """Hash of :meth:`to_json`."""
        return hashlib.sha256(self.to_json().encode()).hexdigest()

    def load_configs(self) -> dict[str, SimulationConfig]:
        """Every config by name, read with the simulate config loader; each must hold
        exactly one transmitter (the template every placement moves)."""
        out: dict[str, SimulationConfig] = {}
        for entry in self.configs:
            cfg = load_config(entry.path)
            if len(cfg.transmitters) != 1:
                raise ConfigError(
                    f'config "{entry.name}" has {len(cfg.transmitters)} transmitters; a sweep '
                    "config has exactly one, which each placement moves",
                    path=entry.path,
                    hint="keep one [[transmitters]] table",
                )
            out[entry.name] = cfg
        return out


def parse_sweep(data: dict[str, Any], base: Path, source: Path | str | None = None) -> SweepSpec:
    """Validate a sweep mapping; relative paths resolve against ``base``.

    Raises :class:`ConfigError` with one line (did-you-mean for unknown keys).
    """
    return validate_model(data, SweepSpec, path=source).resolved(base)


def load_sweep(path: Path | str) -> SweepSpec:
    """Read ``SWEEP.toml`` with the one config loader (bounded, UTF-8, one-line errors with
    did-you-mean); paths made absolute against its folder."""
    path = Path(path)
    return load_model(path, SweepSpec, what="sweep file").resolved(path.resolve().parent)
