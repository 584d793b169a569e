"""scenekit: scans of real buildings to validated, material-annotated Sionna RT digital twins.

The Python API mirrors the CLI, one function per use case; heavy libraries (Sionna, Open3D)
load only when a function needs them::

    import scenekit
    twin = scenekit.run("samples/sim_office_bundle", "samples/pipeline.toml", "out/demo")
    scene = scenekit.reconstruct(Path("bundle"), Path("scenes/lab"))
    scenekit.convert_scene(Path("export.xml"), Path("scenes/site"))
    scenekit.assign("scenes/site", "scenes/site", frequency_hz=28e9, force=True)
    results = scenekit.lint_scenes("scenes/site", frequency_hz=28e9)
    result = scenekit.simulate("scenes/office", "sim.toml", "runs/office")
    sweep = scenekit.sweep("sweep.toml", "runs/sweep", executor="local", jobs=2)
    data = scenekit.dataset.open("runs/office")

``scenekit.lint`` and ``scenekit.convert`` are the packages behind those two commands, hence
``lint_scenes`` and ``convert_scene`` for their functions. Reference: docs/api.md.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from scenekit import dataset
from scenekit._version import __version__

if TYPE_CHECKING:
    from scenekit.api import assign as assign
    from scenekit.api import lint_scenes as lint_scenes
    from scenekit.convert import convert_xml as convert_scene
    from scenekit.pipeline.run import run as run  # the module: mypy confuses it with .run
    from scenekit.rt.simulate import simulate as simulate
    from scenekit.scan.reconstruct import reconstruct as reconstruct
    from scenekit.sweep import sweep as sweep

__all__ = [
    "__version__",
    "assign",
    "convert_scene",
    "dataset",
    "lint_scenes",
    "reconstruct",
    "run",
    "simulate",
    "sweep",
]

_LAZY = {
    "run": ("scenekit.pipeline", "run"),
    "simulate": ("scenekit.rt.simulate", "simulate"),
    "reconstruct": ("scenekit.scan.reconstruct", "reconstruct"),
    "convert_scene": ("scenekit.convert", "convert_xml"),
    "assign": ("scenekit.api", "assign"),
    "lint_scenes": ("scenekit.api", "lint_scenes"),
}


def __getattr__(name: str) -> Any:
    """The use-case functions, imported on first use (``import scenekit`` stays light)."""
    if name == "sweep":  # the package is callable: scenekit.sweep(...) and scenekit.sweep.spec
        import importlib

        package = importlib.import_module("scenekit.sweep")
        globals()[name] = package
        return package
    if name in _LAZY:
        import importlib

        module, attr = _LAZY[name]
        value = getattr(importlib.import_module(module), attr)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'scenekit' has no attribute {name!r}")
