"""The shard-size model: how much memory one PathSolver call takes, and so how many
receivers go into one shard (one solver call, one HDF5 file).

Measured with Sionna RT 2.2 on the LLVM backend (peak RSS of fresh processes, street
canyon, 1-100 receivers, 1e4-1e6 samples, depth 1-5, 1-2 transmitters; docs/scale.md): the
deterministic candidate generator keeps 36.6-38.4 B per candidate, a candidate being one
(depth, sample, transmitter, receiver), plus about 34 B per (sample, transmitter); a process
with Sionna and a small scene loaded holds 260-440 MiB before the call. The model rounds
these up (40 B, 48 B, 512 MiB) so that it over- rather than under-estimates.

The non-deterministic solver's memory does not grow with the receivers; it gets a fixed
:data:`NON_DETERMINISTIC_SHARD` receivers per shard.

Nothing here imports Sionna, so shards can be planned (and Ray tasks given their memory)
on a machine without the ray tracer; only :func:`use_threads` touches Dr.Jit.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from scenekit.rt.config import SimulationConfig

__all__ = [
    "BASE_BYTES",
    "BYTES_PER_CANDIDATE",
    "BYTES_PER_SAMPLE",
    "MAX_SHARD",
    "NON_DETERMINISTIC_SHARD",
    "auto_budget_bytes",
    "machine_memory_bytes",
    "shard_memory_bytes",
    "shard_size",
    "use_threads",
]

GIB = 2**30

BYTES_PER_CANDIDATE = 40
"""[B] per (depth, sample, transmitter, receiver) of the deterministic solver (measured 36.6-38.4)."""
BYTES_PER_SAMPLE = 48
"""[B] per (sample, transmitter), receiver-independent (measured about 34)."""
BASE_BYTES = 512 * 2**20
"""[B] a worker process with Sionna RT imported and a small scene loaded (measured 260-440 MiB)."""
SCENE_BYTES_PER_MESH_BYTE = 8
"""Loaded scene (Mitsuba shapes + BVH) per byte of mesh file, on top of :data:`BASE_BYTES`."""
MAX_SHARD = 1024
"""Receivers per shard at most: keeps files and resume steps small."""
NON_DETERMINISTIC_SHARD = 256
"""Receivers per shard of the non-deterministic solver (its memory does not grow with them)."""
MAX_CANDIDATES = 2**32 - 1
"""Sionna indexes the candidates of one call with uint32 lanes: a call must stay below this."""
AUTO_FRACTION = 0.25
"""The automatic budget is this share of the machine's memory ..."""
AUTO_MIN_BYTES = GIB // 2
AUTO_MAX_BYTES = 3 * GIB
"""... between 0.5 and 3 GiB (3 GiB keeps 1,000 receivers of the bench under 4 GiB peak)."""


def machine_memory_bytes() -> int:
    """Physical memory [B] this process may use: the cgroup limit when lower than RAM."""
    try:
        total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):  # pragma: no cover - not POSIX
        total = 8 * GIB
    for limit_file in ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes"):
        try:
            text = Path(limit_file).read_text(encoding="ascii").strip()
        except OSError:
            continue
        if text.isdigit() and 0 < int(text) < total:
            total = int(text)
    return int(total)


def auto_budget_bytes(machine_bytes: int | None = None) -> int:
    """The memory one shard may use [B] when ``output.memory_budget_gib`` is unset."""
    mem = machine_memory_bytes() if machine_bytes is None else machine_bytes
    return int(min(AUTO_MAX_BYTES, max(AUTO_MIN_BYTES, AUTO_FRACTION * mem)))


def _per_receiver_bytes(cfg: SimulationConfig) -> int:
    s = cfg.solver
    return BYTES_PER_CANDIDATE * max(s.max_depth, 1) * s.samples_per_src * len(cfg.transmitters)


def shard_memory_bytes(cfg: SimulationConfig, n_receivers: int, mesh_bytes: int = 0) -> int:
    """Peak memory [B] of a worker computing one shard of ``n_receivers``.

    ``mesh_bytes`` is the size of the scene's mesh files [B]. For the non-deterministic
    solver the receiver term is left out (its buffers do not grow with the receivers).
    """
    s = cfg.solver
    base = BASE_BYTES + SCENE_BYTES_PER_MESH_BYTE * mesh_bytes
    per_sample = BYTES_PER_SAMPLE * s.samples_per_src * len(cfg.transmitters)
    per_rx = _per_receiver_bytes(cfg) if s.deterministic else 0
    return int(base + per_sample + per_rx * n_receivers)


def shard_size(cfg: SimulationConfig, budget_bytes: int | None = None, mesh_bytes: int = 0) -> int:
    """Receivers per shard (= per PathSolver call), 1 to :data:`MAX_SHARD`.

    ``output.receivers_per_shard`` wins when set. Otherwise the deterministic solver gets as
    many receivers as :func:`shard_memory_bytes` fits in the budget: ``budget_bytes``, else
    ``output.memory_budget_gib``, else :func:`auto_budget_bytes`. So all receivers go into
    one call whenever that fits.
    """
    if cfg.output.receivers_per_shard is not None:
        return cfg.output.receivers_per_shard
    if not cfg.solver.deterministic:
        return NON_DETERMINISTIC_SHARD
    if budget_bytes is None:
        gib = cfg.output.memory_budget_gib
        budget_bytes = int(gib * GIB) if gib is not None else auto_budget_bytes()
    fixed = shard_memory_bytes(cfg, 0, mesh_bytes)
    per_rx = _per_receiver_bytes(cfg)
    fits = (budget_bytes - fixed) // per_rx
    lanes = MAX_CANDIDATES // (per_rx // BYTES_PER_CANDIDATE)
    return int(min(MAX_SHARD, lanes, max(1, fits)))


def use_threads(n: int) -> None:
    """Let Dr.Jit use ``n`` threads in this process (results do not depend on it)."""
    from scenekit.rt.backend import configure

    configure()
    import drjit as dr

    if dr.thread_count() != n:
        dr.set_thread_count(n)
