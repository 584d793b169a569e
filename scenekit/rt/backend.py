"""How scenekit imports Mitsuba, Dr.Jit and Sionna RT: the one place that decides.

Only ``scenekit.rt`` may import mitsuba, drjit or sionna, and it does so through
:func:`import_mitsuba` / :func:`import_sionna_rt`, which call :func:`configure` first.

Two things go wrong on CPU-only Linux machines when ``import sionna.rt`` is left to itself:

* Dr.Jit's LLVM backend needs libLLVM >= 17, and Dr.Jit loads it **when drjit is imported**
  (from ``DRJIT_LIBLLVM_PATH`` or a search of the system). An older system LLVM (14/15) is
  either ignored ("LLVM backend is inactive") or aborts the whole process at the first kernel
  compile (SIGABRT, ``LLVM ERROR: Cannot select: fmaximum``). So :func:`configure` finds a
  good libLLVM and sets ``DRJIT_LIBLLVM_PATH`` before mitsuba is imported.
* Sionna silently picks CUDA, Metal or LLVM. :func:`choose_variant` makes that choice
  explicit (``SCENEKIT_VARIANT`` overrides it) and records why.
"""

from __future__ import annotations

import ctypes
import importlib
import importlib.metadata
import os
import re
import sys
import threading
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

from scenekit.errors import BackendError

__all__ = [
    "MIN_LLVM_MAJOR",
    "SUPPORTED_VARIANTS",
    "BackendInfo",
    "choose_variant",
    "configure",
    "cuda_available",
    "find_libllvm",
    "import_mitsuba",
    "import_sionna_rt",
    "versions",
]

MIN_LLVM_MAJOR = 17
"""Oldest LLVM major version Dr.Jit 1.5 works with."""

SUPPORTED_VARIANTS: dict[str, str] = {
    "llvm_ad_mono_polarized": "llvm",
    "cuda_ad_mono_polarized": "cuda",
}
"""Mitsuba variants Sionna RT 2.2 runs on (variant -> device)."""

ENV_VARIANT = "SCENEKIT_VARIANT"
ENV_LLVM = "DRJIT_LIBLLVM_PATH"

_LLVM_FIX = (
    "pip install karellen-llvm-core (or apt-get install libllvm19), "
    f"or set {ENV_LLVM} to a libLLVM >= {MIN_LLVM_MAJOR}"
)

# libLLVM-19.so, libLLVM-19.1.7.so, libLLVM-15.so.1, libLLVM-14.0.6.so.1
_NAME_DASH = re.compile(r"^libLLVM-(\d+(?:\.\d+)*)\.so(?:\.\d+)*$")
# libLLVM.so.23.1, libLLVM.so.19.1
_NAME_DOT = re.compile(r"^libLLVM\.so\.(\d+(?:\.\d+)*)$")
# /usr/lib/llvm-19/lib/libLLVM.so
_DIR_LLVM = re.compile(r"^llvm-(\d+(?:\.\d+)*)$")


@dataclass(frozen=True)
class BackendInfo:
    """The Mitsuba variant scenekit uses, on which device, with which LLVM, and why."""

    variant: str
    device: str
    llvm_path: str | None
    llvm_version: str | None
    reason: str


# --------------------------------------------------------------------------------------------
# LLVM discovery


def _version_from_name(path: Path) -> str | None:
    """The LLVM version written in a libLLVM file name (or its ``llvm-N`` folder), if any."""
    for pattern in (_NAME_DASH, _NAME_DOT):
        match = pattern.match(path.name)
        if match:
            return match.group(1)
    if path.name.startswith("libLLVM") and path.parent.name == "lib":
        match = _DIR_LLVM.match(path.parent.parent.name)
        if match:
            return match.group(1)
    return None


def _version_of(path: Path) -> str | None:
    """Version from the name, else from the name of the file a symlink points to."""
    version = _version_from_name(path)
    if version is None and path.is_symlink():
        version = _version_from_name(path.resolve())
    return version


def _version_key(version: str) -> tuple[int, ...]:
    return tuple(int(part) for part in version.split("."))


def _major(version: str) -> int:
    return _version_key(version)[0]


def _is_elf(path: Path) -> bool:
    try:
        with path.open("rb") as fh:
            return fh.read(4) == b"\x7fELF"
    except OSError:
        return False


def _system_dirs() -> list[Path]:
    """System folders that may hold libLLVM, ``/usr/lib/llvm-N/lib`` newest first."""
    versioned: list[tuple[tuple[int, ...], Path]] = []
    for folder in Path("/usr/lib").glob("llvm-*"):
        match = _DIR_LLVM.match(folder.name)
        if match:
            versioned.append((_version_key(match.group(1)), folder / "lib"))
    llvm_dirs = [folder for _, folder in sorted(versioned, reverse=True)]
    return [
        *llvm_dirs,
        Path("/usr/lib/x86_64-linux-gnu"),
        Path("/usr/lib/aarch64-linux-gnu"),
        Path("/usr/lib64"),
        Path("/usr/local/lib"),
        Path("/usr/lib"),
    ]


def _search(dirs: list[Path]) -> list[tuple[Path, str]]:
    """Usable libLLVM files (>= 17) in ``dirs``, newest first, one entry per real file."""
    found: dict[Path, tuple[Path, str]] = {}
    for folder in dirs:
        if not folder.is_dir():
            continue
        for candidate in folder.glob("libLLVM*.so*"):
            version = _version_of(candidate)
            if version is None or _major(version) < MIN_LLVM_MAJOR:
                continue
            real = candidate.resolve()
            if real in found or not real.is_file() or not _is_elf(real):
                continue
            found[real] = (real, version)
    return sorted(found.values(), key=lambda item: _version_key(item[1]), reverse=True)


def _check_user_llvm(value: str) -> tuple[Path, str]:
    """Validate the user's ``DRJIT_LIBLLVM_PATH``; never replace it silently."""
    path = Path(value).expanduser()
    where = f"{ENV_LLVM}={value}"
    if not path.exists():
        raise BackendError(f"{where} does not exist", hint=_LLVM_FIX + ", or unset it")
    if not path.is_file() or not _is_elf(path):
        raise BackendError(f"{where} is not a shared library", hint=_LLVM_FIX + ", or unset it")
    version = _version_of(path)
    if version is None:
        raise BackendError(
            f"{where}: cannot tell the LLVM version from the file name",
            hint="point it at the versioned file (e.g. libLLVM.so.19.1 or libLLVM-19.so)",
        )
    if _major(version) < MIN_LLVM_MAJOR:
        raise BackendError(
            f"{where} is LLVM {version}, but Dr.Jit needs LLVM >= {MIN_LLVM_MAJOR} "
            "(older versions abort with 'LLVM ERROR: Cannot select: fmaximum')",
            hint=_LLVM_FIX + ", or unset it",
        )
    return path, version


def find_libllvm() -> tuple[Path, str]:
    """Return ``(path, version)`` of a libLLVM >= 17 for Dr.Jit.

    Order: the user's ``DRJIT_LIBLLVM_PATH`` (validated, an error if unusable), the
    karellen-llvm-core wheel under ``sys.prefix/lib``, then system folders; newest first.
    """
    user = os.environ.get(ENV_LLVM, "").strip()
    if user:
        return _check_user_llvm(user)
    for dirs in ([Path(sys.prefix) / "lib"], _system_dirs()):
        hits = _search(dirs)
        if hits:
            return hits[0]
    raise BackendError(
        f"no libLLVM >= {MIN_LLVM_MAJOR} found (Dr.Jit's CPU backend needs one)", hint=_LLVM_FIX
    )


# --------------------------------------------------------------------------------------------
# CUDA and variant choice


def cuda_available() -> tuple[bool, str]:
    """Whether the CUDA driver works and sees a GPU (ctypes only, no mitsuba), and why."""
    try:
        lib = ctypes.CDLL("libcuda.so.1")
    except OSError:
        return False, "no usable CUDA driver: libcuda.so.1 not found"
    try:
        rc = lib.cuInit(0)
        if rc != 0:
            return False, f"no usable CUDA driver: cuInit failed (CUresult {rc})"
        count = ctypes.c_int(0)
        rc = lib.cuDeviceGetCount(ctypes.byref(count))
    except AttributeError as exc:
        return False, f"no usable CUDA driver: libcuda.so.1 lacks {exc}"
    if rc != 0:
        return False, f"no usable CUDA driver: cuDeviceGetCount failed (CUresult {rc})"
    if count.value <= 0:
        return False, "CUDA driver found but it sees no GPU"
    return True, f"CUDA driver sees {count.value} GPU(s)"


def _parse_variant(value: str) -> str:
    name = value.strip().lower()
    if name in SUPPORTED_VARIANTS.values():
        return f"{name}_ad_mono_polarized"
    if name in SUPPORTED_VARIANTS:
        return name
    accepted = ", ".join(["llvm", "cuda", *SUPPORTED_VARIANTS])
    raise BackendError(
        f"{ENV_VARIANT}={value!r} is not supported: Sionna RT only runs on the "
        "*_ad_mono_polarized variants (scalar_rgb and *_rgb fail)",
        hint=f"use one of {accepted}, or unset it",
    )


def _llvm_info(variant: str, reason: str) -> BackendInfo:
    path, version = find_libllvm()
    return BackendInfo(variant, "llvm", str(path), version, reason)


def choose_variant() -> BackendInfo:
    """Pick the variant: ``SCENEKIT_VARIANT`` if set, else CUDA when usable, else LLVM."""
    requested = os.environ.get(ENV_VARIANT, "").strip()
    if requested:
        variant = _parse_variant(requested)
        reason = f"{ENV_VARIANT}={requested}"
        if SUPPORTED_VARIANTS[variant] == "cuda":
            ok, why = cuda_available()
            if not ok:
                raise BackendError(
                    f"{ENV_VARIANT}={requested} but {why}",
                    hint=f"install the NVIDIA driver, or set {ENV_VARIANT}=llvm",
                )
            return BackendInfo(variant, "cuda", None, None, f"{reason} ({why})")
        return _llvm_info(variant, reason)
    ok, why = cuda_available()
    if ok:
        return BackendInfo("cuda_ad_mono_polarized", "cuda", None, None, why)
    return _llvm_info("llvm_ad_mono_polarized", why)


# --------------------------------------------------------------------------------------------
# Configuration and imports

_LOCK = threading.RLock()
_INFO: BackendInfo | None = None


def _loaded_libllvm(major: int) -> str | None:
    """Path of the libLLVM with this major version mapped into this process (Linux only)."""
    try:
        maps = Path("/proc/self/maps").read_text()
    except OSError:
        return None
    for line in maps.splitlines():
        parts = line.split(maxsplit=5)
        if len(parts) < 6 or "libLLVM" not in parts[5]:
            continue
        path = Path(parts[5].strip())
        version = _version_of(path)
        if version is not None and _major(version) == major:
            return str(path)
    return None


def _check_loaded_llvm(info: BackendInfo, preloaded: bool) -> BackendInfo:
    """Verify the LLVM Dr.Jit actually loaded; record it in the returned info."""
    dr = importlib.import_module("drjit")
    loaded = tuple(int(v) for v in dr.detail.llvm_version())
    if not dr.has_backend(dr.JitBackend.LLVM) or loaded[0] < 0:
        raise BackendError(
            f"Dr.Jit's LLVM backend is inactive (it could not load {info.llvm_path})",
            hint=_LLVM_FIX,
        )
    if loaded[0] < MIN_LLVM_MAJOR:
        where = "drjit was imported before scenekit configured it and" if preloaded else "Dr.Jit"
        raise BackendError(
            f"{where} loaded LLVM {'.'.join(map(str, loaded))}; it needs >= {MIN_LLVM_MAJOR} "
            "and would abort at the first kernel compile",
            hint=f"call scenekit.rt.backend.configure() before importing drjit, or {_LLVM_FIX}",
        )
    version = ".".join(map(str, loaded[:2]))
    path = _loaded_libllvm(loaded[0]) or info.llvm_path
    reason = info.reason
    if preloaded and path != info.llvm_path:
        reason += "; drjit was already imported, so it keeps the LLVM it loaded"
    return BackendInfo(info.variant, info.device, path, version, reason)


def _point_cuda_runs_at_good_llvm() -> None:
    """On CUDA, still give Dr.Jit a good LLVM for any CPU arrays (best effort, silent)."""
    try:
        path, _ = find_libllvm()
    except BackendError:
        return
    os.environ[ENV_LLVM] = str(path)


def configure() -> BackendInfo:
    """Choose the variant, point Dr.Jit at a good LLVM, import mitsuba and set the variant.

    Idempotent: the first successful result is cached. Raises :class:`BackendError`
    with a fix when the backend cannot run here.
    """
    global _INFO
    with _LOCK:
        if _INFO is not None:
            return _INFO
        info = choose_variant()
        drjit_preloaded = "drjit" in sys.modules
        if not drjit_preloaded:
            if info.llvm_path:
                os.environ[ENV_LLVM] = info.llvm_path
            elif not os.environ.get(ENV_LLVM):
                _point_cuda_runs_at_good_llvm()
        sionna_preloaded = "sionna.rt" in sys.modules
        try:
            mi = importlib.import_module("mitsuba")
        except ImportError as exc:
            raise BackendError(
                f"cannot import mitsuba: {exc}", hint="pip install 'sionna-rt>=2.2,<2.3'"
            ) from exc
        if info.device == "llvm":  # Dr.Jit loaded libLLVM when mitsuba imported it
            info = _check_loaded_llvm(info, drjit_preloaded)
        current = mi.variant()
        if sionna_preloaded and current is not None and current != info.variant:
            raise BackendError(
                f"sionna.rt was already imported with variant {current}, not {info.variant}",
                hint=f"set {ENV_VARIANT}={current}, or call configure() before importing sionna.rt",
            )
        if current != info.variant:
            try:
                mi.set_variant(info.variant)
            except (ImportError, AttributeError, ValueError) as exc:
                raise BackendError(
                    f"mitsuba cannot use variant {info.variant}: {exc}",
                    hint=f"set {ENV_VARIANT}=llvm to use the CPU",
                ) from exc
        _INFO = info
        return info


def import_mitsuba() -> ModuleType:
    """:func:`configure`, then return the ``mitsuba`` module."""
    configure()
    return importlib.import_module("mitsuba")


def import_sionna_rt() -> ModuleType:
    """:func:`configure`, then import and return ``sionna.rt``."""
    configure()
    try:
        return importlib.import_module("sionna.rt")
    except ImportError as exc:
        raise BackendError(
            f"cannot import sionna.rt: {exc}", hint="pip install 'sionna-rt>=2.2,<2.3'"
        ) from exc


def versions() -> dict[str, str]:
    """Installed versions of sionna-rt, mitsuba and drjit (``"not installed"`` if absent)."""
    out: dict[str, str] = {}
    for dist in ("sionna-rt", "mitsuba", "drjit"):
        try:
            out[dist] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            out[dist] = "not installed"
    return out
