"""Figures and numbers of the trajectory-optimization section (README / MODEL / BENCHMARKS).

* ``ojax trajopt`` on the default design (A* comparison, figures, GIF, co-design loop);
* the A* gait's paper metric against the grid resolution n (what "up to grid resolution"
  means), and the pinned smooth stroke against it;
* the co-design gradients against central finite differences of re-optimized results, in
  float64 (this script enables x64; the library never touches jax.config).

Usage:
    python experiments/fig_trajopt.py --out results/trajopt [--quick]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

import ojax  # noqa: E402
from ojax.cli.main import main as ojax_main  # noqa: E402
from ojax.sweep import save_json_atomic  # noqa: E402


def grid_study(ns, K, steps) -> list:
    d = ojax.ArmDesign().astype(jnp.float64)
    f = ojax.Fluid().astype(jnp.float64)
    rows = []
    for n in ns:
        plan = ojax.plan_gait(d, n=n, fluid=f)
        c = ojax.compare_with_astar(
            d, ojax.gait_cycle_path(plan), f, q_end=ojax.gait_end_point(plan), K=K, steps=steps
        )
        rows.append(
            {
                "n": n,
                "astar_paper_net_cm3": float(plan.net_strength) * 1e6,
                "pinned_smooth_paper_net_cm3": float(c.paper_opt.metrics.paper_net) * 1e6,
                "pinned_smooth_y_reversals": int(c.paper_opt.metrics.y_reversals),
                "astar_impulse_mNs": float(c.astar.impulse) * 1e3,
                "optimized_impulse_mNs": float(c.impulse_opt.metrics.impulse) * 1e3,
            }
        )
        print(rows[-1])
    return rows


def fd_check(K, steps) -> dict:
    d = ojax.ArmDesign().astype(jnp.float64)
    f = ojax.Fluid().astype(jnp.float64)
    cfg = ojax.trajopt_config(K=K, steps=steps)
    r = ojax.optimize_gait(d, None, steps, K=K, fluid=f)
    for _ in range(3):
        r = ojax.swim.codesign.reoptimize(r.coef, d, f, cfg, lbfgs_steps=100)
    g = ojax.design_gradient(r.coef, d, f, cfg)
    fd = ojax.swim.codesign.finite_difference_check(r.coef, d, f, cfg, lbfgs_steps=100)
    out = {"grad_norm_at_optimum": float(r.grad_norm), "fields": {}}
    for k in ojax.swim.codesign.DESIGN_FIELDS:
        env, ift = float(getattr(g.d_objective, k)), float(getattr(g.d_value, k))
        out["fields"][k] = {
            "envelope_dPhi": env,
            "fd_dPhi": fd[k][0],
            "rel_err_envelope": abs(env - fd[k][0]) / abs(fd[k][0]),
            "implicit_dJ": ift,
            "fd_dJ": fd[k][1],
            "rel_err_implicit": abs(ift - fd[k][1]) / abs(fd[k][1]),
        }
    print(out)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", default="results/trajopt")
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args()
    out = Path(a.out)
    args = ["trajopt", "--out", str(out)]
    if a.quick:
        args += ["--n", "9", "--K", "2", "--adam", "60", "--lbfgs", "30", "--design-steps", "2"]
    ojax_main(args)
    K, steps = (2, (60, 30)) if a.quick else (3, (200, 100))
    res = {
        "grid_study": grid_study([9, 15] if a.quick else [11, 21, 31], K, steps),
        "codesign_fd_check_float64": fd_check(K, steps),
    }
    save_json_atomic(out / "fig_trajopt_extra.json", res)
    print(f"wrote {out / 'fig_trajopt_extra.json'}")
    return 0


if __name__ == "__main__":
    np.set_printoptions(precision=4)
    raise SystemExit(main())
