"""Why a run has no twin-fidelity section: what ``ground_truth/`` holds and what is missing.

The fidelity stage simulates the bundle's true scene, ``ground_truth/scene/`` as a named
scene dir (``scene.json`` + ``meshes/``, docs/bundle-format.md). A bundle may carry other
ground truth (``poses.csv``, ``mesh.ply``: they evaluate the reconstruction) or a Mitsuba
``scene.xml`` without the ``scene.json`` sidecar; :func:`fidelity_skip` says which, for the
report and the console.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path

from scenekit.scan.bundle import GT_DIR

__all__ = ["DOC", "EXPECTED", "FidelitySkip", "fidelity_skip"]

EXPECTED = f"{GT_DIR}/scene/scene.json"
"""The file whose presence turns the ground_truth and fidelity stages on (relative to the bundle)."""
DOC = "docs/bundle-format.md"
MAX_LISTED = 12


@dataclass(frozen=True)
class FidelitySkip:
    """Why fidelity did not run: a one-line ``reason``, what was ``found`` under
    ``ground_truth/`` (bundle-relative, folders end in ``/``), the ``missing`` files and a
    ``hint`` on how to provide them."""

    reason: str
    hint: str
    found: list[str] = field(default_factory=list)
    missing: list[str] = field(default_factory=list)

    def line(self) -> str:
        """``reason; hint`` (how the console prints it)."""
        return f"{self.reason}; {self.hint}"

    def to_json(self) -> dict[str, object]:
        """Plain data for report.json and the stage record."""
        return asdict(self)


def _listing(folder: Path, root: Path) -> list[str]:
    """Entries of ``folder`` and of its sub-folders one level down, relative to ``root``."""
    out: list[str] = []
    try:
        entries = sorted(folder.iterdir(), key=lambda p: p.name)
    except OSError:
        return out
    for p in entries:
        if p.name.startswith("."):
            continue
        rel = p.relative_to(root).as_posix()
        if p.is_dir():
            out.append(rel + "/")
            try:
                kids = sorted(c.name + ("/" if c.is_dir() else "") for c in p.iterdir())
            except OSError:
                kids = []
            out.extend(f"{rel}/{k}" for k in kids if not k.startswith("."))
        else:
            out.append(rel)
    return out


def _convert_hint(src: str) -> str:
    return (
        f"make ground_truth/scene/ a scene dir: `scenekit convert {src} -o NEW_DIR` writes "
        "scene.xml, scene.json and meshes/; put NEW_DIR at BUNDLE/ground_truth/scene"
    )


def fidelity_skip(bundle: Path, *, enabled: bool = True) -> FidelitySkip | None:
    """Why ``scenekit run`` on ``bundle`` skips the fidelity stage, or None when it runs it.

    ``enabled`` is the config's ``fidelity.enabled``.
    """
    bundle = Path(bundle)
    gt = bundle / GT_DIR
    has_expected = (bundle / EXPECTED).is_file()
    found = _listing(gt, bundle) if gt.is_dir() else []
    see = f"see {DOC} (ground_truth/)"
    if not enabled:
        if has_expected:
            return FidelitySkip(
                f"fidelity.enabled = false in the pipeline config ({EXPECTED} is there)",
                "set [fidelity] enabled = true to compare the twin with the ground truth",
                found[:MAX_LISTED],
            )
        return FidelitySkip(
            "fidelity.enabled = false in the pipeline config",
            f"to compare the twin with the truth, enable it and add {EXPECTED}; {see}",
            found[:MAX_LISTED],
            [EXPECTED],
        )
    if has_expected:
        return None
    if not gt.is_dir():
        return FidelitySkip(
            f"no ground truth in the bundle: {bundle.name}/ has no {GT_DIR}/ folder, so there "
            "is nothing to compare the twin with",
            f"add {EXPECTED} (a named scene dir of the true building, with meshes/) to measure "
            f"the twin's fidelity; {see}",
            [],
            [EXPECTED],
        )
    names = set(found)
    shown = found[:MAX_LISTED]
    if len(found) > MAX_LISTED:
        shown.append(f"... ({len(found) - MAX_LISTED} more)")
    held = ", ".join(shown) if shown else "nothing"
    reason = (
        f"ground truth incomplete: {GT_DIR}/ holds {held}, but not {EXPECTED}, "
        "the scene the fidelity stage simulates"
    )
    if f"{GT_DIR}/scene/scene.xml" in names:
        hint = _convert_hint(f"BUNDLE/{GT_DIR}/scene/scene.xml")
    elif f"{GT_DIR}/scene.json" in names:
        hint = "move scene.json, scene.xml and meshes/ from ground_truth/ into ground_truth/scene/"
    elif f"{GT_DIR}/scene.xml" in names:
        hint = _convert_hint(f"BUNDLE/{GT_DIR}/scene.xml")
    else:
        hint = _convert_hint("TRUE_SCENE.xml")
    evaluated = [n for n in ("poses.csv", "mesh.ply") if f"{GT_DIR}/{n}" in names]
    if evaluated:
        hint += (
            f" ({' and '.join(evaluated)} only evaluate the reconstruction: trajectory error, "
            "chamfer distance)"
        )
    return FidelitySkip(reason, f"{hint}; {see}", shown, [EXPECTED])
