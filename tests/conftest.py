"""Test configuration: float64 everywhere (references are float64) and a compile cache."""

import os
from pathlib import Path

# Compilation, not execution, dominates the suite's time: its programs are small. XLA's
# optimizing passes and its CPU fusion emitters (the MLIR code generator; the classic
# LLVM IR emitter compiles about twice as fast) change neither results' meaning nor the
# references' tolerances, so the tests compile without them, and each program's machine code
# is generated in one piece (XLA splits it for parallel code generation by default, which two
# test processes on two cores do not use: about 6 % of the suite's time). The console-script
# subprocesses inherit XLA_FLAGS (tests/cli/console.py). OJAX_TEST_XLA_OPT=1 compiles as a
# user's run does.
_FAST_COMPILE = os.environ.get("OJAX_TEST_XLA_OPT", "0") != "1"
if _FAST_COMPILE:  # before JAX's backend starts: XLA reads its flags once
    os.environ["XLA_FLAGS"] = (
        os.environ.get("XLA_FLAGS", "")
        + " --xla_cpu_use_fusion_emitters=false --xla_cpu_parallel_codegen_split_count=1"
    ).strip()

import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)
if _FAST_COMPILE:
    jax.config.update("jax_disable_most_optimizations", True)
# Persistent compilation cache of the in-process tests (OJAX_JAX_CACHE, default .jax_cache):
# a warm one (a re-run of a checkout) skips XLA's backend compilation; a cold one only costs
# (each program serialized, hashed and written, about 8 % of the suite's time, while the
# tests of a fresh clone share almost no program between processes), so OJAX_JAX_CACHE=off,
# as .ci/run sets it on its fresh clone, leaves it off.
_root = Path(__file__).resolve().parent.parent / ".jax_cache"
_cache = os.environ.get("OJAX_JAX_CACHE", str(_root))
if _cache.strip().lower() != "off":
    jax.config.update("jax_compilation_cache_dir", _cache)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.2)
else:  # without a folder JAX still hashes every program for its cache: about 3 % of a compile
    jax.config.update("jax_enable_compilation_cache", False)
# the console script's own cache (``ojax --cache-dir``): every ``ojax`` subprocess of the suite
# shares one folder, so a command that several tests run (a sweep killed and resumed, two
# racing writers) compiles once per clone
os.environ.setdefault("OJAX_CACHE_DIR", str(_root / "cli"))

_TESTS = Path(__file__).resolve().parent
#: The test files that take longest (each 40-170 s of one core), scheduled first: under
#: ``--dist loadfile`` a long file that starts last leaves the other process idle to the end
#: (longest processing time first). The others keep their collection order after them.
SLOW_FIRST = (
    "cli/test_reproduce.py",
    "swim/test_arm_sweep.py",
    "mjx/test_mjx.py",
    "test_readme.py",
    "swim/test_trajopt.py",
    "swim/test_gait.py",
    "swim/test_selfprop_mjx.py",
)


def pytest_configure(config):
    # pytest-xdist would reorder the files by their number of tests, which puts the single
    # long end-to-end test last; keep the order below instead
    if hasattr(config.option, "loadscopereorder"):
        config.option.loadscopereorder = False


def pytest_collection_modifyitems(config, items):
    rank = {name: i for i, name in enumerate(SLOW_FIRST)}

    def key(item):
        try:
            rel = Path(str(item.fspath)).resolve().relative_to(_TESTS).as_posix()
        except ValueError:
            return len(rank)
        return rank.get(rel, len(rank))

    items.sort(key=key)  # stable: the rest keep pytest's order
