"""Test configuration: float64 everywhere (references are float64) and a compile cache."""

import os
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)
# Compilation, not execution, dominates the suite's time: its programs are small. XLA's
# optimizing passes change neither results' meaning nor the references' tolerances, so the
# in-process tests compile without most of them (OJAX_TEST_XLA_OPT=1 turns them back on).
# Subprocesses (the console script) compile as a user's run does.
if os.environ.get("OJAX_TEST_XLA_OPT", "0") != "1":
    jax.config.update("jax_disable_most_optimizations", True)
# Persistent compilation cache: CI compiles each function once per fresh clone; local
# re-runs reuse it.
_cache = Path(
    os.environ.get("OJAX_JAX_CACHE", Path(__file__).resolve().parent.parent / ".jax_cache")
)
jax.config.update("jax_compilation_cache_dir", str(_cache))
jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.2)
# the console script's own cache (``ojax --cache-dir``): every ``ojax`` subprocess of the suite
# shares one folder, so a command that several tests run compiles once per clone
os.environ.setdefault("OJAX_CACHE_DIR", str(_cache / "cli"))
