"""``ojax swim``: the self-propelled swimmer: strokes compared, turning, path following (a
square, and in a full run a figure eight), the optimized strokes' contact check (full run),
co-design; Markdown tables, figures, a GIF and a JSON of metrics."""

from __future__ import annotations

import math
import time
from pathlib import Path

from ojax.cli._args import QUICK_GRID, QUICK_K, QUICK_STEPS, out_dir
from ojax.cli._io import note, quiet_mjx

PROG = "ojax swim"
MM = 1e3
#: Target yaw rates of the turning study (deg/s).
TURN_TARGETS_DEG = (20.0, 40.0, 60.0)

#: Sizes of a full run and of ``--quick`` (a smoke run; it leaves out the figure eight and
#: the MJX contact check, each a compilation of its own; the A* grid and the impulse
#: optimization are the shared ``--quick`` sizes of ``ojax.cli._args``).
SIZES = {
    "full": dict(
        n=16, K=3, steps=(200, 100), swim_steps=(60, 20), mjx=True, mjx_cycles=20, m=100,
        turn_steps=300, turn_lr=0.01, turn_ramp=0.4, turn_grid=7, turn_dt=1 / 32, turn_cycles=6,
        path_side=0.3, path_speed=0.06, path_adam=400, path_stages=4, path_steps=16,
        eight=True, eight_size=0.3, eight_adam=600, eight_stages=8, contacts=True,
        contact_m=40, gif_frames=80, cd_steps=100, sweep_n=256, cd_dt=1 / 32,
    ),
    "quick": dict(
        n=QUICK_GRID, K=QUICK_K, steps=QUICK_STEPS, swim_steps=(10, 0), mjx=False, mjx_cycles=2, m=32,
        turn_steps=16, turn_lr=0.1, turn_ramp=0.25, turn_grid=3, turn_dt=1 / 16, turn_cycles=2,
        path_side=0.1, path_speed=0.06, path_adam=8, path_stages=2, path_steps=8,
        eight=False, eight_size=0.1, eight_adam=8, eight_stages=2, contacts=False,
        contact_m=8, gif_frames=12, cd_steps=4, sweep_n=8, cd_dt=1 / 16,
    ),
}  # fmt: skip


def _f(x) -> float:
    return float(x)


def run(out: Path, quick: bool = False) -> dict:
    """Run every stage for the default design into ``out``; return the metrics."""
    import jax
    import jax.numpy as jnp
    import numpy as np

    from ojax.design import ArmDesign, Fluid
    from ojax.mjx.mjcf import CATEGORIES
    from ojax.sweep.store import atomic_write, save_json_atomic, save_npz_atomic
    from ojax.swim.body import SwimBody
    from ojax.swim.selfprop_codesign import (
        CODESIGN_FIELDS,
        MAX_ARM_LENGTH,
        arm_length,
        codesign,
        codesign_sweep,
    )
    from ojax.swim.selfprop_compare import compare_swim_strokes, stroke_contacts
    from ojax.swim.selfprop_path import (
        figure_eight_course,
        follow_path,
        rollout_cycles,
        square_course,
    )
    from ojax.swim.selfprop_turn import optimize_turn
    from ojax.swim.trajectory import DEFAULT_PERIOD

    S = SIZES["quick" if quick else "full"]
    if S["mjx"]:
        quiet_mjx()  # MuJoCo's notices about optional backends go to stderr
    out = Path(out)
    arm, body, fluid = ArmDesign().validate(), SwimBody().validate(), Fluid().validate()
    timings = {}

    note(PROG, f"comparing four strokes (A* n = {S['n']}, K = {S['K']}; MJX: {S['mjx']}) ...")
    t0 = time.perf_counter()
    cmp = compare_swim_strokes(
        arm, body, fluid, n=S["n"], K=S["K"], steps=S["steps"], swim_steps=S["swim_steps"],
        mjx=S["mjx"], mjx_cycles=S["mjx_cycles"], m=S["m"],
    )  # fmt: skip
    timings["compare"] = time.perf_counter() - t0
    atomic_write(out / "swim_strokes.md", lambda f: f.write(cmp.table.encode()))
    print(cmp.table)
    base = cmp.coef[2]  # the speed optimum
    strokes = {
        name: {
            "cruise_speed_m_s": _f(cmp.model.cruise_speed[k]),
            "cost_of_transport": _f(cmp.model.cost_of_transport[k]),
            "work_J": _f(cmp.model.work[k]),
            "fixed_impulse_Ns": _f(cmp.fixed_impulse[k]),
            "mjx_speed_m_s": None if cmp.mjx is None else _f(cmp.mjx.speed[k]),
        }
        for k, name in enumerate(cmp.names)
    }

    note(PROG, f"turning: {TURN_TARGETS_DEG} deg/s and the largest yaw rate ...")
    t0 = time.perf_counter()
    targets = [math.radians(x) for x in TURN_TARGETS_DEG] + [None]
    turn = optimize_turn(
        arm, targets, base=base, body=body, fluid=fluid, steps=S["turn_steps"],
        lr=S["turn_lr"], ramp=S["turn_ramp"], grid=S["turn_grid"], dt=S["turn_dt"],
    )  # fmt: skip
    jax.block_until_ready(turn)
    timings["turn"] = time.perf_counter() - t0
    names = [f"{x:.0f} deg/s" for x in TURN_TARGETS_DEG] + ["largest yaw rate"]
    turns, runs = [], {}
    for i, name in enumerate(names):
        turns.append({
            "name": name,
            "target_deg_s": math.degrees(_f(turn.target_yaw_rate[i])),
            "yaw_rate_deg_s": math.degrees(_f(turn.yaw_rate[i])),
            "cruise_speed_m_s": _f(turn.cruise_speed[i]),
            "sway_speed_m_s": _f(turn.sway_speed[i]),
            "turning_radius_m": _f(turn.turning_radius[i]),
            "speed_loss": _f(turn.speed_loss[i]),
            "seed_beta": np.asarray(turn.seed[i]).tolist(),
            "converged": bool(turn.converged[i]),
        })  # fmt: skip
    # the turns from rest for the figure: the rollout over periods (swim_simulate's start-up
    # run, without its periodic orbit), all four in one batch
    n_c, steps = S["turn_cycles"], round(DEFAULT_PERIOD / S["turn_dt"])
    roll = jax.jit(
        jax.vmap(lambda cl, cr: rollout_cycles(
            jnp.broadcast_to(cl, (n_c,) + cl.shape), jnp.broadcast_to(cr, (n_c,) + cr.shape),
            arm, body, fluid, DEFAULT_PERIOD, steps).pose)
    )(turn.left, turn.right)  # fmt: skip
    for i, name in enumerate(names):
        runs[f"{name}: {math.degrees(_f(turn.yaw_rate[i])):.1f} deg/s"] = np.asarray(roll[i])
    reached = [t for t in turns if t["converged"]]
    min_radius = min((t["turning_radius_m"] for t in reached), default=None)
    print(
        "| turn | yaw rate (deg/s) | surge (mm/s) | sway (mm/s) | radius (mm) | speed loss | converged |"
    )
    print("|---|---:|---:|---:|---:|---:|---|")
    for t in turns:
        print(f"| {t['name']} | {t['yaw_rate_deg_s']:.2f} | {t['cruise_speed_m_s'] * MM:.1f} "
              f"| {t['sway_speed_m_s'] * MM:.1f} | {t['turning_radius_m'] * MM:.1f} "
              f"| {t['speed_loss']:.3f} | {t['converged']} |")  # fmt: skip

    def follow(what, key, course, adam_steps, stages):
        note(PROG, f"path following: {what} ...")
        t0 = time.perf_counter()
        p = follow_path(
            base, course, arm, body, fluid, speed=S["path_speed"], steps=S["path_steps"],
            adam_steps=adam_steps, stages=stages,
        )  # fmt: skip
        jax.block_until_ready(p)
        timings[key] = time.perf_counter() - t0
        print(f"{what}: RMS error {_f(p.rms_error) * MM:.1f} mm, max {_f(p.max_error) * MM:.1f} mm, "
              f"waypoints {np.round(np.asarray(p.waypoint_error, np.float64) * MM, 1).tolist()} mm")  # fmt: skip
        return p

    square = f"a square of {S['path_side'] * MM:.0f} mm sides"
    path = follow(square, "path", square_course(S["path_side"]), S["path_adam"], S["path_stages"])

    def path_metrics(p, course):
        return {
            "course": course,
            "reference_speed_m_s": S["path_speed"],
            "cycles": int(p.beta.shape[0]),
            "rms_error_m": _f(p.rms_error),
            "max_error_m": _f(p.max_error),
            "waypoint_error_m": np.asarray(p.waypoint_error).tolist(),
            "loss": [_f(p.init_loss), _f(p.loss)],
            "converged": bool(p.converged),
        }

    eight = None
    if S["eight"]:
        eight = follow(
            f"a figure eight of {S['eight_size'] * MM:.0f} mm", "figure_eight",
            figure_eight_course(S["eight_size"]), S["eight_adam"], S["eight_stages"],
        )  # fmt: skip

    contacts = None
    if S["contacts"]:
        note(PROG, "contact check of the optimized strokes (MJX) ...")
        t0 = time.perf_counter()
        checked = {name: cmp.coef[k] for k, name in enumerate(cmp.names) if cmp.coef[k] is not None}
        for i, name in enumerate(names):
            checked[f"turn, {name}"] = (turn.left[i], turn.right[i])
        contacts = stroke_contacts(checked, arm, m=S["contact_m"])
        timings["contacts"] = time.perf_counter() - t0
        atomic_write(out / "swim_contacts.md", lambda f: f.write(contacts.table.encode()))
        print(contacts.table)

    note(PROG, f"co-design ({S['cd_steps']} Adam steps) and a sweep of {S['sweep_n']} designs ...")
    t0 = time.perf_counter()
    cd = codesign(base, arm, body, fluid, steps=S["cd_steps"], dt=S["cd_dt"])
    sw = codesign_sweep(base, S["sweep_n"], 0, arm, body, fluid, dt=S["cd_dt"])
    best = np.asarray(sw.params[int(sw.best)])
    sw_opt = codesign(base, arm, body, fluid, start=best, freeze_design=True,
                      steps=S["cd_steps"], dt=S["cd_dt"])  # fmt: skip
    # the gradient co-design again, started from the sweep's best design (same program)
    cd_sw = codesign(base, arm, body, fluid, start=best, steps=S["cd_steps"], dt=S["cd_dt"])
    jax.block_until_ready((cd, sw, sw_opt, cd_sw))
    timings["codesign"] = time.perf_counter() - t0

    def design(p):
        return {f: _f(p[i]) for i, f in enumerate(CODESIGN_FIELDS)}

    codesign_m = {
        "envelope_m": MAX_ARM_LENGTH,
        "default": {"design": design([getattr(arm, f) for f in CODESIGN_FIELDS]),
                    "arm_length_m": _f(arm_length(arm)), "cruise_speed_m_s": _f(cd.init_speed)},
        "codesign": {"design": design(cd.params), "arm_length_m": _f(cd.arm_length),
                     "cruise_speed_m_s": _f(cd.cruise_speed), "converged": bool(cd.converged)},
        "sweep": {"n": S["sweep_n"], "feasible": int(np.sum(np.asarray(sw.feasible))),
                  "best_design": design(best),
                  "best_cruise_speed_base_stroke_m_s": _f(sw.cruise_speed[int(sw.best)]),
                  "best_cruise_speed_reoptimized_m_s": _f(sw_opt.cruise_speed)},
        "codesign_from_sweep_best": {
            "design": design(cd_sw.params), "arm_length_m": _f(cd_sw.arm_length),
            "cruise_speed_m_s": _f(cd_sw.cruise_speed), "converged": bool(cd_sw.converged)},
    }  # fmt: skip
    print(f"co-design: {_f(cd.init_speed) * MM:.1f} -> {_f(cd.cruise_speed) * MM:.1f} mm/s "
          f"(arm length {_f(cd.arm_length) * MM:.1f} mm); sweep best {_f(sw.cruise_speed[int(sw.best)]) * MM:.1f} "
          f"mm/s, its stroke re-optimized {_f(sw_opt.cruise_speed) * MM:.1f} mm/s, co-design from "
          f"it {_f(cd_sw.cruise_speed) * MM:.1f} mm/s")  # fmt: skip

    note(PROG, f"drawing the figures into {out} ...")
    from ojax.viz import swim as vz

    files = [str(out / "swim_strokes.md"), str(out / "swim_strokes.npz")]
    vz.plot_turns(runs, out / "fig_swim_turns.png")
    r = path.rollout
    vz.plot_path(r.pose, r.cycle_pose, path.waypoints, path.reference, out / "fig_swim_path.png")
    vz.animate_path(r.t, r.pose, path.waypoints, out / "swim_path.gif", frames=S["gif_frames"])
    files += [str(out / f) for f in ("fig_swim_turns.png", "fig_swim_path.png", "swim_path.gif")]
    if eight is not None:
        r8 = eight.rollout
        vz.plot_path(r8.pose, r8.cycle_pose, eight.waypoints, eight.reference,
                     out / "fig_swim_path_eight.png",
                     title="path following, a figure eight: per-period strokes optimized "
                     "through the rollout")  # fmt: skip
        files.append(str(out / "fig_swim_path_eight.png"))
    if contacts is not None:
        files.append(str(out / "swim_contacts.md"))
    metrics = {
        "quick": quick,
        "strokes": strokes,
        "turning": turns,
        "max_yaw_rate_deg_s": turns[-1]["yaw_rate_deg_s"],
        "min_turning_radius_m": min_radius,
        "path": path_metrics(path, f"square, {S['path_side']} m sides"),
        "figure_eight": None
        if eight is None
        else path_metrics(eight, f"figure eight (lemniscate of Gerono), {S['eight_size']} m"),
        "contacts": None
        if contacts is None
        else {
            "samples_per_period": contacts.samples,
            "categories": list(CATEGORIES),
            "strokes": {
                name: {
                    "contact_free": bool(contacts.contact_free[k]),
                    "least_distance_m": dict(
                        zip(CATEGORIES, np.asarray(contacts.distance[k]).tolist(), strict=True)
                    ),
                }
                for k, name in enumerate(contacts.names)
            },
        },
        "codesign": codesign_m,
        "timings_s": timings,
        "files": files,
    }
    save_json_atomic(out / "swim_metrics.json", metrics)
    save_npz_atomic(
        out / "swim_strokes.npz",
        {"speed_coef": np.asarray(base), "turn_left": np.asarray(turn.left),
         "turn_right": np.asarray(turn.right), "path_beta": np.asarray(path.beta),
         "codesign_coef": np.asarray(cd.coef), "codesign_params": np.asarray(cd.params),
         **({} if eight is None else {"eight_beta": np.asarray(eight.beta)})},
    )  # fmt: skip
    print(f"wrote {out}")
    return metrics


def register(sub) -> None:
    p = sub.add_parser("swim", help="self-propelled swimmer: strokes, turning, path, co-design")
    p.add_argument("--out", type=out_dir, default="results/swim", help="output folder")
    p.add_argument("--quick", action="store_true", help="small sizes, for a smoke run")
    p.set_defaults(func=lambda a: (run(Path(a.out), a.quick), 0)[1])


def reproduce(out_dir: Path, quick: bool = False) -> dict:
    return run(out_dir, quick=quick)
