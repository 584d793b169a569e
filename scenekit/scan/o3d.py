"""Moved to :mod:`scenekit.o3d` (the core's optional-dependency loader); kept while callers move."""

from scenekit.o3d import (
    import_open3d,
    libusb_source,
    open3d_threads,
    open3d_version,
    serial_open3d,
)

__all__ = ["import_open3d", "libusb_source", "open3d_threads", "open3d_version", "serial_open3d"]
