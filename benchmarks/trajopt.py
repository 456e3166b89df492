"""Benchmark of the trajectory optimization (``ojax.optimize_gait`` and its batched form).

1. Time to converge for the default design (CPU), compile time reported separately,
   against a peer measured in the same run: scipy.optimize.minimize(L-BFGS-B) driving the
   same objective and gradient (the jit-compiled jax.value_and_grad) from a Python loop, to
   the same objective value.
2. Batched optimization of B designs in one vmapped call (ojax.optimize_gait_batch) against
   the same designs optimized one at a time with the same compiled single-design function
   (throughput ratio, same device, same run).

``run(quick, gpu)`` returns rows for the ``ojax bench`` table (module
:mod:`benchmarks`); ``python -m benchmarks.bench_trajopt`` runs it standalone.
"""

from __future__ import annotations

import dataclasses
import time

import jax
import jax.numpy as jnp
import numpy as np
import scipy.optimize

import ojax
from benchmarks._util import row, timeit


def perturbed_designs(B: int, seed: int = 0):
    """B valid designs: a, b, L_s, L_p, plate area scaled by U[0.8, 1.2] each."""
    rng = np.random.default_rng(seed)
    d0 = ojax.ArmDesign()
    out = []
    while len(out) < B:
        s = rng.uniform(0.8, 1.2, 5)
        d = dataclasses.replace(
            d0,
            **{
                f: np.float32(float(getattr(d0, f)) * s[i])
                for i, f in enumerate(("a", "b", "L_s", "L_p", "plate_area"))
            },
        )
        try:
            d.validate()
        except ValueError:
            continue
        out.append(d)
    return out


def stack(designs):
    return jax.tree_util.tree_map(lambda *x: jnp.stack([jnp.asarray(v) for v in x]), *designs)


def bench_converge(K: int, steps, repeats: int) -> dict:
    design = ojax.ArmDesign()
    init = ojax.trajectory_from_path(ojax.trajopt_seed_path(design), design, K)

    def run():
        return ojax.optimize_gait(design, init, steps, K=K)

    t0 = time.perf_counter()
    r = jax.block_until_ready(run())
    first = time.perf_counter() - t0
    t_run = timeit(run, repeats=repeats)
    hist = np.asarray(r.history)
    final = float(r.objective)
    # steps needed to get within 1e-4 (relative) of the final objective
    close = np.nonzero(np.abs(hist - final) <= 1e-4 * max(1.0, abs(final)))[0]
    n_conv = int(close[0]) + 1 if len(close) else len(hist)

    # peer: scipy L-BFGS-B on the same jitted value_and_grad, float64 on the host
    cfg = ojax.trajopt_config(K=K, steps=steps)
    fluid = ojax.Fluid()
    vg = jax.jit(
        jax.value_and_grad(lambda c: -ojax.swim.trajopt.objective(c, design, fluid, None, cfg)[0])
    )
    shape = init.shape

    def fun(x):
        v, g = vg(jnp.asarray(x.reshape(shape), jnp.float32))
        return float(v), np.asarray(g, np.float64).reshape(-1)

    fun(np.asarray(init, np.float64).reshape(-1))  # compile outside the timing
    target = final - 1e-4 * max(1.0, abs(final))
    reached = {}

    def scipy_run():
        best = {"t": None, "nfev": 0}
        t0 = time.perf_counter()

        def f(x):
            v, g = fun(x)
            best["nfev"] += 1
            if best["t"] is None and -v >= target:
                best["t"] = time.perf_counter() - t0
            return v, g

        res = scipy.optimize.minimize(
            f, np.asarray(init, np.float64).reshape(-1), jac=True, method="L-BFGS-B",
            options={"maxiter": 2000, "gtol": 1e-9, "ftol": 1e-15},
        )  # fmt: skip
        reached.update(best, final=-res.fun, total=time.perf_counter() - t0)
        return jnp.zeros(())

    ts = []
    for _ in range(repeats):
        scipy_run()
        ts.append(reached["t"] if reached["t"] is not None else np.nan)
    t_scipy = float(np.nanmedian(ts)) if np.any(np.isfinite(ts)) else float("nan")
    return {
        "K": K,
        "steps": list(steps),
        "first_call_s (compile + run)": first,
        "compile_s (first - run)": first - t_run,
        "run_s (median)": t_run,
        "objective": final,
        "impulse_mNs": float(r.metrics.impulse) * 1e3,
        "grad_norm": float(r.grad_norm),
        "steps_to_within_1e-4": n_conv,
        "scipy_lbfgsb_time_to_same_objective_s": t_scipy,
        "scipy_lbfgsb_final_objective": reached["final"],
        "scipy_lbfgsb_nfev": reached["nfev"],
        "ratio_scipy_over_ojax_run": t_scipy / t_run,
    }


def bench_batch(B: int, n_loop: int, K: int, steps, repeats: int) -> dict:
    designs = perturbed_designs(B)
    batch = stack(designs)
    d0 = ojax.ArmDesign()
    init = ojax.trajectory_from_path(ojax.trajopt_seed_path(d0), d0, K)

    def batched():
        return ojax.optimize_gait_batch(batch, init, steps, K=K)

    t0 = time.perf_counter()
    rb = jax.block_until_ready(batched())
    first_b = time.perf_counter() - t0
    t_b = timeit(batched, repeats=repeats)
    loop = designs[:n_loop]
    jax.block_until_ready(ojax.optimize_gait(loop[0], init, steps, K=K))  # compile

    def one_at_a_time():
        return [ojax.optimize_gait(d, init, steps, K=K) for d in loop]

    t_l = timeit(one_at_a_time, repeats=max(1, repeats // 2))
    per_design_loop = t_l / n_loop
    rl = one_at_a_time()
    err = max(abs(float(rb.objective[i]) - float(rl[i].objective)) for i in range(n_loop))
    return {
        "designs": B,
        "loop_designs_timed": n_loop,
        "batched_first_call_s": first_b,
        "batched_s (median)": t_b,
        "batched_designs_per_s": B / t_b,
        "loop_s_per_design": per_design_loop,
        "loop_designs_per_s": 1.0 / per_design_loop,
        "throughput_ratio_batched_over_loop": (B / t_b) * per_design_loop,
        "max_abs_objective_diff_batch_vs_loop": err,
        "impulse_mNs_median": float(np.median(np.asarray(rb.metrics.impulse))) * 1e3,
        "converged_fraction": float(np.mean(np.asarray(rb.converged))),
    }


def run(quick: bool = False, gpu: bool = False, designs=None, n_loop=None, K: int = 3,
        repeats: int = 3, details: dict | None = None) -> list[dict]:  # fmt: skip
    """Both benchmarks; rows for the suite table (``details`` receives the raw numbers)."""
    B = designs or (256 if gpu else (8 if quick else 32))
    n_loop = n_loop or (32 if gpu else (4 if quick else 8))
    steps = (60, 30) if quick else (200, 100)
    conv = bench_converge(K, steps, repeats)
    # a smoke run (--quick) skips the batch: one compilation instead of two
    bat = None if quick and designs is None else bench_batch(B, min(n_loop, B), K, steps, repeats)
    if details is not None:
        details.update(converge=conv, batch=bat)
    case = f"default arm, K={K}, {steps[0]} Adam + {steps[1]} L-BFGS"
    out = [
        row("trajopt", case, "time to converge (s)", conv["run_s (median)"],
            "scipy L-BFGS-B, same jitted value_and_grad, host loop",
            conv["scipy_lbfgsb_time_to_same_objective_s"], higher_is_better=False,
            compile_s=conv["compile_s (first - run)"],
            notes=f"{conv['steps_to_within_1e-4']} steps to 1e-4 of the final objective"),
    ]  # fmt: skip
    if bat is not None:
        out.append(
            row("trajopt", f"{B} designs, one vmapped call vs one at a time", "designs/s",
                bat["batched_designs_per_s"], "one design at a time (same compiled optimizer)",
                bat["loop_designs_per_s"],
                compile_s=bat["batched_first_call_s"] - bat["batched_s (median)"],
                notes=f"loop timed on {bat['loop_designs_timed']} designs")
        )  # fmt: skip
    return out
