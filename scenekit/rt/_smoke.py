"""A tiny real ray trace, run as ``python -m scenekit.rt._smoke`` by the doctor.

It runs in its own process because a bad LLVM aborts the whole process (SIGABRT) at the
first kernel compile. It prints one line ``SCENEKIT_SMOKE {json}`` on stdout.
"""

from __future__ import annotations

import dataclasses
import json
import sys
import time
from typing import Any

from scenekit.errors import BackendError

MARKER = "SCENEKIT_SMOKE "

# In Sionna's ``floor_wall`` scene (4x4 m concrete floor at z=0, brick wall in the plane x=0):
# tx and rx on the same side of the wall, so depth 1 gives LoS, floor and wall reflections.
TX_POSITION = (-1.5, -0.5, 1.5)
RX_POSITION = (-1.0, 0.8, 1.8)


def run_smoke() -> dict[str, Any]:
    """Configure the backend, trace ``floor_wall`` with one iso tx/rx; return a summary."""
    from scenekit.rt.backend import configure, import_mitsuba, import_sionna_rt

    t0 = time.perf_counter()
    info = configure()
    rt = import_sionna_rt()
    mi = import_mitsuba()
    import numpy as np

    t1 = time.perf_counter()
    scene = rt.load_scene(rt.scene.floor_wall, merge_shapes=False)
    scene.tx_array = rt.PlanarArray(num_rows=1, num_cols=1, pattern="iso", polarization="V")
    scene.rx_array = rt.PlanarArray(num_rows=1, num_cols=1, pattern="iso", polarization="V")
    scene.add(rt.Transmitter("tx", position=list(TX_POSITION)))
    scene.add(rt.Receiver("rx", position=list(RX_POSITION)))
    t2 = time.perf_counter()
    paths = rt.PathSolver()(scene, max_depth=1, samples_per_src=10**4, max_num_paths_per_src=10**4)
    a_re, a_im = paths.a
    power = np.asarray(a_re) ** 2 + np.asarray(a_im) ** 2
    num_paths = int(np.asarray(paths.valid).sum())
    total = float(power.sum())
    t3 = time.perf_counter()
    return {
        "ok": num_paths > 0,
        "backend": dataclasses.asdict(info),
        "variant_active": str(mi.variant()),
        "scene": "floor_wall",
        "num_paths": num_paths,
        "path_gain_db": 10.0 * float(np.log10(total)) if total > 0 else None,
        "import_seconds": round(t1 - t0, 3),
        "load_seconds": round(t2 - t1, 3),
        "solve_seconds": round(t3 - t2, 3),
    }


def main() -> int:
    """Run the smoke test and print its result line; 0 on success, 3 on a backend error."""
    try:
        result = run_smoke()
    except BackendError as err:
        result = {"ok": False, "error": err.one_line()}
    sys.stdout.write(MARKER + json.dumps(result) + "\n")
    sys.stdout.flush()
    if "error" in result:
        return 3
    return 0 if result["ok"] else 1


if __name__ == "__main__":
    raise SystemExit(main())
