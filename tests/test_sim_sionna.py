"""``simulate`` with real Sionna RT: equal to direct Sionna calls, Friis, Doppler, best beam, images."""

from __future__ import annotations

import math
from pathlib import Path
from types import ModuleType
from typing import Any

import h5py
import numpy as np
import pytest

import scenekit.dataset
from scenekit.convert import convert_xml
from scenekit.errors import ConfigError
from scenekit.rt.config import PlanarRadioMapConfig, SimulationConfig, parse_config
from scenekit.rt.simulate import simulate
from scenekit.scan.geometry import box_mesh
from scenekit.scene.model import RadioMaterialSpec, Scene, SceneObject
from scenekit.scene.scenedir import write_scene_dir

from .conftest import sionna_scene_xml

C = 299_792_458.0


def box(lo: tuple[float, float, float], hi: tuple[float, float, float]) -> tuple[Any, Any]:
    """A closed axis-aligned box: 8 vertices, 12 outward triangles."""
    return box_mesh(lo, hi)


def tiny_scene_dir(out: Path) -> Path:
    """One concrete block at x -2..2, y 30..34, z 0..4 m, written by the core scene-dir writer."""
    spec = RadioMaterialSpec(kind="itu", itu_type="concrete", thickness_m=0.2)
    scene = Scene(objects=(SceneObject(name="block", mesh="meshes/block.ply", material=spec),))
    write_scene_dir(scene, {"block": box((-2, 30, 0), (2, 34, 4))}, out)
    return out


@pytest.fixture(scope="module")
def tiny(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tiny_scene_dir(tmp_path_factory.mktemp("tiny") / "scene")


AZ_DEG = (-40.0, 0.0, 25.0)
SPEED = 5.0


def los_config(**over: Any) -> SimulationConfig:
    points = [
        [20 * math.cos(math.radians(a)), 20 * math.sin(math.radians(a)), 10.0] for a in AZ_DEG
    ]
    data: dict[str, Any] = {
        "frequency_hz": 3.5e9,
        "tx_array": {"num_rows": 1, "num_cols": 8},
        "transmitters": [{"name": "bs", "position_m": [0, 0, 10], "orientation_rad": [0, 0, 0]}],
        "receivers": [
            {"kind": "points", "name": "ring", "positions_m": points},
            {
                "kind": "trajectory",
                "name": "away",
                "start_m": [-10, 0, 10],
                "end_m": [-30, 0, 10],
                "num_samples": 4,
                "speed_m_per_s": SPEED,
            },
        ],
        "solver": {
            "max_depth": 0,
            "specular_reflection": False,
            "refraction": False,
            "samples_per_src": 10_000,
        },
        "beams": {"codebook": "dft", "oversampling": 4},
        "output": {"images": False},
    }
    data.update(over)
    return parse_config(data)


def test_friis_doppler_and_best_beam_in_los(tiny: Path, tmp_path: Path) -> None:
    cfg = los_config()
    res = simulate(tiny, cfg, tmp_path / "run")
    lam = C / cfg.frequency_hz
    with scenekit.dataset.open(res.run_dir, verify=True) as ds:
        assert len(ds) == 3 + 4
        az_beams = ds._root["codebook/azimuth"][()]
        for row_i in range(len(ds)):
            s = ds[row_i]
            row = s.row
            d = math.dist((row["rx_x_m"], row["rx_y_m"], row["rx_z_m"]), (0, 0, 10))
            friis_db = 20 * math.log10(lam / (4 * math.pi * d))
            assert row["los"] and row["n_paths"] == 1
            assert abs(row["path_gain_db"] - friis_db) < 0.1, (row, friis_db)
            if row["rx_set"] == "ring":
                true_az = math.atan2(row["rx_y_m"], row["rx_x_m"])
                best = row["best_beam"]
                # the best beam is (one of) the codebook's closest directions to the receiver
                dist = np.abs(np.sin(az_beams) - math.sin(true_az))
                assert dist[best] <= dist.min() + 1e-9, row
                assert abs(math.degrees(az_beams[best] - true_az)) < 8
            else:  # moving straight away from the tx at SPEED: Doppler -v/lambda
                dop = s["doppler"][s["valid"]]
                assert dop.shape == (1,) and dop[0] == pytest.approx(-SPEED / lam, rel=1e-4)
        assert ds.attrs["sionna_rt_version"].startswith("2.2")
        assert ds.attrs["scene_sha256"] and ds.attrs["config_json"] == cfg.to_json()


def test_bad_setups_fail_before_tracing(tiny: Path, tmp_path: Path) -> None:
    inside = los_config(receivers=[{"kind": "points", "positions_m": [[0.0, 32.0, 1.0]]}])
    with pytest.raises(ConfigError, match='inside object "block"'):
        simulate(tiny, inside, tmp_path / "a")
    assert not (tmp_path / "a").exists()
    with pytest.raises(ConfigError, match="empty grid"):
        cfg = los_config(
            radio_maps=[
                {"name": "m", "center_m": [0, 0, 1], "size_m": [0.5, 4], "cell_size_m": [1, 1]}
            ]
        )
        simulate(tiny, cfg, tmp_path / "b")


def _sionna_direct(
    rt: ModuleType, xml: Path, cfg: SimulationConfig, rx_pos: np.ndarray, rx_vel: np.ndarray
) -> dict[str, Any]:
    """The hand-written Sionna RT 2.2 script the dataset must agree with."""
    import mitsuba as mi

    scene = rt.load_scene(str(xml), merge_shapes=False)
    scene.frequency = cfg.frequency_hz
    scene.bandwidth = cfg.bandwidth_hz
    scene.tx_array = rt.PlanarArray(num_rows=1, num_cols=4, pattern="iso", polarization="V")
    scene.rx_array = rt.PlanarArray(num_rows=1, num_cols=1, pattern="iso", polarization="V")
    t = cfg.transmitters[0]
    scene.add(
        rt.Transmitter(
            t.name, position=list(t.position_m), orientation=[0.0, 0.0, 0.0], power_dbm=t.power_dbm
        )
    )
    for i, (p, v) in enumerate(zip(rx_pos, rx_vel, strict=True)):
        scene.add(
            rt.Receiver(f"r{i}", position=[float(x) for x in p], velocity=[float(x) for x in v])
        )
    s = cfg.solver
    paths = rt.PathSolver(deterministic=True)(
        scene,
        max_depth=s.max_depth,
        samples_per_src=s.samples_per_src,
        synthetic_array=True,
        seed=s.seed,
    )
    a, tau = paths.cir(normalize_delays=False, out_type="numpy")
    freqs = rt.subcarrier_frequencies(cfg.ofdm.num_subcarriers, cfg.ofdm.subcarrier_spacing_hz)
    h = paths.cfr(frequencies=freqs, normalize_delays=False, out_type="numpy")
    m = cfg.radio_maps[0]
    assert isinstance(m, PlanarRadioMapConfig) and m.center_m is not None and m.size_m is not None
    rm = rt.RadioMapSolver()(
        scene,
        center=mi.Point3f(*m.center_m),
        orientation=mi.Point3f(0, 0, 0),
        size=mi.Point2f(*m.size_m),
        cell_size=mi.Point2f(*m.cell_size_m),
        samples_per_tx=m.samples_per_tx,
        max_depth=s.max_depth,
        seed=s.seed,
    )
    return {"a": a, "tau": tau, "h": h, "freqs": np.asarray(freqs), "rm": rm.path_gain.numpy()}


def test_street_canyon_equals_direct_sionna(rt: ModuleType, tmp_path: Path) -> None:
    src = sionna_scene_xml("simple_street_canyon")
    scene_dir = tmp_path / "canyon"
    convert_xml(src, scene_dir)
    cfg = parse_config(
        {
            "frequency_hz": 3.5e9,
            "tx_array": {"num_cols": 4},
            "transmitters": [
                {"name": "bs", "position_m": [-30, 0, 20], "orientation_rad": [0, 0, 0]}
            ],
            "receivers": [
                {"kind": "points", "positions_m": [[40, 5, 1.5], [0, 3, 1.5], [-60, -5, 1.5]]},
                {
                    "kind": "trajectory",
                    "name": "walk",
                    "start_m": [-40, 0, 1.5],
                    "end_m": [40, 0, 1.5],
                    "num_samples": 5,
                    "speed_m_per_s": 2.0,
                },
            ],
            "solver": {"max_depth": 2, "samples_per_src": 100_000, "seed": 7},
            "ofdm": {"num_subcarriers": 16},
            "radio_maps": [
                {
                    "name": "street",
                    "center_m": [0, 0, 1.5],
                    "size_m": [160, 100],
                    "cell_size_m": [4, 4],
                    "samples_per_tx": 200_000,
                }
            ],
            "output": {"receivers_per_shard": 64, "video_fps": 5},
        }
    )
    res = simulate(scene_dir, cfg, tmp_path / "run")
    with (
        h5py.File(res.run_dir / "shards" / "samples-00000.h5", "r") as sh,
        h5py.File(res.channels, "r") as root,
    ):
        pos, vel = sh["rx/position"][()], sh["rx/velocity"][()]
        # the same scene file (the converted dir): its PLYs order vertices differently from the
        # original, which moves Monte-Carlo radio-map samples, while paths agree either way
        ref = _sionna_direct(rt, scene_dir / "scene.xml", cfg, pos, vel)
        np.testing.assert_allclose(sh["cfr/frequency"][()], ref["freqs"])
        np.testing.assert_allclose(sh["cir/a"][()], ref["a"], rtol=1e-5, atol=1e-12)
        np.testing.assert_allclose(sh["cir/tau"][()], ref["tau"], rtol=1e-6)
        np.testing.assert_allclose(sh["cfr/H"][()], ref["h"], rtol=1e-4, atol=1e-10)
        pg = root["radio_maps/street/path_gain"][()]
        assert pg.shape == ref["rm"].shape and (pg > 0).mean() > 0.5
        np.testing.assert_allclose(pg, ref["rm"], rtol=1e-4, atol=1e-15)
        # units, axes and valid masks are in the file
        assert sh["cir/a"].attrs["axes"] == "rx,rx_ant,tx,tx_ant,path,time"
        assert sh["paths/tau"].attrs["units"] == "s" and sh["paths/phi_r"].attrs["units"] == "rad"
        assert sh["paths/valid"].dtype == bool and sh["cfr/H"].compression == "gzip"
        assert root["radio_maps/street/rss"].attrs["units"] == "W"
        names = [n.decode() for n in root["scene/object_names"][()]]
        assert "floor" in names and "building_1" in names
    with scenekit.dataset.open(res.run_dir) as ds:
        hit = [
            ds[i].bounce_objects(p)
            for i in range(len(ds))
            for p in range(int(ds[i]["valid"].sum()))
        ]
        assert ["floor"] in hit  # a ground reflection, named
    images = sorted(p.name for p in (res.run_dir / "images").iterdir())
    assert images == ["radio_map_street_bs.png", "trajectory_walk_bs.mp4"]
    assert (res.run_dir / "images" / "trajectory_walk_bs.mp4").stat().st_size > 1000
    assert (res.run_dir / "manifest.csv").read_text().count("\n") == 1 + 8


def test_manifest_paths_stay_inside_the_run(tiny: Path, tmp_path: Path) -> None:
    """A manifest from elsewhere cannot make the reader open files outside its run folder."""
    from scenekit.dataset.manifest import MANIFEST
    from scenekit.errors import SceneFormatError

    res = simulate(tiny, los_config(), tmp_path / "run")
    manifest = res.run_dir / MANIFEST
    text = manifest.read_text(encoding="utf-8")
    with scenekit.dataset.open(res.run_dir) as ds:
        shard = str(ds.rows[0]["shard"])
    (tmp_path / "outside.h5").write_bytes((res.run_dir / shard).read_bytes())
    manifest.write_text(text.replace(shard, "../outside.h5"), encoding="utf-8")
    with (
        pytest.raises(SceneFormatError, match="leads outside the dataset folder"),
        scenekit.dataset.open(res.run_dir, verify=True),
    ):
        pass
    with scenekit.dataset.open(res.run_dir) as ds, pytest.raises(SceneFormatError):
        ds[0]
