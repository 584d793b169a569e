"""Transmitter placements in a room with a table: sampled on floor and ceiling with a seed,
grids without the points inside the table, all checked by simulate's own device test."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from scenekit.errors import ConfigError
from scenekit.rt.config import parse_config
from scenekit.sweep.placements import Placement
from scenekit.sweep.spec import GridPlacement, SampledPlacement, SceneDir
from scenekit.sweep.tasks import SceneTask

from .support import room_scene_dir

CONFIG = parse_config(
    {
        "frequency_hz": 3.5e9,
        "transmitters": [{"name": "ap", "position_m": [5, 4, 2.5]}],
        "receivers": [{"kind": "points", "positions_m": [[8, 6, 1.5]]}],
    }
)
FLOOR = SampledPlacement(kind="sampled", name="floor", surface="floor", count=40, offset_m=0.5)
CEILING = SampledPlacement(kind="sampled", name="ceil", surface="ceiling", count=5, offset_m=0.3)
OVER_TABLE = GridPlacement(
    kind="grid", name="grid", center_m=(2.5, 2.0, 0.5), size_m=(4.0, 0.0), spacing_m=(1.0, 1.0)
)


@pytest.fixture(scope="module")
def room(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return room_scene_dir(tmp_path_factory.mktemp("room") / "scene")


def _place(room: Path, placements: tuple[object, ...], seed: int = 0) -> dict[str, list[Placement]]:
    task = SceneTask(
        SceneDir(name="room", path=room), placements, seed, room.parent, CONFIG, 2**29, 1
    )
    return task.run()["placements"]  # type: ignore[no-any-return]


def test_sampled_positions_are_reproducible_and_outside_the_table(room: Path) -> None:
    got = _place(room, (FLOOR, CEILING))
    floor = np.array([p.position_m for p in got["floor"]])
    assert len(floor) == 40 and [p.name for p in got["floor"]][:2] == ["floor-000", "floor-001"]
    assert np.allclose(floor[:, 2], 0.5)
    assert (floor[:, 0] >= 0).all() and (floor[:, 0] <= 10).all()
    assert (floor[:, 1] >= 0).all() and (floor[:, 1] <= 8).all()
    on_table = (floor[:, 0] > 1) & (floor[:, 0] < 4) & (floor[:, 1] > 1) & (floor[:, 1] < 3)
    assert not on_table.any()  # 7.5 % of the floor: about 3 of 40 draws were rejected
    assert np.allclose([p.position_m[2] for p in got["ceil"]], 2.7)
    again = _place(room, (CEILING, FLOOR))  # entry order does not change the draws
    assert again["floor"] == got["floor"] and again["ceil"] == got["ceil"]
    other = _place(room, (FLOOR,), seed=1)
    assert other["floor"] != got["floor"]


def test_a_grid_drops_points_inside_geometry(room: Path) -> None:
    got = _place(room, (OVER_TABLE,))["grid"]
    assert [p.dropped for p in got] == [
        "",
        "inside geometry",
        "inside geometry",
        "inside geometry",
        "",
    ]
    assert [p.name for p in got] == [f"grid-{i:03d}" for i in range(5)]


def test_no_such_surface_or_object(room: Path) -> None:
    ground = SampledPlacement(kind="sampled", name="g", surface="ground", count=1)
    with pytest.raises(ConfigError, match="has no ground"):
        _place(room, (ground,))
    named = SampledPlacement(kind="sampled", name="t", surface="floor", count=1, objects=["flor"])
    with pytest.raises(ConfigError, match='no object "flor"'):
        _place(room, (named,))
