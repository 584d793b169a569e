"""Import Open3D reliably.

Open3D's Linux wheel links against ``libusb-1.0.so.0`` (for RealSense support) and fails to
import on machines without it. The ``libusb-package`` wheel ships that library; when the
system has none we load it with ``RTLD_GLOBAL`` first, so the dynamic loader finds it by
its soname when Open3D is imported.
"""

from __future__ import annotations

import ctypes
import importlib
import importlib.metadata
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import ModuleType

from scenekit.errors import BackendError

__all__ = ["import_open3d", "libusb_source", "open3d_threads", "open3d_version", "serial_open3d"]

_LIBUSB_SONAME = "libusb-1.0.so.0"
_LIBUSB_FIX = "pip install libusb-package (or apt-get install libusb-1.0-0)"
_LOCK = threading.Lock()
_libusb_source: str | None = None


def _ensure_libusb() -> str | None:
    """Make ``libusb-1.0.so.0`` loadable; say where it came from (None if nowhere)."""
    global _libusb_source
    if _libusb_source is not None:
        return _libusb_source
    try:
        ctypes.CDLL(_LIBUSB_SONAME, mode=ctypes.RTLD_GLOBAL)
        _libusb_source = "system"
    except OSError:
        try:
            import libusb_package
        except ImportError:
            return None
        path = libusb_package.get_library_path()
        if path is None:
            return None
        try:
            ctypes.CDLL(str(path), mode=ctypes.RTLD_GLOBAL)
        except OSError:
            return None
        _libusb_source = f"libusb-package ({path})"
    return _libusb_source


def libusb_source() -> str | None:
    """Where the libusb that Open3D uses came from (``"system"``, libusb-package, or None)."""
    return _libusb_source


def import_open3d() -> ModuleType:
    """Import and return ``open3d``, preloading libusb when the system lacks it.

    Raises :class:`BackendError` with a fix when Open3D cannot be imported.
    """
    module = sys.modules.get("open3d")
    if module is not None:
        return module
    with _LOCK:
        source = _ensure_libusb()
        try:
            return importlib.import_module("open3d")
        except (ImportError, OSError) as exc:
            text = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            if "libusb" in text:
                hint = _LIBUSB_FIX if source is None else f"{_LIBUSB_FIX}; loaded from {source}"
            else:
                hint = "pip install 'scenekit[scan]' (open3d>=0.18,<0.21)"
            raise BackendError(f"cannot import open3d: {text}", hint=hint) from exc


def open3d_version() -> str | None:
    """Installed Open3D version, without importing it (None if not installed)."""
    for dist in ("open3d", "open3d-cpu"):
        try:
            return importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            continue
    return None


@contextmanager
def open3d_threads(n: int | None) -> Iterator[ModuleType]:
    """Cap Open3D's worker threads (TBB) at ``n`` inside the block; None leaves them as they are.

    ``OMP_NUM_THREADS`` does not reach Open3D 0.20, which parallelises with TBB; this does.
    """
    o3d = import_open3d()
    if n is None:
        yield o3d
        return
    if n < 1:
        raise ValueError(f"thread count must be >= 1, got {n}")
    before = int(o3d.utility.get_max_threads())
    o3d.utility.set_max_threads(int(n))
    try:
        yield o3d
    finally:
        o3d.utility.set_max_threads(before)


@contextmanager
def serial_open3d() -> Iterator[ModuleType]:
    """Run the Open3D calls inside on one thread, so their results do not depend on timing.

    Open3D 0.20 parallelises with TBB, whose reductions (the ICP/GICP normal equations, the
    correspondence lists) combine partial sums in whatever order the worker threads finish:
    the same input gives transforms that differ in the last bits from run to run, and more
    under load. Per-point work (normals, covariances, neighbour searches) is order-free and
    stays parallel outside this block. Poisson has its own ``n_threads``, which callers set to 1.
    """
    with open3d_threads(1) as o3d:
        yield o3d
