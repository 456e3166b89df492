"""Crawling geometry: equivalent legs (Eqs. 8-11), body state (Eqs. 12-14), half-cycle
displacements (Eqs. 15-17) and the envelope (Fig. 5).

Conventions (SI; see MODEL.md "Crawling"): ``theta`` is the circumference (inscribed)
angle of the body arc, so an arc of length ``L`` has chord ``a = (L/theta) sin theta``
(Eq. 13) and radius ``L / (2 theta)``. ``alpha_f``, ``alpha_r`` are the leg inclinations,
``beta`` the chord inclination (front end up is positive). ``l cos alpha'`` is the height
of a body end above the ground and ``l sin alpha'`` its horizontal offset from its foot
(the reading of Eqs. 12, 15 and 17): the front end lies ahead of the front foot; the rear
end behind the rear foot with the rear leg the mirror image of the front one
(``rear="mirror"``, the default), ahead of it with Eqs. 15-16 as printed
(``rear="printed"``).
"""

from __future__ import annotations

import math
from functools import partial
from typing import NamedTuple

import jax
import jax.numpy as jnp

from ojax.design import CrawlDesign
from ojax.numerics.rootfind import RootResult, bracketed_root

#: Envelope of the robot (Fig. 5): maximum height and length (m).
MAX_HEIGHT = 0.085
MAX_LENGTH = 0.110


class LegEquivalent(NamedTuple):
    """Equivalent straight leg of Eqs. 8-11.

    Attributes:
        l: equivalent length ``l_k`` (m).
        alpha_eq: equivalent angle ``alpha_k'`` (rad).
        m: projection ``m`` of Eq. 8 (m), along the vertical (``l cos alpha'``).
        n: projection ``n`` of Eq. 8 (m), along the horizontal (``l sin alpha'``).
    """

    l: jax.Array
    alpha_eq: jax.Array
    m: jax.Array
    n: jax.Array


class BodyState(NamedTuple):
    """State of the robot at one body angle (Eqs. 8-14); every field has theta's shape.

    Attributes:
        theta: circumference angle (rad).
        alpha_f, alpha_r: front / rear leg inclination (rad), Eq. 14.
        beta: chord inclination (rad), Eq. 12 solved with Eq. 14.
        chord: chord length ``a`` (m), Eq. 13.
        l_f, l_r: equivalent leg lengths (m), Eqs. 9 and 11.
        alpha_f_eq, alpha_r_eq: equivalent leg angles ``alpha'`` (rad).
        converged: the beta root was bracketed and converged.
        residual: residual of Eq. 12, ``a sin beta - (l_f cos alpha_f' - l_r cos alpha_r')`` (m).
    """

    theta: jax.Array
    alpha_f: jax.Array
    alpha_r: jax.Array
    beta: jax.Array
    chord: jax.Array
    l_f: jax.Array
    l_r: jax.Array
    alpha_f_eq: jax.Array
    alpha_r_eq: jax.Array
    converged: jax.Array
    residual: jax.Array


class HalfCycle(NamedTuple):
    """CoG displacements of Eqs. 15-17 for a body bent from theta0 to theta1 and back.

    Attributes:
        dx_1: first half (front foot anchored, theta0 -> theta1), Eqs. 15-16 (m).
        dx_2: second half (rear foot anchored, theta1 -> theta0), Eqs. 15-16 (m).
        dy: CoG height change theta0 -> theta1 (corrected Eq. 17, MODEL.md) (m).
        dy_printed: Eq. 17 as printed (half the change of the end-height difference) (m).
        converged: both body states converged.
    """

    dx_1: jax.Array
    dx_2: jax.Array
    dy: jax.Array
    dy_printed: jax.Array
    converged: jax.Array


#: |x| below which :func:`_sinc` evaluates its Taylor series. sin(x)/x loses its
#: derivatives to cancellation at small x (its first derivative cos(x)/x - sin(x)/x^2 is a
#: difference of terms ~1/x): in float32 at x = 1e-3 the direct form's derivative is 5 % off
#: and its second derivative 60 %. Below 1 the series (to x^16, truncation < 1e-17
#: relative) is exact in both dtypes, and above 1 the direct form's cancellation is harmless.
SINC_SERIES_BELOW = 1.0
# Taylor coefficients of sin(x)/x in x^2: (-1)^k / (2k + 1)!, k = 0 ... 8
_SINC_TAYLOR = tuple((-1.0) ** k / math.factorial(2 * k + 1) for k in range(9))


def _sinc(x):
    """sin(x)/x with the x -> 0 limit: NaN-free, and its first and second derivatives agree
    between float32 and float64 to about 1e-6 relative for every x (series below
    ``SINC_SERIES_BELOW``, the direct form above)."""
    small = jnp.abs(x) < SINC_SERIES_BELOW
    xs = jnp.where(small, 1.0, x)
    xx = jnp.where(small, x, 0.0) ** 2
    series = jnp.zeros_like(xx)
    for c in reversed(_SINC_TAYLOR):  # Horner in x^2
        series = series * xx + c
    return jnp.where(small, series, jnp.sin(xs) / xs)


def leg_equivalent(alpha, h, H, b, r) -> LegEquivalent:
    """Equivalent length and angle of a leg (Eqs. 8-9 front, Eqs. 10-11 rear).

    ``m = h cos(alpha) - (b - r) sin(alpha) + (H + r) cos(alpha)``,
    ``n = h sin(alpha) + (b - r) cos(alpha) + (H + r) sin(alpha)``,
    ``l = sqrt(m^2 + n^2)``, ``alpha' = arctan(n / m)`` (evaluated as ``arctan2``, the same
    for ``m > 0``). So ``l`` does not depend on ``alpha`` and
    ``alpha' = alpha + arctan((b - r) / (h + H + r))``.

    Arguments:
        alpha: leg inclination (rad), any shape.
        h, H, b, r: leg dimensions (m), Fig. 4A; broadcast against ``alpha``.

    Returns:
        :class:`LegEquivalent`.

    Example:
        >>> import jax.numpy as jnp
        >>> e = leg_equivalent(jnp.float32(0.0), 0.015, 0.012, 0.012, 0.005)
        >>> round(float(e.l) * 1000, 3), round(float(e.alpha_eq), 4)
        (32.757, 0.2154)
    """
    c, s = jnp.cos(alpha), jnp.sin(alpha)
    m = h * c - (b - r) * s + (H + r) * c
    n = h * s + (b - r) * c + (H + r) * s
    return LegEquivalent(jnp.sqrt(m * m + n * n), jnp.arctan2(n, m), m, n)


def chord_length(theta, L):
    """Chord of the body arc, Eq. 13: ``a = (L / theta) sin theta`` (m); ``a -> L`` at 0."""
    return L * _sinc(theta)


def _legs(beta, theta, d: CrawlDesign):
    alpha_f = theta - beta  # Eq. 14
    alpha_r = theta + beta
    ef = leg_equivalent(alpha_f, d.h_f, d.H_f, d.b_f, d.r_f)
    er = leg_equivalent(alpha_r, d.h_r, d.H_r, d.b_r, d.r_r)
    return alpha_f, alpha_r, ef, er


def beta_residual(beta, theta, design: CrawlDesign):
    """Residual of Eq. 12 with Eq. 14 substituted (m).

    ``g(beta) = a sin(beta) - (l_f cos alpha_f' - l_r cos alpha_r')`` with
    ``alpha_f = theta - beta``, ``alpha_r = theta + beta`` and ``a`` from Eq. 13: the
    height difference of the two body ends equals the rise of the chord. Eq. 12 as
    printed divides by ``alpha_k``; it is the chord ``a_k`` (MODEL.md).
    """
    _, _, ef, er = _legs(beta, theta, design)
    a = chord_length(theta, design.L)
    return a * jnp.sin(beta) - (ef.m - er.m)


def beta_coefficients(theta, design: CrawlDesign):
    """Coefficients ``(P, Q)`` with ``beta_residual = P sin(beta) + Q cos(beta)`` (m).

    Expanding ``cos(theta -+ beta)`` and ``sin(theta -+ beta)`` in Eqs. 8, 10 and 12
    (with Eq. 14) and writing ``A = h + H + r``, ``B = b - r`` for each leg:

    ``P = a - (A_f + A_r) sin(theta) - (B_f + B_r) cos(theta)``,
    ``Q = (A_r - A_f) cos(theta) - (B_r - B_f) sin(theta)``.

    So the residual needs one ``sin``/``cos`` pair per iteration, and on
    ``(-pi/2, pi/2)`` it has exactly one root where ``P != 0`` (MODEL.md).
    """
    d = design
    s, c = jnp.sin(theta), jnp.cos(theta)
    A_f, B_f = d.h_f + d.H_f + d.r_f, d.b_f - d.r_f
    A_r, B_r = d.h_r + d.H_r + d.r_r, d.b_r - d.r_r
    a = chord_length(theta, d.L)
    P = a - (A_f + A_r) * s - (B_f + B_r) * c
    Q = (A_r - A_f) * c - (B_r - B_f) * s
    return P, Q


def beta_closed_form(theta, design: CrawlDesign):
    """The root of Eq. 12 in ``(-pi/2, pi/2)`` in closed form, ``arctan(-Q / P)`` (rad).

    A cross-check of the iterative solve of :func:`body_state` (see
    :func:`beta_coefficients`); undefined where ``P = 0`` (the chord equals the legs'
    combined horizontal reach), where it returns ``+-pi/2``.
    """
    P, Q = beta_coefficients(theta, design)
    return jnp.arctan2(-Q * jnp.sign(P), jnp.abs(P))


def _residual_flat(beta, P, Q):
    return P * jnp.sin(beta) + Q * jnp.cos(beta)


def beta_bracket(theta):
    """Bracket of beta that keeps both legs within +-90 deg of vertical (rad)."""
    half = 0.5 * jnp.pi - jnp.abs(theta)
    eps = 1e-4
    return -(half - eps), half - eps


#: beta solvers of :func:`body_state`: the contract's iterative root finder, or the closed form.
SOLVERS = ("newton", "closed")


def _body_state_scalar(theta, design, beta0, max_iter, solver="newton"):
    if solver not in SOLVERS:
        raise ValueError(f"solver must be one of {SOLVERS}, got {solver!r}")
    lo, hi = beta_bracket(theta)
    valid = (lo < hi) & jnp.isfinite(theta)
    lo_ = jnp.where(valid, lo, -0.1)
    hi_ = jnp.where(valid, hi, 0.1)
    P, Q = beta_coefficients(theta, design)
    if solver == "newton":
        root = bracketed_root(_residual_flat, lo_, hi_, (P, Q), x0=beta0, max_iter=max_iter)
    else:
        b = jnp.arctan2(-Q * jnp.sign(P), jnp.abs(P))
        inside = (P != 0) & (b > lo_) & (b < hi_)
        b = jnp.where(inside, b, jnp.clip(beta0, lo_, hi_))
        root = RootResult(b, inside, jnp.int32(0), _residual_flat(b, P, Q))
    beta = root.x
    alpha_f, alpha_r, ef, er = _legs(beta, theta, design)
    return BodyState(
        theta=theta,
        alpha_f=alpha_f,
        alpha_r=alpha_r,
        beta=beta,
        chord=chord_length(theta, design.L),
        l_f=ef.l,
        l_r=er.l,
        alpha_f_eq=ef.alpha_eq,
        alpha_r_eq=er.alpha_eq,
        converged=root.converged & valid,
        residual=root.residual,
    )


@partial(jax.jit, static_argnames=("max_iter", "solver"))
def body_state(
    theta, design: CrawlDesign, *, beta0=None, max_iter: int = 40, solver: str = "newton"
) -> BodyState:
    """Body state at circumference angle ``theta`` (Eqs. 8-14).

    Solves Eq. 12 (chord form) with Eq. 14 for ``beta`` by a bracketed safeguarded
    Newton method (:func:`ojax.rootfind.bracketed_root`; derivatives by the implicit
    function theorem), then returns the leg angles and the chord. ``theta`` may have any
    shape (the design broadcasts: scalar leaves, or leaves of ``theta``'s shape);
    ``theta -> 0`` is handled with the ``sin(theta)/theta`` limit. Where no root exists
    with both legs within +-90 deg of vertical, ``converged`` is False (no NaN).

    Arguments:
        theta: circumference angle (rad), ``|theta| < pi/2``.
        design: :class:`ojax.CrawlDesign`.
        beta0: initial guess for beta (default 0, the symmetric state).
        max_iter: iteration bound of the root finder (static).
        solver: ``"newton"`` (default; bracketed safeguarded Newton with implicit-diff
            derivatives) or ``"closed"`` (``arctan(-Q/P)``, :func:`beta_closed_form`; the
            same root, masked the same way); static.

    Returns:
        :class:`BodyState` with theta's shape.

    Example:
        >>> import ojax, jax.numpy as jnp
        >>> s = ojax.body_state(jnp.float32(0.3), ojax.CrawlDesign())
        >>> bool(s.converged), round(float(s.beta), 6), round(float(s.chord) * 1000, 2)
        (True, 0.0, 59.1)
    """
    theta = jnp.asarray(theta)
    dtype = jnp.result_type(theta, *jax.tree_util.tree_leaves(design))
    if not jnp.issubdtype(dtype, jnp.floating):
        dtype = jnp.float32
    theta = theta.astype(dtype)
    design = design.astype(dtype)
    beta0 = jnp.zeros_like(theta) if beta0 is None else jnp.broadcast_to(beta0, theta.shape)
    shape = theta.shape
    leaves = [jnp.broadcast_to(x, shape) for x in jax.tree_util.tree_leaves(design)]
    flat_design = jax.tree_util.tree_unflatten(
        jax.tree_util.tree_structure(design), [x.reshape(-1) for x in leaves]
    )
    fn = jax.vmap(lambda t, dd, b0: _body_state_scalar(t, dd, b0, max_iter, solver))
    out = fn(theta.reshape(-1), flat_design, beta0.astype(dtype).reshape(-1))
    return BodyState(*(x.reshape(shape) for x in out))


@partial(jax.jit, static_argnames=("max_iter", "solver"))
def body_path(
    theta, design: CrawlDesign, *, max_iter: int = 40, solver: str = "newton"
) -> BodyState:
    """Body states along a path of angles ``theta`` (K,), each root warm-started from
    the previous one (``lax.scan``), so the path follows one continuous branch of Eq. 12.

    Arguments:
        theta: (K,) body angles (rad).
        design: :class:`ojax.CrawlDesign` with scalar leaves.
        max_iter: iteration bound of each root solve (static).
        solver: see :func:`body_state` (static).

    Returns:
        :class:`BodyState` with fields of shape (K,).
    """
    theta = jnp.asarray(theta)
    dtype = jnp.result_type(theta, *jax.tree_util.tree_leaves(design))
    if not jnp.issubdtype(dtype, jnp.floating):
        dtype = jnp.float32
    design = design.astype(dtype)

    def step(beta_prev, th):
        st = _body_state_scalar(th, design, beta_prev, max_iter, solver)
        return jnp.where(st.converged, st.beta, beta_prev), st

    _, states = jax.lax.scan(step, jnp.zeros((), dtype), theta.astype(dtype))
    return states


class CogOffsets(NamedTuple):
    """CoG position relative to the anchored foot, per body state (m).

    Attributes:
        X_f: CoG x relative to the front foot: ``l_f sin alpha_f' + r_f alpha_f' - a/2 cos beta``.
        X_r: CoG x relative to the rear foot: ``l_r sin alpha_r' + r_r alpha_r' + a/2 cos beta``.
        Y: CoG height: mean of the two body-end heights ``(l_f cos alpha_f' + l_r cos alpha_r')/2``.
    """

    X_f: jax.Array
    X_r: jax.Array
    Y: jax.Array


#: Readings of the rear leg in Eqs. 15-16 (:func:`cog_offsets`): ``"mirror"`` (default, the
#: rear leg the mirror image of the front one, MODEL.md erratum) or ``"printed"``.
REAR_READINGS = ("mirror", "printed")


def check_rear(rear) -> str:
    """Return ``rear`` if it is one of :data:`REAR_READINGS`, else raise ValueError naming it.

    ``rear`` is static configuration (a Python string), never a traced value.
    """
    if not isinstance(rear, str) or rear not in REAR_READINGS:
        raise ValueError(f"rear must be one of {REAR_READINGS}, got {rear!r}")
    return rear


def cog_offsets(state: BodyState, design: CrawlDesign, rear: str = "mirror") -> CogOffsets:
    """CoG offsets whose differences are Eqs. 15-16 (x) and Eq. 17 corrected (y).

    The rolling terms ``r alpha'`` are Eq. 16; the chord terms ``a/2 cos beta`` put the
    CoG at the chord midpoint (Eq. 15).

    Arguments:
        state: :class:`BodyState` (any shape).
        design: :class:`ojax.CrawlDesign`, broadcast against ``state``.
        rear: ``"mirror"`` (default; erratum of Eqs. 15-16, MODEL.md): Eq. 14's opposite
            signs of beta make the legs mirror images, each perpendicular to its body end,
            so the rear end sits at ``-l_r sin alpha_r'`` from the rear foot and the rear
            foot rolls the other way: ``X_r = -(l_r sin alpha_r' + r_r alpha_r') + a/2 cos
            beta``. ``"printed"``: both legs' horizontal terms with the printed sign,
            ``X_r = l_r sin alpha_r' + r_r alpha_r' + a/2 cos beta``. Static.

    Returns:
        :class:`CogOffsets` (m), ``state``'s shape.
    """
    s = -1.0 if check_rear(rear) == "mirror" else 1.0
    half = 0.5 * state.chord * jnp.cos(state.beta)
    X_f = state.l_f * jnp.sin(state.alpha_f_eq) + design.r_f * state.alpha_f_eq - half
    X_r = s * (state.l_r * jnp.sin(state.alpha_r_eq) + design.r_r * state.alpha_r_eq) + half
    Y = 0.5 * (state.l_f * jnp.cos(state.alpha_f_eq) + state.l_r * jnp.cos(state.alpha_r_eq))
    return CogOffsets(X_f, X_r, Y)


@partial(jax.jit, static_argnames=("rear",))
def half_cycle_displacement(
    theta0, theta1, design: CrawlDesign, *, rear: str = "mirror"
) -> HalfCycle:
    """CoG displacements of one crawl cycle between body angles theta0 and theta1.

    Eq. 15 with Eq. 16 (first line: front foot anchored while the body bends
    theta0 -> theta1; second line: rear foot anchored while it unbends theta1 ->
    theta0; subscripts 0/1 are the states at theta0/theta1) and Eq. 17.

    ``dx_1 = l_1^f sin a_1^f' - l_0^f sin a_0^f' + a_0/2 cos b_0 - a_1/2 cos b_1 + r^f (a_1^f' - a_0^f')``,
    ``dx_2 = s (l_0^r sin a_0^r' - l_1^r sin a_1^r' + r^r (a_0^r' - a_1^r')) + a_0/2 cos b_0 - a_1/2 cos b_1``
    with ``s = -1`` for ``rear="mirror"`` (default, MODEL.md erratum) and ``s = +1`` for
    ``rear="printed"`` (Eqs. 15-16 as printed); ``dy`` = change of the CoG height (mean
    of the end heights; Eq. 17 as printed subtracts the two end heights, returned as
    ``dy_printed``; MODEL.md).

    Arguments:
        theta0, theta1: body angles (rad), broadcastable.
        design: :class:`ojax.CrawlDesign`.
        rear: ``"mirror"`` or ``"printed"``, see :func:`cog_offsets` (static).

    Returns:
        :class:`HalfCycle`; the stride of a no-slip cycle is ``dx_1 + dx_2``.

    Example:
        >>> import ojax
        >>> d = ojax.CrawlDesign()
        >>> hc = ojax.half_cycle_displacement(0.1, 0.5, d)
        >>> hp = ojax.half_cycle_displacement(0.1, 0.5, d, rear="printed")
        >>> round(float(hc.dx_1 + hc.dx_2) * 1000, 2), round(float(hp.dx_1 + hp.dx_2) * 1000, 2)
        (29.02, 2.37)
    """
    check_rear(rear)
    theta0, theta1 = jnp.broadcast_arrays(jnp.asarray(theta0), jnp.asarray(theta1))
    s0 = body_state(theta0, design)
    s1 = body_state(theta1, design)
    c0 = cog_offsets(s0, design, rear)
    c1 = cog_offsets(s1, design, rear)
    e0 = s0.l_f * jnp.cos(s0.alpha_f_eq) - s0.l_r * jnp.cos(s0.alpha_r_eq)
    e1 = s1.l_f * jnp.cos(s1.alpha_f_eq) - s1.l_r * jnp.cos(s1.alpha_r_eq)
    return HalfCycle(
        dx_1=c1.X_f - c0.X_f,
        dx_2=c0.X_r - c1.X_r,
        dy=c1.Y - c0.Y,
        dy_printed=0.5 * (e1 - e0),
        converged=s0.converged & s1.converged,
    )


class Envelope(NamedTuple):
    """Size of the robot in one body state (m).

    Attributes:
        height: highest point: the higher body end plus the arc's sagitta
            ``(L / (2 theta)) (1 - cos theta)``.
        length: horizontal extent: chord projection plus both legs' horizontal offsets.
    """

    height: jax.Array
    length: jax.Array


def crawl_envelope(state: BodyState, design: CrawlDesign) -> Envelope:
    """Height and length of the robot in ``state`` (compare with MAX_HEIGHT, MAX_LENGTH)."""
    th = state.theta
    sagitta = design.L * 0.25 * th * _sinc(0.5 * th) ** 2  # = L (1 - cos th) / (2 th)
    hf = state.l_f * jnp.cos(state.alpha_f_eq)
    hr = state.l_r * jnp.cos(state.alpha_r_eq)
    height = jnp.maximum(hf, hr) + jnp.abs(sagitta)
    length = (
        state.chord * jnp.cos(state.beta)
        + jnp.abs(state.l_f * jnp.sin(state.alpha_f_eq))
        + jnp.abs(state.l_r * jnp.sin(state.alpha_r_eq))
    )
    return Envelope(height, length)
