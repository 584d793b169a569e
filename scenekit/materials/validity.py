"""One rule, one home: every ITU material a scene uses exists and is defined at the carrier
*and* at 3.5 GHz (:data:`~scenekit.materials.itu.DEFAULT_FREQUENCY_HZ`), where Sionna RT 2.2
evaluates every material while it loads XML. ``convert``, ``simulate``, ``materials assign``
and lint (SK201/SK202) all apply this rule; this is the version that raises.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from scenekit.errors import FrequencyError, MaterialError
from scenekit.materials.itu import DEFAULT_FREQUENCY_HZ, ItuTable
from scenekit.scene.model import Scene

__all__ = ["check_scene_materials"]


def check_scene_materials(
    scene: Scene,
    table: ItuTable,
    frequency_hz: float,
    *,
    source: Path | None = None,
    lines: Mapping[str, int] | None = None,
    require_material: bool = True,
) -> None:
    """Raise one error naming every offending material, its objects and its bands.

    ``frequency_hz`` [Hz] is the carrier; ``source``/``lines`` (object name -> the XML line
    of its material) place the error in the file it came from. Objects without a material
    are an error unless ``require_material`` is off (they get one later).
    """
    lines = lines or {}
    missing = [o.name for o in scene.objects if o.material is None]
    if missing and require_material:
        raise MaterialError(
            f"{len(missing)} objects have no radio material: {', '.join(missing[:5])}"
            + (" ..." if len(missing) > 5 else ""),
            path=source,
            hint="run `scenekit materials assign` on the scene dir first",
        )
    by_material: dict[str, list[str]] = {}
    for obj in scene.objects:
        spec = obj.material
        if spec is None or spec.kind != "itu":
            continue
        try:
            table.get(spec.itu_type or "")
        except MaterialError as exc:  # add where it was found; keep the did-you-mean
            raise MaterialError(
                f'object "{obj.name}": {exc.message}',
                path=source,
                line=lines.get(obj.name),
                hint=exc.hint,
            ) from None
        by_material.setdefault(spec.itu_type or "", []).append(obj.name)
    checks = [(frequency_hz, "the carrier")]
    if frequency_hz != DEFAULT_FREQUENCY_HZ:
        checks.append((DEFAULT_FREQUENCY_HZ, "load time"))
    for frequency_hz, when in checks:
        bad = [m for m in by_material if not table.get(m).is_defined_at(frequency_hz)]
        if not bad:
            continue
        parts = []
        for name in bad:
            objs = by_material[name]
            shown = ", ".join(objs[:3]) + (f" +{len(objs) - 3} more" if len(objs) > 3 else "")
            parts.append(
                f'"{name}" is not defined at {frequency_hz / 1e9:g} GHz (objects {shown}; '
                f"valid {table.get(name).describe_bands()})"
            )
        load = frequency_hz == DEFAULT_FREQUENCY_HZ
        raise FrequencyError(
            f"ITU materials undefined at {frequency_hz / 1e9:g} GHz ({when}): "
            + "; ".join(parts)
            + (
                ". Sionna RT 2.2 evaluates ITU materials at 3.5 GHz when it loads XML"
                if load
                else ""
            ),
            path=source,
            line=lines.get(by_material[bad[0]][0]),
            hint="change the frequency, or reassign those objects "
            "(`scenekit materials assign --force`) or give them a custom radio-material",
        )
