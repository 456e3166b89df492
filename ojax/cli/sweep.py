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

import time
from collections.abc import Callable
from pathlib import Path

from ojax.cli._args import int_range
from ojax.crawl.dynamics import DEFAULT_ACTUATION, Actuation
from ojax.crawl.experiment import crawl_experiment, sweep_arrays
from ojax.crawl.sweep import SWEEP_HI, SWEEP_LO, crawl_actuation, crawl_box, crawl_sweep_schema
from ojax.sweep.config import load_config, validate_config
from ojax.sweep.store import save_json_atomic, save_npz_atomic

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
    actuation: Actuation = DEFAULT_ACTUATION,
    top_k: int = 10,
    refine_k: int = 4,
    refine_steps: int = 100,
    progress: bool = True,
    solver: str = "newton",
    lo=None,
    hi=None,
) -> dict:
    """:func:`ojax.crawl.experiment.crawl_experiment` into ``out``; returns its JSON metrics.

    Writes ``crawl_sweep.npz`` (designs, objectives, Pareto mask), ``crawl_sweep.json``
    (counts, timings, table, finding, refinement), ``crawl_pareto.png`` and
    ``crawl_refine.png`` into ``out`` (atomically), and prints a summary. The sweep
    resumes from ``out/chunks``.
    """
    from ojax.viz.crawl import plot_pareto, plot_refinement

    out = Path(out)
    t0 = time.perf_counter()
    res = crawl_experiment(
        n_designs, chunk=chunk, seed=seed, actuation=actuation, top_k=top_k,
        refine_k=refine_k, refine_steps=refine_steps, progress=progress, solver=solver,
        lo=SWEEP_LO if lo is None else lo, hi=SWEEP_HI if hi is None else hi,
        store_dir=out / "chunks",
    )  # fmt: skip
    r = res.sweep
    save_npz_atomic(out / "crawl_sweep.npz", sweep_arrays(r))
    obj = r.objectives
    plot_pareto(obj.stride, obj.sway, obj.feasible, r.pareto, out / "crawl_pareto.png")
    if res.refinement is not None:
        plot_refinement(res.refinement.history, out / "crawl_refine.png")
    metrics = res.metrics
    metrics["total_s"] = time.perf_counter() - t0  # the whole command, files included
    save_json_atomic(out / "crawl_sweep.json", metrics)
    _print_summary(metrics)
    return metrics


def _print_summary(m: dict) -> None:
    print(
        f"crawl sweep: {m['n_designs']} designs on {m['n_devices']} device(s), "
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


def _configure_crawl(p) -> None:
    p.add_argument(
        "--n-designs",
        type=int_range(1),
        default=1_000_000,
        help="number of random designs (default 1e6)",
    )
    p.add_argument("--chunk", type=int_range(1), default=65536, help="designs per chunk")
    p.add_argument("--seed", type=int, default=0, help="random seed of the design sample")
    p.add_argument("--out", default="results/sweep_crawl", help="output folder")
    p.add_argument("--theta0", type=float, default=0.1, help="least bent body angle (rad)")
    p.add_argument("--theta1", type=float, default=0.5, help="most bent body angle (rad)")
    p.add_argument("--n-half", type=int_range(2), default=8, help="samples per half cycle")
    p.add_argument("--period", type=float, default=1.0, help="cycle period (s)")
    p.add_argument("--top-k", type=int_range(1), default=10, help="rows of the best-design table")
    p.add_argument("--refine-k", type=int, default=4, help="best designs to refine (0: none)")
    p.add_argument("--refine-steps", type=int, default=100, help="Adam steps of the refinement")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument(
        "--config",
        default=None,
        help="TOML file with these options and range.<field> = [lo, hi] (flags given win)",
    )
    p.add_argument(
        "--solver",
        choices=("newton", "closed"),
        default="newton",
        help="beta solver: implicit-diff Newton (default) or the closed form (same root)",
    )

    def run(args) -> int:
        schema = crawl_sweep_schema()
        cfg = load_config(args.config, schema) if args.config else validate_config({}, schema)
        for key in ("n_designs", "chunk", "seed", "theta0", "theta1", "n_half", "period",
                    "top_k", "refine_k", "refine_steps", "solver"):  # fmt: skip
            if getattr(args, key) != p.get_default(key):  # a flag given on the command line
                cfg[key] = validate_config({key: getattr(args, key)}, schema)[key]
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
            lo=lo,
            hi=hi,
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
