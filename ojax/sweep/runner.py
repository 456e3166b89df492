"""A generic chunked, sharded design sweep: one jitted per-design function over a batch.

:func:`run_sweep` evaluates ``fn(design) -> outputs`` (a per-design function on a pytree of
scalars) over a batch of designs (the same pytree with a leading axis of length N) in
fixed-size chunks, each chunk split over all devices of a ``jax.sharding.Mesh`` along the
design axis (``NamedSharding(mesh, P(axis))``). One compilation serves every chunk (the
last chunk is padded); chunk i+1 is dispatched before chunk i is copied back, so the host
copy overlaps the device work. A tqdm bar counts designs.

Multi-host is a configuration change: call ``jax.distributed.initialize()`` in every
process (before anything else touches JAX), build the batch identically in every process
(same seed), and call :func:`run_sweep` unchanged: ``make_mesh()`` uses ``jax.devices()``
(all global devices), inputs are placed with ``jax.make_array_from_callback`` (each
process fills only its addressable shards) and outputs are gathered with
``multihost_utils.process_allgather``.

Also: :func:`uniform_batch` (reproducible random designs between two bounds, on the
host), :func:`save_npz_atomic` (re-exported from :mod:`ojax.sweep.store`), and :func:`pareto_mask` (2-objective Pareto front).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any, NamedTuple

import jax
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec
from tqdm import tqdm

# re-exported (one object): the store is the one atomic writer
from ojax.sweep.store import save_npz_atomic as save_npz_atomic

#: Name of the mesh axis that designs are split over.
AXIS = "designs"


class SweepResult(NamedTuple):
    """Result of :func:`run_sweep`.

    Attributes:
        outputs: pytree of NumPy arrays, each with leading axis N (the batch size).
        n: number of designs.
        n_devices: devices of the mesh.
        chunk: designs per chunk (a multiple of n_devices).
        compile_s: lowering + compilation time (s).
        run_s: time of all chunks, including host transfers (s), compile excluded.
    """

    outputs: Any
    n: int
    n_devices: int
    chunk: int
    compile_s: float
    run_s: float


def make_mesh(devices=None, axis_name: str = AXIS) -> Mesh:
    """A 1-D mesh over ``devices`` (default: all devices, global in multi-host runs)."""
    devices = jax.devices() if devices is None else list(devices)
    return Mesh(np.asarray(devices), (axis_name,))


def _batch_size(batch) -> int:
    sizes = {np.shape(x)[0] for x in jax.tree_util.tree_leaves(batch)}
    if len(sizes) != 1:
        raise ValueError(f"designs: every leaf needs the same leading size, got {sorted(sizes)}")
    return sizes.pop()


def _put(x: np.ndarray, sharding: NamedSharding):
    return jax.make_array_from_callback(x.shape, sharding, lambda idx: x[idx])


def _fetch(out):
    if jax.process_count() > 1:
        from jax.experimental import multihost_utils

        return jax.tree_util.tree_map(
            np.asarray, multihost_utils.process_allgather(out, tiled=True)
        )
    return jax.tree_util.tree_map(np.asarray, out)


def run_sweep(
    fn: Callable,
    designs,
    *,
    chunk: int = 65536,
    mesh: Mesh | None = None,
    progress: bool = True,
    desc: str = "sweep",
    store=None,
    batch_size: int | None = None,
) -> SweepResult:
    """Evaluate the per-design function ``fn`` over a batch of designs, chunked and sharded.

    Arguments:
        fn: ``fn(design) -> pytree`` for one design (scalar leaves); must be traceable
            (it is wrapped as ``jax.jit(jax.vmap(fn))``).
        designs: pytree with leading axis N on every leaf (NumPy or JAX arrays); e.g. an
            :class:`ojax.CrawlDesign` of arrays from :func:`uniform_batch`.
        chunk: designs per chunk (rounded up to a multiple of the device count and down
            to N when N is smaller).
        mesh: 1-D mesh to shard over (default :func:`make_mesh`: all devices).
        progress: show a tqdm progress bar.
        desc: progress bar label.
        store: optional ``store(n_chunks) -> ChunkStore`` factory (see
            :mod:`ojax.chunkstore`); finished chunks are then saved as they complete and
            skipped when the same sweep runs again, so an interrupted sweep resumes from
            its last finished chunk with identical results (the chunk count, and so the
            store's identity, depends on ``chunk`` and the device count).
        batch_size: designs evaluated together on each device. ``None`` vmaps the whole
            chunk (best for closed-form models and on accelerators); ``k`` runs
            ``lax.map(fn, batch_size=k)``, i.e. vmapped groups of k one after another —
            ``1`` on CPU for models with data-dependent loops (the A* gait), whose vmapped
            while loops run every design for as many rounds as the slowest one.

    Returns:
        :class:`SweepResult` with ``outputs`` as NumPy arrays of leading size N.

    Example:
        >>> import numpy as np
        >>> r = run_sweep(lambda d: {"sq": d["x"] ** 2}, {"x": np.arange(10.0)}, chunk=4,
        ...           progress=False)
        >>> r.outputs["sq"][:4].tolist(), r.n
        ([0.0, 1.0, 4.0, 9.0], 10)
    """
    if chunk < 1:
        raise ValueError(f"chunk must be >= 1 (valid range [1, inf)), got {chunk}")
    mesh = make_mesh() if mesh is None else mesh
    axis = mesh.axis_names[0]
    n_dev = mesh.size
    n = _batch_size(designs)
    if n < 1:
        raise ValueError("designs: the batch is empty (need N >= 1)")
    chunk = min(int(chunk), n)
    chunk = -(-chunk // n_dev) * n_dev
    host = jax.tree_util.tree_map(np.asarray, designs)
    sharding = NamedSharding(mesh, PartitionSpec(axis))
    if batch_size is not None and batch_size < 1:
        raise ValueError(f"batch_size must be None or >= 1, got {batch_size}")
    inner = (
        jax.vmap(fn)
        if batch_size is None
        else (lambda ds: jax.lax.map(fn, ds, batch_size=None if batch_size == 1 else batch_size))
    )
    batched = jax.jit(inner, in_shardings=(sharding,), out_shardings=sharding)

    def piece(i):
        def take(x):
            part = x[i : i + chunk]
            if part.shape[0] < chunk:  # pad the last chunk with copies of its last row
                pad = np.repeat(part[-1:], chunk - part.shape[0], axis=0)
                part = np.concatenate([part, pad], axis=0)
            return _put(np.ascontiguousarray(part), sharding)

        return jax.tree_util.tree_map(take, host)

    starts = list(range(0, n, chunk))
    # open the store before compiling: a wrong folder fails fast
    chunks = store(len(starts)) if store is not None else None
    t0 = time.perf_counter()
    first = piece(0)
    compiled = batched.lower(first).compile()
    compile_s = time.perf_counter() - t0

    results = {}  # chunk index -> NumPy outputs of that chunk
    out_tree = jax.tree_util.tree_structure(jax.eval_shape(batched, first))
    bar = None
    if progress:
        bar = tqdm(total=n, desc=desc, unit="design", unit_scale=True)
    t1 = time.perf_counter()

    def collect(pending):
        out, size, j = pending
        results[j] = jax.tree_util.tree_map(lambda x: x[:size], _fetch(out))
        if chunks is not None:  # a resume point: the chunk is on disk before we go on
            leaves = jax.tree_util.tree_leaves(results[j])
            chunks.save(j, {str(k): v for k, v in enumerate(leaves)})
        if bar is not None:
            bar.update(size)

    pending = None
    for j, s in enumerate(starts):
        if chunks is not None and (done := chunks.load(j)) is not None:
            results[j] = jax.tree_util.tree_unflatten(
                out_tree, [done[str(k)] for k in range(out_tree.num_leaves)]
            )
            if bar is not None:
                bar.update(min(chunk, n - s))
            continue
        out = compiled(first if j == 0 else piece(s))  # async dispatch
        if pending is not None:
            collect(pending)  # copy the previous chunk back while this one runs
        pending = (out, min(chunk, n - s), j)
    if pending is not None:
        collect(pending)
    if bar is not None:
        bar.close()
    results = [results[j] for j in range(len(starts))]
    outputs = jax.tree_util.tree_map(lambda *xs: np.concatenate(xs, axis=0), *results)
    run_s = time.perf_counter() - t1
    return SweepResult(outputs, n, n_dev, chunk, compile_s, run_s)


def uniform_batch(lo, hi, n: int, seed: int = 0):
    """``n`` designs with every leaf uniform in ``[lo, hi]`` (host NumPy, reproducible).

    Arguments:
        lo, hi: pytrees of the same structure (e.g. two :class:`ojax.CrawlDesign`);
            leaves where ``lo == hi`` are constant.
        n: batch size.
        seed: NumPy random seed; the result does not depend on the device count.

    Returns:
        A pytree like ``lo`` with leaves of shape (n, *leaf_shape), in lo's dtype.
    """
    if n < 1:
        raise ValueError(f"n_designs must be >= 1 (valid range [1, inf)), got {n}")
    rng = np.random.default_rng(seed)
    lo_l, tree = jax.tree_util.tree_flatten(lo)
    hi_l = jax.tree_util.tree_leaves(hi)
    out = []
    for a, b in zip(lo_l, hi_l, strict=True):
        a, b = np.asarray(a), np.asarray(b)
        if np.any(b < a):
            raise ValueError(f"uniform_batch: hi must be >= lo, got lo={a}, hi={b}")
        u = rng.random((n, *a.shape))
        out.append((a + (b - a) * u).astype(a.dtype))
    return jax.tree_util.tree_unflatten(tree, out)


def pareto_mask(maximize, minimize, valid=None) -> np.ndarray:
    """Non-dominated points of two objectives (maximize the first, minimize the second).

    O(N log N): sort by the first objective (descending, ties by the second ascending)
    and keep points whose second objective beats every point before them.

    Arguments:
        maximize, minimize: (N,) objective values.
        valid: (N,) bool mask of candidates (default all).

    Returns:
        (N,) bool mask of the Pareto front (invalid points are never on it).
    """
    f1 = np.asarray(maximize, dtype=np.float64)
    f2 = np.asarray(minimize, dtype=np.float64)
    valid = np.ones(f1.shape, bool) if valid is None else np.asarray(valid, bool)
    idx = np.flatnonzero(valid)
    order = idx[np.lexsort((f2[idx], -f1[idx]))]
    f2s = f2[order]
    prev_best = np.concatenate([[np.inf], np.minimum.accumulate(f2s)[:-1]])
    mask = np.zeros(f1.shape, bool)
    mask[order[f2s < prev_best]] = True
    return mask
