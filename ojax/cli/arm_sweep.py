"""``ojax sweep arm``: the arm design sweep with planned gaits (resumable, TOML-configurable)."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from ojax.cli.sweep import register_sweep

_MM = 1e3


def contact_check_best(r, best: list[dict], k: int, grid: int) -> dict:
    """MJX contact check of the planned cycles of the ``k`` best designs (in place on ``best``).

    The MJCF geometry depends on the design, so contacts cannot be vmapped over a design
    batch; the best designs are checked one by one (same compiled MJX function: the model
    sizes do not change). Each checked row gains ``contact_free`` and ``min_distance_m``.
    """
    from ojax.mjx.contact import CATEGORIES, check_contacts
    from ojax.swim.arm_sweep import design_at
    from ojax.swim.gait import plan_gait

    n_bad = 0
    for row in best[:k]:
        d = design_at(r.designs, row["index"])
        plan = plan_gait(d, n=grid)
        L = int(plan.cycle.length)
        rep = check_contacts(np.asarray(plan.cycle.q)[: max(L, 1)], d)
        dist = np.asarray(rep.distance).min(axis=0)
        row["contact_free"] = not bool(np.asarray(rep.any).any())
        row["min_distance_m"] = {c: float(v) for c, v in zip(CATEGORIES, dist, strict=True)}
        n_bad += not row["contact_free"]
    return {"n_checked": min(k, len(best)), "n_colliding": n_bad}


def run_arm_experiment(
    config: dict, out: Path, progress: bool = True, top_k: int = 10, contact_k: int = 3
) -> dict:
    """Run the sweep of ``config`` into ``out``; resumes from ``out/chunks`` if present.

    Writes ``arm_sweep.npz`` (designs and per-design results), ``arm_sweep.json``
    (configuration, counts, timing, best designs), ``arm_sweep_params.png`` and
    ``arm_sweep_best.png``. Returns the JSON metrics.
    """
    from ojax.arm.joint_space import workspace
    from ojax.sweep.store import save_json_atomic, save_npz_atomic
    from ojax.swim.arm_sweep import best_arm_designs, design_at, design_values, run_arm_sweep
    from ojax.swim.gait import plan_gait
    from ojax.viz.arm_sweep import plot_best_designs, plot_thrust_vs_parameters

    out = Path(out)
    t0 = time.perf_counter()
    r = run_arm_sweep(config, store_dir=out / "chunks", progress=progress)
    vals = design_values(r.designs)
    arrays = {f"design_{k}": v for k, v in vals.items()}
    arrays.update({k: np.asarray(v) for k, v in r.rows._asdict().items()})
    save_npz_atomic(out / "arm_sweep.npz", arrays)
    plot_thrust_vs_parameters(vals, r.rows, out / "arm_sweep_params.png")
    best = best_arm_designs(r, top_k)
    contacts = contact_check_best(r, best, contact_k, config["grid"]) if contact_k > 0 else None
    plans, spaces, titles = [], [], []
    for row in best[:3]:
        d = design_at(r.designs, row["index"])
        plans.append(plan_gait(d, n=config["grid"]))
        spaces.append(workspace(d, config["grid"]))
        titles.append(
            f"#{row['index']}: a={row['a'] * _MM:.1f} b={row['b'] * _MM:.1f} "
            f"Lp={row['L_p'] * _MM:.1f} mm, net {row['net'] * _MM**3:.0f} mm$^3$"
        )
    if plans:
        plot_best_designs(plans, spaces, titles, out / "arm_sweep_best.png")
    metrics = {
        "config": config,
        "n_designs": r.n,
        "n_feasible": r.n_feasible,
        "n_infeasible": r.n - r.n_feasible,
        "n_found": r.n_found,
        "n_no_gait": r.n_feasible - r.n_found,
        "compile_s": r.compile_s,
        "run_s": r.run_s,
        "per_design_ms": 1e3 * r.run_s / r.n,
        "wall_s": time.perf_counter() - t0,
        "best": best,
        "contact_check_of_best": contacts,
    }
    save_json_atomic(out / "arm_sweep.json", metrics)
    print(
        f"arm sweep: {r.n} designs, {r.n_feasible} feasible, {r.n_found} with a gait; "
        f"run {r.run_s:.2f} s ({metrics['per_design_ms']:.2f} ms/design), "
        f"compile {r.compile_s:.1f} s"
    )
    print("best designs (mm, mm^2, deg; strengths in mm^3):")
    print("   a      b    L_s    L_p   plate  span    thrust    drag     net")
    for b in best:
        print(
            f"{b['a'] * _MM:5.1f}  {b['b'] * _MM:5.1f}  {b['L_s'] * _MM:5.1f}  {b['L_p'] * _MM:5.1f}"
            f"  {b['plate_area'] * _MM**2:6.0f}  {np.degrees(b['q_span']):4.0f}  "
            f"{b['thrust'] * _MM**3:8.1f}  {b['drag'] * _MM**3:6.1f}  {b['net'] * _MM**3:7.1f}"
        )
    if contacts is not None:
        print(
            f"MJX contact check of the {contacts['n_checked']} best planned cycles: "
            f"{contacts['n_colliding']} collide (arm-body, arm-arm, arm-leg, arm-ground)"
        )
    print(f"wrote {out}")
    return metrics


def config_from_args(args) -> dict:
    """The TOML file (if any) overlaid with the flags given, validated by the schema."""
    import tomllib

    from ojax.sweep.config import validate_config
    from ojax.swim.arm_sweep import ARM_SWEEP_SCHEMA

    raw = {}
    if args.config:
        try:
            raw = tomllib.loads(Path(args.config).read_text())
        except FileNotFoundError:
            raise ValueError(f"config: no such file {args.config}") from None
        except tomllib.TOMLDecodeError as e:
            raise ValueError(f"config: {args.config} is not valid TOML ({e})") from None
    for key in ("n_designs", "grid", "seed", "chunk", "sides", "method"):
        v = getattr(args, key)
        if v is not None:
            raw[key] = v
    return validate_config(raw, ARM_SWEEP_SCHEMA)


def _configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", default=None, help="TOML file (keys: see MODEL.md, arm sweep)")
    p.add_argument("--n-designs", dest="n_designs", type=int, default=None)
    p.add_argument("--grid", type=int, default=None, help="joint-grid points per joint")
    p.add_argument("--seed", type=int, default=None)
    p.add_argument("--chunk", type=int, default=None, help="designs per chunk (resume point)")
    p.add_argument("--sides", type=int, default=None, help="polygon sides n (static)")
    p.add_argument("--method", default=None, help="random or grid")
    p.add_argument("--out", default="results/sweep_arm")
    p.add_argument(
        "--contact-check",
        type=int,
        default=3,
        dest="contact_k",
        help="MJX contact check of the planned cycles of the K best designs (0: none)",
    )
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(
        func=lambda a: (
            run_arm_experiment(
                config_from_args(a), Path(a.out), progress=not a.no_progress, contact_k=a.contact_k
            ),
            0,
        )[1]
    )


register_sweep("arm", _configure, help="arm design sweep with planned gaits (resumable)")


def register(sub) -> None:  # the subcommand lives under ``ojax sweep``
    del sub


def reproduce(out_dir: Path, quick: bool = False) -> dict:
    from ojax.sweep.config import validate_config
    from ojax.swim.arm_sweep import ARM_SWEEP_SCHEMA

    cfg = {"n_designs": 64, "grid": 8, "chunk": 32} if quick else {"n_designs": 4096, "grid": 12}
    return run_arm_experiment(validate_config(cfg, ARM_SWEEP_SCHEMA), Path(out_dir))
