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

One design (scalar leaves) is checked on its own MJCF (:func:`ojax.robot_mjcf`), one
compilation per design. A batch of designs (leaves with a leading axis B) is checked on
one batched MJX model (:mod:`ojax.mjx.batched`): every design's configurations in one
jitted call, designs grouped for memory in a bounded ``lax.map``.
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ojax.arm.joint_space import workspace
from ojax.arm.kresling import tower_height
from ojax.design import ArmDesign, CrawlDesign, default_float
from ojax.mjx.batched import DEFAULT_MARGIN as DEFAULT_MARGIN  # re-exported
from ojax.mjx.batched import _template
from ojax.mjx.batched import category_of as _category_of
from ojax.mjx.batched_check import design_distances, grid_q
from ojax.mjx.mjcf import CATEGORIES, robot_mjcf

#: Configurations per MJX batch of a batched check (bounds its memory).
DEFAULT_CHUNK = 4096
#: Fewest rows of a batched check's MJX batch (smaller checks are padded to it).
MIN_ROWS = 512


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


def is_batched(design) -> bool:
    """True when a design's leaves carry a leading batch axis (``a`` is not a scalar)."""
    return np.ndim(design.a if isinstance(design, ArmDesign) else design.L) >= 1


def _check_args(margin, clearance) -> None:
    if not margin > 0:
        raise ValueError(f"margin must be > 0 (valid range (0, inf)) m, got {margin}")
    if not 0 <= clearance <= margin:
        raise ValueError(f"clearance must lie in [0, margin={margin}] m, got {clearance}")


def _check_chunk(chunk) -> int:
    if isinstance(chunk, bool) or not isinstance(chunk, int | np.integer) or chunk < 1:
        raise ValueError(
            f"chunk (configurations per MJX batch) must be an integer >= 1, got {chunk!r}"
        )
    return int(chunk)


def _bucket_designs(B: int) -> int:
    """Designs held by a batched check: the next power of two >= max(B, 8), so that few
    shapes get compiled."""
    return max(8, 1 << (B - 1).bit_length())


@functools.lru_cache(maxsize=16)
def _flat_fn(n: int, margin: float, dtype: str, chunk: int):
    """jit: (design, configuration) rows -> (R, 4) distances on the batched model.

    Arguments of the jitted function: ``arms`` and ``crawls`` with a leading axis of
    designs, ``design`` (R,) int32 the design of each row, ``q`` (R, 3); R is a multiple
    of ``chunk``, and a bounded ``lax.map`` over the R / chunk chunks checks ``chunk``
    rows at a time, each with its own design's fields (:func:`design_distances`).
    """
    tpl = _template(n, margin, dtype)

    def row(a, c, q):
        return design_distances(tpl, a, c, q[None])[0]

    def run(arms, crawls, design, q):
        def block(x):
            i, qb = x
            take = functools.partial(jax.tree_util.tree_map, lambda v: v[i])
            return jax.vmap(row)(take(arms), take(crawls), qb)

        R = q.shape[0]
        out = jax.lax.map(
            block, (design.reshape(R // chunk, chunk), q.reshape(R // chunk, chunk, 3))
        )
        return out.reshape(R, len(CATEGORIES))

    return jax.jit(run)


def _batched_distances(arms, crawl, q, margin, chunk):
    """(B, K, 4) distances of B designs x K configurations (q: (B, K, 3)) in one jitted
    call on the batched model."""
    arms.validate()
    crawl.validate()
    B, K = q.shape[:2]
    if is_batched(crawl) and np.shape(crawl.L)[0] != B:
        raise ValueError(f"crawl has {np.shape(crawl.L)[0]} designs, arm has {B}")
    dt = default_float()
    Bp = _bucket_designs(B)
    # rows per MJX batch: a power of two (>= MIN_ROWS) up to chunk, so that small checks
    # pad little and few shapes get compiled
    chunk = min(chunk, max(MIN_ROWS, 1 << (B * K - 1).bit_length()))
    R = -(-(B * K) // chunk) * chunk
    fn = _flat_fn(arms.n, float(margin), str(dt), chunk)

    def pad(x, batched=True):
        x = np.asarray(x, dt)
        x = x if batched else np.broadcast_to(x, (B, *x.shape))
        return np.concatenate([x, np.repeat(x[-1:], Bp - B, axis=0)]) if Bp > B else x

    arms_p = jax.tree_util.tree_map(pad, arms)
    crawls_p = jax.tree_util.tree_map(lambda x: pad(x, is_batched(crawl)), crawl)
    design = np.repeat(np.arange(B, dtype=np.int32), K)
    q_flat = np.asarray(q, dt).reshape(B * K, 3)
    if R > B * K:  # pad with copies of the last row
        design = np.concatenate([design, np.full(R - B * K, B - 1, np.int32)])
        q_flat = np.concatenate([q_flat, np.repeat(q_flat[-1:], R - B * K, axis=0)])
    return fn(arms_p, crawls_p, design, q_flat)[: B * K].reshape(B, K, len(CATEGORIES))


@functools.partial(jax.jit, static_argnums=1)
def _grid_q(arms, n: int):
    """(B, n^3, 3) the workspace nodes' joint angles of a batch of designs."""
    return jax.vmap(lambda a: grid_q(a, n))(arms)


def check_contacts(
    q,
    arm: ArmDesign | None = None,
    crawl: CrawlDesign | None = None,
    *,
    margin: float = DEFAULT_MARGIN,
    clearance: float = 0.0,
    chunk: int = DEFAULT_CHUNK,
) -> ContactReport:
    """Contact check of a batch of arm configurations in one jit + vmap MJX call.

    Arguments:
        q: (K, 3) or (3,) joint angles relative to theta_int (rad), applied to both arms
            (e.g. the waypoints of a gait, ``ojax.plan_gait(...).q``); with a batch of B
            designs also (B, K, 3), one set per design.
        arm: :class:`~ojax.ArmDesign`; default ``ArmDesign()``. Leaves with a leading axis
            B: B designs, checked on one batched MJX model (:mod:`ojax.mjx.batched`).
        crawl: :class:`~ojax.CrawlDesign` (body and legs); default ``CrawlDesign()``;
            scalar leaves, or a leading axis B with a batch of arms.
        margin: distances are exact up to this gap (m), > 0.
        clearance: a category collides where its distance is ``< clearance`` (m).
        chunk: configurations per MJX batch of a batch of designs (bounds memory).

    Returns:
        :class:`ContactReport`: (K, ...) fields for one design, (B, K, ...) for B.

    Raises:
        ValueError: naming ``margin``, ``clearance``, ``chunk``, ``q`` or a design field.

    Example:
        >>> import numpy as np, ojax
        >>> r = ojax.check_contacts(np.zeros((1, 3)))
        >>> r.distance.shape, bool(r.any[0])
        ((1, 4), False)
    """
    arm = ArmDesign() if arm is None else arm
    crawl = CrawlDesign() if crawl is None else crawl
    _check_args(margin, clearance)
    chunk = _check_chunk(chunk)
    q = np.asarray(q, dtype=np.float64)
    if q.ndim == 1:
        q = q[None, :]
    batched = is_batched(arm)
    if batched:
        B = int(np.shape(arm.a)[0])
        if q.ndim == 2:
            q = np.broadcast_to(q, (B, *q.shape))
        if q.ndim != 3 or q.shape[0] != B or q.shape[2] != 3 or q.shape[1] == 0:
            raise ValueError(
                f"q must have shape (K, 3) or (B={B}, K, 3) with K >= 1, got {q.shape}"
            )
    elif q.ndim != 2 or q.shape[1] != 3 or q.shape[0] == 0:
        raise ValueError(f"q must have shape (B, 3) with B >= 1, got {q.shape}")
    if not np.all(np.isfinite(q)):
        raise ValueError("q must be finite")
    if batched:
        dist = _batched_distances(arm, crawl, q, margin, chunk)
        colliding = dist < clearance
        return ContactReport(
            dist, colliding, jnp.any(colliding, axis=-1), jnp.asarray(q, dist.dtype)
        )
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


def _category_index(categories) -> np.ndarray:
    bad = [c for c in categories if c not in CATEGORIES]
    if bad or len(categories) == 0:
        raise ValueError(f"categories must be a non-empty subset of {CATEGORIES}, got {categories}")
    return np.array([CATEGORIES.index(c) for c in categories])


def contact_node_mask(
    arm: ArmDesign | None = None,
    n: int = 8,
    crawl: CrawlDesign | None = None,
    *,
    categories=CATEGORIES,
    clearance: float = 0.0,
    margin: float = DEFAULT_MARGIN,
    chunk: int = DEFAULT_CHUNK,
):
    """Bool masks of the workspace nodes of ``ojax.workspace(arm, n)`` that collide.

    The flat order is the workspace's (C order, joint 0 slowest). Pass ``~mask`` as the
    allowed-node mask of the A* planner (``ojax.plan_gait(..., avoid_contacts=True)``
    does this for one design; ``jax.vmap(plan_gait)`` over ``node_mask=~masks`` for a
    batch).

    Arguments:
        arm: :class:`~ojax.ArmDesign`; default ``ArmDesign()``. Leaves with a leading
            axis B: B designs, every node of every design checked in one jitted call on
            the batched MJX model (:mod:`ojax.mjx.batched`), ``chunk`` configurations at
            a time (a bounded ``lax.map``).
        n: points per joint of the grid (>= 2).
        crawl: :class:`~ojax.CrawlDesign`; default ``CrawlDesign()``; scalar leaves or,
            with a batch of arms, a leading axis B.
        categories: which of :data:`CATEGORIES` count as a collision.
        clearance, margin: see :func:`check_contacts`.
        chunk: configurations per MJX batch (bounds memory).

    Returns:
        NumPy bool array (n^3,) for one design, (B, n^3) for B: True where the node
        collides.

    Example:
        >>> import jax, numpy as np, ojax
        >>> two = jax.tree_util.tree_map(lambda x: np.stack([x, x]), ojax.ArmDesign())
        >>> ojax.contact_node_mask(two, 2).shape
        (2, 8)
    """

    arm = ArmDesign() if arm is None else arm
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 2:
        raise ValueError(f"n (points per joint) must be an integer >= 2, got {n!r}")
    idx = _category_index(categories)
    chunk = _check_chunk(chunk)
    if is_batched(arm):
        _check_args(margin, clearance)
        crawl = CrawlDesign() if crawl is None else crawl
        dist = _batched_distances(arm, crawl, np.asarray(_grid_q(arm, int(n))), margin, chunk)
        return np.asarray(dist < clearance)[:, :, idx].any(axis=-1)
    qs = np.asarray(workspace(arm, int(n)).q, np.float64)
    out = []
    for k in range(0, qs.shape[0], chunk):  # bounded: ceil(n^3 / chunk) batches
        r = check_contacts(qs[k : k + chunk], arm, crawl, margin=margin, clearance=clearance)
        out.append(np.asarray(r.colliding)[:, idx].any(axis=1))
    return np.concatenate(out)


def crawl_arm_contacts(
    crawls: CrawlDesign,
    arm: ArmDesign | None = None,
    q_arm=(0.0, 0.0, 0.0),
    *,
    categories=("arm_leg",),
    clearance: float = 0.0,
    margin: float = DEFAULT_MARGIN,
    chunk: int = DEFAULT_CHUNK,
):
    """Which crawl designs' legs meet the arms in their rest pose: one configuration each.

    Every design's robot (:func:`ojax.robot_mjcf`, body straight, both arms at ``q_arm``)
    on the batched MJX model, all designs in one jitted call (``chunk`` at a time).

    Arguments:
        crawls: :class:`~ojax.CrawlDesign` whose leaves have a leading axis B (or scalar
            leaves: one design).
        arm: :class:`~ojax.ArmDesign` of both arms (scalar leaves); default ``ArmDesign()``.
        q_arm: (3,) the arms' pose (rad, relative to theta_int); default the rest pose 0.
        categories: which of :data:`CATEGORIES` count (default the legs: ``arm_leg``).
        clearance, margin: see :func:`check_contacts`.
        chunk: configurations (designs) per MJX batch (bounds memory).

    Returns:
        ``(touch, distance)``: NumPy (B,) bool, True where a counted category's distance is
        ``< clearance``, and (B, 4) float distances (m); shapes () and (4,) for one design.

    Example:
        >>> import numpy as np, ojax
        >>> touch, dist = ojax.mjx.crawl_arm_contacts(ojax.CrawlDesign())
        >>> bool(touch), dist.shape
        (False, (4,))
    """
    arm = ArmDesign() if arm is None else arm
    if is_batched(arm):
        raise ValueError("arm: one arm design (scalar leaves) for every crawl design")
    idx = _category_index(categories)
    _check_args(margin, clearance)
    chunk = _check_chunk(chunk)
    q = np.asarray(q_arm, np.float64)
    if q.shape != (3,) or not np.all(np.isfinite(q)):
        raise ValueError(f"q_arm must be 3 finite angles (rad), got {q_arm!r}")
    single = not is_batched(crawls)
    crawls = jax.tree_util.tree_map(lambda x: np.asarray(x)[None], crawls) if single else crawls
    B = int(np.shape(crawls.L)[0])
    arms = jax.tree_util.tree_map(lambda x: np.broadcast_to(np.asarray(x), (B, *np.shape(x))), arm)
    dist = np.asarray(
        _batched_distances(arms, crawls, np.broadcast_to(q, (B, 1, 3)), margin, chunk)
    )
    dist = dist[:, 0]
    touch = (dist < clearance)[:, idx].any(axis=-1)
    return (touch[0], dist[0]) if single else (touch, dist)


def check_gait(gait, arm: ArmDesign | None = None, crawl: CrawlDesign | None = None, **kw):
    """Contact check of every waypoint of a gait (an array (K, 3) or an object with ``.q``).

    Returns the :class:`ContactReport` of :func:`check_contacts`.
    """
    q = getattr(gait, "q", gait)
    return check_contacts(np.asarray(q), arm, crawl, **kw)
