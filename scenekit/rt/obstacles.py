"""Obstacles in the Sionna scene: static boxes and boxes moving during the trajectory.

SMART-style orchestration: every obstacle is an axis-aligned box (centre, l/w/h, an ITU
material) added to the loaded Sionna scene as a closed mesh. Dynamic boxes are moved to their
position at each sample's time before channels, images and LiDAR are computed, and carry
their velocity [m/s] so Sionna's ``paths.doppler`` includes them. The per-run metadata
(``scenario.json``) records the obstacles, the transmitters, the first and last receiver
positions and the number of samples.
"""

from __future__ import annotations

import json
import math
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from scenekit.atomic import write_text_atomic
from scenekit.errors import ConfigError, MaterialError
from scenekit.materials.itu import DEFAULT_FREQUENCY_HZ, load_itu_table
from scenekit.rt.backend import import_mitsuba, import_sionna_rt
from scenekit.rt.config import SimulationConfig
from scenekit.scene.mesh_io import write_ply
from scenekit.sensors.config import (
    BoxObstacle,
    DynamicObstacle,
    ObstaclesConfig,
    trajectory_end_time_s,
)

__all__ = [
    "SCENARIO_JSON",
    "ObstacleState",
    "Obstacles",
    "box_mesh",
    "check_obstacles",
    "obstacle_states",
    "run_end_time_s",
    "scenario_metadata",
    "write_scenario_json",
]

SCENARIO_JSON = "scenario.json"
F64 = npt.NDArray[np.float64]


@dataclass(frozen=True)
class ObstacleState:
    """An obstacle at one instant: centre [m], size (l, w, h) [m], velocity [m/s]."""

    name: str
    center: F64
    size: F64
    velocity: F64
    material: str
    dynamic: bool


def box_mesh(size: Sequence[float] | F64) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.int64]]:
    """A closed box centred on the origin with outward triangles: (vertices [8, 3] m, faces)."""
    hx, hy, hz = (float(s) / 2 for s in size)
    v = np.array(
        [[-hx, -hy, -hz], [hx, -hy, -hz], [hx, hy, -hz], [-hx, hy, -hz],
         [-hx, -hy, hz], [hx, -hy, hz], [hx, hy, hz], [-hx, hy, hz]],
        dtype=np.float32,
    )  # fmt: skip
    f = np.array(
        [[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4],
         [1, 2, 6], [1, 6, 5], [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7]],
        dtype=np.int64,
    )  # fmt: skip
    return v, f


def run_end_time_s(cfg: SimulationConfig) -> float:
    """End time [s] of the run's trajectories (see :func:`trajectory_end_time_s`)."""
    return trajectory_end_time_s(cfg.receivers)


def _motion(o: DynamicObstacle, t_end_default: float) -> tuple[float, float]:
    t1 = o.end_time_s if o.end_time_s is not None else t_end_default
    if t1 <= o.start_time_s:
        raise ConfigError(
            f'dynamic obstacle "{o.name}": no time span to move in (end {t1:g} s <= start '
            f"{o.start_time_s:g} s)",
            hint="give end_time_s, or a trajectory with speed_m_per_s > 0",
        )
    return o.start_time_s, t1


def obstacle_states(obs: ObstaclesConfig, t_s: float, t_end_default: float) -> list[ObstacleState]:
    """Every obstacle at time ``t_s`` [s], static ones first.

    A dynamic box moves at constant velocity from ``start_m`` to ``end_m`` between its start
    and end times (``t_end_default`` [s] when ``end_time_s`` is unset) and stands still
    (velocity 0) outside that span.
    """
    out = [
        ObstacleState(
            b.name, np.array(b.center_m), np.array(b.size_m), np.zeros(3), b.material, False
        )
        for b in obs.static
    ]
    for d in obs.dynamic:
        t0, t1 = _motion(d, t_end_default)
        p0, p1 = np.array(d.start_m), np.array(d.end_m)
        frac = min(max((t_s - t0) / (t1 - t0), 0.0), 1.0)
        moving = t0 <= t_s < t1
        vel = (p1 - p0) / (t1 - t0) if moving else np.zeros(3)
        out.append(
            ObstacleState(d.name, p0 + frac * (p1 - p0), np.array(d.size_m), vel, d.material, True)
        )
    return out


def check_obstacles(
    cfg: SimulationConfig, obs: ObstaclesConfig, scene_names: Sequence[str]
) -> None:
    """One-line errors for unknown/undefined materials, name clashes and motion without time."""
    table = load_itu_table()
    taken = set(scene_names)
    every: list[BoxObstacle | DynamicObstacle] = [*obs.static, *obs.dynamic]
    for o in every:
        if o.name in taken:
            raise ConfigError(f'obstacle "{o.name}": the scene already has an object of that name')
        try:
            mat = table.get(o.material)
        except MaterialError as exc:
            raise ConfigError(f'obstacle "{o.name}": {exc.message}', hint=exc.hint) from None
        for f_hz in (cfg.frequency_hz, DEFAULT_FREQUENCY_HZ):
            if not mat.is_defined_at(f_hz):
                raise ConfigError(
                    f'obstacle "{o.name}": ITU material "{o.material}" is undefined at '
                    f"{f_hz / 1e9:g} GHz (valid {mat.describe_bands()})"
                )
    end = run_end_time_s(cfg)
    for d in obs.dynamic:
        _motion(d, end)


class Obstacles:
    """The obstacles of a run, added to a loaded Sionna scene; :meth:`place` moves them.

    Adding rebuilds the Mitsuba scene once (``scene.edit``); moving only translates the
    vertices of the dynamic boxes and sets their velocity.
    """

    def __init__(self, scene: Any, cfg: SimulationConfig, obs: ObstaclesConfig) -> None:
        rt = import_sionna_rt()
        check_obstacles(cfg, obs, list(scene.objects))
        self.config = obs
        self.t_end_s = run_end_time_s(cfg)
        self.moving = bool(obs.dynamic)
        self._objects: dict[str, Any] = {}
        states = obstacle_states(obs, 0.0, self.t_end_s)
        specs: dict[str, BoxObstacle | DynamicObstacle] = {o.name: o for o in obs.static}
        specs.update({o.name: o for o in obs.dynamic})
        with tempfile.TemporaryDirectory(prefix="scenekit-obstacles-") as tmp:
            objs = []
            for s in states:
                v, f = box_mesh(s.size)
                ply = Path(tmp) / f"{s.name}.ply"
                write_ply(ply, v + s.center.astype(np.float32), f)
                spec = specs[s.name]
                mat = rt.ITURadioMaterial(f"obstacle-{s.name}", s.material, float(spec.thickness_m))
                obj = rt.SceneObject(fname=str(ply), name=s.name, radio_material=mat)
                objs.append(obj)
                self._objects[s.name] = obj
            scene.edit(add=objs)
        self.place(0.0)

    @property
    def names(self) -> list[str]:
        """Obstacle names, static first (the order of :func:`obstacle_states`)."""
        return list(self._objects)

    def states(self, t_s: float) -> list[ObstacleState]:
        """Obstacles at time ``t_s`` [s]."""
        return obstacle_states(self.config, t_s, self.t_end_s)

    def place(self, t_s: float) -> list[ObstacleState]:
        """Move the dynamic boxes to time ``t_s`` [s] and set their velocities [m/s]."""
        mi = import_mitsuba()
        states = self.states(t_s)
        for s in states:
            if not s.dynamic:
                continue
            obj = self._objects[s.name]
            obj.position = mi.Point3f(*(float(x) for x in s.center))
            obj.velocity = mi.Vector3f(*(float(x) for x in s.velocity))
        return states


def _state_json(s: ObstacleState) -> dict[str, Any]:
    return {
        "name": s.name,
        "center_m": [round(float(x), 6) for x in s.center],
        "size_m": [float(x) for x in s.size],
        "velocity_m_per_s": [round(float(x), 6) for x in s.velocity],
        "material": s.material,
    }


def scenario_metadata(
    cfg: SimulationConfig,
    obs: ObstaclesConfig | None,
    rx_positions: F64,
    rx_times: F64,
) -> dict[str, Any]:
    """SMART's per-run record: obstacles, transmitters, first/last receiver, sample count."""
    end = run_end_time_s(cfg)
    t_last = float(rx_times[-1]) if len(rx_times) else 0.0
    meta: dict[str, Any] = {
        "scenario": obs.scenario if obs is not None else "",
        "transmitters": [
            {"name": t.name, "position_m": list(t.position_m), "power_dbm": t.power_dbm}
            for t in cfg.transmitters
        ],
        "rx_first_m": [float(x) for x in rx_positions[0]] if len(rx_positions) else None,
        "rx_last_m": [float(x) for x in rx_positions[-1]] if len(rx_positions) else None,
        "num_samples": len(rx_positions),
        "duration_s": end,
        "static_obstacles": [],
        "dynamic_obstacles": [],
    }
    if obs is not None:
        meta["static_obstacles"] = [b.model_dump(mode="json") for b in obs.static]
        for d in obs.dynamic:
            t0, t1 = _motion(d, end)
            first = obstacle_states(ObstaclesConfig(dynamic=[d]), 0.0, end)[0]
            last = obstacle_states(ObstaclesConfig(dynamic=[d]), t_last, end)[0]
            meta["dynamic_obstacles"].append(
                {
                    **d.model_dump(mode="json"),
                    "start_time_s": t0,
                    "end_time_s": t1,
                    "speed_m_per_s": float(
                        np.linalg.norm(np.subtract(d.end_m, d.start_m)) / (t1 - t0)
                    ),
                    "at_first_sample": _state_json(first),
                    "at_last_sample": _state_json(last),
                }
            )
    return meta


def write_scenario_json(
    out: Path, cfg: SimulationConfig, obs: ObstaclesConfig | None, rx_positions: F64, rx_times: F64
) -> Path:
    """Write ``scenario.json`` atomically into the run dir; returns its path."""
    dest = Path(out) / SCENARIO_JSON
    meta = scenario_metadata(cfg, obs, rx_positions, rx_times)
    text = json.dumps(meta, indent=2, sort_keys=True, allow_nan=False)
    write_text_atomic(dest, text + "\n")
    return dest


def doppler_reflection_hz(
    tx: Sequence[float], rx: Sequence[float], plane_x: float, vx: float, wavelength_m: float
) -> float:
    """Doppler [Hz] of the reflection off a plane ``x = plane_x`` moving at ``vx`` [m/s].

    Image method: the path length is ``|rx - tx'|`` with ``tx'`` the mirror image of ``tx``;
    ``f_D = -dL/dt / lambda = 2 vx u_x / lambda`` with ``u = (rx - tx') / |rx - tx'|``.
    """
    img = np.array(tx, dtype=np.float64)
    img[0] = 2 * plane_x - img[0]
    u = np.asarray(rx, dtype=np.float64) - img
    return float(2 * vx * u[0] / np.linalg.norm(u) / wavelength_m) if math.isfinite(vx) else 0.0
