"""Runtime helpers of the commands: phase notes, TOML files, disk and memory checks, the
sweeps' chunk folders and MuJoCo's import notices.

Standard library only at import time (building the parser imports no JAX); every failure
is a ``ValueError`` with a one-line message that names the flag or the file, which
:func:`ojax.cli.main.main` prints as ``ojax <command>: error: <message>`` (exit 2).
"""

from __future__ import annotations

import contextlib
import importlib
import json
import os
import shutil
import sys
from pathlib import Path

#: The chunk store's manifest file name (:class:`ojax.sweep.ChunkStore`).
MANIFEST = "manifest.json"


def note(prog: str, message: str) -> None:
    """One line ``<prog>: <message>`` on stderr: what a command is doing now."""
    print(f"{prog}: {message}", file=sys.stderr, flush=True)


def read_toml(path, flag: str = "--config") -> dict:
    """The TOML file ``path`` as a dict; a one-line ValueError naming ``flag`` and the file."""
    import tomllib

    try:
        text = Path(path).read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise ValueError(f"{flag} {path}: not a UTF-8 text file") from None
    except OSError as e:
        raise ValueError(f"{flag} {path}: {e.strerror or e}") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ValueError(f"{flag} {path}: not valid TOML ({e})") from None


def given_flags(args, keys) -> dict:
    """The flags among ``keys`` given on the command line (their parser default is SUPPRESS)."""
    return {k: getattr(args, k) for k in keys if hasattr(args, k)}


def merge_config(schema: dict, path, given: dict) -> dict:
    """A sweep configuration: the schema's defaults, overlaid by the file, then by the flags.

    Arguments:
        schema: the file's schema (:func:`ojax.validate_config`).
        path: the ``--config`` TOML file, or None.
        given: ``{key: value}`` of the flags given on the command line.

    Returns:
        The validated configuration: a flag given always wins over the file, and the
        file over the defaults.

    Raises:
        ValueError: a bad file (naming ``--config`` and the file) or a bad flag value
            (naming the flag).
    """
    from ojax.sweep.config import validate_config

    raw = read_toml(path) if path else {}
    try:
        cfg = validate_config(raw, schema)
    except ValueError as e:
        raise ValueError(f"--config {path}: {e}") from None
    for key, value in given.items():
        try:
            cfg[key] = validate_config({key: value}, schema)[key]
        except ValueError as e:
            raise ValueError(f"--{key.replace('_', '-')}: {e}") from None
    return cfg


def _existing(path: Path) -> Path:
    path = Path(path).expanduser().absolute()
    while not path.exists() and path != path.parent:
        path = path.parent
    return path


def _size(n: float) -> str:
    for unit in ("B", "kB", "MB", "GB", "TB"):
        if n < 1000 or unit == "TB":
            return f"{n:.3g} {unit}"
        n /= 1000
    return f"{n:.3g} TB"  # pragma: no cover


def check_free_space(out, n_bytes: int, what: str) -> None:
    """ValueError naming ``what`` unless ``n_bytes`` fit the free space of ``out``'s disk."""
    free = shutil.disk_usage(_existing(Path(out))).free
    if n_bytes > free:
        raise ValueError(
            f"{what}: its results need about {_size(n_bytes)} on disk, {_size(free)} free "
            f"under {out}; sweep fewer designs or choose another --out"
        )


def available_memory() -> int | None:
    """Host memory available to a new allocation (bytes; ``MemAvailable``), or None."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, AttributeError):
        return None


def check_memory(n_bytes: int, what: str) -> None:
    """ValueError naming ``what`` unless ``n_bytes`` fit the available host memory."""
    free = available_memory()
    if free is not None and n_bytes > free:
        raise ValueError(
            f"{what}: the sweep holds about {_size(n_bytes)} of results in host memory, "
            f"{_size(free)} available; sweep fewer designs"
        )


def check_store(folder, overwrite: bool) -> None:
    """Before any work: the chunk folder ``folder`` is a folder with a readable manifest.

    With ``overwrite`` the manifest is not read (the store deletes it).
    """
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise ValueError(f"{folder} exists and is not a folder (the sweep's chunks go there)")
    man = folder / MANIFEST
    if overwrite or not man.is_file():
        return
    try:
        json.loads(man.read_text(encoding="utf-8"))
    except (ValueError, OSError) as e:
        raise ValueError(
            f"{man} is not a readable sweep manifest ({e}); delete it or pass --overwrite "
            "to start afresh"
        ) from None


def quiet_import(name: str) -> None:
    """Import the module ``name`` with whatever it prints on stdout sent to stderr.

    Nothing happens when it is imported already or not installed.
    """
    if name in sys.modules:
        return
    with contextlib.redirect_stdout(sys.stderr):
        try:
            importlib.import_module(name)
        except ImportError:
            pass


def quiet_mjx() -> None:
    """Import ``mujoco.mjx`` with its notices about optional backends sent to stderr.

    MuJoCo MJX prints ``Failed to import warp`` (and ``mujoco_warp``) on stdout when the
    optional Warp backend is absent; the console script's stdout carries results only.
    """
    quiet_import("mujoco.mjx")
