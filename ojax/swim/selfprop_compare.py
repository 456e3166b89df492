"""Four strokes side by side, each through the self-propelled model and through MJX.

* the A* gait (:func:`ojax.plan_gait`), timed at constant joint speed;
* the fixed-body impulse optimum (:func:`ojax.optimize_gait`, its default metric);
* the speed optimum and the efficiency optimum (:func:`ojax.optimize_swim_stroke`), the
  latter at the A* gait's cruising speed (or a given one), both started from the impulse
  optimum.

Every stroke is evaluated as the same 100 joint samples per period that MJX plays
(:func:`ojax.mjx.gait_reference`): through :func:`ojax.swim_simulate` (cruising speed,
cost of transport, work, the fixed-body impulse) and through :func:`ojax.swim_rollout`.

:func:`stroke_contacts` checks strokes (one for both arms, or a left/right pair) for
contacts of the arms with the body, each other, the legs and the ground: MJX collision
(:func:`ojax.check_contacts`) at samples of one period.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import numpy as np

from ojax.design import ArmDesign, Fluid
from ojax.mjx.contact import check_contacts
from ojax.mjx.mjcf import CATEGORIES
from ojax.mjx.rollout import SwimRollout, swim_rollout
from ojax.swim.body import SwimBody
from ojax.swim.gait import plan_gait
from ojax.swim.selfprop import SwimResult, gait_trajectory, swim_simulate
from ojax.swim.selfprop_opt import optimize_swim_stroke
from ojax.swim.trajectory import DEFAULT_PERIOD, evaluate, time_grid
from ojax.swim.trajopt import optimize_gait

#: Row names of :class:`SwimComparison`, in order.
STROKES = ("A* (plan_gait)", "impulse optimum", "speed optimum", "efficiency optimum")
_MM = 1e3


class SwimComparison(NamedTuple):
    """Result of :func:`compare_swim_strokes`; every array has one row per stroke (SI).

    Attributes:
        names: :data:`STROKES`.
        coef: the optimized strokes' (2K+1, 3) coefficients (``None`` for the A* gait).
        trajectory: the (m, 3) joint samples each model plays (:func:`gait_trajectory`).
        model: :class:`~ojax.SwimResult` fields stacked over the strokes; the start-up
            run from rest spans ``mjx_cycles`` periods.
        startup_speed: (4,) the model's mean speed over the second half of that start-up
            run, the statistic :func:`ojax.swim_rollout` reports (m/s).
        fixed_impulse: (4,) one arm's impulse per cycle with the body held fixed (N s).
        mjx: :class:`~ojax.SwimRollout` of the same samples, or ``None`` (``mjx=False``).
        target_speed: the efficiency optimum's target speed (m/s).
        table: the comparison as a Markdown table (mm, mm/s, mJ, mN s, degrees).
    """

    names: tuple
    coef: tuple
    trajectory: tuple
    model: SwimResult
    startup_speed: np.ndarray
    fixed_impulse: np.ndarray
    mjx: SwimRollout | None
    target_speed: float
    table: str


def _table(names, model, startup, fixed_impulse, mjx) -> str:
    head = "| stroke | cruise (mm/s) | model, MJX's mean (mm/s) | MJX (mm/s) | model / MJX "
    head += "| cost of transport | work per cycle (mJ) | fixed-body impulse (mN s) "
    head += "| MJX joint lag (deg) |"
    rows = [head, "|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for k, name in enumerate(names):
        u, w = float(model.cruise_speed[k]), float(startup[k])
        if mjx is None:
            mj, ratio, lag = "—", "—", "—"
        else:
            v = float(mjx.speed[k])
            mj, ratio = f"{v * _MM:.2f}", f"{w / v:.4f}"
            lag = f"{np.degrees(float(mjx.q_err[k])):.1f}"
        rows.append(
            f"| {name} | {u * _MM:.2f} | {w * _MM:.2f} | {mj} | {ratio} "
            f"| {float(model.cost_of_transport[k]):.4f} | {float(model.work[k]) * _MM:.3f} "
            f"| {float(fixed_impulse[k]) * _MM:.3f} | {lag} |"
        )
    return "\n".join(rows) + "\n"


def compare_swim_strokes(
    arm: ArmDesign | None = None,
    body: SwimBody | None = None,
    fluid: Fluid | None = None,
    *,
    n: int = 16,
    K: int = 3,
    steps=(200, 100),
    swim_steps=(60, 20),
    target_speed: float | None = None,
    strokes=None,
    mjx: bool = True,
    mjx_cycles: int = 20,
    m: int = 100,
    period: float = DEFAULT_PERIOD,
    dt: float | None = None,
) -> SwimComparison:
    """Plan, optimize and evaluate the four strokes of :data:`STROKES`.

    Arguments:
        arm, body, fluid: designs (defaults ``ArmDesign()``, ``SwimBody()``, ``Fluid()``).
        n: A* grid points per joint (:func:`ojax.plan_gait`).
        K: harmonics of the optimized strokes.
        steps: (Adam, L-BFGS) steps of the impulse optimization (:func:`ojax.optimize_gait`).
        swim_steps: those of the speed and efficiency optimizations.
        target_speed: the efficiency optimum's speed (m/s); default the A* gait's cruising
            speed in the model, so its cost of transport compares at equal speed.
        strokes: ``None`` (optimize), or the (impulse, speed, efficiency) optima's
            (2K+1, 3) coefficients of an earlier run, evaluated as they are (nothing is
            optimized; ``steps``, ``swim_steps`` and ``K`` are then unused).
        mjx: also run the four strokes in MJX (:func:`ojax.swim_rollout`, ``mjx_cycles``
            periods from rest, speed averaged over the second half).
        mjx_cycles: the start-up run's periods in both models, an integer >= 2.
        m: joint samples per period both models play.
        period: T (s); dt: the model's step bound (default ``period / 200``, the samples'
            multiple).

    Returns:
        :class:`SwimComparison`.

    Raises:
        ValueError: from the functions it calls, naming their arguments; or when the A*
            plan is not found.

    Example:
        >>> import ojax, jax.numpy as jnp
        >>> c = jnp.zeros((3, 3)).at[1].set(1.0).at[2, 2].set(1.0)
        >>> cmp = ojax.compare_swim_strokes(n=6, strokes=(c, c, c), mjx=False, dt=1 / 100)
        >>> cmp.names[0], cmp.model.cruise_speed.shape
        ('A* (plan_gait)', (4,))
    """
    arm = ArmDesign() if arm is None else arm
    body = SwimBody() if body is None else body
    fluid = Fluid() if fluid is None else fluid
    dt = period / (2 * m) if dt is None else dt
    plan = plan_gait(arm, n=n, fluid=fluid)
    if not bool(np.asarray(plan.found)):
        raise ValueError(f"n = {n}: the A* plan was not found (plan.found is False)")
    t = time_grid(m, period)

    def samples(coef):
        return gait_trajectory(evaluate(coef, t, arm, period), m, period)

    def simulate(tr, **kw):
        return swim_simulate(tr, tr, arm, body, fluid, period=period, dt=dt, **kw)

    astar = gait_trajectory(plan, m, period)
    if target_speed is None:
        target_speed = float(simulate(astar).cruise_speed)
    if strokes is None:
        imp = optimize_gait(arm, steps=steps, fluid=fluid, K=K, period=period).coef
        opt = dict(body=body, fluid=fluid, K=K, period=period)
        spd = optimize_swim_stroke(arm, imp, swim_steps, objective="speed", **opt).coef
        eff = optimize_swim_stroke(
            arm, imp, swim_steps, objective="efficiency", target_speed=target_speed, **opt
        ).coef
    else:
        if len(strokes) != 3:
            raise ValueError(
                "strokes must hold the (impulse, speed, efficiency) optima's coefficients, "
                f"got {len(strokes)} strokes"
            )
        imp, spd, eff = strokes
    coefs = (None, imp, spd, eff)
    trajs = (astar,) + tuple(samples(c) for c in coefs[1:])
    results = [simulate(tr, n_cycles=mjx_cycles) for tr in trajs]
    model = jax.tree_util.tree_map(lambda *x: np.stack([np.asarray(v) for v in x]), *results)
    per = (model.t.shape[1] - 1) // mjx_cycles  # steps per period
    k0 = mjx_cycles // 2  # swim_rollout's average: the second half of the run
    x = model.pose[:, :, 0]
    startup = (x[:, -1] - x[:, k0 * per]) / ((mjx_cycles - k0) * period)
    fixed = np.array([float(simulate(tr, fixed=True, n_cycles=1).impulse[1]) for tr in trajs])
    roll = None
    if mjx:
        roll = swim_rollout(list(trajs), arm, fluid=fluid, period=period, n_cycles=mjx_cycles)
    return SwimComparison(
        names=STROKES,
        coef=coefs,
        trajectory=trajs,
        model=model,
        startup_speed=startup,
        fixed_impulse=fixed,
        mjx=roll,
        target_speed=float(target_speed),
        table=_table(STROKES, model, startup, fixed, roll),
    )


class StrokeContacts(NamedTuple):
    """Result of :func:`stroke_contacts`; one row per stroke (SI).

    Attributes:
        names: the strokes' names, in the order given.
        contact_free: (S,) no category's distance below the clearance at any sample.
        distance: (S, 4) the least signed distance (m) over the period's samples (both
            arms' strokes of a pair) per category of :data:`ojax.mjx.mjcf.CATEGORIES`
            (arm_body, arm_arm, arm_leg, arm_ground), clipped to the margin: < 0 a
            penetration, the margin itself "at least the margin".
        samples: joint samples per period and stroke.
        table: the check as a Markdown table (mm).
    """

    names: tuple
    contact_free: np.ndarray
    distance: np.ndarray
    samples: int
    table: str


def _contact_table(names, free, dist) -> str:
    head = "| stroke | contact-free | " + " | ".join(f"{c} (mm)" for c in CATEGORIES) + " |"
    rows = [head, "|---|---|" + "---:|" * len(CATEGORIES)]
    for k, name in enumerate(names):
        d = " | ".join(f"{x * _MM:.2f}" for x in dist[k])
        rows.append(f"| {name} | {'yes' if free[k] else 'no'} | {d} |")
    return "\n".join(rows) + "\n"


def stroke_contacts(
    strokes: dict,
    arm: ArmDesign | None = None,
    crawl=None,
    *,
    m: int = 40,
    period: float = DEFAULT_PERIOD,
    clearance: float = 0.0,
) -> StrokeContacts:
    """Contact check of strokes over one period (MJX collision, one batched call).

    Every stroke is sampled at the m times of :func:`ojax.time_grid` and each sample is
    checked by :func:`ojax.check_contacts`, which sets both arms to the same joint angles
    (mirror images). A pair (left, right) is checked as each arm's stroke on both arms:
    every contact of an arm with the body, the legs or the ground is found; the arm-arm
    distance is that of the mirrored configurations, not of the pair's two different
    configurations.

    Arguments:
        strokes: name -> (2K+1, 3) Fourier coefficients (one stroke on both arms) or a
            pair (left, right) of them (K may differ between strokes).
        arm: :class:`~ojax.ArmDesign` (scalar leaves); default ``ArmDesign()``.
        crawl: :class:`~ojax.CrawlDesign` (body and legs); default ``CrawlDesign()``.
        m: samples per period, an integer >= 1 (all strokes' samples share one batch).
        period: T (s), > 0.
        clearance: a distance below it (m) counts as a contact, in [0, margin].

    Returns:
        :class:`StrokeContacts`.

    Raises:
        ValueError: naming ``strokes``, ``m`` or an argument of :func:`ojax.check_contacts`.

    Example:
        >>> import jax.numpy as jnp
        >>> from ojax.swim.selfprop_compare import stroke_contacts
        >>> c = jnp.zeros((3, 3)).at[1].set(0.5).at[2, 2].set(0.5)
        >>> r = stroke_contacts({"small": c, "pair": (c, 0.5 * c)}, m=8)
        >>> r.distance.shape, bool(r.contact_free[0])
        ((2, 4), True)
    """

    arm = ArmDesign() if arm is None else arm
    if not isinstance(strokes, dict) or not strokes:
        raise ValueError("strokes must be a non-empty dict: name -> coefficients or a pair")
    if isinstance(m, bool) or not isinstance(m, int | np.integer) or m < 1:
        raise ValueError(f"m (samples per period) must be an integer >= 1, got {m!r}")
    t = time_grid(int(m), period)
    names, rows, owner = tuple(strokes), [], []
    for k, name in enumerate(names):
        c = strokes[name]
        pair = isinstance(c, tuple | list)
        for coef in c if pair else (c,):
            coef = np.asarray(coef, np.float64)
            if coef.ndim != 2 or coef.shape[1] != 3 or coef.shape[0] % 2 != 1:
                raise ValueError(
                    f"strokes[{name!r}] must be (2K+1, 3) coefficients or a pair of them, "
                    f"got shape {coef.shape}"
                )
            rows.append(np.asarray(evaluate(coef, t, arm, period).q, np.float64))
            owner.append(k)
    rep = check_contacts(np.concatenate(rows), arm, crawl, clearance=clearance)
    dist = np.asarray(rep.distance, np.float64).reshape(len(rows), int(m), len(CATEGORIES))
    per_row = dist.min(axis=1)
    owner = np.asarray(owner)
    least = np.stack([per_row[owner == k].min(axis=0) for k in range(len(names))])
    free = np.all(least >= clearance, axis=1)
    return StrokeContacts(names, free, least, int(m), _contact_table(names, free, least))


__all__ = [
    "STROKES",
    "StrokeContacts",
    "SwimComparison",
    "compare_swim_strokes",
    "stroke_contacts",
]
