"""Benchmark: self-propelled swimming rollouts per second against MJX (``ojax bench``).

Subject: :func:`ojax.swim_simulate`, ``jit(vmap(...))`` over B (design, stroke) pairs:
random arm designs of the sweep box (:func:`ojax.sample_arm_designs`) and random smooth
strokes (:func:`ojax.random_trajectory`, K = 2), the same stroke on both arms. Each
simulation integrates ``n_cycles`` periods from rest and then solves for the periodic orbit
(Newton); only the start-up run's ``n_cycles * period`` counts as simulated time, so the
throughput of ojax is a lower bound.

Peer, same run: :func:`ojax.swim_rollout` (MJX: the whole robot, blade-element paddle forces
through ``xfrc_applied`` every step, 1 ms steps), the same B strokes (sampled as a
``JointTrajectory`` of the default arm: MJX takes one design per model) over the same
``n_cycles * period`` simulated seconds.

Metric: simulated seconds per wall second, ``B * n_cycles * period / wall``. The first
call (trace + compile + run) is reported as compile time, then the median of ``repeats``
calls, each blocked on its result.
"""

from __future__ import annotations

import jax
import numpy as np

import ojax
from benchmarks._util import row, timed

#: (ojax batch, MJX batch, n_cycles, period s) per size.
SIZES = {"quick": (8, 8, 2, 1.0), "cpu": (64, 64, 2, 1.0), "gpu": (4096, 4096, 2, 1.0)}


def measure(batch: int, mjx_batch: int, n_cycles: int, period: float, repeats: int = 2) -> dict:
    """Self-propelled model vs MJX in simulated seconds per wall second (see the module)."""
    cfg = ojax.validate_config({"n_designs": batch, "grid": 4, "chunk": batch, "seed": 3},
                               ojax.ARM_SWEEP_SCHEMA)  # fmt: skip
    designs = ojax.sample_arm_designs(cfg)
    keys = jax.random.split(jax.random.PRNGKey(0), batch)
    coefs = jax.vmap(lambda k: ojax.random_trajectory(k, 2, 0.8))(keys)

    def one(c, d):
        r = ojax.swim_simulate(c, c, d, period=period, n_cycles=n_cycles)
        return r.cruise_speed, r.converged

    sim = jax.jit(jax.vmap(one))
    wall, first, (speed, conv) = timed(lambda: sim(coefs, designs), repeats)
    sim_s = batch * n_cycles * period
    res = {
        "batch": batch,
        "n_cycles": n_cycles,
        "period": period,
        "ojax_wall_s": wall,
        "ojax_compile_s": first - wall,
        "ojax_sim_s_per_s": sim_s / wall,
        "converged": int(np.sum(np.asarray(conv))),
        "finite": bool(np.all(np.isfinite(np.asarray(speed)))),
    }
    arm = ojax.ArmDesign()
    t = ojax.time_grid(100, period)
    gaits = [ojax.evaluate_trajectory(coefs[i], t, arm, period) for i in range(mjx_batch)]

    def mjx():
        return ojax.swim_rollout(gaits, arm, period=period, n_cycles=max(n_cycles, 2)).speed

    wall_m, first_m, _ = timed(mjx, repeats)
    res.update(
        mjx_batch=mjx_batch,
        mjx_wall_s=wall_m,
        mjx_compile_s=first_m - wall_m,
        mjx_sim_s_per_s=mjx_batch * max(n_cycles, 2) * period / wall_m,
    )
    return res


def rows(res: dict) -> list[dict]:
    """Suite rows from a :func:`measure` record."""
    return [
        row("selfprop", f"batch {res['batch']}, {res['n_cycles']} x {res['period']:g} s",
            "simulated s / s", res["ojax_sim_s_per_s"],
            f"MJX swim_rollout, batch {res['mjx_batch']}", res["mjx_sim_s_per_s"],
            compile_s=res["ojax_compile_s"],
            notes=f"{res['converged']}/{res['batch']} converged; MJX compile "
            f"{res['mjx_compile_s']:.1f} s")
    ]  # fmt: skip


def run(quick: bool = False, gpu: bool = False) -> list[dict]:
    """Rows for ``ojax bench``: batch 8 (quick), 64 (CPU), 4096 (GPU); MJX at the same batch."""
    size = SIZES["quick" if quick else ("gpu" if gpu else "cpu")]
    return rows(measure(*size))


__all__ = ["SIZES", "measure", "rows", "run"]
