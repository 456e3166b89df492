"""Generic grid shortest paths; imports nothing robot-specific.

:func:`shortest_path` finds the exact single-pair shortest path on a dense grid graph,
vectorized for XLA (and, on GPUs, one Pallas/Triton kernel per round), differentiable in
the edge costs and batched under ``vmap``. :func:`grid_offsets` gives the usual neighbour
moves.

Method. The graph is implicit: a node is an integer point of ``grid_shape`` and move ``k``
goes from ``u`` to ``u + offsets[k]`` at cost ``edge_cost[k][u]`` (``inf`` = no edge;
costs must be >= 0: concrete ones are checked, and under ``jit``/``vmap`` a NaN or
negative cost is no edge, in every engine and read-back alike). The search is label
correcting (Bellman-Ford family) written for dense arrays: labels padded with ``inf``,
and one Jacobi step ``d[v] = min(d[v], min_k d[v - o_k] + cin_k[v])`` with
the incoming costs ``cin[k][v] = cost_k[v - o_k]`` (one static window per move,
gather-by-shift, no scatter). Steps run in a ``lax.while_loop`` until no label that can
still matter changed, so the step count is the hop depth of the shortest-path tree
around the goal, not the node count; it is bounded by the node count (after r steps
every node whose shortest path has <= r hops is exact). Three engines relax a problem:

* ``"blocks"`` (the CPU default, :mod:`ojax.search._blocks`): a step relaxes only the
  8^3-cell blocks that an edge from a changed label enters.
* ``"tiled"`` (the GPU default for 3-D grids with unit moves, :mod:`ojax.search._tiled`):
  one kernel per round; an active tile of (2, 8, 32) cells loads its costs once and runs
  several Gauss-Seidel sweeps on its cells.
* ``"dense"`` (:mod:`ojax.search._dense`; the default elsewhere): every cell of a growing
  box around the start per step (the box holds every node within S moves after S steps).

Exactness with pruning. With an admissible heuristic ``h`` (a lower bound of the
remaining cost) and ``UB = d[goal]``, only label changes at nodes with ``d[u] + h[u] <
UB`` (and at the goal) count as progress. At a state where none of those changed during
the last step(s), ``d[goal]`` is the optimum: on an optimal path the first node with a
wrong label would have an exact predecessor with ``d + h <= optimum < UB`` that did not
change during the last step, whose edge was therefore relaxed with its final label.
(Relaxing the edges of the other nodes too is harmless: labels stay upper bounds.) The
zero heuristic already ignores every node farther than the goal.

Batches (:mod:`ojax.search._engines`). On the CPU, block-sparse members run one after
the other (``lax.map``). The tiled engine runs every batch (start/goal pairs, cost
arrays) in one kernel per round (pairs sharing the costs: a tile's costs loaded once for
all of them). Under ``vmap`` over start/goal pairs with shared costs, the other engines
off the CPU (and ``engine="dense"``) make the members a trailing (fastest varying) axis
of dense labels, so each step reads every cost once for the whole batch; a member's
labels freeze at its own convergence, so its result equals the one-at-a-time result.
Other batchings use the ordinary ``vmap``.

Path read-back (:mod:`ojax.search._backtrack`). Each node's tight predecessor (argmin of
``d[p] + cost``) has a label no larger, so the chain from the goal costs at most
``d[goal]``, i.e. it is optimal. On the CPU an XLA loop follows the predecessors; on
accelerators one Pallas program walks from the goal and finds each hop's predecessor
from the labels and the costs (pointer doubling where flat indices would overflow
int32). Only zero-cost ties can make that chain cycle; that is detected and then a
fewest-hops path inside the tight subgraph is used (breadth-first steps on hop counts,
:func:`ojax.search._backtrack.tight_hops`).

Example:
    >>> import numpy as np
    >>> from ojax.search import grid_offsets, shortest_path
    >>> offs = grid_offsets(3, 26)
    >>> cost = np.linalg.norm(offs, axis=1)[:, None, None, None] * np.ones((26, 4, 4, 4))
    >>> r = shortest_path(cost, offs, np.array([0, 0, 0]), np.array([3, 3, 3]))
    >>> round(float(r.cost), 4), int(r.length)  # three diagonal moves
    (5.1962, 4)
"""

from ojax.search._api import ShortestPath, grid_offsets, shortest_path

__all__ = ["ShortestPath", "grid_offsets", "shortest_path"]
