"""A generic chunked, sharded design sweep: one jitted per-design function over a batch.

:func:`run_sweep` evaluates ``fn(design) -> outputs`` (a per-design function on a pytree of
scalars) over a batch of designs (the same pytree with a leading axis of length N, or a
function that gives any rows of it, so that the host holds one chunk of designs at a
time) in fixed-size chunks, each chunk split over all devices of a
``jax.sharding.Mesh`` along the design axis (``NamedSharding(mesh, P(axis))``). One
compilation serves every chunk (the last chunk is padded); chunk i+1 is dispatched before
chunk i is copied back, so the host copy overlaps the device work. A tqdm bar counts
designs.

With a chunk store (:class:`ojax.sweep.ChunkStore`) the sweep resumes: a stored chunk is
used only if it belongs to this configuration, chunk index and input designs, and holds
exactly the keys, dtypes and shapes that ``fn`` returns (``jax.eval_shape``), finite where
the sweep declares its outputs finite; any other chunk is recomputed with a
:class:`ojax.sweep.store.ChunkWarning` naming the file. A resumed sweep prints
``resumed: N of M chunks from <folder>`` to stderr.

Multi-host is a configuration change: call ``jax.distributed.initialize()`` in every
process (before anything else touches JAX), build the batch (or the designs function)
identically in every process (same seed), and call :func:`run_sweep` unchanged: ``make_mesh()`` uses ``jax.devices()``
(all global devices), inputs are placed with ``jax.make_array_from_callback`` (each
process fills only its addressable shards) and outputs are gathered with
``multihost_utils.process_allgather``.

Also: :func:`uniform_batch` (reproducible random designs between two bounds, on the
host), :func:`announce_start` (a note of the work ahead, once the store has accepted its
folder), :func:`save_npz_atomic` (re-exported from :mod:`ojax.sweep.store`), and
:func:`pareto_mask` (2-objective Pareto front).
"""

from __future__ import annotations

import contextlib
import contextvars
import functools
import operator
import sys
import time
from collections.abc import Callable
from typing import Any, NamedTuple

import jax
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec
from tqdm import tqdm

from ojax.sweep.store import digest_arrays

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
        resumed: chunks taken from the store instead of computed.
    """

    outputs: Any
    n: int
    n_devices: int
    chunk: int
    compile_s: float
    run_s: float
    resumed: int = 0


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


def _jit_batched(fn, batch_size, sharding):
    inner = (
        jax.vmap(fn)
        if batch_size is None
        else (lambda ds: jax.lax.map(fn, ds, batch_size=None if batch_size == 1 else batch_size))
    )
    return jax.jit(inner, in_shardings=(sharding,), out_shardings=sharding)


_jit_batched_cached = functools.lru_cache(maxsize=32)(_jit_batched)


def _batched(fn, batch_size, sharding):
    """``jit(vmap(fn))`` (``lax.map`` in batches of ``batch_size``) over the sharded leading
    axis: one jitted function per (fn, batch_size, sharding), so that a sweep that runs the
    same function again (a resumed or a repeated sweep) reuses its compiled program."""
    try:
        return _jit_batched_cached(fn, batch_size, sharding)
    except TypeError:  # an unhashable callable: a function of its own
        return _jit_batched(fn, batch_size, sharding)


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
    overwrite: bool = False,
    finite: bool = False,
    n: int | None = None,
) -> SweepResult:
    """Evaluate the per-design function ``fn`` over a batch of designs, chunked and sharded.

    Arguments:
        fn: ``fn(design) -> pytree`` for one design (scalar leaves); must be traceable
            (it is wrapped as ``jax.jit(jax.vmap(fn))``).
        designs: the batch: a pytree with leading axis N on every leaf (NumPy or JAX
            arrays), e.g. an :class:`ojax.CrawlDesign` of arrays from
            :func:`uniform_batch`; or a function ``designs(start, stop) -> pytree`` giving
            rows ``[start, stop)`` of a batch of ``n`` designs (leading axis ``stop -
            start`` on every leaf, the same rows for the same arguments), e.g.
            ``functools.partial(ojax.crawl.sweep.sample_designs, lo, hi, n, seed)``. A
            function is asked for one chunk at a time (at most ``chunk`` rows), when that
            chunk is computed or its stored copy checked, so the host never holds more
            than a chunk of designs; the results equal those of the same rows as a batch,
            bit for bit, and either form resumes the other's chunks.
        chunk: designs per chunk (rounded up to a multiple of the device count and down
            to N when N is smaller).
        mesh: 1-D mesh to shard over (default :func:`make_mesh`: all devices).
        progress: show a tqdm progress bar.
        desc: progress bar label.
        store: optional ``store(n_chunks) -> ChunkStore`` factory (see
            :class:`ojax.sweep.ChunkStore`); finished chunks are then saved as they
            complete and skipped when the same sweep runs again, so an interrupted sweep
            resumes from its last finished chunk with identical results (the chunk count,
            and so the store's identity, depends on ``chunk`` and the device count).
            Stored chunks that fail a check are recomputed (see the module docstring).
            The store is opened before any design is fetched and before anything is
            compiled or announced (:func:`announce_start`).
        batch_size: designs evaluated together on each device. ``None`` vmaps the whole
            chunk (best for closed-form models and on accelerators); ``k`` runs
            ``lax.map(fn, batch_size=k)``, i.e. vmapped groups of k one after another —
            ``1`` on CPU for models with data-dependent loops (the A* gait), whose vmapped
            while loops run every design for as many rounds as the slowest one.
        overwrite: start afresh: the store is opened as ``store(n_chunks,
            overwrite=True)``, which deletes its chunks (the factory must accept the
            keyword; it is not passed when False).
        finite: ``fn``'s float outputs are finite for every design by contract (masked
            rows are 0, never NaN): a stored chunk holding a NaN or an infinity is then
            corrupt and recomputed, and a computed one raises ValueError.
        n: the number of designs N: required when ``designs`` is a function; with a
            batch, None or the batch's size.

    Returns:
        :class:`SweepResult` with ``outputs`` as NumPy arrays of leading size N (each
        allocated once and filled chunk by chunk).

    Raises:
        ValueError: bad arguments, a store of another configuration, a designs function
            that returns other rows than asked for, or (``finite``) a non-finite output
            of ``fn``.

    Example:
        >>> import numpy as np
        >>> r = run_sweep(lambda d: {"sq": d["x"] ** 2}, {"x": np.arange(10.0)}, chunk=4,
        ...           progress=False)
        >>> r.outputs["sq"][:4].tolist(), r.n
        ([0.0, 1.0, 4.0, 9.0], 10)
        >>> lazy = run_sweep(lambda d: {"sq": d["x"] ** 2}, lambda a, b: {"x": np.arange(a, b)},
        ...                  n=10, chunk=4, progress=False)
        >>> lazy.outputs["sq"].tolist()[-2:]
        [64, 81]
    """
    if chunk < 1:
        raise ValueError(f"chunk must be >= 1 (valid range [1, inf)), got {chunk}")
    rows, n = _rows_of(designs, n)
    mesh = make_mesh() if mesh is None else mesh
    axis = mesh.axis_names[0]
    n_dev = mesh.size
    chunk = min(int(chunk), n)
    chunk = -(-chunk // n_dev) * n_dev
    sharding = NamedSharding(mesh, PartitionSpec(axis))
    if batch_size is not None and batch_size < 1:
        raise ValueError(f"batch_size must be None or >= 1, got {batch_size}")
    batched = _batched(fn, batch_size, sharding)
    starts = list(range(0, n, chunk))
    sizes = [min(chunk, n - s) for s in starts]

    def fetch(j):
        """The designs of chunk ``j`` on the host (``sizes[j]`` rows, not padded)."""
        s, m = starts[j], sizes[j]
        part = jax.tree_util.tree_map(np.asarray, rows(s, s + m))
        got = sorted({np.shape(x)[0] if np.ndim(x) else 0 for x in jax.tree_util.tree_leaves(part)})
        if got != [m]:
            raise ValueError(
                f"designs({s}, {s + m}) must give {m} rows on every leaf, got leading sizes {got}"
            )
        return part

    def put(part):
        """A chunk's host designs on the mesh, the last chunk padded to ``chunk`` rows."""

        def take(x):
            if x.shape[0] < chunk:  # pad the last chunk with copies of its last row
                x = np.concatenate([x, np.repeat(x[-1:], chunk - x.shape[0], axis=0)], axis=0)
            return _put(np.ascontiguousarray(x), sharding)

        return jax.tree_util.tree_map(take, part)

    def digest(part) -> str:
        return digest_arrays({str(k): x for k, x in enumerate(jax.tree_util.tree_leaves(part))})

    # open the store before fetching, compiling or announcing anything: a refused folder
    # fails first
    chunks = None
    if store is not None:
        chunks = store(len(starts), overwrite=True) if overwrite else store(len(starts))
    _announce()
    t0 = time.perf_counter()
    host0 = fetch(0)
    first = put(host0)
    named, out_tree = jax.tree_util.tree_flatten_with_path(jax.eval_shape(batched, first))
    names = [jax.tree_util.keystr(path) or "output" for path, _ in named]
    specs = [leaf for _, leaf in named]
    t_spec = time.perf_counter() - t0

    # the outputs, allocated once; chunk j fills rows [starts[j], starts[j] + sizes[j])
    outputs = [np.empty((n, *leaf.shape[1:]), leaf.dtype) for leaf in specs]

    def fill(j, leaves):
        for out, x in zip(outputs, leaves, strict=True):
            out[starts[j] : starts[j] + sizes[j]] = x

    todo = list(range(len(starts)))
    if chunks is not None:  # the stored chunks that pass every check are used as they are
        todo = []
        for j, m in enumerate(sizes):
            expect = {
                str(k): jax.ShapeDtypeStruct((m, *leaf.shape[1:]), leaf.dtype)
                for k, leaf in enumerate(specs)
            }

            def inputs(j=j):  # fetched and hashed only if the store has a chunk j to check
                return digest(host0 if j == 0 else fetch(j))

            done = chunks.load(j, expect, inputs=inputs, finite=finite)
            if done is None:
                todo.append(j)
            else:
                fill(j, [done[str(k)] for k in range(len(specs))])
        resumed = len(starts) - len(todo)
        if resumed:
            where = getattr(chunks, "root", chunks)
            print(f"resumed: {resumed} of {len(starts)} chunks from {where}", file=sys.stderr)
    t0 = time.perf_counter()
    compiled = batched.lower(first).compile() if todo else None
    if 0 not in todo:
        host0 = first = None  # the host holds the designs of the chunk in flight only
    compile_s = t_spec + time.perf_counter() - t0

    bar = None
    if progress:
        bar = tqdm(total=n, desc=desc, unit="design", unit_scale=True)
        bar.update(n - sum(sizes[j] for j in todo))
    t1 = time.perf_counter()

    def collect(pending):
        out, j, inputs = pending
        leaves = [np.asarray(x)[: sizes[j]] for x in jax.tree_util.tree_leaves(_fetch(out))]
        if finite:
            for name, x in zip(names, leaves, strict=True):
                if np.issubdtype(x.dtype, np.inexact) and not np.all(np.isfinite(x)):
                    raise ValueError(
                        f"{desc}: output {name} of chunk {j} (designs {starts[j]} to "
                        f"{starts[j] + sizes[j] - 1}) is not finite, but the sweep's "
                        "outputs are finite by contract"
                    )
        fill(j, leaves)
        if chunks is not None:  # a resume point: the chunk is on disk before we go on
            chunks.save(j, {str(k): v for k, v in enumerate(leaves)}, inputs=inputs)
        if bar is not None:
            bar.update(sizes[j])

    pending = None
    for j in todo:
        part = host0 if j == 0 else fetch(j)
        inputs = digest(part) if chunks is not None else None
        out = compiled(first if j == 0 else put(part))  # async dispatch
        part = host0 = first = None
        if pending is not None:
            collect(pending)  # copy the previous chunk back while this one runs
        pending = (out, j, inputs)
    if pending is not None:
        collect(pending)
    if bar is not None:
        bar.close()
    run_s = time.perf_counter() - t1
    resumed = len(starts) - len(todo)
    result = jax.tree_util.tree_unflatten(out_tree, outputs)
    return SweepResult(result, n, n_dev, chunk, compile_s, run_s, resumed)


def _rows_of(designs, n):
    """``(rows, n)``: ``rows(start, stop)`` gives those rows of ``designs`` (a batch or a
    designs function, see :func:`run_sweep`), and ``n`` is the number of designs."""
    if callable(designs):
        if n is None:
            raise ValueError("n: the number of designs is required when designs is a function")
        n = operator.index(n)
        rows = designs
    else:
        host = jax.tree_util.tree_map(np.asarray, designs)
        size = _batch_size(host)
        if n is not None and operator.index(n) != size:
            raise ValueError(f"n = {n}, but the batch of designs holds {size}")
        n = size

        def rows(start, stop):
            return jax.tree_util.tree_map(lambda x: x[start:stop], host)

    if n < 1:
        raise ValueError("designs: the batch is empty (need N >= 1)")
    return rows, n


#: Callbacks of :func:`announce_start` that no sweep has called yet (innermost last).
_ANNOUNCE: contextvars.ContextVar[tuple] = contextvars.ContextVar("ojax_announce", default=())


@contextlib.contextmanager
def announce_start(callback: Callable[[], object]):
    """Inside the block, the first :func:`run_sweep` calls ``callback()`` once its store is open.

    The call comes after the chunk store has accepted its folder (a folder it refuses
    raises before) and before any design is fetched or anything compiled, e.g. a console
    script's note of the work ahead, which a refused folder then never prints. No sweep
    in the block: no call.

    Arguments:
        callback: a function of no arguments.

    Example:
        >>> import numpy as np
        >>> with announce_start(lambda: print("sweeping")):
        ...     r = run_sweep(lambda d: d * 2, np.arange(3.0), progress=False)
        sweeping
    """
    cell = [callback]
    token = _ANNOUNCE.set((*_ANNOUNCE.get(), cell))
    try:
        yield
    finally:
        _ANNOUNCE.reset(token)


def _announce() -> None:
    for cell in _ANNOUNCE.get():
        if cell:
            cell.pop()()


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
