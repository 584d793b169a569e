"""Review a scene's materials with a checker, then apply what passes.

1. Group the objects into name classes (:func:`build_classes`).
2. Answer classes from the cache; split the rest into batches (many classes per request;
   a class whose names look like more than names goes alone).
3. Ask the checker per batch; parse and validate each answer as a whole
   (:func:`parse_answer`). A failed or rejected batch changes nothing and is reported.
4. :func:`apply_review` writes proposals whose confidence passes the threshold, with
   provenance, never over a person's decision, and over a rule's (or the source file's)
   only with ``override``.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Literal

from scenekit.materials.checkers.answer import AnswerRejected, Proposal, parse_answer
from scenekit.materials.checkers.base import Checker, CheckerError, FailureKind
from scenekit.materials.checkers.cache import AnswerCache, CacheKey, table_sha256
from scenekit.materials.checkers.classes import (
    MeshLoader,
    NameClass,
    build_classes,
    clean_text,
    mesh_loader,
)
from scenekit.materials.checkers.prompt import PromptTemplates, build_request, load_prompts
from scenekit.materials.itu import ItuTable
from scenekit.materials.rules import NamingRules
from scenekit.scene.model import Provenance, RadioMaterialSpec, Scene, SceneObject

__all__ = [
    "DEFAULT_MIN_CONFIDENCE",
    "ClassResult",
    "Problem",
    "Review",
    "apply_review",
    "plan_batches",
    "review_scene",
]

DEFAULT_MIN_CONFIDENCE = 0.7
MAX_CLASSES_PER_REQUEST = 40
MAX_REQUEST_CHARS = 24_000
"""Budget for the class lines of one request (the rest of the prompt comes on top)."""
PROVENANCE_DETAIL_CHARS = 200
NEVER_OVERRIDE = ("user",)
OVERRIDE_ONLY = ("rule", "evidence", "source")

Status = Literal["proposed", "agrees", "low-confidence", "no-answer", "failed", "not-asked"]


@dataclass
class ClassResult:
    """What happened to one class."""

    cls: NameClass
    status: Status = "no-answer"
    proposal: Proposal | None = None
    cached: bool = False
    batch: int | None = None
    changed: int = 0
    unchanged: int = 0
    kept_rule: int = 0
    kept_user: int = 0

    def as_dict(self) -> dict[str, object]:
        """JSON-ready form for the report."""
        return {
            "id": self.cls.id,
            "stem": self.cls.stem,
            "count": self.cls.count,
            "examples": list(self.cls.examples),
            "current": [label for label, _ in self.cls.materials],
            "decided_by": list(self.cls.decided_by),
            "status": self.status,
            "proposed": self.proposal.as_dict() if self.proposal else None,
            "cached": self.cached,
            "batch": self.batch,
            "changed": self.changed,
            "unchanged": self.unchanged,
            "kept_rule": self.kept_rule,
            "kept_user": self.kept_user,
        }


@dataclass(frozen=True)
class Problem:
    """A batch that produced nothing: which classes, why, and how many requests it took."""

    batch: int
    class_ids: tuple[str, ...]
    kind: FailureKind
    message: str
    attempts: int

    def as_dict(self) -> dict[str, object]:
        """JSON-ready form for the report."""
        return {
            "batch": self.batch,
            "classes": list(self.class_ids),
            "kind": self.kind,
            "message": self.message,
            "attempts": self.attempts,
        }


@dataclass
class Review:
    """The outcome of a review (and, after :func:`apply_review`, of applying it)."""

    checker: str
    model: str
    prompt_version: str
    table_version: str
    table_sha256: str
    frequency_hz: float
    min_confidence: float
    classes: list[ClassResult] = field(default_factory=list)
    problems: list[Problem] = field(default_factory=list)
    batches: int = 0
    cache_hits: int = 0
    applied: bool = False
    override: bool = False

    @property
    def provenance_rule(self) -> str:
        """``<checker>:<model>:<prompt version>``, as recorded in ``scene.json``."""
        return f"{self.checker}:{self.model}:{self.prompt_version}"

    def as_dict(self) -> dict[str, object]:
        """The JSON report."""
        return {
            "checker": self.checker,
            "model": self.model,
            "prompt_version": self.prompt_version,
            "table_version": self.table_version,
            "table_sha256": self.table_sha256,
            "frequency_hz": self.frequency_hz,
            "min_confidence": self.min_confidence,
            "requests": self.batches,
            "cache_hits": self.cache_hits,
            "applied": self.applied,
            "override": self.override,
            "changed_objects": sum(c.changed for c in self.classes),
            "classes": [c.as_dict() for c in self.classes],
            "problems": [p.as_dict() for p in self.problems],
        }

    def to_json(self) -> str:
        """The JSON report as text."""
        return json.dumps(self.as_dict(), indent=2, ensure_ascii=False) + "\n"


def plan_batches(
    classes: Sequence[NameClass],
    max_classes: int = MAX_CLASSES_PER_REQUEST,
    max_chars: int = MAX_REQUEST_CHARS,
) -> list[list[NameClass]]:
    """Split classes into requests: plain ones together, suspicious names one per request."""
    batches: list[list[NameClass]] = []
    alone: list[list[NameClass]] = []
    current: list[NameClass] = []
    size = 0
    for cls in classes:
        if cls.needs_isolation:
            alone.append([cls])
            continue
        line = len(cls.prompt_line()) + 1
        if current and (len(current) >= max_classes or size + line > max_chars):
            batches.append(current)
            current, size = [], 0
        current.append(cls)
        size += line
    if current:
        batches.append(current)
    return batches + alone


def _matches(obj: SceneObject, p: Proposal) -> bool:
    m = obj.material
    return (
        m is not None
        and m.kind == "itu"
        and m.itu_type == p.material
        and m.thickness_m == p.thickness_m
    )


def _judge(result: ClassResult, by_name: dict[str, SceneObject], min_confidence: float) -> None:
    p = result.proposal
    if p is None:
        return
    if all(_matches(by_name[n], p) for n in result.cls.members):
        result.status = "agrees"
    elif p.confidence < min_confidence:
        result.status = "low-confidence"
    else:
        result.status = "proposed"


def review_scene(
    scene: Scene,
    checker: Checker,
    *,
    table: ItuTable,
    rules: NamingRules,
    frequency_hz: float,
    prompts: PromptTemplates | None = None,
    cache: AnswerCache | None = None,
    load_mesh: MeshLoader | None = None,
    min_confidence: float = DEFAULT_MIN_CONFIDENCE,
    max_classes_per_request: int = MAX_CLASSES_PER_REQUEST,
    progress: Callable[[int, int], None] | None = None,
) -> Review:
    """Ask ``checker`` about every name class of ``scene``; nothing is changed here."""
    prompts = prompts or load_prompts()
    review = Review(
        checker=checker.name,
        model=checker.model,
        prompt_version=prompts.version,
        table_version=table.version,
        table_sha256=table_sha256(table),
        frequency_hz=frequency_hz,
        min_confidence=min_confidence,
    )
    classes = build_classes(scene, load_mesh)
    by_name = {o.name: o for o in scene.objects}
    results = {c.id: ClassResult(cls=c) for c in classes}
    review.classes = list(results.values())
    asks = bool(getattr(checker, "asks", True))
    use_cache = cache if getattr(checker, "cacheable", True) else None
    rules_sha = rules.fingerprint()

    def key(cls: NameClass) -> CacheKey:
        return CacheKey(
            prompt_version=prompts.version,
            prompt_sha256=prompts.sha256,
            checker=checker.name,
            model=checker.model,
            endpoint=str(getattr(checker, "url", "")),
            class_text=cls.text(),
            table_version=table.version,
            table_sha256=review.table_sha256,
            rules_sha256=rules_sha,
            frequency_hz=frequency_hz,
        )

    todo: list[NameClass] = []
    for cls in classes:
        res = results[cls.id]
        if not asks or all(d == "user" for d in cls.decided_by):
            res.status = "not-asked"  # rules only, or a person decided every member
            continue
        stored = use_cache.get(key(cls)) if use_cache else None
        if stored is not None:
            try:
                text = json.dumps({"classes": [{**stored, "class_id": cls.id}]})
                res.proposal = parse_answer(text, [cls], table, frequency_hz)[0]
                res.cached = True
                review.cache_hits += 1
                _judge(res, by_name, min_confidence)
                continue
            except AnswerRejected:
                pass  # stale against today's table: ask again
        todo.append(cls)

    batches = plan_batches(todo, max_classes_per_request)
    for n, batch in enumerate(batches, 1):
        if progress is not None:
            progress(n - 1, len(batches))
        review.batches += 1
        ids = tuple(c.id for c in batch)
        for cls in batch:
            results[cls.id].batch = n
        request = build_request(prompts, batch, table, rules, frequency_hz)
        try:
            proposals = parse_answer(checker.ask(request), batch, table, frequency_hz)
        except CheckerError as exc:
            review.problems.append(Problem(n, ids, exc.kind, exc.message, exc.attempts))
            for cls in batch:
                results[cls.id].status = "failed"
            continue
        except AnswerRejected as exc:
            review.problems.append(Problem(n, ids, exc.kind, exc.message, 1))
            for cls in batch:
                results[cls.id].status = "failed"
            continue
        for p in proposals:
            res = results[p.class_id]
            res.proposal = p
            _judge(res, by_name, min_confidence)
            if use_cache is not None:
                use_cache.put(key(res.cls), p.as_dict())
    if progress is not None:
        progress(len(batches), len(batches))
    return review


def apply_review(scene: Scene, review: Review, *, override: bool = False) -> Scene:
    """The scene with every ``proposed`` class's proposal applied (counts go into ``review``).

    A person's decision is never replaced; a rule's or the source file's only with
    ``override``. Objects outside the proposed classes are untouched.
    """
    updates: dict[str, SceneObject] = {}
    by_name = {o.name: o for o in scene.objects}
    for res in review.classes:
        res.changed = res.unchanged = res.kept_rule = res.kept_user = 0
        p = res.proposal
        if res.status != "proposed" or p is None:
            continue
        provenance = Provenance(
            decided_by="checker",
            rule=review.provenance_rule,
            detail=clean_text(p.reason, PROVENANCE_DETAIL_CHARS),
        )
        for name in res.cls.members:
            obj = by_name[name]
            decided = obj.provenance.decided_by if obj.provenance else None
            if decided in NEVER_OVERRIDE:
                res.kept_user += 1
                continue
            if decided in OVERRIDE_ONLY and not override:
                res.kept_rule += 1
                continue
            if _matches(obj, p):
                res.unchanged += 1
                continue
            old = obj.material
            spec = RadioMaterialSpec(
                kind="itu",
                itu_type=p.material,
                thickness_m=p.thickness_m,
                scattering_coefficient=old.scattering_coefficient if old else 0.0,
                xpd_coefficient=old.xpd_coefficient if old else 0.0,
            )
            updates[name] = obj.model_copy(
                update={
                    "material": spec,
                    "category": p.category,
                    "provenance": provenance,
                    "material_name": None,
                }
            )
            res.changed += 1
    review.applied = True
    review.override = override
    objects = tuple(updates.get(o.name, o) for o in scene.objects)
    return scene.model_copy(update={"objects": objects})


def _status_text(res: ClassResult) -> str:
    parts = [res.status + (" (cached)" if res.cached else "")]
    for n, what in (
        (res.changed, "changed"),
        (res.kept_rule, "kept: rule"),
        (res.kept_user, "kept: user"),
    ):
        if n:
            parts.append(f"{n} {what}")
    return ", ".join(parts)


def report_rows(review: Review) -> list[dict[str, object]]:
    """Rows for the human table: class, count, current -> proposed, confidence, reason."""
    rows = []
    for res in review.classes:
        p = res.proposal
        rows.append(
            {
                "class": clean_text(res.cls.stem, 60),
                "count": res.cls.count,
                "current": ", ".join(label for label, _ in res.cls.materials),
                "proposed": f"{p.material} {p.thickness_m:g} m" if p else "",
                "confidence": f"{p.confidence:.2f}" if p else "",
                "status": _status_text(res),
                "reason": p.reason if p else "",
            }
        )
    return rows


def review_and_apply(
    scene: Scene,
    checker: Checker,
    *,
    table: ItuTable,
    rules: NamingRules,
    frequency_hz: float,
    meshes: Mapping[str, object],
    min_confidence: float = DEFAULT_MIN_CONFIDENCE,
    override: bool = False,
    cache: AnswerCache | None = None,
    progress: Callable[[int, int], None] | None = None,
    apply: bool = True,
) -> tuple[Scene, Review]:
    """The one checker workflow of ``materials check`` and ``scenekit run``: review ``scene``
    class by class at ``frequency_hz`` [Hz] (:func:`review_scene`, mesh hints from
    ``meshes``), then, with ``apply``, apply the proposals at or above ``min_confidence``
    (:func:`apply_review`). Returns the (new) scene and the review."""
    review = review_scene(
        scene,
        checker,
        table=table,
        rules=rules,
        frequency_hz=frequency_hz,
        cache=cache,
        load_mesh=mesh_loader(meshes),
        min_confidence=min_confidence,
        progress=progress,
    )
    if not apply:  # a dry run: the review says what would change, nothing is applied
        return scene, review
    return apply_review(scene, review, override=override), review
