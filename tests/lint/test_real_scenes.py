"""Lint agrees with Sionna RT on scenes other people wrote, and ``--fix`` never breaks one.

The scenes live in ``../shared/data/real-scenes`` (sources in its README); they are read from
there, and ``--fix`` runs on a copy. Every scene lint finds (fragments are linted as part of
the scene that includes them) is loaded with ``sionna.rt.load_scene`` at 3.5 and 28 GHz: lint
must predict "Sionna refuses" exactly when a finding whose rule says Sionna rejects (or
crashes on) it fires. The few disagreements left are listed with their reason.
"""

from __future__ import annotations

import shutil
from pathlib import Path
from types import ModuleType

import pytest

from scenekit.lint.engine import lint_paths
from scenekit.lint.registry import RULES
from scenekit.lint.runconfig import CliOverrides

from .helpers import run_settings

REAL = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "real-scenes"
FREQS = (3.5e9, 28e9)

KNOWN = {
    # Mitsuba validates the properties of render-only plugins (film, rfilter) and refuses
    # these Mitsuba-3.0-era exports; lint models what Sionna does with radio scenes, not every
    # Mitsuba plugin's parameter list.
    "mb_test1/film_hdrfilm.xml": 'Mitsuba 3.9: hdrfilm has no "high_quality_edges" any more',
    "mb_test1/film_hdrfilm_crop.xml": 'Mitsuba 3.9: hdrfilm has no "high_quality_edges"',
    "mb_test1/rfilter_box.xml": "Mitsuba 3.9 wants <rfilter> inside <film>, not <sensor>",
    "mb_test1/rfilter_gaussian.xml": "Mitsuba 3.9 wants <rfilter> inside <film>",
    "mb_test1/rfilter_tent.xml": "Mitsuba 3.9 wants <rfilter> inside <film>",
}

pytestmark = pytest.mark.skipif(
    not REAL.is_dir(), reason=f"real data not found at {REAL} (see the project README)"
)


def _sionna(rt: ModuleType, path: Path, freq: float) -> tuple[bool, str]:
    try:
        scene = rt.load_scene(str(path), merge_shapes=False)
        scene.frequency = freq
    except Exception as exc:  # Sionna raises RuntimeError, ValueError, TypeError, KeyError...
        return False, str(exc).strip().splitlines()[-1][:160]
    return True, ""


def _mitsuba(path: Path) -> bool:
    """Whether Mitsuba itself loads the file (scenes that are not radio scenes)."""
    import mitsuba as mi

    try:
        mi.load_file(str(path))
    except Exception:
        return False
    return True


def _verdicts(root: Path, freq: float, *, fix: bool = False) -> dict[str, list[str]]:
    results, _ = lint_paths([root], run_settings(CliOverrides(frequency_hz=freq)), fix=fix)
    out = {}
    for r in results:
        codes = {f.code for f in r.verdict if RULES[f.code].sionna in ("rejects", "crashes")}
        out[r.path.relative_to(root).as_posix()] = sorted(codes)
    return out


def test_lint_predicts_sionna_on_real_scenes(rt: ModuleType) -> None:
    rows, disagree = [], []
    for freq in FREQS:
        for name, rejects in sorted(_verdicts(REAL, freq).items()):
            ok, why = _sionna(rt, REAL / name, freq)
            agree = ok != bool(rejects)
            rows.append(
                f"{name} @ {freq / 1e9:g} GHz: lint {rejects or 'loads'}, Sionna {why or 'loads'}"
            )
            if not agree and name not in KNOWN:
                disagree.append(rows[-1])
            if agree and name in KNOWN:
                disagree.append(f"{name} now agrees: drop it from KNOWN")
    assert len(rows) >= 2 * 35, rows  # every scene was linted (fragments are not scenes)
    assert not disagree, "\n".join(disagree)


def test_fragments_are_linted_inside_their_scene() -> None:
    verdicts = _verdicts(REAL, 3.5e9)
    assert not any(name.startswith("mi_cbox/fragments/") for name in verdicts)
    # cbox-rgb's materials live in fragments: Sionna refuses it, and so does lint now
    assert verdicts["mi_cbox/cbox-rgb.xml"] == ["SK103"]


def test_fix_never_breaks_a_real_scene(rt: ModuleType, tmp_path: Path) -> None:
    copy = tmp_path / "real-scenes"
    shutil.copytree(REAL, copy, symlinks=True)
    before = {
        name: (_sionna(rt, REAL / name, 3.5e9)[0], _mitsuba(REAL / name))
        for name in _verdicts(REAL, 3.5e9)
    }
    _verdicts(copy, 3.5e9, fix=True)
    changed = [name for name in before if (copy / name).read_bytes() != (REAL / name).read_bytes()]
    assert changed, "no fix was applied anywhere: the test would prove nothing"
    broken = []
    for name, (sionna_ok, mitsuba_ok) in before.items():
        after = (_sionna(rt, copy / name, 3.5e9)[0], _mitsuba(copy / name))
        if (sionna_ok and not after[0]) or (mitsuba_ok and not after[1]):
            broken.append(
                f"{name}: Sionna {sionna_ok}->{after[0]}, Mitsuba {mitsuba_ok}->{after[1]}"
            )
    assert not broken, "\n".join(broken)
    for frag in (REAL / "mi_cbox" / "fragments").glob("*.xml"):  # the cbox-rgb case
        assert (copy / "mi_cbox" / "fragments" / frag.name).read_bytes() == frag.read_bytes()
    assert _mitsuba(copy / "mi_cbox" / "cbox-rgb.xml")
