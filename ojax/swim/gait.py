"""Breaststroke gait planning on the joint-space grid (paper: "Human-like Swimming Gaits
Optimization", Eq. "heuristic", Fig. "Swimming").

The joint grid of :func:`ojax.workspace` is a 26-connected graph in joint-index space.
Along an edge ``u -> v`` the paddle moves by ``dy = y_v - y_u`` in the swimming
direction and sweeps the mean projected area ``(A_u + A_v) / 2``; the paper's
"incremental thrust strength" is their product (m^3, a swept water volume).

* **Thrust stroke (in-sweep)**, from the workspace point of maximal x to the point of
  minimal y. "Maximize thrust with A*" is ill-posed on a graph with cycles (going back
  and forth accumulates |dy|, a longest-path problem). We search the class of strokes
  that are *monotone in y*: every move strictly decreases the paddle's y (the paddle
  only moves backward during the power stroke, so no water is pushed twice). The graph
  is then a DAG, ``sum(-dy) = y_start - y_goal`` is the same for all such strokes, and
  with the edge cost ``c = -dy * (A_max - mean A) >= 0``
  ``thrust = (y_start - y_goal) A_max - sum(c)``: the shortest path is the
  maximum-thrust stroke, exactly (proof in MODEL.md). The paper's heuristic
  ``H_thrust = A_max |y - y_goal|`` (the thrust still obtainable at best) becomes the
  zero heuristic in ``c``, which :func:`ojax.shortest_path` uses by default.
* **Drag stroke (out-sweep + recovery)**, from the in-sweep's end back to its start,
  minimizing ``drag = sum(|dy| * mean A) >= 0`` over all strokes, with the paper's
  ``H_drag = A_min |y - y_goal|``, admissible because ``sum |dy| >= |y - y_goal|``.
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp

from ojax.arm.joint_space import workspace
from ojax.design import ArmDesign, Array, Fluid
from ojax.mjx.contact import contact_node_mask
from ojax.search import grid_offsets, shortest_path
from ojax.swim._checks import check_int, is_concrete

__all__ = ["GaitPlan", "Stroke", "Cycle", "gait_edge_costs", "plan_gait"]

#: 26-connected moves in joint-index space (MODEL.md: why 26 and not 6).
GAIT_OFFSETS = grid_offsets(3, 26)


class Stroke(NamedTuple):
    """One planned stroke; rows past ``length`` repeat the last node. When not found:
    ``length`` 0, every row the stroke's start node (node 0 when no node is allowed),
    ``strength`` and ``impulse`` 0.

    Attributes:
        index: (max_len, 3) int32 joint-grid indices (i0, i1, i2).
        node: (max_len,) int32 flat workspace index ``i0 n^2 + i1 n + i2``.
        q: (max_len, 3) joint angles (rad, relative to theta_int).
        position: (max_len, 3) paddle position (m).
        area: (max_len,) projected area (m^2).
        length: () int32 number of valid rows.
        found: () bool, a stroke exists (start and goal connected in its graph).
        truncated: () bool, the stroke has more than max_len nodes (``index`` then ends at
            the goal but misses the first nodes).
        strength: () ``sum |dy| * mean area`` along the stroke (m^3): the paper's thrust
            strength (thrust stroke) or drag (drag stroke).
        impulse: () ``1/2 C_d rho V strength`` (N s): the time integral of
            F = 1/2 C_d rho A V^2 at constant speed V (dt = |dy| / V).
    """

    index: Array
    node: Array
    q: Array
    position: Array
    area: Array
    length: Array
    found: Array
    truncated: Array
    strength: Array
    impulse: Array


class Cycle(NamedTuple):
    """The whole gait: thrust stroke, then the drag stroke back (shared node once).

    Attributes:
        node: (2 max_len - 1,) int32 flat workspace indices.
        q: (2 max_len - 1, 3) joint angles (rad).
        position: (2 max_len - 1, 3) paddle positions (m).
        area: (2 max_len - 1,) projected areas (m^2).
        phase: (2 max_len - 1,) int32, 0 = thrust stroke, 1 = drag stroke.
        length: () int32 valid rows (0 if either stroke was not found).
    """

    node: Array
    q: Array
    position: Array
    area: Array
    phase: Array
    length: Array


class GaitPlan(NamedTuple):
    """Result of :func:`plan_gait` (a pytree; batched under ``vmap``).

    Attributes:
        thrust: the in-sweep :class:`Stroke` (maximal thrust among y-monotone strokes).
        drag: the out-sweep + recovery :class:`Stroke` (minimal drag).
        cycle: :class:`Cycle`, thrust stroke then drag stroke.
        start: () int32 flat index of the in-sweep start (max x among allowed nodes;
            -1 when no node is allowed).
        goal: () int32 flat index of the in-sweep end (min y among allowed nodes; -1
            when no node is allowed).
        area_max: () largest projected area over allowed nodes (m^2; 0 when none).
        area_min: () smallest projected area over allowed nodes (m^2; 0 when none).
        net_strength: () thrust.strength - drag.strength (m^3).
        net_impulse: () thrust.impulse - drag.impulse (N s).
        found: () bool, some node is allowed, both strokes found and none truncated
            (a single allowed node is a one-node cycle of zero strength). When False no
            field is NaN or inf: the strokes and the cycle have length 0 and the
            strengths and impulses are 0.
    """

    thrust: Stroke
    drag: Stroke
    cycle: Cycle
    start: Array
    goal: Array
    area_max: Array
    area_min: Array
    net_strength: Array
    net_impulse: Array
    found: Array


def gait_edge_costs(y: Array, area: Array, allowed: Array) -> tuple[Array, Array]:
    """Edge costs of the thrust and drag graphs on an (n, n, n) joint grid.

    For the move ``u -> v = u + GAIT_OFFSETS[k]`` with ``dy = y_v - y_u`` and
    ``a = (A_u + A_v) / 2`` (both nodes allowed):

    * thrust: ``-dy (A_max - a)`` if ``dy < 0`` else no edge (y-monotone strokes);
    * drag: ``|dy| a``.

    Arguments:
        y: (n, n, n) paddle y coordinate (m).
        area: (n, n, n) projected area (m^2).
        allowed: (n, n, n) bool, nodes the arm may visit.

    Returns:
        ``(thrust_cost, drag_cost)``, each (26, n, n, n) (m^3), inf = no edge.
    """
    a_max = jnp.max(jnp.where(allowed, area, -jnp.inf))
    # neighbour values a[u + o] by one gather per array (a small program: the slicing
    # alternative compiles ~10x slower); index N is a sentinel "no node"
    shape = y.shape
    N = y.size
    coords = jnp.stack(jnp.meshgrid(*[jnp.arange(m) for m in shape], indexing="ij"))
    nbr = coords[None] + jnp.asarray(GAIT_OFFSETS, jnp.int32).reshape(-1, 3, 1, 1, 1)
    inside = jnp.all((nbr >= 0) & (nbr < jnp.asarray(shape).reshape(1, 3, 1, 1, 1)), axis=1)
    flat = (nbr[:, 0] * shape[1] + nbr[:, 1]) * shape[2] + nbr[:, 2]
    flat = jnp.where(inside, flat, N)

    def nb(v, fill):
        return jnp.concatenate([v.reshape(-1), jnp.full(1, fill, v.dtype)])[flat]

    ok = allowed & nb(allowed, False)
    dy = nb(y, 0.0) - y
    mean_a = 0.5 * (nb(area, 0.0) + area)
    thrust = jnp.where(ok & (dy < 0), -dy * (a_max - mean_a), jnp.inf)
    drag = jnp.where(ok, jnp.abs(dy) * mean_a, jnp.inf)
    return thrust, drag


def _stroke(res, ws, n: int, fluid: Fluid) -> Stroke:
    """Gather a :class:`Stroke` from a shortest-path result on the workspace grid."""
    idx = res.path
    node = (idx[:, 0] * n + idx[:, 1]) * n + idx[:, 2]
    pos = ws.position[node]
    area = ws.area[node]
    valid = jnp.arange(node.shape[0])[1:] < res.length  # row i+1 of each step (i, i+1)
    seg = jnp.abs(pos[1:, 1] - pos[:-1, 1]) * 0.5 * (area[1:] + area[:-1])
    strength = jnp.sum(jnp.where(valid, seg, 0.0))
    impulse = 0.5 * fluid.C_d * fluid.rho * fluid.V * strength
    return Stroke(idx, node, ws.q[node], pos, area, res.length, res.found, res.truncated,
                  strength, impulse)  # fmt: skip


@functools.partial(jax.jit, static_argnames=("n", "max_len"))
def _plan_gait(design: ArmDesign, fluid: Fluid, node_mask: Array, n: int, max_len: int):
    ws = workspace(design, n)
    allowed = ws.feasible & node_mask
    some = jnp.any(allowed)  # else no plan: start and goal off the grid, found False
    x = jnp.where(allowed, ws.position[:, 0], -jnp.inf)
    y_flat = ws.position[:, 1]
    start = jnp.argmax(x).astype(jnp.int32)
    goal = jnp.argmin(jnp.where(allowed, y_flat, jnp.inf)).astype(jnp.int32)
    shape = (n, n, n)
    grid = lambda a: a.reshape(shape)  # noqa: E731
    y, area, ok = grid(y_flat), grid(ws.area), grid(allowed)
    c_thrust, c_drag = gait_edge_costs(y, area, ok)
    off = jnp.where(some, 0, -1)  # a point outside the grid: the search finds nothing
    s_idx = jnp.stack(jnp.unravel_index(start, shape)).astype(jnp.int32) + off
    g_idx = jnp.stack(jnp.unravel_index(goal, shape)).astype(jnp.int32) + off
    a_min = jnp.where(some, jnp.min(jnp.where(ok, area, jnp.inf)), 0.0)
    a_max = jnp.where(some, jnp.max(jnp.where(ok, area, -jnp.inf)), 0.0)
    # thrust: zero heuristic (= the paper's H_thrust after the change of cost, MODEL.md)
    r_t = shortest_path(c_thrust, GAIT_OFFSETS, s_idx, g_idx, max_len=max_len)
    # drag: the paper's H_drag = A_min |y - y_goal|, the goal being the in-sweep start
    h_drag = jnp.where(ok, a_min * jnp.abs(y - y_flat[start]), jnp.inf)
    r_d = shortest_path(c_drag, GAIT_OFFSETS, g_idx, s_idx, h_drag, max_len=max_len)
    thrust = _stroke(r_t, ws, n, fluid)
    drag = _stroke(r_d, ws, n, fluid)
    both = thrust.found & drag.found
    # cycle row i: thrust row i for i < Lt, then drag row i - Lt + 1 (shared node once)
    rows = jnp.arange(2 * max_len - 1)
    lt = thrust.length
    in_t = rows < lt
    t_row = jnp.clip(rows, 0, max_len - 1)
    d_row = jnp.clip(rows - lt + 1, 0, max_len - 1)
    node = jnp.where(in_t, thrust.node[t_row], drag.node[d_row])
    cycle = Cycle(
        node=node,
        q=ws.q[node],
        position=ws.position[node],
        area=ws.area[node],
        phase=jnp.where(in_t, 0, 1).astype(jnp.int32),
        length=jnp.where(both, lt + drag.length - 1, 0).astype(jnp.int32),
    )
    return GaitPlan(
        thrust=thrust,
        drag=drag,
        cycle=cycle,
        start=jnp.where(some, start, -1),
        goal=jnp.where(some, goal, -1),
        area_max=a_max,
        area_min=a_min,
        net_strength=thrust.strength - drag.strength,
        net_impulse=thrust.impulse - drag.impulse,
        found=some & both & ~thrust.truncated & ~drag.truncated,
    )


def plan_gait(
    design: ArmDesign | None = None,
    n: int = 32,
    fluid: Fluid | None = None,
    node_mask: Array | None = None,
    max_len: int | None = None,
    avoid_contacts: bool = False,
    body=None,
) -> GaitPlan:
    """Plan the breaststroke: maximal-thrust in-sweep and minimal-drag return stroke.

    Arguments:
        design: :class:`~ojax.ArmDesign` (default: the paper's arm); scalar leaves, or
            use ``jax.vmap`` over a batch of designs.
        n: grid points per joint (static): an integer >= 2 (Python or NumPy int; bools
            and floats are rejected); the graph has n^3 nodes.
        fluid: :class:`~ojax.Fluid` for the impulses (default water, C_d 1.2, V 0.1 m/s).
        node_mask: (n^3,) bool, nodes the arm may visit (flat workspace order); default
            all (``vmap`` over a batch of masks for several). Infeasible towers (Eq. 18)
            are always excluded. The start and goal are chosen among the allowed nodes;
            when none is allowed the plan has ``found=False`` (:class:`GaitPlan`).
        max_len: rows per stroke (static): an integer >= 2. Default ``8 n``; a stroke
            longer than that is flagged by ``truncated`` (and ``found`` of the plan is
            False).
        avoid_contacts: also exclude the nodes where an arm touches the body, the other
            arm, a leg or the ground, by the batched MJX contact check
            (:func:`ojax.contact_node_mask`; needs concrete designs, not under ``vmap``).
        body: :class:`~ojax.CrawlDesign` of the body and legs for ``avoid_contacts``
            (default ``CrawlDesign()``).

    Returns:
        :class:`GaitPlan` (its fields when nothing is found: there).

    Raises:
        ValueError: naming ``n``, ``max_len`` or ``node_mask`` (shape, dtype) outside
            their valid range, or a design or fluid that fails its ``validate()``
            (checked when concrete).

    Example:
        >>> import ojax
        >>> plan = ojax.plan_gait(n=8)
        >>> bool(plan.found), float(plan.thrust.strength) > float(plan.drag.strength)
        (True, True)
    """
    n = check_int("n (grid points per joint)", n, 2)
    max_len = 8 * n if max_len is None else check_int("max_len", max_len, 2)
    design = ArmDesign() if design is None else design
    fluid = Fluid() if fluid is None else fluid
    leaves = jax.tree_util.tree_leaves((design, fluid))
    if all(is_concrete(v) for v in leaves):
        design.validate()
        fluid.validate()
    if node_mask is None:
        node_mask = jnp.ones(n**3, bool)
    node_mask = jnp.asarray(node_mask)
    if node_mask.shape != (n**3,) or node_mask.dtype != jnp.bool_:
        raise ValueError(
            f"node_mask must be a bool array of shape ({n**3},) = (n^3,), "
            f"got {node_mask.dtype} {node_mask.shape}"
        )
    if avoid_contacts:
        if not all(is_concrete(v) for v in jax.tree_util.tree_leaves(design)):
            raise ValueError("avoid_contacts needs a concrete design (not under jit/vmap)")
        node_mask = node_mask & ~jnp.asarray(contact_node_mask(design, n, body))
    return _plan_gait(design, fluid, node_mask, n, max_len)
