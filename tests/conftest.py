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

# The longest files first (pytest-xdist hands out whole files in collection order with
# ``--dist loadfile``): ``ojax reproduce --quick`` alone takes minutes, so it starts at once
# beside the rest instead of last.
_FIRST = (
    "tests/cli/test_reproduce.py",
    "tests/test_readme.py",
    "tests/mjx/",
    "tests/swim/test_arm_sweep.py",
    "tests/swim/test_trajopt.py",
    "tests/search/",
)


def pytest_collection_modifyitems(items):
    def rank(item):
        path = item.nodeid.split("::", 1)[0]
        return next((k for k, p in enumerate(_FIRST) if path.startswith(p)), len(_FIRST))

    items.sort(key=rank)
