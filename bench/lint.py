"""Benchmark ``scenekit lint``: shapes per second and the ratio to a bare lxml parse.

Lints each bundled Sionna RT example scene (munich has 2,367 shapes) and a generated
20,000-shape scene (20,000 small binary PLY meshes), three ways:

* ``full``: the default (mesh headers and bodies read: NaN, non-triangle, degenerate);
* ``headers``: ``--no-mesh-data`` (mesh files opened for their header only): the full
  rule set on mesh headers, the "full lint" of issue #15's targets;
* ``xml``: the mesh family off (``--ignore SK4``): the XML-only rules.

Then the hostile files of ``tests/lint/test_hostile.py`` (entity bomb, deep nesting, an 11 MiB
text node, binary garbage, UTF-16): how long lint takes to refuse each, as a ratio to linting
the clean ``simple_street_canyon`` scene in the same run (the tests assert only the findings);
and a one-line scene of 50,000 shapes with missing meshes and dangling refs (100,000 findings):
lint plus the text report against a bare parse of the same bytes.

``ratio`` is lint time divided by the time lxml takes to parse the same bytes with the
same safe parser, both measured in this run: for each mode, a parse and a lint are timed
in turn ``--repeat`` times and each side takes its fastest (so load from other processes on
a shared machine, and the state of the CPU caches, hit both sides alike). Before every lint
the caches that outlive a lint (analysed mesh files, PLY header layouts) are cleared, so
each measurement reads the mesh files again (the OS page cache stays warm). The last lines
hold munich against the targets: XML rules <= 5x the parse, full lint (mesh headers) <= 15x.
Run: ``python bench/lint.py`` (``--quick`` skips the big scenes).
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from lxml import etree

from scenekit.lint import reporters
from scenekit.lint.config import LintConfig
from scenekit.lint.engine import RunSettings, clear_caches, lint_file
from scenekit.lint.runconfig import CliOverrides, run_from_config
from scenekit.materials.itu import load_itu_table
from scenekit.scene.mesh_io import ply_bytes
from scenekit.scene.xmlsafe import make_parser


def best(fn: Callable[[], object], repeat: int) -> float:
    """Fastest of ``repeat`` wall-clock timings [s]."""
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def generated_scene(folder: Path, n: int = 20_000) -> Path:
    """A scene with ``n`` shapes, each its own 2-triangle PLY, over 4 materials."""
    meshes = folder / "meshes"
    meshes.mkdir(parents=True)
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], np.float32)
    f = np.array([[0, 1, 2], [1, 3, 2]])
    mats = ["concrete", "brick", "glass", "wood"]
    parts = ['<scene version="2.1.0">\n']
    for m in mats:
        parts.append(
            f'    <bsdf type="itu-radio-material" id="{m}">\n'
            f'        <string name="type" value="{m}"/>\n'
            '        <float name="thickness" value="0.1"/>\n    </bsdf>\n'
        )
    for i in range(n):
        (meshes / f"o{i}.ply").write_bytes(ply_bytes(v + i, f))
        parts.append(
            f'    <shape type="ply" id="mesh-element_{i}">\n'
            f'        <string name="filename" value="meshes/o{i}.ply"/>\n'
            '        <boolean name="face_normals" value="true"/>\n'
            f'        <ref id="{mats[i % 4]}" name="bsdf"/>\n    </shape>\n'
        )
    parts.append("</scene>\n")
    path = folder / "generated.xml"
    path.write_text("".join(parts))
    return path


def hostile_files(folder: Path) -> dict[str, Path]:
    """The hostile inputs the lint tests refuse, written to ``folder``."""
    ents = '<!ENTITY lol "lol">' + "".join(
        f'<!ENTITY lol{i} "{"&lol{};".format(i - 1 if i > 1 else "") * 10}">' for i in range(1, 10)
    )
    depth = 100_000
    files: dict[str, bytes] = {
        "billion laughs": (
            f'<?xml version="1.0"?><!DOCTYPE scene [{ents}]><scene version="2.1.0">&lol9;</scene>'
        ).encode(),
        "deep nesting (1e5)": (
            '<scene version="2.1.0">' + "<a>" * depth + "</a>" * depth + "</scene>"
        ).encode(),
        "11 MiB text node": b'<scene version="2.1.0"><a>' + b"x" * (11 * 2**20) + b"</a></scene>",
        "binary garbage": np.random.default_rng(0).bytes(4096),
        "utf-16": '<scene version="2.1.0"/>'.encode("utf-16"),
    }
    out = {}
    for i, (name, data) in enumerate(files.items()):
        path = folder / f"hostile_{i}.xml"
        path.write_bytes(data)
        out[name] = path
    return out


def bad_scene(folder: Path, n: int = 50_000) -> Path:
    """One line of ``n`` shapes whose meshes are missing and whose refs dangle (2n findings)."""
    parts = ['<scene version="2.1.0"><bsdf type="itu-radio-material" id="c">']
    parts.append('<string name="type" value="concrete"/></bsdf>')
    for i in range(n):
        parts.append(
            f'<shape type="ply" id="mesh-o{i}"><string name="filename" value="meshes/o{i}.ply"/>'
            f'<ref id="nope{i}"/></shape>'
        )
    parts.append("</scene>")
    path = folder / "bad.xml"
    path.write_text("".join(parts))
    return path


def interleaved(
    data: bytes, path: Path, modes: dict[str, RunSettings], repeat: int
) -> tuple[float, dict[str, float]]:
    """Fastest parse and fastest lint per mode [s]: for each mode, ``repeat`` times a parse
    and then a lint, so both find the machine (and its caches) in the same state."""
    parse = float("inf")
    times = dict.fromkeys(modes, float("inf"))
    for name, run in modes.items():
        for _ in range(repeat):
            t = time.perf_counter()
            etree.fromstring(data, make_parser())
            parse = min(parse, time.perf_counter() - t)
            clear_caches()
            t = time.perf_counter()
            result = lint_file(path, run)
            times[name] = min(times[name], time.perf_counter() - t)
            assert result is not None
    return parse, times


def sionna_scenes() -> list[Path]:
    spec = importlib.util.find_spec("sionna")
    if spec is None or not spec.submodule_search_locations:
        return []
    root = Path(next(iter(spec.submodule_search_locations))) / "rt" / "scenes"
    return sorted(p / f"{p.name}.xml" for p in root.iterdir() if (p / f"{p.name}.xml").is_file())


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument(
        "--quick", action="store_true", help="skip san_francisco, florence and the 20k scene"
    )
    args = ap.parse_args()

    table = load_itu_table()
    modes: dict[str, RunSettings] = {
        "full": run_from_config(LintConfig(), Path.cwd(), table=table)[0],
        "headers": run_from_config(
            LintConfig(), Path.cwd(), CliOverrides(check_mesh_data=False), table=table
        )[0],
        "xml": run_from_config(LintConfig(), Path.cwd(), CliOverrides(ignore=["SK4"]), table=table)[
            0
        ],
    }
    paths = sionna_scenes()
    if args.quick:
        paths = [p for p in paths if p.stem not in ("san_francisco", "florence")]
    with tempfile.TemporaryDirectory() as tmp:
        if not args.quick:
            t = time.perf_counter()
            paths.append(generated_scene(Path(tmp)))
            print(
                f"(generated the 20,000-shape scene in {time.perf_counter() - t:.1f} s)",
                file=sys.stderr,
            )
        header = f"{'scene':32s} {'shapes':>7s} {'parse ms':>9s}"
        for m in modes:
            header += f" {m + ' ms':>10s} {'shapes/s':>9s} {'ratio':>6s}"
        print(header)
        ratios: dict[str, dict[str, float]] = {}
        for path in paths:
            data = path.read_bytes()
            root = etree.fromstring(data, make_parser())
            shapes = sum(1 for _ in root.iter("shape"))
            parse, times = interleaved(data, path, modes, args.repeat)
            row = f"{path.stem:32s} {shapes:7d} {parse * 1e3:9.1f}"
            for t in times.values():
                row += f" {t * 1e3:10.1f} {shapes / t:9.0f} {t / parse:6.1f}"
            ratios[path.stem] = {name: t / parse for name, t in times.items()}
            print(row, flush=True)

        full = modes["full"]
        clean = [p for p in sionna_scenes() if p.stem == "simple_street_canyon"]
        if clean:
            base = best(lambda: lint_file(clean[0], full), args.repeat)
            print(
                f"\n{'hostile file':32s} {'lint ms':>9s} {'x clean':>8s}   (clean: {base * 1e3:.1f} ms)"
            )
            for name, path in hostile_files(Path(tmp)).items():
                t = best(lambda path=path: lint_file(path, full), args.repeat)
                print(f"{name:32s} {t * 1e3:9.1f} {t / base:8.2f}", flush=True)

        # many findings: lint + the text report must stay linear in their number
        n_bad = 5_000 if args.quick else 50_000
        bad = bad_scene(Path(tmp), n_bad)
        data = bad.read_bytes()
        parse = best(lambda: etree.fromstring(data, make_parser()), args.repeat)

        def lint_and_report() -> None:
            result = lint_file(bad, full)
            assert result is not None
            reporters.text([result])

        t = best(lint_and_report, args.repeat)
        print(
            f"\n{n_bad} bad shapes ({2 * n_bad} findings): lint + text report {t:.2f} s, "
            f"{t / parse:.0f}x a bare parse ({parse * 1e3:.0f} ms)"
        )
    if "munich" in ratios:
        got = ratios["munich"]
        for mode, what, target in (("xml", "XML rules", 5), ("headers", "full lint, headers", 15)):
            verdict = "ok" if got[mode] <= target else "over"
            print(f"munich {what}: {got[mode]:.1f}x the parse (target <= {target}x: {verdict})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
