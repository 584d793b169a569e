"""The end-to-end run behind ``scenekit run``: scan bundle -> twin -> dataset -> fidelity -> report.

Stages, in order (each writes into the run folder ``OUT``)::

    reconstruct   OUT/reconstruct/      scene dir + trajectory.csv, plan.png, report.json
    materials     OUT/twin/             the digital twin: rules (+ optional checker) at the carrier
    lint          OUT/lint.json         stops the run when the twin has lint errors
    simulate      OUT/dataset/          channel dataset of the twin (scenekit simulate)
    ground_truth  OUT/ground_truth/     GT scene (its true materials; rules for the rest) + dataset
    fidelity      OUT/fidelity/         twin-vs-GT metrics + plots (bundles with GT only)
    report        OUT/report.html, OUT/report.json

Every stage finishes by writing ``OUT/stamps/<stage>.json`` with a key: the sha256 of its
inputs (the upstream keys, its config section, the files it reads). A later run skips a
stage whose key is unchanged and whose output is present, so re-running with nothing
changed only hashes the bundle and reads the stamps.
"""

from __future__ import annotations

import difflib
import functools
import hashlib
import json
import shutil
import time
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from scenekit.dataset.layout import MANIFEST
from scenekit.errors import ConfigError, OutputExistsError, ScenekitError
from scenekit.materials.checkers.base import CheckerConfig
from scenekit.rt.config import SimulationConfig
from scenekit.scan.config import ReconstructConfig
from scenekit.tomlfile import key_path, load_config_mapping

__all__ = [
    "STAGES",
    "DevicesStage",
    "FidelityStage",
    "LintFailedError",
    "LintStage",
    "MaterialsStage",
    "PipelineConfig",
    "PipelineResult",
    "ProgressEvent",
    "ReportStage",
    "StageRecord",
    "load_pipeline_config",
    "parse_pipeline_config",
    "run",
    "tree_sha256",
]

PIPELINE_SCHEMA_VERSION = 1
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


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class MaterialsStage(_Section):
    """Material assignment of the twin (and of the GT scene, so both use the same rules)."""

    rules: list[Path] = Field(
        default_factory=list, description="extra naming-rules TOML files (relative to the config)"
    )
    default_rules: bool = Field(True, description="also use scenekit's default naming rules")
    checker: CheckerConfig | None = Field(
        None, description="optional checker reviewing the twin's materials (None: rules only)"
    )
    min_confidence: float = Field(0.7, ge=0, le=1, description="apply proposals at least this sure")
    override: bool = Field(False, description="let checker proposals replace rule decisions")


class LintStage(_Section):
    """``scenekit lint`` of the twin at the carrier frequency."""

    ignore: list[str] = Field(default_factory=list, description="rule codes or names to ignore")
    fail_on: Literal["error", "warning"] = Field(
        "error", description="stop the run on findings at or above this level"
    )
    check_mesh_data: bool = True


class DevicesStage(_Section):
    """Receiver placement checks shared by the twin and the ground-truth simulation."""

    drop_inside: bool = Field(
        True,
        description="drop grid/point receivers inside a closed object of the twin or the GT "
        "scene (reconstructed clutter is unpredictable); False: such receivers are an error",
    )


class FidelityStage(_Section):
    """Twin vs ground truth (only when the bundle has ``ground_truth/scene``)."""

    enabled: bool = True
    top_k: int = Field(3, ge=1, le=64, description="top-k beam agreement")


class ReportStage(_Section):
    """``report.html`` (self-contained) and ``report.json``."""

    enabled: bool = True
    cir_receivers: int = Field(4, ge=1, le=32, description="receivers in the CIR/PDP plot")


class PipelineConfig(_Section):
    """``pipeline.toml``: every stage's settings; ``simulate`` is required.

    ``reconstruct`` and ``simulate`` are tables with the keys of their own config files,
    or the path of such a file (relative to the pipeline config).
    """

    schema_version: int = PIPELINE_SCHEMA_VERSION
    reconstruct: ReconstructConfig = ReconstructConfig()
    materials: MaterialsStage = MaterialsStage()
    lint: LintStage = LintStage()
    devices: DevicesStage = DevicesStage()
    simulate: SimulationConfig
    fidelity: FidelityStage = FidelityStage()
    report: ReportStage = ReportStage()

    def section_json(self, name: str) -> str:
        """Canonical JSON of one section (sorted keys), for stage keys."""
        value = getattr(self, name)
        data = value.model_dump(mode="json") if isinstance(value, BaseModel) else value
        return json.dumps(data, sort_keys=True, separators=(",", ":"))


# -- config loading ------------------------------------------------------------------------


def _read_doc(path: Path) -> dict[str, Any]:
    """A TOML/YAML/JSON file as a mapping; ConfigError naming the file otherwise."""
    return load_config_mapping(path)


def _known(model: type[BaseModel], loc: tuple[Any, ...]) -> list[str]:
    current: Any = model
    for part in loc[:-1]:
        fields = getattr(current, "model_fields", None)
        if not fields or part not in fields:
            return []
        ann = fields[part].annotation
        current = next(
            (
                a
                for a in (ann, *getattr(ann, "__args__", ()))
                if isinstance(a, type) and issubclass(a, BaseModel)
            ),
            None,
        )
    fields = getattr(current, "model_fields", None)
    return list(fields) if fields else []


def _is_dir(path: Path) -> bool:
    """``path.is_dir()``, False (left to the loader to report) where the OS refuses the name."""
    try:
        return path.is_dir()
    except OSError:
        return False


def parse_pipeline_config(data: Mapping[str, Any], base: Path | None = None) -> PipelineConfig:
    """Validate a pipeline config mapping; ``base`` resolves relative file references.

    ``simulate`` / ``reconstruct`` given as strings are loaded from those files. Raises
    :class:`ConfigError` with one line (``section.key: problem``).
    """
    from scenekit.rt.config import load_config as load_sim
    from scenekit.scan.config import load_config as load_recon

    base = base or Path.cwd()
    doc = dict(data)
    source = str(base)
    for key, loader in (("simulate", load_sim), ("reconstruct", load_recon)):
        ref = doc.get(key)
        if isinstance(ref, str):
            path = Path(ref) if Path(ref).is_absolute() else base / ref
            if _is_dir(path):
                raise ConfigError(
                    f"{key} = {json.dumps(ref)} names a folder, not a config file",
                    path=source,
                    hint=f"give the path of a {key} TOML file, or a [{key}] table",
                )
            doc[key] = loader(path)
    mats = doc.get("materials")
    if isinstance(mats, dict) and isinstance(mats.get("rules"), list):
        mats = dict(mats)
        mats["rules"] = [
            str(p) if Path(str(p)).is_absolute() else str(base / str(p)) for p in mats["rules"]
        ]
        doc["materials"] = mats
    try:
        return PipelineConfig.model_validate(doc)
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = tuple(err.get("loc", ()))
        where = key_path(loc) or "(root)"
        hint = None
        if err["type"] == "extra_forbidden":
            close = difflib.get_close_matches(str(loc[-1]), _known(PipelineConfig, loc), n=1)
            msg = f"{where}: unknown key"
            hint = f"did you mean {close[0]}?" if close else "see docs/pipeline.md for the keys"
        elif err["type"] == "missing":
            msg = f"{where}: required"
            if loc == ("simulate",):
                hint = "add a [simulate] table or simulate = 'sim.toml'"
        else:
            msg = f"{where}: {err['msg']}"
        raise ConfigError(msg, path=source, hint=hint) from None


def load_pipeline_config(path: Path | str) -> PipelineConfig:
    """Read ``pipeline.toml`` (or .yaml/.json); file references are relative to it."""
    path = Path(path)
    try:
        return parse_pipeline_config(_read_doc(path), path.resolve().parent)
    except ConfigError as exc:
        if exc.path is None or Path(str(exc.path)) == path.resolve().parent:
            # a new error, so that str(exc) (built at construction) names the file too
            raise ConfigError(
                exc.message, path=path, line=exc.line, column=exc.column, hint=exc.hint
            ) from None
        raise


# -- hashing and stamps --------------------------------------------------------------------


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

    root = Path(__file__).resolve().parent
    h = hashlib.sha256()
    for part in STAGE_CODE[stage]:
        p = root / part
        files = [p] if p.is_file() else sorted(p.rglob("*.py"))
        for f in files:
            h.update(f.relative_to(root).as_posix().encode() + b"\0" + f.read_bytes() + b"\0")
    folders = {"material_tables": material_tables_dir, "prompts": prompts_dir}
    for name in STAGE_DATA.get(stage, ()):
        folder = folders[name]()
        for f in sorted(folder.glob("*")):
            if f.is_file():
                h.update(f"{name}/{f.name}".encode() + b"\0" + f.read_bytes() + b"\0")
    if stage in BACKEND_STAGES:
        h.update(_backend_identity().encode())
    return h.hexdigest()


def _key(*parts: str) -> str:
    h = hashlib.sha256()
    for p in parts:
        b = p.encode()
        h.update(len(b).to_bytes(8, "little") + b)
    return h.hexdigest()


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


@dataclass
class PipelineResult:
    """What ``run`` produced: the run folder, per-stage records, key paths and metrics."""

    out: Path
    stages: list[StageRecord]
    twin: Path
    dataset: Path
    ground_truth_dataset: Path | None
    fidelity: dict[str, Any] | None
    report_html: Path | None
    report_json: Path | None
    seconds: float
    plausibility: list[dict[str, str]] = field(default_factory=list)
    """The reconstruction's failed plausibility checks (warnings; errors stop the run)."""

    def stage(self, name: str) -> StageRecord:
        """The record of stage ``name``."""
        return next(s for s in self.stages if s.name == name)


class LintFailedError(ScenekitError):
    """The twin has lint findings at or above ``lint.fail_on``; ``findings`` lists them."""

    def __init__(self, message: str, findings: list[dict[str, Any]], **kw: Any) -> None:
        super().__init__(message, **kw)
        self.findings = findings


# -- the stages ----------------------------------------------------------------------------


def _plausibility_gate(recon_dir: Path) -> list[dict[str, str]]:
    """The reconstruction's plausibility findings; raises on any at level ``error``."""
    from scenekit.errors import PlausibilityError

    report = recon_dir / "report.json"
    findings = list((_read_json(report) or {}).get("plausibility") or [])
    errors = [f for f in findings if f.get("level") == "error"]
    if errors:
        first = errors[0]
        raise PlausibilityError(
            f"the reconstruction failed {len(errors)} plausibility check(s), so it was not "
            f"simulated; first: {first['code']} {first['title']}: {first['message']}",
            errors,
            path=report,
            hint="fix the scan or the reconstruct config; [reconstruct.plausibility] "
            "ignore/level configure the checks",
        )
    return findings


def _write_json(path: Path, data: Any) -> None:
    from scenekit.atomic import write_text_atomic

    path.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomic(path, json.dumps(data, indent=1, sort_keys=False, default=str) + "\n")


def _read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def _assign(
    src: Path,
    dest: Path,
    cfg: PipelineConfig,
    *,
    use_checker: bool,
    progress: Callable[[int, int], None] | None = None,
    keep: tuple[str, ...] = (),
) -> dict[str, Any]:
    """Rules (+ checker) on scene dir ``src`` at the carrier; writes scene dir ``dest``.

    Objects decided by one of ``keep`` keep their material (a ground truth's own).
    """
    from scenekit.materials.assign import assign_materials
    from scenekit.materials.itu import load_itu_table
    from scenekit.materials.rules import load_naming_rules
    from scenekit.scene.scenedir import mesh_sources, read_scene_dir, write_scene_dir

    f_hz = cfg.simulate.frequency_hz
    table = load_itu_table()
    rules = load_naming_rules(
        list(cfg.materials.rules), include_default=cfg.materials.default_rules, table=table
    )
    scene = read_scene_dir(src)
    res = assign_materials(scene, rules, table, f_hz, force=True, keep=keep)
    scene = res.scene
    info: dict[str, Any] = {
        "assigned": len(res.assigned),
        "unchanged": len(res.unchanged),
        "unmatched": list(res.unmatched),
        "no_valid_material": [list(x) for x in res.no_valid_material],
        "frequency_hz": f_hz,
        "checker": None,
    }
    checker_cfg = cfg.materials.checker
    if use_checker and checker_cfg is not None and checker_cfg.name != "none":
        from scenekit.materials.checkers.cache import AnswerCache, default_cache_dir
        from scenekit.materials.checkers.classes import mesh_loader
        from scenekit.materials.checkers.registry import create_checker
        from scenekit.materials.checkers.review import apply_review, review_scene

        checker = create_checker(checker_cfg)
        review = review_scene(
            scene,
            checker,
            table=table,
            rules=rules,
            frequency_hz=f_hz,
            cache=AnswerCache(default_cache_dir()),
            load_mesh=mesh_loader(mesh_sources(scene, src)),
            min_confidence=cfg.materials.min_confidence,
            progress=progress,
        )
        scene = apply_review(scene, review, override=cfg.materials.override)
        info["checker"] = json.loads(review.to_json())
    write_scene_dir(scene, mesh_sources(scene, src), dest, overwrite=True)
    return info


def _lint(twin: Path, cfg: PipelineConfig) -> dict[str, Any]:
    """Lint ``twin/scene.xml`` at the carrier; returns the JSON report (as a dict)."""
    from scenekit.lint.config import LintConfig
    from scenekit.lint.engine import lint_file
    from scenekit.lint.reporters import json_report
    from scenekit.lint.runconfig import CliOverrides, run_from_config
    from scenekit.materials.itu import load_itu_table

    settings, _ = run_from_config(
        LintConfig(),
        twin,
        CliOverrides(
            frequency_hz=cfg.simulate.frequency_hz,
            ignore=list(cfg.lint.ignore),
            check_mesh_data=cfg.lint.check_mesh_data,
        ),
        table=load_itu_table(),
    )
    result = lint_file(twin / "scene.xml", settings)
    results = [] if result is None else [result]
    doc: dict[str, Any] = json.loads(json_report(results, 0))
    return doc


def _simulate(
    scene: Path,
    sim: SimulationConfig,
    out: Path,
    step: Callable[[str, int, int], None],
    *,
    fresh: bool = False,
) -> dict[str, Any]:
    """``scenekit simulate`` into ``out``: resumes a matching earlier run (its shards are kept),
    else replaces it; ``fresh`` always replaces."""
    from scenekit.rt.simulate import simulate

    resume = (out / "run.json").is_file() and not fresh
    try:
        res = simulate(scene, sim, out, resume=resume, overwrite=not resume, progress=step)
    except ScenekitError:
        if not resume:
            raise
        res = simulate(scene, sim, out, overwrite=True, progress=step)
    return {
        "receivers": res.n_receivers,
        "samples": res.n_samples,
        "shards": res.n_shards,
        "shards_reused": res.shards_reused,
        "radio_maps": list(res.radio_maps),
        "images": [str(p.relative_to(out)) for p in res.images],
        "seconds": res.seconds,
    }


def _closed_meshes(scene_dir: Path) -> list[tuple[str, Any]]:
    """(name, triangles [m, 3, 3]) of the watertight objects of a scene dir."""
    import numpy as np

    from scenekit.scene.mesh_io import read_mesh
    from scenekit.scene.scenedir import read_scene_dir

    out: list[tuple[str, Any]] = []
    for obj in read_scene_dir(scene_dir).objects:
        v, f = read_mesh(scene_dir / obj.mesh)
        if len(f) < 4:
            continue
        _, weld = np.unique(np.round(v.astype(np.float64), 5), axis=0, return_inverse=True)
        fw = weld.reshape(-1)[f]
        edges = np.sort(np.concatenate([fw[:, [0, 1]], fw[:, [1, 2]], fw[:, [2, 0]]]), axis=1)
        _, counts = np.unique(edges, axis=0, return_counts=True)
        if (counts == 2).all():
            out.append((obj.name, v.astype(np.float64)[f]))
    return out


def points_inside(scene_dir: Path, points: Any) -> list[tuple[int, str]]:
    """Points [m] ``[n, 3]`` inside a closed object of a scene dir: ``(index, object)``.

    Ray parity (one slightly tilted ray per point, Moller-Trumbore in numpy); open surfaces
    (walls, floors as single quads) cannot contain a point.
    """
    import numpy as np

    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    d = np.array([0.0123, 0.0371, 1.0])
    d /= np.linalg.norm(d)
    found: list[tuple[int, str]] = []
    for name, tri in _closed_meshes(scene_dir):
        e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
        pvec = np.cross(d, e2)  # [m, 3]
        det = np.einsum("ij,ij->i", e1, pvec)
        ok = np.abs(det) > 1e-12
        inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
        chunk = max(1, 1_000_000 // len(tri))
        for start in range(0, len(pts), chunk):
            p = pts[start : start + chunk]
            tvec = p[:, None, :] - tri[None, :, 0]  # [n, m, 3]
            u = np.einsum("nmj,mj->nm", tvec, pvec) * inv
            qvec = np.cross(tvec, e1[None])
            v = np.einsum("j,nmj->nm", d, qvec) * inv
            t = np.einsum("mj,nmj->nm", e2, qvec) * inv
            hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 1e-9)
            for i in np.nonzero(hit.sum(axis=1) % 2 == 1)[0]:
                found.append((start + int(i), name))
    return sorted(found)


def _devices_config(
    cfg: PipelineConfig, scenes: list[Path]
) -> tuple[SimulationConfig, list[dict[str, Any]]]:
    """The simulate config without grid/point receivers inside closed objects of ``scenes``.

    Returns the config (unchanged when nothing is dropped) and the dropped receivers.
    """
    from scenekit.rt.config import GridReceivers, PointReceivers

    sim = cfg.simulate
    if not cfg.devices.drop_inside:
        return sim, []
    sets: list[Any] = []
    dropped: list[dict[str, Any]] = []
    changed = False
    for rs in sim.receivers:
        if not isinstance(rs, GridReceivers | PointReceivers):
            sets.append(rs)
            continue
        pos = rs.positions()
        bad: dict[int, str] = {}
        for scene_dir in scenes:
            for i, obj in points_inside(scene_dir, pos):
                bad.setdefault(i, f"{scene_dir.name}/{obj}")
        if not bad:
            sets.append(rs)
            continue
        changed = True
        for i, where in sorted(bad.items()):
            dropped.append(
                {"set": rs.name, "index": i, "position_m": pos[i].tolist(), "inside": where}
            )
        keep = [tuple(float(x) for x in p) for k, p in enumerate(pos) if k not in bad]
        if keep:
            velocity = getattr(rs, "velocity_m_per_s", (0.0, 0.0, 0.0))
            sets.append(
                PointReceivers(
                    kind="points", name=rs.name, positions_m=keep, velocity_m_per_s=velocity
                )
            )
    if not changed:
        return sim, []
    return sim.model_copy(update={"receivers": sets}), dropped


def _prepare_out(out: Path, overwrite: bool) -> None:
    if out.exists() and not out.is_dir():
        raise OutputExistsError(f"{out} exists and is not a folder")
    if out.is_dir() and any(out.iterdir()):
        if not (out / RUN_JSON).is_file():
            raise OutputExistsError(
                f"{out} is not empty and is not a scenekit run folder",
                hint="choose a new -o folder",
            )
        if overwrite:
            for child in out.iterdir():
                if child.is_dir() and not child.is_symlink():
                    shutil.rmtree(child)
                else:
                    child.unlink()
    out.mkdir(parents=True, exist_ok=True)


def run(
    bundle: Path | str,
    config: PipelineConfig | Mapping[str, Any] | Path | str,
    out: Path | str,
    *,
    overwrite: bool = False,
    force: tuple[str, ...] = (),
    progress: ProgressCallback | None = None,
) -> PipelineResult:
    """Run every stage on scan bundle ``bundle`` into run folder ``out``.

    ``config`` is a :class:`PipelineConfig`, a mapping with the keys of ``pipeline.toml``, or
    the path of such a file. Stages whose inputs are unchanged since the last run into
    ``out`` are skipped; ``force`` names stages to redo anyway (a redone stage redoes the
    stages that depend on it) and ``overwrite`` empties ``out`` first. Raises :class:`LintFailedError` (after writing ``OUT/lint.json``) when the
    twin has lint errors, and other :class:`ScenekitError` subclasses for user errors.
    """
    from scenekit._version import __version__
    from scenekit.scan.bundle import GT_DIR, read_bundle

    t_start = time.perf_counter()
    if isinstance(config, PipelineConfig):
        cfg = config
    elif isinstance(config, Mapping):
        cfg = parse_pipeline_config(config)
    else:
        cfg = load_pipeline_config(config)
    unknown = sorted(set(force) - set(STAGES))
    if unknown:
        raise ConfigError(
            f"unknown stage {unknown[0]!r} to force", hint=f"stages: {', '.join(STAGES)}"
        )
    bundle = Path(bundle)
    out = Path(out)
    read_bundle(bundle)  # validates the bundle before anything is written
    _prepare_out(out, overwrite)
    stamps = out / STAMP_DIR
    gt_scene = bundle / GT_DIR / "scene"
    has_gt = (gt_scene / "scene.json").is_file() and cfg.fidelity.enabled
    emit = progress or (lambda e: None)
    n = len(STAGES)
    records: list[StageRecord] = []
    keys: dict[str, str] = {}
    version = __version__

    @contextmanager
    def stage(name: str, key: str, marker: Path) -> Iterator[StageRecord | None]:
        """Yields None when the stage is up to date, else a record to fill."""
        idx = STAGES.index(name) + 1
        keys[name] = key
        stamp = stamps / f"{name}.json"
        old = _read_json(stamp)
        upstream_ran = any(r.name in DEPENDS[name] and r.status == "ran" for r in records)
        if (
            name not in force
            and not upstream_ran
            and isinstance(old, dict)
            and old.get("key") == key
            and marker.exists()
        ):
            rec = StageRecord(
                name, "skipped", key, float(old.get("seconds", 0.0)), old.get("detail", {})
            )
            records.append(rec)
            emit(ProgressEvent(name, idx, n, "skipped", seconds=rec.seconds))
            yield None
            return
        stamp.unlink(missing_ok=True)
        emit(ProgressEvent(name, idx, n, "start"))
        rec = StageRecord(name, "ran", key)
        t0 = time.perf_counter()
        yield rec
        rec.seconds = time.perf_counter() - t0
        _write_json(
            stamp, {"stage": name, "key": key, "seconds": rec.seconds, "detail": rec.detail}
        )
        records.append(rec)
        emit(ProgressEvent(name, idx, n, "done", seconds=rec.seconds))

    def off(name: str, detail: dict[str, Any] | None = None) -> None:
        records.append(StageRecord(name, "off", detail=detail or {}))
        emit(ProgressEvent(name, STAGES.index(name) + 1, n, "off"))

    def stepper(name: str) -> Callable[[str, int, int], None]:
        idx = STAGES.index(name) + 1

        def step(label: str, done: int, total: int) -> None:
            emit(ProgressEvent(name, idx, n, "step", label, done, total))

        return step

    _write_json(
        out / RUN_JSON,
        {
            "schema_version": PIPELINE_SCHEMA_VERSION,
            "scenekit_version": version,
            "bundle": str(bundle.resolve()),
            "config": cfg.model_dump(mode="json"),
        },
    )

    # 1. reconstruct
    recon_dir = out / "reconstruct"
    bundle_key = tree_sha256(bundle)
    with stage(
        "reconstruct",
        _key(
            "reconstruct",
            version,
            code_sha256("reconstruct"),
            bundle_key,
            cfg.section_json("reconstruct"),
        ),
        recon_dir / "scene.json",
    ) as rec:
        if rec is not None:
            from scenekit.scan.reconstruct import reconstruct

            step = stepper("reconstruct")

            @contextmanager
            def factory(label: str) -> Iterator[Callable[[int, int], None]]:
                yield lambda done, total: step(label, done, total)

            r = reconstruct(
                bundle, recon_dir, cfg.reconstruct, report=True, overwrite=True, progress=factory
            )
            rec.detail = {
                "timings_s": r.timings_s,
                "objects": r.report.get("objects"),
                "triangles": r.report.get("triangles"),
            }

    plausibility = _plausibility_gate(recon_dir)

    # 2. materials
    twin = out / "twin"
    rule_files = "".join(
        hashlib.sha256(Path(p).read_bytes()).hexdigest() if Path(p).is_file() else str(p)
        for p in cfg.materials.rules
    )
    mat_key = _key(
        "materials",
        version,
        code_sha256("materials"),
        keys["reconstruct"],
        cfg.section_json("materials"),
        rule_files,
        repr(cfg.simulate.frequency_hz),
    )
    with stage("materials", mat_key, twin / "scene.json") as rec:
        if rec is not None:
            step = stepper("materials")
            rec.detail = _assign(
                recon_dir,
                twin,
                cfg,
                use_checker=True,
                progress=lambda d, t: step("checker", d, t),
            )

    # receivers inside closed objects of the twin or the GT scene are dropped from both
    sim_cfg, dropped = _devices_config(cfg, [twin, gt_scene] if has_gt else [twin])
    if dropped:
        _write_json(out / "dropped_receivers.json", dropped)
    else:
        (out / "dropped_receivers.json").unlink(missing_ok=True)

    # 3. lint
    lint_json = out / "lint.json"
    with stage(
        "lint",
        _key(
            "lint",
            version,
            code_sha256("lint"),
            keys["materials"],
            cfg.section_json("lint"),
            cfg.simulate.sha256(),
        ),
        lint_json,
    ) as rec:
        if rec is not None:
            doc = _lint(twin, cfg)
            _write_json(lint_json, doc)
            rec.detail = dict(doc["summary"])
            rank = {"error": 2, "warning": 1, "note": 0}
            bad = [f for f in doc["findings"] if rank[f["severity"]] >= rank[cfg.lint.fail_on]]
            if bad:
                first = bad[0]
                raise LintFailedError(
                    f"the twin has {len(bad)} lint finding(s) at or above {cfg.lint.fail_on}; "
                    f"first: {first['code']} [{first['name']}] {first['message']}",
                    bad,
                    path=lint_json,
                    hint="fix the naming rules or materials, or set lint.ignore",
                )

    # 4. simulate the twin
    dataset = out / "dataset"
    sim_sha = sim_cfg.sha256()
    with stage(
        "simulate",
        _key("simulate", version, code_sha256("simulate"), keys["materials"], sim_sha),
        dataset / MANIFEST,
    ) as rec:
        if rec is not None:
            rec.detail = _simulate(
                twin, sim_cfg, dataset, stepper("simulate"), fresh="simulate" in force
            )
            rec.detail["dropped_receivers"] = len(dropped)

    # 5. ground truth scene + dataset
    gt_dataset: Path | None = None
    fidelity: dict[str, Any] | None = None
    if has_gt:
        gt_out = out / "ground_truth"
        gt_dataset = gt_out / "dataset"
        gt_key = _key(
            "ground_truth",
            version,
            code_sha256("ground_truth"),
            tree_sha256(gt_scene),
            cfg.section_json("materials"),
            rule_files,
            sim_sha,
        )
        with stage("ground_truth", gt_key, gt_dataset / MANIFEST) as rec:
            if rec is not None:
                step = stepper("ground_truth")
                gt_twin = gt_out / "scene"
                # the truth's own materials (decided_by = source) stay; the rest get the rules
                info = _assign(gt_scene, gt_twin, cfg, use_checker=False, keep=("source",))
                rec.detail = {
                    "materials": info,
                    "simulate": _simulate(
                        gt_twin, sim_cfg, gt_dataset, step, fresh="ground_truth" in force
                    ),
                }

        # 6. fidelity
        fid_dir = out / "fidelity"
        with stage(
            "fidelity",
            _key(
                "fidelity",
                version,
                code_sha256("fidelity"),
                keys["simulate"],
                keys["ground_truth"],
                cfg.section_json("fidelity"),
            ),
            fid_dir / "fidelity.json",
        ) as rec:
            if rec is not None:
                from scenekit.fidelity import compare_runs, write_fidelity

                result = compare_runs(dataset, gt_dataset, top_k=cfg.fidelity.top_k)
                write_fidelity(result, fid_dir, plan_scene=out / "ground_truth" / "scene")
                rec.detail = {"metrics": result.metrics}
        fidelity = _read_json(fid_dir / "fidelity.json")
    else:
        from scenekit.report.ground_truth import fidelity_skip

        skip = fidelity_skip(bundle, enabled=cfg.fidelity.enabled)
        why = {"skipped": skip.to_json()} if skip else {}
        off("ground_truth", why)
        off("fidelity", why)

    # 7. report
    report_html: Path | None = None
    report_json: Path | None = None
    if cfg.report.enabled:
        report_html, report_json = out / "report.html", out / "report.json"
        rep_key = _key(
            "report",
            version,
            code_sha256("report"),
            *[keys.get(s, "") for s in STAGES[:-1]],
            cfg.section_json("report"),
        )
        with stage("report", rep_key, report_html) as rec:
            if rec is not None:
                from scenekit.report.html import write_report

                timings = {r.name: r.seconds for r in records if r.status in ("ran", "skipped")}
                write_report(
                    out,
                    bundle=bundle,
                    config=cfg,
                    timings_s=timings,
                    cir_receivers=cfg.report.cir_receivers,
                )
    else:
        off("report")

    return PipelineResult(
        out=out,
        stages=records,
        twin=twin,
        dataset=dataset,
        ground_truth_dataset=gt_dataset,
        fidelity=fidelity,
        report_html=report_html,
        report_json=report_json,
        seconds=time.perf_counter() - t_start,
        plausibility=plausibility,
    )
