"""The ``scenekit simulate`` configuration: a pydantic model read from TOML or YAML.

Unknown keys are rejected; units are in the field names (``frequency_hz``, ``position_m``,
``power_dbm``, ``orientation_rad``). Nothing here imports Sionna, so configs can be checked
without the ray tracer.
"""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import numpy.typing as npt
from pydantic import (
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    Tag,
    model_validator,
)

from scenekit.sensors.config import ObstaclesConfig, SensorsConfig
from scenekit.tomlfile import load_model, validate_model

__all__ = [
    "AntennaArrayConfig",
    "BeamConfig",
    "CirConfig",
    "GridReceivers",
    "MeshRadioMapConfig",
    "OfdmConfig",
    "OutputConfig",
    "PlanarRadioMapConfig",
    "PointReceivers",
    "ReceiverSet",
    "SimulationConfig",
    "SolverConfig",
    "TapsConfig",
    "TrajectoryReceivers",
    "TransmitterConfig",
    "load_config",
    "parse_config",
]

MIN_FREQUENCY_HZ = 1e6
MAX_FREQUENCY_HZ = 1e12

Vec3 = tuple[float, float, float]
Vec2 = tuple[float, float]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class AntennaArrayConfig(_Model):
    """A Sionna ``PlanarArray``: spacings in wavelengths, boresight along local +x."""

    num_rows: int = Field(1, ge=1, le=256)
    num_cols: int = Field(1, ge=1, le=256)
    vertical_spacing: float = Field(0.5, gt=0, description="[wavelengths]")
    horizontal_spacing: float = Field(0.5, gt=0, description="[wavelengths]")
    pattern: Literal["iso", "dipole", "hw_dipole", "tr38901"] = "iso"
    polarization: Literal["V", "H", "VH", "cross"] = "V"

    @property
    def num_ant(self) -> int:
        """Antenna ports: positions times polarizations."""
        return self.num_rows * self.num_cols * (2 if self.polarization in ("VH", "cross") else 1)


class TransmitterConfig(_Model):
    """A transmitter; give ``orientation_rad`` (z, y, x rotations) or ``look_at_m``, not both."""

    name: str = Field(min_length=1, pattern=r"^[A-Za-z0-9_.-]+$")
    position_m: Vec3
    orientation_rad: Vec3 | None = None
    look_at_m: Vec3 | None = None
    power_dbm: float = Field(30.0, ge=-100, le=100)
    velocity_m_per_s: Vec3 = (0.0, 0.0, 0.0)

    @model_validator(mode="after")
    def _one_pointing(self) -> TransmitterConfig:
        if self.orientation_rad is not None and self.look_at_m is not None:
            raise ValueError("give orientation_rad or look_at_m, not both")
        return self


class PointReceivers(_Model):
    """Receivers at explicit points [m]."""

    kind: Literal["points"]
    name: str = Field("points", min_length=1, pattern=r"^[A-Za-z0-9_.-]+$")
    positions_m: list[Vec3] = Field(min_length=1)
    velocity_m_per_s: Vec3 = (0.0, 0.0, 0.0)

    def positions(self) -> npt.NDArray[np.float64]:
        """[n, 3] positions [m]."""
        return np.asarray(self.positions_m, dtype=np.float64).reshape(-1, 3)

    def velocities(self) -> npt.NDArray[np.float64]:
        """[n, 3] velocities [m/s]."""
        return np.tile(
            np.asarray(self.velocity_m_per_s, dtype=np.float64), (len(self.positions_m), 1)
        )

    def times(self) -> npt.NDArray[np.float64]:
        """[n] sample times [s] (all zero)."""
        return np.zeros(len(self.positions_m))


class GridReceivers(_Model):
    """A horizontal grid of receivers: ``center_m`` (z is the height), ``size_m``, ``spacing_m``."""

    kind: Literal["grid"]
    name: str = Field("grid", min_length=1, pattern=r"^[A-Za-z0-9_.-]+$")
    center_m: Vec3
    size_m: Vec2
    spacing_m: Vec2

    @model_validator(mode="after")
    def _positive(self) -> GridReceivers:
        if min(self.size_m) < 0 or min(self.spacing_m) <= 0:
            raise ValueError("size_m must be >= 0 and spacing_m > 0")
        return self

    def counts(self) -> tuple[int, int]:
        """Points along x and y."""
        nx = math.floor(self.size_m[0] / self.spacing_m[0] + 1e-9) + 1
        ny = math.floor(self.size_m[1] / self.spacing_m[1] + 1e-9) + 1
        return nx, ny

    def positions(self) -> npt.NDArray[np.float64]:
        """[n, 3] positions [m], x fastest."""
        nx, ny = self.counts()
        cx, cy, cz = self.center_m
        xs = cx + (np.arange(nx) - (nx - 1) / 2) * self.spacing_m[0]
        ys = cy + (np.arange(ny) - (ny - 1) / 2) * self.spacing_m[1]
        gx, gy = np.meshgrid(xs, ys)
        return np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, cz)], axis=1)

    def velocities(self) -> npt.NDArray[np.float64]:
        """[n, 3] zero velocities [m/s]."""
        return np.zeros((int(np.prod(self.counts())), 3))

    def times(self) -> npt.NDArray[np.float64]:
        """[n] sample times [s] (all zero)."""
        return np.zeros(int(np.prod(self.counts())))


class TrajectoryReceivers(_Model):
    """A straight trajectory sampled evenly: point k is ``start + k * (end - start) / num_samples``.

    With ``speed_m_per_s`` the receiver moves along the line (Doppler) and sample k is at
    time ``k * |step| / speed`` [s].
    """

    kind: Literal["trajectory"]
    name: str = Field("trajectory", min_length=1, pattern=r"^[A-Za-z0-9_.-]+$")
    start_m: Vec3
    end_m: Vec3
    num_samples: int = Field(ge=1, le=1_000_000)
    speed_m_per_s: float = Field(0.0, ge=0, le=1000)

    def _step(self) -> npt.NDArray[np.float64]:
        diff = np.asarray(self.end_m, dtype=np.float64) - np.asarray(self.start_m, dtype=np.float64)
        return np.asarray(diff / self.num_samples, dtype=np.float64)

    def positions(self) -> npt.NDArray[np.float64]:
        """[n, 3] positions [m]."""
        k = np.arange(self.num_samples)[:, None]
        return np.asarray(
            np.asarray(self.start_m, dtype=np.float64) + k * self._step(), dtype=np.float64
        )

    def velocities(self) -> npt.NDArray[np.float64]:
        """[n, 3] velocities [m/s] along the line."""
        step = self._step()
        norm = float(np.linalg.norm(step))
        v = step / norm * self.speed_m_per_s if norm > 0 else np.zeros(3)
        return np.tile(v, (self.num_samples, 1))

    def times(self) -> npt.NDArray[np.float64]:
        """[n] sample times [s]."""
        norm = float(np.linalg.norm(self._step()))
        if self.speed_m_per_s == 0 or norm == 0:
            return np.zeros(self.num_samples)
        return np.asarray(np.arange(self.num_samples) * norm / self.speed_m_per_s, dtype=np.float64)


ReceiverSet = Annotated[
    PointReceivers | GridReceivers | TrajectoryReceivers, Field(discriminator="kind")
]


class SolverConfig(_Model):
    """Sionna ``PathSolver`` settings (also the defaults of the radio maps)."""

    max_depth: int = Field(3, ge=0, le=20)
    samples_per_src: int = Field(100_000, ge=1, le=10**9)
    max_num_paths_per_src: int = Field(1_000_000, ge=1, le=10**9)
    los: bool = True
    specular_reflection: bool = True
    diffuse_reflection: bool = False
    refraction: bool = True
    diffraction: bool = False
    edge_diffraction: bool = False
    diffraction_lit_region: bool = True
    seed: int = Field(42, ge=0, le=2**31 - 1)
    deterministic: bool = True


class CirConfig(_Model):
    """Channel impulse response sampling; ``num_time_steps > 1`` applies Doppler."""

    num_time_steps: int = Field(1, ge=1, le=10_000)
    sampling_frequency_hz: float = Field(1.0, gt=0)
    normalize_delays: bool = False


class OfdmConfig(_Model):
    """Subcarriers of the CFR, centred on the carrier."""

    num_subcarriers: int = Field(64, ge=1, le=65_536)
    subcarrier_spacing_hz: float = Field(30e3, gt=0)


class TapsConfig(_Model):
    """Discrete channel taps at the scene bandwidth (sinc filter)."""

    enabled: bool = True
    l_min: int = Field(-6, ge=-10_000, le=0)
    l_max: int = Field(20, ge=0, le=10_000)


class BeamConfig(_Model):
    """Transmit codebook swept over each sample's channel.

    ``dft``: oversampled 2-D DFT beams for the tx array; ``grid``: steering vectors on an
    azimuth/elevation grid [deg] in the array frame; ``file``: a ``.npy`` of complex weights
    ``[n_beams, n_tx_ant]``.
    """

    codebook: Literal["none", "dft", "grid", "file"] = "dft"
    oversampling: int = Field(1, ge=1, le=16)
    azimuth_deg: list[float] = Field(default_factory=lambda: [-60.0, -30.0, 0.0, 30.0, 60.0])
    elevation_deg: list[float] = Field(default_factory=lambda: [0.0])
    file: Path | None = None
    top_k: int = Field(3, ge=1, le=64)

    @model_validator(mode="after")
    def _file_needed(self) -> BeamConfig:
        if self.codebook == "file" and self.file is None:
            raise ValueError("codebook = 'file' needs file = 'weights.npy'")
        if self.codebook == "grid" and (not self.azimuth_deg or not self.elevation_deg):
            raise ValueError("codebook = 'grid' needs azimuth_deg and elevation_deg")
        return self


class PlanarRadioMapConfig(_Model):
    """A planar radio map. Without ``center_m``/``size_m`` it covers the scene at ``height_m``."""

    kind: Literal["planar"] = "planar"
    name: str = Field("map", min_length=1, pattern=r"^[A-Za-z0-9_.-]+$")
    center_m: Vec3 | None = None
    size_m: Vec2 | None = None
    orientation_rad: Vec3 = (0.0, 0.0, 0.0)
    cell_size_m: Vec2 = (1.0, 1.0)
    height_m: float = 1.5
    samples_per_tx: int = Field(1_000_000, ge=1, le=10**10)
    max_depth: int | None = Field(None, ge=0, le=20)

    @model_validator(mode="after")
    def _placement(self) -> PlanarRadioMapConfig:
        if (self.center_m is None) != (self.size_m is None):
            raise ValueError("give both center_m and size_m, or neither")
        if min(self.cell_size_m) <= 0:
            raise ValueError("cell_size_m must be > 0")
        if self.size_m is not None and min(self.size_m) <= 0:
            raise ValueError("size_m must be > 0")
        if self.size_m is not None and any(
            s < c for s, c in zip(self.size_m, self.cell_size_m, strict=True)
        ):
            raise ValueError(
                f"size_m {list(self.size_m)} is smaller than cell_size_m {list(self.cell_size_m)} "
                "(empty grid)"
            )
        return self


class MeshRadioMapConfig(_Model):
    """A radio map on a copy of a scene object's mesh moved by ``offset_m`` (one cell per triangle)."""

    kind: Literal["mesh"]
    name: str = Field("mesh_map", min_length=1, pattern=r"^[A-Za-z0-9_.-]+$")
    surface_object: str = Field(min_length=1)
    offset_m: Vec3 = (0.0, 0.0, 1.5)
    samples_per_tx: int = Field(1_000_000, ge=1, le=10**10)
    max_depth: int | None = Field(None, ge=0, le=20)


def _map_kind(value: Any) -> str:
    """Radio maps are planar unless ``kind = "mesh"``."""
    if isinstance(value, dict):
        return str(value.get("kind", "planar"))
    return str(getattr(value, "kind", "planar"))


RadioMapConfig = Annotated[
    Annotated[PlanarRadioMapConfig, Tag("planar")] | Annotated[MeshRadioMapConfig, Tag("mesh")],
    Discriminator(_map_kind),
]


class OutputConfig(_Model):
    """What goes to RUN_DIR and how it is split."""

    receivers_per_shard: int | None = Field(
        None, ge=1, le=100_000, description="receivers per shard and solver call; None: auto"
    )
    memory_budget_gib: float | None = Field(
        None,
        ge=0.05,
        le=1024,
        description="[GiB] memory one shard may use (sets the auto shard size); "
        "None: a quarter of the machine's memory, 0.5-3 GiB (scenekit.rt.shards)",
    )
    compression_level: int = Field(4, ge=0, le=9)
    store_vertices: bool = True
    images: bool = True
    video: bool = True
    video_fps: int = Field(10, ge=1, le=120)
    render_paths: bool = False
    render_num_receivers: int = Field(8, ge=1, le=64)
    render_samples_per_pixel: int = Field(32, ge=1, le=4096)


class SimulationConfig(_Model):
    """Everything ``scenekit simulate`` needs besides the scene."""

    schema_version: int = 1
    frequency_hz: float
    bandwidth_hz: float = Field(20e6, gt=0)
    temperature_k: float = Field(293.0, gt=0)
    tx_array: AntennaArrayConfig = AntennaArrayConfig()
    rx_array: AntennaArrayConfig = AntennaArrayConfig()
    transmitters: list[TransmitterConfig] = Field(min_length=1)
    receivers: list[ReceiverSet] = Field(default_factory=list)
    solver: SolverConfig = SolverConfig()
    cir: CirConfig = CirConfig()
    ofdm: OfdmConfig = OfdmConfig()
    taps: TapsConfig = TapsConfig()
    beams: BeamConfig = BeamConfig()
    radio_maps: list[RadioMapConfig] = Field(default_factory=list)
    output: OutputConfig = OutputConfig()
    sensors: SensorsConfig | None = None
    obstacles: ObstaclesConfig | None = None

    @model_validator(mode="after")
    def _checks(self) -> SimulationConfig:
        if not MIN_FREQUENCY_HZ <= self.frequency_hz <= MAX_FREQUENCY_HZ:
            raise ValueError(
                f"frequency_hz = {self.frequency_hz:g} is outside 1 MHz .. 1 THz "
                "(write Hz, e.g. 3.5e9)"
            )
        names = [t.name for t in self.transmitters]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"duplicate transmitter names: {', '.join(dup)}")
        sets = [r.name for r in self.receivers]
        dup = sorted({n for n in sets if sets.count(n) > 1})
        if dup:
            raise ValueError(f"duplicate receiver set names: {', '.join(dup)}")
        maps = [m.name for m in self.radio_maps]
        dup = sorted({n for n in maps if maps.count(n) > 1})
        if dup:
            raise ValueError(f"duplicate radio map names: {', '.join(dup)}")
        if not self.receivers and not self.radio_maps:
            raise ValueError("nothing to simulate: add [[receivers]] or [[radio_maps]]")
        if self.obstacles is not None:
            self.obstacles.check_times(self.receivers)
        if self.sensors is not None:
            self.sensors.check_sets(self.receivers)
        return self

    def to_json(self) -> str:
        """The resolved config as canonical JSON (sorted keys).

        Unset ``sensors``/``obstacles`` tables are left out, so configs without them hash as
        before (same ``config_sha256``, same shard bytes).
        """
        data = self.model_dump(mode="json")
        for key in ("sensors", "obstacles"):
            if data.get(key) is None:
                data.pop(key, None)
        return json.dumps(data, sort_keys=True, separators=(",", ":"))

    def sha256(self) -> str:
        """Hash of :meth:`to_json`."""
        return hashlib.sha256(self.to_json().encode()).hexdigest()

    @property
    def wavelength_m(self) -> float:
        """Carrier wavelength [m]."""
        return 299_792_458.0 / self.frequency_hz


# --------------------------------------------------------------------------------------------
# Loading


def parse_config(data: dict[str, Any], source: Path | str = "<config>") -> SimulationConfig:
    """Validate a config mapping; raises :class:`ConfigError` with one line naming ``source``."""
    return validate_model(data, SimulationConfig, path=source)


def load_config(path: Path) -> SimulationConfig:
    """Read a ``.toml``, ``.yaml`` / ``.yml`` or ``.json`` config file (``beams.file``
    relative to it)."""
    path = Path(path)
    cfg = load_model(path, SimulationConfig, what="simulation config")
    if cfg.beams.file is not None and not cfg.beams.file.is_absolute():
        cfg = cfg.model_copy(
            update={"beams": cfg.beams.model_copy(update={"file": path.parent / cfg.beams.file})}
        )
    return cfg
