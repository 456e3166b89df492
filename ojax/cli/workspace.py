"""``ojax workspace``: Fig. "Swimming"-A without the gait, and the workspace extents."""

from __future__ import annotations

from pathlib import Path

from ojax.cli._args import int_range, out_dir
from ojax.cli._io import note

PROG = "ojax workspace"
MM = 1e3


def workspace_extents(ws) -> dict:
    """Min/max of the paddle position over the feasible grid of a :class:`ojax.Workspace`,
    per axis, in m."""
    import numpy as np

    p = np.asarray(ws.position)[np.asarray(ws.feasible)]
    return {ax: (float(p[:, i].min()), float(p[:, i].max())) for i, ax in enumerate("xyz")}


def run(out: Path, n: int = 48) -> dict:
    """Evaluate the default design's workspace on an n^3 grid, plot it, return metrics."""
    from ojax.arm.joint_space import workspace
    from ojax.design import ArmDesign

    note(PROG, f"evaluating the default arm on a {n}^3 joint grid ...")
    design = ArmDesign().validate()
    ws = workspace(design, n)
    ext = workspace_extents(ws)
    path = Path(out) / "fig_swimming_A_workspace.png"
    note(PROG, f"drawing {path} ...")
    from ojax.viz.common import plot_workspace

    plot_workspace(ws, path)
    print(f"workspace of the default arm, {n}^3 = {n**3} configurations:")
    for ax, (lo, hi) in ext.items():
        print(f"  {ax}: [{lo * MM:8.2f}, {hi * MM:8.2f}] mm  (span {(hi - lo) * MM:.2f} mm)")
    area = ws.area[ws.feasible]
    print(
        f"  projected area: [{float(area.min()) * MM**2:.1f}, {float(area.max()) * MM**2:.1f}] mm^2"
    )
    print(f"wrote {path}")
    return {
        "n": n,
        "configurations": n**3,
        "extents_mm": {k: [v[0] * MM, v[1] * MM] for k, v in ext.items()},
        "area_mm2": [float(area.min()) * MM**2, float(area.max()) * MM**2],
        "figure": str(path),
    }


def register(sub) -> None:
    p = sub.add_parser("workspace", help="arm workspace point cloud coloured by projected area")
    p.add_argument("--out", type=out_dir, default="results/workspace", help="output folder")
    p.add_argument(
        "--n",
        type=int_range(2, 1024, "grid points per joint"),
        default=48,
        help="grid points per joint",
    )
    p.set_defaults(func=lambda args: (run(Path(args.out), args.n), 0)[1])


def reproduce(out_dir: Path, quick: bool = False) -> dict:
    return run(out_dir, n=16 if quick else 48)
