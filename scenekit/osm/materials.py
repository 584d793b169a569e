"""OSM tags -> ITU radio materials, through scenekit's naming rules and ITU table.

A tag value becomes a *probe name* that the naming rules classify like any object name:
``building:facade:material=glass`` -> ``wall_glass`` -> rule ``wall-glass`` -> glass;
``roof:material=metal`` -> ``roof_metal`` -> rule ``roof-metal`` -> metal;
``surface=paving_stones`` -> rule ``road-sidewalk`` -> concrete. Each rule lists materials
in order of preference and the first one defined at the simulation frequency is used
(``asphalt_concrete`` only 1-40 GHz, so ``concrete`` above). Without a tag (or with a
value no rule knows) the probe is the role itself: ``wall`` (concrete), ``roof``
(concrete), ``road`` (asphalt_concrete) or ``footway`` (concrete). The provenance of every
object records the tag that decided, the rule and the frequency.

The ground is chosen by configuration (``medium_dry``, ``wet``, ``very_dry`` or
``concrete``); the ITU grounds are defined only 1-10 GHz, so concrete is used outside.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Literal

from scenekit.errors import FrequencyError
from scenekit.materials.itu import ItuTable
from scenekit.materials.rules import NamingRule, NamingRules
from scenekit.scene.model import Provenance, RadioMaterialSpec

GroundKind = Literal["medium_dry", "wet", "very_dry", "concrete"]
GROUND_MATERIALS: dict[str, tuple[str, ...]] = {
    "medium_dry": ("medium_dry_ground", "concrete"),
    "wet": ("wet_ground", "concrete"),
    "very_dry": ("very_dry_ground", "concrete"),
    "concrete": ("concrete",),
}
GROUND_THICKNESS_M = 1.0
"""Slab thickness of the ground [m] (it only enters transmission, which nothing uses)."""

WALL_TAGS = ("building:facade:material", "building:material")
ROOF_TAGS = ("roof:material",)
ROAD_TAGS = ("surface",)
FOOT_CLASSES = frozenset(
    {"footway", "path", "pedestrian", "steps", "cycleway", "bridleway", "track", "trail"}
)
"""``highway`` values that are paths for people (concrete pavers rather than asphalt)."""


@dataclass(frozen=True)
class MaterialChoice:
    """A material, its object category and why."""

    spec: RadioMaterialSpec
    category: str
    provenance: Provenance


def _ghz(f_hz: float) -> str:
    return f"{f_hz / 1e9:g} GHz"


def _probe_value(value: str) -> str:
    return value.strip().lower().replace(" ", "_").replace(";", "_")


class OsmMaterials:
    """Materials for walls, roofs, roads and the ground at one frequency [Hz]."""

    def __init__(
        self,
        rules: NamingRules,
        table: ItuTable,
        frequency_hz: float,
        *,
        ground: GroundKind = "medium_dry",
        ground_from_user: bool = False,
    ) -> None:
        self.rules = rules
        self.table = table
        self.frequency_hz = frequency_hz
        self.ground_kind = ground
        self.ground_from_user = ground_from_user
        self._cache: dict[tuple[str, str, str], MaterialChoice] = {}

    def _rule_for(self, probe: str, categories: Sequence[str]) -> NamingRule | None:
        match = self.rules.match(probe)
        if match is None or match.rule.category not in categories:
            return None
        if match.rule.material_at(self.frequency_hz, self.table) is None:
            return None
        return match.rule

    def _choose(
        self,
        tags: Mapping[str, str],
        keys: Sequence[str],
        prefix: str,
        default_probe: str,
        categories: Sequence[str],
    ) -> MaterialChoice:
        tag_key, tag_value = next(((k, tags[k]) for k in keys if tags.get(k, "").strip()), ("", ""))
        cache_key = (tag_key, tag_value, default_probe)
        found = self._cache.get(cache_key)
        if found is not None:
            return found
        default_rule = self._rule_for(default_probe, categories)
        rule: NamingRule | None = None
        probe = default_probe
        if tag_key:
            value = _probe_value(tag_value)
            for candidate in dict.fromkeys((f"{prefix}_{value}" if prefix else value, value)):
                found_rule = self._rule_for(candidate, categories)
                # "wall_unobtainium" hits the generic wall rule through its prefix only: the
                # tag did not decide; "asphalt" alone hitting the road rule did.
                if found_rule is not None and (
                    candidate == value or default_rule is None or found_rule.id != default_rule.id
                ):
                    rule, probe = found_rule, candidate
                    break
        decided = "rule" if rule is not None else "default"
        if rule is None:
            rule = default_rule
        if rule is None:
            raise FrequencyError(
                f"no naming rule gives a material defined at {_ghz(self.frequency_hz)} for {default_probe!r}",
                hint="add a rule with --rules, or choose another --frequency",
            )
        itu = rule.material_at(self.frequency_hz, self.table)
        assert itu is not None
        why = (
            f"OSM {tag_key}={tag_value}"
            if decided == "rule"
            else (
                f"OSM {tag_key}={tag_value} has no specific rule"
                if tag_key
                else f"no OSM {' / '.join(keys)} tag"
            )
        )
        others = [m for m in rule.materials if m != itu]
        band = (
            ""
            if not others or rule.materials[0] == itu
            else (f"; {rule.materials[0]} is not defined at {_ghz(self.frequency_hz)}")
        )
        category = rule.category if rule.category != "other" else categories[0]
        choice = MaterialChoice(
            spec=RadioMaterialSpec(kind="itu", itu_type=itu, thickness_m=rule.thickness_m),
            category=category,
            provenance=Provenance(
                decided_by="rule" if decided == "rule" else "default",
                rule=rule.id,
                detail=f"{why} -> probe {probe!r} -> naming rule {rule.id!r} -> "
                f"{itu} at {_ghz(self.frequency_hz)}{band}",
            ),
        )
        self._cache[cache_key] = choice
        return choice

    def walls(self, tags: Mapping[str, str]) -> MaterialChoice:
        """Material of a building's walls from ``building:facade:material`` / ``building:material``."""
        return self._choose(tags, WALL_TAGS, "wall", "wall", ("wall",))

    def roof(self, tags: Mapping[str, str]) -> MaterialChoice:
        """Material of a building's roof from ``roof:material``."""
        return self._choose(tags, ROOF_TAGS, "roof", "roof", ("roof",))

    def road(self, tags: Mapping[str, str]) -> MaterialChoice:
        """Material of a road from ``surface``, else its ``highway`` class."""
        probe = "footway" if tags.get("highway", "") in FOOT_CLASSES else "road"
        return self._choose(tags, ROAD_TAGS, "", probe, ("road", "ground"))

    def ground(self) -> MaterialChoice:
        """Material of ``ground_000``: the configured ground type where defined, else concrete."""
        wanted = GROUND_MATERIALS[self.ground_kind]
        itu = next((m for m in wanted if self.table.get(m).is_defined_at(self.frequency_hz)), None)
        if itu is None:
            raise FrequencyError(
                f"ground {self.ground_kind!r}: none of {', '.join(wanted)} is defined at "
                f"{_ghz(self.frequency_hz)}",
                hint="choose another --ground or --frequency",
            )
        detail = f"--ground {self.ground_kind} -> {itu} at {_ghz(self.frequency_hz)}"
        if itu != wanted[0]:
            detail += f" ({wanted[0]} is only defined {self.table.get(wanted[0]).describe_bands()})"
        return MaterialChoice(
            spec=RadioMaterialSpec(kind="itu", itu_type=itu, thickness_m=GROUND_THICKNESS_M),
            category="ground",
            provenance=Provenance(
                decided_by="user" if self.ground_from_user else "default",
                rule=f"ground:{self.ground_kind}",
                detail=detail,
            ),
        )
