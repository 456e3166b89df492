"""Resumable, crash-safe storage of a sweep's chunks.

A :class:`ChunkStore` is a folder keyed by the sweep's configuration: a manifest with the
configuration and its hash, and one ``chunk_XXXXXX.npz`` per finished chunk. Every file is
written to a temporary name, flushed to disk and then renamed (``os.replace`` is atomic on
POSIX), so a sweep that is interrupted (Ctrl-C, SIGKILL, power loss) leaves either a whole
chunk file or none: temporary files are never read, and a chunk that fails to load is
recomputed. Re-running the same configuration skips the finished chunks; a different
configuration in the same folder is refused, so results from two configurations never mix.

This module is also the one atomic writer of ojax: :func:`atomic_write` and its wrappers
:func:`save_npz_atomic`, :func:`save_json_atomic` and :func:`save_text_atomic` (figures:
:func:`ojax.viz.common.save_figure`).
"""

from __future__ import annotations

import hashlib
import json
import os
import secrets
import zipfile
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import IO

import numpy as np

_MANIFEST = "manifest.json"


def config_hash(config: dict) -> str:
    """A stable short hash of a JSON-able configuration (sorted keys)."""
    blob = json.dumps(config, sort_keys=True, default=str).encode()
    return hashlib.sha256(blob).hexdigest()[:16]


#: Permissions of every written file before the umask (as ``open(path, "w")`` would give).
FILE_MODE = 0o644


def _open_temp(folder: Path, name: str) -> tuple[int, Path]:
    """A new, unique temporary file ``.{name}.<random>.tmp`` in ``folder``: (fd, path).

    Like :func:`tempfile.mkstemp` (``O_EXCL``, so two writers never share one), but
    created with :data:`FILE_MODE`, from which the kernel subtracts the umask; mkstemp's
    0600 would give the result other permissions than an ordinary file.
    """
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0)
    for _ in range(100):  # bounded: a collision of 64 random bits is vanishingly rare
        tmp = folder / f".{name}.{secrets.token_hex(8)}.tmp"
        try:
            return os.open(tmp, flags, FILE_MODE), tmp
        except FileExistsError:
            continue
    raise FileExistsError(f"no unique temporary name for {name} in {folder}")


def atomic_write(path, write: Callable[[IO], object], mode: str = "wb") -> Path:
    """Write ``path`` atomically: ``write(f)`` fills a temporary file, which then replaces it.

    The temporary file is unique (``.{name}.<random>.tmp`` in the target folder, so the
    rename never crosses file systems and concurrent writers never collide), flushed and
    fsynced before ``os.replace`` (atomic on POSIX), and removed if anything fails, the
    old file then left intact. Readers see the old file or the whole new one, never a
    part. The file gets ordinary permissions (0644 less the umask) whatever its kind.
    This is the one writer of ojax's output files; the ``save_*_atomic`` functions and
    :func:`ojax.viz.common.save_figure` are thin wrappers.

    Arguments:
        path: the file to write (its folder is created).
        write: called once with the open temporary file object.
        mode: ``"wb"`` (bytes) or ``"w"`` (text, UTF-8).

    Returns:
        ``path`` as a :class:`~pathlib.Path`.

    Example:
        >>> import tempfile, pathlib
        >>> p = atomic_write(pathlib.Path(tempfile.mkdtemp()) / "a.txt", lambda f: f.write("hi"), "w")
        >>> p.read_text()
        'hi'
    """
    if mode not in ("wb", "w"):
        raise ValueError(f"mode must be 'wb' or 'w', got {mode!r}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = _open_temp(path.parent, path.name)
    try:
        kw = {} if mode == "wb" else {"encoding": "utf-8", "newline": ""}
        with os.fdopen(fd, mode, **kw) as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    _fsync_folder(path.parent)
    return path


def _fsync_folder(folder: Path) -> None:
    """Make the rename durable (POSIX); a no-op where folders cannot be opened."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def save_npz_atomic(path, arrays: Mapping | None = None, /, **named) -> Path:
    """``np.savez`` of ``arrays`` (a dict) and/or ``named`` arrays to ``path``, atomically.

    Example:
        >>> import tempfile, pathlib, numpy as np
        >>> p = save_npz_atomic(pathlib.Path(tempfile.mkdtemp()) / "x.npz", {"a": np.arange(2)})
        >>> np.load(p)["a"].tolist()
        [0, 1]
    """
    payload = {**(arrays or {}), **named}
    return atomic_write(path, lambda f: np.savez(f, **payload))


def save_text_atomic(path, text: str) -> Path:
    """Text (UTF-8) to ``path``, atomically (:func:`atomic_write`)."""
    data = text.encode()
    return atomic_write(path, lambda f: f.write(data))


def save_json_atomic(path, obj) -> Path:
    """JSON (indented, sorted keys; NumPy scalars as floats) to ``path``, atomically."""
    return save_text_atomic(path, json.dumps(obj, indent=2, sort_keys=True, default=float))


class ChunkStore:
    """Finished chunks of one sweep configuration, in ``root``.

    Arguments:
        root: folder of the store (created).
        config: the sweep's JSON-able configuration; its hash guards the folder.
        n_chunks: number of chunks of the whole sweep.

    Example:
        >>> import tempfile, numpy as np
        >>> s = ChunkStore(tempfile.mkdtemp(), {"n": 4}, n_chunks=2)
        >>> s.save(0, {"x": np.arange(2)}); s.missing()
        [1]
    """

    def __init__(self, root, config: dict, n_chunks: int):
        if n_chunks < 1:
            raise ValueError(f"n_chunks must be >= 1, got {n_chunks}")
        self.root = Path(root)
        self.config = config
        self.n_chunks = int(n_chunks)
        self.hash = config_hash({"config": config, "n_chunks": self.n_chunks})
        man = self.root / _MANIFEST
        if man.exists():
            old = json.loads(man.read_text())
            if old.get("hash") != self.hash:
                raise ValueError(
                    f"out folder {self.root} holds a sweep of another configuration "
                    f"(hash {old.get('hash')}, this one {self.hash}): use another --out"
                )
        else:
            save_json_atomic(man, {"hash": self.hash, "config": config, "n_chunks": self.n_chunks})

    def path(self, i: int) -> Path:
        return self.root / f"chunk_{i:06d}.npz"

    def load(self, i: int) -> dict | None:
        """Arrays of chunk ``i``, or None if it is absent or unreadable (then recomputed)."""
        p = self.path(i)
        if not p.exists():
            return None
        try:
            with np.load(p) as z:
                return {k: z[k] for k in z.files}
        except (OSError, ValueError, zipfile.BadZipFile, EOFError):
            return None

    def save(self, i: int, arrays: dict) -> None:
        """Store chunk ``i`` atomically."""
        if not 0 <= i < self.n_chunks:
            raise ValueError(f"chunk index must be in [0, {self.n_chunks}), got {i}")
        save_npz_atomic(self.path(i), {k: np.asarray(v) for k, v in arrays.items()})

    def missing(self) -> list[int]:
        """Indices of the chunks still to compute, in order."""
        return [i for i in range(self.n_chunks) if self.load(i) is None]

    def gather(self) -> dict:
        """All chunks concatenated along axis 0, in chunk order (all must be finished)."""
        parts = [self.load(i) for i in range(self.n_chunks)]
        absent = [i for i, p in enumerate(parts) if p is None]
        if absent:
            raise ValueError(f"chunks {absent[:5]}... are not finished")
        return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
