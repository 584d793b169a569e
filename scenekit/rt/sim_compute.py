"""Sionna calls of ``simulate``: one batched PathSolver call per shard, and the radio maps.

Results come back as :class:`scenekit.dataset.h5.Field` lists (numpy data with units and
axis names), ready to be written; nothing here writes files.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from scenekit.dataset.h5 import Field
from scenekit.dataset.stats import Codebook, beam_powers, path_stats, top_k
from scenekit.errors import ConfigError
from scenekit.rt.backend import import_mitsuba, import_sionna_rt
from scenekit.rt.config import MeshRadioMapConfig, PlanarRadioMapConfig, SimulationConfig

__all__ = ["RadioMapResult", "Receivers", "compute_radio_map", "compute_shard", "subcarriers_hz"]

INVALID_SHAPE = 0xFFFFFFFF


@dataclass(frozen=True)
class Receivers:
    """All receivers of a run, in order: positions [m], velocities [m/s], times [s], set names."""

    positions: npt.NDArray[np.float64]
    velocities: npt.NDArray[np.float64]
    times: npt.NDArray[np.float64]
    sets: tuple[str, ...]

    @classmethod
    def from_config(cls, cfg: SimulationConfig) -> Receivers:
        """Concatenate every receiver set of the config."""
        pos, vel, tim, sets = [], [], [], []
        for r in cfg.receivers:
            p = r.positions()
            pos.append(p)
            vel.append(r.velocities())
            tim.append(r.times())
            sets.extend([r.name] * len(p))
        if not pos:
            return cls(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0), ())
        return cls(np.concatenate(pos), np.concatenate(vel), np.concatenate(tim), tuple(sets))

    def __len__(self) -> int:
        return len(self.positions)


def subcarriers_hz(cfg: SimulationConfig) -> npt.NDArray[np.float64]:
    """Baseband subcarrier offsets [Hz], centred on the carrier like Sionna's helper."""
    n, df = cfg.ofdm.num_subcarriers, cfg.ofdm.subcarrier_spacing_hz
    start = -(n // 2) if n % 2 == 0 else -(n - 1) // 2
    return np.asarray((np.arange(n) + start) * df, dtype=np.float64)


def interaction_kwargs(cfg: SimulationConfig) -> dict[str, Any]:
    """Which interactions to trace, and the seed: shared by the path and radio-map solvers."""
    s = cfg.solver
    return {
        "los": bool(s.los),
        "specular_reflection": bool(s.specular_reflection),
        "diffuse_reflection": bool(s.diffuse_reflection),
        "refraction": bool(s.refraction),
        "diffraction": bool(s.diffraction),
        "edge_diffraction": bool(s.edge_diffraction),
        "diffraction_lit_region": bool(s.diffraction_lit_region),
        "seed": int(s.seed),
    }


def solver_kwargs(cfg: SimulationConfig) -> dict[str, Any]:
    """PathSolver keyword arguments (Python ints and bools, as Sionna requires)."""
    s = cfg.solver
    return {
        "max_depth": int(s.max_depth),
        "max_num_paths_per_src": int(s.max_num_paths_per_src),
        "samples_per_src": int(s.samples_per_src),
        "synthetic_array": True,
        **interaction_kwargs(cfg),
    }


def _np(x: Any) -> npt.NDArray[Any]:
    return np.asarray(x.numpy() if hasattr(x, "numpy") else x)


def set_receivers(scene: Any, rx: Receivers, index: npt.NDArray[np.int64]) -> None:
    """Replace the scene's receivers by ``rx[index]`` (names ``rx<global index>``)."""
    rt = import_sionna_rt()
    for name in list(scene.receivers):
        scene.remove(name)
    for i in index:
        p, v = rx.positions[i], rx.velocities[i]
        scene.add(
            rt.Receiver(
                f"rx{int(i)}",
                position=[float(p[0]), float(p[1]), float(p[2])],
                velocity=[float(v[0]), float(v[1]), float(v[2])],
            )
        )


_RX_TX_PATH = ("rx", "tx", "path")


@dataclass(frozen=True)
class _PathArrays:
    """The traced paths as numpy: gains a [rx, rx_ant, tx, tx_ant, path], delays tau [s],
    validity, interaction types and object indices per bounce (into ``names``, -1 none)."""

    a: npt.NDArray[np.complex64]
    tau: npt.NDArray[np.float32]
    valid: npt.NDArray[np.bool_]
    inter: npt.NDArray[np.uint32]
    obj_idx: npt.NDArray[np.int32]


@dataclass(frozen=True)
class _Responses:
    """CIR coefficients and delays [s], subcarrier offsets [Hz], CFR; sampling [Hz] and steps."""

    cir_a: Any
    cir_tau: Any
    freqs: npt.NDArray[np.float64]
    h: npt.NDArray[np.complex64]
    fs: float
    nt: int


def _path_arrays(scene: Any, paths: Any, names: list[str]) -> _PathArrays:
    """Gains, delays, validity and interactions of ``paths``; object ids mapped onto ``names``."""
    a_re, a_im = paths.a
    a = (_np(a_re) + 1j * _np(a_im)).astype(np.complex64)  # [rx, rx_ant, tx, tx_ant, path]
    tau = _np(paths.tau).astype(np.float32)
    valid = _np(paths.valid).astype(bool)
    inter = _np(paths.interactions).astype(np.uint32)
    ids = _np(paths.objects).astype(np.int64)
    pos_of = {oid: k for k, oid in enumerate(_object_ids(scene, names))}
    obj_idx = np.full(ids.shape, -1, dtype=np.int32)
    for oid, k in pos_of.items():
        obj_idx[ids == oid] = k
    return _PathArrays(a, tau, valid, inter, obj_idx)


def _responses(paths: Any, cfg: SimulationConfig) -> _Responses:
    """Sionna's CIR and CFR of ``paths`` at the configured sampling and subcarriers."""
    c = cfg.cir
    fs, nt = float(c.sampling_frequency_hz), int(c.num_time_steps)
    cir_a, cir_tau = paths.cir(
        sampling_frequency=fs,
        num_time_steps=nt,
        normalize_delays=c.normalize_delays,
        out_type="numpy",
    )
    freqs = subcarriers_hz(cfg)
    mi = import_mitsuba()
    h = paths.cfr(
        frequencies=mi.Float(freqs.astype(np.float32)),
        sampling_frequency=fs,
        num_time_steps=nt,
        normalize_delays=c.normalize_delays,
        out_type="numpy",
    ).astype(np.complex64)
    return _Responses(cir_a, cir_tau, freqs, h, fs, nt)


def _receiver_fields(rx: Receivers, index: npt.NDArray[np.int64]) -> list[Field]:
    """Index, position [m], velocity [m/s], time [s] and set of the shard's receivers."""
    return [
        Field("rx/index", index.astype(np.int64), "1", "global receiver index", ("rx",)),
        Field(
            "rx/position",
            rx.positions[index].astype(np.float32),
            "m",
            "receiver position",
            ("rx", "xyz"),
        ),
        Field(
            "rx/velocity",
            rx.velocities[index].astype(np.float32),
            "m/s",
            "receiver velocity",
            ("rx", "xyz"),
        ),
        Field("rx/time", rx.times[index], "s", "sample time along the trajectory", ("rx",)),
        Field("rx/set", np.array([rx.sets[i] for i in index]), "1", "receiver set name", ("rx",)),
    ]


def _path_fields(paths: Any, arr: _PathArrays) -> list[Field]:
    """Per-path gains, delays [s], angles [rad], Doppler [Hz], interactions and objects hit."""
    return [
        Field(
            "paths/a",
            arr.a,
            "1",
            "complex path gain (per antenna pair)",
            ("rx", "rx_ant", "tx", "tx_ant", "path"),
        ),
        Field("paths/tau", arr.tau, "s", "absolute path delay", _RX_TX_PATH),
        Field("paths/valid", arr.valid, "1", "path exists (false: padding)", _RX_TX_PATH),
        Field(
            "paths/theta_t",
            _np(paths.theta_t).astype(np.float32),
            "rad",
            "zenith angle of departure",
            _RX_TX_PATH,
        ),
        Field(
            "paths/phi_t",
            _np(paths.phi_t).astype(np.float32),
            "rad",
            "azimuth angle of departure",
            _RX_TX_PATH,
        ),
        Field(
            "paths/theta_r",
            _np(paths.theta_r).astype(np.float32),
            "rad",
            "zenith angle of arrival",
            _RX_TX_PATH,
        ),
        Field(
            "paths/phi_r",
            _np(paths.phi_r).astype(np.float32),
            "rad",
            "azimuth angle of arrival",
            _RX_TX_PATH,
        ),
        Field(
            "paths/doppler",
            _np(paths.doppler).astype(np.float32),
            "Hz",
            "Doppler shift",
            _RX_TX_PATH,
        ),
        Field(
            "paths/interactions",
            arr.inter,
            "1",
            "interaction type per bounce (0 none, 1 specular, 2 diffuse, 4 refraction, 8 diffraction)",
            ("depth", "rx", "tx", "path"),
        ),
        Field(
            "paths/objects",
            arr.obj_idx,
            "1",
            "index into /scene/object_names of the object hit per bounce (-1 none)",
            ("depth", "rx", "tx", "path"),
        ),
    ]


def _response_fields(resp: _Responses) -> list[Field]:
    """CIR coefficients, delays [s] and sample times [s]; CFR and its subcarriers [Hz]."""
    return [
        Field(
            "cir/a",
            np.asarray(resp.cir_a).astype(np.complex64),
            "1",
            "baseband CIR coefficients",
            ("rx", "rx_ant", "tx", "tx_ant", "path", "time"),
        ),
        Field(
            "cir/tau", np.asarray(resp.cir_tau).astype(np.float32), "s", "CIR delays", _RX_TX_PATH
        ),
        Field("cir/time", np.arange(resp.nt) / resp.fs, "s", "CIR sample times", ("time",)),
        Field(
            "cfr/H",
            resp.h,
            "1",
            "channel frequency response",
            ("rx", "rx_ant", "tx", "tx_ant", "time", "subcarrier"),
        ),
        Field(
            "cfr/frequency", resp.freqs, "Hz", "subcarrier offset from the carrier", ("subcarrier",)
        ),
    ]


def _summary_fields(arr: _PathArrays, cfg: SimulationConfig) -> list[Field]:
    """Per rx/tx pair: LoS, path count, path gain [dB], rx power [dBm], delay spread [s], K [dB]."""
    stats = path_stats(arr.a, arr.tau, arr.valid, arr.inter)
    tx_power_dbm = np.array([t.power_dbm for t in cfg.transmitters])
    return [
        Field("summary/los", stats.los, "1", "a line-of-sight path exists", ("rx", "tx")),
        Field("summary/n_paths", stats.n_paths, "1", "number of valid paths", ("rx", "tx")),
        Field("summary/path_gain_db", stats.path_gain_db, "dB", "total path gain", ("rx", "tx")),
        Field(
            "summary/rx_power_dbm",
            stats.path_gain_db + tx_power_dbm[None, :],
            "dBm",
            "received power (tx power + path gain)",
            ("rx", "tx"),
        ),
        Field(
            "summary/rms_delay_spread",
            stats.rms_delay_spread_s,
            "s",
            "RMS delay spread",
            ("rx", "tx"),
        ),
        Field(
            "summary/k_factor_db",
            stats.k_factor_db,
            "dB",
            "Rician K-factor (LoS / rest)",
            ("rx", "tx"),
        ),
    ]


def _vertices_field(paths: Any) -> Field:
    """Interaction points [m] per bounce."""
    return Field(
        "paths/vertices",
        _np(paths.vertices).astype(np.float32),
        "m",
        "interaction points per bounce",
        ("depth", "rx", "tx", "path", "xyz"),
    )


def _tap_fields(paths: Any, cfg: SimulationConfig, resp: _Responses) -> list[Field]:
    """Sionna's channel taps at the scene bandwidth, and their lags (1/bandwidth units)."""
    taps = paths.taps(
        bandwidth=float(cfg.bandwidth_hz),
        l_min=int(cfg.taps.l_min),
        l_max=int(cfg.taps.l_max),
        sampling_frequency=resp.fs if resp.nt > 1 else None,
        num_time_steps=resp.nt,
        normalize_delays=cfg.cir.normalize_delays,
        out_type="numpy",
    )
    return [
        Field(
            "taps/h",
            np.asarray(taps).astype(np.complex64),
            "1",
            "channel taps (sinc filter)",
            ("rx", "rx_ant", "tx", "tx_ant", "time", "lag"),
        ),
        Field(
            "taps/lag",
            np.arange(cfg.taps.l_min, cfg.taps.l_max + 1),
            "1",
            "tap index (1/bandwidth units)",
            ("lag",),
        ),
    ]


def _beam_fields(h: npt.NDArray[np.complex64], codebook: Codebook, top_k_beams: int) -> list[Field]:
    """Gain [dB] of every transmit beam over the CFR ``h``, and the strongest beams."""
    p = beam_powers(h, codebook.weights)
    with np.errstate(divide="ignore"):
        p_db = 10 * np.log10(p)
    return [
        Field(
            "beams/gain_db",
            p_db,
            "dB",
            "received power gain per transmit beam",
            ("rx", "tx", "beam"),
        ),
        Field(
            "summary/best_beam",
            np.argmax(p, axis=-1).astype(np.int32),
            "1",
            "strongest beam",
            ("rx", "tx"),
        ),
        Field(
            "summary/top_beams",
            top_k(p, top_k_beams),
            "1",
            "strongest beams, best first",
            ("rx", "tx", "k"),
        ),
        Field(
            "summary/best_beam_gain_db",
            p_db.max(axis=-1),
            "dB",
            "gain of the strongest beam",
            ("rx", "tx"),
        ),
    ]


def compute_shard(
    scene: Any,
    solver: Any,
    cfg: SimulationConfig,
    rx: Receivers,
    index: npt.NDArray[np.int64],
    codebook: Codebook | None,
    names: list[str],
) -> list[Field]:
    """Trace the receivers ``rx[index]`` in one solver call; paths, CIR, CFR, taps, beams, summary.

    ``names`` are the scene's object names in the order used for ``/paths/objects``.
    """
    set_receivers(scene, rx, index)
    paths = solver(scene, **solver_kwargs(cfg))
    arr = _path_arrays(scene, paths, names)
    resp = _responses(paths, cfg)
    summary = _summary_fields(arr, cfg)
    f = [*_receiver_fields(rx, index), *_path_fields(paths, arr), *_response_fields(resp), *summary]
    if cfg.output.store_vertices:
        f.append(_vertices_field(paths))
    if cfg.taps.enabled:
        f += _tap_fields(paths, cfg, resp)
    if codebook is not None:
        f += _beam_fields(resp.h, codebook, cfg.beams.top_k)
    return f


def _object_ids(scene: Any, names: list[str]) -> list[int]:
    return [int(scene.objects[n].object_id) for n in names]


def object_table(scene: Any) -> list[str]:
    """Object names in the scene's (XML) order: the ``/scene/object_names`` order.

    Not sorted by Sionna object id: those are pointers and change from process to process.
    """
    return list(scene.objects)


@dataclass(frozen=True)
class RadioMapResult:
    """A computed radio map: path gain (linear), RSS [W], SINR (linear), cell centres [m]."""

    name: str
    kind: str
    path_gain: npt.NDArray[np.float32]
    rss_w: npt.NDArray[np.float32]
    sinr: npt.NDArray[np.float32]
    cell_centers: npt.NDArray[np.float32]
    center: tuple[float, float, float]
    size: tuple[float, float]
    cell_size: tuple[float, float]
    orientation: tuple[float, float, float]

    def fields(self) -> list[Field]:
        """Datasets under ``/radio_maps/<name>/``."""
        g = f"radio_maps/{self.name}"
        grid = ("tx", "y", "x") if self.kind == "planar" else ("tx", "cell")
        cc_axes = ("y", "x", "xyz") if self.kind == "planar" else ("cell", "xyz")
        with np.errstate(divide="ignore"):
            pg_db = 10 * np.log10(self.path_gain.astype(np.float64))
        return [
            Field(f"{g}/path_gain", self.path_gain, "1", "path gain (linear)", grid),
            Field(f"{g}/path_gain_db", pg_db.astype(np.float32), "dB", "path gain", grid),
            Field(f"{g}/rss", self.rss_w, "W", "received signal strength", grid),
            Field(f"{g}/sinr", self.sinr, "1", "SINR (linear, noise k*T*B)", grid),
            Field(f"{g}/valid", self.path_gain > 0, "1", "cell received energy", grid),
            Field(f"{g}/cell_centers", self.cell_centers, "m", "cell centre", cc_axes),
        ]


def _planar_placement(
    scene: Any, m: PlanarRadioMapConfig
) -> tuple[tuple[float, float, float], tuple[float, float]]:
    if m.center_m is not None and m.size_m is not None:
        return m.center_m, m.size_m
    bbox = scene.mi_scene.bbox()
    lo, hi = np.array(bbox.min, dtype=float), np.array(bbox.max, dtype=float)
    c = (lo + hi) / 2
    return (float(c[0]), float(c[1]), float(m.height_m)), (
        float(hi[0] - lo[0]),
        float(hi[1] - lo[1]),
    )


def compute_radio_map(
    scene: Any, m: PlanarRadioMapConfig | MeshRadioMapConfig, cfg: SimulationConfig
) -> RadioMapResult:
    """Run Sionna's RadioMapSolver for one configured map."""
    rt = import_sionna_rt()
    mi = import_mitsuba()
    s = cfg.solver
    kwargs: dict[str, Any] = {
        "samples_per_tx": int(m.samples_per_tx),
        "max_depth": int(m.max_depth if m.max_depth is not None else s.max_depth),
        **interaction_kwargs(cfg),
    }
    solver = rt.RadioMapSolver()
    if isinstance(m, PlanarRadioMapConfig):
        center, size = _planar_placement(scene, m)
        for k in (0, 1):
            if size[k] < m.cell_size_m[k]:
                raise ConfigError(
                    f'radio map "{m.name}": size_m {size[k]:g} is smaller than cell_size_m '
                    f"{m.cell_size_m[k]:g} (empty grid)"
                )
        rm = solver(
            scene,
            center=mi.Point3f(*center),
            orientation=mi.Point3f(*m.orientation_rad),
            size=mi.Point2f(*size),
            cell_size=mi.Point2f(*m.cell_size_m),
            **kwargs,
        )
        cc = _np(rm.cell_centers).astype(np.float32)
        cell = m.cell_size_m
        orient = m.orientation_rad
        sz = np.asarray(rm.size, dtype=np.float64).ravel()
        size_out = (float(sz[0]), float(sz[1]))
    else:
        if m.surface_object not in scene.objects:
            known = ", ".join(sorted(scene.objects)[:8])
            raise ConfigError(
                f'radio map "{m.name}": no object "{m.surface_object}" in the scene (objects: {known})'
            )
        surf = scene.objects[m.surface_object].clone(name=f"rm-{m.name}", as_mesh=True)
        rt.utils.transform_mesh(surf, translation=mi.Point3f(*m.offset_m))
        rm = solver(scene, measurement_surface=surf, **kwargs)
        cc = _np(rm.cell_centers).astype(np.float32)
        if cc.ndim == 2 and cc.shape[0] == 3 and cc.shape[1] != 3:
            cc = cc.T
        center, size_out, cell, orient = (
            m.offset_m,
            (math.nan, math.nan),
            (math.nan, math.nan),
            (0.0, 0.0, 0.0),
        )
    return RadioMapResult(
        name=m.name,
        kind=m.kind,
        path_gain=_np(rm.path_gain).astype(np.float32),
        rss_w=_np(rm.rss).astype(np.float32),
        sinr=_np(rm.sinr).astype(np.float32),
        cell_centers=cc,
        center=(float(center[0]), float(center[1]), float(center[2])),
        size=size_out,
        cell_size=(float(cell[0]), float(cell[1])),
        orientation=(float(orient[0]), float(orient[1]), float(orient[2])),
    )
