"""Design and environment types: frozen dataclasses registered as JAX pytrees.

Continuous parameters are array leaves, so ``jax.vmap`` over a batch of designs and
``jax.grad`` with respect to a design just work; only topology (polygon sides ``n``) is
static metadata. All quantities are SI (m, rad, m^2, kg/m^3, m/s).

Construction never validates (JAX rebuilds these objects from tracers inside
transformations); call :meth:`ArmDesign.validate` at the API boundary, outside ``jit``.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

Array = Any  # a jax.Array, numpy array or Python scalar

#: Angle between the Kresling panel side ``b`` and the base polygon plane in the
#: fabricated (flat-folded) state, as given by the paper ("a 95 deg angle").
PANEL_ANGLE = math.radians(95.0)


def derive_theta_int(a: float, b: float, n: int, panel_angle: float = PANEL_ANGLE) -> float:
    """Initial twist of a Kresling tower from its fabricated panel geometry.

    The panel side ``b`` leans ``panel_angle - 90 deg`` past the vertical, so its
    horizontal projection ``b |cos(panel_angle)|`` is the chord ``2 R sin(theta/2)``
    between a bottom vertex and its twisted top vertex, which is exactly the term that
    Eq. 18 subtracts: ``H^2 = b^2 - 2 R^2 (1 - cos theta)``. With ``a = b = 15 mm`` and
    ``n = 4`` this gives 7.07 deg, the paper's "theta_int ~ 7 deg" (see MODEL.md).

    Arguments:
        a: polygon side (m).
        b: panel side (m).
        n: polygon sides.
        panel_angle: angle between ``b`` and the base plane (rad).

    Returns:
        theta_int (rad).
    """
    R = a / (2.0 * math.sin(math.pi / n))
    chord = b * abs(math.cos(panel_angle))
    return 2.0 * math.asin(chord / (2.0 * R))


def default_float():
    """JAX's default float dtype now: float64 when JAX runs in 64-bit mode, else float32."""
    return np.dtype(jax.dtypes.canonicalize_dtype(jnp.float64))


def _default(x):
    """A field default in JAX's default float dtype, read when a design is constructed.

    A hashable NumPy scalar for scalars, an array otherwise. Designs built under
    64-bit mode hold float64 leaves (Eq. 18 to round-off), float32 ones otherwise.
    """
    dt = default_float()
    return dt.type(x) if np.ndim(x) == 0 else np.asarray(x, dtype=dt)


def _field(x):
    return dataclasses.field(default_factory=lambda: _default(x))


_N_DEFAULT = 4
_A_DEFAULT = 0.015

#: Exact default values (SI) of the continuous ArmDesign fields; see MODEL.md.
ARM_DEFAULTS = dict(
    a=_A_DEFAULT,
    b=_A_DEFAULT,
    L_s=0.016,
    L_p=0.020,
    theta_int=derive_theta_int(_A_DEFAULT, _A_DEFAULT, _N_DEFAULT),
    q_min=(0.0, 0.0, 0.0),
    q_max=(1.2, 1.2, 1.2),
    plate_area=9.0e-4,
)
#: Exact default values (SI) of the Fluid fields.
FLUID_DEFAULTS = dict(rho=1000.0, C_d=1.2, V=0.1)


def _create(cls, defaults, dtype, fields, static):
    unknown = set(fields) - set(defaults) - set(static)
    if unknown:
        raise ValueError(f"unknown field(s) {sorted(unknown)}; valid: {sorted(defaults)}")
    dtype = default_float() if dtype is None else dtype
    vals = {k: jnp.asarray(fields.get(k, v), dtype) for k, v in defaults.items()}
    return cls(**vals, **{k: fields[k] for k in static if k in fields})


class _Leaves:
    """``astype`` and ``replace`` for the frozen pytree dataclasses of this module."""

    def astype(self, dtype):
        """The same object with every continuous leaf cast to ``dtype``."""
        return jax.tree_util.tree_map(lambda x: jnp.asarray(x, dtype), self)

    def replace(self, **changes):
        """A copy with some fields changed (``dataclasses.replace``)."""
        return dataclasses.replace(self, **changes)


@dataclasses.dataclass(frozen=True)
class ArmDesign(_Leaves):
    """One swimming arm: three serially connected Kresling towers and a paddle.

    Fields use the paper's notation ("Modeling of Swimming Locomotion").

    Attributes:
        a: polygon side length (m); paper: 15 mm.
        b: panel side length (m); paper: 15 mm.
        L_s: supporting link length (m), Eq. 20; paper: 16 mm.
        L_p: paddle link length (m), Eq. 20; not given by the paper (MODEL.md).
        theta_int: initial tower twist (rad), Eq. 20; derived by :func:`derive_theta_int`.
        q_min: lower joint limits, shape (3,) (rad), relative to theta_int.
        q_max: upper joint limits, shape (3,) (rad), relative to theta_int.
        plate_area: paddle plate area (m^2); not given by the paper (MODEL.md).
        n: polygon sides (static topology); n = 4 reproduces theta_int ~ 7 deg.
    """

    a: Array = _field(ARM_DEFAULTS["a"])
    b: Array = _field(ARM_DEFAULTS["b"])
    L_s: Array = _field(ARM_DEFAULTS["L_s"])
    L_p: Array = _field(ARM_DEFAULTS["L_p"])
    theta_int: Array = _field(ARM_DEFAULTS["theta_int"])
    q_min: Array = _field(ARM_DEFAULTS["q_min"])
    q_max: Array = _field(ARM_DEFAULTS["q_max"])
    plate_area: Array = _field(ARM_DEFAULTS["plate_area"])
    n: int = dataclasses.field(default=_N_DEFAULT, metadata=dict(static=True))

    @classmethod
    def create(cls, dtype=None, **fields) -> ArmDesign:
        """A design whose leaves are ``dtype`` arrays built from exact values.

        Unset fields take :data:`ARM_DEFAULTS`. ``dtype`` defaults to JAX's default float
        dtype (as does ``ArmDesign()``); ``create(dtype=jnp.float64)`` has the exact decimal
        defaults in float64 whatever the x64 flag says, unlike
        ``ArmDesign().astype(jnp.float64)`` of a float32 design, which widens the float32
        roundings. Does not validate: call :meth:`validate`.
        """
        return _create(cls, ARM_DEFAULTS, dtype, fields, static=("n",))

    @property
    def R(self) -> Array:
        """Circumradius of the base polygon, R = a / (2 sin(pi/n)) (m)."""
        return self.a / (2.0 * jnp.sin(jnp.pi / self.n))

    def validate(self) -> ArmDesign:
        """Check feasibility outside ``jit``; return ``self`` or raise ``ValueError``.

        Works on a single design or a batch (leading axes on every leaf). The message
        names the field and its valid range. Eq. 18 needs
        ``b^2 > 2 R^2 (1 - cos theta)`` over the whole twist range
        ``theta_int + [q_min, q_max]`` (strict, so the tower keeps a positive height and a
        finite gradient).
        """
        if not isinstance(self.n, int | np.integer) or self.n < 3:
            raise ValueError(f"n (polygon sides) must be an integer >= 3, got {self.n!r}")
        vals = {}
        for f in dataclasses.fields(self):
            if f.name == "n":
                continue
            try:
                vals[f.name] = np.asarray(getattr(self, f.name), dtype=np.float64)
            except TypeError as e:  # tracers
                raise ValueError(
                    f"{f.name}: validate() runs outside jit on concrete values ({e})"
                ) from None
            if not np.all(np.isfinite(vals[f.name])):
                raise ValueError(f"{f.name} must be finite, got {vals[f.name]}")
        for name in ("a", "b", "L_s", "L_p", "plate_area"):
            if np.any(vals[name] <= 0):
                raise ValueError(f"{name} must be > 0 (valid range (0, inf)), got {vals[name]}")
        for name in ("q_min", "q_max"):
            if vals[name].shape[-1:] != (3,):
                raise ValueError(f"{name} must have shape (..., 3), got {vals[name].shape}")
        if np.any(vals["q_min"] >= vals["q_max"]):
            raise ValueError(
                f"q_min must be < q_max elementwise, got {vals['q_min']} and {vals['q_max']}"
            )
        th = vals["theta_int"][..., None]
        lo, hi = th + vals["q_min"], th + vals["q_max"]
        if np.any(lo <= -np.pi) or np.any(hi >= np.pi):
            raise ValueError("theta_int + q must lie in (-pi, pi) (valid range of a tower twist)")
        # 1 - cos(theta) is maximal at the largest |theta| of the range.
        th_abs = np.maximum(np.abs(lo), np.abs(hi))
        R = vals["a"][..., None] / (2.0 * np.sin(np.pi / self.n))
        b = vals["b"][..., None]
        if np.any(b**2 <= 2 * R**2 * (1 - np.cos(th_abs))):
            # the largest twist the panel side b allows
            th_lim = np.arccos(np.clip(1 - b**2 / (2 * R**2), -1, 1))
            raise ValueError(
                "b (panel side) too short for the joint range: Eq. 18 needs "
                "b > 2 R sin(|theta_int + q|/2), i.e. theta_int + q_max within "
                f"(-{np.min(th_lim):.4f}, {np.min(th_lim):.4f}) rad; got b = {vals['b']}, "
                f"largest |theta| = {np.max(th_abs):.4f} rad"
            )
        return self


@dataclasses.dataclass(frozen=True)
class Fluid(_Leaves):
    """Fluid and stroke constants of the thrust model F = 1/2 C_d rho A V^2.

    Attributes:
        rho: fluid density (kg/m^3); water, 1000.
        C_d: drag coefficient of the paddle; a square flat plate normal to the flow has
            C_d ~ 1.17 (Hoerner), a 2-D plate ~ 2; default 1.2.
        V: constant relative stroke speed (m/s) of the paper's model; default 0.1.
    """

    rho: Array = _field(FLUID_DEFAULTS["rho"])
    C_d: Array = _field(FLUID_DEFAULTS["C_d"])
    V: Array = _field(FLUID_DEFAULTS["V"])

    @classmethod
    def create(cls, dtype=None, **fields) -> Fluid:
        """A fluid whose leaves are ``dtype`` arrays from exact values (see ArmDesign.create)."""
        return _create(cls, FLUID_DEFAULTS, dtype, fields, static=())

    def validate(self) -> Fluid:
        """Raise ``ValueError`` naming the field if a constant is not positive and finite."""
        for f in dataclasses.fields(self):
            v = np.asarray(getattr(self, f.name), dtype=np.float64)
            if not np.all(np.isfinite(v)) or np.any(v <= 0):
                raise ValueError(f"{f.name} must be > 0 and finite (valid range (0, inf)), got {v}")
        return self


jax.tree_util.register_dataclass(
    ArmDesign,
    data_fields=["a", "b", "L_s", "L_p", "theta_int", "q_min", "q_max", "plate_area"],
    meta_fields=["n"],
)
jax.tree_util.register_dataclass(Fluid, data_fields=["rho", "C_d", "V"], meta_fields=[])


# --------------------------------------------------------------------------- crawling
#: Field names of :class:`CrawlDesign` that are lengths (m) and must be > 0.
_CRAWL_LENGTHS = ("h_f", "H_f", "b_f", "r_f", "h_r", "H_r", "b_r", "r_r", "L")
#: Field names of :class:`CrawlDesign` that are friction coefficients.
_CRAWL_MUS = ("mu_toe_f", "mu_sole_f", "mu_toe_r", "mu_sole_r")
#: Valid range of every friction coefficient (dimensionless).
MU_RANGE = (0.0, 2.0)


@dataclasses.dataclass(frozen=True)
class CrawlDesign(_Leaves):
    """The crawling robot: an octagon-origami body of arc length ``L`` on two legs.

    Fields use the paper's notation ("Modeling of Crawling Locomotion", Fig. 4A);
    suffix ``_f`` is the front leg (paper superscript ``f``), ``_r`` the rear leg.
    The paper gives no leg dimensions; the defaults lie inside its envelope (height
    <= 85 mm, length <= 110 mm, Fig. 5) and are listed in MODEL.md.

    Attributes:
        h_f, h_r: leg height ``h`` (m), along the leg axis; default 15 mm.
        H_f, H_r: foot height ``H`` (m), along the leg axis; default 12 mm.
        b_f, b_r: foot half-length ``b`` (m), across the leg axis; default 12 mm.
        r_f, r_r: rolling radius ``r`` of the foot's rounded toe (m); default 5 mm.
        L: arc length of the octagon-origami body (m); default 60 mm.
        mass: robot mass ``m`` (kg); paper: 0.1 kg.
        mu_toe_f, mu_toe_r: friction coefficient of the toe of the front / rear foot
            (the surface that touches the ground while that foot slides forward).
        mu_sole_f, mu_sole_r: friction coefficient of the sole (pelma) of the front /
            rear foot (the surface that touches the ground while that foot anchors).
            Defaults 0.2 (toe) and 0.5 (sole), inside the paper's {0.1, ..., 0.5}.
    """

    h_f: Array = _field(0.015)
    H_f: Array = _field(0.012)
    b_f: Array = _field(0.012)
    r_f: Array = _field(0.005)
    h_r: Array = _field(0.015)
    H_r: Array = _field(0.012)
    b_r: Array = _field(0.012)
    r_r: Array = _field(0.005)
    L: Array = _field(0.060)
    mass: Array = _field(0.1)
    mu_toe_f: Array = _field(0.2)
    mu_sole_f: Array = _field(0.5)
    mu_toe_r: Array = _field(0.2)
    mu_sole_r: Array = _field(0.5)

    def validate(self) -> CrawlDesign:
        """Check the design outside ``jit``; return ``self`` or raise ``ValueError``.

        Works on a single design or a batch (leading axes on every leaf). Lengths and
        the mass must be > 0 and finite, friction coefficients within ``MU_RANGE``
        (exclusive of 0). The envelope (Fig. 5) depends on the actuation range and is
        checked by :func:`ojax.crawl_envelope`, not here.
        """
        for f in dataclasses.fields(self):
            try:
                v = np.asarray(getattr(self, f.name), dtype=np.float64)
            except TypeError as e:  # tracers
                raise ValueError(
                    f"{f.name}: validate() runs outside jit on concrete values ({e})"
                ) from None
            if not np.all(np.isfinite(v)):
                raise ValueError(f"{f.name} must be finite, got {v}")
            if f.name in _CRAWL_LENGTHS or f.name == "mass":
                if np.any(v <= 0):
                    raise ValueError(f"{f.name} must be > 0 (valid range (0, inf)), got {v}")
            elif np.any(v <= MU_RANGE[0]) or np.any(v > MU_RANGE[1]):
                raise ValueError(
                    f"{f.name} must lie in ({MU_RANGE[0]}, {MU_RANGE[1]}] (friction coefficient), "
                    f"got {v}"
                )
        return self


jax.tree_util.register_dataclass(
    CrawlDesign,
    data_fields=[f.name for f in dataclasses.fields(CrawlDesign)],
    meta_fields=[],
)
