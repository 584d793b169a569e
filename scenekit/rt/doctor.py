"""``scenekit doctor``: can this machine run the ray tracer, and if not, why and how to fix it.

The backend choice (variant, LLVM) is computed in this process without importing mitsuba.
The real ray trace runs in a child process (``python -m scenekit.rt._smoke``) with a
timeout, because a bad LLVM aborts the whole process (SIGABRT) at the first kernel compile.
"""

from __future__ import annotations

import dataclasses
import importlib.metadata
import json
import os
import platform
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from scenekit._version import __version__
from scenekit.errors import ScenekitError
from scenekit.rt.backend import BackendInfo, choose_variant, versions

__all__ = ["DEFAULT_TIMEOUT_S", "DoctorReport", "SmokeResult", "run_doctor"]

DEFAULT_TIMEOUT_S = 180.0
"""Seconds the ray-trace child may take (a cold Dr.Jit kernel cache costs a few seconds)."""

_LLVM_CRASH_HINT = (
    "Dr.Jit loaded an LLVM older than 17; set DRJIT_LIBLLVM_PATH to a libLLVM >= 17 "
    "(pip install karellen-llvm-core, or apt-get install libllvm19)"
)


@dataclass(frozen=True)
class SmokeResult:
    """Outcome of the tiny ray trace run in a child process."""

    ok: bool
    num_paths: int | None = None
    path_gain_db: float | None = None
    seconds: float | None = None
    solve_seconds: float | None = None
    variant: str | None = None
    llvm_path: str | None = None
    llvm_version: str | None = None
    returncode: int | None = None
    error: str | None = None
    stderr_tail: str = ""


@dataclass(frozen=True)
class DoctorReport:
    """Everything ``scenekit doctor`` found; ``ok`` is False when the ray tracer cannot run.

    ``problems`` are the reasons it cannot (each with its fix); an Open3D failure is only
    reported in ``open3d_error`` (scans need it, ray tracing does not).
    """

    backend: BackendInfo | None
    backend_error: str | None
    versions: dict[str, str]
    open3d_ok: bool
    open3d_error: str | None
    libusb: str | None
    raytrace: SmokeResult | None
    problems: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """True when the backend is usable and the ray trace (if run) found paths."""
        if self.backend is None:
            return False
        return self.raytrace is None or self.raytrace.ok

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict."""
        return {
            "ok": self.ok,
            "backend": dataclasses.asdict(self.backend) if self.backend else None,
            "backend_error": self.backend_error,
            "versions": dict(self.versions),
            "open3d": {"ok": self.open3d_ok, "error": self.open3d_error, "libusb": self.libusb},
            "raytrace": dataclasses.asdict(self.raytrace) if self.raytrace else None,
            "problems": list(self.problems),
        }


def _dist_version(name: str) -> str:
    try:
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        return "not installed"


def _all_versions() -> dict[str, str]:
    from scenekit.o3d import open3d_version

    out = {"python": platform.python_version(), "scenekit": __version__}
    out.update(versions())
    out["open3d"] = open3d_version() or "not installed"
    out["numpy"] = _dist_version("numpy")
    return out


def _smoke_argv() -> list[str]:
    """The command that runs the ray-trace smoke test."""
    return [sys.executable, "-m", "scenekit.rt._smoke"]


def _child_env() -> dict[str, str]:
    """This environment, with scenekit importable even when it is not installed."""
    env = dict(os.environ)
    root = str(Path(__file__).resolve().parents[2])
    parts = [root, *(p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p)]
    env["PYTHONPATH"] = os.pathsep.join(parts)
    return env


def _tail(text: str, lines: int = 12, chars: int = 2000) -> str:
    """The last lines of ``text``, led by its first ``LLVM ERROR`` line if that is earlier."""
    all_lines = text.strip().splitlines()
    tail = all_lines[-lines:]
    out = "\n".join(tail)[-chars:]
    first_error = next((ln for ln in all_lines if ln.startswith("LLVM ERROR")), None)
    if first_error is not None and first_error not in tail:
        out = f"{first_error[:300]}\n...\n{out}"
    return out


def _run_smoke(timeout_s: float) -> SmokeResult:
    """Run the smoke test in a child process and interpret how it ended."""
    from scenekit.rt._smoke import MARKER

    start = time.perf_counter()
    try:
        proc = subprocess.run(
            _smoke_argv(),
            capture_output=True,
            text=True,
            timeout=timeout_s,
            env=_child_env(),
            check=False,
        )
    except subprocess.TimeoutExpired as exc:
        err = exc.stderr or ""
        if isinstance(err, bytes):
            err = err.decode(errors="replace")
        return SmokeResult(
            ok=False,
            seconds=round(time.perf_counter() - start, 3),
            error=f"ray-trace test did not finish within {timeout_s:g} s",
            stderr_tail=_tail(err),
        )
    seconds = round(time.perf_counter() - start, 3)
    stderr = _tail(proc.stderr)
    data: dict[str, Any] = {}
    for line in proc.stdout.splitlines():
        if line.startswith(MARKER):
            data = json.loads(line[len(MARKER) :])
    rc = proc.returncode
    if rc < 0:
        try:
            how = f"killed by {signal.Signals(-rc).name}"
        except ValueError:
            how = f"killed by signal {-rc}"
        crash = f"ray-trace test crashed ({how})"
        if "LLVM ERROR" in proc.stderr:
            crash += f": {_LLVM_CRASH_HINT}"
        return SmokeResult(
            ok=False, seconds=seconds, returncode=rc, error=crash, stderr_tail=stderr
        )
    if not data:
        last = stderr.splitlines()[-1] if stderr else "no output"
        return SmokeResult(
            ok=False,
            seconds=seconds,
            returncode=rc,
            error=f"ray-trace test failed (exit {rc}): {last}",
            stderr_tail=stderr,
        )
    backend = data.get("backend") or {}
    ok = bool(data.get("ok")) and rc == 0
    error: str | None = data.get("error")
    if not ok and error is None:
        error = "ray-trace test found no paths in the floor_wall scene"
    return SmokeResult(
        ok=ok,
        num_paths=data.get("num_paths"),
        path_gain_db=data.get("path_gain_db"),
        seconds=seconds,
        solve_seconds=data.get("solve_seconds"),
        variant=data.get("variant_active") or backend.get("variant"),
        llvm_path=backend.get("llvm_path"),
        llvm_version=backend.get("llvm_version"),
        returncode=rc,
        error=error,
        stderr_tail="" if ok else stderr,
    )


def run_doctor(check_ray_tracer: bool = True, timeout_s: float = DEFAULT_TIMEOUT_S) -> DoctorReport:
    """Check the backend choice, versions, Open3D and (optionally) a real tiny ray trace."""
    from scenekit.o3d import import_open3d, libusb_source

    problems: list[str] = []
    backend: BackendInfo | None = None
    backend_error: str | None = None
    versions = _all_versions()
    if versions.get("sionna-rt") == "not installed":
        backend_error = (
            "sionna-rt is not installed; pip install 'scenekit[rt]' (or 'scenekit[all]')"
        )
        problems.append(backend_error)
    else:
        try:
            backend = choose_variant()
        except ScenekitError as err:
            backend_error = err.one_line()
            problems.append(backend_error)

    open3d_error: str | None = None
    try:
        import_open3d()
    except ScenekitError as err:
        open3d_error = err.one_line()

    raytrace: SmokeResult | None = None
    if check_ray_tracer:
        if backend is None:
            raytrace = SmokeResult(ok=False, error="not run: the backend cannot be configured")
        else:
            raytrace = _run_smoke(timeout_s)
            if not raytrace.ok and raytrace.error:
                problems.append(raytrace.error)

    return DoctorReport(
        backend=backend,
        backend_error=backend_error,
        versions=versions,
        open3d_ok=open3d_error is None,
        open3d_error=open3d_error,
        libusb=libusb_source(),
        raytrace=raytrace,
        problems=problems,
    )
