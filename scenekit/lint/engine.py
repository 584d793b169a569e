"""Lint one file or many: parse safely, run the rule families, suppress, select, fix.

The engine never imports sionna, mitsuba, drjit or open3d. Findings are data; only I/O on
the paths the user named (missing file, unreadable folder) raises :class:`ScenekitError`.
"""

from __future__ import annotations

import contextlib
import gc
import os
import re
from collections import Counter
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from scenekit.errors import ConfigError, SceneFormatError
from scenekit.lint import (
    meshfiles,
    rules_frequency,
    rules_materials,
    rules_mesh,
    rules_naming,
    rules_xml,
    suppressions,
)
from scenekit.lint.context import Check, Context, Settings, build_structure
from scenekit.lint.findings import Finding, Severity
from scenekit.lint.fixes import apply_edits
from scenekit.lint.includes import assemble, included_files
from scenekit.lint.locator import Locator
from scenekit.lint.parse import finding, parse_findings, sniff_root, too_deep
from scenekit.lint.registry import BY_NAME, RULES, lookup
from scenekit.scene.xmlsafe import MAX_DEPTH, MAX_XML_BYTES

FAMILIES: tuple[tuple[str, Check], ...] = (
    ("SK0", rules_xml.check),
    ("SK1", rules_materials.check),
    ("SK2", rules_frequency.check),
    ("SK3", rules_naming.check),
    ("SK4", rules_mesh.check),
)
MAX_FIX_PASSES = 8
SKIP_DIRS = frozenset({"node_modules", "__pycache__", "venv", "site-packages"})


@dataclass
class RunSettings:
    """Everything one lint run needs, resolved from config and command line."""

    settings: Settings = field(default_factory=Settings)
    enabled: frozenset[str] = frozenset(RULES)
    severity: dict[str, Severity] = field(default_factory=dict)
    per_file_ignores: list[tuple[re.Pattern[str], frozenset[str]]] = field(default_factory=list)
    base_dir: Path = field(default_factory=Path.cwd)
    allow_suppressions: bool = True
    exclude: list[re.Pattern[str]] = field(default_factory=list)
    unsafe_fixes: bool = False  # offer (and with --fix apply) fixes that change the physics


@dataclass
class FileResult:
    """The outcome for one file."""

    path: Path
    findings: list[Finding]
    fixed: int = 0
    changed: bool = False
    included: list[Path] = field(default_factory=list)  # fragments linted as part of it
    shared: list[Finding] = field(default_factory=list)  # in a fragment, reported before

    @property
    def verdict(self) -> list[Finding]:
        """Everything that holds for this scene, shared fragments' findings included."""
        return sorted([*self.findings, *self.shared], key=Finding.sort_key)


# -- selection -------------------------------------------------------------------------


def _specificity(selector: str, code: str, name: str) -> int | None:
    s = selector.strip()
    if s.upper() == "ALL":
        return 0
    if s.lower() == name:
        return 5
    up = s.upper()
    if re.fullmatch(r"SK\d{0,3}", up) and code.startswith(up):
        return len(up)
    return None


def check_selectors(selectors: Iterable[str], what: str) -> None:
    """Refuse selectors that match no rule (with a did-you-mean)."""
    import difflib

    for s in selectors:
        if any(_specificity(s, r.code, r.name) is not None for r in RULES.values()):
            continue
        options = [*RULES, *BY_NAME]
        guess = difflib.get_close_matches(s.strip(), options, n=1)
        hint = f'did you mean "{guess[0]}"?' if guess else "see scenekit lint --explain ALL"
        raise ConfigError(f'{what}: "{s}" matches no rule', hint=hint)


def resolve_selection(
    select: Sequence[str] | None, extend_select: Sequence[str], ignore: Sequence[str]
) -> frozenset[str]:
    """Codes enabled by ruff-style selectors: the most specific selector wins; ties ignore."""
    positive = list(select) if select is not None else ["ALL"]
    positive += list(extend_select)
    enabled = set()
    for rule in RULES.values():
        pos = [s for p in positive if (s := _specificity(p, rule.code, rule.name)) is not None]
        neg = [s for p in ignore if (s := _specificity(p, rule.code, rule.name)) is not None]
        if pos and (not neg or max(pos) > max(neg)):
            enabled.add(rule.code)
    return frozenset(enabled)


def glob_to_regex(pattern: str) -> re.Pattern[str]:
    """``**`` crosses folders, ``*`` and ``?`` do not; a pattern without ``/`` matches names."""
    out = []
    i = 0
    p = pattern.replace("\\", "/")
    while i < len(p):
        if p.startswith("**/", i):
            out.append("(?:.*/)?")
            i += 3
        elif p.startswith("**", i):
            out.append(".*")
            i += 2
        elif p[i] == "*":
            out.append("[^/]*")
            i += 1
        elif p[i] == "?":
            out.append("[^/]")
            i += 1
        else:
            out.append(re.escape(p[i]))
            i += 1
    body = "".join(out)
    if "/" not in p:
        body = "(?:.*/)?" + body
    return re.compile(body + r"\Z")


def _relative(path: Path, base: Path) -> str:
    try:
        return path.resolve().relative_to(base.resolve()).as_posix()
    except ValueError:
        return path.as_posix()


# -- one file --------------------------------------------------------------------------


@contextlib.contextmanager
def _collector_paused() -> Iterator[None]:
    """Pause the cyclic garbage collector (if it runs) for one file's lint.

    A lint makes tens of thousands of small objects that live until it ends (element
    proxies, shapes) and no reference cycles: the collector would only traverse them, and
    everything else alive, several times per file (a third of the time on 20,000 shapes).
    Reference counting frees them as always; the collector runs again afterwards.
    """
    paused = gc.isenabled()
    if paused:
        gc.disable()
    try:
        yield
    finally:
        if paused:
            gc.enable()


def lint_bytes(data: bytes, path: Path, run: RunSettings) -> FileResult | None:
    """Lint one file's bytes; ``None`` when it is XML but not a Mitsuba ``<scene>``."""
    with _collector_paused():
        return _lint_bytes(data, path, run)


def _lint_bytes(data: bytes, path: Path, run: RunSettings) -> FileResult | None:
    root, early = parse_findings(data, path)
    if root is None:
        return FileResult(path, _finish(early, path, run))
    if root.tag != "scene":
        return None
    locator = Locator(data)
    if too_deep(root):
        depth = max((t.depth for t in locator.tags), default=0) + 1
        found = [
            finding(
                "SK001", path, f"elements are nested {depth} deep (a scene may nest {MAX_DEPTH})"
            )
        ]
        return FileResult(path, _finish(found, path, run))
    ctx = Context(path=path, data=data, root=root, locator=locator, settings=run.settings)
    assemble(ctx)
    build_structure(ctx)
    enabled = _enabled_for(path, run)
    ctx.enabled = enabled
    for prefix, family in FAMILIES:
        if any(code.startswith(prefix) for code in enabled):
            family(ctx)
    findings = [f for f in ctx.findings if f.code in enabled]
    if run.allow_suppressions and any(d.locator.has_directives() for d in ctx.docs):
        kept: list[Finding] = []
        for doc in ctx.docs:  # each file's directives cover that file's findings
            mine = [f for f in findings if f.path == doc.path]
            meta: list[Finding] = []
            report = suppressions.position_report(doc.locator, meta, doc.path)
            directives = suppressions.parse(doc.locator, report)
            kept += suppressions.apply(directives, mine)
            suppressions.unused(directives, doc.locator, enabled, report)
            kept += [f for f in suppressions.apply(directives, meta) if f.code in enabled]
        paths = {doc.path for doc in ctx.docs}
        findings = kept + [f for f in findings if f.path not in paths]
    for f in findings:
        if f.path != path:
            f.fix = None  # --fix edits the file it was given, never a fragment others may share
    included = [doc.path for doc in ctx.docs[1:]]
    return FileResult(path, _finish(findings, path, run, enabled), included=included)


def _enabled_for(path: Path, run: RunSettings) -> frozenset[str]:
    if not run.per_file_ignores:
        return run.enabled
    rel = _relative(path, run.base_dir)
    drop: set[str] = set()
    for pattern, codes in run.per_file_ignores:
        if pattern.match(rel):
            drop |= codes
    return run.enabled - drop


def _finish(
    findings: list[Finding], path: Path, run: RunSettings, enabled: frozenset[str] | None = None
) -> list[Finding]:
    enabled = enabled if enabled is not None else _enabled_for(path, run)
    out = []
    for f in findings:
        if f.code not in enabled:
            continue
        f.severity = run.severity.get(f.code, RULES[f.code].severity)
        if f.fix is not None and f.fix.applicability == "unsafe" and not run.unsafe_fixes:
            f.fix, f.hidden_fix = None, True  # never applied, nor counted, without opt-in
        out.append(f)
    out.sort(key=Finding.sort_key)
    return out


def read_scene_bytes(path: Path) -> bytes:
    """Read a file the user named; IO problems are user errors (exit 2)."""
    try:
        size = path.stat().st_size
        if size > MAX_XML_BYTES:
            with path.open("rb") as fh:  # read just enough to report SK001
                return fh.read(MAX_XML_BYTES + 1)
        return path.read_bytes()
    except FileNotFoundError:
        raise SceneFormatError("file not found", path=path) from None
    except IsADirectoryError:
        raise SceneFormatError("is a directory", path=path) from None
    except OSError as exc:
        raise SceneFormatError(f"cannot read file: {exc.strerror}", path=path) from None


def lint_file(path: Path, run: RunSettings, *, fix: bool = False) -> FileResult | None:
    """Lint (and with ``fix`` repair, atomically) one file; None when it is not a scene."""
    data = read_scene_bytes(path)
    result = lint_bytes(data, path, run)
    if result is None or not fix:
        return result
    original = data
    applied = 0
    for _ in range(MAX_FIX_PASSES):
        fixes = [f.fix for f in result.findings if f.fix is not None]
        if not fixes:
            break
        new, n = apply_edits(data, fixes)
        if new == data or n == 0:
            break
        after = lint_bytes(new, path, run)
        if after is None or _errors(after) - _errors(result):
            break  # a fix must never add an error (across fragments too); keep the last good text
        data, result, applied = new, after, applied + n
    if data != original:
        from scenekit.atomic import write_bytes_atomic

        try:
            write_bytes_atomic(path, data)
        except OSError as exc:
            raise SceneFormatError(
                f"cannot write the fixed file: {exc.strerror or exc}",
                path=path,
                hint="make the file and its folder writable, or lint without --fix",
            ) from None
        result.changed = True
    result.fixed = applied
    return result


def _errors(result: FileResult) -> Counter[str]:
    """Errors by code: a fix that adds one more of a code already present is refused too."""
    return Counter(f.code for f in result.findings if f.severity is Severity.ERROR)


# -- many files ------------------------------------------------------------------------


def discover(paths: Sequence[Path], run: RunSettings) -> Iterator[tuple[Path, bool]]:
    """Files to lint: ``(path, explicit)``; folders are searched for ``*.xml``."""
    for p in paths:
        if p.is_dir():
            for dirpath, dirnames, filenames in os.walk(p):
                dirnames[:] = sorted(
                    d for d in dirnames if not d.startswith(".") and d not in SKIP_DIRS
                )
                for name in sorted(filenames):
                    if name.lower().endswith(".xml"):
                        f = Path(dirpath) / name
                        rel = _relative(f, run.base_dir)
                        if not any(x.match(rel) for x in run.exclude):
                            yield f, False
        elif p.exists() or p.is_symlink():
            yield p, True
        else:
            raise SceneFormatError("no such file or folder", path=p)


def lint_paths(
    paths: Sequence[Path], run: RunSettings, *, fix: bool = False
) -> tuple[list[FileResult], int]:
    """Lint everything under ``paths``; returns (results for scenes, files skipped).

    XML files found in folders that are not scenes are skipped; a file named explicitly that
    is not a scene raises :class:`SceneFormatError`.
    """
    results: list[FileResult] = []
    skipped = 0
    found: list[tuple[Path, bool]] = []
    for path, explicit in discover(paths, run):
        if not explicit and not _is_scene_file(path):
            skipped += 1
            continue
        found.append((path, explicit))
    fragments = _fragments([p for p, _ in found], paths)
    seen: set[tuple[str, int, str, str]] = set()
    for path, explicit in found:
        if not explicit and os.path.realpath(path) in fragments:
            skipped += 1  # linted (and fixed) only as part of the scene that includes it
            continue
        result = lint_file(path, run, fix=fix)
        if result is not None and result.included:
            result.findings, result.shared = _first_time(result, seen)
        if result is None and explicit:
            # named on purpose: passing it as "0 scenes checked" would let a CI job pointed
            # at the wrong file go green
            raise SceneFormatError(
                "not a Mitsuba scene (its root element is not <scene>)",
                path=path,
                hint="name a scene file, or a folder to search for scenes",
            )
        if result is None:
            skipped += 1
        else:
            results.append(result)
    return results, skipped


def _is_scene_file(path: Path) -> bool:
    try:
        with path.open("rb") as fh:
            head = fh.read(65536)
    except OSError:
        return False
    return sniff_root(head) == "scene"


def _fragments(scenes: Sequence[Path], paths: Sequence[Path]) -> set[str]:
    """Real paths of files found in a folder scan that are parts of another scene.

    A file some scanned scene includes is a fragment, and so is any other XML in a folder
    fragments were included from when that folder is not the including scene's own (Mitsuba's
    ``fragments/`` layout: a spare ``bsdfs-white.xml`` is still a fragment). Scenes one level
    above a scanned folder count as includers too, so ``lint scene/fragments/`` does not lint
    fragments as scenes.
    """
    includers = list(scenes)
    for p in paths:
        if p.is_dir():
            parent = p.resolve().parent
            try:
                includers += sorted(
                    f for f in parent.glob("*.xml") if f.is_file() and _is_scene_file(f)
                )
            except OSError:
                continue
    out: set[str] = set()
    folders: set[str] = set()
    includes = {os.path.realpath(s): _included_by(s) for s in includers}
    for scene in includers:
        here = os.path.dirname(os.path.realpath(scene))
        for inc in includes[os.path.realpath(scene)]:
            out.add(inc)
            if os.path.dirname(inc) != here:
                folders.add(os.path.dirname(inc))
    for scene in scenes:
        real = os.path.realpath(scene)
        if os.path.dirname(real) in folders and not includes[real]:
            out.add(real)
    return out


def _included_by(path: Path) -> list[str]:
    """Real paths of the files ``path`` includes (empty when it cannot be read)."""
    try:
        data = read_scene_bytes(path)
    except SceneFormatError:
        return []
    if b"<include" not in data:
        return []
    return [os.path.realpath(p) for p in included_files(path, data)]


def _first_time(
    result: FileResult, seen: set[tuple[str, int, str, str]]
) -> tuple[list[Finding], list[Finding]]:
    """Split off findings in a fragment already reported for another scene including it
    (so a fragment three scenes share is reported once)."""
    out, shared = [], []
    for f in result.findings:
        if f.path != result.path:
            key = (os.path.realpath(f.path), f.offset, f.code, f.message)
            if key in seen:
                shared.append(f)
                continue
            seen.add(key)
        out.append(f)
    return out, shared


def clear_caches() -> None:
    """Forget what earlier lints in this process cached about scenes (analysed mesh files,
    PLY header layouts), so the next lint does all its work again (benchmarks)."""
    from scenekit.scene import ply

    meshfiles.clear_cache()
    ply.clear_cache()


def explain(code: str) -> str:
    """The documentation of one rule (code or name), for ``--explain``."""
    rule = lookup(code)
    if rule is None:
        raise ConfigError(
            f'unknown rule "{code}"', hint="codes look like SK102; names like unknown-itu-material"
        )
    return rule.explain()
