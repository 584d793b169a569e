"""``scenekit export deepmimo``: a real Sionna RT run, exported, loaded by the real ``deepmimo``.

The round trip compares what DeepMIMO reads and computes with what scenekit stored: per-path
power, delay, angles, interaction codes and positions, and the OFDM channel DeepMIMO builds
from the paths against scenekit's own CFR (Sionna's ``paths.cfr``) at the same subcarriers.
"""

from __future__ import annotations

import csv
import math
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from typer.testing import CliRunner

import scenekit.dataset
from scenekit.cli.main import app
from scenekit.dataset.deepmimo import export_deepmimo, interaction_codes
from scenekit.errors import OutputExistsError, SceneFormatError
from scenekit.materials.itu import load_itu_table
from scenekit.rt.simulate import simulate
from scenekit.scan.geometry import box_mesh
from scenekit.scene.model import RadioMaterialSpec, Scene, SceneObject
from scenekit.scene.scenedir import write_scene_dir

try:  # an optional test dependency that `make install` / `make test` install
    import deepmimo as dm
except ImportError as exc:  # pragma: no cover - fail loudly, never skip
    raise ImportError(
        "tests/test_deepmimo.py needs the real `deepmimo` package: run `make install` "
        '(it runs pip install --no-deps "deepmimo==4.0.5")'
    ) from exc

FREQ_HZ = 3.5e9
N_SC, DF_HZ = 64, 30e3  # scenekit's default OFDM grid, centred on the carrier
TX = {"bs": (0.0, 10.0, 3.0), "bs2": (5.0, 0.0, 3.0)}
RING = [(10.0, 25.0, 1.5), (-8.0, 20.0, 1.5), (0.0, 40.0, 1.5)]  # the last one is behind the block


def _itu(itu_type: str, f_hz: float) -> tuple[float, float]:
    return load_itu_table().get(itu_type).properties_at(f_hz)


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Two transmitters, a concrete block on a ground slab, 7 receivers in 2 sets, depth 1."""
    root = tmp_path_factory.mktemp("dm")
    concrete = RadioMaterialSpec(kind="itu", itu_type="concrete", thickness_m=0.2)
    ground = RadioMaterialSpec(kind="itu", itu_type="medium_dry_ground", thickness_m=0.5)
    scene = Scene(
        objects=(
            SceneObject(name="block", mesh="meshes/block.ply", material=concrete),
            SceneObject(name="ground", mesh="meshes/ground.ply", material=ground),
        )
    )
    meshes = {
        "block": box_mesh((-2, 30, 0), (2, 34, 4)),
        "ground": box_mesh((-60, -60, -1), (60, 60, 0)),
    }
    write_scene_dir(scene, meshes, root / "scene")
    cfg: dict[str, Any] = {
        "frequency_hz": FREQ_HZ,
        "transmitters": [{"name": n, "position_m": list(p)} for n, p in TX.items()],
        "receivers": [
            {"kind": "points", "name": "ring", "positions_m": [list(p) for p in RING]},
            {
                "kind": "grid",
                "name": "grid",
                "center_m": [10, 10, 1.5],
                "size_m": [2, 2],
                "spacing_m": [2, 2],
            },
        ],
        "solver": {"max_depth": 1, "samples_per_src": 20_000},
        "ofdm": {"num_subcarriers": N_SC, "subcarrier_spacing_hz": DF_HZ},
        "output": {"images": False},
    }
    return simulate(root / "scene", cfg, root / "run").run_dir


def _load(scen_dir: Path) -> Any:
    dm.config.set("scenarios_folder", str(scen_dir.parent))
    return dm.load(scen_dir.name)


def test_roundtrip_paths_and_channels_match(run: Path, tmp_path: Path) -> None:
    out = tmp_path / "scen" / "office"
    report = export_deepmimo(run, out, name="Office twin", itu=_itu)
    assert report.tx_sets == ("bs", "bs2") and report.rx_sets == ("ring", "grid")
    assert report.scene_exported and report.n_links == 14 and not report.notes
    assert any("beam" in item for item in report.not_exported)  # the default dft codebook
    assert (out / "params.json").is_file() and "params.json" in report.files

    macro = _load(out)
    assert len(macro) == 2 * 2  # (tx set, rx set) pairs
    # materials: the ITU values at the carrier; the scene meshes with their names
    by_name = {m.name: m for m in macro[0].materials}
    assert by_name["itu_concrete"].permittivity == pytest.approx(_itu("concrete", FREQ_HZ)[0])
    assert by_name["itu_concrete"].thickness == pytest.approx(0.2)
    assert sorted(o.name for o in macro[0].scene.objects) == ["block", "ground"]

    params = dm.ChannelParameters()
    params.bs_antenna.shape = np.array([1, 1])  # scenekit's 1x1 iso arrays: no extra array gain
    params.ue_antenna.shape = np.array([1, 1])
    params.ofdm.subcarriers = N_SC
    params.ofdm.bandwidth = N_SC * DF_HZ  # DeepMIMO subcarrier k sits at k * DF_HZ
    # DeepMIMO's band starts at the carrier (k >= 0): compare scenekit's upper half
    params.ofdm.selected_subcarriers = np.arange(N_SC // 2)

    worst = {"power_db": 0.0, "delay_s": 0.0, "angle_deg": 0.0, "h_rel": 0.0}
    n_checked = 0
    with scenekit.dataset.open(run) as ds:
        rows = {(r["tx_index"], r["rx_set"], r["rx_index"]): i for i, r in enumerate(ds.rows)}
        for sub in macro:
            t = sub.txrx["tx_set_id"]
            set_name = report.rx_sets[sub.txrx["rx_set_id"] - len(report.tx_sets)]
            keys = sorted(k for k in rows if k[0] == t and k[1] == set_name)
            assert sub.n_ue == len(keys)
            np.testing.assert_array_equal(sub.tx_pos[0], np.float32(TX[report.tx_sets[t]]))
            h_dm = sub.compute_channels(params)[:, 0, 0, :]  # [ue, subcarrier]
            for u, key in enumerate(keys):
                s = ds[rows[key]]
                np.testing.assert_array_equal(sub.rx_pos[u], s["rx_position"])
                ok = s["valid"] & (np.abs(s["a"][0, 0]) > 0)
                order = np.argsort(-np.abs(s["a"][0, 0]), kind="stable")
                order = order[ok[order]]  # DeepMIMO keeps paths strongest first
                n = len(order)
                assert sub.num_paths[u] == n == s.row["n_paths"]
                assert sub.los[u] == (-1 if n == 0 else int(s.row["los"]))
                if n == 0:
                    assert np.all(h_dm[u] == 0)
                    continue
                a = s["a"][0, 0][order].astype(np.complex128)
                tau = s["tau"][order]
                # power [dBW] = 20 log10|a|, stored as float32: rounding only
                d_pow = np.abs(sub.power[u, :n] - 20 * np.log10(np.abs(a)))
                assert d_pow.max() < 1e-4
                # delays are the same float32 numbers
                np.testing.assert_array_equal(sub.delay[u, :n], tau)
                for dm_key, sk_key in (
                    ("aoa_az", "phi_r"),
                    ("aoa_el", "theta_r"),
                    ("aod_az", "phi_t"),
                    ("aod_el", "theta_t"),
                ):
                    d_ang = np.abs(sub[dm_key][u, :n] - np.degrees(s[sk_key][order]))
                    assert d_ang.max() < 1e-4, dm_key  # deg, float32 rounding
                    worst["angle_deg"] = max(worst["angle_deg"], float(d_ang.max()))
                # interaction codes: 0 LoS, 1 one reflection; positions = scenekit's vertices
                codes = interaction_codes(s["interactions"][:, order].T)
                np.testing.assert_array_equal(sub.inter[u, :n], codes)
                assert set(codes.tolist()) <= {0.0, 1.0}
                for p, c in enumerate(codes):
                    if c == 1:
                        v = s["vertices"][0, order[p]]
                        np.testing.assert_array_equal(sub.inter_pos[u, p, 0], v)
                        assert v[2] == pytest.approx(0.0, abs=1e-4) or abs(v[1] - 30) < 1e-3
                    else:
                        assert np.all(np.isnan(sub.inter_pos[u, p]))
                # The channel. DeepMIMO: H[k] = sum_p sqrt(P/N) e^{j phase} e^{-j 2 pi k df tau};
                # scenekit (Sionna paths.cfr): H(f) = sum_p a e^{-j 2 pi fc tau} e^{-j 2 pi f tau}.
                # Equal up to DeepMIMO's 1/sqrt(N) normalisation, which is undone here. What
                # remains is float32 rounding: Sionna forms the carrier phase 2 pi fc tau (about
                # 1300 rad here) in float32 (ulp 1.2e-4 rad) while the export uses float64, and
                # DeepMIMO computes in complex64 (phases stored in float32 degrees). So the bound
                # is 2e-4 of the summed path amplitudes.
                h_sk = s["cfr"][0, 0, 0, N_SC // 2 :]
                diff = np.abs(h_dm[u] * math.sqrt(N_SC) - h_sk).max()
                scale = float(np.abs(a).sum())
                assert diff <= 2e-4 * scale, (key, diff, scale)
                worst["h_rel"] = max(worst["h_rel"], diff / scale)
                worst["power_db"] = max(worst["power_db"], float(d_pow.max()))
                n_checked += 1
    assert n_checked >= 8  # some receivers see the block reflection, one sees nothing
    print(f"deepmimo round trip over {n_checked} links, worst differences: {worst}")


def test_bad_run_dir_one_error_nothing_written(run: Path, tmp_path: Path) -> None:
    def fresh(tag: str) -> Path:
        copy = tmp_path / f"run-{tag}"
        shutil.copytree(run, copy)
        return copy

    def refused(bad: Path, match: str) -> None:
        out = tmp_path / f"out-{bad.name}" / "scen"
        with pytest.raises(SceneFormatError, match=match) as err:
            export_deepmimo(bad, out, itu=_itu)
        assert "\n" not in str(err.value)
        assert not out.parent.exists() or not any(out.parent.iterdir())  # no scenario, no stage

    no_shard = fresh("shard")
    next((no_shard / "shards").glob("*.h5")).unlink()
    refused(no_shard, "missing or does not match the manifest")

    edited = fresh("moved")  # a receiver moved in the manifest; shard hashes still match
    manifest = edited / "manifest.csv"
    with open(manifest, newline="", encoding="utf-8") as fh:
        table = list(csv.reader(fh))
    table[1][table[0].index("rx_x_m")] = "99.0"
    with open(manifest, "w", newline="", encoding="utf-8") as fh:
        csv.writer(fh, lineterminator="\n").writerows(table)
    refused(edited, "manifest.csv does not match the shards")

    dropped = fresh("dropped")  # a row deleted
    lines = (dropped / "manifest.csv").read_text(encoding="utf-8").splitlines(keepends=True)
    (dropped / "manifest.csv").write_text("".join(lines[:-1]), encoding="utf-8")
    refused(dropped, "manifest.csv does not match the shards")

    # the CLI prints the same one line and exits 2; an existing folder is never clobbered
    res = CliRunner().invoke(
        app, ["export", "deepmimo", str(no_shard), "-o", str(tmp_path / "cli" / "x")]
    )
    assert res.exit_code == 2 and len(res.stderr.strip().splitlines()) == 1
    assert res.stderr.startswith("error: ") and "missing or does not match" in res.stderr
    assert not (tmp_path / "cli" / "x").exists()
    taken = tmp_path / "taken"
    taken.mkdir()
    (taken / "notes.txt").write_text("mine", encoding="utf-8")
    with pytest.raises(OutputExistsError):
        export_deepmimo(run, taken, overwrite=True, itu=_itu)
    assert (taken / "notes.txt").read_text(encoding="utf-8") == "mine"


def test_cli_export_then_overwrite(run: Path, tmp_path: Path) -> None:
    out = tmp_path / "office"
    args = ["export", "deepmimo", str(run), "-o", str(out), "--json"]
    first = CliRunner().invoke(app, args)
    assert first.exit_code == 0, first.stderr
    assert '"scene_exported": true' in first.stdout and (out / "params.json").is_file()
    again = CliRunner().invoke(app, args)
    assert again.exit_code == 2 and "already exists" in again.stderr
    replaced = CliRunner().invoke(app, [*args, "--overwrite"])
    assert replaced.exit_code == 0, replaced.stderr
    # same run, same bytes (fixed zip timestamps)
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    CliRunner().invoke(app, [*args, "--overwrite"])
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert len(_load(out)) == 4
