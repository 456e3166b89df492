"""One MJX model for a batch of designs: a template of fixed topology, per-design fields.

The MJCF of :func:`ojax.robot_mjcf` (mode ``"full"``) has the same bodies, joints, geoms,
pairs and equalities for every design of one polygon side count ``n``: only numbers change.
:func:`model_template` compiles that topology once (C MuJoCo, then ``mjx.put_model``);
:func:`design_fields` computes, in JAX, the fields that a design changes, exactly as the
MuJoCo compiler derives them from the MJCF (:data:`BATCHED_FIELDS`); and
:func:`batched_model` puts them into the template with ``jax.vmap``: one ``mjx.Model``
whose per-design fields carry a leading batch axis (vmap it with :func:`model_axes`).

Per design (``ArmDesign`` and ``CrawlDesign``): body positions and orientations (the
tower heights of Eq. 18, the links, theta_int, the arm mounts, the body segments, the legs
and feet), geom sizes, positions and orientations (capsule ``fromto`` -> midpoint,
``z -> from - to`` rotation and half-length; the paddle box), their bounding radii and
boxes, the joint ranges (hinges and slides), the slide coupling of Eq. 18 (the quartic fit
of :func:`ojax.slide_coupling` in ``eq_data``), the actuators' control ranges, the feet's
sole friction (geoms and floor pairs) and the free joint's initial height (``qpos0``).
Static: the topology, the pair margins (the template's ``margin``), and the inertial and
derived dynamics fields (:data:`TEMPLATE_FIELDS`: masses, inertias, ``*_invweight0``,
``dof_M0``, ``actuator_acc0``, ``stat``): the batched model serves kinematics and
collision (contact checks), not dynamics. The contact distances of one design on it are
in :mod:`ojax.mjx.batched_check`; :func:`ojax.check_contacts` and
:func:`ojax.contact_node_mask` take a batch of designs through them.
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ojax.arm.kresling import tower_height
from ojax.design import ArmDesign, CrawlDesign, default_float
from ojax.mjx.mjcf import (
    ARM_JOINT_HEIGHT,
    BODY_RADIUS,
    CATEGORIES,
    FOOT_HALF_WIDTH,
    LEG_RADIUS,
    LINK_RADIUS,
    PLATE_THICKNESS,
    robot_mjcf,
)

#: Default margin (m) up to which contact gaps are reported exactly.
DEFAULT_MARGIN = 0.02

#: The ``mjx.Model`` fields that :func:`design_fields` computes per design.
BATCHED_FIELDS = (
    "body_pos",
    "body_quat",
    "geom_pos",
    "geom_quat",
    "geom_size",
    "geom_rbound",
    "geom_aabb",
    "geom_friction",
    "pair_friction",
    "jnt_range",
    "eq_data",
    "actuator_ctrlrange",
    "qpos0",
    "qpos_spring",
)
#: Fields that the MuJoCo compiler derives from a design but the batched model keeps at the
#: template's values (inertial and dynamics quantities; not read by kinematics or collision).
TEMPLATE_FIELDS = (
    "body_ipos",
    "body_iquat",
    "body_mass",
    "body_subtreemass",
    "body_inertia",
    "body_invweight0",
    "dof_invweight0",
    "dof_M0",
    "actuator_acc0",
    "light_poscom0",
    "stat",
    "_impl.geom_rbound_hfield",
)
#: Points of the least-squares fit of the slide coupling (as :func:`ojax.slide_coupling`).
_FIT_POINTS = 201
#: Slide range beyond Eq. 18's end values (m), as the MJCF writes it.
_SLIDE_PAD = 1e-3


def category_of(m, g1: int, g2: int) -> int:
    """Contact category (index into :data:`CATEGORIES`) of geoms g1, g2 of a full-mode
    MuJoCo model, -1 for a pair without an arm geom."""
    n1, n2 = m.geom(g1).name, m.geom(g2).name
    arm1, arm2 = n1[-2:] in ("_L", "_R"), n2[-2:] in ("_L", "_R")
    if arm1 and arm2:
        return CATEGORIES.index("arm_arm")
    if not (arm1 or arm2):
        return -1
    other = n2 if arm1 else n1
    if other == "floor":
        return CATEGORIES.index("arm_ground")
    if other in ("torso", "seg_f", "seg_r"):
        return CATEGORIES.index("arm_body")
    return CATEGORIES.index("arm_leg")


class ModelTemplate(NamedTuple):
    """The static part of the batched model (:func:`model_template`).

    Attributes:
        model: the template's ``mujoco.MjModel`` (default designs, mode ``"full"``).
        mx: its ``mjx.Model``.
        n: polygon sides of the towers (static topology).
        margin: contact margin of every pair (m).
        category: (ngeom, ngeom) int32 contact category of a geom pair, -1 = no arm pair.
        hinge_adr: (2, 3) qpos addresses of q0..q2 of the left, right arm.
        slide_adr: (2, 3) qpos addresses of s0..s2.
        ids: name -> index maps of the bodies, geoms, joints, pairs, equalities and
            actuators (a dict of dicts).
    """

    model: object
    mx: object
    n: int
    margin: float
    category: np.ndarray
    hinge_adr: np.ndarray
    slide_adr: np.ndarray
    ids: dict


@functools.lru_cache(maxsize=16)
def _template(n: int, margin: float, dtype: str) -> ModelTemplate:
    import mujoco
    from mujoco import mjx

    del dtype  # a key only: put_model follows JAX's default float dtype
    m = mujoco.MjModel.from_xml_string(robot_mjcf(ArmDesign(n=n), mode="full", margin=margin))
    mx = mjx.put_model(m)
    cat = np.full((m.ngeom, m.ngeom), -1, dtype=np.int32)
    for g1, g2 in zip(m.pair_geom1, m.pair_geom2, strict=True):
        cat[g1, g2] = cat[g2, g1] = category_of(m, int(g1), int(g2))
    hinge = np.array([[m.jnt_qposadr[m.joint(f"q{i}_{s}").id] for i in range(3)] for s in "LR"])
    slide = np.array([[m.jnt_qposadr[m.joint(f"s{i}_{s}").id] for i in range(3)] for s in "LR"])
    objs = dict(body=(m.nbody, m.body), geom=(m.ngeom, m.geom), joint=(m.njnt, m.joint),
                equality=(m.neq, m.eq), actuator=(m.nu, m.actuator))  # fmt: skip
    ids = {k: {get(i).name: i for i in range(num)} for k, (num, get) in objs.items()}
    pairs = {}
    for k in range(m.npair):
        names = {m.geom(int(m.pair_geom1[k])).name, m.geom(int(m.pair_geom2[k])).name}
        pairs[frozenset(names)] = k
    ids["pair"] = pairs
    return ModelTemplate(m, mx, n, margin, cat, hinge, slide, ids)


def model_template(n: int = 4, margin: float = DEFAULT_MARGIN) -> ModelTemplate:
    """The template of the batched model for towers of ``n`` sides (cached per n, margin).

    Arguments:
        n: polygon sides (the static topology of :class:`~ojax.ArmDesign`), >= 3.
        margin: contact margin of every pair (m), > 0: gaps up to it are exact.

    Returns:
        :class:`ModelTemplate`; its arrays follow JAX's default float dtype at the call.

    Example:
        >>> from ojax.mjx.batched import model_template
        >>> t = model_template(4)
        >>> t.model.ngeom, t.mx.geom_size.shape
        (22, (22, 3))
    """
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 3:
        raise ValueError(f"n (polygon sides) must be an integer >= 3, got {n!r}")
    if not margin > 0:
        raise ValueError(f"margin must be > 0 (valid range (0, inf)) m, got {margin}")
    return _template(int(n), float(margin), str(default_float()))


# ------------------------------------------------------------------ rotations (JAX)
def _rz(t):
    c, s = jnp.cos(t), jnp.sin(t)
    z, o = jnp.zeros_like(t), jnp.ones_like(t)
    return jnp.stack([jnp.stack([c, -s, z]), jnp.stack([s, c, z]), jnp.stack([z, z, o])])


def mat2quat(R):
    """MuJoCo's ``mju_mat2Quat`` in JAX: (3, 3) rotation -> (4,) unit quaternion (w x y z).

    The same branches (largest of w, x, y, z) and so the same sign as the C function, which
    writes the MJCF's body orientations.
    """
    m = R.reshape(9)
    tr = m[0] + m[4] + m[8]

    def safe_sqrt(x):
        return jnp.sqrt(jnp.maximum(x, 1e-30))

    w0 = 0.5 * safe_sqrt(1 + tr)
    q_w = jnp.stack([w0, 0.25 * (m[7] - m[5]) / w0, 0.25 * (m[2] - m[6]) / w0,
                     0.25 * (m[3] - m[1]) / w0])  # fmt: skip
    x1 = 0.5 * safe_sqrt(1 + m[0] - m[4] - m[8])
    q_x = jnp.stack([0.25 * (m[7] - m[5]) / x1, x1, 0.25 * (m[1] + m[3]) / x1,
                     0.25 * (m[2] + m[6]) / x1])  # fmt: skip
    y2 = 0.5 * safe_sqrt(1 - m[0] + m[4] - m[8])
    q_y = jnp.stack([0.25 * (m[2] - m[6]) / y2, 0.25 * (m[1] + m[3]) / y2, y2,
                     0.25 * (m[5] + m[7]) / y2])  # fmt: skip
    z3 = 0.5 * safe_sqrt(1 - m[0] - m[4] + m[8])
    q_z = jnp.stack([0.25 * (m[3] - m[1]) / z3, 0.25 * (m[2] + m[6]) / z3,
                     0.25 * (m[5] + m[7]) / z3, z3])  # fmt: skip
    q = jnp.where(
        tr > 0,
        q_w,
        jnp.where((m[0] > m[4]) & (m[0] > m[8]), q_x, jnp.where(m[4] > m[8], q_y, q_z)),
    )
    return q / jnp.linalg.norm(q)


def fromto_frame(p0, p1):
    """Geom frame of a capsule ``fromto="p0 p1"`` as the MuJoCo compiler sets it.

    Returns:
        ``(pos, quat, half_length)``: the midpoint, the rotation taking z to ``p0 - p1``
        (``mjuu_z2quat``; about x by pi where that vector points along -z) and half the
        distance (m).
    """
    v = p0 - p1
    cross = jnp.stack([-v[1], v[0], jnp.zeros_like(v[0])])  # z x v
    s = jnp.sqrt(cross[0] ** 2 + cross[1] ** 2)
    ok = s >= 1e-10
    axis = jnp.where(ok, cross / jnp.where(ok, s, 1.0), jnp.array([1.0, 0.0, 0.0], v.dtype))
    ang = jnp.arctan2(s, v[2])
    quat = jnp.concatenate([jnp.cos(0.5 * ang)[None], axis * jnp.sin(0.5 * ang)])
    return 0.5 * (p0 + p1), quat, 0.5 * jnp.linalg.norm(v)


# ------------------------------------------------------------------ per-design fields
def _polycoef(q_lo, q_hi, arm: ArmDesign, th0):
    """(5,) quartic least-squares fit of Eq. 18's slide over [q_lo, q_hi] (slide_coupling)."""
    t = jnp.linspace(0.0, 1.0, _FIT_POINTS, dtype=th0.dtype)
    q = q_lo + (q_hi - q_lo) * t
    s = tower_height(th0 + q, arm) - tower_height(th0, arm)
    V = jnp.stack([q, q**2, q**3, q**4], axis=1)
    Q, R = jnp.linalg.qr(V)
    c = jax.scipy.linalg.solve_triangular(R, Q.T @ s)
    return jnp.concatenate([jnp.zeros(1, th0.dtype), c])


def design_fields(template: ModelTemplate, arm: ArmDesign, crawl: CrawlDesign | None = None):
    """The per-design fields (:data:`BATCHED_FIELDS`) of one design, in JAX.

    Traceable (``jit``, ``vmap``); equal, up to the MJCF's 9 printed digits, to the fields
    of ``mujoco.MjModel.from_xml_string(robot_mjcf(arm, crawl, mode="full"))``.

    Arguments:
        template: :func:`model_template` of ``arm.n`` sides.
        arm: :class:`~ojax.ArmDesign` with scalar leaves (one design).
        crawl: :class:`~ojax.CrawlDesign` with scalar leaves; default ``CrawlDesign()``.

    Returns:
        dict ``{field: array}`` with the template's shapes and dtype.

    Example:
        >>> import ojax
        >>> from ojax.mjx.batched import design_fields, model_template
        >>> f = design_fields(model_template(4), ojax.ArmDesign())
        >>> f["geom_size"].shape
        (22, 3)
    """
    mx, ids = template.mx, template.ids
    if arm.n != template.n:
        raise ValueError(f"arm.n = {arm.n} but the template has n = {template.n} sides")
    crawl = CrawlDesign() if crawl is None else crawl
    dt = mx.body_pos.dtype
    arm, crawl = arm.astype(dt), crawl.astype(dt)
    zero, one = jnp.zeros((), dt), jnp.ones((), dt)

    def v3(x, y, z):
        return jnp.stack(jnp.broadcast_arrays(*(jnp.asarray(t, dt) for t in (x, y, z))))

    a, L_s, L_p, th0 = arm.a, arm.L_s, arm.L_p, arm.theta_int
    H = tower_height(th0, arm)  # initial height of every tower (Eq. 18)
    rt = 0.5 * a  # tower capsule radius
    side = jnp.sqrt(arm.plate_area)
    seg = crawl.L / 3.0
    z0 = crawl.h_f + crawl.H_f + 2.0 * crawl.r_f

    body_pos, body_quat = {}, {}
    geoms = {}  # name -> (pos, quat, size)

    def capsule(name, p0, p1, radius):
        pos, quat, half = fromto_frame(p0, p1)
        geoms[name] = (pos, quat, v3(radius, half, zero))

    # body: torso, end segments, legs and feet
    body_pos["torso"] = v3(0, 0, z0 + 1e-4)
    capsule("torso", v3(-0.5 * seg, 0, 0), v3(0.5 * seg, 0, 0), BODY_RADIUS)
    for s, sgn in (("f", 1.0), ("r", -1.0)):
        h, Hf, b, r = (getattr(crawl, f"{k}_{s}") for k in ("h", "H", "b", "r"))
        x_c, z_c = -sgn * (b - r), -(h + Hf + r)
        body_pos[f"seg_{s}"] = v3(sgn * 0.5 * seg, 0, 0)
        body_pos[f"tip_{s}"] = v3(sgn * seg, 0, 0)
        body_pos[f"foot_{s}"] = v3(x_c, 0, z_c)
        capsule(f"seg_{s}", v3(0, 0, 0), v3(sgn * seg, 0, 0), BODY_RADIUS)
        capsule(f"leg_{s}", v3(0, 0, 0), v3(x_c, 0, z_c), LEG_RADIUS)
        w = FOOT_HALF_WIDTH
        capsule(f"foot_{s}", v3(0, -w, 0), v3(0, w, 0), r)
    # arms (mjcf._Arm, mode "full"): the left one mirrored through the x-z plane
    y_base = BODY_RADIUS + 0.5 * a
    for s, my in (("L", -1.0), ("R", 1.0)):
        mir = s == "L"

        def p(x, y, z, my=my):
            return v3(x, my * y, z)

        def rzq(t, mir=mir):  # quat of the (mirrored) local rotation Rz(t)
            return mat2quat(_rz(-t if mir else t))

        body_pos[f"arm_base_{s}"] = v3(
            0, y_base if mir else -y_base, ARM_JOINT_HEIGHT - BODY_RADIUS
        )
        body_quat[f"tower0_{s}"] = rzq(th0)
        body_pos[f"base1_{s}"] = p(0, 0, H + L_s)
        body_pos[f"twist1_{s}"] = p(0.5 * a, 0, H)
        body_quat[f"twist1_{s}"] = rzq(th0 + 0.5 * math.pi)
        body_pos[f"base2_{s}"] = p(0, 0, L_s - 0.5 * a)
        body_quat[f"tower2_{s}"] = rzq(th0)
        body_pos[f"paddle_{s}"] = p(0, 0, H + L_p)  # its orientation (Table 2) is static
        capsule(f"t0_{s}", p(0, 0, 0.5 * rt), p(0, 0, H - 0.5 * rt), rt)
        capsule(f"l0_{s}", p(0, 0, H), p(0, 0, H + L_s), LINK_RADIUS)
        capsule(f"t1_{s}", p(0.5 * a, 0, 0.5 * rt), p(0.5 * a, 0, H - 0.5 * rt), rt)
        capsule(f"l1_{s}", p(0, 0, 0), p(0, 0, L_s - 0.5 * a), LINK_RADIUS)
        capsule(f"t2_{s}", p(0, 0, 0.5 * rt), p(0, 0, H - 0.5 * rt), rt)
        capsule(f"l2_{s}", p(0, 0, H), p(0, 0, H + L_p), LINK_RADIUS)
        geoms[f"plate_{s}"] = (v3(0, 0, 0), jnp.array([1.0, 0, 0, 0], dt),
                               v3(0.5 * PLATE_THICKNESS, 0.5 * side, 0.5 * side))  # fmt: skip

    def put(base, rows: dict, kind: str):
        idx = np.array([ids[kind][k] for k in rows])
        return jnp.asarray(base).at[idx].set(jnp.stack(list(rows.values())))

    out = {
        "body_pos": put(mx.body_pos, body_pos, "body"),
        "body_quat": put(mx.body_quat, body_quat, "body"),
        "geom_pos": put(mx.geom_pos, {k: g[0] for k, g in geoms.items()}, "geom"),
        "geom_quat": put(mx.geom_quat, {k: g[1] for k, g in geoms.items()}, "geom"),
        "geom_size": put(mx.geom_size, {k: g[2] for k, g in geoms.items()}, "geom"),
    }
    # bounding sphere and box (geom frame: centre, half sizes) of capsules and boxes
    rb, aabb = {}, {}
    for k, (_, _, size) in geoms.items():
        if k.startswith("plate"):
            rb[k] = jnp.linalg.norm(size)
            aabb[k] = jnp.concatenate([jnp.zeros(3, dt), size])
        else:
            rb[k] = size[0] + size[1]
            aabb[k] = jnp.concatenate([jnp.zeros(3, dt), v3(size[0], size[0], size[0] + size[1])])
    out["geom_rbound"] = put(mx.geom_rbound, rb, "geom")
    out["geom_aabb"] = put(mx.geom_aabb, aabb, "geom")
    # the feet's sole friction: their geoms and their floor pairs (mjcf._leg, pair())
    fr_geom = {}
    pair_fr = jnp.asarray(mx.pair_friction)
    for s in ("f", "r"):
        mu = getattr(crawl, f"mu_sole_{s}")
        fr_geom[f"foot_{s}"] = v3(mu, 0.005, 0.0001)
        k = template.ids["pair"][frozenset(("floor", f"foot_{s}"))]
        pair_fr = pair_fr.at[k].set(jnp.stack([mu, mu, 0.005 * one, 1e-4 * one, 1e-4 * one]))
    out["geom_friction"] = put(mx.geom_friction, fr_geom, "geom")
    out["pair_friction"] = pair_fr
    # joint ranges, the slide couplings (Eq. 18's quartic) and the actuators' ranges
    q_lo, q_hi = arm.q_min, arm.q_max
    rng, ctrl = {}, {}
    eq_data = jnp.asarray(mx.eq_data)
    for s in ("L", "R"):
        for i in range(3):
            rng[f"q{i}_{s}"] = jnp.stack([q_lo[i], q_hi[i]])
            ends = tower_height(th0 + jnp.stack([q_lo[i], q_hi[i]]), arm) - H
            rng[f"s{i}_{s}"] = jnp.stack([jnp.min(ends) - _SLIDE_PAD, jnp.max(ends) + _SLIDE_PAD])
            e = ids["equality"][f"couple{i}_{s}"]
            eq_data = eq_data.at[e, :5].set(_polycoef(q_lo[i], q_hi[i], arm, th0))
            ctrl[f"act_q{i}_{s}"] = jnp.stack([q_lo[i], q_hi[i]])
    out["jnt_range"] = put(mx.jnt_range, rng, "joint")
    out["eq_data"] = eq_data
    out["actuator_ctrlrange"] = put(mx.actuator_ctrlrange, ctrl, "actuator")
    # the free joint starts at the torso body's position
    qpos0 = jnp.asarray(mx.qpos0).at[2].set(z0 + 1e-4)
    out["qpos0"] = qpos0
    out["qpos_spring"] = jnp.asarray(mx.qpos_spring).at[2].set(z0 + 1e-4)
    return {k: jnp.asarray(v, dt) for k, v in out.items()}


def _leading(tree) -> int | None:
    sizes = {np.ndim(x) for x in jax.tree_util.tree_leaves(tree)}
    return None if not sizes else max(sizes)


def batched_model(template: ModelTemplate, arms: ArmDesign, crawl: CrawlDesign | None = None):
    """One ``mjx.Model`` for B designs: the template with batched :data:`BATCHED_FIELDS`.

    Arguments:
        template: :func:`model_template` of ``arms.n`` sides.
        arms: :class:`~ojax.ArmDesign` whose leaves have a leading batch axis B.
        crawl: :class:`~ojax.CrawlDesign`, scalar leaves (shared by all designs) or with
            the same leading axis B; default ``CrawlDesign()``.

    Returns:
        ``mjx.Model`` whose :data:`BATCHED_FIELDS` have shape (B, ...) and every other
        field is the template's; vmap over it with ``in_axes=model_axes(template)``.

    Example:
        >>> import jax, numpy as np, ojax
        >>> from ojax.mjx.batched import batched_model, model_template
        >>> arms = jax.tree_util.tree_map(lambda x: np.stack([x, x]), ojax.ArmDesign())
        >>> batched_model(model_template(4), arms).geom_size.shape
        (2, 22, 3)
    """
    crawl = CrawlDesign() if crawl is None else crawl
    crawl_axis = 0 if _leading(crawl) else None
    fields = _fields_fn(template, crawl_axis)(arms, crawl)
    return template.mx.replace(**fields)


_FIELDS_FNS: dict = {}


def _fields_fn(template: ModelTemplate, crawl_axis):
    """jit(vmap(design_fields)) of a template (cached while the template lives)."""
    key = (id(template), crawl_axis)
    hit = _FIELDS_FNS.get(key)
    if hit is None or hit[0] is not template:
        fn = jax.jit(jax.vmap(lambda a, c: design_fields(template, a, c), in_axes=(0, crawl_axis)))
        hit = _FIELDS_FNS[key] = (template, fn)
    return hit[1]


def model_axes(template: ModelTemplate):
    """``in_axes`` of a :func:`batched_model` for ``jax.vmap``: 0 on the batched fields."""
    axes = jax.tree_util.tree_map(lambda _: None, template.mx)
    return axes.replace(**{k: 0 for k in BATCHED_FIELDS})
