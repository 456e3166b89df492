"""Design and environment types: frozen dataclasses registered as JAX pytrees.

Continuous parameters are array leaves, so ``jax.vmap`` over a batch of designs and
``jax.grad`` with respect to a design just work; only topology (polygon sides ``n``) is
static metadata. All quantities are SI (m, rad, m^2, kg/m^3, m/s).

Construction never validates (JAX rebuilds these objects from tracers inside
transformations); call :meth:`ArmDesign.validate` at the API boundary, outside ``jit``.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

Array = Any  # a jax.Array, numpy array or Python scalar

#: The paper's "a 95 deg angle" (a = b = 15 mm, theta_int ~ 7 deg); what it measures is
#: set by the ``reading`` of :func:`derive_theta_int`.
PANEL_ANGLE = math.radians(95.0)
#: Readings of the 95 deg angle accepted by :func:`derive_theta_int` (MODEL.md, "Eq. 18 and
#: the initial twist"): ``"base_plane"``, the angle between the panel side b and the base
#: plane (the default); ``"panel"``, the panel angle between a and b of a rigid panel.
READINGS = ("base_plane", "panel")


def derive_theta_int(
    a: float, b: float, n: int, panel_angle: float = PANEL_ANGLE, *, reading: str = "base_plane"
) -> float:
    """Initial twist of a Kresling tower from its fabricated panel geometry.

    Both readings place the n-gon's vertices at R = a / (2 sin(pi/n)) and the panel side b
    from a bottom vertex to the top vertex twisted by theta at the same radius, so that Eq. 18
    holds: ``H^2 = b^2 - 2 R^2 (1 - cos theta)``, with theta = 0 where b is vertical.

    * ``reading="base_plane"`` (default): ``panel_angle`` is the angle between b and the
      base plane, so b leans ``panel_angle - 90 deg`` past the vertical and its horizontal
      projection ``b |cos(panel_angle)|`` is the chord ``2 R sin(theta/2)``, exactly the
      term that Eq. 18 subtracts: ``theta = 2 arcsin(b |cos(panel_angle)| / (2 R))``.
      With a = b = 15 mm and n = 4: 7.07 deg, the paper's "theta_int ~ 7 deg".
    * ``reading="panel"``: ``panel_angle`` is the angle between a and b in the (rigid)
      panel triangle, at their common bottom vertex, a being the base edge that points
      against the twist. From the vertex coordinates, ``a b cos(panel_angle) =
      a^2 / 2 - a^2 sin(theta + pi/n) / (2 sin(pi/n))``, i.e.
      ``sin(theta + pi/n) = sin(pi/n) (1 - 2 (b/a) cos(panel_angle)) =: s``. For
      ``s < 1`` there are two roots, ``arcsin(s) - pi/n`` and ``pi - arcsin(s) - pi/n``:
      the two stable states of the bistable tower with that panel. The smaller one, the
      extended state that the joint range twists on from, is returned; the larger (78.9 deg
      for a = b and n = 4, beyond the flat fold 2 pi / n for n >= 5) is the folded state.

    Arguments:
        a: polygon side (m), > 0.
        b: panel side (m), > 0.
        n: polygon sides, an integer >= 3.
        panel_angle: the angle that ``reading`` names (rad).
        reading: one of :data:`READINGS`.

    Returns:
        theta_int (rad).

    Raises:
        ValueError: naming the argument: ``reading`` not in :data:`READINGS`; ``a``, ``b``
            or ``n`` out of range; ``n`` when the panel reading has no root (``s > 1``:
            n = 3 for a = b and 95 deg) or its root has no real height (Eq. 18); ``b``
            when the base-plane chord exceeds the diameter 2R.
    """
    if reading not in READINGS:
        raise ValueError(f"reading must be one of {READINGS}, got {reading!r}")
    if not isinstance(n, int | np.integer) or n < 3:
        raise ValueError(f"n (polygon sides) must be an integer >= 3, got {n!r}")
    if not (a > 0 and b > 0):
        raise ValueError(f"a and b must be > 0 (valid range (0, inf)) m, got a = {a}, b = {b}")
    R = a / (2.0 * math.sin(math.pi / n))
    if reading == "base_plane":
        x = b * abs(math.cos(panel_angle)) / (2.0 * R)
        if x > 1.0:
            raise ValueError(
                f"b (panel side): b |cos(panel_angle)| = {2 * R * x:.6g} m must be <= 2 R = "
                f"{2 * R:.6g} m "
                f"(the polygon's diameter for a = {a}, n = {n})"
            )
        return 2.0 * math.asin(x)
    s = math.sin(math.pi / n) * (1.0 - 2.0 * (b / a) * math.cos(panel_angle))
    if abs(s) > 1.0:
        raise ValueError(
            f"n = {n}: no twist gives a panel angle of {math.degrees(panel_angle):.6g} deg "
            f"between a and b (reading='panel' needs |sin(pi/n) (1 - 2 (b/a) "
            f"cos(panel_angle))| <= 1, got {s:.6g}; with a = b and 95 deg, n >= 4)"
        )
    theta = math.asin(s) - math.pi / n
    if b * b - 4.0 * R * R * math.sin(0.5 * theta) ** 2 <= 0.0:
        raise ValueError(
            f"n = {n}: the panel-angle root theta = {theta:.6g} rad has no real height (Eq. 18)"
        )
    return theta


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
#: Default joint range (rad) wherever the towers allow it (every n <= 4).
_Q_SPAN_DEFAULT = 1.2


def flat_fold_twist(a: float, b: float, n: int) -> float:
    """Twist at which Eq. 18's height reaches 0: 2 arcsin(b / (2R)), pi if b >= 2R.

    For a = b it is one polygon sector, 2 pi / n (90 deg for n = 4, 72 deg for n = 5).

    Arguments:
        a: polygon side (m), > 0.
        b: panel side (m), > 0.
        n: polygon sides, >= 3.

    Returns:
        the flat-fold twist (rad); Eq. 18 has H > 0 for |theta| below it.
    """
    R = a / (2.0 * math.sin(math.pi / n))
    return 2.0 * math.asin(min(1.0, b / (2.0 * R)))


def _q_span(n: int) -> float:
    """Default joint span (rad) of the default towers (a = b = 15 mm) with n sides.

    1.2 rad, capped at the share of the twist travel from theta_int to the flat fold that
    1.2 rad is for n = 4 (82.9 %), so every n has a feasible default range.
    """

    def travel(m):
        return flat_fold_twist(_A_DEFAULT, _A_DEFAULT, m) - derive_theta_int(
            _A_DEFAULT, _A_DEFAULT, m
        )

    return min(_Q_SPAN_DEFAULT, _Q_SPAN_DEFAULT * travel(n) / travel(_N_DEFAULT))


@functools.lru_cache(maxsize=64)
def _arm_defaults(n: int) -> tuple:
    span = _q_span(n)
    return tuple(
        dict(
            a=_A_DEFAULT,
            b=_A_DEFAULT,
            L_s=0.016,
            L_p=0.020,
            theta_int=derive_theta_int(_A_DEFAULT, _A_DEFAULT, n),
            q_min=(0.0, 0.0, 0.0),
            q_max=(span, span, span),
            plate_area=9.0e-4,
        ).items()
    )


def arm_defaults(n: int = _N_DEFAULT) -> dict:
    """Exact default values (SI) of the continuous ArmDesign fields for ``n`` polygon sides.

    Only ``theta_int`` and ``q_max`` depend on n: ``theta_int =
    derive_theta_int(15 mm, 15 mm, n)`` (the base-plane reading) and ``q_max`` = 1.2 rad
    per joint, capped for n >= 5 at 82.9 % of the twist travel ``flat_fold_twist -
    theta_int`` (the share 1.2 rad has for n = 4), so the default range is feasible for
    every n. An ``n`` that is not an integer >= 3 gets the n = 4 values (``validate``
    rejects it).

    Returns:
        a new dict ``{field: value}`` (floats, tuples of 3 for q_min and q_max).
    """
    if not isinstance(n, int | np.integer) or n < 3:
        n = _N_DEFAULT
    return dict(_arm_defaults(int(n)))


#: Exact default values (SI) of the continuous ArmDesign fields for the default n = 4;
#: :func:`arm_defaults` gives them for any n. See MODEL.md.
ARM_DEFAULTS = arm_defaults(_N_DEFAULT)
#: Fields of ArmDesign whose default depends on n (see :func:`arm_defaults`).
_BY_N_FIELDS = ("theta_int", "q_max")


def field_values(obj, skip: tuple[str, ...] = ()) -> dict[str, np.ndarray]:
    """The dataclass fields of a design (``skip`` left out) as float64 arrays, for
    ``validate()``: ValueError naming the field if it is traced or not finite."""
    vals = {}
    for f in dataclasses.fields(obj):
        if f.name in skip:
            continue
        try:
            v = np.asarray(getattr(obj, f.name), dtype=np.float64)
        except TypeError as e:  # tracers
            raise ValueError(
                f"{f.name}: validate() runs outside jit on concrete values ({e})"
            ) from None
        if not np.all(np.isfinite(v)):
            raise ValueError(f"{f.name} must be finite, got {v}")
        vals[f.name] = v
    return vals


class _ByN:
    """Marker default of the fields in ``_BY_N_FIELDS``, replaced at construction."""

    def __repr__(self):
        return "<default for n>"


_BY_N = _ByN()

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
        theta_int: initial tower twist (rad), Eq. 20; default
            ``derive_theta_int(15 mm, 15 mm, n)`` (7.07 deg for n = 4).
        q_min: lower joint limits, shape (3,) (rad), relative to theta_int.
        q_max: upper joint limits, shape (3,) (rad), relative to theta_int; default 1.2 rad
            per joint, less for n >= 5 (:func:`arm_defaults`), so that the default range
            stays short of the flat fold for every n.
        plate_area: paddle plate area (m^2); not given by the paper (MODEL.md).
        n: polygon sides (static topology), an integer >= 3; default 4, an assumption (the
            paper gives none; Eq. 21's a/2 offsets are a square's inradius, MODEL.md).

    The defaults of ``theta_int`` and ``q_max`` follow ``n`` when they are not given
    (``ArmDesign(n=6)`` is a feasible hexagonal arm); ``replace(n=...)`` keeps the values
    it has, which :meth:`validate` then checks.
    """

    a: Array = _field(ARM_DEFAULTS["a"])
    b: Array = _field(ARM_DEFAULTS["b"])
    L_s: Array = _field(ARM_DEFAULTS["L_s"])
    L_p: Array = _field(ARM_DEFAULTS["L_p"])
    theta_int: Array = dataclasses.field(default=_BY_N)
    q_min: Array = _field(ARM_DEFAULTS["q_min"])
    q_max: Array = dataclasses.field(default=_BY_N)
    plate_area: Array = _field(ARM_DEFAULTS["plate_area"])
    n: int = dataclasses.field(default=_N_DEFAULT, metadata=dict(static=True))

    def __post_init__(self):
        defaults = None
        for name in _BY_N_FIELDS:
            if getattr(self, name) is _BY_N:
                defaults = arm_defaults(self.n) if defaults is None else defaults
                object.__setattr__(self, name, _default(defaults[name]))

    @classmethod
    def create(cls, dtype=None, **fields) -> ArmDesign:
        """A design whose leaves are ``dtype`` arrays built from exact values.

        Unset fields take ``arm_defaults(n)`` (:data:`ARM_DEFAULTS` for n = 4). ``dtype`` defaults to JAX's default float
        dtype (as does ``ArmDesign()``); ``create(dtype=jnp.float64)`` has the exact decimal
        defaults in float64 whatever the x64 flag says, unlike
        ``ArmDesign().astype(jnp.float64)`` of a float32 design, which widens the float32
        roundings. Does not validate: call :meth:`validate`.
        """
        defaults = arm_defaults(fields.get("n", _N_DEFAULT))
        return _create(cls, defaults, dtype, fields, static=("n",))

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
        finite gradient), i.e. ``|theta| < flat_fold_twist(a, b, n)``: a range that
        reaches the flat fold names ``q_max`` (or ``q_min``) with its bound and ``n``; a
        ``theta_int`` beyond it names ``b``.
        """
        if not isinstance(self.n, int | np.integer) or self.n < 3:
            raise ValueError(f"n (polygon sides) must be an integer >= 3, got {self.n!r}")
        vals = field_values(self, skip=("n",))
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
        R = vals["a"][..., None] / (2.0 * np.sin(np.pi / self.n))
        b = vals["b"][..., None]
        # the flat-fold twist: Eq. 18's height is positive for |theta| below it
        th_flat = 2.0 * np.arcsin(np.clip(b / (2.0 * R), 0.0, 1.0))
        bad = (np.abs(lo) >= th_flat) | (np.abs(hi) >= th_flat)
        if np.any(bad):
            at_int = np.abs(np.broadcast_to(th, bad.shape)) >= th_flat
            if np.any(at_int):
                raise ValueError(
                    f"b (panel side) too short for theta_int: Eq. 18 needs b > 2 R "
                    f"sin(|theta_int|/2) (n = {self.n}), i.e. |theta_int| < "
                    f"{np.min(th_flat):.4f} rad; got b = {vals['b']}, theta_int = "
                    f"{vals['theta_int']}"
                )
            field = "q_max" if np.any((np.abs(hi) >= th_flat) & bad) else "q_min"
            bound = th_flat - th if field == "q_max" else -th_flat - th
            op = "<" if field == "q_max" else ">"
            lim = np.min(bound) if field == "q_max" else np.max(bound)
            raise ValueError(
                f"{field} (joint range) reaches the flat fold of the n = {self.n} tower: "
                f"Eq. 18 needs |theta_int + q| < 2 arcsin(b / (2 R)) = {np.min(th_flat):.4f} "
                f"rad, i.e. {field} {op} {lim:.4f} rad for this a, b, n and theta_int "
                f"(or a longer b); got {field} = {vals[field]}"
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
        for name, v in field_values(self).items():
            if name in _CRAWL_LENGTHS or name == "mass":
                if np.any(v <= 0):
                    raise ValueError(f"{name} must be > 0 (valid range (0, inf)), got {v}")
            elif np.any(v <= MU_RANGE[0]) or np.any(v > MU_RANGE[1]):
                raise ValueError(
                    f"{name} must lie in ({MU_RANGE[0]}, {MU_RANGE[1]}] (friction coefficient), "
                    f"got {v}"
                )
        return self


jax.tree_util.register_dataclass(
    CrawlDesign,
    data_fields=[f.name for f in dataclasses.fields(CrawlDesign)],
    meta_fields=[],
)
