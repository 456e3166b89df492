"""The crawl experiment behind ``ojax sweep crawl``: the design sweep, its best designs, the
friction finding and the gradient refinement of the best designs, as data.

Computation only: :func:`crawl_experiment` returns the results and their JSON-able
metrics; the command (:mod:`ojax.cli.sweep`) writes the files and draws the figures.
"""

from __future__ import annotations

import time
from typing import NamedTuple

import jax
import numpy as np

from ojax.crawl.dynamics import DEFAULT_ACTUATION, Actuation
from ojax.crawl.refine import Refinement, refine_designs
from ojax.crawl.sweep import (
    FIELDS,
    SWEEP_HI,
    SWEEP_LO,
    CrawlSweep,
    best_designs,
    design_row,
    friction_finding,
    run_crawl_sweep,
)
from ojax.design import CrawlDesign


class CrawlExperiment(NamedTuple):
    """Result of :func:`crawl_experiment`.

    Attributes:
        sweep: the :class:`ojax.CrawlSweep`.
        refinement: the :class:`ojax.Refinement` of the best designs, or None (none
            refined: ``refine_k == 0`` or no feasible design).
        metrics: JSON-able summary: counts (with the infeasible ones by reason), timings,
            the actuation, the best-design table, the friction finding and the refinement.
    """

    sweep: CrawlSweep
    refinement: Refinement | None
    metrics: dict


def sweep_arrays(sweep: CrawlSweep) -> dict:
    """The arrays of a sweep by name: ``design_<field>``, ``obj_<objective>``, ``pareto``.

    The designs are the sweep's own columns as they are (arrays, or
    :class:`ojax.crawl.sweep.SampleColumn` drawn on demand: read them in row blocks to
    keep the host from holding a whole column); the others are NumPy arrays.
    """
    arrays = {f"design_{f}": getattr(sweep.designs, f) for f in FIELDS}
    arrays.update({f"obj_{k}": np.asarray(v) for k, v in sweep.objectives._asdict().items()})
    arrays["pareto"] = np.asarray(sweep.pareto)
    return arrays


def crawl_experiment(
    n_designs: int = 1_000_000,
    *,
    chunk: int = 65536,
    seed: int = 0,
    actuation: Actuation = DEFAULT_ACTUATION,
    top_k: int = 10,
    refine_k: int = 4,
    refine_steps: int = 100,
    progress: bool = True,
    solver: str = "newton",
    rear: str = "mirror",
    lo: CrawlDesign = SWEEP_LO,
    hi: CrawlDesign = SWEEP_HI,
    store_dir=None,
    overwrite: bool = False,
) -> CrawlExperiment:
    """Crawl sweep, best-design table, friction finding and refinement of the best designs.

    Arguments:
        n_designs, chunk, seed, actuation, solver, rear, lo, hi, store_dir, overwrite,
            progress: the sweep, see :func:`ojax.run_crawl_sweep` (``rear`` also for the
            refinement).
        top_k: rows of the best-design table (:func:`ojax.best_designs`).
        refine_k: the best designs to refine by Adam inside the box ``[lo, hi]`` (0: none).
        refine_steps: Adam steps of the refinement (:func:`ojax.refine_designs`).

    Returns:
        :class:`CrawlExperiment`.
    """
    t0 = time.perf_counter()
    r = run_crawl_sweep(
        n_designs, chunk=chunk, seed=seed, actuation=actuation, progress=progress,
        solver=solver, rear=rear, lo=lo, hi=hi, store_dir=store_dir, overwrite=overwrite,
    )  # fmt: skip
    obj = r.objectives
    table = best_designs(r, top_k)
    refinement, ref_metrics = None, None
    if refine_k > 0 and r.n_feasible > 0:
        idx = np.array([row["index"] for row in table[:refine_k]])
        start = jax.tree_util.tree_map(lambda x: np.asarray(x[idx]), r.designs)
        refinement = refine_designs(
            start, lo, hi, steps=refine_steps, actuation=actuation, rear=rear
        )
        ref_metrics = {
            "steps": refine_steps,
            "stride0_mm": (refinement.stride0 * 1e3).tolist(),
            "stride_mm": (refinement.stride * 1e3).tolist(),
            "feasible": refinement.feasible.tolist(),
            "improved": bool(
                np.all(refinement.stride >= refinement.stride0)
                and np.any(refinement.stride > refinement.stride0)
            ),
            "designs": [design_row(refinement.designs, k) for k in range(len(idx))],
        }
    metrics = {
        "n_designs": r.n,
        "n_feasible": r.n_feasible,
        "n_infeasible": r.n - r.n_feasible,
        "n_pareto": int(r.pareto.sum()),
        "n_infeasible_by_reason": {
            "beta_not_converged": int(np.sum(~obj.converged)),
            "lift_off_or_end_below_ground": int(np.sum(obj.converged & ~obj.contact)),
            "outside_envelope": int(np.sum(obj.converged & ~obj.in_envelope)),
            "invalid_parameters": int(np.sum(~obj.valid)),
        },
        "n_devices": r.n_devices,
        "chunk": r.chunk,
        "compile_s": r.compile_s,
        "sweep_s": r.run_s,
        "designs_per_s": r.n / r.run_s,
        "actuation": {
            k: float(v) if k != "n_half" else int(v) for k, v in actuation._asdict().items()
        },
        "solver": solver,
        "rear": rear,
        "best": table,
        "friction_finding": friction_finding(r),
        "refinement": ref_metrics,
        "total_s": time.perf_counter() - t0,
        "backend": jax.default_backend(),
    }
    return CrawlExperiment(sweep=r, refinement=refinement, metrics=metrics)
