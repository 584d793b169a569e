"""Evidence conditions of a material rule: ``when = { exterior = false, thickness_max_m = 0.16 }``.

A rule with a ``when`` table matches an object only if its name matches one of the rule's
patterns **and** the object's :class:`~scenekit.scene.model.Evidence` (what a reconstruction
measured) satisfies every condition given. An object without that evidence (a Blender
export, a wall seen from one side when a thickness is asked for) never matches, so the
next rule decides: naming rules stay first wherever a name is informative, and evidence
decides where the name is only ``wall_###``.

Fields (all optional; the ones given must all hold):

- ``exterior`` (bool): the wall bounds the building (observed floor on one side only).
- ``both_faces`` (bool): both faces were seen.
- ``thickness_min_m`` / ``thickness_max_m`` [m]: the thickness *measured* from both faces,
  or, for a wall seen from one side, its openings' deepest jamb. That is a lower bound (a
  window's frame may hide the rest of its jamb), so it can show a minimum, never a maximum.
- ``intensity_min`` / ``intensity_max``: the relative, incidence-corrected LiDAR intensity
  (1.0 = the building's walls on average).
- ``height_min_m`` / ``height_max_m`` [m]: floor to ceiling where it stands.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field

from scenekit.scene.model import Evidence

__all__ = ["EvidenceCondition"]


class EvidenceCondition(BaseModel):
    """What an object's evidence must show for a rule to apply (see the module docstring)."""

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)

    exterior: bool | None = None
    both_faces: bool | None = None
    thickness_min_m: float | None = Field(None, ge=0, allow_inf_nan=False)
    thickness_max_m: float | None = Field(None, gt=0, allow_inf_nan=False)
    intensity_min: float | None = Field(None, ge=0, allow_inf_nan=False)
    intensity_max: float | None = Field(None, gt=0, allow_inf_nan=False)
    height_min_m: float | None = Field(None, ge=0, allow_inf_nan=False)
    height_max_m: float | None = Field(None, gt=0, allow_inf_nan=False)

    def _checks(self, ev: Evidence) -> list[tuple[bool, str]]:
        """(holds, description) of every condition given."""
        out: list[tuple[bool, str]] = []
        flags: tuple[tuple[str, bool | None], ...] = (
            ("exterior", ev.exterior),
            ("both_faces", ev.both_faces),
        )
        for key, flag in flags:
            want = getattr(self, key)
            if want is not None:
                out.append((flag is want, f"{key}={str(flag).lower()}"))
        for name, value, unit in (
            ("thickness", ev.measured_thickness_m, " m"),
            ("intensity", ev.intensity_rel, ""),
            ("height", ev.height_m, " m"),
        ):
            suffix = "_m" if unit else ""
            lo = getattr(self, f"{name}_min{suffix}")
            hi = getattr(self, f"{name}_max{suffix}")
            if lo is None and hi is None:
                continue
            if value is None:
                out.append((False, f"{name} unknown"))
                continue
            if name == "thickness" and hi is not None and ev.thickness_from == "reveals":
                out.append((False, f"thickness >= {value:.3g} m (its reveals) not <= {hi:g}"))
                continue
            ok = (lo is None or value >= lo) and (hi is None or value <= hi)
            bounds = " and ".join(
                b
                for b in (
                    f">= {lo:g}" if lo is not None else "",
                    f"<= {hi:g}" if hi is not None else "",
                )
                if b
            )
            out.append((ok, f"{name} {value:.3g}{unit} {bounds}"))
        return out

    def holds(self, evidence: Evidence | None) -> bool:
        """Whether ``evidence`` satisfies every condition (False without evidence)."""
        if evidence is None:
            return False
        return all(ok for ok, _ in self._checks(evidence))

    def describe(self, evidence: Evidence) -> str:
        """The conditions with the evidence's values, e.g. ``exterior=false, thickness 0.122 m <= 0.16``."""
        return ", ".join(text for _, text in self._checks(evidence))

    def content(self) -> dict[str, object]:
        """The conditions given, as plain data (for fingerprints)."""
        return self.model_dump(exclude_none=True)
