"""Atomic file writes: temp file in the target folder, fsync, ``os.replace``, fsync the folder;
and the check that a resumed output folder is still the run its record says it is."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import IO, Any

from scenekit.errors import OutputExistsError


def _fsync_dir(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:  # pragma: no cover - not every platform can open a folder
        return
    try:
        os.fsync(fd)
    except OSError:  # pragma: no cover
        pass
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_path(
    dest: Path | str, *, keep_mode: bool = True, suffix: str = ".tmp"
) -> Iterator[Path]:
    """Yield a temporary path next to ``dest``; on a clean exit it replaces ``dest`` atomically.

    The caller writes (and closes) the file at the yielded path, with any library (h5py,
    numpy, ...). It is then fsynced and renamed over ``dest``. On an exception the
    temporary file is removed and ``dest`` is left as it was. When ``dest`` exists and
    ``keep_mode`` is true its permission bits are kept; otherwise the umask applies.
    ``suffix`` ends the temporary name (``.tmp.png`` for writers that go by extension).
    """
    dest = Path(dest)
    dest.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(dir=dest.parent, prefix=f".{dest.name}.", suffix=suffix)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        if keep_mode and dest.exists():
            os.chmod(tmp, dest.stat().st_mode & 0o7777)
        else:
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, dest)
        _fsync_dir(dest.parent)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        raise


@contextlib.contextmanager
def atomic_open(
    dest: Path | str, mode: str = "wb", *, keep_mode: bool = True
) -> Iterator[IO[bytes]]:
    """Open a binary file that replaces ``dest`` atomically when the block exits cleanly."""
    if "b" not in mode or "w" not in mode:
        raise ValueError("atomic_open writes binary files only: use mode 'wb'")
    with atomic_path(dest, keep_mode=keep_mode) as tmp, open(tmp, mode) as fh:
        yield fh


def write_bytes_atomic(dest: Path | str, data: bytes) -> None:
    """Write ``data`` to ``dest`` atomically."""
    with atomic_open(dest) as fh:
        fh.write(data)


def write_text_atomic(dest: Path | str, text: str, encoding: str = "utf-8") -> None:
    """Write ``text`` to ``dest`` atomically (no newline translation)."""
    write_bytes_atomic(dest, text.encode(encoding))


@contextlib.contextmanager
def atomic_dir(dest: Path | str) -> Iterator[Path]:
    """Yield an empty staging folder next to ``dest``; on a clean exit it becomes ``dest``.

    Everything is flushed with one ``os.sync`` and published with ``os.replace``; an
    existing ``dest`` is swapped out and removed only after the new folder is in place. On
    an exception the staging folder is removed and ``dest`` is left as it was. Callers
    decide beforehand whether ``dest`` may be replaced.
    """
    dest = Path(dest)
    dest.parent.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(dir=dest.parent, prefix=f".{dest.name}.staging-"))
    try:
        yield stage
        os.sync()  # one flush for the whole staged folder before it is published
        os.chmod(stage, 0o755)
        old: Path | None = None
        if dest.exists():
            old = Path(tempfile.mkdtemp(dir=dest.parent, prefix=f".{dest.name}.old-"))
            os.replace(dest, old / "x")
        os.replace(stage, dest)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise


def check_resumable(out: Path, record: Path, ident: Mapping[str, Any], *, hint: str) -> None:
    """Raise :class:`~scenekit.errors.OutputExistsError` naming every key of ``ident`` whose
    value differs from the JSON run record ``record`` of the output folder ``out`` (so a
    resumed run or sweep never mixes outputs of two configurations); ``hint`` says what to do."""
    old = json.loads(record.read_text(encoding="utf-8"))
    diff = [k for k in ident if old.get(k) != ident[k]]
    if diff:
        raise OutputExistsError(
            f"cannot resume {out}: {', '.join(diff)} changed since it was started", hint=hint
        )
