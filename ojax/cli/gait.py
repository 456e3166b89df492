"""``ojax gait``: plan the breaststroke (Fig. "Swimming" A, B, C) and print its values."""

from __future__ import annotations

import time
from pathlib import Path

from ojax.cli._args import QUICK_GRID, int_range, out_dir
from ojax.cli._io import note

PROG = "ojax gait"
MM = 1e3


def run(out: Path, n: int = 32) -> dict:
    """Plan the default arm's gait on an n^3 joint grid, draw Fig. "Swimming", return metrics."""
    import jax
    import numpy as np

    from ojax.arm.joint_space import workspace
    from ojax.design import ArmDesign, Fluid
    from ojax.sweep.store import save_json_atomic
    from ojax.swim.gait import plan_gait

    design = ArmDesign().validate()
    fluid = Fluid()
    note(PROG, f"planning the breaststroke on a {n}^3 joint grid (the first run compiles it) ...")
    t0 = time.perf_counter()
    plan = jax.block_until_ready(plan_gait(design, n=n, fluid=fluid))
    wall = time.perf_counter() - t0
    if not bool(plan.found):
        raise ValueError(f"--n {n}: no gait found (thrust/drag stroke missing or truncated)")
    ws = workspace(design, n)
    out = Path(out)
    fig_path = out / "fig_swimming_gait.png"
    note(PROG, f"drawing {fig_path} ...")
    from ojax.viz.gait import plot_swimming_figure  # matplotlib only when plotting

    plot_swimming_figure(ws, plan, fig_path)
    q_t = np.degrees(np.asarray(plan.thrust.q)[0])
    q_g = np.degrees(np.asarray(plan.thrust.q)[int(plan.thrust.length) - 1])
    metrics = {
        "n": n,
        "nodes": n**3,
        "thrust_strength_mm3": float(plan.thrust.strength) * MM**3,
        "drag_strength_mm3": float(plan.drag.strength) * MM**3,
        "net_strength_mm3": float(plan.net_strength) * MM**3,
        "thrust_impulse_Ns": float(plan.thrust.impulse),
        "drag_impulse_Ns": float(plan.drag.impulse),
        "thrust_nodes": int(plan.thrust.length),
        "drag_nodes": int(plan.drag.length),
        "start_q_deg": q_t.tolist(),
        "in_sweep_end_q_deg": q_g.tolist(),
        "area_range_mm2": [float(plan.area_min) * MM**2, float(plan.area_max) * MM**2],
        "plan_wall_s_incl_compile": wall,
        "figure": str(fig_path),
    }
    save_json_atomic(out / "gait.json", metrics)
    print(f"breaststroke gait of the default arm on a {n}^3 joint grid:")
    print(f"  in-sweep  : {metrics['thrust_nodes']:4d} nodes, thrust strength "
          f"{metrics['thrust_strength_mm3']:9.1f} mm^3, impulse {metrics['thrust_impulse_Ns']:.3e} N s")  # fmt: skip
    print(f"  drag back : {metrics['drag_nodes']:4d} nodes, drag strength   "
          f"{metrics['drag_strength_mm3']:9.1f} mm^3, impulse {metrics['drag_impulse_Ns']:.3e} N s")  # fmt: skip
    print(f"  start q = {np.round(q_t, 1)} deg, in-sweep end q = {np.round(q_g, 1)} deg")
    print(f"wrote {fig_path} and {out / 'gait.json'}")
    return metrics


def register(sub) -> None:
    p = sub.add_parser("gait", help="plan the breaststroke (max-thrust / min-drag strokes)")
    p.add_argument("--out", type=out_dir, default="results/gait", help="output folder")
    p.add_argument(
        "--n",
        type=int_range(3, 128, "grid points per joint"),
        default=32,
        help="grid points per joint",
    )
    p.set_defaults(func=lambda args: (run(Path(args.out), args.n), 0)[1])


def reproduce(out_dir: Path, quick: bool = False) -> dict:
    return run(out_dir, n=QUICK_GRID if quick else 32)
