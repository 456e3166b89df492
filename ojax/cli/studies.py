"""MJX studies behind ``ojax robot``: crawl stride vs friction, swimming speed per gait.

Both write a table (CSV and Markdown), a figure and return JSON-able metrics. Lengths are
stored in SI; tables and plots show mm and mm/s.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import ojax
from ojax.cli._args import QUICK_GRID, QUICK_K, QUICK_STEPS
from ojax.crawl.dynamics import DEFAULT_ACTUATION, Actuation
from ojax.design import ArmDesign, CrawlDesign, Fluid
from ojax.mjx.contact import check_contacts, check_gait
from ojax.mjx.mjcf import CATEGORIES
from ojax.mjx.rollout import analytic_stride, crawl_rollout, no_slip_stride, swim_rollout
from ojax.sweep.store import save_text_atomic
from ojax.swim.trajectory import DEFAULT_PERIOD
from ojax.viz.mjx import plot_crawl_study, plot_swim_study

MM = 1e3


#: A crawl stride counts as zero (no direction) below this fraction of the MJX model's
#: no-slip stride: the scale of the anchor slip the rollouts measure (MODEL.md).
ZERO_FRACTION = 0.10


def same_direction(stride_mjx, stride_analytic, zero: float):
    """Per cell: both strides have the same sign, or both lie below ``zero`` (m) in size.

    Arguments:
        stride_mjx, stride_analytic: (n,) strides per cycle (m).
        zero: a stride of at most this size has no direction (m), >= 0.

    Returns:
        (n,) bool.
    """
    a, b = np.asarray(stride_mjx), np.asarray(stride_analytic)
    both_zero = (np.abs(a) < zero) & (np.abs(b) < zero)
    return both_zero | ((np.sign(a) == np.sign(b)) & (np.abs(b) >= zero))


def crawl_study(
    out: Path,
    quick: bool = False,
    crawl: CrawlDesign | None = None,
    actuation: Actuation = DEFAULT_ACTUATION,
) -> dict:
    """Crawl rollouts over a toe x sole friction grid vs the analytic stride.

    Grid: mu in {0.1, ..., 0.5} for toe and sole (the paper's values; quick: {0.1, 0.3,
    0.5}), both feet alike, one MJX batch; 3 cycles (quick: 2) of the actuation's period
    (default 1 s) after a 0.3 s ramp. The actuation's theta0, theta1 and period drive
    both the MJX rollouts and the analytic reference (:func:`ojax.mjx.analytic_stride`;
    the headline is the mirror reading of Eqs. 15-16, the printed one is listed too).
    Per cell: the MJX stride, the analytic stride, their ratio, the measured slip of the
    anchors per cycle and the front foot's share of the load (:class:`ojax.CrawlRollout`);
    ``same_direction`` with ``ZERO_FRACTION`` of the no-slip stride
    (:func:`ojax.mjx.no_slip_stride`) as zero.
    Writes ``crawl_stride.csv``, ``crawl_stride.md`` and ``fig_mjx_crawl.png``.
    """
    crawl = CrawlDesign() if crawl is None else crawl
    actuation = actuation.validate()
    theta0, theta1 = actuation.theta0, actuation.theta1
    mus = np.array([0.1, 0.3, 0.5]) if quick else np.round(0.1 * np.arange(1, 6), 2)
    mt, ms = (g.ravel() for g in np.meshgrid(mus, mus, indexing="ij"))
    n_cycles = 2 if quick else 3
    r = crawl_rollout(mt, ms, crawl, actuation=actuation, n_cycles=n_cycles)
    an = analytic_stride(mt, ms, crawl, actuation=actuation)
    stride = np.asarray(r.stride, np.float64)
    mirror, printed = an["mirrored"], an["printed"]
    bound = no_slip_stride(crawl, actuation=actuation)
    zero = ZERO_FRACTION * abs(bound)
    agree = same_direction(stride, mirror, zero)
    has_ratio = np.abs(mirror) >= zero
    ratio = np.where(has_ratio, stride / np.where(has_ratio, mirror, 1.0), np.nan)
    slip = np.asarray(r.slip_per_cycle(), np.float64)
    load_front = np.asarray(r.load_front(), np.float64)
    rows = [
        "mu_toe,mu_sole,stride_mjx_mm,stride_analytic_mirrored_mm,ratio,anchor_slip_mm,"
        "load_front,same_direction,stride_analytic_printed_mm,z_min_mm,ok"
    ]
    md = [
        f"Crawl stride per cycle, theta {theta0} -> {theta1} rad, {n_cycles} cycles of "
        f"{actuation.period:g} s (MJX) vs the analytic model (ojax.crawl_cycle)\n",
        "| mu_toe | mu_sole | MJX (mm) | analytic, mirror (mm) | ratio | anchor slip (mm) "
        "| front load | analytic, Eq. 15-16 printed (mm) |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for k in range(mt.shape[0]):
        rows.append(
            f"{mt[k]:.2f},{ms[k]:.2f},{stride[k] * MM:.4f},{mirror[k] * MM:.4f},"
            f"{ratio[k]:.4f},{slip[k] * MM:.4f},{load_front[k]:.4f},{bool(agree[k])},"
            f"{printed[k] * MM:.4f},{float(r.z_min[k]) * MM:.3f},{bool(r.ok[k])}"
        )
        rt = f"{ratio[k]:.2f}" if has_ratio[k] else "—"
        md.append(
            f"| {mt[k]:.1f} | {ms[k]:.1f} | {stride[k] * MM:.2f} | {mirror[k] * MM:.2f} | {rt} "
            f"| {slip[k] * MM:.2f} | {load_front[k]:.2f} | {printed[k] * MM:.2f} |"
        )
    tail = (
        f"\nNo-slip stride of the MJX model (rolling toes): {bound * MM:.2f} mm per cycle; "
        "MJX = no-slip + anchor slip (the slip of the front foot while the body bends and "
        "of the rear foot while it unbends, per cycle). Same direction in "
        f"{int(agree.sum())} of {agree.size} cells (zero: |stride| < {zero * MM:.2f} mm)."
    )
    out = Path(out)
    save_text_atomic(out / "crawl_stride.csv", "\n".join(rows) + "\n")
    save_text_atomic(out / "crawl_stride.md", "\n".join(md) + "\n" + tail + "\n")

    fig_path = plot_crawl_study(out / "fig_mjx_crawl.png", r, an, bound, mus, mt, ms)
    best = int(np.argmax(stride))
    res = {
        "theta": [theta0, theta1],
        "n_settings": int(mt.shape[0]),
        "stride_mjx_mm": (stride * MM).tolist(),
        "stride_analytic_mirrored_mm": (mirror * MM).tolist(),
        "stride_analytic_printed_mm": (printed * MM).tolist(),
        "ratio": [None if not np.isfinite(v) else float(v) for v in ratio],
        "anchor_slip_mm": (slip * MM).tolist(),
        "load_front": load_front.tolist(),
        "no_slip_stride_mm": bound * MM,
        "zero_mm": zero * MM,
        "same_direction": agree.tolist(),
        "same_direction_all": bool(np.all(agree)),
        "mu_toe": mt.tolist(),
        "mu_sole": ms.tolist(),
        "best": {
            "mu_toe": float(mt[best]),
            "mu_sole": float(ms[best]),
            "stride_mm": float(stride[best] * MM),
        },  # fmt: skip
        "forward_iff_sole_grips": bool(np.all(stride[ms > mt] > 0) and np.all(stride[ms < mt] < 0)),
        "all_ok": bool(np.all(r.ok)),
        "figure": str(fig_path),
    }
    own = np.flatnonzero(
        np.isclose(mt, float(np.asarray(crawl.mu_toe_f)))
        & np.isclose(ms, float(np.asarray(crawl.mu_sole_f)))
    )
    if own.size:  # the design's own frictions are a cell of the grid
        k = int(own[0])
        res["design_cell"] = {
            "mu_toe": float(mt[k]),
            "mu_sole": float(ms[k]),
            "stride_mjx_mm": float(stride[k] * MM),
            "stride_analytic_mirrored_mm": float(mirror[k] * MM),
            "ratio": float(ratio[k]),
            "anchor_slip_mm": float(slip[k] * MM),
        }
    return res


def swim_study(out: Path, quick: bool = False, arm: ArmDesign | None = None) -> dict:
    """Swimming rollouts of the planned (A*) and the optimized gait; speed per gait.

    Gaits: ``plan_gait`` (n = 16; quick: 8) with and without ``avoid_contacts`` and
    ``optimize_gait`` (default settings; quick: K = 2 and fewer steps), all at the trajectory
    optimizer's period. Writes ``swim_speed.md`` and ``fig_mjx_swim.png``.
    """
    arm = ArmDesign() if arm is None else arm
    fluid = Fluid()
    n = QUICK_GRID if quick else 16
    plan = ojax.plan_gait(arm, n=n, fluid=fluid)
    plan_safe = ojax.plan_gait(arm, n=n, fluid=fluid, avoid_contacts=True)
    kw = dict(K=QUICK_K, steps=QUICK_STEPS) if quick else dict(steps=(200, 100))
    opt = ojax.optimize_gait(arm, fluid=fluid, **kw)
    names = ["A* (plan_gait)", "A* avoid_contacts", "optimized (optimize_gait)"]
    gaits = [plan, plan_safe, opt.trajectory]
    n_cycles = 2 if quick else 20  # the speed settles with a time constant of seconds
    r = swim_rollout(gaits, arm, fluid=fluid, period=DEFAULT_PERIOD, n_cycles=n_cycles)
    speed = np.asarray(r.speed)
    md = [
        f"Forward speed in MJX (blade-element paddles via xfrc_applied, surge only), "
        f"period {DEFAULT_PERIOD} s, mean over cycles {n_cycles // 2 + 1}..{n_cycles}\n",
        "| gait | speed (mm/s) | max joint tracking error (deg) |",
        "|---|---:|---:|",
    ]
    for k, name in enumerate(names):
        md.append(f"| {name} | {speed[k] * MM:.2f} | {np.degrees(float(r.q_err[k])):.1f} |")
    out = Path(out)
    save_text_atomic(out / "swim_speed.md", "\n".join(md) + "\n")
    fig_path = plot_swim_study(out / "fig_mjx_swim.png", r, names)
    return {
        "gaits": names,
        "speed_mm_s": (speed * MM).tolist(),
        "q_err_deg": np.degrees(np.asarray(r.q_err)).tolist(),
        "all_ok": bool(np.all(r.ok)),
        "plan_found": [bool(plan.found), bool(plan_safe.found)],
        "figure": str(fig_path),
    }


def contact_study(arm: ArmDesign | None = None, n: int = 16, crawl=None) -> dict:
    """Colliding workspace nodes per category, and whether the A* gaits are clear."""
    arm = ArmDesign() if arm is None else arm
    ws = ojax.workspace(arm, n)
    col = np.asarray(check_contacts(np.asarray(ws.q), arm, crawl).colliding)
    counts = {c: int(col[:, k].sum()) for k, c in enumerate(CATEGORIES)}
    counts["any"] = int(col.any(axis=1).sum())
    plan = ojax.plan_gait(arm, n=n)
    safe = ojax.plan_gait(arm, n=n, avoid_contacts=True, body=crawl)
    res = {}
    for name, p in (("plan", plan), ("plan_avoid_contacts", safe)):
        rep = check_gait(np.asarray(p.cycle.q)[: int(p.cycle.length)], arm, crawl)
        res[name] = {
            "waypoints": int(p.cycle.length),
            "colliding_waypoints": int(np.asarray(rep.any).sum()),
            "min_distance_mm": dict(
                zip(CATEGORIES, (np.asarray(rep.distance).min(0) * MM).tolist(), strict=True)
            ),
            "net_strength_m3": float(p.net_strength),
        }
    return {"n": n, "colliding_nodes": counts, **res}
