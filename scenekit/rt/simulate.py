"""``scenekit simulate``: a validated scene + a config -> a channel dataset in RUN_DIR.

RUN_DIR layout (see docs/simulate.md)::

    run.json                 what this run is (config and scene hashes); written first
    shards/samples-00000.h5  one file per batch of receivers (paths, CIR, CFR, taps, beams)
    channels.h5              provenance, config, scene objects, transmitters, codebook,
                             radio maps, and external links /samples/<shard> to the shards
    images/*.png, *.mp4      radio-map heatmaps [dB] with the floor plan, trajectory videos
    manifest.csv             one row per tx-rx sample with shard sha256; written last

Every file is written atomically. ``resume=True`` keeps the shards already written by an
interrupted run with the same config and scene (verified by their attributes), so a resumed
run gives the same shard bytes as an uninterrupted one.
"""

from __future__ import annotations

import contextlib
import datetime as dt
import functools
import json
import shutil
import subprocess
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from scenekit._version import __version__
from scenekit.atomic import check_resumable, write_text_atomic
from scenekit.dataset.h5 import Field, atomic_h5, file_sha256, set_attrs, write_fields
from scenekit.dataset.layout import CHANNELS, IMAGES_DIR, SHARD_DIR, shard_name
from scenekit.dataset.manifest import MANIFEST, SCHEMA_VERSION, write_manifest
from scenekit.dataset.stats import Codebook, dft_codebook, file_codebook, grid_codebook
from scenekit.errors import ConfigError, OutputExistsError
from scenekit.materials.itu import load_itu_table
from scenekit.rt.config import SimulationConfig, load_config, parse_config
from scenekit.rt.shards import shard_memory_bytes, shard_size
from scenekit.rt.sim_compute import (
    RadioMapResult,
    Receivers,
    compute_radio_map,
    compute_shard,
    object_table,
)
from scenekit.rt.sim_scene import (
    SceneSource,
    check_scene_materials,
    devices_inside,
    load_sionna_scene,
    resolve_scene,
)
from scenekit.sensors.config import obstacles_of, sensors_of

__all__ = [
    "RUN_JSON",
    "LoadedRun",
    "RunPlan",
    "SimulationResult",
    "open_run",
    "plan_run",
    "run_complete",
    "simulate",
]

RUN_JSON = "run.json"

Progress = Callable[[str, int, int], None]


@dataclass(frozen=True)
class SimulationResult:
    """What a run produced: where, how many samples and shards, and how long it took [s]."""

    run_dir: Path
    channels: Path
    manifest: Path
    n_receivers: int
    n_samples: int
    n_shards: int
    shards_computed: int
    shards_reused: int
    radio_maps: tuple[str, ...]
    images: tuple[Path, ...]
    seconds: float


def _run_identity(
    cfg: SimulationConfig, src: SceneSource, n_rx: int, per_shard: int
) -> dict[str, Any]:
    """What a resumed run must share with the run it continues: the shards' inputs, and the
    ray tracer that computed them (a resume on another version or variant would mix shards)."""
    from scenekit.rt.backend import configure

    v = _versions()
    return {
        "schema_version": SCHEMA_VERSION,
        "config_sha256": cfg.sha256(),
        "scene_sha256": src.sha256,
        "n_receivers": n_rx,
        "receivers_per_shard": per_shard,
        "scenekit_version": __version__,
        "sionna_rt_version": v["sionna-rt"],
        "mitsuba_version": v["mitsuba"],
        "drjit_version": v["drjit"],
        "variant": configure().variant,
    }


def _prepare_run_dir(out: Path, ident: dict[str, Any], resume: bool, overwrite: bool) -> None:
    run_json = out / RUN_JSON
    if out.exists() and any(out.iterdir()):
        if resume:
            if not run_json.is_file():
                raise OutputExistsError(
                    f"{out} exists but is not a scenekit run (no {RUN_JSON}); cannot resume",
                    hint="choose another -o",
                )
            check_resumable(
                out,
                run_json,
                ident,
                hint="rerun with the same config and scene, or use --overwrite",
            )
        elif overwrite:
            if not run_json.is_file():
                raise OutputExistsError(
                    f"{out} exists and is not a scenekit run; refusing to overwrite it",
                    hint="choose another -o",
                )
            shutil.rmtree(out)
        else:
            raise OutputExistsError(
                f"{out} already exists", hint="pass --resume to continue it or --overwrite"
            )
    out.mkdir(parents=True, exist_ok=True)
    # The manifest is the commit record: drop it before touching any shard.
    with contextlib.suppress(FileNotFoundError):
        (out / MANIFEST).unlink()
    _remove_junk(out)
    write_text_atomic(run_json, json.dumps(ident, indent=2, sort_keys=True) + "\n")


def _remove_junk(out: Path) -> None:
    """Temp files of a killed run are garbage (finished files were renamed into place)."""
    for folder in (out, out / SHARD_DIR, out / IMAGES_DIR):
        for junk in folder.glob(".*.tmp*") if folder.is_dir() else ():
            with contextlib.suppress(FileNotFoundError):
                junk.unlink()
        for junk in folder.glob(".*.mp4") if folder.is_dir() else ():  # videos and renders
            with contextlib.suppress(FileNotFoundError):
                junk.unlink()


def _shard_ok(path: Path, attrs: dict[str, Any]) -> bool:
    """A finished shard of this run (same config, scene and receiver range)."""
    import h5py

    if not path.is_file():
        return False
    try:
        with h5py.File(path, "r") as h5:
            return all(h5.attrs.get(k) == v for k, v in attrs.items())
    except OSError:
        return False


def _codebook(scene: Any, cfg: SimulationConfig) -> Codebook | None:
    b = cfg.beams
    if b.codebook == "none":
        return None
    arr = scene.tx_array
    pos = np.asarray(arr.normalized_positions, dtype=np.float64).T  # [pos, 3] wavelengths
    n_ant = int(arr.num_ant)
    if b.codebook == "dft":
        return dft_codebook(
            pos, cfg.tx_array.num_rows, cfg.tx_array.num_cols, n_ant, b.oversampling
        )
    if b.codebook == "grid":
        return grid_codebook(pos, n_ant, b.azimuth_deg, b.elevation_deg)
    assert b.file is not None
    try:
        weights = np.load(b.file, allow_pickle=False)
        return file_codebook(weights, n_ant)
    except (OSError, ValueError) as exc:
        raise ConfigError(f"beams.file: {exc}", path=b.file) from None


@functools.cache
def _versions() -> dict[str, str]:
    """Versions of the loaded ray tracer (they cannot change in a process), read once."""
    from scenekit.rt.backend import versions

    return versions()


@functools.cache
def _git_commit() -> str:
    """The commit of this checkout (the code this process loaded), asked once per process."""
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            cwd=Path(__file__).resolve().parent,
            capture_output=True,
            text=True,
            timeout=5,
            check=False,
        )
    except (OSError, subprocess.SubprocessError):
        return ""
    return out.stdout.strip() if out.returncode == 0 else ""


def _provenance(cfg: SimulationConfig, src: SceneSource) -> dict[str, Any]:
    from scenekit.rt.backend import configure

    info = configure()
    v = _versions()
    from scenekit.materials.itu import TABLE_FILENAME
    from scenekit.resources import material_tables_dir

    table = load_itu_table()
    table_path = material_tables_dir() / TABLE_FILENAME
    table_sha = file_sha256(table_path) if table_path.is_file() else ""
    return {
        "schema_version": SCHEMA_VERSION,
        "scenekit_version": __version__,
        "sionna_rt_version": v["sionna-rt"],
        "mitsuba_version": v["mitsuba"],
        "drjit_version": v["drjit"],
        "variant": info.variant,
        "device": info.device,
        "scene_path": str(src.xml),
        "scene_sha256": src.sha256,
        "material_table_version": table.version,
        "material_table_sha256": table_sha,
        "config_json": cfg.to_json(),
        "config_sha256": cfg.sha256(),
        "random_seed": int(cfg.solver.seed),
        "deterministic": bool(cfg.solver.deterministic),
    }


def _check_devices(scene: Any, cfg: SimulationConfig, rx: Receivers) -> None:
    """ConfigError for the first transmitter, else the receivers, inside closed geometry
    (one ray-casting pass for all devices)."""
    tx = np.array([t.position_m for t in cfg.transmitters], dtype=np.float64).reshape(-1, 3)
    found = devices_inside(scene, np.concatenate([tx, rx.positions.reshape(-1, 3)]))
    tx_hits = [(i, name) for i, name in found if i < len(tx)]
    if tx_hits:
        i, name = tx_hits[0]
        raise ConfigError(
            f'transmitter "{cfg.transmitters[i].name}" at {tuple(cfg.transmitters[i].position_m)} m '
            f'is inside object "{name}"',
            hint="move it outside the geometry",
        )
    inside = [(i - len(tx), name) for i, name in found if i >= len(tx)]
    if inside:
        first, name = inside[0]
        p = tuple(round(float(x), 3) for x in rx.positions[first])
        raise ConfigError(
            f"{len(inside)} receivers are inside geometry; first: receiver {first} of set "
            f'"{rx.sets[first]}" at {p} m inside object "{name}"',
            hint="move the grid or trajectory, or change its height",
        )


def _root_fields(
    cfg: SimulationConfig,
    rx: Receivers,
    names: list[str],
    codebook: Codebook | None,
    maps: list[RadioMapResult],
    src: SceneSource,
) -> list[Field]:
    f = [
        Field(
            "scene/object_names",
            np.array(names or [""])[: len(names)],
            "1",
            "scene objects",
            ("object",),
        ),
        Field(
            "tx/position",
            np.array([t.position_m for t in cfg.transmitters]),
            "m",
            "transmitter position",
            ("tx", "xyz"),
        ),
        Field(
            "tx/power_dbm",
            np.array([t.power_dbm for t in cfg.transmitters]),
            "dBm",
            "transmit power",
            ("tx",),
        ),
        Field(
            "tx/name",
            np.array([t.name for t in cfg.transmitters]),
            "1",
            "transmitter name",
            ("tx",),
        ),
        Field(
            "rx/position",
            rx.positions.astype(np.float32).reshape(-1, 3),
            "m",
            "receiver position",
            ("rx", "xyz"),
        ),
        Field(
            "rx/velocity",
            rx.velocities.astype(np.float32).reshape(-1, 3),
            "m/s",
            "receiver velocity",
            ("rx", "xyz"),
        ),
        Field("rx/time", rx.times, "s", "sample time along the trajectory", ("rx",)),
        Field("rx/set", np.array(rx.sets or ("",))[: len(rx)], "1", "receiver set name", ("rx",)),
    ]
    mats = []
    for o in src.model.objects:
        spec = o.material
        mats.append(
            f"{o.name}\t{spec.kind if spec else ''}\t{(spec.itu_type or '') if spec else ''}\t"
            f"{spec.thickness_m if spec else ''}"
        )
    if mats:
        f.append(
            Field(
                "scene/materials",
                np.array(mats),
                "1",
                "name, kind, itu_type, thickness_m (tab-separated)",
                ("object",),
            )
        )
    if codebook is not None:
        f += [
            Field(
                "codebook/weights",
                codebook.weights,
                "1",
                f"{codebook.kind} transmit beam weights (unit norm)",
                ("beam", "tx_ant"),
            ),
            Field(
                "codebook/azimuth",
                codebook.azimuth_rad,
                "rad",
                "beam azimuth in the tx array frame",
                ("beam",),
            ),
            Field(
                "codebook/elevation",
                codebook.elevation_rad,
                "rad",
                "beam elevation in the tx array frame",
                ("beam",),
            ),
        ]
    for m in maps:
        f += m.fields()
    return f


def _manifest_rows(out: Path, n_shards: int, cfg: SimulationConfig) -> list[dict[str, Any]]:
    import h5py

    rows: list[dict[str, Any]] = []
    tx_pos = [t.position_m for t in cfg.transmitters]
    for k in range(n_shards):
        rel = shard_name(k)
        path = out / rel
        sha, size = file_sha256(path), path.stat().st_size
        with h5py.File(path, "r") as h5:
            s = {name: h5["summary"][name][()] for name in h5["summary"]}
            index = h5["rx/index"][()]
            pos = h5["rx/position"][()]
            times = h5["rx/time"][()]
            sets = [x.decode() if isinstance(x, bytes) else str(x) for x in h5["rx/set"][()]]
        for j, gi in enumerate(index):
            for t, tcfg in enumerate(cfg.transmitters):
                best = int(s["best_beam"][j, t]) if "best_beam" in s else -1
                topk = (
                    ";".join(str(int(b)) for b in s["top_beams"][j, t]) if "top_beams" in s else ""
                )
                rows.append(
                    {
                        "schema_version": SCHEMA_VERSION,
                        "sample_id": int(gi) * len(cfg.transmitters) + t,
                        "shard": rel,
                        "shard_rx": j,
                        "tx_index": t,
                        "tx_name": tcfg.name,
                        "rx_index": int(gi),
                        "rx_set": sets[j],
                        "time_s": float(times[j]),
                        "tx_x_m": float(tx_pos[t][0]),
                        "tx_y_m": float(tx_pos[t][1]),
                        "tx_z_m": float(tx_pos[t][2]),
                        "rx_x_m": float(pos[j][0]),
                        "rx_y_m": float(pos[j][1]),
                        "rx_z_m": float(pos[j][2]),
                        "frequency_hz": float(cfg.frequency_hz),
                        "los": bool(s["los"][j, t]),
                        "n_paths": int(s["n_paths"][j, t]),
                        "path_gain_db": float(s["path_gain_db"][j, t]),
                        "rx_power_dbm": float(s["rx_power_dbm"][j, t]),
                        "rms_delay_spread_ns": float(s["rms_delay_spread"][j, t]) * 1e9,
                        "k_factor_db": float(s["k_factor_db"][j, t]),
                        "best_beam": best,
                        "top_k_beams": topk,
                        "best_beam_gain_db": float(s["best_beam_gain_db"][j, t])
                        if "best_beam_gain_db" in s
                        else float("nan"),
                        "shard_sha256": sha,
                        "shard_bytes": size,
                    }
                )
    rows.sort(key=lambda r: int(r["sample_id"]))
    return rows


@dataclass(frozen=True)
class RunPlan:
    """What a run computes, known before Sionna loads: the resolved config and scene, the
    receivers and their split into shards of ``per_shard`` receivers."""

    cfg: SimulationConfig
    src: SceneSource
    rx: Receivers
    per_shard: int

    @property
    def n_shards(self) -> int:
        """Number of shards (0 without receivers)."""
        return (len(self.rx) + self.per_shard - 1) // self.per_shard

    def shard_index(self, k: int) -> npt.NDArray[np.int64]:
        """Global receiver indices of shard ``k``."""
        return np.arange(
            k * self.per_shard, min((k + 1) * self.per_shard, len(self.rx)), dtype=np.int64
        )

    def shard_attrs(self, k: int) -> dict[str, Any]:
        """Root attributes that identify shard ``k`` of this run (checked on resume)."""
        index = self.shard_index(k)
        return {
            "config_sha256": self.cfg.sha256(),
            "scene_sha256": self.src.sha256,
            "shard_index": k,
            "rx_start": int(index[0]),
            "rx_stop": int(index[-1]) + 1,
        }

    def mesh_bytes(self) -> int:
        """Size of the scene's files [B] (the scene term of the memory model)."""
        return sum(f.stat().st_size for f in self.src.files if f.is_file())

    def shard_memory_bytes(self, k: int) -> int:
        """Peak memory [B] of computing shard ``k`` (:mod:`scenekit.rt.shards` model)."""
        return shard_memory_bytes(self.cfg, len(self.shard_index(k)), self.mesh_bytes())

    def identity(self) -> dict[str, Any]:
        """``run.json``: what a resumed run must share with the run it continues."""
        return _run_identity(self.cfg, self.src, len(self.rx), self.per_shard)


def _as_config(config: SimulationConfig | Mapping[str, Any] | Path | str) -> SimulationConfig:
    if isinstance(config, SimulationConfig):
        return config
    if isinstance(config, Mapping):
        return parse_config(dict(config))
    return load_config(Path(config))


def plan_run(
    scene: Path | str,
    config: SimulationConfig | Mapping[str, Any] | Path | str,
    *,
    source: SceneSource | None = None,
) -> RunPlan:
    """Resolve and check ``scene`` and ``config`` without Sionna; split the receivers.

    ``source`` is an already resolved ``scene`` (to hash a scene once for many runs).
    Raises :class:`ScenekitError` subclasses for bad configs and scenes.
    """
    cfg = _as_config(config)
    src = source if source is not None else resolve_scene(Path(scene))
    check_scene_materials(src.model, load_itu_table(), cfg.frequency_hz)
    rx = Receivers.from_config(cfg)
    object_names = [o.name for o in src.model.objects]
    for m in cfg.radio_maps:
        if m.kind != "mesh":
            continue
        if m.surface_object not in object_names:
            raise ConfigError(f'radio map "{m.name}": no object "{m.surface_object}" in the scene')
        dotted = [n for n in object_names if "." in n]
        if dotted:  # Sionna rebuilds the scene with mi.load_dict, which rejects "." in keys
            raise ConfigError(
                f'radio map "{m.name}": Sionna RT 2.2 mesh radio maps fail on object names '
                f'with ".": {", ".join(dotted[:3])}',
                hint="rename those objects, or use a planar radio map",
            )
    if cfg.receivers and len(rx) == 0:
        raise ConfigError("the receiver sets hold no points")
    obstacles_cfg = obstacles_of(cfg)
    if obstacles_cfg is not None and obstacles_cfg.dynamic:  # sensors/obstacles hook
        per = 1  # one time per shard
    else:
        mesh_bytes = sum(f.stat().st_size for f in src.files if f.is_file())
        per = shard_size(cfg, mesh_bytes=mesh_bytes)
    return RunPlan(cfg, src, rx, per)


def open_run(plan: RunPlan, out: Path | str, *, resume: bool, overwrite: bool) -> list[int]:
    """Prepare ``out`` for ``plan`` (``run.json`` first, no manifest, no temp files).

    Returns the shards still to compute: all of them, or with ``resume`` those not already
    written by an earlier run with the same identity. Raises :class:`OutputExistsError`.
    """
    out = Path(out)
    _prepare_run_dir(out, plan.identity(), resume, overwrite)
    if not resume:
        return list(range(plan.n_shards))
    return [
        k for k in range(plan.n_shards) if not _shard_ok(out / shard_name(k), plan.shard_attrs(k))
    ]


def run_complete(plan: RunPlan, out: Path | str) -> bool:
    """Whether ``out`` holds a finished run of ``plan`` (its manifest, the same identity)."""
    out = Path(out)
    if not (out / MANIFEST).is_file() or not (out / RUN_JSON).is_file():
        return False
    try:
        old = json.loads((out / RUN_JSON).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return bool(old == plan.identity())


class LoadedRun:
    """A plan's scene loaded in Sionna with devices, codebook and solver: the state a
    process keeps to compute shards and to finish the run.

    Loading checks that no device is inside geometry (:class:`ConfigError` otherwise), so
    nothing is written for a bad placement.
    """

    def __init__(self, plan: RunPlan) -> None:
        from scenekit.rt.backend import import_sionna_rt

        self.plan = plan
        cfg = plan.cfg
        self.scene = load_sionna_scene(plan.src, cfg)
        # --- sensors/obstacles hook (docs/sensors.md): a no-op without [obstacles] ---
        self.obstacles: Any = None
        obstacles_cfg = obstacles_of(cfg)
        if obstacles_cfg is not None:
            from scenekit.rt.obstacles import Obstacles

            self.obstacles = Obstacles(self.scene, cfg, obstacles_cfg)
        # --- end hook ---
        _check_devices(self.scene, cfg, plan.rx)
        rt = import_sionna_rt()
        self.names = object_table(self.scene)
        self.codebook = _codebook(self.scene, cfg) if len(plan.rx) else None
        self.solver = rt.PathSolver(deterministic=bool(cfg.solver.deterministic))

    def compute_shard(self, out: Path | str, k: int) -> Path:
        """Trace shard ``k`` (one solver call) and write it atomically; returns its path."""
        plan, cfg = self.plan, self.plan.cfg
        index = plan.shard_index(k)
        if self.obstacles is not None and self.obstacles.moving:  # sensors/obstacles hook
            self.obstacles.place(float(plan.rx.times[index[0]]))
        fields = compute_shard(
            self.scene, self.solver, cfg, plan.rx, index, self.codebook, self.names
        )
        path = Path(out) / shard_name(k)
        with atomic_h5(path) as h5:
            set_attrs(
                h5,
                {
                    "schema_version": SCHEMA_VERSION,
                    **plan.shard_attrs(k),
                    "frequency_hz": cfg.frequency_hz,
                },
            )
            write_fields(h5, fields, cfg.output.compression_level)
        return path

    def finish(
        self,
        out: Path | str,
        *,
        progress: Progress | None = None,
        images: bool | None = None,
    ) -> tuple[int, list[str], list[Path]]:
        """Radio maps, ``channels.h5``, images and (last) the manifest, once every shard is
        written. Returns (manifest rows, radio map names, image paths)."""
        plan, cfg, scene_rt, rx = self.plan, self.plan.cfg, self.scene, self.plan.rx
        out = Path(out)
        n_shards = plan.n_shards
        missing = [k for k in range(n_shards) if not (out / shard_name(k)).is_file()]
        if missing:
            raise RuntimeError(f"{out}: shard {missing[0]} is missing; compute every shard first")
        _remove_junk(out)  # temp files of attempts killed mid-write
        if self.obstacles is not None and self.obstacles.moving and n_shards:
            # the maps see the obstacles where the last shard put them, whoever computed it
            self.obstacles.place(float(rx.times[plan.shard_index(n_shards - 1)[0]]))
        maps: list[RadioMapResult] = []
        for i, map_cfg in enumerate(cfg.radio_maps):
            maps.append(compute_radio_map(scene_rt, map_cfg, cfg))
            if progress is not None:
                progress("radio maps", i + 1, len(cfg.radio_maps))

        import h5py

        channels = out / CHANNELS
        with atomic_h5(channels) as h5:
            set_attrs(h5, _provenance(cfg, plan.src))
            h5.attrs["created_utc"] = dt.datetime.now(dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
            h5.attrs["git_commit"] = _git_commit()
            write_fields(
                h5,
                _root_fields(cfg, rx, self.names, self.codebook, maps, plan.src),
                cfg.output.compression_level,
            )
            grp = h5.create_group("samples", track_order=True)
            for k in range(n_shards):
                grp[f"shard-{k:05d}"] = h5py.ExternalLink(shard_name(k), "/")
            for rm in maps:
                set_attrs(
                    h5[f"radio_maps/{rm.name}"],
                    {
                        "kind": rm.kind,
                        "center_m": np.array(rm.center),
                        "size_m": np.array(rm.size),
                        "cell_size_m": np.array(rm.cell_size),
                        "orientation_rad": np.array(rm.orientation),
                    },
                )

        image_paths: list[Path] = []
        want_images = cfg.output.images if images is None else images
        if want_images:
            from scenekit.rt.sim_images import write_images

            image_paths = write_images(out, scene_rt, cfg, rx, maps, n_shards, progress=progress)

        rows = _manifest_rows(out, n_shards, cfg)
        # --- sensors/obstacles hook (docs/sensors.md): a no-op without [sensors]/[obstacles] ---
        extra_columns: tuple[str, ...] = ()
        if sensors_of(cfg) is not None or self.obstacles is not None:
            from scenekit.rt.sensors import capture

            cap = capture(out, scene_rt, cfg, plan.src.model, rx, self.obstacles, progress=progress)
            rows, extra_columns = cap.extend_rows(rows), cap.columns
        # --- end hook ---
        write_manifest(out / MANIFEST, rows, extra_columns=extra_columns)
        return len(rows), [m.name for m in maps], image_paths


def simulate(
    scene: Path | str,
    config: SimulationConfig | Mapping[str, Any] | Path | str,
    out: Path | str,
    *,
    resume: bool = False,
    overwrite: bool = False,
    progress: Progress | None = None,
    images: bool | None = None,
) -> SimulationResult:
    """Simulate ``scene`` (a scene dir or Mitsuba XML) with ``config`` into ``out``.

    ``config`` is a :class:`SimulationConfig`, a mapping with the same keys as the TOML file,
    or the path of a ``.toml``/``.yaml``/``.json`` file.
    Raises :class:`ScenekitError` subclasses for bad configs, scenes or outputs before any
    Sionna call where possible. ``progress(stage, done, total)`` reports shard progress.
    The phases (:func:`plan_run`, :class:`LoadedRun`, :func:`open_run`) are what
    ``scenekit sweep`` runs as separate tasks.
    """
    t0 = time.perf_counter()
    out = Path(out)
    plan = plan_run(scene, config)
    loaded = LoadedRun(plan)
    todo = set(open_run(plan, out, resume=resume, overwrite=overwrite))
    n_shards = plan.n_shards
    for k in range(n_shards):
        if k in todo:
            loaded.compute_shard(out, k)
        if progress is not None:
            progress("paths", k + 1, n_shards)
    n_rows, map_names, image_paths = loaded.finish(out, progress=progress, images=images)
    return SimulationResult(
        run_dir=out,
        channels=out / CHANNELS,
        manifest=out / MANIFEST,
        n_receivers=len(plan.rx),
        n_samples=n_rows,
        n_shards=n_shards,
        shards_computed=len(todo),
        shards_reused=n_shards - len(todo),
        radio_maps=tuple(map_names),
        images=tuple(image_paths),
        seconds=time.perf_counter() - t0,
    )
