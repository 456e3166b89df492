"""Benchmark of the arm design sweep (workspace + planned gait per design).

CPU: the per-design cost at joint-grid resolutions n = 16, 32, 64 (designs batched with
``vmap`` in the sharded driver), against the same designs planned one at a time with the
compiled single-design function (a Python loop, the peer), same run. GPU: a 4096-design
sweep end to end (sampling, compile, run, host copy).
"""

from __future__ import annotations

import time

import jax
import numpy as np

from benchmarks._util import row
from ojax import ARM_SWEEP_SCHEMA, arm_sweep_metrics, run_sweep, sample_arm_designs, validate_config
from ojax.swim.arm_sweep import default_batch_size, design_at


def _per_design(grid: int, n_designs: int, loop_designs: int):
    cfg = validate_config(
        {"n_designs": n_designs, "grid": grid, "chunk": n_designs, "seed": 1}, ARM_SWEEP_SCHEMA
    )
    designs = sample_arm_designs(cfg)
    kw = dict(chunk=n_designs, progress=False, batch_size=default_batch_size())
    r = run_sweep(lambda d: arm_sweep_metrics(d, grid), designs, **kw)
    batched_s = r.run_s / n_designs
    one = jax.jit(lambda d: arm_sweep_metrics(d, grid))
    jax.block_until_ready(one(design_at(designs, 0)))  # compile outside the timing
    t0 = time.perf_counter()
    for i in range(loop_designs):
        jax.block_until_ready(one(design_at(designs, i)))
    loop_s = (time.perf_counter() - t0) / loop_designs
    return batched_s, loop_s, r.compile_s, int(np.sum(r.outputs.found))


def run(quick: bool = False, gpu: bool = False) -> list[dict]:
    rows = []
    if gpu:
        for n_designs, grid in ((4096, 12), (4096, 16)):
            cfg = validate_config(
                {"n_designs": n_designs, "grid": grid, "chunk": n_designs}, ARM_SWEEP_SCHEMA
            )
            t0 = time.perf_counter()
            designs = sample_arm_designs(cfg)
            r = run_sweep(lambda d, g=grid: arm_sweep_metrics(d, g), designs, chunk=n_designs,
                          progress=False, batch_size=None)  # fmt: skip
            wall = time.perf_counter() - t0
            rows.append(
                row("arm_sweep", f"{n_designs} designs, grid {grid}^3", "s end to end", wall,
                    higher_is_better=False, compile_s=r.compile_s,
                    notes=f"run {r.run_s:.2f} s; {int(np.sum(r.outputs.found))} with a gait")
            )  # fmt: skip
        return rows
    plan = [(8, 8, 4)] if quick else [(16, 64, 8), (32, 16, 4), (64, 4, 2)]
    for grid, n_designs, loop_designs in plan:
        b, lp, c, found = _per_design(grid, n_designs, loop_designs)
        rows.append(
            row("arm_sweep", f"grid {grid}^3, batch of {n_designs}", "ms / design", 1e3 * b,
                "one design at a time (jit, Python loop)", 1e3 * lp, higher_is_better=False,
                compile_s=c, notes=f"{found}/{n_designs} with a gait")
        )  # fmt: skip
    return rows
