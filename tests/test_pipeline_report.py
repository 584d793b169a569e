"""``report.html`` is self-contained and renders in headless Chromium without console errors."""

from __future__ import annotations

import base64
import io
import json
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

import pytest

from .test_pipeline_support import TINY_CONFIG, copy_run, tiny_run

CHROMIUM = Path("/usr/bin/chromium")
FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--enable-logging=stderr",
    "--v=0",
)


def test_report_is_self_contained() -> None:
    text = (tiny_run().out / "report.html").read_text(encoding="utf-8")
    srcs = re.findall(r'src="([^"]*)"', text)
    # scatter, error map, cutaway, top view, radio map (twin | GT | diff), plan, PDP, beam map
    assert len(srcs) >= 8
    for src in srcs:
        assert src.startswith("data:image/png;base64,"), src[:60]
        assert base64.b64decode(src.split(",", 1)[1])[:4] == b"\x89PNG"
    assert "<script" not in text and "http://" not in text and "https://" not in text
    for heading in (
        "Twin fidelity",
        "The twin",
        "Radio maps",
        "Reconstruction",
        "Materials",
        "Lint",
        "Timings",
        "Provenance",
    ):
        assert heading in text
    assert "path-gain RMSE [dB]" in text


def _images(text: str) -> dict[str, tuple[int, int]]:
    """Caption -> (width, height) [px] of every embedded image; each must decode fully."""
    from PIL import Image

    out: dict[str, tuple[int, int]] = {}
    for alt, src in re.findall(r'<img alt="([^"]*)" src="([^"]*)"', text):
        assert src.startswith("data:image/png;base64,"), src[:60]
        data = base64.b64decode(src.split(",", 1)[1], validate=True)
        with Image.open(io.BytesIO(data)) as im:
            im.load()  # decodes every pixel: a truncated PNG fails here
            assert im.format == "PNG" and im.width > 100 and im.height > 100, alt
            out[alt] = im.size
    assert len(out) == len(re.findall(r"<img ", text))
    return out


def _section(text: str, section_id: str) -> str:
    start = text.index(f'<section id="{section_id}">')
    return text[start : text.index("</section>", start)]


def test_report_shows_the_twin_and_its_radio_maps() -> None:
    text = (tiny_run().out / "report.html").read_text(encoding="utf-8")
    images = _images(text)
    twin = _section(text, "twin")
    assert "cutaway from above: ceilings and the walls nearest the camera removed" in twin
    assert "top view (orthographic)" in twin
    maps = _section(text, "radio-maps")
    assert "radio map map from ap: twin | ground truth | difference" in maps
    assert "RMS twin - GT [dB]" in maps
    assert (
        images["radio map map from ap: twin | ground truth | difference (path gain [dB])"][0] > 1000
    )
    assert "twin rendered with paths" not in text  # the Sionna render showed only the ceiling
    assert 'id="plausibility"' not in text and 'id="fidelity-skipped"' not in text
    doc = json.loads((tiny_run().out / "report.json").read_text())
    assert doc["plausibility"] == [] and doc["fidelity_skipped"] is None


def test_cutaway_hides_ceilings_and_the_walls_towards_the_camera() -> None:
    from scenekit.report.twin_view import hidden_for_cutaway, load_twin

    objects = load_twin(tiny_run().out / "twin")
    hidden = hidden_for_cutaway(objects, azimuth_deg=-90.0)  # camera due south
    by_name = {o.name: o for o in objects}
    assert {n for n in by_name if by_name[n].category == "ceiling"} <= hidden
    walls = [o for o in objects if o.category == "wall"]
    south = min(walls, key=lambda o: float(o.triangles[..., 1].mean()))
    north = max(walls, key=lambda o: float(o.triangles[..., 1].mean()))
    assert south.name in hidden and north.name not in hidden
    assert {o.category for o in objects if o.name in hidden} <= {
        "ceiling",
        "wall",
        "window",
        "door",
    }


def test_report_explains_skipped_fidelity_and_failed_plausibility(tmp_path: Path) -> None:
    from scenekit.pipeline import parse_pipeline_config
    from scenekit.report.html import write_report

    # a run without fidelity, from a bundle whose ground_truth/ lacks scene.json
    out = copy_run(tmp_path / "run")
    shutil.rmtree(out / "fidelity")
    shutil.rmtree(out / "ground_truth")
    bundle = tmp_path / "bundle"
    (bundle / "ground_truth" / "scene" / "meshes").mkdir(parents=True)
    for name in ("poses.csv", "mesh.ply", "scene/scene.xml"):
        (bundle / "ground_truth" / name).write_text("x")
    recon = out / "reconstruct" / "report.json"
    doc = json.loads(recon.read_text())
    doc["plausibility"] = [
        {
            "code": "RC003",
            "level": "warning",
            "title": "ceiling inferred, not observed",
            "message": "no ceiling returns above the sensor; ceiling put 2.60 m above the floor",
        }
    ]
    recon.write_text(json.dumps(doc))
    html_path, json_path = write_report(
        out, bundle=bundle, config=parse_pipeline_config(TINY_CONFIG), timings_s={"report": 0.0}
    )
    text = html_path.read_text(encoding="utf-8")
    images = _images(text)

    # plausibility first, in the lint section's language (summary line + code table)
    plaus = _section(text, "plausibility")
    assert text.index('id="plausibility"') < text.index("Twin fidelity")
    assert '<p class="warn">0 errors, 1 warnings' in plaus
    assert "<th>code</th><th>severity</th>" in plaus and "<td>RC003</td>" in plaus

    skipped = text[text.index('id="fidelity-skipped"') :]
    skipped = skipped[: skipped.index("</div>")]
    for found in (
        "ground_truth/poses.csv",
        "ground_truth/mesh.ply",
        "ground_truth/scene/scene.xml",
    ):
        assert f"<code>{found}</code>" in skipped
    assert "missing: <code>ground_truth/scene/scene.json</code>" in skipped
    assert "scenekit convert BUNDLE/ground_truth/scene/scene.xml" in skipped
    assert "docs/bundle-format.md" in skipped
    assert "no ground truth in the bundle (or fidelity.enabled = false)" not in text

    # without a ground-truth run the radio map is the twin's alone
    assert "radio map map from ap: twin (path gain [dB])" in images
    assert not any("ground truth" in alt for alt in images if alt.startswith("radio map"))
    report = json.loads(json_path.read_text())
    assert report["fidelity_skipped"]["missing"] == ["ground_truth/scene/scene.json"]
    assert report["plausibility"][0]["code"] == "RC003"

    # same twin and dataset as the shared run: the same cutaway, byte for byte
    def cutaway(t: str) -> str:
        return re.search(r'alt="cutaway[^"]*" src="([^"]*)"', t).group(1)  # type: ignore[union-attr]

    shared = (tiny_run().out / "report.html").read_text(encoding="utf-8")
    assert cutaway(text) == cutaway(shared)


def test_fidelity_skip_says_what_is_found_and_missing(tmp_path: Path) -> None:
    from scenekit.report.ground_truth import EXPECTED, fidelity_skip

    bundle = tmp_path / "b"
    bundle.mkdir()
    none = fidelity_skip(bundle)
    assert none is not None and none.reason.startswith("no ground truth in the bundle")
    assert none.missing == [EXPECTED] and "docs/bundle-format.md" in none.hint
    gt = bundle / "ground_truth"
    gt.mkdir()
    (gt / "scene.json").write_text("{}")
    misplaced = fidelity_skip(bundle)
    assert misplaced is not None and "ground_truth/scene.json" in misplaced.found
    assert "into ground_truth/scene/" in misplaced.hint
    (gt / "scene.json").unlink()
    (gt / "poses.csv").write_text("x")
    only_poses = fidelity_skip(bundle)
    assert only_poses is not None and only_poses.found == ["ground_truth/poses.csv"]
    assert "poses.csv only evaluate the reconstruction" in only_poses.hint
    (gt / "scene").mkdir()
    (gt / "scene" / "scene.json").write_text("{}")
    assert fidelity_skip(bundle) is None
    off = fidelity_skip(bundle, enabled=False)
    assert off is not None and "fidelity.enabled = false" in off.reason and not off.missing


def _render(html: Path, png: Path) -> str:
    profile = tempfile.mkdtemp(prefix="scenekit-chromium-")
    try:
        proc = subprocess.run(
            [
                str(CHROMIUM),
                *FLAGS,
                f"--user-data-dir={profile}",
                "--window-size=1200,3000",
                f"--screenshot={png}",
                html.resolve().as_uri(),
            ],
            capture_output=True,
            text=True,
            timeout=90,
            check=False,
        )
    finally:
        shutil.rmtree(profile, ignore_errors=True)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc.stderr


@pytest.mark.skipif(
    not CHROMIUM.is_file(),
    reason=f"{CHROMIUM} is not installed (make system-deps: apt-get install chromium)",
)
def test_report_renders_in_headless_chromium(tmp_path: Path) -> None:
    # the console check must be able to fail: a page with a console error is caught
    bad = tmp_path / "bad.html"
    bad.write_text('<html><body><script>console.error("boom")</script></body></html>')
    assert "CONSOLE" in _render(bad, tmp_path / "bad.png")
    png = tmp_path / "report.png"
    log = _render(tiny_run().out / "report.html", png)
    console = [line for line in log.splitlines() if "CONSOLE" in line]
    assert not console, console
    assert png.read_bytes()[:4] == b"\x89PNG" and png.stat().st_size > 50_000
