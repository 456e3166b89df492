"""Input checks of ojax.shortest_path and what its flags promise: negative costs under a
transformation are no edge in every engine (the returned cost is the returned path's own
edge-cost sum, scipy's optimum of the costs read that way); bad arguments raise a
ValueError naming the argument before anything is compiled.

The engine tests reuse the compiled shapes of the engine test files (tests/search/
test_tiled.py, test_dense.py, test_shortest_path.py), so that in one test session they
add little compilation.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import ojax
from ojax.search import _api
from ojax.search._tiled import TiledOptions
from tests.search.search_reference import (
    SHAPE2,
    assert_optimal,
    octile,
    path_cost,
    random_costs,
    scipy_cost,
    vmap_problems,
)


def no_edge(cost):
    """The costs as the search reads them under a trace: NaN or negative = no edge."""
    return np.where(cost >= 0, cost, np.inf)


def with_negatives(cost, rng, p=0.2, low=-3.0):
    """``cost`` with a fraction ``p`` of its edges replaced by negative values."""
    cost = np.array(cost, float)
    neg = rng.random(cost.shape) < p
    cost[neg] = rng.uniform(low, -1e-3, int(neg.sum()))
    return cost


def assert_consistent(r, cost, offsets, start, goal):
    """Scipy's optimum of the costs read as no edge where negative; when found, the
    returned cost is the sum of the (raw) costs of the returned path's edges."""
    clean = no_edge(cost)
    assert_optimal(r, scipy_cost(clean, offsets, start, goal), clean, offsets, start, goal)
    if bool(r.found):
        L = int(r.length)
        np.testing.assert_allclose(float(r.cost), path_cost(cost, offsets, r.path, L), rtol=1e-12)


# ------------------------------------------------------------- negative costs under a trace


def test_negative_costs_under_jit_blocks_engine():
    """The public call under jit on the CPU (block-sparse engine, XLA walk): the hostile
    case (mostly negative costs, found with a cost its path does not have) and a
    mix; concrete negative costs are rejected."""
    offsets = ojax.grid_offsets(2, 4)
    s, g = np.array([0, 0]), np.array([5, 4])
    solve = jax.jit(lambda c: ojax.shortest_path(c, offsets, s, g))
    rng = np.random.default_rng(0)
    for low in (-2.0, -0.2):
        cost = rng.uniform(low, 3.0, (4,) + SHAPE2)
        assert_consistent(solve(cost), cost, offsets, s, g)
    all_neg = -np.ones((4,) + SHAPE2)
    r = solve(all_neg)
    assert not bool(r.found) and np.isinf(float(r.cost)) and int(r.length) == 0
    with pytest.raises(ValueError, match="edge_cost"):
        ojax.shortest_path(all_neg, offsets, s, g)


def test_negative_costs_under_vmap_blocks_engine():
    """vmap over cost arrays (one member all negative): flags per member."""
    offsets, costs, starts, goals = vmap_problems()
    rng = np.random.default_rng(1)
    costs = np.stack([with_negatives(costs[0], rng), with_negatives(costs[1], rng, 0.5),
                      -costs[2]])  # fmt: skip
    s, g = starts[0], goals[0]
    batch = jax.vmap(lambda c: ojax.shortest_path(c, offsets, s, g))(jnp.asarray(costs))
    for i in range(3):
        assert_consistent(jax.tree.map(lambda x, i=i: x[i], batch), costs[i], offsets, s, g)
    assert bool(batch.found[0]) and not bool(batch.found[2])


def test_negative_costs_dense_engine():
    """The dense engine under vmap over three cost arrays (the compiled shape of
    test_dense.py: a (12, 9, 10) grid, 6 moves, max_len 64)."""
    offsets = ojax.grid_offsets(3, 6)
    rng = np.random.default_rng(2)
    costs = rng.uniform(0.1, 2.0, (3, 6, 12, 9, 10))
    costs[rng.random(costs.shape) < 0.15] = np.inf
    costs = np.stack([with_negatives(costs[0], rng), with_negatives(costs[1], rng, 0.4),
                      -costs[2]])  # fmt: skip
    s, g = np.array([0, 0, 0]), np.array([7, 5, 6])
    batch = jax.vmap(lambda c: ojax.shortest_path(c, offsets, s, g, max_len=64, engine="dense"))(
        jnp.asarray(costs)
    )
    for i in range(3):
        assert_consistent(jax.tree.map(lambda x, i=i: x[i], batch), costs[i], offsets, s, g)
    assert bool(batch.found[0]) and not bool(batch.found[2])


def test_negative_costs_tiled_engine_in_the_interpreter():
    """The tiled engine (Pallas interpreter on the CPU; test_tiled.py's T6 configuration
    and batch): the kernel and the labels read-back both read negative costs as no edge."""
    offsets = ojax.grid_offsets(3, 6)
    rng = np.random.default_rng(5)
    costs = random_costs(rng, offsets, (6, 7, 5), batch=2)
    costs = np.stack([with_negatives(costs[0], rng), -costs[1]])
    s, g = np.array([0, 6, 0]), np.array([5, 0, 4])

    def tiled(c):
        return _api._search(c, offsets, s, g, octile, engine="tiled",
                            tiled=TiledOptions(tile=(2, 4, 4)), walk="labels")  # fmt: skip

    batch = jax.vmap(tiled)(jnp.asarray(costs))
    for i in range(2):
        assert_consistent(jax.tree.map(lambda x, i=i: x[i], batch), costs[i], offsets, s, g)
    assert bool(batch.found[0]) and not bool(batch.found[1])


def test_float_grid_points_are_rejected_at_trace_time():
    """A float (or bool) start or goal is never rounded: under jit and vmap it raises
    while tracing, naming the argument."""
    offsets = ojax.grid_offsets(2, 4)
    cost = np.ones((4,) + SHAPE2)
    g = np.array([2, 2])
    with pytest.raises(ValueError, match="start"):
        jax.jit(lambda p: ojax.shortest_path(cost, offsets, p, g))(jnp.array([0.9, 0.9]))
    with pytest.raises(ValueError, match="goal"):
        jax.vmap(lambda p: ojax.shortest_path(cost, offsets, g, p))(jnp.zeros((3, 2)))
    with pytest.raises(ValueError, match="start"):
        jax.jit(lambda p: ojax.shortest_path(cost, offsets, p, g))(jnp.array([True, False]))
    with pytest.raises(ValueError, match="start"):
        jax.jit(lambda p: ojax.shortest_path(cost, offsets, p, g))(jnp.array([0, 0, 0]))


# ----------------------------------------------------------------- argument checks (static)

OFFS2 = ojax.grid_offsets(2, 4)
GOOD = dict(edge_cost=np.ones((4,) + SHAPE2), offsets=OFFS2, start=np.array([0, 0]),
            goal=np.array([2, 2]))  # fmt: skip
NAN, INF = float("nan"), float("inf")


def _shape_not(ndim):
    """(k,) int vectors of a length other than ``ndim`` (or of more axes)."""
    wrong_len = st.integers(0, 4).filter(lambda k: k != ndim)
    return st.one_of(
        wrong_len.flatmap(lambda k: hnp.arrays(np.int64, (k,), elements=st.integers(0, 2))),
        hnp.arrays(np.int64, (1, ndim), elements=st.integers(0, 2)),
    )


def _bad_point():
    """Grid points of GOOD's (6, 5) grid that are wrong: float (NaN, inf, integral or
    not), bool, the wrong shape, outside the grid (host arrays), or a device float."""
    floats = st.floats(allow_nan=True, allow_infinity=True, width=64)
    outside = st.tuples(st.integers(-9, 15), st.integers(-9, 15)).filter(
        lambda p: not (0 <= p[0] < 6 and 0 <= p[1] < 5)
    )
    return st.one_of(
        hnp.arrays(np.float64, (2,), elements=floats),
        hnp.arrays(np.bool_, (2,)),
        _shape_not(2),
        outside.map(np.array),
        hnp.arrays(np.float32, (2,), elements=st.floats(0, 4, width=32)).map(jnp.asarray),
    )


# bad values of each argument found without looking at array values (shapes, dtypes,
# static arguments): nothing may be compiled or dispatched for them
STATIC_BAD = {
    "edge_cost": st.one_of(
        st.sampled_from([np.ones(4), np.float64(1.0), "costs", np.ones((4,) + SHAPE2, bool),
                         np.ones((4,) + SHAPE2, complex)]),
        st.tuples(st.integers(0, 6), st.integers(0, 5)).filter(lambda t: 0 in t)
        .map(lambda t: np.ones((4,) + t)),
    ),
    "offsets": st.one_of(
        st.sampled_from([OFFS2.astype(float), np.ones((4, 3), int), OFFS2.astype(bool)]),
        st.integers(0, 8).filter(lambda k: k != 4).map(lambda k: np.ones((k, 2), int)),
    ),
    "start": _bad_point(),
    "goal": _bad_point(),
    "max_len": st.one_of(
        st.integers(max_value=0),
        st.floats(allow_nan=True, allow_infinity=True),  # 3.0 too: no float is an int here
        st.booleans(),
        st.sampled_from(["8", np.array([3, 4]), np.float32(4.0), 2 + 0j]),
    ),
    "engine": st.one_of(
        st.text("abdeilnorst-_ ", max_size=6).filter(lambda e: e not in _api.ENGINES),
        st.sampled_from([3, None, ["dense"], ("tiled",)]),
    ),
    "heuristic": st.one_of(
        st.sampled_from([np.zeros(SHAPE2, complex), np.zeros(SHAPE2, bool), np.zeros(3)]),
        st.tuples(st.integers(1, 7), st.integers(1, 6)).filter(lambda t: t != SHAPE2)
        .map(np.zeros),
    ),
}  # fmt: skip


def _no_device_work(*_a, **_k):
    raise AssertionError("a bad argument reached the compiled search")


@pytest.mark.parametrize("arg", list(STATIC_BAD))
@settings(max_examples=15, deadline=None)
@given(data=st.data())
def test_static_bad_arguments_raise_before_any_compile(arg, data):
    """Generated bad values of each argument raise a ValueError naming it, before the
    search or the value checks are dispatched (both replaced here by a function that
    fails): fast by construction, whatever the value."""
    bad = data.draw(STATIC_BAD[arg], label=arg)
    kwargs = dict(GOOD, **{arg: bad})
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(_api, "_solve", _no_device_work)
        mp.setattr(_api, "check_flags", _no_device_work)
        with pytest.raises(ValueError, match=arg):
            ojax.shortest_path(**kwargs)


def test_integer_arguments_accept_python_and_numpy_ints():
    """max_len accepts Python and NumPy ints (here the default, prod(grid_shape): one
    compiled search); integer costs are converted."""
    for max_len in (30, np.int32(30), np.int64(30), jnp.int32(30)):
        r = ojax.shortest_path(**dict(GOOD, max_len=max_len))
        assert r.path.shape == (30, 2) and float(r.cost) == 4.0
    r = ojax.shortest_path(**dict(GOOD, edge_cost=np.ones((4,) + SHAPE2, int)))
    assert float(r.cost) == 4.0


# bad values seen only in the arrays' values (checked on the device while the one compiled
# search of GOOD's shapes runs)
VALUE_BAD = {
    "edge_cost": [np.full((4,) + SHAPE2, NAN), -np.ones((4,) + SHAPE2),
                  np.full((4,) + SHAPE2, -INF)],
    "start": [jnp.array([-1, 0]), jnp.array([0, 5])],
    "goal": [jnp.array([6, 0])],
}  # fmt: skip
VALUE_CASES = [(arg, i) for arg, vals in VALUE_BAD.items() for i in range(len(vals))]


@settings(max_examples=12, deadline=None)
@given(case=st.sampled_from(VALUE_CASES), where=st.integers(0, 4 * 6 * 5 - 1))
def test_bad_values_raise_with_one_compiled_search(case, where):
    """NaN, negative or -inf costs anywhere (one bad edge among good ones, or all), and
    device grid points outside the grid: a ValueError naming the argument; every example
    reuses one compiled search (no compilation per bad value)."""
    arg, i = case
    bad = VALUE_BAD[arg][i]
    if arg == "edge_cost" and where % 2:  # one bad edge only
        one = np.ones((4,) + SHAPE2).reshape(-1)
        one[where] = np.asarray(bad).reshape(-1)[0]
        bad = one.reshape((4,) + SHAPE2)
    # the compiled search of these shapes and argument kinds (device or host arrays)
    kind = jnp.asarray if isinstance(bad, jax.Array) else np.asarray
    ojax.shortest_path(**dict(GOOD, **{arg: kind(GOOD[arg])}))
    before = _api._solve._cache_size()
    with pytest.raises(ValueError, match=arg):
        ojax.shortest_path(**dict(GOOD, **{arg: bad}))
    assert _api._solve._cache_size() == before
