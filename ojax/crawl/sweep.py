"""The crawl design sweep: random designs in a box, objectives by :func:`crawl_objectives`,
run through the generic chunked/sharded driver :func:`ojax.sweep.run_sweep`.

Objectives: stride per cycle (maximize) and vertical sway (minimize), under the envelope
(Fig. 5) and the model's own feasibility (beta converged, both feet in contact);
infeasible designs are masked and counted.
"""

from __future__ import annotations

import dataclasses
from functools import partial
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
        designs: :class:`ojax.CrawlDesign` of (N,) arrays.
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
        :class:`CrawlSweep`.

    Example:
        >>> r = run_crawl_sweep(2000, chunk=1000, progress=False)
        >>> r.n, 0 < r.n_feasible < r.n
        (2000, True)
    """
    actuation.validate()
    if solver not in ("newton", "closed"):
        raise ValueError(f"solver must be 'newton' or 'closed', got {solver!r}")
    check_rear(rear)
    designs = sample_designs(lo, hi, n_designs, seed, block=chunk)
    theta0, theta1, n_half, period = actuation
    act32 = Actuation(np.float32(theta0), np.float32(theta1), int(n_half), np.float32(period))
    fn = partial(crawl_objectives, actuation=act32, solver=solver, rear=rear)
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
        fn, designs, chunk=chunk, mesh=mesh, progress=progress, desc="crawl sweep", store=store,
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
    if n < 1:
        raise ValueError(f"n_designs must be >= 1 (valid range [1, inf)), got {n}")
    if not 0 <= start <= stop <= n or block < 1:
        raise ValueError(f"rows [{start}, {stop}) of {n} in blocks of {block}: out of range")
    lo_l, tree = jax.tree_util.tree_flatten(lo)
    hi_l = jax.tree_util.tree_leaves(hi)
    out, offset = [], 0  # offset: draws of the leaves before this one (uniform_batch's order)
    for a, b in zip(lo_l, hi_l, strict=True):
        a, b = np.asarray(a), np.asarray(b)
        if np.any(b < a):
            raise ValueError(f"uniform_batch: hi must be >= lo, got lo={a}, hi={b}")
        size = int(np.prod(a.shape, dtype=np.int64))
        leaf = np.empty((stop - start, *a.shape), a.dtype)
        for s in range(start, stop, block):
            m = min(block, stop - s)
            bits = np.random.PCG64(seed)
            bits.advance(offset + s * size)
            u = np.random.Generator(bits).random((m, *a.shape))
            leaf[s - start : s - start + m] = (a + (b - a) * u).astype(a.dtype)
        out.append(leaf)
        offset += n * size
    return jax.tree_util.tree_unflatten(tree, out)


#: Bytes per design of the objectives (:class:`ojax.CrawlObjectives`: five float32 values
#: and five flags) and of a design (:data:`SWEEP_LO`'s leaves).
OBJECTIVE_BYTES = 5 * 4 + 5 * 1
DESIGN_BYTES = sum(np.asarray(x).nbytes for x in jax.tree_util.tree_leaves(SWEEP_LO))


def sweep_footprint(n_designs: int) -> tuple[int, int]:
    """Estimated (disk, host memory) bytes of a sweep of ``n_designs`` and its result files.

    Disk: the chunk store (objectives) and ``crawl_sweep.npz`` (designs, objectives,
    Pareto mask). Memory: the batch of designs, the outputs per chunk and concatenated,
    and the index arrays of the best-design table.
    """
    n = int(n_designs)
    disk = n * (DESIGN_BYTES + 2 * OBJECTIVE_BYTES + 1)
    memory = n * (DESIGN_BYTES + 2 * OBJECTIVE_BYTES + 1 + 24)
    return disk, memory


def design_row(designs: CrawlDesign, i: int) -> dict:
    """Design ``i`` of a batch as a dict of floats (SI)."""
    return {f: float(np.asarray(getattr(designs, f))[i]) for f in FIELDS}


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


def friction_finding(result: CrawlSweep, top_fraction: float = 0.01) -> dict:
    """Does the sweep say that soles need more friction than toes?

    Among the feasible designs with the top ``top_fraction`` of stride, the fraction
    whose soles beat the opposite foot's toe (the pairing that decides which foot holds
    in each phase: front sole vs rear toe in phase 0, rear sole vs front toe in phase 1),
    and whose soles beat their own toe (the paper's statement), versus the same
    fractions over all feasible designs (the uniform prior gives ~0.5).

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

    def stats(ix):
        sf, tf = np.asarray(d.mu_sole_f)[ix], np.asarray(d.mu_toe_f)[ix]
        sr, tr = np.asarray(d.mu_sole_r)[ix], np.asarray(d.mu_toe_r)[ix]
        return {
            "frac_sole_f_gt_toe_r": float(np.mean(sf > tr)),
            "frac_sole_r_gt_toe_f": float(np.mean(sr > tf)),
            "frac_both_cross": float(np.mean((sf > tr) & (sr > tf))),
            "frac_sole_f_gt_toe_f": float(np.mean(sf > tf)),
            "frac_sole_r_gt_toe_r": float(np.mean(sr > tr)),
            "mean_sole_minus_toe_f": float(np.mean(sf - tf)),
            "mean_sole_minus_toe_r": float(np.mean(sr - tr)),
        }

    return {"n_top": int(k), "top": stats(top), "all_feasible": stats(feas)}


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
