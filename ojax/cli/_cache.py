"""The console script's persistent compilation cache (JAX's, on disk).

Compilation dominates short runs of the commands: every ``ojax`` run compiles its jitted
models afresh unless XLA's executables are kept. The console script (never the library,
which leaves ``jax.config`` to its caller) therefore turns on JAX's persistent cache.

Where it lives, in order of precedence:

1. ``--cache-dir DIR`` on the command line (``--cache-dir off`` disables it);
2. the environment variable ``OJAX_CACHE_DIR`` (``off``, ``0`` or empty: disabled);
3. ``$XDG_CACHE_HOME/ojax/jax``, else ``~/.cache/ojax/jax``.

Entries are keyed by JAX on the computation, its shapes and dtypes, the backend and the
jax/jaxlib versions, so a stale entry is never used for another program; deleting the folder
is always safe.
"""

from __future__ import annotations

import os
from pathlib import Path

#: Values of ``--cache-dir`` / ``OJAX_CACHE_DIR`` that disable the cache.
OFF = ("off", "0", "none", "")
#: Compilations shorter than this (s) are not written (JAX's own default is 1 s).
MIN_COMPILE_S = 0.2


def default_cache_dir() -> Path:
    """``$XDG_CACHE_HOME/ojax/jax``, else ``~/.cache/ojax/jax``."""
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "ojax" / "jax"


def resolve_cache_dir(flag: str | None) -> Path | None:
    """The cache folder that ``flag`` (``--cache-dir``) and the environment select, or None.

    Arguments:
        flag: the ``--cache-dir`` value, or None when the flag was not given.

    Returns:
        The folder, or None when the cache is disabled.
    """
    value = flag if flag is not None else os.environ.get("OJAX_CACHE_DIR")
    if value is None:
        return default_cache_dir()
    if value.strip().lower() in OFF:
        return None
    return Path(value).expanduser()


def enable_compilation_cache(folder: Path | None) -> Path | None:
    """Point JAX's persistent compilation cache at ``folder`` (None: turn it off).

    A folder that cannot be created disables the cache with a one-line notice on stderr
    instead of failing the command.

    Returns:
        The folder in use, or None.
    """
    if folder is not None:
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            import sys

            print(f"ojax: compilation cache disabled ({folder}: {e.strerror})", file=sys.stderr)
            folder = None
    import jax

    # off means off: without a folder JAX would still hash every program for its cache
    jax.config.update("jax_enable_compilation_cache", folder is not None)
    if folder is None:
        return None
    jax.config.update("jax_compilation_cache_dir", str(folder))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", MIN_COMPILE_S)
    return folder
