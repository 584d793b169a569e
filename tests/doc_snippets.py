"""The shell commands and Python snippets of the documentation (tests/test_docs_run.py runs them).

Found in README.md and docs/*.md: fenced ``sh``/``bash``/``console`` blocks, unlabelled fences
whose lines are commands (``scenekit ...``), ``python`` blocks and the ``run:`` steps of a CI
workflow in a ``yaml`` block; in the header comments of ``samples/scenarios/*.toml`` and
``samples/sim/*.toml``, the indented command lines. A fence right after the comment
``<!-- doc-test: skip (reason) -->`` is not run (the test lists and counts those).

A command with placeholders (``SCENE``, ``[--json]``, ``PATHS...``) is a *synopsis*: it is
not run, but its subcommands and options must exist, as must those of every ``scenekit ...``
in backticks in the prose.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = [
    "ROOT",
    "Snippet",
    "cli_problem",
    "doc_files",
    "inline_commands",
    "is_synopsis",
    "markdown_snippets",
    "template_files",
    "template_snippets",
]

ROOT = Path(__file__).resolve().parents[1]
SKIP = re.compile(r"<!--\s*doc-test:\s*skip\s*\((?P<why>[^)]+)\)\s*-->")
SHELL_LANGS = {"sh", "bash", "shell", "console"}
PROGRAMS = ("scenekit", "python", "make", "chromium", "pip")
"""First words of the lines of an unlabelled fence that make it a block of commands."""
FENCE = re.compile(r"^(?P<indent>\s*)(?P<fence>`{3,})(?P<lang>[\w-]*)")
PLACEHOLDER = re.compile(r"^\[?[A-Z][A-Z0-9_]*(?:[,|][A-Z][A-Z0-9_]*)*(?:\.\.\.)?\]?$")
INLINE = re.compile(r"`(scenekit [^`]+)`")


@dataclass(frozen=True)
class Snippet:
    """One block to run: ``kind`` shell (``text`` one command a line) or python."""

    source: Path
    line: int
    kind: str
    text: str
    skip: str | None = None

    @property
    def where(self) -> str:
        """``file:line`` relative to the repository."""
        return f"{self.source.relative_to(ROOT)}:{self.line}"

    def commands(self) -> list[str]:
        """The shell commands, in order."""
        return [c for c in self.text.splitlines() if c.strip()] if self.kind == "shell" else []


def doc_files() -> list[Path]:
    """README.md and docs/*.md."""
    return [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def template_files() -> list[Path]:
    """The sample configs whose header says how to run them."""
    return sorted((ROOT / "samples" / "scenarios").glob("*.toml")) + sorted(
        (ROOT / "samples" / "sim").glob("*.toml")
    )


def _fences(lines: list[str]) -> list[tuple[int, str, list[str], str | None]]:
    """(1-based line, language, body lines, skip reason) of each top-level fence."""
    found = []
    i = 0
    while i < len(lines):
        m = FENCE.match(lines[i])
        if m is None:
            i += 1
            continue
        fence, indent = m["fence"], len(m["indent"])
        j = i + 1
        while j < len(lines) and not lines[j].strip().startswith(fence):
            j += 1
        prev = next((lines[k] for k in range(i - 1, -1, -1) if lines[k].strip()), "")
        skip = SKIP.search(prev)
        body = [line[indent:] if line[:indent].isspace() else line for line in lines[i + 1 : j]]
        found.append((i + 1, m["lang"], body, skip["why"] if skip else None))
        i = j + 1
    return found


def shell_lines(body: list[str], console: bool) -> list[str]:
    """Commands of a shell block: ``\\`` continuations joined, ``$`` prompts dropped (and
    in a console block the output lines), comments and blank lines left out."""
    out: list[str] = []
    pending = ""
    for raw in body:
        line = raw.rstrip()
        if not pending:
            if console:
                if not line.startswith("$ "):
                    continue
                line = line[2:]
            if not line.strip() or line.lstrip().startswith("#"):
                continue
        if line.endswith("\\"):
            pending += line[:-1].strip() + " "
            continue
        if not console and not pending and out and line[:1].isspace():
            out[-1] += " " + _drop_comment(line.strip())  # a synopsis's next line
            continue
        out.append(_drop_comment(pending + line.strip()))
        pending = ""
    return [c for c in out if c]


def _drop_comment(command: str) -> str:
    """``command`` without a trailing ``# comment`` (outside quotes)."""
    quote = ""
    for k, ch in enumerate(command):
        if quote:
            quote = "" if ch == quote else quote
        elif ch in "'\"":
            quote = ch
        elif ch == "#" and (k == 0 or command[k - 1].isspace()):
            return command[:k].rstrip()
    return command


def _yaml_runs(body: list[str]) -> list[str]:
    """The ``run:`` steps of a CI workflow that call scenekit."""
    runs = []
    for line in body:
        m = re.match(r"^\s*-?\s*run:\s*(?P<cmd>scenekit .+)$", line)
        if m:
            runs.append(_drop_comment(m["cmd"].strip()))
    return runs


def markdown_snippets(path: Path) -> list[Snippet]:
    """The runnable blocks of one Markdown file, in order."""
    snippets = []
    for line, lang, body, skip in _fences(path.read_text(encoding="utf-8").splitlines()):
        words = [b.split()[0] for b in body if b.strip() and not b.startswith((" ", "\t"))]
        if lang in SHELL_LANGS or (lang == "" and words and all(w in PROGRAMS for w in words)):
            text = "\n".join(shell_lines(body, console=lang == "console"))
            snippets.append(Snippet(path, line, "shell", text, skip))
        elif lang == "python":
            snippets.append(Snippet(path, line, "python", "\n".join(body) + "\n", skip))
        elif lang == "yaml" and _yaml_runs(body):
            snippets.append(Snippet(path, line, "shell", "\n".join(_yaml_runs(body)), skip))
    return snippets


def template_snippets(path: Path) -> list[Snippet]:
    """The commands in the leading comment block of a sample config (``#   command``)."""
    body = []
    for raw in path.read_text(encoding="utf-8").splitlines():
        if not raw.startswith("#"):
            break
        body.append(raw[1:])
    commands = [
        c
        for c in shell_lines([b.strip() for b in body if b.startswith("   ")], console=False)
        if c.split()[0] in PROGRAMS
    ]
    skip = next((m["why"] for b in body if (m := SKIP.search(b))), None)
    return [Snippet(path, 1, "shell", "\n".join(commands), skip)] if commands else []


def inline_commands(path: Path) -> list[tuple[int, str]]:
    """``scenekit ...`` in backticks in the prose of a Markdown file: (line, command)."""
    found = []
    inside = False
    for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        if FENCE.match(line):
            inside = not inside
            continue
        if not inside:
            found += [(n, m.group(1)) for m in INLINE.finditer(line)]
    return found


def is_synopsis(command: str) -> bool:
    """A usage line with placeholders (``SCENE``, ``[--json]``, ``...``), not a command."""
    return "..." in command or any(PLACEHOLDER.match(w) for w in command.split()[1:])


def cli_problem(command: str) -> str | None:
    """What is wrong with the subcommands or options of a ``scenekit`` command line, or None.

    Each ``scenekit`` invocation of the line (after ``&&``, ``;``, ``|``) is checked against
    the real click command tree: the subcommand path must exist and every ``-x``/``--name``
    option must be one of the command's.
    """
    import typer.main

    from scenekit.cli.main import app

    root = typer.main.get_command(app)
    for part in re.split(r"&&|;|\s\|\s(?=scenekit)", command):
        words = part.split()
        if not words or words[0] != "scenekit":
            continue
        cmd: Any = root  # typer's own click: groups have .commands
        rest = words[1:]
        while hasattr(cmd, "commands") and rest and not rest[0].startswith(("-", "[")):
            names = rest[0].split("|")
            if len(names) > 1 and all(name in cmd.commands for name in names):
                cmd = cmd.commands[names[0]]  # `materials assign|table`: alternatives
                rest = rest[1:]
                break
            sub = cmd.commands.get(rest[0])
            if sub is None:
                if PLACEHOLDER.match(rest[0]) or rest[0] == "...":
                    break
                return f"no command `{' '.join(words[: len(words) - len(rest) + 1])}`"
            if getattr(sub, "hidden", False):
                return f"`{rest[0]}` is a hidden (deprecated) name"
            cmd, rest = sub, rest[1:]
        known = {o for p in cmd.params for o in (*p.opts, *p.secondary_opts)}
        for word in rest:
            for opt in re.findall(r"(?:^|[\[|])(--?[A-Za-z][\w-]*)", word):
                if opt not in known:
                    return f"`{cmd.name}` has no option {opt}"
    return None
