"""Benchmark: self-propelled swimming rollouts per second against MJX (``ojax bench``).

Subjects, each ``jit(vmap(...))`` over B (design, stroke) pairs: random arm designs of the
sweep box (:func:`ojax.sample_arm_designs`) and random smooth strokes
(:func:`ojax.random_trajectory`, K = 2), the same stroke on both arms.

- rollout: :func:`ojax.rollout_cycles`, ``n_cycles`` periods from rest: the job the peer
  does.
- cruise: :func:`ojax.swim_simulate`, the same start-up run and then the Newton solve of the
  periodic orbit; only the start-up run's ``n_cycles * period`` counts as simulated time
  (the Newton iterations are extra work), so this figure is a lower bound.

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


#: Runge-Kutta steps per period of both ojax subjects (``swim_simulate``'s default, T/128).
STEPS = 128


def _inputs(batch: int):
    """B random sweep-box designs and B random K = 2 strokes (fixed seeds)."""
    cfg = ojax.validate_config({"n_designs": batch, "grid": 4, "chunk": batch, "seed": 3},
                               ojax.ARM_SWEEP_SCHEMA)  # fmt: skip
    designs = ojax.sample_arm_designs(cfg)
    keys = jax.random.split(jax.random.PRNGKey(0), batch)
    coefs = jax.vmap(lambda k: ojax.random_trajectory(k, 2, 0.8))(keys)
    return coefs, designs


def measure_ojax(batch: int, n_cycles: int, period: float, repeats: int = 2) -> dict:
    """The two ojax subjects on B (design, stroke) pairs: wall times and compile times.

    ``rollout``: :func:`ojax.rollout_cycles`, ``n_cycles`` periods from rest, the same job
    as MJX's ``swim_rollout``. ``cruise``: :func:`ojax.swim_simulate`, the same start-up run
    then the Newton solve of the periodic orbit (8 more periods with their tangents).
    """
    coefs, designs = _inputs(batch)
    body, fluid = ojax.SwimBody(), ojax.Fluid()

    def cruise(c, d):
        r = ojax.swim_simulate(c, c, d, period=period, n_cycles=n_cycles)
        return r.cruise_speed, r.converged

    def rollout(c, d):
        cs = jax.numpy.broadcast_to(c, (n_cycles,) + c.shape)
        r = ojax.rollout_cycles(cs, cs, d, body, fluid, period, STEPS)
        return r.cycle_pose[-1, 0] / (n_cycles * period), r.ok

    res = {"batch": batch, "n_cycles": n_cycles, "period": period}
    for name, f in (("rollout", rollout), ("cruise", cruise)):
        fn = jax.jit(jax.vmap(f))
        wall, first, (speed, flag) = timed(lambda fn=fn: fn(coefs, designs), repeats)
        res[name] = {
            "wall_s": wall,
            "compile_s": first - wall,
            "sim_s_per_s": batch * n_cycles * period / wall,
            "flagged": int(np.sum(np.asarray(flag))),
            "finite": bool(np.all(np.isfinite(np.asarray(speed)))),
        }
    return res


def measure(batch: int, mjx_batch: int, n_cycles: int, period: float, repeats: int = 2) -> dict:
    """Self-propelled model vs MJX in simulated seconds per wall second (see the module)."""
    res = measure_ojax(batch, n_cycles, period, repeats)
    coefs, _ = _inputs(mjx_batch)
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
    """Suite rows from a :func:`measure` record: the rollout, then the cruise."""
    peer = f"MJX swim_rollout, batch {res['mjx_batch']}"
    case = f"batch {res['batch']}, {res['n_cycles']} x {res['period']:g} s"
    ro, cr = res["rollout"], res["cruise"]
    return [
        row("selfprop", f"rollout from rest, {case}", "simulated s / s", ro["sim_s_per_s"],
            peer, res["mjx_sim_s_per_s"], compile_s=ro["compile_s"],
            notes=f"{ro['flagged']}/{res['batch']} finite; MJX compile "
            f"{res['mjx_compile_s']:.1f} s"),
        row("selfprop", f"cruise (+ Newton), {case}", "simulated s / s", cr["sim_s_per_s"],
            peer, res["mjx_sim_s_per_s"], compile_s=cr["compile_s"],
            notes=f"{cr['flagged']}/{res['batch']} converged; only the start-up run counts"),
    ]  # fmt: skip


def run(quick: bool = False, gpu: bool = False) -> list[dict]:
    """Rows for ``ojax bench``: batch 8 (quick), 64 (CPU), 4096 (GPU); MJX at the same batch."""
    size = SIZES["quick" if quick else ("gpu" if gpu else "cpu")]
    return rows(measure(*size))


__all__ = ["SIZES", "STEPS", "measure", "measure_ojax", "rows", "run"]
