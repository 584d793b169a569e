"""Stage keys and stamps: what decides a stage's output, and whether a later run may skip it.

Every stage finishes by writing ``OUT/stamps/<stage>.json`` with its key: the sha256 of its
inputs (the upstream keys, its config section, the files it reads, the code it runs). A later
run skips a stage whose key is unchanged and whose output is present.
"""

from __future__ import annotations

import functools
import hashlib
import json
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from scenekit.errors import ScenekitError

__all__ = [
    "BACKEND_STAGES",
    "DEPENDS",
    "RUN_JSON",
    "STAGES",
    "STAGE_CODE",
    "STAGE_DATA",
    "STAMP_DIR",
    "Ledger",
    "ProgressCallback",
    "ProgressEvent",
    "StageRecord",
    "code_sha256",
    "read_json",
    "stage_key",
    "tree_sha256",
    "write_json",
]

STAGES = (
    "reconstruct",
    "materials",
    "lint",
    "simulate",
    "ground_truth",
    "fidelity",
    "report",
)
# a stage is redone when one of these ran in the same call (or its own key changed)
DEPENDS: dict[str, tuple[str, ...]] = {
    "reconstruct": (),
    "materials": ("reconstruct",),
    "lint": ("materials",),
    "simulate": ("materials",),
    "ground_truth": (),
    "fidelity": ("simulate", "ground_truth"),
    "report": STAGES[:-1],
}
STAMP_DIR = "stamps"
RUN_JSON = "pipeline.json"
"""The file that marks a folder as a run folder (version, bundle, resolved config)."""

# the scenekit code each stage runs (relative to the package): part of its key, so a
# changed implementation redoes the stage even at the same version number
STAGE_CODE: dict[str, tuple[str, ...]] = {
    # reconstruct also names and assigns materials (export), so it runs materials/ and scene/
    "reconstruct": ("scan", "materials", "scene", "errors.py"),
    "materials": ("materials", "scene", "errors.py"),
    "lint": ("lint", "materials", "scene"),
    "simulate": ("rt", "dataset", "materials", "scene"),
    "ground_truth": ("materials", "scene", "rt", "dataset"),
    "fidelity": ("fidelity.py", "dataset"),
    "report": ("report", "fidelity.py", "dataset"),
}

# the shipped data each stage reads (the ITU table, naming rules, checker prompts)
STAGE_DATA: dict[str, tuple[str, ...]] = {
    "reconstruct": ("material_tables",),
    "materials": ("material_tables", "prompts"),
    "lint": ("material_tables",),
    "simulate": ("material_tables",),
    "ground_truth": ("material_tables",),
}

# stages whose output depends on the ray tracer: its versions and the variant (CPU/GPU)
BACKEND_STAGES = ("simulate", "ground_truth")

_PACKAGE = Path(__file__).resolve().parents[1]
"""The installed ``scenekit`` package, which ``STAGE_CODE`` paths are relative to."""


def tree_sha256(root: Path, *, skip: tuple[str, ...] = ()) -> str:
    """sha256 over every file under ``root`` (relative POSIX path + content), sorted.

    Names starting with ``.`` (temporary files) and top-level entries in ``skip`` are left out.
    """
    h = hashlib.sha256()
    root = Path(root)
    files = sorted(
        p
        for p in root.rglob("*")
        if p.is_file()
        and not any(part.startswith(".") for part in p.relative_to(root).parts)
        and p.relative_to(root).parts[0] not in skip
    )
    for p in files:
        rel = p.relative_to(root).as_posix().encode()
        h.update(len(rel).to_bytes(4, "little") + rel)
        with p.open("rb") as fh:
            for chunk in iter(lambda: fh.read(1 << 20), b""):
                h.update(chunk)
        h.update(b"\0")
    return h.hexdigest()


def _backend_identity() -> str:
    """Installed sionna-rt / mitsuba / drjit versions and the variant a run would use."""
    import importlib.metadata

    from scenekit.rt.backend import choose_variant

    parts = []
    for dist in ("sionna-rt", "mitsuba", "drjit"):
        try:
            parts.append(f"{dist}={importlib.metadata.version(dist)}")
        except importlib.metadata.PackageNotFoundError:
            parts.append(f"{dist}=absent")
    try:
        parts.append(f"variant={choose_variant().variant}")
    except ScenekitError as exc:  # the stage itself will fail with this message
        parts.append(f"variant=error:{exc.message}")
    return ";".join(parts)


@functools.cache
def code_sha256(stage: str) -> str:
    """sha256 of everything besides its inputs that decides stage ``stage``'s output.

    The scenekit source files it runs (``*.py``, sorted), the shipped tables and prompts it
    reads, and for the ray-tracing stages the backend versions and variant.
    """
    from scenekit.resources import material_tables_dir, prompts_dir

    h = hashlib.sha256()
    for part in STAGE_CODE[stage]:
        p = _PACKAGE / part
        files = [p] if p.is_file() else sorted(p.rglob("*.py"))
        for f in files:
            h.update(f.relative_to(_PACKAGE).as_posix().encode() + b"\0" + f.read_bytes() + b"\0")
    folders = {"material_tables": material_tables_dir, "prompts": prompts_dir}
    for name in STAGE_DATA.get(stage, ()):
        folder = folders[name]()
        for f in sorted(folder.glob("*")):
            if f.is_file():
                h.update(f"{name}/{f.name}".encode() + b"\0" + f.read_bytes() + b"\0")
    if stage in BACKEND_STAGES:
        h.update(_backend_identity().encode())
    return h.hexdigest()


def stage_key(*parts: str) -> str:
    """sha256 of ``parts``, each length-prefixed (so no two part lists collide)."""
    h = hashlib.sha256()
    for p in parts:
        b = p.encode()
        h.update(len(b).to_bytes(8, "little") + b)
    return h.hexdigest()


def write_json(path: Path, data: Any) -> None:
    """``data`` as indented JSON at ``path``, atomically (parents created)."""
    from scenekit.atomic import write_text_atomic

    path.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomic(path, json.dumps(data, indent=1, sort_keys=False, default=str) + "\n")


def read_json(path: Path) -> Any:
    """The JSON at ``path``, or None when it is missing or unreadable."""
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


@dataclass
class StageRecord:
    """How one stage went: ``status`` ran | skipped | cached | off, its key and time [s]."""

    name: str
    status: str
    key: str = ""
    seconds: float = 0.0
    detail: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class ProgressEvent:
    """One progress report: stage ``index`` of ``n_stages`` (1-based), a sub-step, done/total.

    ``status`` is ``start``, ``step``, ``done``, ``skipped`` (up to date) or ``off``;
    ``seconds`` is the stage's run time [s] (``done``; ``skipped``: when it last ran).
    """

    stage: str
    index: int
    n_stages: int
    status: str
    step: str = ""
    done: int = 0
    total: int = 0
    seconds: float = 0.0


ProgressCallback = Callable[[ProgressEvent], None]


class Ledger:
    """The stamps of one run folder and the records of this call: decides run or skip."""

    def __init__(
        self, out: Path, force: tuple[str, ...], progress: ProgressCallback | None
    ) -> None:
        self.stamps = out / STAMP_DIR
        self.force = force
        self.records: list[StageRecord] = []
        self.keys: dict[str, str] = {}
        self._emit: ProgressCallback = progress or (lambda e: None)

    def _event(self, name: str, status: str, **kw: Any) -> None:
        self._emit(ProgressEvent(name, STAGES.index(name) + 1, len(STAGES), status, **kw))

    @contextmanager
    def stage(self, name: str, key: str, marker: Path) -> Iterator[StageRecord | None]:
        """Yields None when stage ``name`` is up to date (same key, ``marker`` present, no
        upstream stage ran), else a record to fill; the stamp is written when it finishes."""
        self.keys[name] = key
        stamp = self.stamps / f"{name}.json"
        old = read_json(stamp)
        upstream_ran = any(r.name in DEPENDS[name] and r.status == "ran" for r in self.records)
        if (
            name not in self.force
            and not upstream_ran
            and isinstance(old, dict)
            and old.get("key") == key
            and marker.exists()
        ):
            rec = StageRecord(
                name, "skipped", key, float(old.get("seconds", 0.0)), old.get("detail", {})
            )
            self.records.append(rec)
            self._event(name, "skipped", seconds=rec.seconds)
            yield None
            return
        stamp.unlink(missing_ok=True)
        self._event(name, "start")
        rec = StageRecord(name, "ran", key)
        t0 = time.perf_counter()
        yield rec
        rec.seconds = time.perf_counter() - t0
        write_json(stamp, {"stage": name, "key": key, "seconds": rec.seconds, "detail": rec.detail})
        self.records.append(rec)
        self._event(name, "done", seconds=rec.seconds)

    def off(self, name: str, detail: dict[str, Any] | None = None) -> None:
        """Record stage ``name`` as not applicable to this run (``detail`` says why)."""
        self.records.append(StageRecord(name, "off", detail=detail or {}))
        self._event(name, "off")

    def stepper(self, name: str) -> Callable[[str, int, int], None]:
        """A ``(label, done, total)`` callback reporting sub-steps of stage ``name``."""

        def step(label: str, done: int, total: int) -> None:
            self._event(name, "step", step=label, done=done, total=total)

        return step

    def timings(self) -> dict[str, float]:
        """Run time [s] of every stage that ran or was up to date so far."""
        return {r.name: r.seconds for r in self.records if r.status in ("ran", "skipped")}
