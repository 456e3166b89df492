"""Resumable, crash-safe storage of a sweep's chunks, and the one atomic writer of ojax.

A :class:`ChunkStore` is a folder keyed by the sweep's configuration: ``manifest.json``
(the configuration, its hash and the chunk count) and one ``chunk_XXXXXX.npz`` per
finished chunk. A chunk is used only if it provably belongs to this configuration, this
chunk index, these input designs and this code: every chunk carries the chunk schema tag
(:data:`CHUNK_SCHEMA`), the configuration hash, its index, a digest of its input designs
and a digest of its whole content, and :meth:`ChunkStore.load` also checks the keys,
dtypes and shapes the sweep's function returns (and, where the sweep declares its outputs
finite, that no value is NaN or infinite). A chunk that fails any check is recomputed,
with a :class:`ChunkWarning` naming the file. The manifest is created exclusively (a hard
link of a whole temporary file), so of two configurations that open one new folder at
the same time exactly one is accepted; a folder of another configuration is refused with
a ValueError that names the settings that differ.

Every file is written to a unique temporary name, flushed to disk and renamed
(``os.replace`` is atomic on POSIX), so an interrupted write (Ctrl-C, SIGKILL, power
loss) leaves the old file or the whole new one; temporary files left by a killed writer
are removed when a store opens its folder (:func:`remove_stale_temps`).
:func:`atomic_write` and its wrappers :func:`save_npz_atomic`, :func:`save_json_atomic`
and :func:`save_text_atomic` (figures: :func:`ojax.viz.common.save_figure`) write every
output file of ojax.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import secrets
import socket
import time
import warnings
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import IO

import numpy as np

MANIFEST = "manifest.json"
#: Schema tag stored in every chunk; chunks of another tag are recomputed.
CHUNK_SCHEMA = "ojax.sweep.chunk/2"
_META = ("__schema__", "__config__", "__index__", "__inputs__", "__digest__")
_CHUNK_RE = re.compile(r"chunk_\d{6}\.npz")

#: Permissions of every written file before the umask, as ``open(path, "w")`` gives: the
#: kernel subtracts the umask (and applies default ACLs) exactly as for an ordinary file.
FILE_MODE = 0o666


class ChunkWarning(UserWarning):
    """A stored chunk failed a check (it names the file and why) and is recomputed."""


def config_hash(config: dict) -> str:
    """A stable short hash of a JSON-able configuration (sorted keys)."""
    blob = json.dumps(config, sort_keys=True, default=str).encode()
    return hashlib.sha256(blob).hexdigest()[:16]


def digest_arrays(arrays: Mapping) -> str:
    """SHA-256 (hex) of named arrays: names, dtypes, shapes and bytes, in sorted name order."""
    h = hashlib.sha256()
    for k in sorted(arrays):
        a = np.ascontiguousarray(arrays[k])
        h.update(f"{k}\0{a.dtype.str}\0{a.shape}\0".encode())
        h.update(a.tobytes())
    return h.hexdigest()


# --- the atomic writer -------------------------------------------------------------------

_HOST = hashlib.sha256(socket.gethostname().encode()).hexdigest()[:6]
_TEMP_RE = re.compile(r"^\.(?P<name>.+)\.(?P<host>[0-9a-f]{6})-(?P<pid>\d+)-[0-9a-f]{16}\.tmp$")


def _open_temp(folder: Path, name: str) -> tuple[int, Path]:
    """A new, unique temporary file ``.{name}.<host>-<pid>-<random>.tmp`` in ``folder``.

    Returns ``(fd, path)``. Like :func:`tempfile.mkstemp` (``O_EXCL``, so two writers never
    share one), but created with :data:`FILE_MODE` less the umask, as an ordinary file;
    the host tag and process id let :func:`remove_stale_temps` tell a live writer's file
    from a dead one's.
    """
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0)
    for _ in range(100):  # bounded: a collision of 64 random bits is vanishingly rare
        tmp = folder / f".{name}.{_HOST}-{os.getpid()}-{secrets.token_hex(8)}.tmp"
        try:
            return os.open(tmp, flags, FILE_MODE), tmp
        except FileExistsError:
            continue
    raise FileExistsError(f"no unique temporary name for {name} in {folder}")


def _unlink(path: Path) -> None:
    try:
        os.unlink(path)
    except FileNotFoundError:
        pass


def _pid_alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # e.g. PermissionError: the process exists
        return True
    return True


def remove_stale_temps(folder, pattern: str = ".*.tmp") -> list[Path]:
    """Remove temporary files of :func:`atomic_write` whose writer is gone.

    A file in ``folder`` matching ``pattern`` (a glob) is stale when its name carries no
    writer (not the writer's format) or names a process of this host that no longer runs;
    a live writer's file (this process included) and another host's are kept.

    Arguments:
        folder: the folder to clean (absent: nothing to do).
        pattern: glob of the candidates, e.g. ``".chunk_*.tmp"``.

    Returns:
        The removed paths.
    """
    folder = Path(folder)
    if not folder.is_dir():
        return []
    removed = []
    for p in folder.glob(pattern):
        m = _TEMP_RE.match(p.name)
        if m and (m["host"] != _HOST or _pid_alive(int(m["pid"]))):
            continue
        try:
            if p.is_file():
                os.unlink(p)
                removed.append(p)
        except FileNotFoundError:
            pass
    return removed


def atomic_write(path, write: Callable[[IO], object], mode: str = "wb") -> Path:
    """Write ``path`` atomically: ``write(f)`` fills a temporary file, which then replaces it.

    The temporary file is unique (``.{name}.<host>-<pid>-<random>.tmp`` in the target
    folder, so the rename never crosses file systems and concurrent writers never collide),
    flushed and fsynced before ``os.replace`` (atomic on POSIX), and removed if anything
    fails, the old file then left intact. Readers see the old file or the whole new one,
    never a part. The file gets the permissions an ordinary ``open()`` gives (0666 less
    the umask) whatever its kind. This is the one writer of ojax's output files; the
    ``save_*_atomic`` functions and :func:`ojax.viz.common.save_figure` are thin wrappers.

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
        _unlink(tmp)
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


def create_exclusive(path, data: bytes) -> bool:
    """Create ``path`` holding ``data`` unless it exists; True if this call created it.

    The file appears whole or not at all: ``data`` goes to a unique temporary file that
    is then hard-linked to ``path`` (``os.link`` fails if ``path`` exists, so of several
    concurrent callers exactly one creates it). Where the file system has no hard links,
    ``path`` is created with ``O_EXCL`` and written in place.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = _open_temp(path.parent, path.name)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        try:
            os.link(tmp, path)
            created = True
        except FileExistsError:
            created = False
        except OSError:  # no hard links here: exclusive create, then write
            try:
                fd2 = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, FILE_MODE)
            except FileExistsError:
                created = False
            else:
                with os.fdopen(fd2, "wb") as f:
                    f.write(data)
                    f.flush()
                    os.fsync(f.fileno())
                created = True
    finally:
        _unlink(tmp)
    _fsync_folder(path.parent)
    return created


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


# --- the chunk store ---------------------------------------------------------------------


def _jsonable(obj):
    """``obj`` as it reads back from JSON (tuples as lists, unknown types as strings)."""
    return json.loads(json.dumps(obj, sort_keys=True, default=str))


def _settings_diff(old: Mapping, new: Mapping) -> list[str]:
    """``key: old -> new`` for every setting that differs (absent ones included)."""
    out = []
    for k in sorted(set(old) | set(new), key=str):
        a, b = old.get(k, "(absent)"), new.get(k, "(absent)")
        if a != b:
            out.append(f"{k}: {json.dumps(a)} in the folder, {json.dumps(b)} now")
    return out


class ChunkStore:
    """Finished chunks of one sweep configuration, in ``root``.

    Opening a store removes temporary files left there by killed writers, then creates
    the manifest exclusively or checks the one there (refusing another configuration).

    Arguments:
        root: folder of the store (created).
        config: the sweep's JSON-able configuration; its hash guards the folder and is
            stored in every chunk.
        n_chunks: number of chunks of the whole sweep.
        overwrite: start afresh: the manifest and every chunk in ``root`` are deleted
            first (a folder of another configuration is then taken over).

    Raises:
        ValueError: ``root`` holds a sweep of another configuration (the message names
            the folder and the settings that differ), or its manifest is unreadable.

    Example:
        >>> import tempfile, numpy as np
        >>> s = ChunkStore(tempfile.mkdtemp(), {"n": 4}, n_chunks=2)
        >>> s.save(0, {"x": np.arange(2)}); s.missing()
        [1]
    """

    def __init__(self, root, config: dict, n_chunks: int, *, overwrite: bool = False):
        if n_chunks < 1:
            raise ValueError(f"n_chunks must be >= 1, got {n_chunks}")
        self.root = Path(root)
        self.config = config
        self.n_chunks = int(n_chunks)
        self.hash = config_hash({"config": config, "n_chunks": self.n_chunks})
        self.root.mkdir(parents=True, exist_ok=True)
        remove_stale_temps(self.root, ".chunk_*.tmp")
        remove_stale_temps(self.root, f".{MANIFEST}.*.tmp")
        if overwrite:
            self.clear()
        self._open_manifest()

    def _open_manifest(self) -> None:
        man = self.root / MANIFEST
        record = {
            "hash": self.hash,
            "config": _jsonable(self.config),
            "n_chunks": self.n_chunks,
            "chunk_schema": CHUNK_SCHEMA,
        }
        create_exclusive(man, json.dumps(record, indent=2, sort_keys=True).encode())
        old = self._read_manifest(man)  # ours or the one that was first: compare
        if old.get("hash") == self.hash:
            return
        theirs = old.get("config")
        diff = _settings_diff(theirs if isinstance(theirs, dict) else {}, record["config"])
        if old.get("n_chunks") != self.n_chunks:
            diff.append(f"n_chunks: {old.get('n_chunks')} in the folder, {self.n_chunks} now")
        what = "; ".join(diff) or f"hash {old.get('hash')} in the folder, {self.hash} now"
        raise ValueError(
            f"out folder {self.root} holds a sweep of another configuration ({what}): "
            "use another --out, or overwrite to start afresh"
        )

    def _read_manifest(self, man: Path) -> dict:
        # a manifest written in place (no hard links) may be seen empty for a moment
        for attempt in range(10):
            try:
                old = json.loads(man.read_text())
                if isinstance(old, dict):
                    return old
                err = f"not a JSON object: {type(old).__name__}"
            except (OSError, ValueError) as e:
                err = f"{type(e).__name__}: {e}"
            if attempt < 9:
                time.sleep(0.02)
        raise ValueError(
            f"out folder {self.root}: {MANIFEST} is unreadable ({err}); delete it (every "
            "chunk carries its own configuration hash) or overwrite to start afresh"
        )

    def clear(self) -> None:
        """Delete the manifest and every chunk file of ``root`` (other files are kept)."""
        for p in self.root.iterdir():
            if p.name == MANIFEST or _CHUNK_RE.fullmatch(p.name):
                _unlink(p)

    def path(self, i: int) -> Path:
        """The file of chunk ``i``."""
        return self.root / f"chunk_{i:06d}.npz"

    def _meta(self, i: int, inputs: str | None) -> dict:
        return {
            "__schema__": CHUNK_SCHEMA,
            "__config__": self.hash,
            "__index__": int(i),
            "__inputs__": inputs or "",
        }

    def load(
        self, i: int, expect: Mapping | None = None, *, inputs: str | None = None,
        finite: bool = False,
    ) -> dict | None:  # fmt: skip
        """Arrays of chunk ``i`` if it is there and passes every check, else None.

        A chunk file that is unreadable, of another schema, configuration or index, of
        other input designs (``inputs``), whose content does not match its digest, whose
        keys, dtypes or shapes differ from ``expect``, or (``finite``) that holds a NaN or
        an infinity, gives a :class:`ChunkWarning` naming the file and the reason, and
        None: the chunk is then recomputed. An absent file gives None silently.

        Arguments:
            i: chunk index.
            expect: ``{key: spec}`` with ``spec.shape`` and ``spec.dtype`` (e.g.
                ``jax.ShapeDtypeStruct``) of every array the chunk must hold; None skips
                this check.
            inputs: :func:`digest_arrays` of the chunk's input designs, as given to
                :meth:`save`; None skips this check.
            finite: the sweep's float outputs are finite by contract.

        Returns:
            ``{key: array}`` without the store's own tags, or None.
        """
        p = self.path(i)
        if not p.exists():
            return None
        try:
            arrays = self._read(p)
        except Exception as e:  # noqa: BLE001 - any failure to read is a corrupt chunk
            reason = f"is unreadable ({type(e).__name__}: {e})"
        else:
            try:
                reason = self._check(i, arrays, expect, inputs, finite)
            except Exception as e:  # noqa: BLE001 - tags of the wrong type or shape
                reason = f"has malformed tags ({type(e).__name__}: {e})"
            if reason is None:
                return {k: v for k, v in arrays.items() if k not in _META}
        warnings.warn(f"chunk file {p} {reason}: recomputing it", ChunkWarning, stacklevel=2)
        return None

    @staticmethod
    def _read(p: Path) -> dict:
        z = np.load(p, allow_pickle=False)
        if not isinstance(z, np.lib.npyio.NpzFile):  # .npy bytes load as one array
            raise ValueError("not an npz archive")
        with z:
            return {k: z[k] for k in z.files}

    def _check(self, i, arrays, expect, inputs, finite) -> str | None:
        """Why chunk ``i``'s arrays may not be used, or None."""
        if any(k not in arrays for k in _META):
            return "carries no chunk tags (written by other code)"
        meta = {k: arrays[k][()] for k in _META}
        if str(meta["__schema__"]) != CHUNK_SCHEMA:
            return f"has schema {str(meta['__schema__'])!r}, this code {CHUNK_SCHEMA!r}"
        if str(meta["__config__"]) != self.hash:
            return f"belongs to configuration {meta['__config__']}, not {self.hash}"
        if int(meta["__index__"]) != i:
            return f"holds chunk {int(meta['__index__'])}, not chunk {i}"
        if inputs is not None and str(meta["__inputs__"]) != inputs:
            return "was computed from other input designs"
        data = {k: v for k, v in arrays.items() if k not in _META}
        if expect is not None:
            missing = sorted(set(expect) - set(data))
            extra = sorted(set(data) - set(expect))
            if missing or extra:
                return f"has keys missing {missing} and unexpected {extra}"
            for k, spec in expect.items():
                want = (np.dtype(spec.dtype), tuple(spec.shape))
                got = (data[k].dtype, data[k].shape)
                if got != want:
                    return f"has {k!r} of {got[0]} {got[1]}, expected {want[0]} {want[1]}"
        payload = {**{k: arrays[k] for k in _META if k != "__digest__"}, **data}
        if str(meta["__digest__"]) != digest_arrays(payload):
            return "does not match its content digest"
        if finite:
            for k, v in data.items():
                if np.issubdtype(v.dtype, np.inexact) and not np.all(np.isfinite(v)):
                    fin = np.isfinite(v).reshape(v.shape[0], -1) if v.ndim else np.isfinite([v])
                    bad = ~fin.all(axis=-1)
                    return f"has non-finite {k!r} (rows {np.flatnonzero(bad)[:5].tolist()})"
        return None

    def save(self, i: int, arrays: Mapping, *, inputs: str | None = None) -> None:
        """Store chunk ``i`` atomically, tagged with the schema, configuration and index.

        Arguments:
            i: chunk index in ``[0, n_chunks)``.
            arrays: ``{key: array}`` (keys without leading and trailing ``__``).
            inputs: :func:`digest_arrays` of the chunk's input designs (checked by
                :meth:`load`).
        """
        if not 0 <= i < self.n_chunks:
            raise ValueError(f"chunk index must be in [0, {self.n_chunks}), got {i}")
        data = {str(k): np.asarray(v) for k, v in arrays.items()}
        if any(k in _META for k in data):
            raise ValueError(f"chunk keys may not be the store's own tags {_META}")
        meta = {k: np.asarray(v) for k, v in self._meta(i, inputs).items()}
        payload = {**meta, **data}
        payload["__digest__"] = np.asarray(digest_arrays(payload))
        save_npz_atomic(self.path(i), payload)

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
