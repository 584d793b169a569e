"""The ITU table (material_tables/itu_p2040.toml + scenekit.materials.itu) against real Sionna RT.

A Sionna upgrade that changes ITU_MATERIALS_PROPERTIES, its evaluation or its float32 edge
arithmetic makes these tests fail.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import tomllib
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np
import pytest

from scenekit.errors import FrequencyError, MaterialError
from scenekit.materials.itu import (
    DEFAULT_FREQUENCY_HZ,
    ItuTable,
    load_itu_table,
    sionna_frequency_ghz,
)
from scenekit.resources import material_tables_dir

TABLE_PATH = material_tables_dir() / "itu_p2040.toml"
VARIANT = "llvm_ad_mono_polarized"
STREET_CANYON = ("concrete", "brick", "glass", "wood", "marble")  # simple_street_canyon's


# -- real Sionna, once per module --------------------------------------------------------------


@dataclass
class Sionna:
    """Real Sionna RT plus one empty scene per ITU material (the cheapest real check)."""

    rt: ModuleType
    mi: ModuleType
    dr: ModuleType
    table: dict[str, dict[tuple[float, float], tuple[float, float, float, float]]]
    itu_material: Any
    scenes: dict[str, Any]

    def accepts(self, name: str, f_hz: float, *, opaque: bool = False) -> bool:
        """Whether ``scene.frequency = f_hz`` passes Sionna's ITU check for ``name``.

        ``opaque`` hands Sionna an evaluated ``mi.Float`` instead of a Python float.
        """
        value: Any = f_hz
        if opaque:
            value = self.mi.Float(f_hz)
            self.dr.make_opaque(value)
        try:
            self.scenes[name].frequency = value
        except ValueError as exc:
            assert "not defined for this frequency" in str(exc)
            return False
        return True


@pytest.fixture(scope="module")
def sionna() -> Iterator[Sionna]:
    if "sionna.rt" not in sys.modules:  # else keep whatever variant the session chose
        lib = Path(sys.prefix) / "lib" / "libLLVM.so.23.1"
        if "DRJIT_LIBLLVM_PATH" not in os.environ and lib.exists():
            os.environ["DRJIT_LIBLLVM_PATH"] = str(lib)
        pytest.importorskip("mitsuba").set_variant(VARIANT)
    import drjit as dr
    import mitsuba as mi
    import sionna.rt as rt
    from sionna.rt.radio_materials.itu import ITU_MATERIALS_PROPERTIES, itu_material

    scenes = {}
    for name, bands in ITU_MATERIALS_PROPERTIES.items():
        scene = rt.load_scene()  # empty scene: loads in about a millisecond
        # materials are evaluated when added; clear_acrylic/floorboard fail at 3.5 GHz
        (lo, hi), *_ = bands
        scene.frequency = (lo + hi) / 2 * 1e9
        # vacuum has no default colour in Sionna, so pass one
        scene.add(rt.ITURadioMaterial(f"m-{name}", name, thickness=0.1, color=(0.5, 0.5, 0.5)))
        scenes[name] = scene
    yield Sionna(rt, mi, dr, ITU_MATERIALS_PROPERTIES, itu_material, scenes)


@pytest.fixture(scope="module")
def table() -> ItuTable:
    return load_itu_table()


def _edge_frequencies(f_ghz: float) -> list[float]:
    """An edge [GHz] as Hz, its float64 and float32 neighbours, and +-1 kHz / 1 MHz."""
    f = f_ghz * 1e9
    f32 = np.float32(f)
    candidates = [
        f,
        float(np.nextafter(f, 0.0)),
        float(np.nextafter(f, math.inf)),
        float(np.nextafter(f32, np.float32(0))),
        float(np.nextafter(f32, np.float32(np.inf))),
        f - 1e3,
        f + 1e3,
        f - 1e6,
        f + 1e6,
    ]
    return [c for c in candidates if c > 0.0]  # Sionna rejects f <= 0 before the ITU check


# -- (a) the data equals Sionna's table --------------------------------------------------------


def test_toml_rows_equal_sionna_table(sionna: Sionna, table: ItuTable) -> None:
    raw = tomllib.loads(TABLE_PATH.read_text(encoding="utf-8"))
    ours = {
        name: [
            ((b["f_min_ghz"], b["f_max_ghz"]), (b["a"], b["b"], b["c"], b["d"]))
            for b in mat["bands"]
        ]
        for name, mat in raw["materials"].items()
    }
    theirs = {name: list(bands.items()) for name, bands in sionna.table.items()}
    assert list(ours) == list(theirs)  # same materials, same order
    for name, rows in theirs.items():
        assert ours[name] == rows, name  # band order, edges and coefficients, exactly
    # and the loaded objects carry the same numbers
    assert table.names() == list(theirs)
    for name, rows in theirs.items():
        loaded = [
            ((b.f_min_hz / 1e9, b.f_max_hz / 1e9), (b.a, b.b, b.c, b.d))
            for b in table.get(name).bands
        ]
        assert loaded == rows, name


def test_default_frequency_is_sionnas(sionna: Sionna) -> None:
    from sionna.rt.constants import DEFAULT_FREQUENCY

    assert float(DEFAULT_FREQUENCY) == DEFAULT_FREQUENCY_HZ


# -- (b) evaluation equals itu_material() ------------------------------------------------------


def test_evaluate_matches_itu_material(sionna: Sionna, table: ItuTable) -> None:
    for name in table.names():
        material = table.get(name)
        for band in material.bands:
            grid = np.geomspace(band.f_min_hz, band.f_max_hz, 41)[1:-1]
            # points where this band is the one that applies (earlier bands may shadow it)
            points = [float(f) for f in grid if material.band_at(float(f)) is band][::9]
            assert points, f"{name}: band {band} never applies"
            for f in points:
                eps, sigma = sionna.itu_material(name, sionna.mi.Float(f))
                got = band.evaluate(f)
                log2_f = abs(math.log2(sionna_frequency_ghz(f)))
                for ours, theirs, exponent in ((got[0], eps, band.b), (got[1], sigma, band.d)):
                    # 1e-6, widened by the error of Dr.Jit's float32 pow = exp2(y*log2(x)),
                    # about 2**-24 * |y| relative (y = exponent * log2 f): 3.7e-6 for
                    # floorboard's d = 7.34 band, under 1.2e-6 everywhere else
                    rel = 1e-6 + 4 * 2**-24 * abs(exponent) * log2_f
                    assert ours == pytest.approx(float(theirs[0]), rel=rel, abs=0.0), (name, f)
                assert material.properties_at(f) == got


# -- (c) edges: our float32 model agrees with Sionna's check -----------------------------------


def test_named_edges(sionna: Sionna, table: ItuTable) -> None:
    cases = [
        ("marble", 60e9, False),  # 60e9 -> float32 60000002048 -> /1e9 -> 60.0000038 GHz
        ("marble", 59.999e9, True),
        ("concrete", 110e9, True),  # 109999996928 / 1e9 rounds back to exactly 110 GHz
        ("concrete", 100e9, True),
        ("concrete", 105e9, False),  # gap
        ("brick", 40e9, True),
        ("brick", 40.001e9, False),
        ("wet_ground", 10e9, True),
        ("wet_ground", 1e9, True),
        ("floorboard", DEFAULT_FREQUENCY_HZ, False),
        ("clear_acrylic", DEFAULT_FREQUENCY_HZ, False),
    ]
    for name, f, expected in cases:
        assert sionna.accepts(name, f) is expected, (name, f)
        assert table.get(name).is_defined_at(f) is expected, (name, f)
    for name in table.names():
        assert table.get(name).is_defined_at(1e9) is sionna.accepts(name, 1e9), name


def test_is_defined_at_agrees_with_sionna_at_every_edge(sionna: Sionna, table: ItuTable) -> None:
    checked = 0
    mismatches = []
    for name in table.names():
        for band in table.get(name).bands:
            for edge in (band.f_min_ghz, band.f_max_ghz):
                for f in _edge_frequencies(edge):
                    ours = table.get(name).is_defined_at(f)
                    if ours is not sionna.accepts(name, f):
                        mismatches.append((name, f, ours))
                    checked += 1
    assert not mismatches
    assert checked > 500


def test_opaque_frequency_model_agrees_with_sionna(sionna: Sionna, table: ItuTable) -> None:
    """An evaluated mi.Float is multiplied by float32(1e-9) instead: other edges fail."""

    def ours(name: str, f: float) -> bool:
        q = np.float32(sionna_frequency_ghz(f, opaque=True))
        return any(np.float32(lo) <= q <= np.float32(hi) for (lo, hi) in sionna.table[name])

    mismatches = []
    for name in table.names():
        for band in table.get(name).bands:
            for edge in (band.f_min_ghz, band.f_max_ghz):
                for f in _edge_frequencies(edge):
                    if ours(name, f) is not sionna.accepts(name, f, opaque=True):
                        mismatches.append((name, f))
    assert not mismatches
    # the two paths really differ at exact edges
    assert not sionna.accepts("concrete", 110e9, opaque=True)
    assert sionna.accepts("marble", 60e9, opaque=True)


def test_safe_ranges_are_accepted_on_both_paths(sionna: Sionna, table: ItuTable) -> None:
    for name in table.names():
        material = table.get(name)
        safe = material.safe_frequency_ranges_hz()
        nominal = material.ranges_ghz()
        assert len(safe) == len(nominal), name
        for (lo, hi), (nlo, nhi) in zip(safe, nominal, strict=True):
            assert nlo * 1e9 <= lo < hi <= nhi * 1e9, name
            assert (hi - lo) / (nhi * 1e9 - nlo * 1e9) > 0.999999, name  # shrunk by ulps only
            for f in (lo, hi, (lo + hi) / 2):
                assert material.is_defined_at(f), (name, f)
                assert sionna.accepts(name, f), (name, f)
                assert sionna.accepts(name, f, opaque=True), (name, f)


def test_whole_scene_agrees_with_common_ranges(sionna: Sionna, table: ItuTable) -> None:
    scene = sionna.rt.load_scene(sionna.rt.scene.simple_street_canyon)
    names = sorted({m.itu_type for m in scene.radio_materials.values()})
    assert names == sorted(STREET_CANYON)
    for f in (1e9, 3.5e9, 40e9, 40.001e9, 60e9, 100e9, 110e9, 200e9, 330e9, 330.001e9):
        ours = not table.undefined_at(names, f)
        try:
            scene.frequency = f
            accepted = True
        except ValueError:
            accepted = False
        assert ours is accepted, f


# -- (d) error messages --------------------------------------------------------------------


def test_unknown_material_did_you_mean(table: ItuTable) -> None:
    with pytest.raises(MaterialError) as info:
        table.get("concret")
    err = info.value
    assert err.message == 'unknown ITU material "concret"; did you mean "concrete"?'
    assert err.hint is not None and "vacuum" in err.hint and "wet_ground" in err.hint
    assert table.suggest("Ceiling Board") == "ceiling_board"
    assert table.suggest("mat-itu_marble") == "marble"
    assert table.suggest("unobtainium") is None
    with pytest.raises(MaterialError, match=r'^unknown ITU material "unobtainium"; valid'):
        table.get("unobtainium")
    with pytest.raises(MaterialError, match="did you mean"):
        table.undefined_at(["concrete", "glas"], 3.5e9)
    assert "concrete" in table and "concret" not in table and 3 not in table


def test_out_of_band_names_the_valid_bands(table: ItuTable) -> None:
    with pytest.raises(FrequencyError) as info:
        table.get("brick").properties_at(60e9)
    text = str(info.value)
    assert '"brick"' in text and "60 GHz" in text and "1-40 GHz, 110-330 GHz" in text
    with pytest.raises(FrequencyError) as info:
        table.get("marble").properties_at(60e9)
    assert info.value.hint is not None and "float32" in info.value.hint
    assert "59.999998" in info.value.hint
    assert isinstance(info.value, MaterialError)  # FrequencyError is a MaterialError
    with pytest.raises(FrequencyError, match="positive"):
        table.get("brick").properties_at(-1.0)


def test_describe_and_query_helpers(table: ItuTable) -> None:
    assert table.get("concrete").describe_bands() == "1-100 GHz, 110-330 GHz"
    assert table.get("plasterboard").describe_bands() == "1-400 GHz"  # touching bands merged
    assert table.get("wood").describe_bands() == "0.001-400 GHz"
    assert table.get("plasterboard").band_at(120e9) is table.get("plasterboard").bands[1]
    assert table.get("plasterboard").band_at(105e9) is table.get("plasterboard").bands[2]
    assert table.undefined_at(["floorboard", "concrete", "clear_acrylic"], 3.5e9) == [
        "floorboard",
        "clear_acrylic",
    ]
    assert "floorboard" not in table.valid_at(DEFAULT_FREQUENCY_HZ)
    assert table.valid_at(0.5e9) == ["vacuum", "wood", "glass"]
    assert load_itu_table() is load_itu_table()  # cached


# -- (e) common ranges ---------------------------------------------------------------------


def test_common_ranges_street_canyon(table: ItuTable) -> None:
    assert table.common_ranges_hz(STREET_CANYON) == [(1e9, 40e9), (110e9, 330e9)]
    safe = table.common_ranges_hz(STREET_CANYON, safe=True)
    assert [(round(lo / 1e9, 3), round(hi / 1e9, 3)) for lo, hi in safe] == [
        (1.0, 40.0),
        (110.0, 330.0),
    ]
    assert safe[1][0] > 110e9  # 110 GHz itself fails when the frequency is an evaluated mi.Float
    assert table.common_ranges_hz(["metal", "floorboard"]) == [(50e9, 100e9)]
    assert table.common_ranges_hz(["wet_ground", "clear_acrylic"]) == []
    assert table.common_ranges_hz([]) == [(0.0, math.inf)]
    with pytest.raises(MaterialError):
        table.common_ranges_hz(["concrete", "nope"])


# -- (f) malformed table files --------------------------------------------------------------

GOOD_BAND = "{ f_min_ghz = 1.0, f_max_ghz = 10.0, a = 2.0, b = 0.0, c = 0.1, d = 1.0 }"


def _table_text(band: str = GOOD_BAND, extra: str = "") -> str:
    return (
        'version = "test"\nsource = "unit test"\n\n[materials.stone]\n'
        f'description = "x"\n{extra}bands = [\n  {band},\n]\n'
    )


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ('version = "x"\nsource = \n', "malformed TOML"),
        (_table_text().replace('source = "unit test"\n', ""), "source: missing"),
        (_table_text() + "colour = 1\n", "materials.stone.colour: unknown key"),
        (_table_text(extra="colour = 1\n"), "materials.stone.colour: unknown key"),
        (_table_text(GOOD_BAND.replace("d = 1.0", "d = 1.0, e = 2")), "bands[0].e: unknown key"),
        (_table_text(GOOD_BAND.replace(", d = 1.0", "")), "bands[0].d: missing"),
        (_table_text(GOOD_BAND.replace("f_max_ghz = 10.0", "f_max_ghz = 1.0")), "f_min_ghz"),
        (_table_text(GOOD_BAND.replace("a = 2.0", "a = 0.0")), "bands[0].a: must be > 0"),
        (_table_text(GOOD_BAND.replace("a = 2.0", "a = nan")), "bands[0].a: must be finite"),
        (_table_text(GOOD_BAND.replace("c = 0.1", "c = inf")), "bands[0].c: must be finite"),
        (_table_text(GOOD_BAND.replace("c = 0.1", 'c = "0.1"')), "bands[0].c: must be a number"),
        (_table_text(GOOD_BAND.replace("b = 0.0", "b = true")), "bands[0].b: must be a number"),
        (_table_text(GOOD_BAND.replace("f_min_ghz = 1.0", "f_min_ghz = 0.0")), "f_min_ghz"),
        (_table_text(extra="display_color = [2, 0, 0]\n"), "display_color"),
        (_table_text().replace("bands = [\n  " + GOOD_BAND + ",\n]", "bands = []"), "bands"),
        ('version = "x"\nsource = "y"\nmaterials = {}\n', "materials"),
    ],
)
def test_malformed_table_names_file_and_key(tmp_path: Path, text: str, expected: str) -> None:
    path = tmp_path / "broken_table.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(MaterialError) as info:
        load_itu_table(path)
    message = str(info.value)
    assert "broken_table.toml" in message
    assert expected in message


def test_table_file_problems(tmp_path: Path) -> None:
    good = tmp_path / "good.toml"
    good.write_text(_table_text(), encoding="utf-8")
    loaded = load_itu_table(good)
    assert loaded.names() == ["stone"] and loaded.version == "test"
    assert loaded.get("stone").properties_at(4e9) == pytest.approx((2.0, 0.4))
    with pytest.raises(MaterialError, match=r"missing\.toml: ITU table file not found"):
        load_itu_table(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text('version = "x"\nsource = \n', encoding="utf-8")
    with pytest.raises(MaterialError) as info:
        load_itu_table(bad)
    assert info.value.line == 2 and str(info.value).startswith(f"{bad}:2:")
    binary = tmp_path / "binary.toml"
    binary.write_bytes(b'version = "\xff"\n')
    with pytest.raises(MaterialError, match="not UTF-8"):
        load_itu_table(binary)
    huge = tmp_path / "huge.toml"
    huge.write_text("#" * (2 << 20), encoding="utf-8")
    with pytest.raises(MaterialError, match="larger than"):
        load_itu_table(huge)


def test_module_does_not_import_sionna() -> None:
    code = (
        "import sys, scenekit.materials.itu as m; m.load_itu_table().get('marble');"
        "bad = sorted({n.split('.')[0] for n in sys.modules} & {'sionna', 'mitsuba', 'drjit'});"
        "print(bad); sys.exit(1 if bad else 0)"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr
