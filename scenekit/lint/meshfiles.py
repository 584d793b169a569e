"""Mesh files for the SK4xx rules: where a ``filename`` leads, and what the file holds.

:func:`locate` resolves a mesh path the way Mitsuba does (``<path>`` folders, then the
scene's folder) and tells whether it stays inside the lint root once links are followed
(:func:`inside`). A plain relative path (``meshes/wall.ply``) takes a short way: the path
string is joined as ``pathlib`` would join it, a folder's real path is resolved once, and
one ``lstat`` answers the rest; with mesh bodies off (``--no-mesh-data``), a folder several
meshes share is listed once (``os.scandir``: its entries' types come without a stat each),
so a mesh costs one open, one small read and one close.

:func:`analyse` reads a PLY header (:func:`scenekit.scene.ply.read_head`), or the whole file
(:func:`~scenekit.scene.ply.read_all`) when bodies are checked; the results of files that
were stat'ed are cached across lint runs by (path, mtime, size), and every result within one
run by path.
"""

from __future__ import annotations

import functools
import os
import stat
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from scenekit.lint import slabs
from scenekit.lint.context import Context
from scenekit.scene import ply

LIST_AFTER = 8
"""A folder is listed once this many meshes of one lint run lie in it (``--no-mesh-data``)."""


@dataclass
class MeshInfo:
    """What one mesh file gave: its problems, and (bodies read, mesh sound) its planes."""

    problems: list[tuple[str, str]]
    planes: slabs.Planes | None = None
    pending: tuple[npt.NDArray[np.floating], npt.NDArray[np.int64]] | None = field(
        default=None, repr=False
    )  # vertices and triangles until the batch computes the planes


@functools.lru_cache(maxsize=1024)
def _realdir(folder: str) -> str:
    """``realpath`` of a folder, once per folder (symlinked ``meshes/`` included)."""
    return os.path.realpath(folder)


@functools.lru_cache(maxsize=1024)
def _real_prefix(base: str, folder: str) -> str:
    """``os.path.join(realpath(dirname(base/folder/NAME)), "")``: what a file's name is
    appended to for its real path (``folder`` relative, "" for ``base`` itself)."""
    joined = os.path.join(base, folder) if folder else base
    return os.path.join(_realdir(os.path.dirname(os.path.join(joined, "x"))), "")


def _really_inside(path: Path, root: Path) -> bool:
    """Whether ``path`` stays inside ``root`` once symlinks are followed (the folder it is in
    is resolved once per folder; the file itself only when it is a link)."""
    target = (
        os.path.realpath(path)
        if os.path.islink(path)
        else os.path.join(_realdir(os.path.dirname(path)), os.path.basename(path))
    )
    return _within(target, _realdir(str(root)))


def _within(target: str, real_root: str) -> bool:
    """Whether the real path ``target`` is ``real_root`` or lies below it."""
    # both are absolute, normalised real paths: a prefix test is exact (and 5x commonpath)
    return target == real_root or target.startswith(real_root.rstrip(os.sep) + os.sep)


def inside(ctx: Context, path: Path, raw: str | None = None) -> bool:
    """Whether ``path`` lies inside the lint root (default: the scene folder).

    A relative ``raw`` path must stay inside lexically (no leading ``..`` after
    normalisation) and once symlinks are followed (a linked mesh or ``meshes/`` pointing
    outside is refused, as ``convert`` refuses it). Folders the user allowed
    (``--allow-outside``, ``allow-outside`` in the config) count as inside.
    """
    for allowed in ctx.settings.allow_outside:
        if _really_inside(path, allowed):
            return True
    if raw is not None and ctx.settings.root is None and not os.path.isabs(raw):
        norm = os.path.normpath(raw.replace("\\", "/"))
        if norm == ".." or norm.startswith("../"):
            return False
        return _really_inside(path, ctx.scene_dir)
    root = (ctx.settings.root or ctx.scene_dir).resolve()
    try:
        path.resolve().relative_to(root)
    except (ValueError, OSError):
        return False
    return True


class Target(NamedTuple):
    """A mesh path as Mitsuba resolves it."""

    path: str
    inside: bool  # it stays inside the lint root, links followed
    regular: bool  # a regular file is there, links followed (only looked up when inside)
    st: os.stat_result | None  # its stat when one was taken (None: from a folder listing)


class Run:
    """What one lint of one file learns about its mesh files: folder listings (for
    :func:`locate`) and the files already analysed (for :func:`mesh_info`)."""

    def __init__(self, ctx: Context) -> None:
        self.budget = 4 * len(ctx.shapes) + 64  # entries one listing may hold
        self.refs: dict[str, int] = {}
        self.listings: dict[str, dict[str, os.DirEntry[str]] | None] = {}
        self.seen: dict[str, MeshInfo] = {}

    def entry(self, base: str, folder: str, name: str) -> os.DirEntry[str] | None:
        """``folder/name``'s entry in its folder's listing; None when the folder is not
        listed (yet) or the name is not in it (then a stat decides)."""
        listing = self.listings.get(folder)
        if listing is None:
            if folder in self.listings:
                return None  # could not be listed
            seen = self.refs[folder] = self.refs.get(folder, 0) + 1
            if seen < LIST_AFTER:
                return None
            listing = self.listings[folder] = self._list(os.path.join(base, folder))
            if listing is None:
                return None
        return listing.get(name)

    def _list(self, folder: str) -> dict[str, os.DirEntry[str]] | None:
        """The folder's entries by name (None: unreadable, or larger than the budget)."""
        entries: dict[str, os.DirEntry[str]] = {}
        try:
            with os.scandir(folder) as found:
                for entry in found:
                    if len(entries) >= self.budget:
                        return None
                    entries[entry.name] = entry
        except OSError:
            return None
        return entries


def locate(ctx: Context, raw: str, run: Run) -> Target:
    """Where the mesh path ``raw`` leads (see the module docstring)."""
    found = _locate_plain(ctx, raw, run)
    return found if found is not None else _locate(ctx, raw)


def _locate(ctx: Context, raw: str) -> Target:
    """Resolve ``raw`` with ``pathlib`` (``<path>`` folders, the lint root, allowed folders)."""
    rel = Path(raw)
    full = ctx.resolve(rel)
    if rel.is_absolute() or not inside(ctx, full, raw):
        return Target(str(full), False, False, None)
    try:
        st = os.stat(full)
    except OSError:
        return Target(str(full), True, False, None)
    return Target(str(full), True, stat.S_ISREG(st.st_mode), st)


def _locate_plain(ctx: Context, raw: str, run: Run) -> Target | None:
    """:func:`_locate` for the usual case: a plain relative path (no ``.``, ``..`` or empty
    parts, no backslash) under the scene folder, with no ``<path>`` folders, ``--root`` or
    ``--allow-outside``; None otherwise.

    The path is the string ``pathlib`` gives (``str(scene_dir / raw)``); the file's folder
    is resolved once per folder, the file itself only when it is a link.
    """
    settings = ctx.settings
    if ctx.search_dirs or settings.root is not None or settings.allow_outside:
        return None
    if not raw or "\\" in raw or "//" in raw or raw[0] == "/" or raw[-1] == "/":
        return None
    wrapped = f"/{raw}/"
    if "/./" in wrapped or "/../" in wrapped:
        return None
    base = ctx.scene_dir_str
    full = raw if base == "." else (base + raw if base.endswith("/") else f"{base}/{raw}")
    folder, _, name = raw.rpartition("/")
    real_root = _realdir(base)
    entry = None if settings.check_mesh_data else run.entry(base, folder, name)
    if entry is not None and not entry.is_symlink():
        ok = _within(_real_prefix(base, folder) + name, real_root)
        return Target(full, ok, ok and entry.is_file(follow_symlinks=False), None)
    try:
        st: os.stat_result | None = os.lstat(full)
    except (OSError, ValueError):
        st = None
    if st is not None and stat.S_ISLNK(st.st_mode):
        target = os.path.realpath(full)
        try:
            st = os.stat(full)
        except OSError:
            st = None
    else:
        target = _real_prefix(base, folder) + name
    ok = _within(target, real_root)
    regular = ok and st is not None and stat.S_ISREG(st.st_mode)
    return Target(full, ok, regular, st if ok else None)


_cache: dict[tuple[str, float, int, bool, bool], MeshInfo] = {}


def clear_cache() -> None:
    """Forget every analysed mesh (the next lint reads each file again)."""
    _cache.clear()


def mesh_info(ctx: Context, target: Target, shape_type: str, run: Run) -> MeshInfo:
    """What the mesh file at ``target`` holds (cached; see the module docstring)."""
    found = run.seen.get(target.path)
    if found is not None:
        return found
    deep = ctx.settings.check_mesh_data
    planes = wants_planes(ctx)
    st = target.st
    key = (target.path, st.st_mtime, st.st_size, deep, planes) if st is not None else None
    found = _cache.get(key) if key is not None else None
    if found is None:
        found = analyse(target.path, shape_type, deep, planes)
        if key is not None:
            if len(_cache) > 100_000:
                _cache.clear()
            _cache[key] = found
    run.seen[target.path] = found
    return found


def wants_planes(ctx: Context) -> bool:
    """Whether SK411 runs (it needs the planes of every mesh body)."""
    return ctx.settings.check_mesh_data and ctx.wants("SK411")


def analyse(path: str, shape_type: str, deep: bool, planes: bool) -> MeshInfo:
    """Read one mesh file: its header, and with ``deep`` its body (problems and planes)."""
    if shape_type != "ply":
        return _analyse_other(Path(path), deep, planes)
    try:
        data = ply.read_all(path) if deep else ply.read_head(path)
    except OSError as exc:
        return MeshInfo([("SK405", f"cannot read mesh: {exc.strerror}")])
    try:
        header = ply.read_header(data) if deep else None
        nv, nf = ply.element_counts(data) if header is None else _counts(header)
    except ply.PlyError as exc:
        return MeshInfo([("SK405", str(exc))])
    if nv == 0 or nf == 0:
        return MeshInfo([("SK406", f"mesh is empty ({nv} vertices, {nf} faces)")])
    if header is None:
        return MeshInfo([])
    try:
        body = ply.read_body(data, header)
    except ply.PlyError as exc:
        return MeshInfo([("SK405", str(exc))])
    return _body_info(body.vertices, body.triangles, body.face_sizes, planes)


def _counts(header: ply.Header) -> tuple[int, int]:
    """Vertices and faces the header declares (0 for a missing element)."""
    vert, face = header.element("vertex"), header.element("face")
    return (vert.count if vert else 0), (face.count if face else 0)


_UNSOUND = frozenset({"SK405", "SK406", "SK407", "SK408", "SK410"})
"""A mesh with any of these has no planes: Sionna would not load it (or not as written)."""


def _body_info(
    vertices: npt.NDArray[np.floating],
    tris: npt.NDArray[np.int64],
    sizes: np.ndarray | None,
    planes: bool,
) -> MeshInfo:
    problems = _body_problems(vertices, tris, sizes)
    if not planes or any(code in _UNSOUND for code, _ in problems):
        return MeshInfo(problems)
    return MeshInfo(problems, pending=(vertices, tris))


def _body_problems(
    vertices: np.ndarray, tris: np.ndarray, sizes: np.ndarray | None
) -> list[tuple[str, str]]:
    out: list[tuple[str, str]] = []
    if sizes is not None:
        bad = np.flatnonzero(sizes != 3)
        out.append(
            (
                "SK407",
                f"{len(bad)} of {len(sizes)} faces are not triangles (face {int(bad[0])} has "
                f"{int(sizes[bad[0]])} vertices); triangulate on export",
            )
        )
    finite = np.isfinite(vertices).all(axis=1)
    if not finite.all():
        first = int(np.flatnonzero(~finite)[0])
        out.append(
            (
                "SK408",
                f"{int((~finite).sum())} vertices are NaN or infinite (first: vertex {first})",
            )
        )
    if len(tris):
        n = len(vertices)
        oob = (tris < 0) | (tris >= n)
        if oob.any():
            rows = np.flatnonzero(oob.any(axis=1))
            out.append(
                (
                    "SK410",
                    f"{len(rows)} faces refer to vertices that do not exist (face {int(rows[0])}; "
                    f"the mesh has {n} vertices)",
                )
            )
            tris = tris[~oob.any(axis=1)]
        if finite.all() and len(tris):
            a = vertices[tris[:, 0]]
            u = vertices[tris[:, 1]] - a
            v = vertices[tris[:, 2]] - a
            cx = u[:, 1] * v[:, 2] - u[:, 2] * v[:, 1]
            cy = u[:, 2] * v[:, 0] - u[:, 0] * v[:, 2]
            cz = u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]
            zero = np.flatnonzero((cx == 0) & (cy == 0) & (cz == 0))
            if len(zero):
                out.append(
                    (
                        "SK409",
                        f"{len(zero)} of {len(tris)} triangles have zero area (first: face "
                        f"{int(zero[0])})",
                    )
                )
    return out


def _analyse_other(path: Path, deep: bool, planes: bool) -> MeshInfo:
    from scenekit.errors import MeshError
    from scenekit.scene.mesh_io import read_mesh

    suffix = path.suffix.lower()
    if suffix not in (".obj", ".serialized"):
        return MeshInfo([("SK405", f"unsupported mesh suffix {suffix!r} for this shape type")])
    if not deep:
        return MeshInfo([])
    try:
        vertices, faces = read_mesh(path)
    except MeshError as exc:
        msg = exc.message
        if "no vertices" in msg or "no triangles" in msg:
            return MeshInfo([("SK406", msg)])
        if "NaN" in msg:
            return MeshInfo([("SK408", msg)])
        if "out of range" in msg:
            return MeshInfo([("SK410", msg)])
        return MeshInfo([("SK405", msg)])
    return _body_info(vertices.astype(np.float64), faces, None, planes)
