"""``ojax crawl``: Fig. 6 (ground reaction and friction forces of the crawl cycle)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ojax.crawl.dynamics import Actuation, crawl_cycle
from ojax.crawl.forces import fig6_forces
from ojax.design import CrawlDesign
from ojax.sweep.store import save_json_atomic


def run(out: Path, n_half: int = 16) -> dict:
    """Fig. 6 for the default design and mu in {0.1, ..., 0.5}; returns metrics."""
    from ojax.viz.crawl import plot_fig6

    out = Path(out)
    design = CrawlDesign().validate()
    actuation = Actuation(n_half=n_half).validate()
    data = fig6_forces(design, actuation=actuation)
    path = plot_fig6(data, out / "fig6_crawl_forces.png")
    c = crawl_cycle(actuation.profile(), actuation.dt, design)
    metrics = {
        "figure": str(path),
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
        f"Fig. 6: normal forces in [{min(v[0] for v in metrics['F_R_range_N'].values()):.3f}, "
        f"{max(v[1] for v in metrics['F_R_range_N'].values()):.3f}] N for mu in "
        f"{metrics['mus']}; default design stride {metrics['default_design']['stride_mm']:.2f} mm, "
        f"sway {metrics['default_design']['sway_mm']:.2f} mm; wrote {path}"
    )
    return metrics


def register(sub) -> None:
    p = sub.add_parser("crawl", help="Fig. 6: crawl ground reaction and friction forces")
    p.add_argument("--out", default="results/crawl", help="output folder")
    p.set_defaults(func=lambda args: (run(Path(args.out)), 0)[1])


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
