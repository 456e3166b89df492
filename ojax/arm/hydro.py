"""Paddle hydrodynamics of the paper: projected area and thrust F = 1/2 C_d rho A V^2."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from ojax.arm.kinematics import arm_fk
from ojax.design import ArmDesign, Array, Fluid

#: Swimming (forward) direction in the arm base frame: +y (paper: "forward direction (y+)").
SWIM_AXIS = 1
#: Column of the paddle-frame rotation (:func:`ojax.arm_fk`) that is the plate normal:
#: x_end, Eq. 21's x_end turned by Table 2's offsets (``PADDLE_TWIST`` = 100 deg about
#: z_end). The third joint rotates about z_end (the paddle link axis), so a normal
#: perpendicular to z_end lets it feather the paddle from edge-on ("water-cutting") to
#: face-on ("water-pushing"); see MODEL.md.
NORMAL_AXIS = 0


def paddle_normal(T: Array) -> Array:
    """Plate unit normal (x axis of the paddle frame of ``arm_fk``): (..., 4, 4) → (..., 3)."""
    return T[..., :3, NORMAL_AXIS]


def projected_area_from_normal(normal: Array, plate_area: Array) -> Array:
    """A_p = plate_area * |n . e_y|: the plate projected onto the swimming direction (m^2)."""
    return plate_area * jnp.abs(normal[..., SWIM_AXIS])


@jax.jit
def projected_area(q: Array, design: ArmDesign) -> Array:
    """Projected paddle area for joint angles ``q`` (..., 3) → (...,) in m^2.

    "The specific projected area is derived by projecting the normal of the end plane
    with the y-axis": A_p = plate_area |x_end . e_y|, x_end the plate normal of
    :func:`ojax.arm_fk` (Eq. 21 with Table 2's offsets).
    """
    return projected_area_from_normal(paddle_normal(arm_fk(q, design)), design.plate_area)


def thrust(area: Array, velocity: Array, fluid: Fluid) -> Array:
    """Eq. "thrust" (blade element): F = 1/2 C_d rho A V^2 (N).

    Arguments:
        area: projected area A_p (m^2), any shape.
        velocity: relative speed V (m/s), broadcasting with ``area``.
        fluid: :class:`~ojax.Fluid` (uses ``rho`` and ``C_d``).

    A concrete negative or non-finite ``area`` raises a ValueError (traced ones are the
    caller's: projected areas are >= 0 by construction).
    """
    try:
        a = np.asarray(area, dtype=np.float64)
    except (jax.errors.TracerArrayConversionError, jax.errors.ConcretizationTypeError):
        a = None
    if a is not None and not np.all(np.isfinite(a) & (a >= 0)):
        raise ValueError("area (projected area, m^2) must be finite and >= 0")
    return 0.5 * fluid.C_d * fluid.rho * area * jnp.square(velocity)
