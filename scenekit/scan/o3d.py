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
from types import ModuleType

from scenekit.errors import BackendError

__all__ = ["import_open3d", "libusb_source", "open3d_version"]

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
