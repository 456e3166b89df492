"""Crawling dynamics: Newton's law per phase (Eqs. 5-6), accelerations (Eq. 7) and the
crawl-cycle simulation driven by an actuation profile theta(t).

Phases (Fig. 3B/C, MODEL.md "Crawling"): phase 0 is the first half (time step t-1): the
body bends (theta grows), the front foot anchors on its sole and the rear foot slides
forward on its toe; ground friction pushes the anchored front foot forward (+x) and
drags the sliding rear foot backward. Phase 1 is the second half (time t): the body
unbends, the rear foot anchors on its sole and the front foot slides on its toe, with
the friction directions swapped. Forces are in N, accelerations in m/s^2.
"""

from __future__ import annotations

import math
from functools import partial
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ojax.crawl.geometry import (
    MAX_HEIGHT,
    MAX_LENGTH,
    BodyState,
    body_path,
    check_rear,
    cog_offsets,
    crawl_envelope,
)
from ojax.design import MU_RANGE, CrawlDesign

#: Gravitational acceleration used by the paper (m/s^2).
G = 9.8


class GroundReaction(NamedTuple):
    """Normal ground reaction forces of Eq. 6 (N).

    Attributes:
        F_front: ``F_R^f`` on the front foot.
        F_rear: ``F_R^r`` on the rear foot.
    """

    F_front: jax.Array
    F_rear: jax.Array


def ground_reaction_forces(xdd, ydd, mu, mass, phase, g=G) -> GroundReaction:
    """Ground reaction forces of both feet in one phase, Eq. 6 (corrected second half).

    With ``F_F = mu F_R`` on both feet, Newton's law (Eq. 5) reads
    ``m xdd = s mu (F_R^f - F_R^r)`` and ``m ydd = F_R^f + F_R^r - m g``, where the anchored
    foot's friction is the forward one: ``s = +1`` in phase 0 (front anchored) and
    ``s = -1`` in phase 1 (rear anchored). Hence

    ``F_R^f = m/2 (s xdd / mu + ydd + g)``, ``F_R^r = m/2 (-s xdd / mu + ydd + g)``.

    Phase 0 is Eq. 6 lines 1-2 as printed; for phase 1 the paper prints ``2/mu``, which
    violates Eq. 5 (sum of the x equations); it is ``1/mu`` (MODEL.md).

    Arguments:
        xdd, ydd: CoG accelerations (m/s^2), Eq. 7.
        mu: friction coefficient (> 0).
        mass: robot mass (kg).
        phase: 0 (first half, t-1) or 1 (second half, t); arrays allowed.
        g: gravitational acceleration (m/s^2).

    Returns:
        :class:`GroundReaction` (N), broadcast shape of the inputs.

    Example:
        >>> f = ground_reaction_forces(0.5, 0.0, 0.25, 0.1, 0)
        >>> round(float(f.F_front), 3), round(float(f.F_rear), 3)
        (0.59, 0.39)
    """
    s = jnp.where(jnp.asarray(phase) == 0, 1.0, -1.0)
    common = jnp.asarray(ydd) + g
    x_term = s * jnp.asarray(xdd) / mu
    half_m = 0.5 * jnp.asarray(mass)
    return GroundReaction(half_m * (common + x_term), half_m * (common - x_term))


def second_difference(l, dT, shift=0.0):
    """Accelerations by Eq. 7, ``(l[n+1] - 2 l[n] + l[n-1]) / dT^2``, for a periodic gait.

    The samples ``l`` (..., K) cover one cycle; the sample after the last is
    ``l[0] + shift`` and the one before the first is ``l[-1] - shift`` (``shift`` = the
    advance per cycle, e.g. the stride for x, 0 for y).
    """
    shift = jnp.asarray(shift)[..., None]
    nxt = jnp.concatenate([l[..., 1:], l[..., :1] + shift], axis=-1)
    prv = jnp.concatenate([l[..., -1:] - shift, l[..., :-1]], axis=-1)
    return (nxt - 2.0 * l + prv) / (dT * dT)


@partial(jax.jit, static_argnames=("n_half",))
def actuation_profile(theta0, theta1, n_half: int):
    """A smooth periodic actuation: ``theta_k = theta0 + (theta1 - theta0)(1 - cos(pi k / n_half))/2``.

    ``k = 0 .. 2 n_half - 1``: bends from theta0 to theta1 in ``n_half`` steps and back.

    Returns:
        theta (2 n_half,) (rad).
    """
    if isinstance(n_half, bool) or not isinstance(n_half, (int, np.integer)) or n_half < 1:
        raise ValueError(f"n_half (samples per half cycle) must be an integer >= 1, got {n_half!r}")
    k = jnp.arange(2 * n_half)
    theta0 = jnp.asarray(theta0)
    return theta0 + (theta1 - theta0) * 0.5 * (1.0 - jnp.cos(jnp.pi * k / n_half))


#: Largest body angle of an actuation (rad): the range of the sweep configurations.
THETA_MAX = 1.5


def _check_positive(name: str, v) -> None:
    """A concrete ``v`` must be finite and > 0 (ValueError naming ``name``); a traced one
    is left to the caller's masks."""
    try:
        x = np.asarray(v, dtype=np.float64)
    except (jax.errors.TracerArrayConversionError, jax.errors.ConcretizationTypeError):
        return
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number, got {v!r}") from None
    if not (x.size and np.all(np.isfinite(x)) and np.all(x > 0)):
        raise ValueError(f"{name} must be finite and > 0, got {v!r}")


def _real(name: str, v) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number, got {v!r}") from None


class Actuation(NamedTuple):
    """The crawl actuation: the cosine profile theta0 -> theta1 -> theta0, once per period.

    One cycle is ``2 n_half`` samples of :func:`actuation_profile` at the spacing
    :attr:`dt`; the body bends in the first half (phase 0) and unbends in the second.
    A static configuration (Python numbers; ``n_half`` sets array shapes): close over it
    or pass it as a keyword, never as a traced argument.

    Arguments:
        theta0: least bent body angle (rad), ``0 <= theta0 < theta1``; default 0.1.
        theta1: most bent body angle (rad), ``theta0 < theta1 <= 1.5``; default 0.5.
        n_half: samples per half cycle (int >= 2); default 8.
        period: duration of one bend-unbend cycle (s), finite and > 0; default 1 s.

    Example:
        >>> a = Actuation(n_half=4).validate()
        >>> a.profile().shape, a.dt
        ((8,), 0.125)
    """

    theta0: float = 0.1
    theta1: float = 0.5
    n_half: int = 8
    period: float = 1.0

    def profile(self) -> jax.Array:
        """The body angles of one cycle, ``actuation_profile(theta0, theta1, n_half)`` (rad)."""
        return actuation_profile(self.theta0, self.theta1, self.n_half)

    @property
    def dt(self):
        """Sample spacing ``period / (2 n_half)`` (s)."""
        return self.period / (2 * self.n_half)

    def validate(self) -> Actuation:
        """Raise ValueError naming the first field outside its range; return ``self``."""
        theta0, theta1 = _real("theta0", self.theta0), _real("theta1", self.theta1)
        if not 0.0 <= theta0 < THETA_MAX:
            raise ValueError(f"theta0 must be in [0, {THETA_MAX}) rad, got {self.theta0}")
        if not 0.0 < theta1 <= THETA_MAX:
            raise ValueError(f"theta1 must be in (0, {THETA_MAX}] rad, got {self.theta1}")
        if not theta0 < theta1:
            raise ValueError(
                f"theta0 must be below theta1 (0 <= theta0 < theta1 <= {THETA_MAX} rad), "
                f"got theta0={self.theta0}, theta1={self.theta1}"
            )
        n = self.n_half
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 2:
            raise ValueError(f"n_half must be an integer >= 2 (valid range [2, inf)), got {n!r}")
        period = _real("period", self.period)
        if not (math.isfinite(period) and period > 0):
            raise ValueError(
                f"period must be finite and > 0 s (valid range (0, inf)), got {period}"
            )
        return self


#: The default actuation: 0.1 -> 0.5 rad, 8 samples per half cycle, 1 s per cycle (MODEL.md).
DEFAULT_ACTUATION = Actuation()


class CrawlCycle(NamedTuple):
    """One periodic crawl cycle (arrays of shape (K,) unless noted; SI units).

    Attributes:
        theta: actuation samples (rad).
        beta: chord inclination (rad), Eq. 12.
        h_front, h_rear: body-end heights ``l cos alpha'`` above the ground (m).
        phase: 0 (front anchored) / 1 (rear anchored) of the step k -> k+1 (int32).
        x, y: CoG position (m); x relative to the start, y above the ground.
        xdd, ydd: CoG accelerations (m/s^2), Eq. 7.
        F_R_front, F_R_rear: normal ground reaction forces (N), Eq. 6.
        F_F_front, F_F_rear: friction forces (N), positive in the direction of Fig. 3
            (anchored foot: forward, sliding foot: backward); the sliding foot's is
            ``mu_toe F_R``, the anchored foot's is what Newton's x law needs.
        hold: smooth probability-like weight in [0, 1] that the anchored foot holds
            (its sole friction capacity exceeds the required friction); 1 under
            ``anchoring="no_slip"``.
        stride: CoG advance per cycle (m), scalar.
        sway: vertical sway ``max y - min y`` (m), scalar.
        dy: CoG height change between the least and most bent state (m), scalar (Eq. 17).
        height, length: largest robot height and length over the cycle (m), scalars.
        contact: both feet keep a positive normal force and both body ends stay above the
            ground (``l cos alpha' > 0``) all cycle, scalar bool.
        converged: every body state converged, scalar bool.
        feasible: converged, contact, valid parameters and inside the envelope, scalar bool.
    """

    theta: jax.Array
    beta: jax.Array
    h_front: jax.Array
    h_rear: jax.Array
    phase: jax.Array
    x: jax.Array
    y: jax.Array
    xdd: jax.Array
    ydd: jax.Array
    F_R_front: jax.Array
    F_R_rear: jax.Array
    F_F_front: jax.Array
    F_F_rear: jax.Array
    hold: jax.Array
    stride: jax.Array
    sway: jax.Array
    dy: jax.Array
    height: jax.Array
    length: jax.Array
    contact: jax.Array
    converged: jax.Array
    feasible: jax.Array


def _forces(xdd, ydd, phase, d: CrawlDesign, g):
    """Normal and friction forces and the anchor's hold margin, per sample."""
    front_anchor = phase == 0
    mu_slide = jnp.where(front_anchor, d.mu_toe_r, d.mu_toe_f)
    mu_anchor = jnp.where(front_anchor, d.mu_sole_f, d.mu_sole_r)
    gr = ground_reaction_forces(xdd, ydd, mu_slide, d.mass, phase, g)
    F_slide_R = jnp.where(front_anchor, gr.F_rear, gr.F_front)
    F_anchor_R = jnp.where(front_anchor, gr.F_front, gr.F_rear)
    F_slide = mu_slide * F_slide_R  # kinetic friction on the sliding toe (backward)
    F_anchor = d.mass * xdd + F_slide  # Newton's x law: m xdd = F_anchor - F_slide
    margin = mu_anchor * F_anchor_R - jnp.abs(F_anchor)  # static friction: |F| <= mu F_R
    F_F_front = jnp.where(front_anchor, F_anchor, F_slide)
    F_F_rear = jnp.where(front_anchor, F_slide, F_anchor)
    return gr, F_F_front, F_F_rear, margin


def params_valid(d: CrawlDesign):
    """Inside-jit check of the parameter ranges of :meth:`CrawlDesign.validate` (bool)."""
    ok = jnp.asarray(True)
    for name in ("h_f", "H_f", "b_f", "r_f", "h_r", "H_r", "b_r", "r_r", "L", "mass"):
        v = getattr(d, name)
        ok = ok & (v > 0) & jnp.isfinite(v)
    for name in ("mu_toe_f", "mu_sole_f", "mu_toe_r", "mu_sole_r"):
        v = getattr(d, name)
        ok = ok & (v > MU_RANGE[0]) & (v <= MU_RANGE[1])
    return ok


#: Anchoring models of :func:`crawl_cycle`: ``"slip"`` (default; the weaker contact slides,
#: smoothed) or ``"no_slip"`` (the paper's kinematics: front foot anchored in the first
#: half, rear foot in the second, whatever the frictions).
ANCHORINGS = ("slip", "no_slip")


def check_anchoring(anchoring) -> str:
    """Return ``anchoring`` if it is one of :data:`ANCHORINGS`, else raise ValueError naming it."""
    if not isinstance(anchoring, str) or anchoring not in ANCHORINGS:
        raise ValueError(f"anchoring must be one of {ANCHORINGS}, got {anchoring!r}")
    return anchoring


def crawl_cycle(
    theta,
    dT,
    design: CrawlDesign,
    *,
    g=G,
    tau=0.02,
    rear: str = "mirror",
    anchoring: str = "slip",
) -> CrawlCycle:
    """Simulate one periodic crawl cycle from actuation samples ``theta`` at spacing ``dT``.

    Each step k -> k+1 (``theta[K] = theta[0]``) is phase 0 if theta grows (front foot
    anchored) and phase 1 otherwise. The CoG moves by the difference of
    :func:`ojax.crawl.cog_offsets` of the anchored foot (Eqs. 15-16); accelerations by
    Eq. 7 (periodic), normal forces by Eq. 6 with the sliding toe's ``mu`` (the paper's
    closure ``F_F = mu F_R``), friction per :class:`CrawlCycle`. Slip
    (``anchoring="slip"``): where the anchored sole cannot supply the friction Newton's
    law needs, the other foot becomes the anchor; this is blended smoothly with the
    weight ``hold = sigmoid(margin / (tau m g))`` (margin = sole capacity - required
    friction), evaluated on the no-slip trajectory (one fixed-point pass, MODEL.md).
    ``anchoring="no_slip"``: the paper's kinematics, the front foot holds in phase 0 and
    the rear foot in phase 1 (``hold = 1``), whatever the frictions.

    Arguments:
        theta: (K,) body angles over one cycle (rad), K >= 4 (two samples per half).
        dT: sample spacing (s).
        design: :class:`ojax.CrawlDesign` (scalar leaves).
        g: gravitational acceleration (m/s^2).
        tau: slip smoothing, as a fraction of the weight ``m g`` (unused by ``"no_slip"``).
        rear: ``"mirror"`` (default) or ``"printed"``, the reading of Eqs. 15-16, see
            :func:`ojax.crawl.cog_offsets` (static).
        anchoring: ``"slip"`` (default) or ``"no_slip"``, see :data:`ANCHORINGS` (static).

    Returns:
        :class:`CrawlCycle`.

    Example:
        >>> import ojax
        >>> th = ojax.actuation_profile(0.1, 0.5, 16)
        >>> c = ojax.crawl_cycle(th, 1.0 / 32, ojax.CrawlDesign())
        >>> bool(c.feasible), round(float(c.stride) * 1000, 1)
        (True, 29.0)
    """
    check_rear(rear)
    check_anchoring(anchoring)
    theta = jnp.asarray(theta)
    if theta.ndim != 1 or theta.shape[0] < 4:
        raise ValueError(
            f"theta must be a (K,) cycle with K >= 4 (at least 2 samples per half), "
            f"got shape {theta.shape}"
        )
    for name, v in (("dT", dT), ("tau", tau), ("g", g)):
        _check_positive(name, v)
    return _crawl_cycle(theta, dT, design, g, tau, rear=rear, anchoring=anchoring)


@partial(jax.jit, static_argnames=("rear", "anchoring"))
def _crawl_cycle(theta, dT, design: CrawlDesign, g, tau, rear: str, anchoring: str):
    """:func:`crawl_cycle` after its checks, compiled once per shape and reading."""
    d = design.astype(jnp.result_type(theta, *jax.tree_util.tree_leaves(design)))
    theta = theta.astype(d.L.dtype)
    st = body_path(theta, d)
    return _cycle(st, dT, d, g, tau, rear, anchoring)


#: Largest change of beta between consecutive samples of a feasible cycle (rad): a
#: larger jump means the root left the branch it was following (MODEL.md).
MAX_BETA_STEP = 0.25


def _cycle(st: BodyState, dT, d: CrawlDesign, g, tau, rear, anchoring) -> CrawlCycle:
    theta = st.theta
    co = cog_offsets(st, d, rear)
    nxt = jnp.roll(theta, -1)
    phase = jnp.where(nxt >= theta, 0, 1).astype(jnp.int32)
    dXf = jnp.roll(co.X_f, -1) - co.X_f
    dXr = jnp.roll(co.X_r, -1) - co.X_r
    dX_anchor = jnp.where(phase == 0, dXf, dXr)
    dX_other = jnp.where(phase == 0, dXr, dXf)

    def trajectory(dX):
        stride = jnp.sum(dX)
        x = jnp.concatenate([jnp.zeros((1,), dX.dtype), jnp.cumsum(dX)[:-1]])
        return x, stride, second_difference(x, dT, stride)

    y = co.Y
    ydd = second_difference(y, dT, 0.0)
    if anchoring == "no_slip":
        hold = jnp.ones_like(dX_anchor)
        x, stride, xdd = trajectory(dX_anchor)
    else:
        _, _, xdd0 = trajectory(dX_anchor)
        _, _, _, margin0 = _forces(xdd0, ydd, phase, d, g)
        hold = jax.nn.sigmoid(margin0 / (tau * d.mass * g))
        x, stride, xdd = trajectory(hold * dX_anchor + (1.0 - hold) * dX_other)
    gr, F_F_front, F_F_rear, _ = _forces(xdd, ydd, phase, d, g)

    env = crawl_envelope(st, d)
    height = jnp.max(env.height)
    length = jnp.max(env.length)
    h_front = st.l_f * jnp.cos(st.alpha_f_eq)
    h_rear = st.l_r * jnp.cos(st.alpha_r_eq)
    ends_up = jnp.all(h_front > 0) & jnp.all(h_rear > 0)
    contact = jnp.all(gr.F_front > 0) & jnp.all(gr.F_rear > 0) & ends_up
    continuous = jnp.all(jnp.abs(jnp.roll(st.beta, -1) - st.beta) <= MAX_BETA_STEP)
    converged = jnp.all(st.converged) & continuous
    feasible = (
        converged
        & contact
        & params_valid(d)
        & (height <= MAX_HEIGHT)
        & (length <= MAX_LENGTH)
        & jnp.isfinite(stride)
    )
    dy = y[jnp.argmax(theta)] - y[jnp.argmin(theta)]
    return CrawlCycle(
        theta=theta,
        beta=st.beta,
        h_front=h_front,
        h_rear=h_rear,
        phase=phase,
        x=x,
        y=y,
        xdd=xdd,
        ydd=ydd,
        F_R_front=gr.F_front,
        F_R_rear=gr.F_rear,
        F_F_front=F_F_front,
        F_F_rear=F_F_rear,
        hold=hold,
        stride=stride,
        sway=jnp.max(y) - jnp.min(y),
        dy=dy,
        height=height,
        length=length,
        contact=contact,
        converged=converged,
        feasible=feasible,
    )


class CrawlObjectives(NamedTuple):
    """Sweep objectives of one design (scalars; 0 where infeasible, never NaN).

    Attributes:
        stride: CoG advance per cycle (m), to maximize.
        sway: vertical sway ``max y - min y`` (m), to minimize.
        height, length: largest robot size over the cycle (m).
        hold_min: smallest anchor-hold weight over the cycle.
        feasible: see :class:`CrawlCycle`.
        converged, contact: the parts of ``feasible`` (see :class:`CrawlCycle`).
        in_envelope: height <= MAX_HEIGHT and length <= MAX_LENGTH all cycle.
        valid: the parameters lie in the ranges of :meth:`CrawlDesign.validate`.
    """

    stride: jax.Array
    sway: jax.Array
    height: jax.Array
    length: jax.Array
    hold_min: jax.Array
    feasible: jax.Array
    converged: jax.Array
    contact: jax.Array
    in_envelope: jax.Array
    valid: jax.Array


@partial(jax.jit, static_argnames=("actuation", "rear", "anchoring", "max_iter", "solver"))
def crawl_objectives(
    design: CrawlDesign,
    actuation: Actuation = DEFAULT_ACTUATION,
    *,
    tau=0.02,
    rear: str = "mirror",
    anchoring: str = "slip",
    max_iter: int = 40,
    solver: str = "newton",
) -> CrawlObjectives:
    """Stride and sway of a design under the cosine actuation theta0 -> theta1 -> theta0.

    The per-design function of the crawl sweep (jit/vmap over a batch of designs).

    Arguments:
        design: :class:`ojax.CrawlDesign` (scalar leaves).
        actuation: :class:`Actuation` (static); default 0.1 -> 0.5 rad, 8 samples per
            half cycle, 1 s per cycle (MODEL.md).
        tau, rear, anchoring: see :func:`crawl_cycle` (``rear`` and ``anchoring`` static).
        max_iter: iteration bound of each beta solve (static).
        solver: ``"newton"`` or ``"closed"``, see :func:`ojax.body_state` (static).

    Returns:
        :class:`CrawlObjectives`.
    """
    check_rear(rear)
    check_anchoring(anchoring)
    theta = actuation.profile()
    n_half = actuation.n_half
    d = design.astype(jnp.result_type(theta, *jax.tree_util.tree_leaves(design)))
    # The profile is symmetric: solve the n_half + 1 distinct states once, then mirror.
    half = body_path(theta[: n_half + 1].astype(d.L.dtype), d, max_iter=max_iter, solver=solver)
    idx = jnp.concatenate([jnp.arange(n_half + 1), jnp.arange(n_half - 1, 0, -1)])
    st = jax.tree_util.tree_map(lambda x: x[idx], half)
    c = _cycle(st, actuation.dt, d, G, tau, rear, anchoring)
    f = c.feasible

    def z(v):
        return jnp.where(f, v, jnp.zeros_like(v))

    return CrawlObjectives(
        stride=z(c.stride),
        sway=z(c.sway),
        height=z(c.height),
        length=z(c.length),
        hold_min=z(jnp.min(c.hold)),
        feasible=f,
        converged=c.converged,
        contact=c.contact,
        in_envelope=(c.height <= MAX_HEIGHT) & (c.length <= MAX_LENGTH),
        valid=params_valid(d),
    )
