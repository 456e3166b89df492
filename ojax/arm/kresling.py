"""Kresling twisted tower geometry (paper Eq. 18)."""

from __future__ import annotations

import jax.numpy as jnp

from ojax.design import ArmDesign, Array


def circumradius(a: Array, n: int) -> Array:
    """Circumradius of a regular n-gon of side ``a``: R = a / (2 sin(pi/n)) (m)."""
    return a / (2.0 * jnp.sin(jnp.pi / n))


def tower_height_squared(theta: Array, design: ArmDesign) -> Array:
    """H^2 = b^2 - 2 R^2 (1 - cos theta) of Eq. 18 (m^2); negative means infeasible.

    Written with ``1 - cos theta = 2 sin^2(theta/2)`` so that it stays accurate in
    float32 for small twists.
    """
    R = circumradius(design.a, design.n)
    return design.b**2 - 4.0 * R**2 * jnp.sin(0.5 * theta) ** 2


def tower_height(theta: Array, design: ArmDesign) -> Array:
    """Tower height, Eq. 18: H = (b^2 - 2 R^2 (1 - cos theta))^(1/2), R = a / (2 sin(pi/n)).

    Arguments:
        theta: total tower twist theta^t (rad), any shape broadcasting with the design.
        design: an :class:`~ojax.ArmDesign` (uses ``a``, ``b``, ``n``).

    Returns:
        H (m), same shape as ``theta``. Where the twist is infeasible (H^2 <= 0) the
        result is 0 with a zero gradient rather than NaN; :func:`tower_feasible` gives
        the mask, and ``ArmDesign.validate`` rejects such designs at the API boundary.
    """
    h2 = tower_height_squared(theta, design)
    ok = h2 > 0
    return jnp.where(ok, jnp.sqrt(jnp.where(ok, h2, 1.0)), 0.0)


def tower_feasible(theta: Array, design: ArmDesign) -> Array:
    """Boolean mask: Eq. 18 has a real, positive height at twist ``theta``."""
    return tower_height_squared(theta, design) > 0
