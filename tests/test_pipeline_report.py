"""``report.html`` is self-contained and renders in headless Chromium without console errors."""

from __future__ import annotations

import base64
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

import pytest

from .test_pipeline_support import tiny_run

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
    assert len(srcs) >= 6  # scatter, error map, plan, radio maps (twin + GT), PDP, beam map
    for src in srcs:
        assert src.startswith("data:image/png;base64,"), src[:60]
        assert base64.b64decode(src.split(",", 1)[1])[:4] == b"\x89PNG"
    assert "<script" not in text and "http://" not in text and "https://" not in text
    for heading in (
        "Twin fidelity",
        "Reconstruction",
        "Materials",
        "Lint",
        "Timings",
        "Provenance",
    ):
        assert heading in text
    assert "path-gain RMSE [dB]" in text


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
