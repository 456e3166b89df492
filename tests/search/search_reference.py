"""Independent references for the search tests: the same graph as a scipy CSR matrix (its
Dijkstra optimum), the cost of a returned path edge by edge, and an admissible heuristic.

Each distinct (grid shape, moves, dtype, static settings) is one XLA compilation of the
search, the dominant cost of these tests on a CPU: the tests of one file share a few
shapes (``SHAPE2``, ``SHAPE3``) and vary the values instead.
"""

import collections
import itertools

import jax.numpy as jnp
import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra

import ojax

SHAPE2 = (6, 5)
SHAPE3 = (9, 3, 4)  # two 8^3 blocks along the first axis: block-sparse steps with a list
# knight moves (reach 2 along an axis)
KNIGHT = np.array([p for p in itertools.permutations([1, 2, -1, -2], 2) if abs(p[0]) != abs(p[1])])


def csr_graph(cost, offsets):
    """The same graph as a scipy CSR matrix (NumPy float64), cell by cell."""
    shape = cost.shape[1:]
    N = int(np.prod(shape))
    idx = np.arange(N).reshape(shape)
    rows, cols, vals = [], [], []
    for k, o in enumerate(np.asarray(offsets)):
        for u in itertools.product(*[range(n) for n in shape]):
            v = tuple(np.add(u, o))
            c = cost[k][u]
            if all(0 <= vi < n for vi, n in zip(v, shape, strict=True)) and np.isfinite(c):
                rows.append(idx[u])
                cols.append(idx[v])
                vals.append(c)
    g = sp.coo_matrix((vals, (rows, cols)), shape=(N, N)).tocsr()
    return g, idx


def scipy_cost(cost, offsets, start, goal):
    """scipy's Dijkstra optimum from ``start`` to ``goal`` (inf if unreachable)."""
    g, idx = csr_graph(np.asarray(cost, float), offsets)
    return dijkstra(g, indices=idx[tuple(start)])[idx[tuple(goal)]]


def path_cost(cost, offsets, path, length):
    """Sum of edge costs along the returned path; asserts every step is a move."""
    offs = [tuple(o) for o in np.asarray(offsets)]
    total = 0.0
    for a, b in zip(path[: length - 1], path[1:length], strict=True):
        step = tuple(int(x) for x in np.subtract(b, a))
        assert step in offs, f"step {step} is not one of the offsets"
        total += cost[offs.index(step)][tuple(a)]
    return total


def assert_optimal(r, ref, cost, offsets, start, goal):
    """``r`` has scipy's optimum ``ref`` and a valid path of that cost (or is not found)."""
    assert bool(r.found) == np.isfinite(ref)
    if np.isfinite(ref):
        np.testing.assert_allclose(float(r.cost), ref, rtol=1e-12)
        L = int(r.length)
        path = np.asarray(r.path)
        assert tuple(path[0]) == tuple(start) and tuple(path[L - 1]) == tuple(goal)
        np.testing.assert_allclose(path_cost(cost, offsets, path, L), ref, rtol=1e-12)
        assert not bool(r.truncated)
    else:
        assert np.isinf(float(r.cost)) and int(r.length) == 0


def assert_same(a, b, fields=("cost", "path", "length", "found", "truncated")):
    """Two results (or batches of results) agree exactly in ``fields``."""
    for f in fields:
        np.testing.assert_array_equal(np.asarray(getattr(a, f)), np.asarray(getattr(b, f)), f)


def octile(coords, goal):
    """Admissible for costs >= step length: cheapest 26-move cover of the displacement."""
    a = jnp.sort(jnp.abs(coords - goal), axis=-1).astype(float)
    if a.shape[-1] == 2:
        return a[..., 1] - a[..., 0] + jnp.sqrt(2.0) * a[..., 0]
    return (
        a[..., 2] - a[..., 1] + jnp.sqrt(2.0) * (a[..., 1] - a[..., 0]) + jnp.sqrt(3.0) * a[..., 0]
    )


def random_costs(rng, offsets, shape, p_inf=0.0, batch=None):
    """Costs = step length x U[1, 2] (so that :func:`octile` is admissible), a fraction
    ``p_inf`` of the edges missing; (K, *shape) or (batch, K, *shape)."""
    lengths = np.linalg.norm(offsets, axis=1).reshape((-1,) + (1,) * len(shape))
    size = (len(offsets),) + tuple(shape)
    size = size if batch is None else (batch,) + size
    cost = lengths * rng.uniform(1.0, 2.0, size)
    cost[rng.random(cost.shape) < p_inf] = np.inf
    return cost


def random_point(rng, shape):
    return np.array([int(rng.integers(0, n)) for n in shape])


def zero_cost_wall():
    """All-zero costs (tight predecessors tie everywhere: cycles) with a wall that has a
    gap at column 0: (cost, offsets, start, goal)."""
    offsets = ojax.grid_offsets(2, 8)
    cost = np.zeros((8,) + SHAPE2)
    cost[:, 2, 1:] = np.inf
    return cost, offsets, np.array([0, 4]), np.array([5, 4])


def vmap_problems(seed=1, batch=3):
    """(offsets, costs (batch, 6, *SHAPE3) with inf edges, starts, goals)."""
    rng = np.random.default_rng(seed)
    offsets = ojax.grid_offsets(3, 6)
    costs = rng.uniform(0.5, 1.5, (batch, 6) + SHAPE3)
    costs[rng.random(costs.shape) < 0.2] = np.inf
    starts = np.array([[0, 0, 0], [8, 2, 3], [1, 2, 0]])[:batch]
    goals = np.array([[8, 2, 3], [0, 1, 0], [5, 0, 2]])[:batch]
    return offsets, costs, starts, goals


def tight_hop_labels(d, cost, offsets, start):
    """Breadth-first hop counts from ``start`` inside the tight subgraph of labels ``d``
    (NumPy float64, node by node): the edges u -> u + o_k with a finite cost c >= 0 and
    d[u + o_k] >= d[u] + c. Unreached nodes: inf."""
    shape = d.shape
    hops = np.full(shape, np.inf)
    hops[tuple(start)] = 0
    queue = collections.deque([tuple(int(v) for v in start)])
    while queue:
        u = queue.popleft()
        for k, o in enumerate(np.asarray(offsets)):
            v = tuple(int(a + b) for a, b in zip(u, o, strict=True))
            if not all(0 <= a < n for a, n in zip(v, shape, strict=True)):
                continue
            c = cost[k][u]
            if np.isfinite(c) and c >= 0 and d[v] >= d[u] + c and np.isinf(hops[v]):
                hops[v] = hops[u] + 1
                queue.append(v)
    return hops
