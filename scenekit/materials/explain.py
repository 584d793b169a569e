"""Why an object got its material: the decision, the rule, the evidence, the checker's reason."""

from __future__ import annotations

import difflib
from typing import Any

from scenekit.errors import ScenekitError
from scenekit.materials.rules import NamingRules
from scenekit.scene.model import Scene

__all__ = ["explain_object"]


def explain_object(scene: Scene, name: str, rules: NamingRules | None = None) -> dict[str, Any]:
    """Everything scene.json says about ``name``'s material, plus its rule from ``rules``.

    Raises :class:`ScenekitError` (with the closest names) when the scene has no such object.
    """
    names = scene.names()
    if name not in names:
        close = difflib.get_close_matches(name, names, n=3)
        raise ScenekitError(
            f"no object {name!r} in the scene ({len(names)} objects)",
            hint=f"did you mean {', '.join(close)}?" if close else "list them in scene.json",
        )
    obj = scene.object(name)
    out: dict[str, Any] = {
        "object": obj.name,
        "category": obj.category,
        "material": obj.material.model_dump(exclude_none=True) if obj.material else None,
        "decided_by": obj.provenance.decided_by if obj.provenance else None,
        "rule": obj.provenance.rule if obj.provenance else None,
        "why": obj.provenance.detail if obj.provenance else "",
        "evidence": obj.evidence.model_dump(exclude_none=True) if obj.evidence else {},
    }
    if rules is not None and obj.provenance is not None and obj.provenance.rule:
        try:
            rule = rules.get(obj.provenance.rule)
        except KeyError:
            rule = None
        if rule is not None:
            out["rule_detail"] = {
                "description": rule.description,
                "when": rule.when.content() if rule.when else None,
                "materials": list(rule.materials),
                "thickness_m": rule.thickness_m,
                "source": rule.source,
            }
    return out
