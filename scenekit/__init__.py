"""scenekit: scans of real buildings to validated, material-annotated Sionna RT digital twins.

The Python API mirrors the CLI; heavy libraries load only when a function needs them::

    import scenekit
    twin = scenekit.run("samples/sim_office_bundle", "samples/pipeline.toml", "out/demo")
    result = scenekit.simulate("scenes/office", "sim.toml", "runs/office")
    data = scenekit.dataset.open("runs/office")
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from scenekit import dataset
from scenekit._version import __version__

if TYPE_CHECKING:
    from scenekit.pipeline import PipelineResult
    from scenekit.rt.simulate import SimulationResult

__all__ = ["__version__", "dataset", "run", "simulate"]


def simulate(scene: Any, config: Any, out: Any, **kwargs: Any) -> SimulationResult:
    """Run ``scenekit simulate`` from Python (see :func:`scenekit.rt.simulate.simulate`)."""
    from scenekit.rt.simulate import simulate as _simulate

    return _simulate(scene, config, out, **kwargs)


def run(bundle: Any, config: Any, out: Any, **kwargs: Any) -> PipelineResult:
    """Scan bundle -> twin -> dataset -> fidelity report (see :func:`scenekit.pipeline.run`)."""
    from scenekit.pipeline import run as _run

    return _run(bundle, config, out, **kwargs)
