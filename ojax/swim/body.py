"""The swimming robot's body: mass, inertia, quadratic drag and added mass (a pytree).

:class:`SwimBody` holds every body coefficient of the self-propelled swimming model
(:func:`ojax.swim_simulate`) as an array leaf, so ``jax.vmap`` over bodies and
``jax.grad`` with respect to them work. Its defaults are derived from the robot's
dimensions (:func:`body_coefficients`): the hull is the MJCF's body, a capsule chain of
radius ``BODY_RADIUS`` = 10 mm around the octagon-origami body of arc length L = 60 mm
(``CrawlDesign().L``), i.e. a slender body of length l = L + 2 R = 80 mm and diameter
D = 2 R = 20 mm; the robot weighs ``CrawlDesign().mass`` = 0.1 kg, each arm
``MASS_FRACTIONS["arm"]`` = 15 % of it (the MJCF's mass layout). MODEL.md lists every
coefficient with its source.

Body hydrodynamics in the body frame (x forward, y to the left, yaw r about z up), with
the fluid density rho of :class:`~ojax.Fluid`:

    X = -1/2 rho surge_drag |u| u,   Y = -1/2 rho sway_drag |v| v,
    N = -1/2 rho yaw_drag |r| r,

and the added masses of a prolate spheroid (Lamb's coefficients, :func:`spheroid_added_mass`)
enter the momentum (:mod:`ojax.swim.selfprop`). Buoyancy is neutral: the model is planar
and no vertical force enters it.

Construction never validates (JAX rebuilds these objects from tracers inside
transformations); call :meth:`SwimBody.validate` at the API boundary, outside ``jit``.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from ojax.design import default_float, field_values
from ojax.mjx.mjcf import BODY_RADIUS, MASS_FRACTIONS
from ojax.mjx.rollout import C_BODY

Array = Any

#: Cross-flow drag coefficient of a circular cylinder at the robot's Reynolds numbers
#: (Re = V D / nu ~ 10^3 at 0.05 m/s and D = 20 mm): C_D ~ 1.0 (Hoerner, "Fluid-Dynamic
#: Drag", 1965, ch. 3; White, "Fluid Mechanics", Fig. 7.16a). Used for sway and yaw.
C_CROSS = 1.0
#: The octagon-origami body's arc length (m): ``CrawlDesign().L``, whose capsules make the hull.
BODY_ARC_LENGTH = 0.060
#: The robot's mass (kg): ``CrawlDesign().mass``, the MJCF's total.
ROBOT_MASS = 0.1
#: Standard gravity (m/s^2), for the cost of transport's weight m g.
G = 9.81


def spheroid_added_mass(length, diameter, rho=1000.0):
    """Added masses of a prolate spheroid in an ideal fluid (Lamb 1932, Sec. 373).

    With semi-axes a = length / 2 >= b = diameter / 2, eccentricity
    e = sqrt(1 - b^2 / a^2) and L_e = ln((1 + e) / (1 - e)):

        alpha0 = 2 (1 - e^2) / e^3 (L_e / 2 - e),
        beta0 = 1 / e^2 - (1 - e^2) / (2 e^3) L_e,
        k1 = alpha0 / (2 - alpha0)   (axial),   k2 = beta0 / (2 - beta0)   (lateral),
        k' = e^4 (beta0 - alpha0) / ((2 - e^2) (2 e^2 - (2 - e^2) (beta0 - alpha0)))
             (rotation about a transverse axis),

    and m_u = k1 m_f, m_v = k2 m_f, I_r = k' m_f (a^2 + b^2) / 5, m_f = rho 4/3 pi a b^2
    the displaced mass. For a / b = 4 (the default hull): k1 = 0.082, k2 = 0.860,
    k' = 0.608 (Lamb's table); a / b -> 1 tends to the sphere's 1/2, 1/2, 0.

    Arguments:
        length: 2a (m); diameter: 2b (m), with length > diameter > 0 (a prolate body).
        rho: fluid density (kg/m^3).

    Returns:
        (m_u, m_v, I_r): surge and sway added mass (kg), yaw added inertia (kg m^2).

    Example:
        >>> m_u, m_v, I_r = spheroid_added_mass(0.08, 0.02)
        >>> round(float(m_v / m_u), 1)   # sway added mass ~ 10.5 times the surge one
        10.5
    """
    a, b = 0.5 * jnp.asarray(length), 0.5 * jnp.asarray(diameter)
    e = jnp.sqrt(1.0 - (b / a) ** 2)
    le = jnp.log((1.0 + e) / (1.0 - e))
    alpha0 = 2.0 * (1.0 - e**2) / e**3 * (0.5 * le - e)
    beta0 = 1.0 / e**2 - (1.0 - e**2) / (2.0 * e**3) * le
    k1 = alpha0 / (2.0 - alpha0)
    k2 = beta0 / (2.0 - beta0)
    d = beta0 - alpha0
    kr = e**4 * d / ((2.0 - e**2) * (2.0 * e**2 - (2.0 - e**2) * d))
    m_f = rho * 4.0 / 3.0 * math.pi * a * b**2
    return k1 * m_f, k2 * m_f, kr * m_f * (a**2 + b**2) / 5.0


def body_coefficients(
    length: float | None = None,
    diameter: float = 2.0 * BODY_RADIUS,
    mass: float | None = None,
    arm_fraction: float = MASS_FRACTIONS["arm"],
    rho: float = 1000.0,
    c_surge: float = C_BODY,
    c_cross: float = C_CROSS,
) -> dict:
    """:class:`SwimBody` coefficients (SI floats) from the hull's dimensions.

    * ``mass``: the robot (default :data:`ROBOT_MASS` = ``CrawlDesign().mass``, 0.1 kg); ``arm_mass``:
      ``arm_fraction`` of it per arm (the MJCF's layout, 15 %).
    * ``yaw_inertia``: the rest, ``mass - 2 arm_mass``, as a uniform solid cylinder of the
      hull's length and diameter about a transverse axis, m (l^2 / 12 + D^2 / 16).
    * ``surge_drag`` = ``c_surge`` pi D^2 / 4: a blunt cylinder end-on, the MJX rollout's
      body drag (``ojax.mjx.rollout.C_BODY`` = 1.0 times the frontal area).
    * ``sway_drag`` = ``c_cross`` (D (l - D) + pi D^2 / 4): the capsule's side projection,
      cross-flow drag of a cylinder (:data:`C_CROSS`).
    * ``yaw_drag`` = ``c_cross`` D l^4 / 32 (m^5): strip theory of the same cross-flow drag,
      N = -1/2 rho c D r |r| integral over [-l/2, l/2] of |x|^3 dx.
    * added masses: the prolate spheroid of length l and diameter D
      (:func:`spheroid_added_mass`) in a fluid of density ``rho``.

    Arguments:
        length: hull length l (m), default :data:`BODY_ARC_LENGTH` + ``diameter`` (80 mm).
        diameter: hull diameter D (m), default 2 ``BODY_RADIUS`` (20 mm).
        mass: robot mass (kg), default :data:`ROBOT_MASS`.
        arm_fraction: mass share of each arm.
        rho: fluid density for the added masses (kg/m^3).
        c_surge, c_cross: drag coefficients along and across the hull.

    Returns:
        dict ``{field: float}`` of every :class:`SwimBody` field.
    """
    m = ROBOT_MASS if mass is None else float(mass)
    D = float(diameter)
    ell = BODY_ARC_LENGTH + D if length is None else float(length)
    m_arm = arm_fraction * m
    m_u, m_v, I_r = (float(x) for x in spheroid_added_mass(np.float64(ell), np.float64(D), rho))
    return dict(
        mass=m,
        arm_mass=m_arm,
        yaw_inertia=(m - 2.0 * m_arm) * (ell**2 / 12.0 + D**2 / 16.0),
        surge_drag=c_surge * math.pi * D**2 / 4.0,
        sway_drag=c_cross * (D * (ell - D) + math.pi * D**2 / 4.0),
        yaw_drag=c_cross * D * ell**4 / 32.0,
        added_mass_surge=m_u,
        added_mass_sway=m_v,
        added_inertia_yaw=I_r,
    )


#: Exact default values (SI) of the SwimBody fields (:func:`body_coefficients`).
#: Evaluated eagerly even when this module is first imported inside a ``jit`` trace (the lazy
#: ``ojax`` attributes import it on first use).
with jax.ensure_compile_time_eval():
    SWIM_BODY_DEFAULTS = body_coefficients()
#: Fields that may be 0 (the others must be > 0).
_NONNEG = (
    "arm_mass",
    "surge_drag",
    "sway_drag",
    "yaw_drag",
    "added_mass_surge",
    "added_mass_sway",
    "added_inertia_yaw",
)


def _field(name):
    def make():
        dt = default_float()
        return dt.type(SWIM_BODY_DEFAULTS[name])

    return dataclasses.field(default_factory=make)


@dataclasses.dataclass(frozen=True)
class SwimBody:
    """Body coefficients of the self-propelled swimming model (SI; MODEL.md).

    Attributes:
        mass: the whole robot's mass M (kg), arms included; default 0.1.
        arm_mass: mass of each arm (kg), spread over its seven MJCF geoms (towers, links,
            plate) as point masses that move with the stroke; default 15 % of ``mass``.
            0 gives massless arms.
        yaw_inertia: yaw inertia (kg m^2) of the rest, ``mass - 2 arm_mass``, about the
            torso centre (where that mass sits); default a solid cylinder of the hull.
        surge_drag: drag area C_x A_x (m^2): X = -1/2 rho surge_drag |u| u.
        sway_drag: drag area C_y A_y (m^2): Y = -1/2 rho sway_drag |v| v.
        yaw_drag: C A l^3 of the yaw damping (m^5): N = -1/2 rho yaw_drag |r| r.
        added_mass_surge, added_mass_sway: added masses along x and y (kg).
        added_inertia_yaw: added yaw inertia (kg m^2).

    The drag terms act at the torso centre, the body frame's origin.
    """

    mass: Array = _field("mass")
    arm_mass: Array = _field("arm_mass")
    yaw_inertia: Array = _field("yaw_inertia")
    surge_drag: Array = _field("surge_drag")
    sway_drag: Array = _field("sway_drag")
    yaw_drag: Array = _field("yaw_drag")
    added_mass_surge: Array = _field("added_mass_surge")
    added_mass_sway: Array = _field("added_mass_sway")
    added_inertia_yaw: Array = _field("added_inertia_yaw")

    @classmethod
    def create(cls, dtype=None, **fields) -> SwimBody:
        """A body whose leaves are ``dtype`` arrays built from exact values.

        Unset fields take :data:`SWIM_BODY_DEFAULTS`; ``dtype`` defaults to JAX's default
        float dtype. Does not validate: call :meth:`validate`.
        """
        unknown = set(fields) - set(SWIM_BODY_DEFAULTS)
        if unknown:
            raise ValueError(
                f"unknown field(s) {sorted(unknown)}; valid: {sorted(SWIM_BODY_DEFAULTS)}"
            )
        dtype = default_float() if dtype is None else dtype
        return cls(
            **{k: jnp.asarray(fields.get(k, v), dtype) for k, v in SWIM_BODY_DEFAULTS.items()}
        )

    def astype(self, dtype) -> SwimBody:
        """The same body with every leaf cast to ``dtype``."""
        return jax.tree_util.tree_map(lambda x: jnp.asarray(x, dtype), self)

    def replace(self, **changes) -> SwimBody:
        """A copy with some fields changed (``dataclasses.replace``)."""
        return dataclasses.replace(self, **changes)

    def validate(self) -> SwimBody:
        """Check the coefficients outside ``jit``; return ``self`` or raise ``ValueError``.

        Works on a single body or a batch. Every field must be finite; ``mass`` and
        ``yaw_inertia`` > 0; drags, added masses and ``arm_mass`` >= 0; the arms lighter
        than the whole, ``2 arm_mass < mass``. The message names the field and its range.
        """
        vals = field_values(self)
        for name, v in vals.items():
            if name in _NONNEG and np.any(v < 0):
                raise ValueError(f"{name} must be >= 0 (valid range [0, inf)), got {v}")
            if name not in _NONNEG and np.any(v <= 0):
                raise ValueError(f"{name} must be > 0 (valid range (0, inf)), got {v}")
        if np.any(2.0 * vals["arm_mass"] >= vals["mass"]):
            raise ValueError(
                f"arm_mass must lie in [0, mass / 2) (two arms lighter than the robot), got "
                f"arm_mass = {vals['arm_mass']}, mass = {vals['mass']}"
            )
        return self


jax.tree_util.register_dataclass(
    SwimBody, data_fields=[f.name for f in dataclasses.fields(SwimBody)], meta_fields=[]
)


def body_drag(velocity: Array, body: SwimBody, rho: Array) -> Array:
    """Quadratic body drag (X, Y, N) in the body frame: (..., 3) from (..., 3) (u, v, r).

    X = -1/2 rho surge_drag |u| u, Y = -1/2 rho sway_drag |v| v, N = -1/2 rho yaw_drag |r| r
    (N, N, N m), at the torso centre.

    Arguments:
        velocity: (..., 3) surge u (m/s), sway v (m/s), yaw rate r (rad/s).
        body: :class:`SwimBody`.
        rho: fluid density (kg/m^3).

    Returns:
        (..., 3) force X, Y (N) and moment N (N m) of the water on the body.
    """
    c = jnp.stack(
        jnp.broadcast_arrays(body.surge_drag, body.sway_drag, body.yaw_drag), axis=-1
    ).astype(jnp.result_type(velocity))
    return -0.5 * rho * c * jnp.abs(velocity) * velocity


__all__ = [
    "BODY_ARC_LENGTH",
    "C_CROSS",
    "G",
    "ROBOT_MASS",
    "SWIM_BODY_DEFAULTS",
    "SwimBody",
    "body_coefficients",
    "body_drag",
    "spheroid_added_mass",
]
