"""MJX rollouts of the robot: crawling on a floor and swimming with blade-element paddles.

Crawling (mode ``"crawl"`` of :func:`ojax.robot_mjcf`): the rollouts and their
per-half-cycle measurements live in :mod:`ojax.mjx.crawl_rollout` (re-exported here);
:func:`analytic_stride` is the analytic crawling model on the same profile.

Swimming (mode ``"swim"``): the robot floats without gravity and may only surge along x.
MJX has only MuJoCo's inertia-box fluid model (``fluidshape="ellipsoid"`` is ignored),
so the paddle force is applied through ``xfrc_applied`` at every step: the blade-element
drag of a flat plate, ``F = -1/2 C_d rho A |v_n| v_n n`` (``n`` the plate normal, ``v_n``
the plate-center velocity along it, ``A = plate_area``); for a plate moving along the
swim axis this is the paper's thrust ``1/2 C_d rho A_p V^2``. The body's own drag
``-1/2 C_body rho A_body |v| v`` (along x) lets the robot reach a cruising speed.

Gradients in ojax come from the analytic models; these rollouts are checks.
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ojax.arm.kresling import tower_height
from ojax.crawl.dynamics import DEFAULT_ACTUATION, Actuation, crawl_cycle
from ojax.design import ArmDesign, CrawlDesign, Fluid
from ojax.mjx.crawl_rollout import (
    MJX_THETA_MAX,
    CrawlRollout,
    _model,
    bend_ctrl,
    crawl_phase,
    crawl_rollout,
    crawl_rollout_c,
    crawl_theta_schedule,
    no_slip_offsets,
    no_slip_stride,
)
from ojax.mjx.mjcf import BODY_RADIUS, robot_mjcf

__all__ = [
    "C_BODY",
    "MJX_THETA_MAX",
    "CrawlRollout",
    "SwimRollout",
    "analytic_stride",
    "bend_ctrl",
    "crawl_phase",
    "crawl_rollout",
    "crawl_rollout_c",
    "crawl_theta_schedule",
    "gait_reference",
    "no_slip_offsets",
    "no_slip_stride",
    "plate_drag",
    "resample_cycle",
    "swim_rollout",
]

#: Drag coefficient of the body moving along its axis (blunt cylinder), MODEL.md.
C_BODY = 1.0


def analytic_stride(
    mu_toe, mu_sole, crawl=None, *, actuation: Actuation = DEFAULT_ACTUATION, n_half=32
):
    """Stride per cycle (m) of the analytic crawling model (:func:`ojax.crawl_cycle`).

    Same profile and frictions as :func:`crawl_rollout`: the actuation's ``theta0``,
    ``theta1`` and ``period``, sampled at ``n_half`` points per half cycle (the MJX
    rollout samples at its step rate, so ``actuation.n_half`` is not used). Returns
    (stride, feasible) as (B,) arrays for the Eq. 15-16 reading as printed and with the
    mirrored rear leg: ``dict(printed=..., mirrored=..., feasible=...)``.
    """

    crawl = CrawlDesign() if crawl is None else crawl
    a = actuation._replace(n_half=n_half).validate()
    mu_toe, mu_sole = np.broadcast_arrays(np.atleast_1d(mu_toe), np.atleast_1d(mu_sole))
    th = a.profile()
    dtype = jnp.result_type(crawl.mu_toe_f)

    def one(mt, ms):  # both feet alike
        d = crawl.replace(mu_toe_f=mt, mu_toe_r=mt, mu_sole_f=ms, mu_sole_r=ms)
        c = crawl_cycle(th, a.dt, d, rear="printed")
        cm = crawl_cycle(th, a.dt, d, rear="mirror")
        return c.stride, cm.stride, c.feasible

    # one compiled cycle for the whole batch (vmap), not one trace per setting
    printed, mirrored, feasible = jax.jit(jax.vmap(one))(
        jnp.asarray(mu_toe, dtype), jnp.asarray(mu_sole, dtype)
    )
    return dict(
        printed=np.asarray(printed, np.float64),
        mirrored=np.asarray(mirrored, np.float64),
        feasible=np.asarray(feasible, bool),
    )


# ------------------------------------------------------------------------ swimming
class SwimRollout(NamedTuple):
    """Swimming rollouts of B gaits (SI units).

    Attributes:
        speed: (B,) mean forward speed over the last ``n_cycles - n_cycles // 2`` cycles
            (m/s); the robot needs several seconds to reach its cruising speed.
        x: (B, n_steps) root x per step (m); v: (B, n_steps) forward velocity (m/s).
        t: (n_steps,) time (s).
        x_cycle: (B, n_cycles + 1) x at the cycle starts and at the end (m).
        q_err: (B,) largest |q - q_ref| of the arm joints over the run (rad).
        ok: (B,) finite state throughout.
    """

    speed: jax.Array
    x: jax.Array
    v: jax.Array
    t: np.ndarray
    x_cycle: jax.Array
    q_err: jax.Array
    ok: jax.Array


def resample_cycle(q, n: int):
    """Resample a closed joint path (K, 3) to n points evenly spaced in joint-space arc length.

    The path is closed (the last waypoint connects back to the first); returns (n, 3).
    """
    q = np.asarray(q, np.float64)
    if q.ndim != 2 or q.shape[1] != 3 or q.shape[0] < 2:
        raise ValueError(f"gait q must have shape (K >= 2, 3), got {q.shape}")
    qc = np.concatenate([q, q[:1]])
    seg = np.linalg.norm(np.diff(qc, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] <= 0:
        return np.repeat(q[:1], n, axis=0)
    si = np.linspace(0.0, s[-1], n, endpoint=False)
    return np.stack([np.interp(si, s, qc[:, j]) for j in range(3)], axis=1)


def plate_drag(v, n, coef):
    """Blade-element force on a flat plate: ``F = -coef |v . n| (v . n) n`` (N).

    With ``coef = 1/2 C_d rho A`` this is the paper's thrust ``1/2 C_d rho A V^2``
    (:func:`ojax.thrust`) for a plate moving at speed V along its normal, directed
    against the motion; only the normal velocity component counts (no skin friction).

    Arguments:
        v: (..., 3) plate-centre velocity relative to the water (m/s).
        n: (..., 3) unit plate normal.
        coef: 1/2 C_d rho A (kg/m).

    Returns:
        (..., 3) force on the plate (N).
    """
    vn = jnp.sum(v * n, axis=-1, keepdims=True)
    return -coef * jnp.abs(vn) * vn * n


def gait_reference(gait, n: int):
    """n joint targets (n, 3) for one period of a gait, evenly spaced in time.

    * a :class:`ojax.JointTrajectory` (has ``t`` and ``q``: the samples of an optimized
      stroke over one period, e.g. ``ojax.optimize_gait(...).trajectory``): its own
      timing, resampled periodically in time;
    * a :class:`ojax.GaitPlan` (``ojax.plan_gait``): its cycle's valid rows;
    * an array (K, 3) of closed-path waypoints;

    the last two are timed at constant joint-space speed (:func:`resample_cycle`).
    """
    if hasattr(gait, "t") and hasattr(gait, "q"):
        t = np.asarray(gait.t, np.float64)
        q = np.asarray(gait.q, np.float64)
        if q.ndim != 2 or q.shape != (t.shape[0], 3) or t.shape[0] < 2:
            raise ValueError(f"trajectory q must have shape (M, 3) matching t, got {q.shape}")
        T = t[-1] + (t[1] - t[0])  # periodic samples t_j = j T / M
        ti = np.linspace(0.0, T, n, endpoint=False)
        tc, qc = np.concatenate([t, [T]]), np.concatenate([q, q[:1]])
        return np.stack([np.interp(ti, tc, qc[:, j]) for j in range(3)], axis=1)
    if hasattr(gait, "cycle"):
        if not bool(np.asarray(gait.found)):
            raise ValueError("the gait plan was not found (plan.found is False)")
        return resample_cycle(np.asarray(gait.cycle.q)[: int(gait.cycle.length)], n)
    return resample_cycle(getattr(gait, "q", gait), n)


def _swim_indices(m):
    adr = lambda name: m.jnt_qposadr[m.joint(name).id]  # noqa: E731
    hinge = np.array([[adr(f"q{i}_{s}") for i in range(3)] for s in "LR"])
    slide = np.array([[adr(f"s{i}_{s}") for i in range(3)] for s in "LR"])
    paddle = np.array([m.body(f"paddle_{s}").id for s in "LR"])
    return hinge, slide, paddle


@functools.partial(jax.jit, static_argnames=("n_sub",))
def _swim_scan(mx, qpos_init, q_ref, coefs, paddle, hinge, n_sub: int):
    """vmap over gaits: q_ref (B, n_ctrl, 3); n_sub MuJoCo steps per control sample."""
    from mujoco import mjx

    half_CdrhoA, half_CrhoA_body = coefs[0], coefs[1]

    def one(qi, qref):
        # no forward pass before the first step: mjx.step begins with one, and the fluid
        # forces of the first substep vanish at rest (qvel = 0) whatever the kinematics
        d = mjx.make_data(mx).replace(qpos=qi)

        def hydro(d):
            # plate-centre velocity: the paddle bodies' CoM is the plate centre
            def plate_force(b):
                jacp, _ = mjx.jac(mx, d, d.xipos[b], b)
                return plate_drag(d.qvel @ jacp, d.xmat[b][:, 0], half_CdrhoA)

            F = jax.vmap(plate_force)(paddle)  # (2, 3)
            xfrc = jnp.zeros_like(d.xfrc_applied).at[paddle, :3].set(F)
            vx = d.qvel[0]
            xfrc = xfrc.at[1, 0].add(-half_CrhoA_body * jnp.abs(vx) * vx)  # torso drag
            return xfrc

        def step(d, u):
            def sub(d, _):
                d = d.replace(ctrl=u, xfrc_applied=hydro(d))
                return mjx.step(mx, d), None

            d, _ = jax.lax.scan(sub, d, None, length=n_sub)
            err = jnp.max(jnp.abs(d.qpos[hinge] - u[:3]))
            return d, (d.qpos[0], d.qvel[0], err, jnp.all(jnp.isfinite(d.qpos)))

        ctrl = jnp.concatenate([qref, qref], axis=-1)  # both arms (actuators L then R)
        _, out = jax.lax.scan(step, d, ctrl)
        return out

    return jax.vmap(one)(qpos_init, q_ref)


def swim_rollout(
    gaits,
    arm: ArmDesign | None = None,
    crawl: CrawlDesign | None = None,
    fluid: Fluid | None = None,
    *,
    period: float = 2.0,
    n_cycles: int = 3,
    timestep: float = 0.001,
    n_ctrl: int = 100,
    c_body: float = C_BODY,
) -> SwimRollout:
    """Swimming rollouts in MJX of B gaits, with blade-element paddle forces each step.

    Arguments:
        gaits: a sequence of B gaits, each a ``GaitPlan`` of ``ojax.plan_gait``, a
            ``JointTrajectory`` of an optimized stroke, or a closed joint path (K, 3)
            (rad); turned into ``n_ctrl`` targets per period by :func:`gait_reference`
            and applied to both arms.
        arm, crawl: designs; fluid: :class:`~ojax.Fluid` (``rho``, ``C_d``).
        period: duration of one stroke cycle (s).
        n_cycles: number of cycles (>= 2); the speed is averaged over the second half.
        timestep: MuJoCo step (s); ``period / (n_ctrl timestep)`` must be an integer.
        n_ctrl: control samples per period.
        c_body: drag coefficient of the body along x.

    Returns:
        :class:`SwimRollout`.
    """
    arm = ArmDesign() if arm is None else arm
    crawl = CrawlDesign() if crawl is None else crawl
    fluid = Fluid() if fluid is None else fluid
    fluid.validate()
    if not isinstance(n_cycles, int | np.integer) or n_cycles < 2:
        raise ValueError(f"n_cycles must be an integer >= 2, got {n_cycles!r}")
    if not period > 0 or not timestep > 0:
        raise ValueError("period and timestep must be > 0 (s)")
    n_sub = period / (n_ctrl * timestep)
    if abs(n_sub - round(n_sub)) > 1e-6 or round(n_sub) < 1:
        raise ValueError(f"period / (n_ctrl * timestep) must be a positive integer, got {n_sub}")
    n_sub = int(round(n_sub))
    qmin, qmax = np.asarray(arm.q_min, np.float64), np.asarray(arm.q_max, np.float64)
    refs = []
    for g in gaits:
        r = gait_reference(g, n_ctrl)
        if np.any(r < qmin - 1e-6) or np.any(r > qmax + 1e-6):
            raise ValueError("gait q must lie within [q_min, q_max] of the arm")
        refs.append(r)
    if not refs:
        raise ValueError("gaits must hold at least one gait")
    q_ref = np.stack(refs)  # (B, n_ctrl, 3)
    m, mx = _model(robot_mjcf(arm, crawl, mode="swim", timestep=timestep))
    hinge, slide, paddle = _swim_indices(m)
    dtype = jnp.asarray(mx.qpos0).dtype
    arm_d = arm.astype(dtype)
    q0 = jnp.asarray(q_ref[:, 0], dtype)
    s0 = tower_height(arm_d.theta_int + q0, arm_d) - tower_height(arm_d.theta_int, arm_d)
    qpos = jnp.tile(jnp.asarray(m.qpos0, dtype), (q_ref.shape[0], 1))
    for side in range(2):
        qpos = qpos.at[:, hinge[side]].set(q0).at[:, slide[side]].set(s0)
    A_body = math.pi * BODY_RADIUS**2
    rho, C_d = float(np.asarray(fluid.rho)), float(np.asarray(fluid.C_d))
    plate = float(np.asarray(arm.plate_area))
    coefs = jnp.asarray([0.5 * C_d * rho * plate, 0.5 * c_body * rho * A_body], dtype)
    qr = jnp.asarray(np.tile(q_ref, (1, n_cycles, 1)), dtype)
    x, v, err, fin = _swim_scan(
        mx, qpos, qr, coefs, jnp.asarray(paddle), jnp.asarray(hinge[0]), n_sub=n_sub
    )
    x_full = jnp.concatenate([jnp.zeros((x.shape[0], 1), x.dtype), x], axis=1)
    x_cycle = x_full[:, ::n_ctrl]
    k0 = n_cycles // 2  # average over the second half of the run (past the start-up)
    speed = (x_cycle[:, -1] - x_cycle[:, k0]) / ((n_cycles - k0) * period)
    dt_ctrl = period / n_ctrl
    return SwimRollout(
        speed=speed,
        x=x,
        v=v,
        t=dt_ctrl * np.arange(1, x.shape[1] + 1),
        x_cycle=x_cycle,
        q_err=jnp.max(err[:, n_ctrl:], axis=1),
        ok=jnp.all(fin, axis=1),
    )
