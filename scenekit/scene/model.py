"""The scene model: named objects, each with a mesh, a category and a radio material.

This is what ``scene.json`` holds next to ``scene.xml``. Each object carries its full
material assignment (ITU type or custom values, thickness) and the provenance of that
choice: which rule, checker or person decided it, and why, plus the *evidence* a
reconstruction measured about it (a wall's thickness from its two faces), which material
assignment keeps unless a user rule says otherwise.
"""

from __future__ import annotations

import re
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

SCHEMA_VERSION = 2
"""2: objects carry ``evidence`` (measured properties)."""

NAME_PATTERN = re.compile(r"^[^\x00-\x1f/\\:*?\"<>|]{1,200}$")
"""Object names must be usable as file names (``meshes/<name>.ply``) on every OS."""

DecidedBy = Literal["source", "rule", "evidence", "checker", "user", "default"]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class RadioMaterialSpec(_Strict):
    """A Sionna RT radio material: an ITU-R P.2040 type, custom values, or an absorber."""

    kind: Literal["itu", "custom", "absorber"] = "itu"
    itu_type: str | None = None
    thickness_m: float = Field(0.1, gt=0, description="slab thickness [m]")
    relative_permittivity: float | None = Field(None, ge=1, description="eps_r (custom only)")
    conductivity_s_per_m: float | None = Field(None, ge=0, description="sigma [S/m] (custom only)")
    scattering_coefficient: float = Field(0.0, ge=0, le=1)
    xpd_coefficient: float = Field(0.0, ge=0, le=1)
    color: tuple[float, float, float] | None = None

    @model_validator(mode="after")
    def _kind_fields(self) -> RadioMaterialSpec:
        if self.kind == "itu" and not self.itu_type:
            raise ValueError("an ITU material needs itu_type")
        if self.kind != "itu" and self.itu_type:
            raise ValueError(f"itu_type is only for kind 'itu', not {self.kind!r}")
        if self.kind == "custom" and self.relative_permittivity is None:
            raise ValueError("a custom material needs relative_permittivity")
        if self.kind != "custom" and (
            self.relative_permittivity is not None or self.conductivity_s_per_m is not None
        ):
            raise ValueError("permittivity/conductivity are only for kind 'custom'")
        return self

    def label(self) -> str:
        """Short human label, e.g. ``concrete 0.2 m``."""
        what = self.itu_type if self.kind == "itu" else self.kind
        return f"{what} {self.thickness_m:g} m"


class Provenance(_Strict):
    """Who decided an object's material, and why."""

    decided_by: DecidedBy
    rule: str | None = None  # rule id, checker name, or source bsdf id
    detail: str = ""


class Evidence(_Strict):
    """What a reconstruction measured about an object (scene.json only; Sionna never reads it)."""

    thickness_m: float | None = Field(
        None, gt=0, le=10, description="thickness between the object's two faces [m]"
    )
    both_faces: bool = Field(
        False, description="both faces were seen, so thickness_m is a measurement, not a default"
    )
    thickness_from: Literal["faces", "reveals"] | None = Field(
        None,
        description="how thickness_m was measured: between the two faces seen, or (seen from "
        "one side) as the depth of its openings' deepest jamb; None: a default unless both_faces",
    )
    inferred: str | None = Field(
        None, description="why the object's geometry is inferred rather than observed"
    )
    exterior: bool | None = Field(
        None, description="the wall bounds the building (observed floor on one side only)"
    )
    height_m: float | None = Field(None, ge=0, description="floor to ceiling where it stands [m]")
    area_m2: float | None = Field(None, ge=0, description="surface area, openings cut out [m^2]")
    openings: int | None = Field(None, ge=0, description="windows and doors cut into it")
    intensity_rel: float | None = Field(
        None,
        ge=0,
        description="median LiDAR return intensity, incidence-corrected, relative to the "
        "median over the building's walls (1.0 = average)",
    )
    intensity_rel_p10: float | None = Field(None, ge=0, description="10th percentile of the same")
    intensity_rel_p90: float | None = Field(None, ge=0, description="90th percentile of the same")
    rooms: tuple[str, ...] | None = Field(
        None,
        description="the rooms on either side of a wall, named by their ceiling objects "
        "(two: a partition between them; one: it bounds that room only)",
    )

    @property
    def measured_thickness_m(self) -> float | None:
        """The thickness [m] when it was measured (from both faces or its openings' reveals),
        else None."""
        return self.thickness_m if self.both_faces or self.thickness_from else None

    @property
    def thickness_measured_by(self) -> str:
        """How the thickness was measured, in words ("" when it was not)."""
        if self.both_faces or self.thickness_from == "faces":
            return "from both faces"
        return "from its openings' reveals" if self.thickness_from == "reveals" else ""


class SceneObject(_Strict):
    """One named object of the scene (one shape in ``scene.xml``, one mesh file)."""

    name: str
    mesh: str = Field(description="mesh path relative to the scene folder (POSIX)")
    category: str | None = None
    material: RadioMaterialSpec | None = None
    material_name: str | None = Field(None, description="preferred bsdf id in scene.xml")
    provenance: Provenance | None = None
    evidence: Evidence | None = None

    @field_validator("name")
    @classmethod
    def _name_ok(cls, value: str) -> str:
        if not NAME_PATTERN.match(value) or value in (".", "..") or value != value.strip():
            raise ValueError(
                f'object name {value!r} cannot be a file name (no / \\ : * ? " < > | '
                "or control characters, no surrounding spaces)"
            )
        return value


class GeoOrigin(_Strict):
    """Where the scene's local frame sits on Earth (WGS84).

    The scene's x, y, z [m] are east, north and up of this point, in the local tangent
    plane (East-North-Up); ``height_m`` is the origin's height above the WGS84 ellipsoid.
    """

    lat_deg: float = Field(ge=-90, le=90, description="latitude of the origin [deg]")
    lon_deg: float = Field(ge=-180, le=180, description="longitude of the origin [deg]")
    height_m: float = Field(0.0, description="ellipsoidal height of the origin [m]")
    frame: Literal["enu"] = "enu"


class Scene(_Strict):
    """A scene: its objects in order, and where it came from."""

    schema_version: int = SCHEMA_VERSION
    generator: str = ""
    source: str | None = None
    geo_origin: GeoOrigin | None = None
    objects: tuple[SceneObject, ...] = ()

    @field_validator("schema_version")
    @classmethod
    def _known_version(cls, value: int) -> int:
        if value > SCHEMA_VERSION:
            raise ValueError(
                f"scene.json schema_version {value} is newer than this scenekit reads "
                f"({SCHEMA_VERSION}); upgrade scenekit"
            )
        return SCHEMA_VERSION  # older versions are subsets of this one: read and upgraded

    @model_validator(mode="after")
    def _unique_names(self) -> Scene:
        seen: set[str] = set()
        for obj in self.objects:
            if obj.name in seen:
                raise ValueError(f"duplicate object name {obj.name!r}")
            seen.add(obj.name)
        return self

    def object(self, name: str) -> SceneObject:
        """The object called ``name`` (KeyError if absent)."""
        for obj in self.objects:
            if obj.name == name:
                return obj
        raise KeyError(name)

    def names(self) -> list[str]:
        """Object names in scene order."""
        return [o.name for o in self.objects]
