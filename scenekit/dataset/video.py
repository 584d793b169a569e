"""MP4 videos along a receiver trajectory: the radio map, the receiver and its paths per sample.

Frames are drawn with matplotlib (Agg) and encoded with the ffmpeg binary that the
``imageio-ffmpeg`` wheel ships (H.264, yuv420p). The file is written to a temporary name and
renamed, so a half-written video is never visible.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from scenekit.atomic import atomic_path
from scenekit.dataset.plots import heatmap_axes

__all__ = ["TrajectoryFrame", "write_trajectory_mp4"]

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class TrajectoryFrame:
    """One sample: receiver position [m], time [s], path gain [dB], path polylines ``[(n, 3)]``."""

    rx: FloatArray
    time_s: float
    path_gain_db: float
    paths: Sequence[FloatArray]
    path_gains_db: Sequence[float]


def write_trajectory_mp4(
    path: Path,
    frames: Sequence[TrajectoryFrame],
    *,
    map_db: npt.NDArray[np.floating] | None,
    cell_centers: npt.NDArray[np.floating] | None,
    segments: FloatArray,
    tx_xy: FloatArray,
    title: str,
    fps: int = 10,
) -> Path:
    """Encode ``frames`` as an H.264 MP4 at ``path`` (800x640 px)."""
    import imageio_ffmpeg
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    width, height, dpi = 800, 640, 100
    fig, ax = plt.subplots(figsize=(width / dpi, height / dpi), dpi=dpi)
    traj = np.array([f.rx[:2] for f in frames])
    heatmap_axes(ax, map_db, cell_centers, segments, tx_xy, None)
    ax.plot(traj[:, 0], traj[:, 1], "--", color="tab:orange", lw=1)
    lo, hi = (
        np.minimum(traj.min(axis=0), tx_xy.min(axis=0)),
        np.maximum(traj.max(axis=0), tx_xy.max(axis=0)),
    )
    if map_db is None:
        pad = 0.1 * float(np.max(hi - lo)) + 1.0
        ax.set_xlim(lo[0] - pad, hi[0] + pad)
        ax.set_ylim(lo[1] - pad, hi[1] + pad)
    (dot,) = ax.plot([], [], "o", color="tab:orange", mec="black", ms=8, zorder=5)
    lines = LineCollection([], cmap="plasma", linewidths=1.2, zorder=4)
    ax.add_collection(lines)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        with atomic_path(path, keep_mode=False, suffix=".tmp.mp4") as tmp:
            writer = imageio_ffmpeg.write_frames(
                str(tmp),
                (width, height),
                fps=fps,
                codec="libx264",
                pix_fmt_out="yuv420p",
                macro_block_size=16,
                ffmpeg_log_level="error",
            )
            writer.send(None)
            for f in frames:
                dot.set_data([f.rx[0]], [f.rx[1]])
                segs = [p[:, :2] for p in f.paths]
                lines.set_segments(segs)
                if segs:
                    g = np.asarray(f.path_gains_db, dtype=np.float64)
                    lines.set_array(g)
                    lines.set_clim(float(g.max()) - 40.0, float(g.max()) + 1e-6)
                gain = "no path" if not np.isfinite(f.path_gain_db) else f"{f.path_gain_db:.1f} dB"
                ax.set_title(f"{title}  t = {f.time_s:.2f} s  gain {gain}")
                fig.canvas.draw()
                rgba = np.asarray(fig.canvas.buffer_rgba())  # type: ignore[attr-defined]
                writer.send(np.ascontiguousarray(rgba[:height, :width, :3]))
            writer.close()
    finally:
        plt.close(fig)
    return path
