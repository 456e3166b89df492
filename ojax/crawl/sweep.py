"""The crawl design sweep: random designs in a box, objectives by :func:`crawl_objectives`,
run through the generic chunked/sharded driver :func:`ojax.sweep.run_sweep`.

Objectives: stride per cycle (maximize) and vertical sway (minimize), under the envelope
(Fig. 5) and the model's own feasibility (beta converged, both feet in contact);
infeasible designs are masked and counted. The designs are drawn chunk by chunk from
their place in the random stream (:func:`sample_designs`) and the result's designs are
columns drawn on demand (:class:`SampleColumn`): the host never holds the whole sample.
"""

from __future__ import annotations

import dataclasses
from functools import lru_cache, partial
from typing import NamedTuple

import jax
import numpy as np

from ojax.crawl.dynamics import DEFAULT_ACTUATION, Actuation, CrawlObjectives, crawl_objectives
from ojax.crawl.geometry import REAR_READINGS, check_rear
from ojax.design import CrawlDesign
from ojax.sweep.config import Param
from ojax.sweep.runner import pareto_mask, run_sweep
from ojax.sweep.store import ChunkStore

_MM = 1e-3
#: Lower corner of the sweep box (SI). Mass fixed at the paper's 0.1 kg; friction
#: coefficients span the paper's {0.1, ..., 0.5}.
SWEEP_LO = CrawlDesign(
    *(
        np.float32(v)
        for v in (5 * _MM, 5 * _MM, 4 * _MM, 1 * _MM) * 2 + (30 * _MM, 0.1) + (0.1,) * 4
    )
)
#: Upper corner of the sweep box (SI).
SWEEP_HI = CrawlDesign(
    *(
        np.float32(v)
        for v in (30 * _MM, 25 * _MM, 20 * _MM, 8 * _MM) * 2 + (100 * _MM, 0.1) + (0.5,) * 4
    )
)

#: Design fields in table order.
FIELDS = tuple(f.name for f in dataclasses.fields(CrawlDesign))


class CrawlSweep(NamedTuple):
    """Result of :func:`run_crawl_sweep` (NumPy arrays of leading size N).

    Attributes:
        designs: :class:`ojax.CrawlDesign` of (N,) columns drawn on demand
            (:class:`SampleColumn`: ``column[i]``, ``column[a:b]`` or ``column[indices]``
            draw those rows only, ``np.asarray(column)`` the whole column).
        objectives: :class:`ojax.CrawlObjectives` of (N,) arrays (0 where infeasible).
        pareto: (N,) bool, the stride/sway Pareto front among feasible designs.
        n: designs evaluated.
        n_feasible: feasible designs.
        n_devices, chunk, compile_s, run_s: see :class:`ojax.sweep.SweepResult`.
    """

    designs: CrawlDesign
    objectives: CrawlObjectives
    pareto: np.ndarray
    n: int
    n_feasible: int
    n_devices: int
    chunk: int
    compile_s: float
    run_s: float


@lru_cache(maxsize=16)
def _objective_fn(theta0: float, theta1: float, n_half: int, period: float, solver, rear):
    """:func:`crawl_objectives` of one actuation (float32, as the designs) and reading: one
    function object per setting, so that another sweep of it reuses its compiled program."""
    act32 = Actuation(np.float32(theta0), np.float32(theta1), n_half, np.float32(period))
    return partial(crawl_objectives, actuation=act32, solver=solver, rear=rear)


def run_crawl_sweep(
    n_designs: int = 1_000_000,
    *,
    chunk: int = 65536,
    seed: int = 0,
    actuation: Actuation = DEFAULT_ACTUATION,
    lo: CrawlDesign = SWEEP_LO,
    hi: CrawlDesign = SWEEP_HI,
    mesh=None,
    progress: bool = True,
    solver: str = "newton",
    rear: str = "mirror",
    store_dir=None,
    overwrite: bool = False,
) -> CrawlSweep:
    """Sweep ``n_designs`` random designs (uniform in the box ``[lo, hi]``).

    Arguments:
        n_designs: number of designs (>= 1).
        chunk: designs per jitted chunk.
        seed: seed of the design sample: the sample of :func:`ojax.uniform_batch`, drawn
            chunk by chunk (:func:`sample_designs`).
        actuation: :class:`ojax.crawl.Actuation` (validated: ``0 <= theta0 < theta1 <=
            1.5`` rad, ``n_half >= 2``, ``period > 0`` s).
        lo, hi: the sweep box.
        mesh: device mesh (default all devices).
        progress: tqdm bar.
        solver: beta solver, ``"newton"`` (default) or ``"closed"`` (see :func:`ojax.body_state`).
        rear: reading of Eqs. 15-16, ``"mirror"`` (default) or ``"printed"`` (see
            :func:`ojax.crawl.cog_offsets`).
        store_dir: folder of finished chunks (:class:`ojax.sweep.ChunkStore`): the
            sweep then resumes from its last finished chunk when run again.
        overwrite: with ``store_dir``, delete its manifest and chunks and start afresh
            (a folder of another configuration is then taken over).

    Returns:
        :class:`CrawlSweep`. The host never holds the whole sample: the sweep draws it
        chunk by chunk and its ``designs`` draw the rows asked for; the objectives (a few
        scalars per design) are held whole.

    Example:
        >>> r = run_crawl_sweep(2000, chunk=1000, progress=False)
        >>> r.n, 0 < r.n_feasible < r.n
        (2000, True)
    """
    actuation.validate()
    if solver not in ("newton", "closed"):
        raise ValueError(f"solver must be 'newton' or 'closed', got {solver!r}")
    check_rear(rear)
    designs = design_sample(lo, hi, n_designs, seed)  # checks the box and n_designs
    theta0, theta1, n_half, period = actuation
    fn = _objective_fn(float(theta0), float(theta1), int(n_half), float(period), solver, rear)
    store = None
    if store_dir is not None:
        key = dict(n_designs=n_designs, chunk=chunk, seed=seed, theta0=theta0, theta1=theta1,
                   n_half=n_half, period=period, solver=solver, rear=rear,
                   lo=[float(x) for x in jax.tree_util.tree_leaves(lo)],
                   hi=[float(x) for x in jax.tree_util.tree_leaves(hi)],
                   n_devices=len(jax.devices()) if mesh is None else mesh.size)  # fmt: skip

        def store(n_chunks, overwrite=False):
            return ChunkStore(store_dir, key, n_chunks, overwrite=overwrite)

    res = run_sweep(
        fn, partial(sample_designs, lo, hi, n_designs, seed), n=n_designs, chunk=chunk,
        mesh=mesh, progress=progress, desc="crawl sweep", store=store,
        overwrite=overwrite and store is not None, finite=True,
    )  # fmt: skip
    obj = res.outputs
    pareto = pareto_mask(obj.stride, obj.sway, obj.feasible)
    return CrawlSweep(
        designs=designs,
        objectives=obj,
        pareto=pareto,
        n=res.n,
        n_feasible=int(np.sum(obj.feasible)),
        n_devices=res.n_devices,
        chunk=res.chunk,
        compile_s=res.compile_s,
        run_s=res.run_s,
    )


def sample_designs(lo, hi, n: int, seed: int = 0, start: int = 0, stop=None, *, block=65536):
    """Rows ``[start, stop)`` of ``ojax.uniform_batch(lo, hi, n, seed)``, bit for bit.

    The sample is drawn ``block`` rows at a time, each block straight from its place in
    the random stream (NumPy's PCG64, advanced to the block's first draw), so the host
    holds the float64 draws of one block only and any block can be drawn on its own:
    rows ``[a, b)`` depend on ``(lo, hi, n, seed, a, b)`` alone, whatever the chunking.

    Arguments:
        lo, hi: pytrees of the same structure (e.g. two :class:`ojax.CrawlDesign`), hi >= lo.
        n: size of the whole sample (>= 1); ``seed``: its random seed.
        start, stop: the rows to draw (default all: ``[0, n)``).
        block: rows drawn at a time (>= 1).

    Returns:
        A pytree like ``lo`` with leaves of shape (stop - start, *leaf_shape), lo's dtype.
    """
    stop = n if stop is None else stop
    columns = design_sample(lo, hi, n, seed, block=block)
    if not 0 <= start <= stop <= n:
        raise ValueError(f"rows [{start}, {stop}) of {n} in blocks of {block}: out of range")
    return jax.tree_util.tree_map(lambda c: c.rows(start, stop), columns)


def design_sample(lo, hi, n: int, seed: int = 0, *, block: int = 65536):
    """The sample ``ojax.uniform_batch(lo, hi, n, seed)`` as columns drawn on demand.

    Arguments:
        lo, hi: pytrees of the same structure (e.g. two :class:`ojax.CrawlDesign`), hi >= lo.
        n: size of the sample (>= 1); ``seed``: its random seed.
        block: rows drawn at a time (>= 1), see :func:`sample_designs`.

    Returns:
        A pytree like ``lo`` whose leaves are :class:`SampleColumn` of shape
        (n, *leaf_shape): indexing one draws those rows only, bit-identical to the same
        rows of ``uniform_batch``.
    """
    if n < 1:
        raise ValueError(f"n_designs must be >= 1 (valid range [1, inf)), got {n}")
    if block < 1:
        raise ValueError(f"block must be >= 1, got {block}")
    lo_l, tree = jax.tree_util.tree_flatten(lo)
    hi_l = jax.tree_util.tree_leaves(hi)
    out, offset = [], 0  # offset: draws of the leaves before this one (uniform_batch's order)
    for a, b in zip(lo_l, hi_l, strict=True):
        a, b = np.asarray(a), np.asarray(b)
        if np.any(b < a):
            raise ValueError(f"uniform_batch: hi must be >= lo, got lo={a}, hi={b}")
        out.append(SampleColumn(a, b, n, seed, offset, block))
        offset += n * int(np.prod(a.shape, dtype=np.int64))
    return jax.tree_util.tree_unflatten(tree, out)


class SampleColumn:
    """One leaf of a random design sample (:func:`design_sample`), drawn on demand.

    ``column[i]`` (an integer), ``column[a:b]`` (a slice) and ``column[indices]`` (an
    integer array, or a boolean mask of length n) draw those rows only, at most ``block``
    rows of float64 draws at a time; ``np.asarray(column)`` draws the whole column.
    Every row is bit-identical to that row of ``uniform_batch(lo, hi, n, seed)``. Not a
    JAX type: index it (or ``np.asarray`` it) before passing rows to a jitted function.

    Arguments:
        lo, hi: the leaf's bounds (hi >= lo; lo's dtype is the column's).
        n, seed: the size and seed of the whole sample.
        offset: draws of the random stream taken by the leaves before this one.
        block: rows drawn at a time (>= 1).

    Attributes:
        shape: ``(n, *leaf_shape)``; dtype: lo's dtype; ndim: ``len(shape)``.
    """

    def __init__(self, lo, hi, n: int, seed: int, offset: int, block: int):
        self._lo, self._hi = np.asarray(lo), np.asarray(hi)
        self._seed, self._offset, self._block = seed, int(offset), int(block)
        self.shape = (int(n), *self._lo.shape)
        self.dtype = self._lo.dtype
        self.ndim = len(self.shape)

    def __len__(self) -> int:
        return self.shape[0]

    def __repr__(self) -> str:
        return f"SampleColumn(shape={self.shape}, dtype={self.dtype}, seed={self._seed})"

    def rows(self, start: int, stop: int) -> np.ndarray:
        """Rows ``[start, stop)`` (``0 <= start <= stop <= n``) as a NumPy array."""
        n, size = self.shape[0], self._lo.size
        if not 0 <= start <= stop <= n:
            raise ValueError(f"rows [{start}, {stop}) of {n}: out of range")
        a, b = self._lo, self._hi
        out = np.empty((stop - start, *a.shape), self.dtype)
        for s in range(start, stop, self._block):
            m = min(self._block, stop - s)
            bits = np.random.PCG64(self._seed)
            bits.advance(self._offset + s * size)
            u = np.random.Generator(bits).random((m, *a.shape))
            out[s - start : s - start + m] = (a + (b - a) * u).astype(self.dtype)
        return out

    def take(self, indices) -> np.ndarray:
        """The rows ``indices`` (an integer array of any shape, negatives from the end)."""
        idx = np.asarray(indices)
        n = self.shape[0]
        if idx.dtype == bool:
            if idx.shape != (n,):
                raise IndexError(f"a boolean mask needs shape ({n},), got {idx.shape}")
            idx = np.flatnonzero(idx)
        if idx.size and not np.issubdtype(idx.dtype, np.integer):
            raise IndexError(f"indices must be integers, got {idx.dtype}")
        flat = idx.astype(np.int64).ravel()
        flat = np.where(flat < 0, flat + n, flat)
        if flat.size and (flat.min() < 0 or flat.max() >= n):
            raise IndexError(f"indices out of range for {n} rows")
        out = np.empty((flat.size, *self._lo.shape), self.dtype)
        order = np.argsort(flat, kind="stable")
        ranked = flat[order]
        # one draw per block of the stream touched: rows from its first to its last index
        cuts = np.flatnonzero(np.diff(ranked // self._block)) + 1
        for group in np.split(np.arange(flat.size), cuts):
            if group.size:
                first, last = int(ranked[group[0]]), int(ranked[group[-1]])
                out[order[group]] = self.rows(first, last + 1)[ranked[group] - first]
        return out.reshape(idx.shape + self._lo.shape)

    def __getitem__(self, key):
        if isinstance(key, slice):
            start, stop, step = key.indices(self.shape[0])
            if step == 1:
                return self.rows(start, max(start, stop))
            return self.take(np.arange(start, stop, step))
        if isinstance(key, (int, np.integer)):
            i = int(key) + (self.shape[0] if key < 0 else 0)
            if not 0 <= i < self.shape[0]:
                raise IndexError(f"row {key} out of range for {self.shape[0]} rows")
            return self.rows(i, i + 1)[0]
        if isinstance(key, list) or hasattr(key, "__array__"):
            return self.take(key)
        raise TypeError(
            "a SampleColumn is indexed by an integer, a slice, or an integer or boolean "
            f"array, got {type(key).__name__}"
        )

    def __array__(self, dtype=None, copy=None):
        whole = self.rows(0, self.shape[0])
        return whole if dtype is None else whole.astype(dtype)


#: Bytes per design of the objectives (:class:`ojax.CrawlObjectives`: five float32 values
#: and five flags) and of a design (:data:`SWEEP_LO`'s leaves).
OBJECTIVE_BYTES = 5 * 4 + 5 * 1
DESIGN_BYTES = sum(np.asarray(x).nbytes for x in jax.tree_util.tree_leaves(SWEEP_LO))


#: Bytes per design of the Pareto front's work arrays at their peak (:func:`ojax.pareto_mask`:
#: float64 copies of the two objectives and up to six index or value arrays of 8 bytes).
PARETO_BYTES = 2 * 8 + 6 * 8


def sweep_footprint(n_designs: int) -> tuple[int, int]:
    """Estimated (disk, host memory) bytes of a sweep of ``n_designs`` and its result files.

    Disk: the chunk store (objectives) and ``crawl_sweep.npz`` (designs, objectives,
    Pareto mask). Memory: the objectives, the Pareto mask and the Pareto front's work
    arrays; the designs are drawn chunk by chunk and never held whole.
    """
    n = int(n_designs)
    disk = n * (DESIGN_BYTES + 2 * OBJECTIVE_BYTES + 1)
    memory = n * (OBJECTIVE_BYTES + 1 + PARETO_BYTES)
    return disk, memory


def design_row(designs: CrawlDesign, i: int) -> dict:
    """Design ``i`` of a batch (arrays or :class:`SampleColumn`) as a dict of floats (SI)."""
    return {f: float(getattr(designs, f)[i]) for f in FIELDS}


def best_designs(result: CrawlSweep, k: int = 10) -> list[dict]:
    """The ``k`` feasible designs with the largest stride, as rows (SI) with objectives."""
    obj = result.objectives
    idx = np.flatnonzero(obj.feasible)
    top = idx[np.argsort(-obj.stride[idx])[:k]]
    rows = []
    for i in top:
        row = design_row(result.designs, int(i))
        row.update(
            index=int(i),
            stride=float(obj.stride[i]),
            sway=float(obj.sway[i]),
            height=float(obj.height[i]),
            length=float(obj.length[i]),
            hold_min=float(obj.hold_min[i]),
            pareto=bool(result.pareto[i]),
        )
        rows.append(row)
    return rows


#: The friction fields of :func:`friction_finding`, in the order of :func:`_friction_sums`.
_MU = ("mu_sole_f", "mu_toe_f", "mu_sole_r", "mu_toe_r")
_FRICTION_KEYS = (
    "frac_sole_f_gt_toe_r", "frac_sole_r_gt_toe_f", "frac_both_cross", "frac_sole_f_gt_toe_f",
    "frac_sole_r_gt_toe_r", "mean_sole_minus_toe_f", "mean_sole_minus_toe_r",
)  # fmt: skip


def _friction_sums(sf, tf, sr, tr) -> np.ndarray:
    """The counts and sums behind :data:`_FRICTION_KEYS` over some designs (float64)."""
    return np.array(
        [
            np.count_nonzero(sf > tr),
            np.count_nonzero(sr > tf),
            np.count_nonzero((sf > tr) & (sr > tf)),
            np.count_nonzero(sf > tf),
            np.count_nonzero(sr > tr),
            np.sum(sf - tf, dtype=np.float64),
            np.sum(sr - tr, dtype=np.float64),
        ],
        np.float64,
    )


def friction_finding(
    result: CrawlSweep, top_fraction: float = 0.01, *, block: int = 1 << 20
) -> dict:
    """Does the sweep say that soles need more friction than toes?

    Among the feasible designs with the top ``top_fraction`` of stride, the fraction
    whose soles beat the opposite foot's toe (the pairing that decides which foot holds
    in each phase: front sole vs rear toe in phase 0, rear sole vs front toe in phase 1),
    and whose soles beat their own toe (the paper's statement), versus the same
    fractions over all feasible designs (the uniform prior gives ~0.5).

    Arguments:
        result: the sweep (its designs as arrays or :class:`SampleColumn`).
        top_fraction: the share of the feasible designs that counts as the top.
        block: designs read at a time for the fractions over all feasible designs (the
            friction columns are never held whole).

    Returns:
        dict of fractions and the mean sole - toe differences.
    """
    obj = result.objectives
    d = result.designs
    feas = np.flatnonzero(obj.feasible)
    if feas.size == 0:
        return {"n_top": 0}
    k = max(1, int(round(top_fraction * feas.size)))
    top = feas[np.argsort(-obj.stride[feas])[:k]]
    top_sums = _friction_sums(*(np.asarray(getattr(d, f)[top]) for f in _MU))
    all_sums = np.zeros(len(_FRICTION_KEYS))
    feasible = np.asarray(obj.feasible, bool)
    for s in range(0, feasible.size, block):
        m = feasible[s : s + block]
        if m.any():
            all_sums += _friction_sums(*(np.asarray(getattr(d, f)[s : s + m.size])[m] for f in _MU))

    def stats(sums, count):
        return {key: float(v / count) for key, v in zip(_FRICTION_KEYS, sums, strict=True)}

    return {"n_top": int(k), "top": stats(top_sums, k), "all_feasible": stats(all_sums, feas.size)}


def as_numpy(tree):
    """A pytree with every leaf as a NumPy array (for saving)."""
    return jax.tree_util.tree_map(np.asarray, tree)


def crawl_sweep_schema():
    """Schema of a crawl-sweep TOML file (:mod:`ojax.config`): run keys and ``range.<field>``."""

    schema = {
        "n_designs": Param("int", 1_000_000, 1, 10**9),
        "chunk": Param("int", 65536, 1, 1 << 24),
        "seed": Param("int", 0, 0, 2**31 - 1),
        "theta0": Param("float", 0.1, 0.0, 1.5),
        "theta1": Param("float", 0.5, 0.0, 1.5),
        "n_half": Param("int", 8, 2, 1024),
        "period": Param("float", 1.0, 1e-3, 1e3),
        "top_k": Param("int", 10, 1, 1000),
        "refine_k": Param("int", 4, 0, 100),
        "refine_steps": Param("int", 100, 0, 100_000),
        "solver": Param("str", "newton", choices=("newton", "closed")),
        "rear": Param("str", "mirror", choices=REAR_READINGS),
    }
    for f in FIELDS:
        lo, hi = float(getattr(SWEEP_LO, f)), float(getattr(SWEEP_HI, f))
        is_mu = f.startswith("mu_")
        schema[f"range.{f}"] = Param(
            "interval", [lo, hi], 0.0, 2.0 if is_mu else (1.0 if f == "mass" else 0.5)
        )
    return schema


def crawl_actuation(config: dict) -> Actuation:
    """The :class:`Actuation` of a validated crawl configuration (keys theta0, theta1,
    n_half, period), validated."""
    return Actuation(
        float(config["theta0"]), float(config["theta1"]), int(config["n_half"]),
        float(config["period"]),
    ).validate()  # fmt: skip


def crawl_box(config: dict) -> tuple[CrawlDesign, CrawlDesign]:
    """The sweep box (lo, hi) of a validated crawl configuration."""
    lo = CrawlDesign(**{f: np.float32(config[f"range.{f}"][0]) for f in FIELDS})
    hi = CrawlDesign(**{f: np.float32(config[f"range.{f}"][1]) for f in FIELDS})
    return lo, hi
