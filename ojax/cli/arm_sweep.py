"""``ojax sweep arm``: the arm design sweep with planned gaits (resumable, TOML-configurable)."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from ojax.cli._args import in_file, int_range, out_dir
from ojax.cli._io import check_store, given_flags, merge_config, note, quiet_mjx
from ojax.cli.sweep import register_sweep

_MM = 1e3
PROG = "ojax sweep arm"
#: The run keys of ``ojax sweep arm`` (flags and TOML keys) and their defaults: the
#: defaults of :data:`ojax.ARM_SWEEP_SCHEMA` (a test checks they agree).
ARM_DEFAULTS = {
    "n_designs": 4096,
    "grid": 12,
    "seed": 0,
    "chunk": 512,
    "sides": 4,
    "method": "random",
}
#: Default of ``--contact-check``: the MJX contact check of the K best planned cycles.
CONTACT_K = 3


def contact_check_best(r, best: list[dict], k: int, grid: int) -> dict:
    """MJX contact check of the planned cycles of the ``k`` best designs (in place on ``best``).

    The MJCF geometry depends on the design, so contacts cannot be vmapped over a design
    batch; the best designs are checked one by one (same compiled MJX function: the model
    sizes do not change). Each checked row gains ``contact_free`` and ``min_distance_m``.
    """
    import numpy as np

    quiet_mjx()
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
    config: dict, out: Path, progress: bool = True, top_k: int = 10, contact_k: int = CONTACT_K,
    overwrite: bool = False,
) -> dict:  # fmt: skip
    """Run the sweep of ``config`` into ``out``; resumes from ``out/chunks`` if present.

    Writes ``arm_sweep.npz`` (designs and per-design results), ``arm_sweep.json``
    (configuration, counts, timing, best designs), ``arm_sweep_params.png`` and
    ``arm_sweep_best.png``. Returns the JSON metrics. ``overwrite``: delete the chunks
    in ``out/chunks`` and start afresh (else a folder of another configuration is
    refused with a ValueError naming the settings that differ, before the note of the
    work ahead).
    """
    import numpy as np

    from ojax.arm.joint_space import workspace
    from ojax.sweep.runner import announce_start
    from ojax.sweep.store import save_json_atomic, save_npz_atomic
    from ojax.swim.arm_sweep import best_arm_designs, design_at, design_values, run_arm_sweep
    from ojax.swim.gait import plan_gait
    from ojax.viz.arm_sweep import plot_best_designs, plot_thrust_vs_parameters

    out = Path(out)
    check_store(out / "chunks", overwrite)
    t0 = time.perf_counter()
    ahead = (
        f"sweeping {config['n_designs']} designs with a {config['grid']}^3 joint grid; "
        "compiling the gait search first (cached after the first run) ..."
    )
    with announce_start(lambda: note(PROG, ahead)):  # once the store accepts the folder
        r = run_arm_sweep(config, store_dir=out / "chunks", progress=progress, overwrite=overwrite)
    note(PROG, f"writing the results and drawing the parameter figure into {out} ...")
    vals = design_values(r.designs)
    arrays = {f"design_{k}": v for k, v in vals.items()}
    arrays.update({k: np.asarray(v) for k, v in r.rows._asdict().items()})
    save_npz_atomic(out / "arm_sweep.npz", arrays)
    plot_thrust_vs_parameters(vals, r.rows, out / "arm_sweep_params.png")
    best = best_arm_designs(r, top_k)
    contacts = None
    if contact_k > 0 and best:
        note(
            PROG,
            f"MJX contact check of the planned cycles of {_best(min(contact_k, len(best)))} ...",
        )
        contacts = contact_check_best(r, best, contact_k, config["grid"])
    if best:
        note(PROG, f"planning the gaits of {_best(min(3, len(best)))} for the figure ...")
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
        free = [row.get("contact_free") for row in best[:3]]
        plot_best_designs(plans, spaces, titles, out / "arm_sweep_best.png", contact_free=free)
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
    print("   a      b    L_s    L_p   plate  span    thrust    drag     net  MJX contacts")
    for b in best:
        mjx = {None: "not checked", True: "none", False: "COLLIDES"}[b.get("contact_free")]
        print(
            f"{b['a'] * _MM:5.1f}  {b['b'] * _MM:5.1f}  {b['L_s'] * _MM:5.1f}  {b['L_p'] * _MM:5.1f}"
            f"  {b['plate_area'] * _MM**2:6.0f}  {np.degrees(b['q_span']):4.0f}  "
            f"{b['thrust'] * _MM**3:8.1f}  {b['drag'] * _MM**3:6.1f}  {b['net'] * _MM**3:7.1f}"
            f"  {mjx}"
        )
    if contacts is not None:
        print(
            f"MJX contact check of the {contacts['n_checked']} best planned cycles: "
            f"{contacts['n_colliding']} collide (arm-body, arm-arm, arm-leg, arm-ground)"
        )
    print(f"wrote {out}")
    return metrics


def _best(k: int) -> str:
    return "the best design" if k == 1 else f"the {k} best designs"


def config_from_args(args) -> dict:
    """The arm sweep's configuration: defaults < the ``--config`` file < the flags given."""
    from ojax.swim.arm_sweep import ARM_SWEEP_SCHEMA

    return merge_config(ARM_SWEEP_SCHEMA, args.config, given_flags(args, ARM_DEFAULTS))


def _key(p, key: str, help: str, **kw) -> None:  # noqa: A002
    """A flag that is also a TOML key: absent from the namespace unless given (SUPPRESS),
    its real default in the help."""
    help_ = f"{help} (default: {ARM_DEFAULTS[key]}; file key {key})"
    p.add_argument(
        "--" + key.replace("_", "-"), dest=key, default=argparse.SUPPRESS, help=help_, **kw
    )


def _configure(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--config",
        type=in_file,
        default=None,
        metavar="TOML",
        help="TOML file with the keys below and range.<param> = [lo, hi] (MODEL.md, arm "
        "sweep); a flag given wins over the file, the file over the defaults",
    )
    p.add_argument("--out", type=out_dir, default="results/sweep_arm", help="output folder")
    p.add_argument(
        "--overwrite",
        action="store_true",
        help="delete the finished chunks in OUT/chunks and start afresh (default: resume "
        "them; a folder of another configuration is refused)",
    )
    _key(p, "n_designs", "number of designs", type=int_range(1))
    _key(p, "grid", "joint-grid points per joint of the gait search", type=int_range(3))
    _key(p, "seed", "random seed (method random)", type=int_range(0))
    _key(p, "chunk", "designs per chunk (a resume point)", type=int_range(1))
    _key(p, "sides", "polygon sides n (static)", type=int_range(3))
    _key(p, "method", "sampling of the box", choices=("random", "grid"))
    p.add_argument(
        "--contact-check",
        type=int_range(0),
        default=CONTACT_K,
        dest="contact_k",
        metavar="K",
        help="MJX contact check of the planned cycles of the K best designs (0: none)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")

    def run(a) -> int:
        cfg = config_from_args(a)
        run_arm_experiment(
            cfg, Path(a.out), progress=not a.no_progress, contact_k=a.contact_k,
            overwrite=a.overwrite,
        )  # fmt: skip
        return 0

    p.set_defaults(func=run)


register_sweep("arm", _configure, help="arm design sweep with planned gaits (resumable)")


def register(sub) -> None:  # the subcommand lives under ``ojax sweep``
    del sub


def reproduce(out_dir: Path, quick: bool = False) -> dict:
    from ojax.sweep.config import validate_config
    from ojax.swim.arm_sweep import ARM_SWEEP_SCHEMA

    # quick: the chunk shape of the kill-and-resume test (tests/swim/test_arm_sweep.py)
    cfg = {"n_designs": 64, "grid": 8, "chunk": 4} if quick else {"n_designs": 4096, "grid": 12}
    # quick: the MJX check of the best design only (one MJCF per design: one compile each)
    return run_arm_experiment(
        validate_config(cfg, ARM_SWEEP_SCHEMA), Path(out_dir), contact_k=1 if quick else CONTACT_K
    )
