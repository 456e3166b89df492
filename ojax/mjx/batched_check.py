"""Contact distances on the batched MJX model (:mod:`ojax.mjx.batched`), per design.

Traceable functions of one design (``vmap`` them over a batch): the design's model is the
template with :func:`ojax.mjx.batched.design_fields` put in, both arms take the same joint
angles, the slides follow Eq. 18 exactly and the body stands straight, as in
:func:`ojax.check_contacts`. The sweep (:mod:`ojax.swim.arm_sweep`) checks every node of
every design's joint grid inside its jitted per-design function with
:func:`node_distances`.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from ojax.arm.joint_space import joint_axes
from ojax.arm.kresling import tower_height
from ojax.design import ArmDesign
from ojax.mjx.batched import ModelTemplate, design_fields
from ojax.mjx.mjcf import CATEGORIES


def design_distances(template: ModelTemplate, arm: ArmDesign, crawl, q, block: int | None = None):
    """(K, 4) smallest signed distance per contact category of K arm configurations.

    One design (scalar leaves; ``vmap`` for a batch), traceable: its model is the template
    with :func:`design_fields`; both arms take ``q`` (rad, relative to theta_int), the
    slides Eq. 18 exactly (as :func:`ojax.check_contacts`), the body stands straight.
    Distances are clipped to the template's margin (m), in the order of
    :data:`~ojax.mjx.mjcf.CATEGORIES`.

    Arguments:
        template: :func:`model_template`.
        arm: :class:`~ojax.ArmDesign` (scalar leaves).
        crawl: :class:`~ojax.CrawlDesign` (scalar leaves) or None for the default.
        q: (K, 3) joint angles (rad).
        block: configurations per MJX batch (static): a bounded ``lax.map`` of
            ``ceil(K / block)`` steps bounds the memory; default all K at once.

    Returns:
        (K, 4) distances (m) in the template's dtype.

    Example:
        >>> import numpy as np, ojax
        >>> from ojax.mjx import design_distances, model_template
        >>> d = design_distances(model_template(4), ojax.ArmDesign(), None, np.zeros((1, 3)))
        >>> d.shape, bool((d > 0).all())
        ((1, 4), True)
    """
    from mujoco import mjx

    f = design_fields(template, arm, crawl)
    mx = template.mx.replace(**f)
    dt = f["qpos0"].dtype
    arm = arm.astype(dt)
    q = jnp.asarray(q, dt)
    K = q.shape[0]
    block = K if block is None else max(1, min(int(block), K))
    steps = -(-K // block)
    if steps * block > K:  # pad with copies of the last configuration
        q = jnp.concatenate([q, jnp.broadcast_to(q[-1:], (steps * block - K, 3))])
    h0 = tower_height(arm.theta_int, arm)
    margin = jnp.asarray(template.margin, dt)
    d0 = mjx.make_data(template.mx)
    hinge, slide = template.hinge_adr, template.slide_adr
    category = jnp.asarray(template.category)
    n_cat = len(CATEGORIES)

    def one(qi):
        si = tower_height(arm.theta_int + qi, arm) - h0
        qpos = f["qpos0"].at[hinge].set(jnp.broadcast_to(qi, hinge.shape))
        qpos = qpos.at[slide].set(jnp.broadcast_to(si, slide.shape))
        d = mjx.kinematics(mx, d0.replace(qpos=qpos))
        d = mjx.collision(mx, d)
        c = d._impl.contact
        dist = jnp.minimum(c.dist, margin)
        cat = category[c.geom[:, 0], c.geom[:, 1]]
        onehot = cat[None, :] == jnp.arange(n_cat)[:, None]
        return jnp.min(jnp.where(onehot, dist[None, :], margin), axis=1)

    if steps == 1:
        return jax.vmap(one)(q)[:K]
    out = jax.lax.map(jax.vmap(one), q.reshape(steps, block, 3))
    return out.reshape(steps * block, n_cat)[:K]


def grid_q(arm: ArmDesign, n: int):
    """(n^3, 3) the joint angles of the nodes of ``ojax.workspace(arm, n)`` (its flat order:
    C order, joint 0 slowest), from :func:`ojax.joint_axes` (rad)."""
    axes = joint_axes(arm, n)  # (3, n)
    idx = np.stack(np.unravel_index(np.arange(n**3), (n, n, n)), -1)
    return jnp.stack([axes[j][idx[:, j]] for j in range(3)], -1)


def node_distances(
    template: ModelTemplate, arm: ArmDesign, crawl, n: int, block: int | None = None
):
    """(n^3, 4) contact distances of every node of ``ojax.workspace(arm, n)`` (one design).

    Traceable (``vmap`` over designs); :func:`design_distances` of :func:`grid_q`, the
    nodes ``block`` at a time.

    Example:
        >>> import ojax
        >>> from ojax.mjx import model_template, node_distances
        >>> node_distances(model_template(4), ojax.ArmDesign(), None, 2).shape
        (8, 4)
    """
    return design_distances(template, arm, crawl, grid_q(arm, n), block)
