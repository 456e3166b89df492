"""plan_gait: thrust stroke vs brute-force enumeration, drag stroke vs scipy, structure."""

import itertools

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse.csgraph import dijkstra

import ojax

OFFS = [tuple(o) for o in ojax.grid_offsets(3, 26)]


def neighbours(u, shape):
    for o in OFFS:
        v = tuple(np.add(u, o))
        if all(0 <= a < n for a, n in zip(v, shape, strict=True)):
            yield v


def brute_force_max_thrust(y, area, allowed, s, g):
    """Enumerate every y-monotone path s -> g (DFS on the DAG): max sum(-dy * mean A)."""
    best = -np.inf

    def dfs(u, acc):
        nonlocal best
        if u == g:
            best = max(best, acc)
            return
        for v in neighbours(u, y.shape):
            if allowed[v] and y[v] < y[u]:
                dfs(v, acc + (y[u] - y[v]) * 0.5 * (area[u] + area[v]))

    dfs(s, 0.0)
    return best


def path_thrust(y, area, path):
    return sum(
        (y[a] - y[b]) * 0.5 * (area[a] + area[b]) for a, b in zip(path, path[1:], strict=False)
    )


@settings(max_examples=12, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_thrust_formulation_equals_brute_force(seed):
    rng = np.random.default_rng(seed)
    shape = (2, 3, 3)
    y = rng.normal(size=shape)
    area = rng.uniform(0.1, 1.0, shape)
    allowed = rng.random(shape) > 0.15
    flat = [tuple(int(i) for i in np.unravel_index(k, shape)) for k in range(y.size)]
    ok = [u for u in flat if allowed[u]]
    s = max(ok, key=lambda u: y[u])  # the highest node reaches the most
    g = min(ok, key=lambda u: y[u])
    ref = brute_force_max_thrust(y, area, allowed, s, g)
    c_thrust, _ = ojax.gait_edge_costs(jnp.asarray(y), jnp.asarray(area), jnp.asarray(allowed))
    r = ojax.shortest_path(c_thrust, np.array(OFFS), np.array(s), np.array(g))
    assert bool(r.found) == np.isfinite(ref)
    if not np.isfinite(ref):
        return
    a_max = area[allowed].max()
    got = (y[s] - y[g]) * a_max - float(r.cost)  # thrust = (y_s - y_g) A_max - sum c
    np.testing.assert_allclose(got, ref, rtol=1e-10)
    path = [tuple(int(i) for i in p) for p in np.asarray(r.path)[: int(r.length)]]
    assert all(y[b] < y[a] for a, b in zip(path, path[1:], strict=False))
    np.testing.assert_allclose(path_thrust(y, area, path), ref, rtol=1e-10)


def reference_plan(ws, n):
    """NumPy float64 re-derivation: DAG longest path for thrust, scipy Dijkstra for drag."""
    pos = np.asarray(ws.position, np.float64)
    A = np.asarray(ws.area, np.float64)
    ok = np.asarray(ws.feasible)
    x = np.where(ok, pos[:, 0], -np.inf)
    s, g = int(np.argmax(x)), int(np.argmin(np.where(ok, pos[:, 1], np.inf)))
    shape = (n, n, n)
    rows, cols, w_drag = [], [], []
    best = np.full(n**3, -np.inf)
    best[s] = 0.0
    order = np.argsort(-pos[:, 1])  # DAG order: decreasing y
    for u in range(n**3):
        if not ok[u]:
            continue
        for v3 in neighbours(np.unravel_index(u, shape), shape):
            v = int(np.ravel_multi_index(v3, shape))
            if ok[v]:
                rows.append(u)
                cols.append(v)
                w_drag.append(abs(pos[v, 1] - pos[u, 1]) * 0.5 * (A[u] + A[v]))
    for u in order:  # longest path in the DAG by dynamic programming
        if not np.isfinite(best[u]):
            continue
        for v3 in neighbours(np.unravel_index(u, shape), shape):
            v = int(np.ravel_multi_index(v3, shape))
            if ok[u] and ok[v] and pos[v, 1] < pos[u, 1]:
                t = best[u] + (pos[u, 1] - pos[v, 1]) * 0.5 * (A[u] + A[v])
                best[v] = max(best[v], t)
    G = sp.csr_matrix((w_drag, (rows, cols)), shape=(n**3, n**3))
    drag = dijkstra(G, indices=g)[s]
    return s, g, best[g], drag


@pytest.fixture(scope="module")
def plan4():
    design = ojax.ArmDesign().astype(jnp.float64)
    return design, ojax.plan_gait(design, n=4)


def test_plan_matches_numpy_reference(plan4):
    design, plan = plan4
    ws = ojax.workspace(design, 4)
    s, g, thrust_ref, drag_ref = reference_plan(ws, 4)
    assert bool(plan.found)
    assert int(plan.start) == s and int(plan.goal) == g
    np.testing.assert_allclose(float(plan.thrust.strength), thrust_ref, rtol=1e-9)
    np.testing.assert_allclose(float(plan.drag.strength), drag_ref, rtol=1e-9)
    f = ojax.Fluid()
    k = 0.5 * float(f.C_d) * float(f.rho) * float(f.V)
    np.testing.assert_allclose(float(plan.thrust.impulse), k * thrust_ref, rtol=1e-6)
    np.testing.assert_allclose(
        float(plan.net_strength), thrust_ref - drag_ref, rtol=1e-9, atol=1e-15
    )


def test_strokes_and_cycle_are_consistent(plan4):
    design, plan = plan4
    ws = ojax.workspace(design, 4)
    for stroke, first, last in ((plan.thrust, plan.start, plan.goal),
                                (plan.drag, plan.goal, plan.start)):  # fmt: skip
        L = int(stroke.length)
        idx = np.asarray(stroke.index)[:L]
        assert int(stroke.node[0]) == int(first) and int(stroke.node[L - 1]) == int(last)
        steps = {tuple(s) for s in np.diff(idx, axis=0)}
        assert steps <= set(OFFS)
        np.testing.assert_array_equal(np.asarray(stroke.q)[:L], np.asarray(ws.q)[stroke.node[:L]])
        assert np.all(np.asarray(ws.feasible)[np.asarray(stroke.node)[:L]])
    y = np.asarray(plan.thrust.position)[: int(plan.thrust.length), 1]
    assert np.all(np.diff(y) < 0)  # the in-sweep is y-monotone
    Lt, Lc = int(plan.thrust.length), int(plan.cycle.length)
    assert Lc == Lt + int(plan.drag.length) - 1
    node = np.asarray(plan.cycle.node)
    assert node[0] == node[Lc - 1] == int(plan.start) and node[Lt - 1] == int(plan.goal)
    np.testing.assert_array_equal(np.asarray(plan.cycle.phase)[:Lc] == 0, np.arange(Lc) < Lt)


def test_stroke_endpoints_and_the_paper_s_stroke(plan4):
    """The paper's start (largest x) and end (least y); the drag stroke's two ends.

    On the robot the largest x is the paddle position that spreads out furthest from the
    body (C MuJoCo, ``tests/arm/test_design.py``).

    Eq. 21: y = -c0 (d1 - a/2) - d2 s0 s1 with d2 = H(theta_2^t) + L_p falling in q2, so the
    in-sweep ends at q2 = q_min and the recovery can only raise theta_3 first. The drag
    stroke ends as the paper's does: the third joint alone turns the paddle from edge-on
    to face-on into the in-sweep start ("water-cutting" to "water-pushing").
    """
    design, plan = plan4
    ws = ojax.workspace(design, 4)
    pos, q = np.asarray(ws.position), np.asarray(ws.q)
    qs, qe = ojax.stroke_endpoints(design, 4)
    np.testing.assert_array_equal(qs, q[int(np.argmax(pos[:, 0]))])
    np.testing.assert_array_equal(qe, q[int(np.argmin(pos[:, 1]))])
    np.testing.assert_array_equal(qs, q[int(plan.start)])
    np.testing.assert_array_equal(qe, q[int(plan.goal)])
    assert qe[2] == float(design.q_min[2])
    L = int(plan.drag.length)
    dq = np.diff(np.asarray(plan.drag.q)[:L], axis=0)
    assert next(x for x in dq[:, 2] if x != 0) > 0  # theta_3 rises first in the recovery
    tail = dq[-3:]  # n - 1 = 3 steps: the whole range of joint 2, joints 0 and 1 still
    assert np.all(tail[:, :2] == 0) and np.all(tail[:, 2] > 0)
    area = np.asarray(plan.drag.area)[:L] / float(design.plate_area)
    assert area[-4] < 0.1
    assert area[-1] == pytest.approx(float(plan.area_max) / float(design.plate_area))


def test_node_mask_is_respected(plan4):
    design, plan = plan4
    inner = np.asarray(plan.thrust.node)[1 : int(plan.thrust.length) - 1]
    mask = np.ones(64, bool)
    mask[inner[: max(1, len(inner) // 2)]] = False
    masked = ojax.plan_gait(design, n=4, node_mask=jnp.asarray(mask))
    if bool(masked.thrust.found):
        nodes = np.asarray(masked.thrust.node)[: int(masked.thrust.length)]
        assert mask[nodes].all()
        assert float(masked.thrust.strength) <= float(plan.thrust.strength) * (1 + 1e-12)
    nodes = np.asarray(masked.drag.node)[: int(masked.drag.length)]
    assert not bool(masked.drag.found) or mask[nodes].all()


def test_vmap_over_designs_equals_loop(plan4):
    design, plan = plan4
    designs = [design, design.replace(L_p=jnp.asarray(0.026, jnp.float64))]
    batch = jax.tree_util.tree_map(lambda *v: jnp.stack(v), *designs)
    out = jax.vmap(lambda d: ojax.plan_gait(d, n=4))(batch)
    for i, d in enumerate(designs):
        one = plan if i == 0 else ojax.plan_gait(d, n=4)
        np.testing.assert_allclose(float(out.thrust.strength[i]), float(one.thrust.strength))
        np.testing.assert_allclose(float(out.drag.strength[i]), float(one.drag.strength))
        np.testing.assert_array_equal(np.asarray(out.cycle.node[i]), np.asarray(one.cycle.node))


def test_float32_design_runs():
    plan = ojax.plan_gait(
        ojax.ArmDesign.create(jnp.float32), n=3, fluid=ojax.Fluid.create(jnp.float32)
    )
    assert plan.thrust.strength.dtype == jnp.float32 and bool(plan.found)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(n=1), "n"),
        (dict(n=4, node_mask=np.ones(10, bool)), "node_mask"),
        (dict(n=4, max_len=1), "max_len"),
        (dict(n=4, design=ojax.ArmDesign(L_p=np.float32(-1.0))), "L_p"),
    ],
)
def test_bad_input_raises(kwargs, field):
    with pytest.raises(ValueError, match=field):
        ojax.plan_gait(**kwargs)


def test_brute_force_enumeration_is_itself_exhaustive():
    # sanity of the reference: on a 1x1x3 chain with decreasing y there is one path
    y = np.array([[[2.0, 1.0, 0.0]]])
    area = np.ones_like(y)
    allowed = np.ones_like(y, bool)
    assert brute_force_max_thrust(y, area, allowed, (0, 0, 0), (0, 0, 2)) == 2.0
    # and with a 2x1x2 diamond the better of two routes wins
    y = np.array([[[3.0, 1.0]], [[2.0, 0.0]]])
    area = np.array([[[1.0, 5.0]], [[1.0, 1.0]]])
    got = brute_force_max_thrust(y, area, np.ones_like(y, bool), (0, 0, 0), (1, 0, 1))
    routes = [
        [(0, 0, 0), (1, 0, 1)],
        [(0, 0, 0), (0, 0, 1), (1, 0, 1)],
        [(0, 0, 0), (1, 0, 0), (1, 0, 1)],
        [(0, 0, 0), (1, 0, 0), (0, 0, 1), (1, 0, 1)],
    ]
    assert got == max(path_thrust(y, area, r) for r in routes)
    assert list(itertools.islice(neighbours((0, 0, 0), (1, 1, 2)), 5)) == [(0, 0, 1)]


def test_cli_gait_refuses_a_grid_without_a_gait():
    """``ojax gait --n 2`` exits 2 (``ojax reproduce --quick`` runs the command end to end:
    tests/cli/test_reproduce.py checks its JSON against ``plan_gait``)."""
    from ojax.cli.main import main

    with pytest.raises(SystemExit) as e:
        main(["gait", "--n", "2"])
    assert e.value.code == 2


def test_strength_gradient_wrt_design_matches_fd(plan4):
    design, plan = plan4

    def f(L_p):
        return ojax.plan_gait(design.replace(L_p=L_p), n=4).thrust.strength

    g = float(jax.grad(f)(design.L_p))
    eps = 1e-7  # small enough that the planned strokes do not switch
    fd = (float(f(design.L_p + eps)) - float(f(design.L_p - eps))) / (2 * eps)
    np.testing.assert_allclose(g, fd, rtol=1e-6)
