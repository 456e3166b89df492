"""Resumable, crash-safe storage of a sweep's chunks.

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

Every file is written by the atomic writer (:mod:`ojax.sweep.atomic`, whose functions are
importable from here too): an interrupted write leaves the old file or the whole new one,
and the temporary files of killed writers are removed when a store opens its folder.
"""

from __future__ import annotations

import hashlib
import json
import re
import time
import warnings
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np

# the one atomic writer, importable from here as it always was
from ojax.sweep.atomic import FILE_MODE as FILE_MODE
from ojax.sweep.atomic import _unlink
from ojax.sweep.atomic import atomic_write as atomic_write
from ojax.sweep.atomic import create_exclusive as create_exclusive
from ojax.sweep.atomic import remove_stale_temps as remove_stale_temps
from ojax.sweep.atomic import save_json_atomic as save_json_atomic
from ojax.sweep.atomic import save_npz_atomic as save_npz_atomic
from ojax.sweep.atomic import save_text_atomic as save_text_atomic

MANIFEST = "manifest.json"
#: Schema tag stored in every chunk; chunks of another tag are recomputed.
CHUNK_SCHEMA = "ojax.sweep.chunk/2"
_META = ("__schema__", "__config__", "__index__", "__inputs__", "__digest__")
_CHUNK_RE = re.compile(r"chunk_\d{6}\.npz")
#: How a refused folder is resolved, in the words of the API and of the console script.
_AFRESH = "use another output folder, or overwrite=True / --overwrite to start afresh"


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
            f"out folder {self.root} holds a sweep of another configuration ({what}): {_AFRESH}"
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
            f"chunk carries its own configuration hash), {_AFRESH}"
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
        self, i: int, expect: Mapping | None = None, *,
        inputs: str | Callable[[], str] | None = None, finite: bool = False,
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
                :meth:`save`, or a function of no arguments returning it, called only when
                the file is there with this store's tags (so a sweep fetches a chunk's
                designs only to check a chunk that may be used; what it raises propagates);
                None skips this check.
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
            reason = self._guarded(self._check_tags, i, arrays)
            if reason is None and inputs is not None:
                digest = inputs() if callable(inputs) else inputs
                if str(arrays["__inputs__"][()]) != digest:
                    reason = "was computed from other input designs"
            if reason is None:
                reason = self._guarded(self._check_data, arrays, expect, finite)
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

    @staticmethod
    def _guarded(check, *args) -> str | None:
        """``check(*args)``, or the reason a chunk whose tags break the check is unusable."""
        try:
            return check(*args)
        except Exception as e:  # noqa: BLE001 - tags of the wrong type or shape
            return f"has malformed tags ({type(e).__name__}: {e})"

    def _check_tags(self, i, arrays) -> str | None:
        """Why chunk ``i``'s arrays are not this store's chunk ``i`` (tags), or None."""
        if any(k not in arrays for k in _META):
            return "carries no chunk tags (written by other code)"
        meta = {k: arrays[k][()] for k in _META}
        if str(meta["__schema__"]) != CHUNK_SCHEMA:
            return f"has schema {str(meta['__schema__'])!r}, this code {CHUNK_SCHEMA!r}"
        if str(meta["__config__"]) != self.hash:
            return f"belongs to configuration {meta['__config__']}, not {self.hash}"
        if int(meta["__index__"]) != i:
            return f"holds chunk {int(meta['__index__'])}, not chunk {i}"
        return None

    def _check_data(self, arrays, expect, finite) -> str | None:
        """Why a chunk's data may not be used (keys, dtypes, shapes, digest, finite), or None."""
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
        if str(arrays["__digest__"][()]) != digest_arrays(payload):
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
