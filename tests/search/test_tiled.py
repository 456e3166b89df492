"""The tiled GPU engine of ojax.shortest_path (one Pallas kernel per round): whole searches,
batches and options against scipy's Dijkstra and the one-at-a-time search.

On the CPU the kernel runs in Pallas's interpreter (each new shape or option set is one
slow compilation: the tests share one configuration, ``T6``, and vary the values); on a
GPU (``pytest tests/search`` on the device) the compiled Triton kernel runs, where the
tiles of one round really run concurrently, with more examples.
"""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import ojax
from ojax.search import _api
from ojax.search._tiled import TiledOptions
from tests.search.search_reference import (
    assert_optimal,
    assert_same,
    octile,
    random_costs,
    random_point,
    scipy_cost,
)

ON_GPU = jax.default_backend() == "gpu"
# The shared configuration T6: 6-connected (the smallest kernel to interpret), 12 tiles of
# (2, 4, 4) cells, the default 4 sweeps per round, the octile heuristic (an array). T26:
# 26-connected, tiles of (2, 2, 4) cells, 1 sweep per round, no heuristic (a scalar zero).
# Both read the path back as on an accelerator (the one-program walk from the labels).
T6 = dict(conn=6, shape=(6, 7, 5), options=TiledOptions(tile=(2, 4, 4)), h=octile)
T26 = dict(conn=26, shape=(7, 5, 9), options=TiledOptions(tile=(2, 2, 4), local=1), h=None)
CONFIGS = [T6, T26]
if ON_GPU:  # compiled: also the default options and larger grids, with and without h
    CONFIGS += [
        dict(conn=18, shape=(30, 9, 21), options=TiledOptions(), h=h) for h in (None, octile)
    ]


def tiled(cost, offsets, start, goal, config=T6):
    return _api._search(
        cost, offsets, start, goal, config["h"], engine="tiled", tiled=config["options"],
        walk="labels",
    )  # fmt: skip


@pytest.mark.parametrize("config", CONFIGS)
@settings(max_examples=10 if ON_GPU else 4, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), p_inf=st.sampled_from([0.0, 0.3, 0.6]))
def test_tiled_matches_scipy(config, seed, p_inf):
    """Optimum and a valid optimal path, with and without the (admissible: cost >= step
    length) octile heuristic, any start and goal, several tile sizes and sweeps."""
    rng = np.random.default_rng(seed)
    offsets = ojax.grid_offsets(3, config["conn"])
    cost = random_costs(rng, offsets, config["shape"], p_inf)
    start, goal = random_point(rng, config["shape"]), random_point(rng, config["shape"])
    ref = scipy_cost(cost, offsets, start, goal)
    r = tiled(cost, offsets, start, goal, config)
    assert_optimal(r, ref, cost, offsets, start, goal)


def test_tiled_vmap_nan_float32_and_unreachable():
    """With T6's heuristic and read-back: vmap over cost arrays (a work list of the active
    tiles and members) and, under jit, over start/goal pairs sharing the costs (a member
    loop in each tile's program; a heuristic per member; an out-of-grid start, not found)
    equal one search at a time, steps included; NaN costs (possible under a
    transformation only) are no edge, the same as inf (the kernel replaces them where it
    gathers the costs); float32 == float64 to float32; a walled-off goal is not found."""
    offsets = ojax.grid_offsets(3, T6["conn"])
    rng = np.random.default_rng(5)
    costs = random_costs(rng, offsets, T6["shape"], batch=2)
    holes = rng.random(costs[1].shape) < 0.3
    c_nan, c_inf = np.where(holes, np.nan, costs[1]), np.where(holes, np.inf, costs[1])
    s, g = np.array([0, 6, 0]), np.array([5, 0, 4])
    one = [tiled(c, offsets, s, g) for c in (costs[0], c_inf)]
    batch = jax.vmap(lambda c: tiled(c, offsets, s, g))(jnp.asarray(np.stack([costs[0], c_nan])))
    for i, (r, c) in enumerate(zip(one, (costs[0], c_inf), strict=True)):
        assert_optimal(r, scipy_cost(c, offsets, s, g), c, offsets, s, g)
        member = jax.tree.map(lambda x, i=i: x[i], batch)
        assert_same(member, r)
        # on a GPU the tiles of a round race (labels are read while being lowered), so
        # the round count may differ from run to run; the interpreter is sequential
        assert ON_GPU or int(member.rounds) == int(r.rounds)
    S = np.array([[0, 6, 0], [5, 0, 4], [2, 3, 1], [-1, 0, 0]])
    G = np.array([[5, 0, 4], [0, 0, 0], [2, 3, 1], [1, 1, 1]])
    pairs = jax.jit(jax.vmap(lambda c, s, g: tiled(c, offsets, s, g), (None, 0, 0)))
    pb = pairs(jnp.asarray(c_nan), S, G)
    for i in range(3):
        r = tiled(c_inf, offsets, S[i], G[i])
        member = jax.tree.map(lambda x, i=i: x[i], pb)
        assert_same(member, r)
        assert ON_GPU or int(member.rounds) == int(r.rounds)
        assert_optimal(r, scipy_cost(c_inf, offsets, S[i], G[i]), c_inf, offsets, S[i], G[i])
    assert not bool(pb.found[3]) and np.isinf(float(pb.cost[3])) and int(pb.length[3]) == 0
    r32 = tiled(jnp.asarray(costs[0], jnp.float32), offsets, s, g)
    assert r32.cost.dtype == jnp.float32
    np.testing.assert_allclose(float(r32.cost), float(one[0].cost), rtol=1e-6)
    walled = costs[0].copy()
    walled[:, 4:, :, :] = np.inf  # no move starts at x >= 4, so none enters x = 5 either
    walled[:, 3] = np.inf
    r = tiled(walled, offsets, s, g)
    assert not bool(r.found) and np.isinf(float(r.cost)) and int(r.length) == 0


@pytest.mark.parametrize(
    "kwargs,field",
    [
        ({"options": {"tile": (8, 6, 16)}}, "tile"),
        ({"options": {"local": 0}}, "local"),
        ({"options": {"unroll": 0}}, "unroll"),
        ({"offsets": ojax.grid_offsets(2, 8), "shape": (5, 5)}, "3-D"),
        ({"offsets": np.array([[2, 0, 0], [0, 1, 0]]), "shape": (5, 5, 5)}, "3-D"),
    ],
)
def test_tiled_bad_input_raises(kwargs, field):
    kwargs = dict(kwargs)
    offsets = kwargs.pop("offsets", ojax.grid_offsets(3, 6))
    shape = kwargs.pop("shape", (4, 4, 4))
    cost = np.ones((len(offsets),) + shape)
    z = np.zeros(len(shape), int)
    with pytest.raises(ValueError, match=field):  # the options, or the grid
        options = TiledOptions(**kwargs.get("options", {}))
        _api._search(cost, offsets, z, z + 1, engine="tiled", tiled=options)


def test_options_are_the_public_defaults():
    """One set of defaults: the public call's tiled engine runs TiledOptions() (tiles of
    (2, 8, 32) cells, 4 sweeps, 12 rounds per loop trip for one search and 2 for a batch,
    4 warps, work lists on 1024 programs, at most 4 rounds per trip in the interpreter);
    the options are static (hashable) and normalized."""
    opts = TiledOptions()
    assert dataclasses.astuple(opts) == ((2, 8, 32), 4, 12, 2, 4, 1024, 4)
    assert TiledOptions(tile=[2, 8, 32]) == opts and hash(TiledOptions(tile=[2, 8, 32])) == hash(
        opts
    )
    assert TiledOptions(tile=4).tile == (4, 4, 4)
    with pytest.raises(dataclasses.FrozenInstanceError):
        opts.local = 2
    assert _api._engine_config("auto", "gpu", True, (100,) * 3) == ("tiled", opts)
    assert _api._engine_config("tiled", "cpu", True, (10,) * 3) == ("tiled", opts)
    assert _api._engine_config("auto", "gpu", False, (100,) * 3) == ("dense",)
    # small grids: the dense engine (it compiles in about half the time)
    assert _api._engine_config("auto", "gpu", True, (12,) * 3) == ("dense",)
    assert _api._engine_config("auto", "gpu", True, (19, 20, 20)) == ("dense",)
    assert _api._engine_config("auto", "gpu", True, (20,) * 3) == ("tiled", opts)
    assert _api._engine_config("auto", "tpu", True, (100,) * 3) == ("dense",)
    assert _api._engine_config("auto", "cpu", True, (100,) * 3) == ("blocks", 8, 256)
    assert _api._engine_config("auto", "cpu", True, (9, 3, 4)) == ("blocks", 8, 16)
    assert _api._engine_config("blocks", "gpu", True, (100,) * 3) == ("blocks", 8, 512)
