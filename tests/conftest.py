"""Test configuration: float64 everywhere (references are float64) and a compile cache."""

import os
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)
# Persistent compilation cache: CI compiles each function once per fresh clone; local
# re-runs reuse it.
_cache = Path(
    os.environ.get("OJAX_JAX_CACHE", Path(__file__).resolve().parent.parent / ".jax_cache")
)
jax.config.update("jax_compilation_cache_dir", str(_cache))
jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.5)
