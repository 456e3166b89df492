"""``ojax sweep arm``: the arm design sweep with planned gaits (resumable, TOML-configurable).

With ``--contacts`` (the default; ``--no-contacts`` or ``contacts = false`` switches it
off) every design's gait is planned around its own MJX contacts (one batched MJX model,
:func:`ojax.swim.arm_sweep.arm_sweep_contact_metrics`): the best-design table and the
figures show contact-free gaits only, and the summary says how many designs the contact
masks changed and how their net thrust moved.
"""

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
    "contacts": True,
}
#: Default of ``--contact-check``: the MJX contact check of the K best planned cycles.
CONTACT_K = 3
#: Designs drawn in ``arm_sweep_best.png``.
FIGURE_K = 3


def best_plans(r, best: list[dict], k: int, grid: int) -> list:
    """The gaits of the ``k`` best designs (``ojax.plan_gait``): with contacts, planned
    around each design's own contacts (the node masks the sweep kept, no MJX call), else
    the plain gaits."""
    from ojax.swim.arm_sweep import contact_node_masks, design_at
    from ojax.swim.gait import plan_gait

    idx = [row["index"] for row in best[:k]]
    masks = [None] * len(idx)
    if r.contact is not None and idx:
        bits = r.contact.node_bits[idx]
        masks = list(~contact_node_masks(r.contact._replace(node_bits=bits), grid))
    return [plan_gait(design_at(r.designs, i), n=grid, node_mask=m)
            for i, m in zip(idx, masks, strict=True)]  # fmt: skip


def contact_check_best(r, best: list[dict], k: int, grid: int, plans=None) -> dict:
    """MJX contact check of the planned cycles of the ``k`` best designs (in place on ``best``).

    With contacts (``r.contact``) the sweep has checked every node of every design: the
    rows already carry ``contact_free`` and ``min_distance_m`` along their planned cycles.
    Without, the ``k`` best plain cycles (``plans``, else planned here) are checked on
    one batched MJX model, all in one call; each checked row gains ``contact_free`` and
    ``min_distance_m``.
    """
    import jax
    import numpy as np

    k = min(k, len(best))
    if r.contact is not None:
        n_bad = sum(not row["contact_free"] for row in best[:k])
        return {"n_checked": k, "n_colliding": n_bad, "source": "sweep (every grid node)"}
    if k == 0:
        return {"n_checked": 0, "n_colliding": 0, "source": "best cycles"}
    quiet_mjx()
    from ojax.mjx.contact import CATEGORIES, check_contacts

    plans = (plans or [])[:k]
    if len(plans) < k:
        plans = best_plans(r, best, k, grid)
    idx = [row["index"] for row in best[:k]]
    some = jax.tree_util.tree_map(lambda x: np.asarray(x)[idx], r.designs)
    q = np.stack([np.asarray(p.cycle.q) for p in plans])  # rows past the end repeat the last
    rep = check_contacts(q, some)
    n_bad = 0
    for j, row in enumerate(best[:k]):
        L = max(int(plans[j].cycle.length), 1)
        dist = np.asarray(rep.distance)[j, :L].min(axis=0)
        row["contact_free"] = not bool(np.asarray(rep.any)[j, :L].any())
        row["min_distance_m"] = {c: float(v) for c, v in zip(CATEGORIES, dist, strict=True)}
        n_bad += not row["contact_free"]
    return {"n_checked": k, "n_colliding": n_bad, "source": "best cycles"}


def run_arm_experiment(
    config: dict, out: Path, progress: bool = True, top_k: int = 10, contact_k: int = CONTACT_K,
    overwrite: bool = False, figures: bool = True,
) -> dict:  # fmt: skip
    """Run the sweep of ``config`` into ``out``; resumes from ``out/chunks`` if present.

    Writes ``arm_sweep.npz`` (designs and per-design results), ``arm_sweep.json``
    (configuration, counts, timing, best designs) and, with ``figures``,
    ``arm_sweep_params.png`` and ``arm_sweep_best.png`` (the gaits of the best designs,
    planned for it). Returns the JSON metrics. ``overwrite``: delete the chunks
    in ``out/chunks`` and start afresh (else a folder of another configuration is
    refused with a ValueError naming the settings that differ, before the note of the
    work ahead).
    """
    import numpy as np

    from ojax.arm.joint_space import workspace
    from ojax.sweep.runner import announce_start
    from ojax.sweep.store import save_json_atomic, save_npz_atomic
    from ojax.swim.arm_sweep import (
        best_arm_designs,
        contact_summary,
        design_at,
        design_values,
        run_arm_sweep,
    )
    from ojax.viz.arm_sweep import plot_best_designs, plot_thrust_vs_parameters

    out = Path(out)
    check_store(out / "chunks", overwrite)
    t0 = time.perf_counter()
    with_contacts = bool(config.get("contacts"))
    what = "the gait search and the MJX contact check" if with_contacts else "the gait search"
    ahead = (
        f"sweeping {config['n_designs']} designs with a {config['grid']}^3 joint grid"
        f"{', every gait around its own contacts' if with_contacts else ''}; "
        f"compiling {what} first (cached after the first run) ..."
    )

    def announce():  # once the store accepts the folder (a refused one imports no MJX)
        if with_contacts:
            quiet_mjx()
        note(PROG, ahead)

    with announce_start(announce):
        r = run_arm_sweep(config, store_dir=out / "chunks", progress=progress, overwrite=overwrite)
    note(PROG, f"writing the results and drawing the parameter figure into {out} ...")
    vals = design_values(r.designs)
    arrays = {f"design_{k}": v for k, v in vals.items()}
    arrays.update({k: np.asarray(v) for k, v in r.rows._asdict().items()})
    if r.contact is not None:
        arrays.update({f"contact_{k}": np.asarray(v) for k, v in r.contact._asdict().items()})
    save_npz_atomic(out / "arm_sweep.npz", arrays)
    if figures:
        plot_thrust_vs_parameters(vals, r.rows, out / "arm_sweep_params.png")
    best = best_arm_designs(r, top_k)
    n_fig = min(FIGURE_K, len(best)) if figures else 0
    plans = []
    if n_fig:
        around = " around their contacts" if with_contacts else ""
        note(PROG, f"planning the gaits of {_best(n_fig)}{around} for the figure ...")
        plans = best_plans(r, best, n_fig, config["grid"])
    contacts = None
    if contact_k > 0 and best:
        if not with_contacts:
            note(
                PROG,
                f"MJX contact check of the planned cycles of {_best(min(contact_k, len(best)))} ...",
            )
        contacts = contact_check_best(r, best, contact_k, config["grid"], plans)
    spaces, titles = [], []
    for row in best[:n_fig]:
        d = design_at(r.designs, row["index"])
        spaces.append(workspace(d, config["grid"]))
        titles.append(
            f"#{row['index']}: a={row['a'] * _MM:.1f} b={row['b'] * _MM:.1f} "
            f"Lp={row['L_p'] * _MM:.1f} mm, net {row['net'] * _MM**3:.0f} mm$^3$"
        )
    if plans:
        free = [row.get("contact_free") for row in best[:n_fig]]
        plot_best_designs(plans, spaces, titles, out / "arm_sweep_best.png", contact_free=free)
    summary = contact_summary(r)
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
        "contacts": summary,
    }
    save_json_atomic(out / "arm_sweep.json", metrics)
    free = " contact-free" if with_contacts else ""
    print(
        f"arm sweep: {r.n} designs, {r.n_feasible} feasible, {r.n_found} with a{free} gait; "
        f"run {r.run_s:.2f} s ({metrics['per_design_ms']:.2f} ms/design), "
        f"compile {r.compile_s:.1f} s"
    )
    if summary is not None:
        _print_contacts(summary)
    print(
        f"best designs{' (contact-free gaits)' if with_contacts else ''} (mm, mm^2, deg; strengths in mm^3):"
    )
    print("   a      b    L_s    L_p   plate  span    thrust    drag     net  MJX contacts")
    for b in best:
        mjx = {None: "not checked", True: "none", False: "COLLIDES"}[b.get("contact_free")]
        print(
            f"{b['a'] * _MM:5.1f}  {b['b'] * _MM:5.1f}  {b['L_s'] * _MM:5.1f}  {b['L_p'] * _MM:5.1f}"
            f"  {b['plate_area'] * _MM**2:6.0f}  {np.degrees(b['q_span']):4.0f}  "
            f"{b['thrust'] * _MM**3:8.1f}  {b['drag'] * _MM**3:6.1f}  {b['net'] * _MM**3:7.1f}"
            f"  {mjx}"
        )
    if contacts is not None and not with_contacts:
        print(
            f"MJX contact check of the {contacts['n_checked']} best planned cycles: "
            f"{contacts['n_colliding']} collide (arm-body, arm-arm, arm-leg, arm-ground)"
        )
    print(f"wrote {out}")
    return metrics


def _print_contacts(c: dict) -> None:
    print(
        f"contacts (MJX, every grid node of every design): {c['n_with_contact_nodes']} designs "
        f"have colliding nodes; {c['n_start_goal_contact']} masked infeasible (start or goal "
        f"collides); the mask changed the gait of {c['n_changed']} designs: "
        f"{c['n_changed_lost']} lost it, {c['n_changed_kept']} kept a contact-free gait"
    )
    if c["n_changed_kept"]:
        print(
            f"  net strength of those {c['n_changed_kept']}: {c['net_plain_m3'] * _MM**3:.0f} -> "
            f"{c['net_m3'] * _MM**3:.0f} mm^3 in all; per design {c['net_change_median']:+.1%} "
            f"(median), {c['net_change_min']:+.1%} to {c['net_change_max']:+.1%}"
        )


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
        "--contacts",
        dest="contacts",
        action=argparse.BooleanOptionalAction,
        default=argparse.SUPPRESS,
        help="plan every design's gait around its own MJX contacts (one batched MJX model; "
        "designs whose start or goal collides are masked infeasible; the K best of "
        "--contact-check are then read from the sweep); --no-contacts: plain gaits "
        f"(default: {ARM_DEFAULTS['contacts']}; file key contacts)",
    )
    p.add_argument(
        "--contact-check",
        type=int_range(0),
        default=CONTACT_K,
        dest="contact_k",
        metavar="K",
        help="MJX contact check of the planned cycles of the K best designs (0: none)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument(
        "--no-figures",
        action="store_true",
        help="write the data only (no figures, so no planning of the best designs' gaits)",
    )

    def run(a) -> int:
        cfg = config_from_args(a)
        run_arm_experiment(
            cfg, Path(a.out), progress=not a.no_progress, contact_k=a.contact_k,
            overwrite=a.overwrite, figures=not a.no_figures,
        )  # fmt: skip
        return 0

    p.set_defaults(func=run)


register_sweep("arm", _configure, help="arm design sweep with planned gaits (resumable)")


def register(sub) -> None:  # the subcommand lives under ``ojax sweep``
    del sub


def reproduce(out_dir: Path, quick: bool = False) -> dict:
    from ojax.sweep.config import validate_config
    from ojax.swim.arm_sweep import ARM_SWEEP_SCHEMA

    # quick: two chunks, each one batch of 8 x 8^3 = 4096 configurations of the MJX check
    cfg = {"n_designs": 16, "grid": 8, "chunk": 8} if quick else {"n_designs": 4096, "grid": 12}
    return run_arm_experiment(validate_config(cfg, ARM_SWEEP_SCHEMA), Path(out_dir))
