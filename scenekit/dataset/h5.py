"""HDF5 writing for datasets: atomic files, gzip + shuffle, ``units``/``long_name``/``axes`` attrs.

Every dimensional dataset carries ``units`` (UDUNITS style: ``m``, ``s``, ``Hz``, ``rad``,
``dB``, ``W``, ``1``), ``long_name`` and ``axes`` (comma-separated axis names in order).
Complex arrays are native ``complex64`` (h5py's ``r``/``i`` compound). Files are written to a
temporary name in the target folder, closed, fsynced and renamed, so a reader never sees a
partial file. No timestamps are stored, so the same data gives the same bytes.
"""

from __future__ import annotations

import contextlib
import hashlib
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from scenekit.atomic import atomic_path

__all__ = ["Field", "atomic_h5", "file_sha256", "write_fields"]


@dataclass(frozen=True)
class Field:
    """One dataset to write: HDF5 path, data, units, description, axis names."""

    path: str
    data: npt.ArrayLike
    units: str
    long_name: str
    axes: Sequence[str]


@contextlib.contextmanager
def atomic_h5(dest: Path) -> Iterator[Any]:
    """Yield an ``h5py.File`` open for writing at a temp name; rename to ``dest`` on success."""
    import h5py

    with atomic_path(dest, keep_mode=False) as tmp, h5py.File(tmp, "w", track_order=True) as h5:
        yield h5


def _chunks(shape: tuple[int, ...], itemsize: int) -> tuple[int, ...] | None:
    """Chunks of whole trailing axes with the first axis split to about 256 KiB."""
    if not shape or 0 in shape:
        return None
    row = int(np.prod(shape[1:], dtype=np.int64)) * itemsize
    first = max(1, min(shape[0], (256 * 1024) // max(row, 1)))
    return (first, *shape[1:])


def write_fields(h5: Any, fields: Sequence[Field], compression_level: int = 4) -> None:
    """Write ``fields`` into the open file or group ``h5`` (gzip + shuffle for arrays > 1 KiB)."""
    for f in fields:
        data = np.asarray(f.data)
        if data.dtype.kind == "U":
            import h5py

            data = data.astype(h5py.string_dtype("utf-8"))
        kwargs: dict[str, Any] = {"track_times": False}
        if data.ndim and data.nbytes > 1024 and data.dtype.kind in "fciub":
            kwargs.update(
                chunks=_chunks(data.shape, data.dtype.itemsize),
                compression="gzip",
                compression_opts=compression_level,
                shuffle=True,
            )
        ds = h5.create_dataset(f.path, data=data, **kwargs)
        if len(f.axes) != data.ndim:
            raise ValueError(f"{f.path}: {len(f.axes)} axis names for {data.ndim} axes")
        ds.attrs["units"] = f.units
        ds.attrs["long_name"] = f.long_name
        ds.attrs["axes"] = ",".join(f.axes)
        for i, name in enumerate(f.axes):
            ds.dims[i].label = name


def set_attrs(obj: Any, attrs: Mapping[str, Any]) -> None:
    """Set attributes (str, int, float, bool) on a file, group or dataset."""
    for key, value in attrs.items():
        obj.attrs[key] = value


def file_sha256(path: Path) -> str:
    """SHA-256 of a file's bytes."""
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()
