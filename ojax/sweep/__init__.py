"""Batched design sweeps: the chunked, sharded runner, the chunk store and configurations.

Why a room of its own: every model's sweep (crawl designs, arm designs) runs through the
same driver (jit + vmap per chunk, split over the devices of a mesh), resumes from the same
chunk store, and reads the same TOML configurations. :mod:`ojax.sweep.store` holds the one
atomic writer of the project. Nothing here knows about the robot.
"""

from ojax.sweep.config import Param, load_config, validate_config
from ojax.sweep.runner import (
    SweepResult,
    make_mesh,
    pareto_mask,
    run_sweep,
    uniform_batch,
)
from ojax.sweep.store import (
    ChunkStore,
    ChunkWarning,
    atomic_write,
    config_hash,
    remove_stale_temps,
    save_json_atomic,
    save_npz_atomic,
    save_text_atomic,
)

__all__ = [
    "ChunkStore",
    "ChunkWarning",
    "atomic_write",
    "Param",
    "SweepResult",
    "config_hash",
    "load_config",
    "make_mesh",
    "pareto_mask",
    "remove_stale_temps",
    "run_sweep",
    "save_json_atomic",
    "save_npz_atomic",
    "save_text_atomic",
    "uniform_batch",
    "validate_config",
]
