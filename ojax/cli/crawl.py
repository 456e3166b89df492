"""``ojax crawl``: Fig. 6 (ground reaction and friction forces of the crawl cycle)."""

from __future__ import annotations

from pathlib import Path

from ojax.cli._args import out_dir, out_file
from ojax.cli._io import note
from ojax.cli.sweep import REAR_READINGS

PROG = "ojax crawl"


def run(out: Path, n_half: int = 16, *, rear: str = "mirror", figure=None) -> dict:
    """Fig. 6 for the default design and mu in {0.1, ..., 0.5}; returns metrics.

    Writes ``fig6_crawl.json`` into ``out`` and the figure to ``figure`` (default
    ``out/fig6_crawl_forces.png``). Fig. 6 uses the paper's no-slip anchoring
    (:func:`ojax.fig6_forces`); the default design's stride and sway use the slip model
    (:func:`ojax.crawl_cycle`'s default), both with the reading ``rear`` of Eqs. 15-16.
    """
    import numpy as np

    from ojax.crawl.dynamics import Actuation, crawl_cycle
    from ojax.crawl.forces import fig6_forces
    from ojax.crawl.geometry import check_rear
    from ojax.design import CrawlDesign
    from ojax.sweep.store import save_json_atomic

    check_rear(rear)
    out = Path(out)
    design = CrawlDesign().validate()
    actuation = Actuation(n_half=n_half).validate()
    note(PROG, "computing the Fig. 6 forces of the default design for five frictions ...")
    data = fig6_forces(design, actuation=actuation, rear=rear)
    title = f"Fig. 6: default design, {rear} rear leg, no-slip anchoring"
    fig_path = out / "fig6_crawl_forces.png" if figure is None else Path(figure)
    note(PROG, f"drawing {fig_path} ...")
    from ojax.viz.crawl import plot_fig6

    path = plot_fig6(data, fig_path, title=title)
    c = crawl_cycle(actuation.profile(), actuation.dt, design, rear=rear)
    metrics = {
        "figure": str(path),
        "rear": rear,
        "fig6_anchoring": "no_slip",
        "mus": data.mus.tolist(),
        "F_R_range_N": {
            k: [float(np.min(getattr(data, k))), float(np.max(getattr(data, k)))]
            for k in ("F_R_front", "F_R_rear")
        },
        "default_design": {
            "stride_mm": float(c.stride) * 1e3,
            "sway_mm": float(c.sway) * 1e3,
            "height_mm": float(c.height) * 1e3,
            "length_mm": float(c.length) * 1e3,
            "feasible": bool(c.feasible),
        },
    }
    save_json_atomic(out / "fig6_crawl.json", metrics)
    print(
        f"Fig. 6 ({rear} rear leg, no slip): normal forces in [{min(v[0] for v in metrics['F_R_range_N'].values()):.3f}, "
        f"{max(v[1] for v in metrics['F_R_range_N'].values()):.3f}] N for mu in "
        f"{metrics['mus']}; default design stride {metrics['default_design']['stride_mm']:.2f} mm, "
        f"sway {metrics['default_design']['sway_mm']:.2f} mm; wrote {path}"
    )
    return metrics


def register(sub) -> None:
    p = sub.add_parser("crawl", help="Fig. 6: crawl ground reaction and friction forces")
    p.add_argument("--out", type=out_dir, default="results/crawl", help="output folder")
    p.add_argument(
        "--figure",
        type=out_file,
        default=None,
        help="where to write the figure (default: OUT/fig6_crawl_forces.png)",
    )
    p.add_argument(
        "--rear",
        choices=REAR_READINGS,
        default="mirror",
        help="reading of Eqs. 15-16: the rear leg as the mirror image of the front one "
        "(MODEL.md erratum) or the signs as printed (for comparison)",
    )
    p.set_defaults(
        func=lambda args: (run(Path(args.out), rear=args.rear, figure=args.figure), 0)[1]
    )


def reproduce(out_dir: Path, quick: bool = False) -> dict:
    """Fig. 6 plus the crawl sweep (1e6 designs; 20000 with quick) and its refinement."""
    from ojax.cli.sweep import run_crawl_experiment

    metrics = run(out_dir)
    sweep = run_crawl_experiment(
        Path(out_dir) / "sweep",
        n_designs=20_000 if quick else 1_000_000,
        chunk=10_000 if quick else 65536,
        refine_k=2 if quick else 4,
        refine_steps=10 if quick else 100,
        progress=not quick,
    )
    metrics["sweep"] = {
        k: sweep[k]
        for k in ("n_designs", "n_feasible", "n_pareto", "sweep_s", "compile_s", "friction_finding")
    }
    metrics["sweep"]["refinement"] = (
        None
        if sweep["refinement"] is None
        else {k: sweep["refinement"][k] for k in ("stride0_mm", "stride_mm", "improved")}
    )
    return metrics
