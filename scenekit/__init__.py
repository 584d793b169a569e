"""scenekit: scans of real buildings to validated, material-annotated Sionna RT digital twins.

The Python API mirrors the CLI; heavy libraries load only when a function needs them::

    import scenekit
    result = scenekit.simulate("scenes/office", "sim.toml", "runs/office")
    data = scenekit.dataset.open("runs/office")
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from scenekit import dataset

if TYPE_CHECKING:
    from scenekit.rt.simulate import SimulationResult

__version__ = "0.1.0"

__all__ = ["__version__", "dataset", "simulate"]


def simulate(scene: Any, config: Any, out: Any, **kwargs: Any) -> SimulationResult:
    """Run ``scenekit simulate`` from Python (see :func:`scenekit.rt.simulate.simulate`)."""
    from scenekit.rt.simulate import simulate as _simulate

    return _simulate(scene, config, out, **kwargs)
