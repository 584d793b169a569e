"""``images/`` of a run: radio-map heatmaps [dB] and one MP4 per trajectory."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from scenekit.atomic import atomic_path
from scenekit.dataset.plots import floor_plan_segments, save_heatmap_png
from scenekit.dataset.video import TrajectoryFrame, write_trajectory_mp4
from scenekit.rt.config import SimulationConfig
from scenekit.rt.sim_compute import RadioMapResult, Receivers
from scenekit.rt.sim_scene import scene_meshes

__all__ = ["write_images"]

IMAGES = "images"
MAX_FRAMES = 300


def _horizontal(m: RadioMapResult) -> bool:
    return m.kind == "planar" and max(abs(x) for x in m.orientation[1:]) < 1e-6


def _frames(
    out: Path,
    n_shards: int,
    rx_idx: npt.NDArray[np.int64],
    rx: Receivers,
    tx: int,
    tx_pos: npt.NDArray[np.float64],
) -> list[TrajectoryFrame]:
    """Per-sample receiver, gain and path polylines (tx -> bounces -> rx), read from the shards."""
    import h5py

    from scenekit.dataset.layout import shard_name

    wanted = set(int(i) for i in rx_idx)
    frames: dict[int, TrajectoryFrame] = {}
    for k in range(n_shards):
        with h5py.File(out / shard_name(k), "r") as h5:
            index = h5["rx/index"][()]
            hit = [j for j, g in enumerate(index) if int(g) in wanted]
            if not hit:
                continue
            gain = h5["summary/path_gain_db"][()]
            valid = h5["paths/valid"][()]
            a = h5["paths/a"][()]
            inter = h5["paths/interactions"][()]
            verts = h5["paths/vertices"][()] if "paths/vertices" in h5 else None
            for j in hit:
                g = int(index[j])
                polys, gains = [], []
                if verts is not None:
                    p_pow = (np.abs(a[j, :, tx, :, :]) ** 2).mean(axis=(0, 1))
                    for p in np.nonzero(valid[j, tx])[0]:
                        depth = int((inter[:, j, tx, p] != 0).sum())
                        pts = [tx_pos, *(verts[d, j, tx, p] for d in range(depth)), rx.positions[g]]
                        polys.append(np.array(pts, dtype=np.float64).reshape(-1, 3))
                        gains.append(float(10 * np.log10(max(float(p_pow[p]), 1e-30))))
                frames[g] = TrajectoryFrame(
                    rx=rx.positions[g],
                    time_s=float(rx.times[g]),
                    path_gain_db=float(gain[j, tx]),
                    paths=polys,
                    path_gains_db=gains,
                )
    return [frames[int(i)] for i in rx_idx if int(i) in frames]


def render_paths_png(out: Path, scene: Any, cfg: SimulationConfig, rx: Receivers) -> Path:
    """A Mitsuba render (oblique, from above) of the scene with the paths of the first receivers."""

    from scenekit.rt.backend import import_sionna_rt
    from scenekit.rt.sim_compute import set_receivers, solver_kwargs

    rt = import_sionna_rt()
    n = min(len(rx), cfg.output.render_num_receivers)
    set_receivers(scene, rx, np.arange(n, dtype=np.int64))
    paths = rt.PathSolver(deterministic=bool(cfg.solver.deterministic))(scene, **solver_kwargs(cfg))
    bbox = scene.mi_scene.bbox()
    lo, hi = np.array(bbox.min, dtype=float), np.array(bbox.max, dtype=float)
    c, ext = (lo + hi) / 2, float(np.max(hi - lo))
    cam = rt.Camera(
        position=[float(c[0]), float(c[1] - 0.9 * ext), float(hi[2] + 0.9 * ext)],
        look_at=[float(c[0]), float(c[1]), float(lo[2])],
    )
    dest = out / IMAGES / f"paths_{cfg.transmitters[0].name}.png"
    dest.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(dest, keep_mode=False, suffix=".tmp.png") as tmp:
        scene.render_to_file(
            camera=cam,
            filename=str(tmp),
            paths=paths,
            show_devices=True,
            resolution=(800, 600),
            num_samples=int(cfg.output.render_samples_per_pixel),
        )
    return dest


def write_images(
    out: Path,
    scene: Any,
    cfg: SimulationConfig,
    rx: Receivers,
    maps: list[RadioMapResult],
    n_shards: int,
    progress: Callable[[str, int, int], None] | None = None,
) -> list[Path]:
    """Heatmap PNG per (horizontal map, tx) and an MP4 per trajectory set; returns the paths."""
    folder = out / IMAGES
    meshes = scene_meshes(scene)
    tx_xy = np.array([t.position_m[:2] for t in cfg.transmitters], dtype=np.float64)
    rx_xy = rx.positions[:, :2] if len(rx) else None
    written: list[Path] = []
    seg_cache: dict[float, npt.NDArray[np.float64]] = {}

    def segments(z: float) -> npt.NDArray[np.float64]:
        if z not in seg_cache:
            seg_cache[z] = floor_plan_segments(meshes, z)
        return seg_cache[z]

    for m in maps:
        if not _horizontal(m):
            continue
        z = float(m.center[2])
        with np.errstate(divide="ignore"):
            db = 10 * np.log10(m.path_gain.astype(np.float64))
        for t, tcfg in enumerate(cfg.transmitters):
            written.append(
                save_heatmap_png(
                    folder / f"radio_map_{m.name}_{tcfg.name}.png",
                    db[t],
                    m.cell_centers,
                    segments(z),
                    tx_xy,
                    rx_xy,
                    f"{m.name}: path gain from {tcfg.name} at z = {z:g} m, "
                    f"{cfg.frequency_hz / 1e9:g} GHz",
                )
            )
    if cfg.output.render_paths and len(rx):
        written.append(render_paths_png(out, scene, cfg, rx))
    trajectories = [r for r in cfg.receivers if r.kind == "trajectory"]
    if cfg.output.video and trajectories and n_shards:
        background = next((m for m in maps if _horizontal(m)), None)
        sets = np.array(rx.sets)
        for n, r in enumerate(trajectories):
            idx = np.nonzero(sets == r.name)[0]
            if len(idx) > MAX_FRAMES:
                idx = idx[np.linspace(0, len(idx) - 1, MAX_FRAMES).round().astype(int)]
            z = float(np.median(rx.positions[idx, 2]))
            bg_db = None
            if background is not None:
                with np.errstate(divide="ignore"):
                    bg_db = 10 * np.log10(background.path_gain[0].astype(np.float64))
            tx0 = np.asarray(cfg.transmitters[0].position_m, dtype=np.float64)
            frames = _frames(out, n_shards, idx.astype(np.int64), rx, 0, tx0)
            written.append(
                write_trajectory_mp4(
                    folder / f"trajectory_{r.name}_{cfg.transmitters[0].name}.mp4",
                    frames,
                    map_db=bg_db,
                    cell_centers=background.cell_centers if background is not None else None,
                    segments=segments(z),
                    tx_xy=tx_xy,
                    title=f"{r.name} from {cfg.transmitters[0].name}",
                    fps=cfg.output.video_fps,
                )
            )
            if progress is not None:
                progress("videos", n + 1, len(trajectories))
    return written
