"""Batched contact checks of arm configurations with MJX (``mjx.kinematics`` + collision).

Every configuration of a batch (e.g. all waypoints of a planned gait, or all nodes of the
workspace grid) is checked in one ``jit`` + ``vmap`` call. Both arms take the same joint
angles ``q`` (the right arm is the mirror image of the left one), the body stands
straight (``theta = 0``) on the floor. Each contact of the ``<pair>`` list of mode
``"full"`` (:func:`ojax.robot_mjcf`) belongs to one category of
:data:`~ojax.mjx.mjcf.CATEGORIES`: arm-body, arm-arm, arm-leg, arm-ground.

Signed distances: MuJoCo's collision functions return the penetration (< 0) or the gap
(> 0); a gap is exact only up to the pair margin (box pairs report a sentinel beyond it),
so distances are clipped to ``margin``: a reported ``margin`` means "at least margin".
MJX's box-vs-capsule/sphere/box path (GJK/EPA, used for the paddle plate against
anything but the floor) reports penetrations only: a separated plate pair reads
``margin`` even when its gap is smaller (the ``colliding`` flags are exact either way).
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

#: Default margin (m) up to which gaps are reported exactly.
from ojax.arm.joint_space import workspace
from ojax.arm.kresling import tower_height
from ojax.design import ArmDesign, CrawlDesign
from ojax.mjx.mjcf import CATEGORIES, robot_mjcf

DEFAULT_MARGIN = 0.02


class ContactReport(NamedTuple):
    """Result of :func:`check_contacts` for a batch of B configurations.

    Attributes:
        distance: (B, 4) smallest signed distance per category (m), clipped to the
            margin; categories in the order of :data:`CATEGORIES`
            (arm_body, arm_arm, arm_leg, arm_ground).
        colliding: (B, 4) ``distance < clearance``.
        any: (B,) any category collides.
        q: (B, 3) the checked joint angles (rad).
    """

    distance: jax.Array
    colliding: jax.Array
    any: jax.Array
    q: jax.Array


class _Checker(NamedTuple):
    model: object  # mujoco.MjModel
    mx: object  # mjx.Model
    category: np.ndarray  # (ngeom, ngeom) int category of a geom pair, -1 = not an arm pair
    hinge_adr: np.ndarray  # (2, 3) qpos addresses of q0..q2 of L, R
    slide_adr: np.ndarray  # (2, 3)


def _category_of(m, g1: int, g2: int) -> int:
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


@functools.lru_cache(maxsize=8)
def _checker(xml: str) -> _Checker:
    import mujoco
    from mujoco import mjx

    m = mujoco.MjModel.from_xml_string(xml)
    mx = mjx.put_model(m)
    cat = np.full((m.ngeom, m.ngeom), -1, dtype=np.int32)
    for g1, g2 in zip(m.pair_geom1, m.pair_geom2, strict=True):
        cat[g1, g2] = cat[g2, g1] = _category_of(m, int(g1), int(g2))
    hinge = np.array([[m.jnt_qposadr[m.joint(f"q{i}_{s}").id] for i in range(3)] for s in "LR"])
    slide = np.array([[m.jnt_qposadr[m.joint(f"s{i}_{s}").id] for i in range(3)] for s in "LR"])
    return _Checker(m, mx, cat, hinge, slide)


def _make_checker(arm: ArmDesign, crawl: CrawlDesign, margin: float) -> _Checker:
    return _checker(robot_mjcf(arm, crawl, mode="full", margin=margin))


@functools.partial(jax.jit, static_argnames=("n_cat",))
def _distances(mx, qpos0, q, s, hinge_adr, slide_adr, category, margin, n_cat: int):
    """(B, 3) q and slides -> (B, n_cat) min signed distance per category."""
    from mujoco import mjx

    d0 = mjx.make_data(mx)

    def one(qi, si):
        qpos = qpos0.at[hinge_adr].set(jnp.broadcast_to(qi, hinge_adr.shape))
        qpos = qpos.at[slide_adr].set(jnp.broadcast_to(si, slide_adr.shape))
        d = mjx.kinematics(mx, d0.replace(qpos=qpos))
        d = mjx.collision(mx, d)
        c = d._impl.contact
        dist = jnp.minimum(c.dist, margin)
        cat = category[c.geom[:, 0], c.geom[:, 1]]  # (ncon,)
        onehot = cat[None, :] == jnp.arange(n_cat)[:, None]  # (n_cat, ncon)
        return jnp.min(jnp.where(onehot, dist[None, :], margin), axis=1)

    return jax.vmap(one)(q, s)


def _bucket(B: int) -> int:
    """Smallest of 512, 4096 (then multiples of 4096) that holds B configurations.

    Gaits, node grids and single configurations of up to 512 share one compiled check.
    """
    for size in (512, 4096):
        if B <= size:
            return size
    return -(-B // 4096) * 4096


def check_contacts(
    q,
    arm: ArmDesign | None = None,
    crawl: CrawlDesign | None = None,
    *,
    margin: float = DEFAULT_MARGIN,
    clearance: float = 0.0,
) -> ContactReport:
    """Contact check of a batch of arm configurations in one jit + vmap MJX call.

    Arguments:
        q: (B, 3) or (3,) joint angles relative to theta_int (rad), applied to both arms
            (e.g. the waypoints of a gait, ``ojax.plan_gait(...).q``).
        arm: :class:`~ojax.ArmDesign`; default ``ArmDesign()``.
        crawl: :class:`~ojax.CrawlDesign` (body and legs); default ``CrawlDesign()``.
        margin: distances are exact up to this gap (m), > 0.
        clearance: a category collides where its distance is ``< clearance`` (m).

    Returns:
        :class:`ContactReport`.

    Example:
        >>> import numpy as np, ojax
        >>> r = ojax.check_contacts(np.zeros((1, 3)))
        >>> r.distance.shape, bool(r.any[0])
        ((1, 4), False)
    """
    arm = ArmDesign() if arm is None else arm
    crawl = CrawlDesign() if crawl is None else crawl
    if not margin > 0:
        raise ValueError(f"margin must be > 0 (valid range (0, inf)) m, got {margin}")
    if not 0 <= clearance <= margin:
        raise ValueError(f"clearance must lie in [0, margin={margin}] m, got {clearance}")
    q = np.asarray(q, dtype=np.float64)
    if q.ndim == 1:
        q = q[None, :]
    if q.ndim != 2 or q.shape[1] != 3 or q.shape[0] == 0:
        raise ValueError(f"q must have shape (B, 3) with B >= 1, got {q.shape}")
    if not np.all(np.isfinite(q)):
        raise ValueError("q must be finite")
    ck = _make_checker(arm, crawl, float(margin))
    dtype = jnp.asarray(ck.mx.qpos0).dtype
    B = q.shape[0]
    size = _bucket(B)
    if size > B:  # pad to a bucket size so that few batch shapes get compiled
        q = np.concatenate([q, np.repeat(q[-1:], size - B, axis=0)])
    qj = jnp.asarray(q, dtype)
    # the prismatic part of each tower: exact Eq. 18 (not the MJCF's quartic coupling)
    arm_d = arm.astype(dtype)
    s = tower_height(arm_d.theta_int + qj, arm_d) - tower_height(arm_d.theta_int, arm_d)
    dist = _distances(
        ck.mx,
        jnp.asarray(ck.model.qpos0, dtype),
        qj,
        s,
        jnp.asarray(ck.hinge_adr),
        jnp.asarray(ck.slide_adr),
        jnp.asarray(ck.category),
        jnp.asarray(margin, dtype),
        n_cat=len(CATEGORIES),
    )
    dist, qj = dist[:B], qj[:B]
    colliding = dist < clearance
    return ContactReport(dist, colliding, jnp.any(colliding, axis=1), qj)


def contact_node_mask(
    arm: ArmDesign | None = None,
    n: int = 8,
    crawl: CrawlDesign | None = None,
    *,
    categories=CATEGORIES,
    clearance: float = 0.0,
    margin: float = DEFAULT_MARGIN,
    chunk: int = 4096,
):
    """(n^3,) bool mask of the workspace nodes of ``ojax.workspace(arm, n)`` that collide.

    The flat order is the workspace's (C order, joint 0 slowest). Pass ``~mask`` as the
    allowed-node mask of the A* planner (``ojax.plan_gait(..., avoid_contacts=True)``
    does this).

    Arguments:
        arm: :class:`~ojax.ArmDesign`; default ``ArmDesign()``.
        n: points per joint of the grid (>= 2).
        crawl: :class:`~ojax.CrawlDesign`; default ``CrawlDesign()``.
        categories: which of :data:`CATEGORIES` count as a collision.
        clearance, margin: see :func:`check_contacts`.
        chunk: configurations per MJX batch (bounds memory).

    Returns:
        NumPy bool array (n^3,): True where the node collides.
    """

    arm = ArmDesign() if arm is None else arm
    if not isinstance(n, int | np.integer) or n < 2:
        raise ValueError(f"n (points per joint) must be an integer >= 2, got {n!r}")
    bad = [c for c in categories if c not in CATEGORIES]
    if bad or len(categories) == 0:
        raise ValueError(f"categories must be a non-empty subset of {CATEGORIES}, got {categories}")
    idx = np.array([CATEGORIES.index(c) for c in categories])
    qs = np.asarray(workspace(arm, int(n)).q, np.float64)
    out = []
    for k in range(0, qs.shape[0], chunk):  # bounded: ceil(n^3 / chunk) batches
        r = check_contacts(qs[k : k + chunk], arm, crawl, margin=margin, clearance=clearance)
        out.append(np.asarray(r.colliding)[:, idx].any(axis=1))
    return np.concatenate(out)


def check_gait(gait, arm: ArmDesign | None = None, crawl: CrawlDesign | None = None, **kw):
    """Contact check of every waypoint of a gait (an array (K, 3) or an object with ``.q``).

    Returns the :class:`ContactReport` of :func:`check_contacts`.
    """
    q = getattr(gait, "q", gait)
    return check_contacts(np.asarray(q), arm, crawl, **kw)
