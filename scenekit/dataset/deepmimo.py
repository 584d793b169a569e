"""Export a ``scenekit simulate`` run dir as a DeepMIMO v4 scenario (docs/deepmimo.md).

The scenario folder holds ``params.json`` (ray-tracing parameters, TX/RX sets, materials,
scene block), one ``.npz`` per path quantity per (TX set, TX, RX set) named
``{key}_t{tx_set:03}_tx{tx:03}_r{rx_set:03}.npz`` with one array ``key``, and, when the
scene dir the run was traced on is still there unchanged, its triangle meshes (DeepMIMO's
lossless ``vertices.npz`` + ``faces.npz`` + ``materials.npz`` + ``objects.json``).

Units as DeepMIMO reads them: ``power`` [dBW] = 20 log10 |a| (the received power of a 1 W
transmitter, i.e. the path gain), ``phase`` [deg], ``delay`` [s], ``aoa_az``/``aod_az``
azimuths [deg], ``aoa_el``/``aod_el`` zenith angles [deg] (Sionna's theta), positions [m].
Paths are sorted strongest first and padded with NaN. The whole folder is written in a staging
folder and renamed into place, so a failed export leaves nothing behind.
"""

from __future__ import annotations

import io
import json
import math
import zipfile
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from scenekit.atomic import atomic_dir
from scenekit.dataset.layout import CHANNELS, IMAGES_DIR, MANIFEST
from scenekit.dataset.reader import SENSORS, Dataset, open_run
from scenekit.errors import ConfigError, OutputExistsError, SceneFormatError, ScenekitError

__all__ = ["DEEPMIMO_FORMAT_VERSION", "ExportReport", "export_deepmimo", "matrix_filename"]

DEEPMIMO_FORMAT_VERSION = "4.0.5"
"""The DeepMIMO release whose scenario layout this writes (``params.json`` ``version``)."""

PARAMS_JSON = "params.json"
RAYTRACER_NAME = "Sionna Ray Tracing"  # DeepMIMO's name for Sionna RT (its consts module)
INVALID_NAME_CHARS = set("/\\:*?\"'<>|\n")  # DeepMIMO refuses these in scenario names
NPZ_DATE = (1980, 1, 1, 0, 0, 0)  # fixed zip timestamps: the same run gives the same bytes

# Sionna RT InteractionType per bounce -> DeepMIMO digit (R 1, D 2, S 3, T 4; LoS is 0)
_SIONNA_TO_DEEPMIMO = {1: 1, 2: 3, 4: 4, 8: 2}
_EXACT_F32_DIGITS = 7  # float32 holds every integer up to 2**24: codes of <= 7 bounces

ItuProperties = Callable[[str, float], tuple[float, float]]
"""``(itu_type, frequency [Hz]) -> (eps_r, sigma [S/m])``, e.g. from ``scenekit.materials.itu``."""


@dataclass(frozen=True)
class ExportReport:
    """What an export wrote and what it could not carry over (that stays in the run dir)."""

    scenario_dir: Path
    name: str
    files: tuple[str, ...]
    tx_sets: tuple[str, ...]
    rx_sets: tuple[str, ...]
    n_links: int
    max_paths: int
    scene_exported: bool
    not_exported: tuple[str, ...]
    notes: tuple[str, ...] = field(default=())

    def load_snippet(self) -> str:
        """Python lines that load the scenario with ``deepmimo`` 4."""
        return (
            "import deepmimo as dm\n"
            f"dm.config.set('scenarios_folder', {str(self.scenario_dir.parent)!r})\n"
            f"dataset = dm.load({self.scenario_dir.name!r}"
            + (f", max_paths={self.max_paths}" if self.max_paths > 25 else "")
            + ")\n"
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary."""
        return {
            "scenario_dir": str(self.scenario_dir),
            "name": self.name,
            "files": list(self.files),
            "tx_sets": list(self.tx_sets),
            "rx_sets": list(self.rx_sets),
            "links": self.n_links,
            "max_paths": self.max_paths,
            "scene_exported": self.scene_exported,
            "not_exported": list(self.not_exported),
            "notes": list(self.notes),
            "load": self.load_snippet(),
        }


def matrix_filename(key: str, tx_set: int, tx: int, rx_set: int) -> str:
    """DeepMIMO's file name of one matrix of the link (TX set, TX index in it, RX set)."""
    return f"{key}_t{tx_set:03}_tx{tx:03}_r{rx_set:03}.npz"


# --------------------------------------------------------------------------------------------
# reading the run


@dataclass
class _Links:
    """Per-path arrays of one (tx, rx set): rows are the set's receivers in global order."""

    rx_pos: npt.NDArray[np.float32]
    a: npt.NDArray[np.complex64]  # [rx, path] gain of the first tx/rx antenna ports
    tau: npt.NDArray[np.float32]
    theta_t: npt.NDArray[np.float32]
    phi_t: npt.NDArray[np.float32]
    theta_r: npt.NDArray[np.float32]
    phi_r: npt.NDArray[np.float32]
    valid: npt.NDArray[np.bool_]
    inter: npt.NDArray[np.uint32]  # [rx, path, depth]
    vertices: npt.NDArray[np.float32] | None  # [rx, path, depth, 3]


def _s(x: Any) -> str:
    return x.decode() if isinstance(x, bytes) else str(x)


def _open_verified(run_dir: Path) -> Dataset:
    """The run, with every shard checked against the manifest; one-line errors."""
    if not run_dir.is_dir():
        raise SceneFormatError(
            f"run dir not found: {run_dir}", hint="pass the -o folder of `scenekit simulate`"
        )
    if not (run_dir / CHANNELS).is_file():
        raise SceneFormatError(
            f"{run_dir} has no {CHANNELS}: the run is incomplete or not a scenekit run",
            hint="finish it with `scenekit simulate ... --resume`",
        )
    try:
        ds = open_run(run_dir)
    except ScenekitError:
        raise
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise SceneFormatError(
            f"cannot read the run: {exc}",
            path=run_dir,
            hint="the manifest or channels.h5 was edited or damaged; rerun `scenekit simulate`",
        ) from None
    try:
        ds.verify()
    except BaseException:
        ds.close()
        raise
    return ds


def _bad_manifest(run_dir: Path, what: str) -> SceneFormatError:
    return SceneFormatError(
        f"{MANIFEST} does not match the shards: {what}",
        path=run_dir / MANIFEST,
        hint="the manifest was edited; rerun `scenekit simulate` (or restore the file)",
    )


@dataclass(frozen=True)
class _Root:
    """What the export needs from channels.h5 besides the shards."""

    tx_names: list[str]
    tx_pos: npt.NDArray[np.float32]
    n_rx: int
    material_lines: list[str]
    has_codebook: bool


def _read_root(run_dir: Path) -> _Root:
    import h5py

    with h5py.File(run_dir / CHANNELS, "r") as h5:
        return _Root(
            tx_names=[_s(x) for x in h5["tx/name"][()]],
            tx_pos=h5["tx/position"][()].astype(np.float32),
            n_rx=int(h5["rx/position"].shape[0]),
            material_lines=[_s(x) for x in h5["scene/materials"][()]]
            if "scene/materials" in h5
            else [],
            has_codebook="codebook" in h5,
        )


def _read_links(ds: Dataset, root: _Root) -> tuple[dict[tuple[int, str], _Links], list[str], bool]:
    """Every (tx index, rx set) link block, the rx set names in order, and whether vertices exist.

    Cross-checks each manifest row against its shard (receiver index, position, set, tx), so
    an edited manifest is refused even when the shard hashes still match.
    """
    import h5py

    tx_names = root.tx_names
    n_tx = len(tx_names)
    rows_by_shard: dict[str, list[dict[str, Any]]] = {}
    for row in ds.rows:
        rows_by_shard.setdefault(str(row["shard"]), []).append(row)
    n_rx_total = root.n_rx
    if len(ds.rows) != n_rx_total * n_tx:
        raise _bad_manifest(
            ds.run_dir, f"{len(ds.rows)} rows for {n_rx_total} receivers x {n_tx} transmitters"
        )

    per_rx: dict[int, dict[str, Any]] = {}
    has_vertices = True
    set_order: list[str] = []
    for rel, rows in rows_by_shard.items():
        with h5py.File(ds.path_of(rel), "r") as h5:
            index = h5["rx/index"][()]
            pos = h5["rx/position"][()]
            sets = [_s(x) for x in h5["rx/set"][()]]
            a = h5["paths/a"][:, 0, :, 0, :]  # [rx, tx, path]: first rx and tx antenna ports
            arrays = {k: h5[f"paths/{k}"][()] for k in ("tau", "theta_t", "phi_t", "theta_r")}
            arrays["phi_r"] = h5["paths/phi_r"][()]
            valid = h5["paths/valid"][()].astype(bool)
            inter = np.moveaxis(h5["paths/interactions"][()], 0, -1)  # [rx, tx, path, depth]
            verts = np.moveaxis(h5["paths/vertices"][()], 0, -2) if "paths/vertices" in h5 else None
        has_vertices = has_vertices and verts is not None
        for row in rows:
            j, t = int(row["shard_rx"]), int(row["tx_index"])
            if not (0 <= j < len(index)) or not (0 <= t < n_tx):
                raise _bad_manifest(ds.run_dir, f"row {row['sample_id']} points outside {rel}")
            got = (int(index[j]), sets[j], tx_names[t])
            want = (int(row["rx_index"]), str(row["rx_set"]), str(row["tx_name"]))
            xyz = (float(row["rx_x_m"]), float(row["rx_y_m"]), float(row["rx_z_m"]))
            if got != want or not np.allclose(pos[j], xyz, atol=1e-3):
                raise _bad_manifest(
                    ds.run_dir, f"row {row['sample_id']} disagrees with {rel} receiver {j}"
                )
            link = per_rx.setdefault(int(index[j]), {"set": sets[j], "pos": pos[j], "tx": {}})
            link["tx"][t] = (
                a[j, t],
                *(arrays[k][j, t] for k in ("tau", "theta_t", "phi_t", "theta_r", "phi_r")),
                valid[j, t],
                inter[j, t],
                None if verts is None else verts[j, t],
            )
    if sorted(per_rx) != list(range(n_rx_total)) or any(
        len(v["tx"]) != n_tx for v in per_rx.values()
    ):
        raise _bad_manifest(ds.run_dir, "some receiver-transmitter samples are missing")
    for gi in sorted(per_rx):
        if per_rx[gi]["set"] not in set_order:
            set_order.append(per_rx[gi]["set"])

    out: dict[tuple[int, str], _Links] = {}
    for t in range(n_tx):
        for set_name in set_order:
            members = [gi for gi in sorted(per_rx) if per_rx[gi]["set"] == set_name]
            blocks = [per_rx[gi]["tx"][t] for gi in members]
            out[(t, set_name)] = _Links(
                rx_pos=np.stack([per_rx[gi]["pos"] for gi in members]).astype(np.float32),
                a=np.stack([b[0] for b in blocks]),
                tau=np.stack([b[1] for b in blocks]),
                theta_t=np.stack([b[2] for b in blocks]),
                phi_t=np.stack([b[3] for b in blocks]),
                theta_r=np.stack([b[4] for b in blocks]),
                phi_r=np.stack([b[5] for b in blocks]),
                valid=np.stack([b[6] for b in blocks]),
                inter=np.stack([b[7] for b in blocks]),
                vertices=None if not has_vertices else np.stack([b[8] for b in blocks]),
            )
    return out, set_order, has_vertices


# --------------------------------------------------------------------------------------------
# DeepMIMO matrices


def interaction_codes(types: npt.NDArray[np.integer[Any]]) -> npt.NDArray[np.float64]:
    """Sionna interaction types ``[..., depth]`` -> DeepMIMO codes ``[...]`` (0 = LoS).

    Each bounce becomes one decimal digit, first bounce (from the transmitter) leftmost:
    specular reflection 1, diffraction 2, diffuse scattering 3, refraction 4; e.g. 11 is two
    reflections, 13 a reflection then a scattering.
    """
    t = np.asarray(types, dtype=np.int64)
    known = np.isin(t, [0, *_SIONNA_TO_DEEPMIMO])
    if not known.all():
        bad = sorted({int(x) for x in np.unique(t[~known])})
        raise SceneFormatError(
            f"unknown Sionna interaction types {bad} in paths/interactions",
            hint="the run was written by another Sionna version; rerun `scenekit simulate`",
        )
    digits = np.zeros_like(t)
    for s, d in _SIONNA_TO_DEEPMIMO.items():
        digits[t == s] = d
    code = np.zeros(t.shape[:-1], dtype=np.float64)
    for k in range(t.shape[-1]):
        bounce = digits[..., k] > 0
        code = np.where(bounce, code * 10 + digits[..., k], code)
    return code


def _matrices(link: _Links, frequency_hz: float) -> tuple[dict[str, npt.NDArray[Any]], int, int]:
    """DeepMIMO arrays of one link block, the number of paths kept and of active receivers.

    Sionna RT 2's ``paths.a`` leaves out the carrier phase: DeepMIMO's ``phase`` is that of
    the baseband gain ``a exp(-j 2 pi f_c tau)``, as Sionna's own CIR/CFR use it.
    """
    keep = link.valid & (np.abs(link.a) > 0)
    n_paths = keep.sum(axis=1)
    width = max(1, int(n_paths.max(initial=0)))
    mag = np.where(keep, np.abs(link.a).astype(np.float64), -np.inf)
    order = np.argsort(-mag, axis=1, kind="stable")[:, :width]  # strongest first
    slot = np.take_along_axis(keep, order, axis=1)

    def pick(x: npt.NDArray[Any]) -> npt.NDArray[Any]:
        return np.take_along_axis(x, order, axis=1)

    tau = pick(link.tau).astype(np.float64)
    a = pick(link.a).astype(np.complex128) * np.exp(-2j * np.pi * frequency_hz * tau)
    with np.errstate(divide="ignore", invalid="ignore"):
        power = 20 * np.log10(np.abs(a))
    out: dict[str, npt.NDArray[Any]] = {
        "power": power,
        "phase": np.angle(a, deg=True),
        "delay": tau,
        "aoa_az": np.rad2deg(pick(link.phi_r).astype(np.float64)),
        "aoa_el": np.rad2deg(pick(link.theta_r).astype(np.float64)),
        "aod_az": np.rad2deg(pick(link.phi_t).astype(np.float64)),
        "aod_el": np.rad2deg(pick(link.theta_t).astype(np.float64)),
    }
    for key in out:
        out[key] = np.where(slot, out[key], np.nan).astype(np.float32)
    types = np.take_along_axis(link.inter, order[:, :, None], axis=1)  # [rx, path, depth]
    types = np.where(slot[:, :, None], types, 0)
    codes = np.where(slot, interaction_codes(types), np.nan)
    bounces = (types > 0).sum(axis=-1)
    n_inter = max(1, int(bounces.max(initial=0)))
    exact32 = n_inter <= _EXACT_F32_DIGITS
    out["inter"] = codes.astype(np.float32 if exact32 else np.float64)
    pos = np.full((*order.shape, n_inter, 3), np.nan, dtype=np.float32)
    if link.vertices is not None:
        verts = np.take_along_axis(link.vertices, order[:, :, None, None], axis=1)
        for r, p in zip(*np.nonzero(slot), strict=True):
            hit = types[r, p] > 0
            pos[r, p, : int(hit.sum())] = verts[r, p][hit]
    out["inter_pos"] = pos
    return out, int(n_paths.max(initial=0)), int((n_paths > 0).sum())


def _npz_bytes(key: str, array: npt.NDArray[Any]) -> bytes:
    """A compressed ``.npz`` holding ``array`` as ``key``, with fixed timestamps."""
    body = io.BytesIO()
    np.lib.format.write_array(body, np.ascontiguousarray(array), allow_pickle=False)
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        info = zipfile.ZipInfo(f"{key}.npy", date_time=NPZ_DATE)
        info.compress_type = zipfile.ZIP_DEFLATED
        zf.writestr(info, body.getvalue())
    return buf.getvalue()


# --------------------------------------------------------------------------------------------
# scene and materials


def _scene_model(attrs: Mapping[str, Any]) -> tuple[Any, Path | None, str]:
    """The scene dir the run was traced on, if it is still there unchanged, and why not."""
    from scenekit.scene.scenedir import SCENE_JSON, read_scene_dir, scene_sha256

    xml = Path(str(attrs.get("scene_path", "")))
    folder = xml.parent
    if not str(attrs.get("scene_path", "")) or not (folder / SCENE_JSON).is_file():
        return None, None, f"the scene dir of the run ({folder}) is gone or has no {SCENE_JSON}"
    try:
        model = read_scene_dir(folder)
        files = [xml, folder / SCENE_JSON, *(folder / o.mesh for o in model.objects)]
        same = scene_sha256(folder, files) == str(attrs.get("scene_sha256", ""))
    except (ScenekitError, OSError):
        return None, None, f"the scene dir {folder} cannot be read"
    if not same:
        return None, None, f"the scene dir {folder} changed since the run (scene_sha256 differs)"
    return model, folder, ""


_LABELS = {
    "ground": "terrain",
    "terrain": "terrain",
    "vegetation": "vegetation",
    "tree": "vegetation",
    "furniture": "objects",
    "clutter": "objects",
    "object": "objects",
    "vehicle": "objects",
}


def _material_entry(
    mid: int, spec: Any, frequency_hz: float, itu: ItuProperties | None
) -> tuple[dict[str, Any], bool]:
    """One DeepMIMO material; the flag says whether eps_r/sigma are known."""
    kind = str(getattr(spec, "kind", "itu"))
    itu_type = getattr(spec, "itu_type", None)
    eps, sigma, known = math.nan, math.nan, True
    if kind == "custom":
        eps = float(spec.relative_permittivity)
        sigma = float(spec.conductivity_s_per_m or 0.0)
        name = f"custom_{mid}"
    elif kind == "absorber":
        eps, sigma, name = 1.0, 0.0, "absorber"
    else:
        name = f"itu_{itu_type}"
        if itu is not None:
            eps, sigma = itu(str(itu_type), frequency_hz)
        else:
            known = False
    scat = float(getattr(spec, "scattering_coefficient", 0.0) or 0.0)
    return {
        "id": mid,
        "name": name,
        "permittivity": eps,
        "conductivity": sigma,
        "scattering_model": "lambertian" if scat > 0 else "none",
        "scattering_coefficient": scat,
        "cross_polarization_coefficient": float(getattr(spec, "xpd_coefficient", 0.0) or 0.0),
        "alpha_r": 4.0,
        "alpha_i": 4.0,
        "lambda_param": 0.5,
        "roughness": 0.0,
        "thickness": float(getattr(spec, "thickness_m", 0.0) or 0.0),
        "vertical_attenuation": 0.0,
        "horizontal_attenuation": 0.0,
        "itu_a": None,
        "itu_b": None,
        "itu_c": None,
        "itu_d": None,
    }, known


@dataclass
class _Spec:
    """A material spec rebuilt from the run's ``/scene/materials`` lines."""

    kind: str
    itu_type: str | None
    thickness_m: float
    relative_permittivity: float | None = None
    conductivity_s_per_m: float | None = None
    scattering_coefficient: float = 0.0
    xpd_coefficient: float = 0.0


def _specs_from_run(root: _Root) -> dict[str, _Spec]:
    out: dict[str, _Spec] = {}
    for line in root.material_lines:
        name, kind, itu_type, thick = ([*line.split("\t"), "", "", ""])[:4]
        if kind:
            out[name] = _Spec(kind, itu_type or None, float(thick) if thick else 0.0)
    return out


def _scene_files(
    model: Any, folder: Path, mat_of: Mapping[str, int]
) -> tuple[dict[str, bytes], dict[str, Any]]:
    """DeepMIMO's lossless mesh representation of the scene dir's objects."""
    from scenekit.scene.mesh_io import read_mesh

    pool: list[npt.NDArray[np.float32]] = []
    faces: dict[str, npt.NDArray[np.int64]] = {}
    mats: dict[str, npt.NDArray[np.int64]] = {}
    objects: list[dict[str, Any]] = []
    offset = 0
    for k, obj in enumerate(model.objects):
        v, f = read_mesh(folder / obj.mesh)
        pool.append(np.asarray(v, dtype=np.float32))
        faces[str(k)] = np.asarray(f, dtype=np.int64) + offset
        mats[str(k)] = np.full(len(f), mat_of.get(obj.name, 0), dtype=np.int64)
        offset += len(v)
        category = str(obj.category or "").lower()
        objects.append(
            {
                "name": obj.name,
                "label": _LABELS.get(category, "buildings"),
                "id": k,
                "mesh_key": str(k),
            }
        )
    vertices = np.concatenate(pool) if pool else np.zeros((0, 3), dtype=np.float32)

    def npz_many(arrays: Mapping[str, npt.NDArray[Any]]) -> bytes:
        buf = io.BytesIO()
        with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as zf:
            for key, arr in arrays.items():
                body = io.BytesIO()
                np.lib.format.write_array(body, np.ascontiguousarray(arr), allow_pickle=False)
                zf.writestr(zipfile.ZipInfo(f"{key}.npy", date_time=NPZ_DATE), body.getvalue())
        return buf.getvalue()

    files = {
        "vertices.npz": _npz_bytes("vertices", vertices),
        "faces.npz": npz_many(faces),
        "materials.npz": npz_many(mats),
        "objects.json": (json.dumps(objects, indent=2) + "\n").encode(),
    }
    block = {
        "num_scenes": 1,
        "n_objects": len(objects),
        "n_vertices": len(vertices),
        "n_faces": int(sum(len(f) for f in faces.values())),
        "n_triangular_faces": int(sum(len(f) for f in faces.values())),
        "representation": "mesh",
    }
    return files, block


# --------------------------------------------------------------------------------------------
# the export


def _check_name(name: str) -> None:
    if not name or name != name.lower() or INVALID_NAME_CHARS & set(name):
        raise ConfigError(
            f"scenario name {name!r} is not a DeepMIMO name",
            hint="DeepMIMO looks scenarios up by lower-case folder name: use lower case and "
            "none of / \\ : * ? \" ' < > |",
        )


def _check_out(out_dir: Path, run_dir: Path, overwrite: bool) -> None:
    if out_dir.resolve() == run_dir.resolve() or run_dir.resolve() in out_dir.resolve().parents:
        raise ConfigError(
            f"{out_dir} is inside the run dir {run_dir}", hint="write the scenario elsewhere"
        )
    if out_dir.exists() and (not out_dir.is_dir() or any(out_dir.iterdir())):
        if not overwrite:
            raise OutputExistsError(f"{out_dir} already exists", hint="pass --overwrite")
        if not (out_dir / PARAMS_JSON).is_file():
            raise OutputExistsError(
                f"{out_dir} exists and is not a DeepMIMO scenario; refusing to replace it",
                hint="choose another -o",
            )


def _rt_params(cfg: Mapping[str, Any], attrs: Mapping[str, Any]) -> dict[str, Any]:
    s = cfg.get("solver", {})
    depth = int(s.get("max_depth", 0))
    diffuse = bool(s.get("diffuse_reflection", False))
    return {
        "raytracer_name": RAYTRACER_NAME,
        "raytracer_version": str(attrs.get("sionna_rt_version", "")),
        "frequency": float(cfg["frequency_hz"]),
        "max_path_depth": depth,
        "max_reflections": depth if s.get("specular_reflection", True) else 0,
        "max_diffractions": 1 if s.get("diffraction", False) else 0,
        "max_scattering": 1 if diffuse else 0,
        "max_transmissions": depth if s.get("refraction", True) else 0,
        "diffuse_reflections": max(depth - 1, 0) if diffuse else 0,
        "diffuse_diffractions": 0,
        "diffuse_transmissions": 0,
        "diffuse_final_interaction_only": True,
        "diffuse_random_phases": False,
        "terrain_reflection": bool(s.get("specular_reflection", True)),
        "terrain_diffraction": bool(s.get("diffraction", False)),
        "terrain_scattering": diffuse,
        "num_rays": int(s.get("samples_per_src", 0)),
        "ray_casting_method": "uniform",
        "synthetic_array": True,
        "ray_casting_range_az": 360.0,
        "ray_casting_range_el": 180.0,
        "gps_bbox": [0, 0, 0, 0],
        "raw_params": {
            "exported_by": f"scenekit {attrs.get('scenekit_version', '')}",
            "scenekit_config": dict(cfg),
            **{
                k: attrs[k]
                for k in (
                    "sionna_rt_version",
                    "mitsuba_version",
                    "variant",
                    "scene_path",
                    "scene_sha256",
                    "config_sha256",
                    "material_table_version",
                    "random_seed",
                    "git_commit",
                )
                if k in attrs
            },
        },
    }


def _txrx_set(
    sid: int, name: str, *, is_tx: bool, n: int, active: int, spacing: float | None
) -> dict[str, Any]:
    return {
        "name": name,
        "id_orig": sid,
        "id": sid,
        "is_tx": is_tx,
        "is_rx": not is_tx,
        "num_points": n,
        "num_active_points": active,
        "num_ant": 1,  # one port pair is exported: DeepMIMO applies its own arrays
        "dual_pol": False,
        "ant_rel_positions": [[0, 0, 0]],
        "array_orientation": [0, 0, 0],
        "grid_spacing": spacing,
    }


def _not_exported(
    ds: Dataset, root: _Root, cfg: Mapping[str, Any], has_vertices: bool
) -> list[str]:
    """What the run holds that a DeepMIMO scenario cannot (it stays in the run dir)."""
    out = [
        "CIR, CFR and taps (channels.h5 shards): DeepMIMO computes its own channels from the paths",
        "per-path Doppler [Hz] and receiver velocities/times: DeepMIMO derives Doppler from "
        "velocities you set on the dataset (rx_vel, tx_vel)",
        "per-bounce object indices (paths/objects): DeepMIMO infers inter_obj from the "
        "interaction positions and the scene meshes",
        "transmit power (tx/power_dbm): DeepMIMO powers are path gains for a 1 W (0 dBW) "
        "transmitter",
        "summary statistics of manifest.csv (path gain, delay spread, K-factor)",
    ]
    rows = ds.rows
    if any(int(r.get("best_beam", -1)) >= 0 for r in rows) or root.has_codebook:
        out.append("beam codebook and best-beam labels (channels.h5 /codebook, beams/gain_db)")
    names = ds.radio_map_names()
    if names:
        out.append(f"radio maps ({', '.join(names)}): channels.h5 /radio_maps")
    if (ds.run_dir / SENSORS).is_file() or cfg.get("sensors") or cfg.get("obstacles"):
        out.append("sensors and obstacles (LiDAR, cameras, voxels, moving obstacles): sensors.h5")
    if (ds.run_dir / IMAGES_DIR).is_dir():
        out.append("images and videos (images/)")
    if not has_vertices:
        out.append(
            "interaction positions: the run has none (output.store_vertices = false); "
            "inter_pos is all NaN"
        )
    arrays = [cfg.get("tx_array", {}), cfg.get("rx_array", {})]
    if any(
        int(a.get("num_rows", 1)) * int(a.get("num_cols", 1)) > 1
        or a.get("polarization", "V") in ("VH", "cross")
        for a in arrays
    ):
        out.append(
            "antenna arrays: only the first tx port to first rx port gain is exported; "
            "set DeepMIMO's ch_params bs_antenna/ue_antenna for arrays"
        )
    return out


def export_deepmimo(
    run_dir: Path | str,
    out_dir: Path | str,
    *,
    name: str | None = None,
    overwrite: bool = False,
    itu: ItuProperties | None = None,
) -> ExportReport:
    """Write the run in ``run_dir`` as the DeepMIMO v4 scenario folder ``out_dir``.

    ``out_dir``'s folder name is the scenario name DeepMIMO loads it by (lower case);
    ``name`` is a title recorded in ``params.json`` (default: that folder name). ``itu``
    evaluates ITU materials, ``(type, f [Hz]) -> (eps_r, sigma [S/m])``; without it their
    permittivity and conductivity are NaN. The run is verified first (shards against the
    manifest, manifest against the shards): a bad run raises a one-line
    :class:`ScenekitError` and writes nothing. The folder appears complete or not at all.
    """
    run_dir, out_dir = Path(run_dir), Path(out_dir)
    scen_name = out_dir.name
    _check_name(scen_name)
    title = scen_name if name is None else name
    if not title.strip() or "\n" in title:
        raise ConfigError(f"--name {title!r} must be a non-empty single line")
    with _open_verified(run_dir) as ds:
        _check_out(out_dir, run_dir, overwrite)
        cfg: dict[str, Any] = ds.config
        if "frequency_hz" not in cfg:
            raise SceneFormatError("channels.h5 has no config_json", path=run_dir / CHANNELS)
        try:
            root = _read_root(run_dir)
            links, rx_sets, has_vertices = _read_links(ds, root)
        except (KeyError, OSError, ValueError) as exc:
            raise SceneFormatError(
                f"cannot read the run's paths: {exc}",
                path=run_dir,
                hint="the run dir is damaged or from another scenekit; rerun `scenekit simulate`",
            ) from None
        tx_names, tx_pos = root.tx_names, root.tx_pos
        f_hz = float(cfg["frequency_hz"])
        notes: list[str] = []

        # materials: the scene dir's specs when it is unchanged, else the run's summary lines
        model, folder, why = _scene_model(ds.attrs)
        specs: dict[str, Any] = (
            {o.name: o.material for o in model.objects if o.material is not None}
            if model is not None
            else _specs_from_run(root)
        )
        mat_index: dict[Any, int] = {}
        materials: dict[str, Any] = {}
        mat_of: dict[str, int] = {}
        unknown_props = False
        for obj_name, spec in specs.items():
            key = repr(spec)
            if key not in mat_index:
                mid = len(mat_index)
                mat_index[key] = mid
                entry, known = _material_entry(mid, spec, f_hz, itu)
                unknown_props = unknown_props or not known
                materials[f"material_{mid}"] = entry
            mat_of[obj_name] = mat_index[key]
        if unknown_props:
            notes.append("ITU materials written without permittivity/conductivity (NaN)")

        files: dict[str, bytes] = {}
        scene_block: dict[str, Any] = {"num_scenes": 1}
        if model is not None and folder is not None:
            scene_files, scene_block = _scene_files(model, folder, mat_of)
            files.update(scene_files)
        else:
            notes.append(f"scene geometry not exported: {why}")

        txrx: dict[str, Any] = {}
        n_tx = len(tx_names)
        spacing_of: dict[str, float | None] = {}
        for r in cfg.get("receivers", []):
            sp = r.get("spacing_m")
            spacing_of[str(r.get("name"))] = (
                float(sp[0]) if r.get("kind") == "grid" and sp and sp[0] == sp[1] else None
            )
        for t, tname in enumerate(tx_names):
            txrx[f"txrx_set_{t}"] = _txrx_set(t, tname, is_tx=True, n=1, active=1, spacing=None)
        max_paths = 0
        for k, set_name in enumerate(rx_sets):
            sid = n_tx + k
            active = 0
            for t in range(n_tx):
                mats, width, act = _matrices(links[(t, set_name)], f_hz)
                max_paths = max(max_paths, width)
                active = max(active, act)
                mats["rx_pos"] = links[(t, set_name)].rx_pos
                mats["tx_pos"] = tx_pos[t : t + 1]
                for key, arr in mats.items():
                    files[matrix_filename(key, t, 0, sid)] = _npz_bytes(key, arr)
            n = len(links[(0, set_name)].rx_pos)
            txrx[f"txrx_set_{sid}"] = _txrx_set(
                sid, set_name, is_tx=False, n=n, active=active, spacing=spacing_of.get(set_name)
            )
        if max_paths > 25:
            notes.append(
                f"up to {max_paths} paths per receiver: deepmimo.load keeps 25 unless "
                f"given max_paths={max_paths}"
            )

        params = {
            "version": DEEPMIMO_FORMAT_VERSION,
            "rt_params": _rt_params(cfg, ds.attrs),
            "txrx_sets": txrx,
            "materials": materials,
            "scene": scene_block,
            "scenekit": {"title": title, "run_dir": str(run_dir.resolve())},
        }
        files[PARAMS_JSON] = (json.dumps(params, indent=2, allow_nan=True) + "\n").encode()
        not_exported = _not_exported(ds, root, cfg, has_vertices)

    with atomic_dir(out_dir) as stage:
        for rel, data in sorted(files.items()):
            (stage / rel).write_bytes(data)
    return ExportReport(
        scenario_dir=out_dir,
        name=title,
        files=tuple(sorted(files)),
        tx_sets=tuple(tx_names),
        rx_sets=tuple(rx_sets),
        n_links=len(ds.rows),
        max_paths=max_paths,
        scene_exported=model is not None,
        not_exported=tuple(not_exported),
        notes=tuple(notes),
    )
