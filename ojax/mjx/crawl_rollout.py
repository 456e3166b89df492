"""MJX crawl rollouts of the robot (mode ``"crawl"`` of :func:`ojax.robot_mjcf`) and what
they measure per half cycle.

Position actuators bend the body with the actuation profile of the crawling model
(:class:`ojax.crawl.Actuation`, ``theta0 -> theta1 -> theta0`` per period) after a smooth
ramp ``0 -> theta0``. The legs are rigid and roll on their toe arcs (:mod:`ojax.mjx.mjcf`).

Toe and sole (Fig. 3, Fig. 5B of the paper): while the body bends (the command's theta
grows) the front foot stands on its sole and the rear foot on its toe; while it unbends,
the converse. Each step therefore sets the floor pair friction of the front foot to
``mu_sole`` (bending) or ``mu_toe`` (unbending) and the rear foot's to the other one
(:func:`crawl_phase`); which foot actually holds and how far it slips is left to
MuJoCo's friction with the normal forces of the rollout. The batch axis is
``(mu_toe, mu_sole)``, both feet alike: the pair frictions of the MJX model are vmapped.

Measured per half cycle (:class:`CrawlRollout`): the torso advance, each foot's slip
(the displacement of the foot's material point at the contact, ``dx_c - r dphi`` with
``x_c`` the toe arc's centre and ``phi`` the foot's pitch about +y), its rolling
``r dphi``, its mean normal force and the fraction of steps it is unloaded.
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ojax.crawl.dynamics import DEFAULT_ACTUATION, Actuation, actuation_profile
from ojax.design import ArmDesign, CrawlDesign
from ojax.mjx.mjcf import FOOT_GEOMS, N_SEG, robot_mjcf

#: Largest body angle (rad) that the MJX crawl rollouts accept (below the model's 1.5).
MJX_THETA_MAX = 1.2
#: A foot counts as unloaded below this fraction of the robot's weight ``m g``.
UNLOADED_FRACTION = 0.01
#: The body's bend actuators, in the order of :func:`bend_ctrl`.
BEND_JOINTS = ("bend_f", "bend_leg_f", "bend_r", "bend_leg_r")


def bend_ctrl(theta):
    """Position targets (..., 4) of the body hinges for a body angle ``theta`` (rad).

    Order of the actuators: bend_f, bend_leg_f, bend_r, bend_leg_r; the body hinges take
    ``2 theta / N_SEG``, the leg hinges ``theta / N_SEG`` (so each end turns by theta).
    """
    theta = jnp.asarray(theta)
    b, e = 2.0 * theta / N_SEG, theta / N_SEG
    return jnp.stack([b, e, b, e], axis=-1)


def crawl_theta_schedule(actuation: Actuation, n_cycles, settle, timestep):
    """Body angle per step (n_steps,): ramp 0 -> theta0 over ``settle`` s, then cycles.

    The cycles are the actuation's profile (theta0, theta1, period) sampled at the step
    rate: ``n_half = round(period / (2 timestep))`` replaces ``actuation.n_half``.
    Returns ``(theta, n_settle, n_cycle)``.
    """
    theta0, theta1, period = actuation.theta0, actuation.theta1, actuation.period
    n_half = max(1, int(round(period / (2.0 * timestep))))
    n_settle = max(1, int(round(settle / timestep)))
    ramp = theta0 * 0.5 * (1.0 - np.cos(np.pi * np.arange(1, n_settle + 1) / n_settle))
    cyc = np.asarray(actuation_profile(float(theta0), float(theta1), n_half), np.float64)
    th = np.concatenate([ramp, np.tile(cyc, n_cycles), [theta0]])
    return th, n_settle, 2 * n_half


def crawl_phase(theta):
    """Anchor schedule (n - 1,) int32 of a body-angle schedule ``theta`` (n,) (rad).

    Step k is 0 (body bends: front foot on its sole, rear foot on its toe) where
    ``theta[k + 1] >= theta[k]`` and 1 (unbends: rear sole, front toe) otherwise, the
    phase rule of :func:`ojax.crawl_cycle`.
    """
    theta = np.asarray(theta, np.float64)
    return (np.diff(theta) < 0).astype(np.int32)


class CrawlRollout(NamedTuple):
    """Crawl rollouts for a batch of B friction settings (SI units).

    Half cycle j of the cycles (``2 n_cycles`` of them, the first one bending) runs from
    ``settle + j period / 2`` to ``settle + (j + 1) period / 2``; even j bend the body
    (front foot the anchor), odd j unbend it (rear foot the anchor). The last axis of
    ``slip``, ``roll``, ``load`` and ``unloaded`` is (front foot, rear foot).

    Attributes:
        mu_toe, mu_sole: (B,) the frictions of the batch.
        x_cycle: (B, n_cycles + 1) torso x at the start of each cycle and at the end (m).
        stride: (B,) mean torso advance per cycle over all cycles (m).
        x: (B, n_steps) torso x per step (m); t: (n_steps,) time (s).
        z_min: (B,) lowest torso height over the run (m) (the robot did not fall over
            if it stays near the standing height).
        ok: (B,) finite state throughout.
        half_dx: (B, 2 n_cycles) torso advance per half cycle (m).
        slip: (B, 2 n_cycles, 2) slip of each foot per half cycle: the displacement of
            its material point at the contact, ``dx_c - r dphi`` (m, + forward).
        roll: (B, 2 n_cycles, 2) rolling of each toe arc per half cycle, ``r dphi`` (m).
        load: (B, 2 n_cycles, 2) mean normal force on each foot per half cycle (N).
        unloaded: (B, 2 n_cycles, 2) fraction of the half cycle's steps during which
            the foot's normal force is below ``UNLOADED_FRACTION m g`` (lift-off).
    """

    mu_toe: jax.Array
    mu_sole: jax.Array
    x_cycle: jax.Array
    stride: jax.Array
    x: jax.Array
    t: np.ndarray
    z_min: jax.Array
    ok: jax.Array
    half_dx: jax.Array
    slip: jax.Array
    roll: jax.Array
    load: jax.Array
    unloaded: jax.Array

    def anchor_slip(self) -> jax.Array:
        """(B, 2 n_cycles) slip of the scheduled anchor per half cycle (m, + forward).

        The front foot in the bending halves, the rear foot in the unbending ones.
        """
        j = jnp.arange(self.slip.shape[1]) % 2
        return jnp.where(j == 0, self.slip[..., 0], self.slip[..., 1])

    def slip_per_cycle(self) -> jax.Array:
        """(B,) mean anchor slip per cycle (m): what slip takes off the no-slip stride."""
        return jnp.sum(self.anchor_slip(), axis=1) / (self.slip.shape[1] // 2)

    def load_front(self) -> jax.Array:
        """(B,) the front foot's share of the feet's normal load over the cycles."""
        load = jnp.sum(self.load, axis=1)
        return load[..., 0] / jnp.sum(load, axis=-1)


@functools.lru_cache(maxsize=8)
def _model(xml: str):
    import mujoco
    from mujoco import mjx

    m = mujoco.MjModel.from_xml_string(xml)
    return m, mjx.put_model(m)


def _measure(d, foot_geom, foot_body):
    """Per-step record (8,): torso x, z; toe-centre x and pitch of both feet; normal forces."""
    c = d._impl.contact
    addr = c.efc_address
    rows = jnp.clip(addr[:, None] + jnp.arange(4)[None, :], 0, d._impl.efc_force.shape[0] - 1)
    normal = jnp.sum(d._impl.efc_force[rows], axis=1) * (addr >= 0)  # pyramid, condim 3
    on = jnp.any(c.geom[:, :, None] == foot_geom[None, None, :], axis=1)  # (ncon, 2)
    N = jnp.sum(normal[:, None] * on, axis=0)
    R = d.xmat[foot_body]  # (2, 3, 3)
    phi = jnp.arctan2(R[:, 0, 2], R[:, 0, 0])
    return jnp.concatenate([d.qpos[jnp.array([0, 2])], d.xpos[foot_body, 0], phi, N])


@jax.jit
def _crawl_scan(mx, pf_bend, pf_unbend, ctrl, phase, foot_geom, foot_body):
    """vmap over the pair frictions (B, npair, 5) of both phases; scan over the steps."""
    from mujoco import mjx

    def one(pf0, pf1):
        d = mjx.make_data(mx)

        def step(d, inp):
            u, ph = inp
            m = mx.replace(pair_friction=jnp.where(ph == 1, pf1, pf0))
            d = mjx.step(m, d.replace(ctrl=u))
            return d, _measure(d, foot_geom, foot_body)

        _, rec = jax.lax.scan(step, d, (ctrl, phase))
        return rec

    return jax.vmap(one)(pf_bend, pf_unbend)


class _Setup(NamedTuple):
    m: object  # mujoco.MjModel
    mx: object  # mjx.Model
    pf_bend: np.ndarray  # (B, npair, 5) pair friction while the body bends
    pf_unbend: np.ndarray  # (B, npair, 5) while it unbends
    ctrl: np.ndarray  # (n_steps, 4)
    phase: np.ndarray  # (n_steps,) int32
    n_settle: int
    n_cycle: int
    mu_toe: np.ndarray
    mu_sole: np.ndarray
    foot_geom: np.ndarray  # (2,) geom ids of the front and rear toe arcs
    foot_body: np.ndarray  # (2,) body ids of the feet
    r: np.ndarray  # (2,) toe radii (m)
    weight: float  # m g (N)


def _crawl_setup(crawl, arm, mu_toe, mu_sole, actuation: Actuation, n_cycles, settle, dt):
    crawl = CrawlDesign() if crawl is None else crawl
    arm = ArmDesign() if arm is None else arm
    mu_toe = np.atleast_1d(np.asarray(mu_toe, np.float64))
    mu_sole = np.atleast_1d(np.asarray(mu_sole, np.float64))
    mu_toe, mu_sole = np.broadcast_arrays(mu_toe, mu_sole)
    if mu_toe.ndim != 1:
        raise ValueError(f"mu_toe, mu_sole must be scalars or (B,) arrays, got {mu_toe.shape}")
    for name, v in (("mu_toe", mu_toe), ("mu_sole", mu_sole)):
        if np.any(~np.isfinite(v)) or np.any(v <= 0) or np.any(v > 2):
            raise ValueError(f"{name} must lie in (0, 2] (friction coefficient), got {v}")
    actuation.validate()
    if not actuation.theta1 < MJX_THETA_MAX:
        raise ValueError(
            f"theta1 must be below {MJX_THETA_MAX} rad in MJX, got {actuation.theta1} "
            f"(need 0 <= theta0 < theta1 < {MJX_THETA_MAX})"
        )
    if not settle > 0 or not dt > 0:
        raise ValueError("settle and timestep must be > 0 (s)")
    if not isinstance(n_cycles, int | np.integer) or n_cycles < 1:
        raise ValueError(f"n_cycles must be an integer >= 1, got {n_cycles!r}")
    th, n_settle, n_cycle = crawl_theta_schedule(actuation, n_cycles, settle, dt)
    m, mx = _model(robot_mjcf(arm, crawl, mode="crawl", timestep=dt))
    B = mu_toe.shape[0]
    pf0 = np.broadcast_to(m.pair_friction, (B,) + m.pair_friction.shape).copy()
    pf1 = pf0.copy()
    foot_geom = np.array([m.geom(g).id for g in FOOT_GEOMS])
    for p in range(m.npair):
        pair = (int(m.pair_geom1[p]), int(m.pair_geom2[p]))
        if foot_geom[0] in pair:  # front: sole while bending, toe while unbending
            pf0[:, p, :2], pf1[:, p, :2] = mu_sole[:, None], mu_toe[:, None]
        elif foot_geom[1] in pair:  # rear: the converse
            pf0[:, p, :2], pf1[:, p, :2] = mu_toe[:, None], mu_sole[:, None]
    return _Setup(
        m=m,
        mx=mx,
        pf_bend=pf0,
        pf_unbend=pf1,
        ctrl=np.asarray(bend_ctrl(th[1:])),
        phase=crawl_phase(th),
        n_settle=n_settle,
        n_cycle=n_cycle,
        mu_toe=mu_toe,
        mu_sole=mu_sole,
        foot_geom=foot_geom,
        foot_body=np.array([m.body(f"foot_{s}").id for s in "fr"]),
        r=np.array([float(np.asarray(crawl.r_f)), float(np.asarray(crawl.r_r))]),
        weight=float(np.asarray(crawl.mass)) * float(-m.opt.gravity[2]),
    )


def _half_cycle_fields(rec, x0, s: _Setup, n_cycles: int):
    """Per-half-cycle measurements from the per-step records (B, n_steps, 8)."""
    # state after i steps is rec[:, i - 1]; the boundaries are >= n_settle >= 1
    hb = s.n_settle + (s.n_cycle // 2) * np.arange(2 * n_cycles + 1)
    x = rec[..., 0]
    x_full = jnp.concatenate([jnp.full(x.shape[:1] + (1,), x0, x.dtype), x], axis=1)
    half_dx = x_full[:, hb[1:]] - x_full[:, hb[:-1]]
    xc, phi = rec[:, hb - 1, 2:4], rec[:, hb - 1, 4:6]
    r = jnp.asarray(s.r, rec.dtype)
    roll = r * jnp.diff(phi, axis=1)
    slip = jnp.diff(xc, axis=1) - roll

    def half_mean(v):  # (B, n_steps, 2) -> (B, 2 n_cycles, 2) mean over each half
        cs = jnp.concatenate([jnp.zeros_like(v[:, :1]), jnp.cumsum(v, axis=1)], axis=1)
        return (cs[:, hb[1:]] - cs[:, hb[:-1]]) / jnp.asarray(np.diff(hb)[:, None], v.dtype)

    N = rec[..., 6:8]
    unloaded = half_mean((N < UNLOADED_FRACTION * s.weight).astype(rec.dtype))
    return x_full, half_dx, slip, roll, half_mean(N), unloaded


def crawl_rollout(
    mu_toe,
    mu_sole,
    crawl: CrawlDesign | None = None,
    arm: ArmDesign | None = None,
    *,
    actuation: Actuation = DEFAULT_ACTUATION,
    n_cycles: int = 3,
    settle: float = 0.3,
    timestep: float = 0.002,
) -> CrawlRollout:
    """Crawl rollouts in MJX, vmapped over the toe and sole friction.

    Arguments:
        mu_toe, mu_sole: scalars or (B,) friction coefficients in (0, 2], both feet.
        crawl: :class:`~ojax.CrawlDesign` (geometry and mass; its frictions are replaced).
        arm: :class:`~ojax.ArmDesign` (rigid arms at q = 0).
        actuation: :class:`ojax.crawl.Actuation`: body angles ``0 <= theta0 < theta1 <
            1.2`` rad and the duration of one bend-unbend cycle (s); its ``n_half`` is
            not used (the profile is sampled at the step rate, see
            :func:`crawl_theta_schedule`).
        n_cycles: number of cycles (>= 1).
        settle: duration of the ramp 0 -> theta0 before the first cycle (s).
        timestep: MuJoCo step (s).

    Returns:
        :class:`CrawlRollout`.

    Example:
        >>> import ojax.mjx as om
        >>> from ojax.crawl import Actuation
        >>> a = Actuation(period=0.5)
        >>> r = om.crawl_rollout([0.2], [0.5], n_cycles=1, actuation=a)  # doctest: +SKIP
        >>> float(r.stride[0]) > 0  # doctest: +SKIP
        True
    """
    s = _crawl_setup(crawl, arm, mu_toe, mu_sole, actuation, n_cycles, settle, timestep)
    dtype = jnp.asarray(s.mx.qpos0).dtype
    rec = _crawl_scan(
        s.mx,
        jnp.asarray(s.pf_bend, dtype),
        jnp.asarray(s.pf_unbend, dtype),
        jnp.asarray(s.ctrl, dtype),
        jnp.asarray(s.phase),
        jnp.asarray(s.foot_geom),
        jnp.asarray(s.foot_body),
    )  # (B, n_steps, 8)
    x_full, half_dx, slip, roll, load, unloaded = _half_cycle_fields(
        rec, float(s.m.qpos0[0]), s, n_cycles
    )
    idx = s.n_settle + s.n_cycle * np.arange(n_cycles + 1)
    x_cycle = x_full[:, idx]
    return CrawlRollout(
        mu_toe=jnp.asarray(s.mu_toe),
        mu_sole=jnp.asarray(s.mu_sole),
        x_cycle=x_cycle,
        stride=(x_cycle[:, -1] - x_cycle[:, 0]) / n_cycles,
        x=rec[..., 0],
        t=timestep * np.arange(1, rec.shape[1] + 1),
        z_min=jnp.min(rec[..., 1], axis=1),
        ok=jnp.all(jnp.isfinite(rec), axis=(1, 2)),
        half_dx=half_dx,
        slip=slip,
        roll=roll,
        load=load,
        unloaded=unloaded,
    )


def crawl_rollout_c(
    mu_toe: float,
    mu_sole: float,
    crawl=None,
    arm=None,
    *,
    n_steps=None,
    actuation: Actuation = DEFAULT_ACTUATION,
    n_cycles: int = 3,
    settle: float = 0.3,
    timestep: float = 0.002,
):
    """The same crawl rollout as :func:`crawl_rollout` with C MuJoCo (``mujoco.mj_step``).

    One friction setting (scalars), the same toe / sole schedule. Returns (n_steps, 3)
    torso positions (m), float64; ``n_steps`` truncates the schedule (default: all of it).
    """
    import mujoco

    s = _crawl_setup(crawl, arm, mu_toe, mu_sole, actuation, n_cycles, settle, timestep)
    m = s.m
    d = mujoco.MjData(m)
    n = s.ctrl.shape[0] if n_steps is None else min(int(n_steps), s.ctrl.shape[0])
    out = np.empty((n, 3))
    pair_friction = m.pair_friction.copy()  # the cached model is shared: restore it
    try:
        for k in range(n):  # bounded by the schedule length
            m.pair_friction[:] = s.pf_unbend[0] if s.phase[k] else s.pf_bend[0]
            d.ctrl[:] = s.ctrl[k]
            mujoco.mj_step(m, d)
            out[k] = d.qpos[:3]
    finally:
        m.pair_friction[:] = pair_friction
    return out


def _contact_pose(m, d, theta):
    """Kinematics at body angle theta with the root pitched so both toe arcs touch one floor."""
    import mujoco

    adr = [m.jnt_qposadr[m.joint(j).id] for j in BEND_JOINTS]
    g = [m.geom(name).id for name in FOOT_GEOMS]
    r = [float(m.geom_size[i][0]) for i in g]

    def gap(p):  # height of the front toe's bottom above the rear one's at root pitch p
        d.qpos[:] = m.qpos0
        d.qpos[3:7] = [np.cos(0.5 * p), 0.0, np.sin(0.5 * p), 0.0]
        d.qpos[adr] = np.asarray(bend_ctrl(theta), np.float64)
        mujoco.mj_kinematics(m, d)
        return (d.geom_xpos[g[0]][2] - r[0]) - (d.geom_xpos[g[1]][2] - r[1])

    lo, hi = -0.5, 0.5
    g_lo = gap(lo)
    for _ in range(60):  # bisection, bounded
        mid = 0.5 * (lo + hi)
        g_mid = gap(mid)
        if np.sign(g_mid) == np.sign(g_lo):
            lo, g_lo = mid, g_mid
        else:
            hi = mid
    gap(0.5 * (lo + hi))


def no_slip_offsets(theta, crawl: CrawlDesign | None = None, arm=None) -> tuple[float, float]:
    """Torso x relative to each foot's contact material point, ``X = x_torso - x_c + r phi``.

    Rigid kinematics of the MJCF (C MuJoCo) at body angle ``theta`` (rad), with the root
    pitched so that both toe arcs touch the floor; ``x_c`` is the toe arc's centre and
    ``phi`` the foot's pitch about +y. A toe rolling without slip keeps ``x_c - r phi``
    fixed, so an anchored foot's X changes by the torso's advance. Returns
    ``(X_front, X_rear)`` (m).
    """
    import mujoco

    crawl = CrawlDesign() if crawl is None else crawl
    m = mujoco.MjModel.from_xml_string(robot_mjcf(arm, crawl, mode="crawl"))
    d = mujoco.MjData(m)
    _contact_pose(m, d, float(theta))
    x_torso = float(d.xpos[m.body("torso").id][0])
    out = []
    for name in FOOT_GEOMS:
        g, b = m.geom(name).id, m.body(name).id
        R = d.xmat[b].reshape(3, 3)
        phi = float(np.arctan2(R[0, 2], R[0, 0]))
        out.append(float(x_torso - d.geom_xpos[g][0] + m.geom_size[g][0] * phi))
    return out[0], out[1]


def no_slip_stride(
    crawl: CrawlDesign | None = None, arm=None, *, actuation: Actuation = DEFAULT_ACTUATION
):
    """Stride per cycle (m) of the MJX model without slip (quasi-static, rolling toes).

    The front foot anchored while the body bends theta0 -> theta1, the rear foot while
    it unbends: ``X_f(theta1) - X_f(theta0) + X_r(theta0) - X_r(theta1)`` with the
    offsets of :func:`no_slip_offsets`: the MJX counterpart of Eqs. 15-16 (mirror
    reading) without their chord approximation. Only the actuation's ``theta0`` and
    ``theta1`` matter.
    """
    actuation.validate()
    f0, r0 = no_slip_offsets(actuation.theta0, crawl, arm)
    f1, r1 = no_slip_offsets(actuation.theta1, crawl, arm)
    return float((f1 - f0) + (r0 - r1))
