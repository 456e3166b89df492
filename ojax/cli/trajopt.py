"""``ojax trajopt``: smooth stroke optimization beside the A* gait, co-design, figures, GIF."""

from __future__ import annotations

import time
from pathlib import Path
from typing import TYPE_CHECKING, NamedTuple

import ojax
from ojax.cli._args import QUICK_GRID, QUICK_K, QUICK_STEPS, int_range, out_dir
from ojax.cli._io import note

if TYPE_CHECKING:  # annotations only: the models are imported where they run
    import numpy as np

    from ojax.design import ArmDesign

PROG = "ojax trajopt"


# ------------------------------------------------------------- samples of the figures
def stroke_samples(coef, design, fluid=None, period=None, m: int = 200) -> dict:
    """Per-sample t (s), q (rad), position (m), A_p (m^2), F_y (N) of a smooth stroke
    (exact jvp velocities); ``period`` (s) defaults to ``DEFAULT_PERIOD``."""
    import jax.numpy as jnp
    import numpy as np

    from ojax.arm.hydro import projected_area_from_normal
    from ojax.design import Fluid
    from ojax.swim.paddle import paddle_force, paddle_state
    from ojax.swim.trajectory import DEFAULT_PERIOD, evaluate, time_grid

    fluid = Fluid() if fluid is None else fluid
    period = DEFAULT_PERIOD if period is None else period
    tr = evaluate(coef, time_grid(m, period, jnp.result_type(coef)), design, period)
    st = paddle_state(tr.q, tr.qd, design)
    F = np.asarray(paddle_force(st.velocity, st.normal, design, fluid))
    return {
        "t": np.asarray(tr.t),
        "q": np.asarray(tr.q),
        "position": np.asarray(st.position),
        "area": np.asarray(projected_area_from_normal(st.normal, design.plate_area)),
        "Fy": F[:, 1],
    }


def polyline_samples(q_path, design, fluid=None, period=None, m: int = 400) -> dict:
    """Samples of a closed grid polyline run at constant joint speed (as
    :func:`ojax.polyline_metrics`): q interpolated at m even times, q_dot the segment's
    constant joint velocity (corners are not smoothed); ``period`` as
    :func:`stroke_samples`."""
    import jax.numpy as jnp
    import numpy as np

    from ojax.arm.hydro import projected_area_from_normal
    from ojax.design import Fluid
    from ojax.swim.paddle import paddle_force, paddle_state
    from ojax.swim.trajectory import DEFAULT_PERIOD, path_times

    fluid = Fluid() if fluid is None else fluid
    period = DEFAULT_PERIOD if period is None else period
    q_path = np.asarray(q_path, dtype=np.float64)
    if np.allclose(q_path[0], q_path[-1]):
        q_path = q_path[:-1]
    loop = np.concatenate([q_path, q_path[:1]])
    tp = np.concatenate([path_times(q_path, period), [period]])
    t = (np.arange(m) + 0.5) * (period / m)
    seg = np.clip(np.searchsorted(tp, t, side="right") - 1, 0, len(q_path) - 1)
    u = ((t - tp[seg]) / (tp[seg + 1] - tp[seg]))[:, None]
    q = loop[seg] + u * (loop[seg + 1] - loop[seg])
    qd = (loop[seg + 1] - loop[seg]) / (tp[seg + 1] - tp[seg])[:, None]
    st = paddle_state(jnp.asarray(q), jnp.asarray(qd), design)
    F = np.asarray(paddle_force(st.velocity, st.normal, design, fluid))
    return {
        "t": t,
        "q": q,
        "position": np.asarray(st.position),
        "area": np.asarray(projected_area_from_normal(st.normal, design.plate_area)),
        "Fy": F[:, 1],
    }


def arm_points(q, design: ArmDesign) -> np.ndarray:
    """(7, 3) frame origins of the arm (base, then after each DH row of Table 2) (m)."""
    import jax.numpy as jnp
    import numpy as np

    from ojax.arm.kinematics import arm_dh_table, dh_transform

    table = np.asarray(arm_dh_table(jnp.asarray(q), design))
    links = np.asarray(dh_transform(table[:, 0], table[:, 1], table[:, 2], table[:, 3]))
    T = np.eye(4)
    pts = [T[:3, 3].copy()]
    for L in links:
        T = T @ L
        pts.append(T[:3, 3].copy())
    return np.array(pts)


class StrokeFrames(NamedTuple):
    """The frames of :func:`ojax.viz.trajopt.animate_stroke` (SI units).

    Attributes:
        t: (F,) time of each frame (s).
        chain: (F, 7, 3) arm frame origins (:func:`arm_points`) (m).
        pose: (F, 4, 4) paddle pose (:func:`ojax.arm_fk`; x_end is the plate normal).
        plate_side: side of the square plate of area ``design.plate_area`` (m).
    """

    t: np.ndarray
    chain: np.ndarray
    pose: np.ndarray
    plate_side: float


def stroke_frames(coef, design: ArmDesign, period=None, frames: int = 30) -> StrokeFrames:
    """``frames`` evenly timed frames of one stroke cycle: the DH chain of Eqs. 19-21
    (``period`` as :func:`stroke_samples`)."""
    import jax.numpy as jnp
    import numpy as np

    from ojax.arm.kinematics import arm_fk
    from ojax.swim.trajectory import DEFAULT_PERIOD, evaluate, time_grid

    period = DEFAULT_PERIOD if period is None else period
    tr = evaluate(coef, time_grid(frames, period, jnp.result_type(coef)), design, period)
    q = np.asarray(tr.q)
    return StrokeFrames(
        t=np.asarray(tr.t),
        chain=np.stack([arm_points(qi, design) for qi in q]),
        pose=np.asarray(arm_fk(jnp.asarray(q), design)),
        plate_side=float(np.sqrt(float(design.plate_area))),
    )


def astar_cycle(design: ArmDesign, n: int):
    """The A* cycle of :func:`ojax.plan_gait` (if that planner is installed), else a seed."""
    from ojax.swim.compare import gait_cycle_path, gait_end_point, seed_path

    plan_gait = getattr(ojax, "plan_gait", None)
    if plan_gait is None:
        return seed_path(design, n), None, "seed (ojax.plan_gait unavailable)"
    plan = plan_gait(design, n=n)
    if not bool(plan.found):
        raise ValueError(f"n: A* found no gait on the {n}^3 grid; try another n in [4, 64]")
    return gait_cycle_path(plan), gait_end_point(plan), f"A* (ojax.plan_gait, n={n})"


def run(
    out: Path, n: int = 21, K: int = 3, steps=(200, 100), design_steps: int = 8, gif: bool = True,
    paper_K: int = 10, fixed_length: bool = True, gif_frames: int = 30,
) -> dict:  # fmt: skip
    """Compare, optimize, differentiate and plot for the default design; return metrics.
    ``gif_frames``: frames of the stroke's GIF (one cycle)."""
    import numpy as np

    from ojax.design import ArmDesign, Fluid
    from ojax.sweep.store import save_json_atomic, save_npz_atomic
    from ojax.swim.codesign import DESIGN_FIELDS, design_gradient, improve_design
    from ojax.swim.compare import compare_with_astar, comparison_table
    from ojax.swim.trajopt import make_config

    out = Path(out)
    design, fluid = ArmDesign().validate(), Fluid().validate()
    note(PROG, f"planning the A* gait on a {n}^3 joint grid ...")
    t0 = time.perf_counter()
    q_path, q_end, source = astar_cycle(design, n)
    t_plan = time.perf_counter() - t0
    note(PROG, f"optimizing two strokes, K = {K} harmonics ({steps[0]} Adam + {steps[1]} L-BFGS "
         "steps each; the first run compiles them) ...")  # fmt: skip
    t0 = time.perf_counter()
    cmp = compare_with_astar(design, q_path, fluid, q_end=q_end, K=K, steps=steps, paper_K=paper_K)
    t_opt = time.perf_counter() - t0
    table = comparison_table(cmp, fluid)
    print(f"gait source: {source}; {len(q_path)} grid vertices; planning {t_plan:.1f} s")
    print(f"{'stroke':28s} {'J (mN s)':>9s} {'thrust':>8s} {'drag':>8s} {'paper (cm^3)':>12s}")
    for key in ("astar", "astar_smooth_init", "paper_metric_pinned", "impulse_optimized"):
        r = table[key]
        print(
            f"{key:28s} {r['impulse'] * 1e3:9.3f} {r['thrust_impulse'] * 1e3:8.3f} "
            f"{r['drag_impulse'] * 1e3:8.3f} {r['paper_net'] * 1e6:12.3f}"
        )
    note(PROG, f"drawing the figures into {out} ...")
    from ojax.viz import trajopt as tp

    ws = ojax.workspace(design, 24)
    gaits = {
        "A* (grid)": polyline_samples(q_path, design, fluid),
        "A* fitted (init)": stroke_samples(ojax.trajectory_from_path(q_path, design, K), design, fluid),
        "optimized, paper metric (pinned)": stroke_samples(cmp.paper_opt.coef, design, fluid),
        "optimized, impulse": stroke_samples(cmp.impulse_opt.coef, design, fluid),
    }  # fmt: skip
    figs = {
        "workspace": tp.plot_gaits_workspace(ws, gaits, out / "fig_trajopt_workspace.png"),
        "joints": tp.plot_joint_angles(gaits, out / "fig_trajopt_joint_angles.png"),
        "force": tp.plot_cycle_force(gaits, out / "fig_trajopt_force.png"),
    }
    del figs
    files = [str(out / f) for f in ("fig_trajopt_workspace.png", "fig_trajopt_joint_angles.png")]
    files.append(str(out / "fig_trajopt_force.png"))
    if gif:
        note(PROG, f"animating {out / 'stroke.gif'} ...")
        frames = stroke_frames(cmp.impulse_opt.coef, design, frames=gif_frames)
        files.append(str(tp.animate_stroke(frames, out / "stroke.gif")))
    note(PROG, f"co-design: the gradient at the optimum, then {design_steps} design step(s) ...")
    cfg = make_config(K=K, steps=steps)
    g = design_gradient(cmp.impulse_opt.coef, design, fluid, cfg)
    grads = {
        f: {
            "dPhi_dp_envelope": float(getattr(g.d_objective, f)),
            "dJ_dp_implicit_Ns_per_unit": float(getattr(g.d_value, f)),
        }
        for f in DESIGN_FIELDS
    }
    t0 = time.perf_counter()
    loop = improve_design(design, cmp.impulse_opt.coef, fluid, cfg, steps=design_steps)
    t_loop = time.perf_counter() - t0
    J0, J1 = float(loop.value_history[0]), float(loop.value_history[-1])
    budget = {"b": 3.0, "L_s": 2.0, "L_p": 1.0}  # nominal arm length 3 b + 2 L_s + L_p fixed
    bloop = loop  # the fixed-length loop is skipped with fixed_length=False (--quick)
    if fixed_length:
        note(PROG, f"co-design at a fixed arm length ({design_steps} design step(s)) ...")
        bloop = improve_design(
            design, cmp.impulse_opt.coef, fluid, cfg, steps=design_steps, budget=budget
        )
    Jb = float(bloop.value_history[-1])
    print("co-design gradients at the optimum (dJ*/dp, N s per SI unit):")
    for f in DESIGN_FIELDS:
        print(f"  {f:10s} {grads[f]['dJ_dp_implicit_Ns_per_unit']: .4e}")
    print(
        f"design loop ({len(loop.history) - 1} steps, {t_loop:.1f} s): Phi* "
        f"{loop.history[0]:.3f} -> {loop.history[-1]:.3f}, J* {J0 * 1e3:.3f} -> {J1 * 1e3:.3f} mN s"
    )
    if fixed_length:
        print(
            f"design loop at a fixed length 3b + 2L_s + L_p: J* {J0 * 1e3:.3f} -> "
            f"{Jb * 1e3:.3f} mN s, "
            + ", ".join(f"{k} {v * 1e3:.1f} mm" for k, v in bloop.designs[-1].items())
        )
    metrics = {
        "gait_source": source,
        "grid_n": n,
        "K": K,
        "steps": list(steps),
        "period_s": cfg.period,
        "comparison": table,
        "impulse_opt_converged": bool(cmp.impulse_opt.converged),
        "impulse_opt_grad_norm": float(cmp.impulse_opt.grad_norm),
        "timings_s": {"plan": t_plan, "optimize_both": t_opt, "design_loop": t_loop},
        "design_gradients": grads,
        "design_loop": {
            "phi": [float(x) for x in loop.history],
            "impulse_Ns": [float(x) for x in loop.value_history],
            "designs": loop.designs,
            "improvement_ratio": J1 / J0 if J0 else float("nan"),
        },
        "design_loop_fixed_length": None
        if not fixed_length
        else {
            "budget_weights": budget,
            "impulse_Ns": [float(x) for x in bloop.value_history],
            "designs": bloop.designs,
            "improvement_ratio": Jb / J0 if J0 else float("nan"),
        },
        "files": files,
    }
    save_json_atomic(out / "trajopt_metrics.json", metrics)
    strokes = {"astar_q": np.asarray(q_path), "paper_coef": np.asarray(cmp.paper_opt.coef),
               "impulse_coef": np.asarray(cmp.impulse_opt.coef)}  # fmt: skip
    save_npz_atomic(out / "trajopt_strokes.npz", strokes)
    print(f"wrote {out}")
    return metrics


def register(sub) -> None:
    p = sub.add_parser("trajopt", help="gradient stroke optimization beside the A* gait")
    p.add_argument("--out", type=out_dir, default="results/trajopt", help="output folder")
    p.add_argument("--n", type=int_range(4, 64), default=21, help="A* grid points per joint")
    p.add_argument("--K", type=int_range(1, 12), default=3, help="Fourier harmonics")
    p.add_argument("--adam", type=int_range(0, 100_000), default=200, help="Adam steps")
    p.add_argument("--lbfgs", type=int_range(0, 100_000), default=100, help="L-BFGS steps")
    p.add_argument("--design-steps", type=int_range(0, 1000), default=8, help="co-design steps")
    p.add_argument("--no-gif", action="store_true", help="skip the animated GIF")
    p.set_defaults(
        func=lambda a: (
            run(Path(a.out), a.n, a.K, (a.adam, a.lbfgs), a.design_steps, not a.no_gif),
            0,
        )[1]
    )


def reproduce(out_dir: Path, quick: bool = False) -> dict:
    if quick:
        return run(
            out_dir,
            n=QUICK_GRID,
            K=QUICK_K,
            steps=QUICK_STEPS,
            design_steps=1,
            paper_K=3,
            fixed_length=False,
            gif_frames=8,
        )
    return run(out_dir)
