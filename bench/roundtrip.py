"""Round trip over Sionna RT's bundled example scenes: convert, reload, retrace, compare.

Usage: python bench/roundtrip.py [SCENE ...]   (default: all 15)
Prints, per scene, the objects, receivers reached, the largest path-gain difference [dB]
and the convert and compare times [s].
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

from scenekit.convert import convert_xml
from scenekit.rt.examples import SIONNA_SCENES, sionna_example_xml
from scenekit.rt.roundtrip import compare_scenes


def main(names: list[str]) -> int:
    print(
        f"{'scene':32} {'objects':>7} {'rx ok':>5} {'max |dPG| dB':>12} {'convert s':>9} {'compare s':>9}"
    )
    worst = 0.0
    ok = True
    with tempfile.TemporaryDirectory() as tmp:
        for name in names or SIONNA_SCENES:
            src = sionna_example_xml(name)
            t0 = time.perf_counter()
            convert_xml(src, Path(tmp) / name)
            t_convert = time.perf_counter() - t0
            r = compare_scenes(src, Path(tmp) / name / "scene.xml")
            good = (
                r.names_equal
                and r.materials_equal
                and r.same_reachability
                and r.max_abs_diff_db < 0.01
            )
            ok &= good
            worst = max(worst, r.max_abs_diff_db)
            print(
                f"{name:32} {r.objects:7d} {r.receivers_with_paths:2d}/{len(r.gains_original_db):<2d} "
                f"{r.max_abs_diff_db:12.2e} {t_convert:9.2f} {r.seconds:9.2f}{'' if good else '  FAIL'}"
            )
    print(f"worst path-gain difference: {worst:.2e} dB; {'all equal' if ok else 'MISMATCH'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
