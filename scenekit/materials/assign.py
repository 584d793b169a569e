"""Batch material assignment by naming-convention rules, with provenance."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from scenekit.materials.itu import ItuTable
from scenekit.materials.rules import NamingRule, NamingRules
from scenekit.scene.model import Provenance, RadioMaterialSpec, Scene, SceneObject

PROTECTED = ("user", "checker")
"""Decisions a rule never overrides unless forced."""


@dataclass
class AssignResult:
    """The new scene and what happened to each object."""

    scene: Scene
    assigned: list[tuple[str, str, str]] = field(default_factory=list)  # (object, rule id, label)
    unchanged: list[str] = field(default_factory=list)  # already as the rule says
    kept: list[str] = field(default_factory=list)  # protected decisions left alone
    unmatched: list[str] = field(default_factory=list)
    no_valid_material: list[tuple[str, str]] = field(default_factory=list)  # (object, rule id)


def slab_thickness(obj: SceneObject, rule: NamingRule) -> tuple[float, str]:
    """The slab thickness [m] an object gets from ``rule``, and why ("" when it is the rule's).

    A thickness measured from both faces or the openings' reveals (``obj.evidence``) beats a
    default or ``[site]`` rule's typical value; a user's own rule says what it wants
    explicitly, so its thickness beats the measurement.
    """
    measured = obj.evidence.measured_thickness_m if obj.evidence else None
    if measured is None:
        return rule.thickness_m, ""
    if not rule.measured_thickness_wins:
        return rule.thickness_m, (
            f"thickness {rule.thickness_m:g} m from the user rule "
            f"(overrides the measured {measured:.3f} m)"
        )
    how = obj.evidence.thickness_measured_by if obj.evidence else ""
    return round(measured, 4), (
        f"thickness {measured:.3f} m measured {how} "
        f"(the rule's default {rule.thickness_m:g} m not used)"
    )


def assign_materials(
    scene: Scene,
    rules: NamingRules,
    table: ItuTable,
    frequency_hz: float,
    *,
    force: bool = False,
    only_unassigned: bool = False,
    keep: tuple[str, ...] = (),
) -> AssignResult:
    """Give every object whose name matches a rule that rule's material and thickness.

    The first material of the rule that is defined at ``frequency_hz`` [Hz] is used. Objects
    decided by a person or a checker are kept unless ``force``; with ``only_unassigned``
    only objects without a material (or with a ``default`` one) are touched; objects decided
    by one of ``keep`` (e.g. ``("source",)``: a ground truth's own materials) are never
    touched. Running it again on its own output changes nothing.
    """
    result = AssignResult(scene=scene)
    objects: list[SceneObject] = []
    for obj in scene.objects:
        match = rules.match(obj.name, obj.evidence)
        decided = obj.provenance.decided_by if obj.provenance else None
        if match is None:
            result.unmatched.append(obj.name)
            objects.append(obj)
            continue
        if (
            decided in keep
            or (decided in PROTECTED and not force)
            or (only_unassigned and obj.material is not None and decided != "default")
        ):
            result.kept.append(obj.name)
            objects.append(obj)
            continue
        rule = match.rule
        itu_type = rule.material_at(frequency_hz, table)
        if itu_type is None:
            result.no_valid_material.append((obj.name, rule.id))
            objects.append(obj)
            continue
        old = obj.material
        thickness, why = slab_thickness(obj, rule)
        spec = RadioMaterialSpec(
            kind="itu",
            itu_type=itu_type,
            thickness_m=thickness,
            scattering_coefficient=old.scattering_coefficient if old else 0.0,
            xpd_coefficient=old.xpd_coefficient if old else 0.0,
        )
        by_evidence = rule.when is not None and obj.evidence is not None
        because = (
            f" and evidence {rule.when.describe(obj.evidence)}"
            if rule.when is not None and obj.evidence is not None
            else ""
        )
        provenance = Provenance(
            decided_by="evidence" if by_evidence else "rule",
            rule=rule.id,
            detail=f"name matches /{match.pattern}/{because} ({Path(rule.source).name}); "
            f"{itu_type} is the rule's first material valid at {frequency_hz / 1e9:g} GHz"
            + (f"; {why}" if why else "")
            + (
                f"; geometry inferred: {obj.evidence.inferred}"
                if obj.evidence and obj.evidence.inferred
                else ""
            ),
        )
        new = obj.model_copy(
            update={
                "material": spec,
                "category": rules.category_of(obj.name, obj.evidence) or rule.category,
                "provenance": provenance,
                "material_name": None,
            }
        )
        if new == obj:
            result.unchanged.append(obj.name)
        else:
            result.assigned.append((obj.name, rule.id, spec.label()))
        objects.append(new)
    result.scene = scene.model_copy(update={"objects": tuple(objects)})
    return result


def assign_scene_dir(
    src: Path,
    out: Path,
    *,
    rules: list[Path] | None = None,
    frequency_hz: float = 3.5e9,
    force: bool = False,
    only_unassigned: bool = False,
) -> AssignResult:
    """The ``materials assign`` use case: read ``src`` (a scene dir or Mitsuba XML), assign by
    naming rules (``rules`` files first, then the defaults) at ``frequency_hz`` [Hz], check
    every material (:func:`scenekit.materials.validity.check_scene_materials`) and write the
    scene dir ``out`` (all or nothing; ``out`` may be ``src``). Raises before writing when an
    object is left without a material."""
    from scenekit.errors import ScenekitError
    from scenekit.materials.itu import load_itu_table
    from scenekit.materials.rules import load_naming_rules
    from scenekit.materials.validity import check_scene_materials
    from scenekit.scene.from_xml import load_scene_input
    from scenekit.scene.scenedir import write_scene_dir

    table = load_itu_table()
    naming = load_naming_rules(list(rules or []), table=table)
    scene, meshes = load_scene_input(src)
    result = assign_materials(
        scene, naming, table, frequency_hz, force=force, only_unassigned=only_unassigned
    )
    still = [o.name for o in result.scene.objects if o.material is None]
    if still:
        raise ScenekitError(
            f"{len(still)} objects still have no material: {', '.join(still[:8])}",
            path=src,
            hint="add a rule for them with --rules FILE",
        )
    check_scene_materials(result.scene, table, frequency_hz, source=src)
    same_place = Path(out).resolve() == Path(src).resolve()
    write_scene_dir(result.scene, meshes, out, overwrite=force or same_place)
    return result
