"""The one atomic writer of ojax: every output file is written whole or not at all.

Every file is written to a unique temporary name, flushed to disk and renamed
(``os.replace`` is atomic on POSIX), so an interrupted write (Ctrl-C, SIGKILL, power
loss) leaves the old file or the whole new one; temporary files left by a killed writer
are removed by :func:`remove_stale_temps` (a chunk store calls it when it opens its
folder). :func:`atomic_write` and its wrappers :func:`save_npz_atomic`,
:func:`save_json_atomic` and :func:`save_text_atomic` (figures:
:func:`ojax.viz.common.save_figure`) write every output file of ojax;
:func:`create_exclusive` creates a file that must not exist yet (a chunk store's
manifest). All are importable from :mod:`ojax.sweep.store` as well.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import secrets
import socket
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import IO

import numpy as np

#: Permissions of every written file before the umask, as ``open(path, "w")`` gives: the
#: kernel subtracts the umask (and applies default ACLs) exactly as for an ordinary file.
FILE_MODE = 0o666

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
