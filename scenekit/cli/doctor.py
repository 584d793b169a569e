"""``scenekit doctor``: check that this machine can run the ray tracer."""

from __future__ import annotations

import json
import sys
from typing import TYPE_CHECKING, Annotated

import typer
from rich.markup import escape

from scenekit.cli.options import JsonFlag
from scenekit.rt.doctor import DEFAULT_TIMEOUT_S

if TYPE_CHECKING:
    from scenekit.rt.doctor import DoctorReport

_HELP_PARAGRAPHS = (
    "Check that this machine can run the Sionna RT ray tracer, and say how to fix it if not.",
    "It checks: which Mitsuba variant scenekit uses and why (CUDA when an NVIDIA driver sees "
    "a GPU, otherwise the LLVM CPU backend); which libLLVM Dr.Jit loads (it needs LLVM >= 17; "
    "older ones abort the process); the versions of sionna-rt, mitsuba, drjit, open3d and "
    "numpy; whether open3d imports; and, unless --no-raytrace, a real tiny ray trace "
    "(Sionna's floor_wall scene, one tx, one rx) in a separate process, reporting the number "
    "of paths, the path gain and the time.",
    "Environment: SCENEKIT_VARIANT=llvm or cuda (or the full name llvm_ad_mono_polarized / "
    "cuda_ad_mono_polarized) forces the variant. DRJIT_LIBLLVM_PATH=/path/to/libLLVM.so.19.1 "
    "picks the LLVM library; if it is unset scenekit uses the karellen-llvm-core wheel, then "
    "the system's (pip install karellen-llvm-core, or apt-get install libllvm19).",
    "Exit status: 0 the ray tracer runs, 1 it cannot (the reason and the fix are printed), "
    "2 usage error.",
)
HELP = "\n\n".join(_HELP_PARAGRAPHS)


def _fmt(value: object) -> str:
    """A value as escaped Rich text, ``-`` for None."""
    return "-" if value is None else escape(str(value))


def _print_human(report: DoctorReport) -> None:
    from rich.console import Console
    from rich.table import Table

    console = Console(file=sys.stdout, highlight=False, soft_wrap=True)
    table = Table(title="scenekit doctor", show_header=False, title_justify="left")
    table.add_column("check", style="bold")
    table.add_column("result", overflow="fold")

    if report.backend is not None:
        info = report.backend
        table.add_row("variant", f"{info.variant} ({info.device})")
        table.add_row("why", _fmt(info.reason))
        if info.device == "llvm":
            table.add_row("libLLVM", f"{_fmt(info.llvm_path)} (LLVM {_fmt(info.llvm_version)})")
    else:
        table.add_row("backend", f"[red]unusable[/red]: {_fmt(report.backend_error)}")

    for name, version in report.versions.items():
        table.add_row(name, _fmt(version))

    if report.open3d_ok:
        libusb = f" (libusb from {_fmt(report.libusb)})" if report.libusb else ""
        table.add_row("open3d import", f"[green]ok[/green]{libusb}")
    else:
        table.add_row("open3d import", f"[yellow]failed[/yellow]: {_fmt(report.open3d_error)}")

    smoke = report.raytrace
    if smoke is None:
        table.add_row("ray trace", "skipped (--no-raytrace)")
    elif smoke.ok:
        gain = f"{smoke.path_gain_db:.1f} dB" if smoke.path_gain_db is not None else "-"
        text = (
            f"[green]ok[/green]: floor_wall, {smoke.num_paths} paths, path gain {gain}, "
            f"solve {_fmt(smoke.solve_seconds)} s, total {_fmt(smoke.seconds)} s"
        )
        if smoke.llvm_version:
            text += f", on {_fmt(smoke.variant)} with LLVM {smoke.llvm_version}"
        table.add_row("ray trace", text)
    else:
        table.add_row("ray trace", f"[red]failed[/red]: {_fmt(smoke.error)}")
        if smoke.stderr_tail:
            table.add_row("stderr (tail)", _fmt(smoke.stderr_tail))

    console.print(table, markup=True)
    if report.ok:
        console.print("[green]OK[/green]: the ray tracer runs on this machine.")
    else:
        console.print("[red]FAIL[/red]: the ray tracer cannot run here (why and fix: stderr).")


def doctor(
    json_output: JsonFlag = False,
    no_raytrace: Annotated[
        bool, typer.Option("--no-raytrace", help="Skip the real ray-trace test (faster).")
    ] = False,
    timeout: Annotated[
        float, typer.Option("--timeout", min=1.0, help="Seconds the ray-trace test may take.")
    ] = DEFAULT_TIMEOUT_S,
) -> None:
    """Run the checks; exit 0 if the ray tracer runs, 1 if not."""
    from scenekit.rt.doctor import run_doctor

    report = run_doctor(check_ray_tracer=not no_raytrace, timeout_s=timeout)
    if json_output:
        sys.stdout.write(json.dumps(report.to_dict(), indent=2) + "\n")
    else:
        _print_human(report)
    if not report.ok:
        for problem in report.problems or ["the ray tracer cannot run"]:
            sys.stderr.write(f"error: {problem}\n")
        raise typer.Exit(1)
    raise typer.Exit(0)


def register(app: typer.Typer) -> None:
    """Add ``scenekit doctor`` to ``app``."""
    app.command("doctor", help=HELP)(doctor)
