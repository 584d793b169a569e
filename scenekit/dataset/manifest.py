"""The CSV manifest: one row per transmitter-receiver(-time) sample, written last and atomically."""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from scenekit.atomic import write_text_atomic
from scenekit.dataset.layout import MANIFEST

__all__ = ["MANIFEST", "MANIFEST_COLUMNS", "SCHEMA_VERSION", "read_manifest", "write_manifest"]

SCHEMA_VERSION = 1

MANIFEST_COLUMNS: tuple[str, ...] = (
    "schema_version",
    "sample_id",
    "shard",
    "shard_rx",
    "tx_index",
    "tx_name",
    "rx_index",
    "rx_set",
    "time_s",
    "tx_x_m",
    "tx_y_m",
    "tx_z_m",
    "rx_x_m",
    "rx_y_m",
    "rx_z_m",
    "frequency_hz",
    "los",
    "n_paths",
    "path_gain_db",
    "rx_power_dbm",
    "rms_delay_spread_ns",
    "k_factor_db",
    "best_beam",
    "top_k_beams",
    "best_beam_gain_db",
    "shard_sha256",
    "shard_bytes",
)
"""Column order (stable). ``shard`` is a relative POSIX path; ``top_k_beams`` is ``;``-separated."""


def _cell(value: Any) -> str:
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(round(value, 9)) if abs(value) < 1e15 else repr(value)
    return str(value)


def write_manifest(
    path: Path, rows: Sequence[Mapping[str, Any]], extra_columns: Sequence[str] = ()
) -> None:
    """Write ``rows`` (dicts keyed by :data:`MANIFEST_COLUMNS`) atomically as UTF-8 CSV.

    ``extra_columns`` (sensor columns, docs/sensors.md) follow the standard ones.
    """
    columns = (*MANIFEST_COLUMNS, *extra_columns)
    buf = io.StringIO(newline="")
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(columns)
    for row in rows:
        writer.writerow([_cell(row.get(col, "")) for col in columns])
    write_text_atomic(path, buf.getvalue())


_INTS = {
    "schema_version",
    "sample_id",
    "shard_rx",
    "tx_index",
    "rx_index",
    "n_paths",
    "best_beam",
    "shard_bytes",
}
_STRS = {"shard", "tx_name", "rx_set", "top_k_beams", "shard_sha256"}
_SENSOR_INTS = {"sensor_row", "lidar_points"}  # sensor columns (docs/sensors.md)


def read_manifest(path: Path) -> list[dict[str, Any]]:
    """Rows with numbers parsed (``los`` as bool, ``best_beam`` -1 when no codebook)."""
    out: list[dict[str, Any]] = []
    with open(path, newline="", encoding="utf-8") as fh:
        for raw in csv.DictReader(fh):
            row: dict[str, Any] = {}
            for key, value in raw.items():
                if key in _STRS or key.startswith("camera_"):
                    row[key] = value
                elif key == "los":
                    row[key] = value == "1"
                elif key in _INTS or key in _SENSOR_INTS:
                    row[key] = int(value)
                else:
                    row[key] = float(value)
            out.append(row)
    return out
