"""Read a ``scenekit simulate`` run: manifest rows, per-sample channels, radio maps (h5py only)."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np
import numpy.typing as npt

from scenekit.confine import confined
from scenekit.dataset.h5 import file_sha256
from scenekit.dataset.layout import CHANNELS
from scenekit.dataset.manifest import MANIFEST, read_manifest
from scenekit.errors import SceneFormatError

__all__ = ["Dataset", "RadioMap", "Sample", "open_run"]

SENSORS = "sensors.h5"  # scenekit.rt.sensors.SENSORS_H5

# shard dataset -> (sample key, how to slice it with (j = rx in shard, t = tx))
_PER_LINK: dict[str, tuple[str, str]] = {
    "paths/a": ("a", "rx_ant_tx_ant"),
    "paths/tau": ("tau", "rtp"),
    "paths/valid": ("valid", "rtp"),
    "paths/theta_t": ("theta_t", "rtp"),
    "paths/phi_t": ("phi_t", "rtp"),
    "paths/theta_r": ("theta_r", "rtp"),
    "paths/phi_r": ("phi_r", "rtp"),
    "paths/doppler": ("doppler", "rtp"),
    "paths/interactions": ("interactions", "drtp"),
    "paths/objects": ("objects", "drtp"),
    "paths/vertices": ("vertices", "drtp"),
    "cir/a": ("cir_a", "rx_ant_tx_ant"),
    "cir/tau": ("cir_tau", "rtp"),
    "cfr/H": ("cfr", "rx_ant_tx_ant"),
    "taps/h": ("taps", "rx_ant_tx_ant"),
    "beams/gain_db": ("beam_gain_db", "rtp"),
}


@dataclass
class Sample:
    """One tx-rx(-time) sample: its manifest row and its arrays (tx and rx axes removed).

    ``a`` is ``[rx_ant, tx_ant, path]``, ``tau`` [s] / angles [rad] / ``doppler`` [Hz] are
    ``[path]``, ``interactions``/``objects`` ``[depth, path]``, ``cfr`` ``[rx_ant, tx_ant,
    time, subcarrier]``; ``object_names`` resolves ``objects`` (-1: none). Runs with sensors
    add ``lidar_*``, ``voxels``, ``camera_<name>_K``/``_E`` and :meth:`image` (docs/sensors.md).
    """

    row: dict[str, Any]
    arrays: dict[str, npt.NDArray[Any]] = field(default_factory=dict)
    object_names: tuple[str, ...] = ()
    run_dir: Path | None = None

    def __getitem__(self, key: str) -> npt.NDArray[Any]:
        return self.arrays[key]

    def image(self, camera: str) -> npt.NDArray[np.uint8]:
        """The sample's camera image as uint8 RGB [h, w, 3] (docs/sensors.md)."""
        rel = str(self.row.get(f"camera_{camera}", ""))
        if not rel or self.run_dir is None:
            raise KeyError(f"no image of camera {camera!r} for this sample")
        from PIL import Image  # matplotlib's dependency

        path = confined(self.run_dir, rel)
        if path is None:
            raise SceneFormatError(
                f"camera {camera!r}: image path {rel!r} leads outside the dataset folder",
                path=self.run_dir,
            )
        with Image.open(path) as im:
            return np.asarray(im.convert("RGB"), dtype=np.uint8)

    def bounce_objects(self, path: int) -> list[str]:
        """Names of the objects a valid path bounces on, in order."""
        ids = self.arrays["objects"][:, path]
        return [self.object_names[int(i)] for i in ids if int(i) >= 0]


@dataclass(frozen=True)
class RadioMap:
    """A stored radio map: linear path gain, RSS [W], SINR, cell centres [m], placement attrs."""

    name: str
    path_gain: npt.NDArray[np.float32]
    rss_w: npt.NDArray[np.float32]
    sinr: npt.NDArray[np.float32]
    cell_centers: npt.NDArray[np.float32]
    attrs: dict[str, Any]


class Dataset:
    """An open run directory; index it by manifest row (``ds[i]`` -> :class:`Sample`)."""

    def __init__(self, run_dir: Path, *, verify: bool = False) -> None:
        import h5py

        self.run_dir = Path(run_dir)
        manifest = self.run_dir / MANIFEST
        if not manifest.is_file():
            raise SceneFormatError(
                f"{self.run_dir} has no {MANIFEST}: the run is incomplete or not a scenekit run",
                hint="finish it with `scenekit simulate ... --resume`",
            )
        self.rows = read_manifest(manifest)
        self._root = h5py.File(self.run_dir / CHANNELS, "r")
        self.attrs: dict[str, Any] = {k: _py(v) for k, v in self._root.attrs.items()}
        self.config: dict[str, Any] = json.loads(str(self.attrs.get("config_json", "{}")))
        names = self._root["scene/object_names"][()] if "scene/object_names" in self._root else []
        self.object_names = tuple(_s(x) for x in names)
        self._shards: dict[str, Any] = {}
        self._sensors: Any = None  # sensors.h5 (docs/sensors.md), opened on first use
        if verify:
            self.verify()

    def __len__(self) -> int:
        return len(self.rows)

    def __enter__(self) -> Dataset:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def close(self) -> None:
        """Close every open HDF5 file."""
        for h5 in self._shards.values():
            h5.close()
        self._shards.clear()
        if self._sensors is not None:
            self._sensors.close()
            self._sensors = None
        self._root.close()

    def verify(self) -> None:
        """Check every shard named in the manifest exists with its recorded size and sha256."""
        seen: dict[str, tuple[str, int]] = {}
        for row in self.rows:
            seen[row["shard"]] = (row["shard_sha256"], int(row["shard_bytes"]))
        for rel, (sha, size) in seen.items():
            path = self.path_of(rel)
            if not path.is_file() or path.stat().st_size != size or file_sha256(path) != sha:
                raise SceneFormatError(
                    f"shard {rel} is missing or does not match the manifest", path=path
                )

    def path_of(self, rel: str) -> Path:
        """A manifest path inside the run folder (symlinks followed), or a one-line error."""
        path = confined(self.run_dir, rel)
        if path is None:
            raise SceneFormatError(
                f"manifest names {rel!r}, which leads outside the dataset folder",
                path=self.run_dir,
                hint="a manifest may only name files inside its own folder",
            )
        return path

    def _shard(self, rel: str) -> Any:
        import h5py

        if rel not in self._shards:
            self._shards[rel] = h5py.File(self.path_of(rel), "r")
        return self._shards[rel]

    def __getitem__(self, i: int) -> Sample:
        row = self.rows[i]
        h5 = self._shard(row["shard"])
        j, t = int(row["shard_rx"]), int(row["tx_index"])
        arrays: dict[str, npt.NDArray[Any]] = {}
        for path, (key, how) in _PER_LINK.items():
            if path not in h5:
                continue
            ds = h5[path]
            if how == "rx_ant_tx_ant":
                arrays[key] = ds[j, :, t, :, ...]
            elif how == "rtp":
                arrays[key] = ds[j, t, ...]
            else:
                arrays[key] = ds[:, j, t, ...]
        arrays["rx_position"] = h5["rx/position"][j]
        arrays["cfr_frequency"] = h5["cfr/frequency"][()]
        if int(row.get("sensor_row", -1)) >= 0:
            arrays.update(self._sensor_arrays(row))
        return Sample(row=row, arrays=arrays, object_names=self.object_names, run_dir=self.run_dir)

    def _sensor_arrays(self, row: dict[str, Any]) -> dict[str, npt.NDArray[Any]]:
        """LiDAR points, voxels and camera matrices of a row's receiver (docs/sensors.md)."""
        import h5py

        if self._sensors is None:
            self._sensors = h5py.File(self.run_dir / SENSORS, "r")
        h5, k = self._sensors, int(row["sensor_row"])
        out: dict[str, npt.NDArray[Any]] = {}
        if "lidar/offsets" in h5:
            a, b = (int(x) for x in h5["lidar/offsets"][k : k + 2])
            for key in ("points", "range", "ring", "column", "target"):
                out[f"lidar_{key}"] = h5[f"lidar/{key}"][a:b]
            out["lidar_origin"] = h5["lidar/origin"][k]
            out["lidar_target_names"] = np.array([_s(x) for x in h5["lidar/target_names"][()]])
        if "voxels/grid" in h5:
            out["voxels"] = h5["voxels/grid"][k]
        for name in h5.get("cameras", ()):
            out[f"camera_{name}_K"] = h5[f"cameras/{name}/intrinsics"][()]
            out[f"camera_{name}_E"] = h5[f"cameras/{name}/extrinsics"][k]
        if "obstacles/center" in h5 and len(h5["obstacles/names"]):
            out["obstacle_center"] = h5["obstacles/center"][k]
            out["obstacle_velocity"] = h5["obstacles/velocity"][k]
        return out

    def radio_map_names(self) -> list[str]:
        """Names of the stored radio maps."""
        return list(self._root["radio_maps"]) if "radio_maps" in self._root else []

    def radio_map(self, name: str) -> RadioMap:
        """Load one radio map by name."""
        if name not in self.radio_map_names():
            raise KeyError(f"no radio map {name!r}; have {self.radio_map_names()}")
        g = self._root[f"radio_maps/{name}"]
        return RadioMap(
            name=name,
            path_gain=g["path_gain"][()],
            rss_w=g["rss"][()],
            sinr=g["sinr"][()],
            cell_centers=g["cell_centers"][()],
            attrs={k: _py(v) for k, v in g.attrs.items()},
        )


def _s(x: Any) -> str:
    return x.decode() if isinstance(x, bytes) else str(x)


def _py(v: Any) -> Any:
    if isinstance(v, bytes):
        return v.decode()
    if isinstance(v, np.generic):
        return v.item()
    return v


def open_run(run_dir: Path | str, *, verify: bool = False) -> Dataset:
    """Open a run directory written by ``scenekit simulate``."""
    return Dataset(Path(run_dir), verify=verify)
