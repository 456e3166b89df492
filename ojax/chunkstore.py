"""Resumable, crash-safe storage of a sweep's chunks.

A :class:`ChunkStore` is a folder keyed by the sweep's configuration: a manifest with the
configuration and its hash, and one ``chunk_XXXXXX.npz`` per finished chunk. Every file is
written to a temporary name, flushed to disk and then renamed (``os.replace`` is atomic on
POSIX), so a sweep that is interrupted (Ctrl-C, SIGKILL, power loss) leaves either a whole
chunk file or none: temporary files are never read, and a chunk that fails to load is
recomputed. Re-running the same configuration skips the finished chunks; a different
configuration in the same folder is refused, so results from two configurations never mix.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
import zipfile
from pathlib import Path

import numpy as np

_MANIFEST = "manifest.json"


def config_hash(config: dict) -> str:
    """A stable short hash of a JSON-able configuration (sorted keys)."""
    blob = json.dumps(config, sort_keys=True, default=str).encode()
    return hashlib.sha256(blob).hexdigest()[:16]


def _atomic_write(path: Path, write) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def save_npz_atomic(path: Path, arrays: dict) -> None:
    """``np.savez`` to ``path`` through a temporary file and an atomic rename."""
    _atomic_write(Path(path), lambda f: np.savez(f, **arrays))


def save_text_atomic(path: Path, text: str) -> Path:
    """Text (UTF-8) to ``path`` through a temporary file and an atomic rename."""
    data = text.encode()
    _atomic_write(Path(path), lambda f: f.write(data))
    return Path(path)


def save_json_atomic(path: Path, obj) -> None:
    """JSON to ``path`` through a temporary file and an atomic rename."""
    save_text_atomic(path, json.dumps(obj, indent=2, sort_keys=True, default=float))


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
