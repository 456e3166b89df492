"""``ojax sweep <model>``: batched design sweeps; ``ojax sweep crawl`` is the crawl sweep.

Extension hook: another model adds its sweep with :func:`register_sweep` at import time,
from a command module listed in ``ojax.cli.COMMAND_MODULES`` (the CLI imports every
command module before it builds the parsers), e.g.::

    from ojax.cli.sweep import register_sweep

    def _configure(p):                      # p: the argparse parser of "ojax sweep arm"
        p.add_argument("--n-designs", type=int, default=1_000_000)
        p.set_defaults(func=_run_arm_sweep)  # func(args) -> exit code

    register_sweep("arm", _configure, help="arm design sweep")

    def register(subparsers):               # this module's own top-level command: none
        pass
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from pathlib import Path

from ojax.cli._args import in_file, int_range, out_dir
from ojax.cli._io import (
    check_free_space,
    check_memory,
    check_store,
    given_flags,
    merge_config,
    note,
    quiet_mjx,
)

PROG = "ojax sweep crawl"
#: The readings of Eqs. 15-16 (``ojax.crawl.geometry.REAR_READINGS``; a test checks).
REAR_READINGS = ("mirror", "printed")
#: The run keys of ``ojax sweep crawl`` (flags and TOML keys) and their defaults: the
#: defaults of :func:`ojax.crawl.sweep.crawl_sweep_schema` (a test checks they agree).
CRAWL_DEFAULTS = {
    "n_designs": 1_000_000,
    "chunk": 65536,
    "seed": 0,
    "theta0": 0.1,
    "theta1": 0.5,
    "n_half": 8,
    "period": 1.0,
    "top_k": 10,
    "refine_k": 4,
    "refine_steps": 100,
    "solver": "newton",
    "rear": "mirror",
}
#: Contact categories of ``ojax sweep crawl --arm-contacts``: the legs, and the floor that
#: the legs hold the body above, against the arms in their rest pose.
ARM_CONTACT_CATEGORIES = ("arm_leg", "arm_ground")
#: Designs per batched MJX check of ``--arm-contacts`` (one compilation for every block).
ARM_CONTACT_BLOCK = 1 << 16

#: name -> (configure(parser), help); filled by :func:`register_sweep`.
_SWEEPS: dict[str, tuple[Callable, str]] = {}


def register_sweep(name: str, configure: Callable, help: str = "") -> None:  # noqa: A002
    """Add ``ojax sweep <name>``: ``configure(parser)`` adds arguments and ``func``."""
    if name in _SWEEPS:
        raise ValueError(f"sweep {name!r} is already registered")
    _SWEEPS[name] = (configure, help)


def run_crawl_experiment(
    out: Path,
    *,
    n_designs: int = 1_000_000,
    chunk: int = 65536,
    seed: int = 0,
    actuation=None,
    top_k: int = 10,
    refine_k: int = 4,
    refine_steps: int = 100,
    progress: bool = True,
    solver: str = "newton",
    rear: str = "mirror",
    lo=None,
    hi=None,
    overwrite: bool = False,
    arm_contacts: bool = False,
) -> dict:
    """:func:`ojax.crawl.experiment.crawl_experiment` into ``out``; returns its JSON metrics.

    ``arm_contacts``: check every design's legs against the arms in their rest pose on one
    batched MJX model (:func:`crawl_arm_contact_mask`) and mark the designs that touch
    infeasible (:func:`mark_arm_contacts`: objectives 0, off the Pareto front and the
    table); ``metrics["arm_contacts"]`` counts them.

    Writes ``crawl_sweep.npz`` (designs, objectives, Pareto mask), ``crawl_sweep.json``
    (counts, timings, table, finding, refinement), ``crawl_pareto.png`` and
    ``crawl_refine.png`` into ``out`` (atomically), and prints a summary. The sweep
    resumes from ``out/chunks`` (``overwrite``: deletes its chunks first). ``actuation``:
    an :class:`ojax.Actuation` (default ``DEFAULT_ACTUATION``); ``lo``, ``hi``: the box
    (default ``SWEEP_LO``, ``SWEEP_HI``). The note of the work ahead goes to stderr once
    the chunk store has accepted ``out/chunks``.

    Raises:
        ValueError: before any work, when the results cannot fit the free disk space of
            ``out`` or the available host memory, or ``out/chunks`` is unusable or (without
            ``overwrite``) holds a sweep of another configuration.
    """
    from ojax.crawl.dynamics import DEFAULT_ACTUATION
    from ojax.crawl.experiment import crawl_experiment, sweep_arrays
    from ojax.crawl.sweep import SWEEP_HI, SWEEP_LO, sweep_footprint
    from ojax.sweep.runner import announce_start
    from ojax.sweep.store import save_json_atomic

    out = Path(out)
    what = f"n_designs = {n_designs}"
    disk, memory = sweep_footprint(n_designs)
    check_free_space(out, disk, what)
    check_memory(memory, what)
    check_store(out / "chunks", overwrite)
    t0 = time.perf_counter()
    refining = f", then refining the {refine_k} best ({refine_steps} Adam steps)"
    ahead = (
        f"sweeping {n_designs} designs in chunks of {chunk}{refining if refine_k else ''} "
        "(the first run compiles the crawl model) ..."
    )
    with announce_start(lambda: note(PROG, ahead)):  # once the store accepts the folder
        res = crawl_experiment(
            n_designs, chunk=chunk, seed=seed,
            actuation=DEFAULT_ACTUATION if actuation is None else actuation, top_k=top_k,
            refine_k=refine_k, refine_steps=refine_steps, progress=progress, solver=solver,
            rear=rear, lo=SWEEP_LO if lo is None else lo, hi=SWEEP_HI if hi is None else hi,
            store_dir=out / "chunks", overwrite=overwrite,
        )  # fmt: skip
    if arm_contacts:
        note(PROG, "MJX check of every design's legs against the arms at rest ...")
        touch = crawl_arm_contact_mask(res.sweep.designs)
        res = mark_arm_contacts(res, touch, top_k)
    note(PROG, f"writing the results and drawing the figures into {out} ...")
    from ojax.viz.crawl import plot_pareto, plot_refinement

    r = res.sweep
    save_npz_by_rows(out / "crawl_sweep.npz", sweep_arrays(r))
    obj = r.objectives
    plot_pareto(
        obj.stride, obj.sway, obj.feasible, r.pareto, out / "crawl_pareto.png",
        title=f"crawl sweep, {rear} rear leg (Eqs. 15-16)",
    )  # fmt: skip
    if res.refinement is not None:
        k = res.refinement.history.shape[1]  # the best k designs of the table, in order
        names = [f"sweep design #{row['index']}" for row in res.metrics["best"][:k]]
        plot_refinement(res.refinement.history, out / "crawl_refine.png", labels=names)
    metrics = res.metrics
    metrics["total_s"] = time.perf_counter() - t0  # the whole command, files included
    save_json_atomic(out / "crawl_sweep.json", metrics)
    _print_summary(metrics)
    return metrics


def crawl_arm_contact_mask(designs, block: int = ARM_CONTACT_BLOCK):
    """(N,) bool: the crawl designs whose legs (or the floor) meet the arms at rest.

    :func:`ojax.mjx.crawl_arm_contacts` (categories :data:`ARM_CONTACT_CATEGORIES`, the
    default arms at q = 0, body straight) over ``block`` designs at a time, the last block
    padded, so that one compilation serves all; columns drawn on demand
    (:class:`ojax.crawl.sweep.SampleColumn`) are read block by block.
    """
    import jax
    import numpy as np

    quiet_mjx()
    from ojax.mjx import crawl_arm_contacts

    n = len(designs.L)
    block = max(1, min(int(block), n))
    out = np.zeros(n, bool)
    for s in range(0, n, block):  # bounded: ceil(n / block) blocks
        m = min(block, n - s)

        def rows(c, s=s, m=m):
            x = np.asarray(c[s : s + m])
            return np.concatenate([x, np.repeat(x[-1:], block - m, axis=0)]) if m < block else x

        part = jax.tree_util.tree_map(rows, designs)
        out[s : s + m] = crawl_arm_contacts(part, categories=ARM_CONTACT_CATEGORIES)[0][:m]
    return out


def mark_arm_contacts(res, touch, top_k: int = 10):
    """The crawl experiment ``res`` with the designs of ``touch`` (N,) marked infeasible.

    Their objectives become 0 and ``feasible`` False; the Pareto front, the counts, the
    best-design table and the friction finding are recomputed; ``metrics["arm_contacts"]``
    gives the count and ``refined_touch`` (whether a refined design was among them: the
    refinement ran before the check).
    """
    import numpy as np

    from ojax.crawl.sweep import best_designs, friction_finding
    from ojax.sweep.runner import pareto_mask

    touch = np.asarray(touch, bool)
    sweep, metrics = res.sweep, dict(res.metrics)
    info = {"n_touching": int(touch.sum()), "categories": list(ARM_CONTACT_CATEGORIES),
            "q_arm": [0.0, 0.0, 0.0]}  # fmt: skip
    if touch.any():
        obj = sweep.objectives
        fields = {}
        for k, v in obj._asdict().items():
            v = np.asarray(v)
            if k == "feasible":
                v = v & ~touch
            elif v.dtype != bool:  # objectives are 0 where infeasible
                v = np.where(touch, 0, v).astype(v.dtype)
            fields[k] = v
        obj = type(obj)(**fields)
        pareto = pareto_mask(obj.stride, obj.sway, obj.feasible)
        n_feasible = int(np.sum(obj.feasible))
        sweep = sweep._replace(objectives=obj, pareto=pareto, n_feasible=n_feasible)
        metrics.update(n_feasible=n_feasible, n_infeasible=sweep.n - n_feasible,
                       n_pareto=int(pareto.sum()), best=best_designs(sweep, top_k),
                       friction_finding=friction_finding(sweep))  # fmt: skip
        reasons = dict(metrics.get("n_infeasible_by_reason", {}))
        reasons["arm_contact"] = info["n_touching"]
        metrics["n_infeasible_by_reason"] = reasons
        refined = [row["index"] for row in res.metrics.get("best", [])][
            : 0 if res.refinement is None else len(res.refinement.stride)
        ]
        info["refined_touch"] = bool(touch[refined].any()) if refined else False
    metrics["arm_contacts"] = info
    return res._replace(sweep=sweep, metrics=metrics)


def save_npz_by_rows(path, arrays: dict, block: int = 1 << 20) -> None:
    """``np.savez`` of ``arrays`` to ``path``, atomically, each array ``block`` rows at a time.

    Arguments:
        path: the ``.npz`` file (:func:`ojax.sweep.store.atomic_write`).
        arrays: ``{name: array}``; a value with ``shape``, ``ndim >= 1``, ``dtype`` and
            row slices that is not a NumPy array (a :class:`ojax.crawl.sweep.SampleColumn`,
            drawn on demand) is read and written ``block`` rows at a time, never held whole.
        block: rows per read (>= 1).
    """
    import zipfile

    import numpy as np

    from ojax.sweep.store import atomic_write

    def write(f) -> None:
        with zipfile.ZipFile(f, mode="w", compression=zipfile.ZIP_STORED, allowZip64=True) as z:
            for name, value in arrays.items():
                with z.open(f"{name}.npy", mode="w", force_zip64=True) as out:
                    if isinstance(value, np.ndarray) or getattr(value, "ndim", 0) < 1:
                        np.lib.format.write_array(out, np.asanyarray(value), allow_pickle=False)
                        continue
                    dtype, shape = np.dtype(value.dtype), tuple(value.shape)
                    header = {"descr": np.lib.format.dtype_to_descr(dtype)}
                    header.update(fortran_order=False, shape=shape)
                    np.lib.format.write_array_header_1_0(out, header)
                    for s in range(0, shape[0], block):
                        out.write(np.ascontiguousarray(value[s : s + block], dtype).tobytes())

    atomic_write(path, write)


def _print_summary(m: dict) -> None:
    print(
        f"crawl sweep ({m['rear']} rear leg): {m['n_designs']} designs on "
        f"{m['n_devices']} device(s), "
        f"{m['n_feasible']} feasible, {m['n_infeasible']} infeasible (masked), "
        f"{m['n_pareto']} on the Pareto front; compile {m['compile_s']:.2f} s, "
        f"sweep {m['sweep_s']:.2f} s ({m['designs_per_s']:.3g} designs/s)"
    )
    print(
        "  infeasible by reason (overlapping): "
        + ", ".join(f"{k} {v}" for k, v in m["n_infeasible_by_reason"].items())
    )
    cols = ["h_f", "H_f", "b_f", "r_f", "h_r", "H_r", "b_r", "r_r", "L"]
    print("best designs (lengths in mm):")
    print("  " + " ".join(f"{c:>6}" for c in cols) + "  mu_tf  mu_sf  mu_tr  mu_sr  stride   sway")
    for row in m["best"]:
        print(
            "  "
            + " ".join(f"{row[c] * 1e3:6.1f}" for c in cols)
            + "".join(f" {row[c]:6.3f}" for c in ("mu_toe_f", "mu_sole_f", "mu_toe_r", "mu_sole_r"))
            + f" {row['stride'] * 1e3:6.2f} {row['sway'] * 1e3:6.2f}"
        )
    if "arm_contacts" in m:
        a = m["arm_contacts"]
        print(f"arm contacts at rest (MJX, {', '.join(a['categories'])}): {a['n_touching']} "
              "designs touch, marked infeasible")  # fmt: skip
    f = m["friction_finding"]
    if f.get("n_top"):
        t = f["top"]
        print(
            f"friction: among the top {f['n_top']} designs, sole_f > toe_r in "
            f"{t['frac_sole_f_gt_toe_r']:.0%}, sole_r > toe_f in {t['frac_sole_r_gt_toe_f']:.0%}, "
            f"sole_f > toe_f in {t['frac_sole_f_gt_toe_f']:.0%}, sole_r > toe_r in "
            f"{t['frac_sole_r_gt_toe_r']:.0%} (uniform prior: 50%)"
        )
    if m["refinement"]:
        ref = m["refinement"]
        print(
            "refinement (mm): "
            + ", ".join(
                f"{a:.2f} -> {b:.2f}"
                for a, b in zip(ref["stride0_mm"], ref["stride_mm"], strict=True)
            )
        )


def crawl_config(args) -> dict:
    """The crawl sweep's configuration: defaults < the ``--config`` file < the flags given."""
    from ojax.crawl.sweep import crawl_sweep_schema

    return merge_config(crawl_sweep_schema(), args.config, given_flags(args, CRAWL_DEFAULTS))


def _key(p, key: str, help: str, **kw) -> None:  # noqa: A002
    """A flag that is also a TOML key: absent from the namespace unless given (SUPPRESS),
    its real default in the help."""
    help_ = f"{help} (default: {CRAWL_DEFAULTS[key]}; file key {key})"
    p.add_argument(
        "--" + key.replace("_", "-"), dest=key, default=argparse.SUPPRESS, help=help_, **kw
    )


def _configure_crawl(p) -> None:
    p.add_argument(
        "--config",
        type=in_file,
        default=None,
        metavar="TOML",
        help="TOML file with the keys below and range.<field> = [lo, hi]; a flag given "
        "wins over the file, the file over the defaults",
    )
    p.add_argument("--out", type=out_dir, default="results/sweep_crawl", help="output folder")
    p.add_argument(
        "--overwrite",
        action="store_true",
        help="delete the finished chunks in OUT/chunks and start afresh (default: resume "
        "them; a folder of another configuration is refused)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument(
        "--arm-contacts",
        action="store_true",
        help="check every design's legs (and the floor) against the arms at rest on one "
        "batched MJX model and mark the designs that touch infeasible",
    )
    _key(p, "n_designs", "number of random designs", type=int_range(1))
    _key(p, "chunk", "designs per chunk (a resume point)", type=int_range(1))
    _key(p, "seed", "random seed of the design sample", type=int_range(0))
    _key(p, "theta0", "least bent body angle (rad)", type=float)
    _key(p, "theta1", "most bent body angle (rad)", type=float)
    _key(p, "n_half", "samples per half cycle", type=int_range(2))
    _key(p, "period", "cycle period (s)", type=float)
    _key(p, "top_k", "rows of the best-design table", type=int_range(1))
    _key(p, "refine_k", "best designs to refine (0: none)", type=int_range(0))
    _key(p, "refine_steps", "Adam steps of the refinement", type=int_range(0))
    _key(
        p, "solver", "beta solver: implicit-diff Newton or the closed form (same root)",
        choices=("newton", "closed"),
    )  # fmt: skip
    _key(
        p, "rear", "reading of Eqs. 15-16: the rear leg as the mirror image of the front "
        "one (MODEL.md erratum) or the signs as printed (for comparison)",
        choices=REAR_READINGS,
    )  # fmt: skip

    def run(args) -> int:
        from ojax.crawl.sweep import crawl_actuation, crawl_box

        cfg = crawl_config(args)
        lo, hi = crawl_box(cfg)
        run_crawl_experiment(
            Path(args.out),
            n_designs=cfg["n_designs"],
            chunk=cfg["chunk"],
            seed=cfg["seed"],
            actuation=crawl_actuation(cfg),
            top_k=cfg["top_k"],
            refine_k=cfg["refine_k"],
            refine_steps=cfg["refine_steps"],
            progress=not args.no_progress,
            solver=cfg["solver"],
            rear=cfg["rear"],
            lo=lo,
            hi=hi,
            overwrite=args.overwrite,
            arm_contacts=args.arm_contacts,
        )
        return 0

    p.set_defaults(func=run)


register_sweep("crawl", _configure_crawl, help="crawl design sweep (stride vs sway)")


def register(sub) -> None:
    p = sub.add_parser("sweep", help="batched design sweeps: " + ", ".join(sorted(_SWEEPS)))
    models = p.add_subparsers(dest="model", metavar="MODEL", parser_class=type(p))
    models.required = True
    for name, (configure, help_) in sorted(_SWEEPS.items()):
        configure(models.add_parser(name, help=help_))
