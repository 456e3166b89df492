"""What the swim room's flags and errors promise: plan_gait's ``found`` with node masks
(under jit and vmap, per member), optimize_gait's ``converged`` for a non-finite traced
initialization, and a ValueError naming the argument, before anything is compiled, for
bad arguments of the public functions (plan_gait, optimize_gait(_batch), the trajectory
functions).

Compiled shapes: one plan_gait n = 4 plan (that of tests/swim/test_gait.py's fixture),
one jit(vmap) of it over masks, one jit(vmap) of a tiny optimize_gait.
"""

import re
from contextlib import contextmanager

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from jax import monitoring
from scipy.sparse.csgraph import breadth_first_order

import ojax
from ojax.swim import gait as gait_module
from ojax.swim import trajopt as trajopt_module

D64 = ojax.ArmDesign().astype(jnp.float64)
N = 4
OFFS = ojax.grid_offsets(3, 26)
NAN, INF = float("nan"), float("inf")
KEY = jax.random.key(0)
#: the event jax records for each XLA compilation (persistent-cache hits included)
COMPILE_EVENT = "/jax/core/compile/backend_compile_duration"


@contextmanager
def no_compile():
    """Fails if anything is compiled (lowered to XLA and built) inside the block."""
    events = []

    def listener(event, _secs, **_kw):
        if event == COMPILE_EVENT:
            events.append(event)

    monitoring.register_event_duration_secs_listener(listener)
    try:
        yield
    finally:
        monitoring.unregister_event_duration_listener(listener)
    assert not events, "a bad argument reached XLA (compiled)"


def raises_naming(arg):
    """A ValueError whose message starts with the argument's name."""
    return pytest.raises(ValueError, match=rf"^{re.escape(arg)}\b")


# ------------------------------------------------------------------ plan_gait node masks


def reference(mask):
    """Independent expectations of a plan from the workspace: the allowed nodes, the
    in-sweep start (max x) and end (min y) among them, and whether the thrust graph
    (y-monotone moves) and the drag graph (any move) connect them (scipy BFS)."""
    ws = ojax.workspace(D64, N)
    pos = np.asarray(ws.position)
    allowed = np.asarray(ws.feasible) & mask
    if not allowed.any():
        return allowed, -1, -1, False
    s = int(np.argmax(np.where(allowed, pos[:, 0], -np.inf)))
    g = int(np.argmin(np.where(allowed, pos[:, 1], np.inf)))
    idx = np.arange(N**3).reshape((N,) * 3)
    thrust, drag = [], []
    for u in np.flatnonzero(allowed):
        for o in OFFS:
            v3 = np.add(np.unravel_index(u, (N,) * 3), o)
            if np.all((v3 >= 0) & (v3 < N)) and allowed[idx[tuple(v3)]]:
                v = int(idx[tuple(v3)])
                drag.append((u, v))
                if pos[v, 1] < pos[u, 1]:
                    thrust.append((u, v))

    def reaches(edges, a, b):
        r, c = np.array(edges, int).reshape(-1, 2).T
        G = sp.csr_matrix((np.ones(len(r)), (r, c)), shape=(N**3, N**3))
        return b in breadth_first_order(G, a, return_predecessors=False)

    return allowed, s, g, reaches(thrust, s, g) and reaches(drag, g, s)


def assert_plan(plan, mask):
    """The plan keeps to the mask and its flags agree with :func:`reference`; a plan not
    found has no NaN or inf anywhere."""
    allowed, s, g, found = reference(mask)
    assert int(plan.start) == s and int(plan.goal) == g
    assert bool(plan.found) == found
    for stroke in (plan.thrust, plan.drag):
        L = int(stroke.length)
        assert allowed[np.asarray(stroke.node)[:L]].all()
        assert L > 0 or float(stroke.strength) == 0.0
    if not found:
        assert int(plan.cycle.length) == 0
    if not allowed.any():
        assert float(plan.area_max) == 0.0 and float(plan.area_min) == 0.0
        for leaf in jax.tree_util.tree_leaves(plan):
            assert np.all(np.isfinite(np.asarray(leaf, float)))


def masks():
    """All allowed, none, all but the default start, all but the default goal, and the
    start and goal only (a plan exists only if they are neighbours)."""
    _, s, g, _ = reference(np.ones(N**3, bool))
    m = np.ones((5, N**3), bool)
    m[1] = False
    m[2, s] = False
    m[3, g] = False
    m[4] = False
    m[4, [s, g]] = True
    return m, s, g


def test_plan_gait_forbidden_everywhere_is_not_found():
    """The hostile case: no node allowed gives found=False, not a one-node cycle."""
    plan = ojax.plan_gait(D64, n=N, node_mask=np.zeros(N**3, bool))
    assert not bool(plan.found) and int(plan.cycle.length) == 0
    assert int(plan.start) == -1 and int(plan.goal) == -1
    assert_plan(plan, np.zeros(N**3, bool))


def test_plan_gait_masks_under_jit_and_vmap():
    """A batch of masks (one all False) under jit(vmap): flags and nodes per member; a
    forbidden start or goal moves to the best allowed node."""
    m, s, g = masks()
    batch = jax.jit(jax.vmap(lambda k: ojax.plan_gait(D64, n=N, node_mask=k)))(jnp.asarray(m))
    for i in range(len(m)):
        assert_plan(jax.tree.map(lambda x, i=i: x[i], batch), m[i])
    assert bool(batch.found[0]) and not bool(batch.found[1])
    assert int(batch.start[2]) != s and int(batch.goal[3]) != g


# --------------------------------------------------------- optimize_gait: converged flags


def test_optimize_gait_non_finite_init_under_jit_and_vmap_is_not_converged():
    """Traced coefficients (jit of a vmap): a NaN or inf initialization gives
    converged=False (a generous gtol makes the finite member converged); concrete ones
    raise."""
    coefs = np.zeros((3, 3, 3))
    coefs[:, 1] = 0.5
    coefs[1, 0, 0] = NAN
    coefs[2, 2, 1] = INF
    run = jax.vmap(lambda c: ojax.optimize_gait(D64, c, steps=(2, 1), K=1, m=8, gtol=1e9))
    r = jax.jit(run)(jnp.asarray(coefs))
    assert r.converged.tolist() == [True, False, False]
    assert np.isfinite(float(r.objective[0]))
    for bad in coefs[1:]:
        with raises_naming("init"), no_compile():
            ojax.optimize_gait(D64, bad, steps=(2, 1), K=1, m=8)


# ----------------------------------------------------------- argument checks (generated)

not_int = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),  # 3.0 too: floats are never ints
    st.booleans(),
    st.sampled_from(["3", None, np.float32(3.0), np.array([3, 4]), 3 + 0j]),
)
bad_period = st.one_of(
    st.floats(max_value=0.0),
    st.sampled_from([NAN, INF, -INF, True, "1", np.array([1.0, 2.0]), 1j]),
)


def small_int_below(low):
    return st.integers(-5, low - 1)


def non_finite_array(shape):
    """Arrays of ``shape`` with at least one NaN or inf."""
    return hnp.arrays(np.float64, shape, elements=st.floats(-3, 3)).flatmap(
        lambda a: st.tuples(st.integers(0, a.size - 1), st.sampled_from([NAN, INF, -INF])).map(
            lambda t, a=a: np.where(np.arange(a.size).reshape(a.shape) == t[0], t[1], a)
        )
    )


# (function name, argument, strategy of bad values, call with the bad value)
T = np.linspace(0, 0.9, 8)
Q = np.zeros((8, 3))
COEF = np.zeros((5, 3))
PATH = np.array([[0.1, 0.2, 0.3], [0.3, 0.1, 0.0], [-0.2, 0.0, 0.1]])
CASES = {
    ("time_grid", "m"): (st.one_of(not_int, small_int_below(4)), lambda v: ojax.time_grid(v)),
    ("time_grid", "period"): (bad_period, lambda v: ojax.time_grid(8, v)),
    ("fourier_basis", "t"): (non_finite_array((4,)), lambda v: ojax.fourier_basis(v, 2)),
    ("fourier_basis", "K"): (
        st.one_of(not_int, small_int_below(0)),
        lambda v: ojax.fourier_basis(T, v),
    ),
    ("fourier_basis", "period"): (bad_period, lambda v: ojax.fourier_basis(T, 2, v)),
    ("evaluate_trajectory", "coef"): (
        st.one_of(
            non_finite_array((5, 3)),
            st.sampled_from([np.zeros((4, 3)), np.zeros((5, 2)), np.zeros(5), np.zeros((0, 3))]),
        ),
        lambda v: ojax.evaluate_trajectory(v, T, D64),
    ),  # fmt: skip
    ("evaluate_trajectory", "t"): (
        non_finite_array((3,)),
        lambda v: ojax.evaluate_trajectory(COEF, v, D64),
    ),
    ("evaluate_trajectory", "period"): (
        bad_period,
        lambda v: ojax.evaluate_trajectory(COEF, T, D64, v),
    ),
    ("fit_trajectory", "q"): (
        st.one_of(
            non_finite_array((8, 3)),
            st.sampled_from([np.zeros((8, 2)), np.zeros(8), np.zeros((0, 3)), np.zeros((2, 3))]),
        ),
        lambda v: ojax.fit_trajectory(v, T[: len(v)], D64, 1),
    ),  # fmt: skip
    ("fit_trajectory", "t"): (
        st.one_of(non_finite_array((8,)), st.sampled_from([np.zeros(7), np.zeros((8, 1))])),
        lambda v: ojax.fit_trajectory(Q, v, D64, 1),
    ),
    ("fit_trajectory", "K"): (
        st.one_of(not_int, small_int_below(0)),
        lambda v: ojax.fit_trajectory(Q, T, D64, v),
    ),
    ("fit_trajectory", "period"): (bad_period, lambda v: ojax.fit_trajectory(Q, T, D64, 1, v)),
    ("trajectory_from_path", "q_path"): (
        st.one_of(
            non_finite_array((3, 3)),
            st.sampled_from([np.zeros((3, 2)), np.zeros((0, 3)), np.zeros((1, 3)), np.zeros(3)]),
        ),
        lambda v: ojax.trajectory_from_path(v, D64, 2),
    ),  # fmt: skip
    ("trajectory_from_path", "K"): (
        st.one_of(not_int, small_int_below(0)),
        lambda v: ojax.trajectory_from_path(PATH, D64, v),
    ),
    ("trajectory_from_path", "period"): (
        bad_period,
        lambda v: ojax.trajectory_from_path(PATH, D64, 2, v),
    ),
    ("trajectory_from_path", "m"): (
        st.one_of(not_int, small_int_below(5)),
        lambda v: ojax.trajectory_from_path(PATH, D64, 2, m=v),
    ),
    ("random_trajectory", "K"): (
        st.one_of(not_int, small_int_below(0)),
        lambda v: ojax.random_trajectory(KEY, v),
    ),
    ("random_trajectory", "scale"): (
        st.one_of(st.floats(max_value=-1e-300), st.sampled_from([NAN, INF, True, "1"])),
        lambda v: ojax.random_trajectory(KEY, 2, v),
    ),
    ("plan_gait", "n"): (st.one_of(not_int, small_int_below(2)), lambda v: ojax.plan_gait(n=v)),
    ("plan_gait", "max_len"): (
        st.one_of(not_int.filter(lambda v: v is not None), small_int_below(2)),
        lambda v: ojax.plan_gait(n=N, max_len=v),
    ),
    ("plan_gait", "node_mask"): (
        st.sampled_from(
            [
                np.ones(N**3 - 1, bool),
                np.ones(N**3),
                np.ones((2, N**3), bool),
                np.full(N**3, NAN),
                np.zeros(0, bool),
            ]
        ),
        lambda v: ojax.plan_gait(n=N, node_mask=v),
    ),  # fmt: skip
}
OPT = dict(steps=(2, 1), K=1, m=8)
OPT_BAD = {
    "init": st.one_of(
        non_finite_array((3, 3)),
        non_finite_array((6, 3)),  # a path
        st.sampled_from([np.zeros((3, 2)), np.zeros(3), np.zeros((0, 3)), np.zeros((2, 3)),
                         np.zeros((1, 3)), "seed"]),
    ),
    "steps": st.one_of(
        not_int.filter(lambda v: np.ndim(v) == 0),  # an int pair array is valid
        st.tuples(not_int, st.integers(0, 2)),
        st.tuples(st.integers(0, 2), small_int_below(0)),
        st.sampled_from([(0, 0), (1, 1, 1), (), 0]),
    ),
    "K": st.one_of(not_int, small_int_below(1)),
    "period": bad_period,
    "m": st.one_of(not_int, small_int_below(8)),
    "lr": st.one_of(st.floats(max_value=0.0), st.sampled_from([NAN, INF, True])),
    "reg": st.one_of(st.floats(max_value=-1e-300), st.sampled_from([NAN, INF, True])),
    "scale": st.one_of(st.floats(max_value=0.0), st.sampled_from([NAN, INF, True])),
    "gtol": st.one_of(st.floats(max_value=-1e-300), st.sampled_from([NAN, INF, True])),
    "metric": st.sampled_from(["speed", "", 3, None]),
    "pin": st.sampled_from([
        trajopt_module.Pin(jnp.full(3, NAN), jnp.zeros(3), jnp.asarray(0.5)),
        trajopt_module.Pin(jnp.zeros(3), jnp.full(3, INF), jnp.asarray(0.5)),
        trajopt_module.Pin(jnp.zeros(3), jnp.zeros(3), jnp.asarray(NAN)),
        trajopt_module.Pin(jnp.zeros(3), jnp.zeros(3), jnp.asarray(1.5)),
        trajopt_module.Pin(jnp.zeros(3), jnp.zeros(3), jnp.asarray(0.0)),
    ]),
}  # fmt: skip
for _arg, _bad in OPT_BAD.items():
    CASES[("optimize_gait", _arg)] = (
        _bad,
        lambda v, a=_arg: ojax.optimize_gait(D64, **{**OPT, a: v}),
    )
    if _arg not in ("init", "pin"):  # the static configuration alone
        CASES[("trajopt_config", _arg)] = (
            _bad,
            lambda v, a=_arg: ojax.trajopt_config(**{**OPT, a: v}),
        )
BATCH = jax.tree_util.tree_map(lambda x: jnp.stack([x, x]), D64)
CASES[("optimize_gait_batch", "init")] = (
    st.one_of(non_finite_array((3, 3)), non_finite_array((2, 3, 3)),
              st.sampled_from([np.zeros((3, 3, 3)), np.zeros((2, 3))])),
    lambda v: ojax.optimize_gait_batch(BATCH, v, **OPT),
)  # fmt: skip


def _no_plan(*_a, **_k):
    raise AssertionError("a bad argument reached the compiled function")


@pytest.mark.parametrize("case", list(CASES), ids=lambda c: f"{c[0]}-{c[1]}")
@settings(max_examples=12, deadline=None)
@given(data=st.data())
def test_bad_arguments_raise_naming_them_before_any_compile(case, data):
    """Generated bad values of each argument (NaN, inf, negative, zero, wrong shape,
    float or bool for an int, empty) raise a ValueError whose message starts with the
    argument's name, and nothing is compiled for them (the compiled planner and optimizer
    are replaced by a function that fails, and no XLA compilation happens)."""
    strategy, call = CASES[case]
    bad = data.draw(strategy, label=case[1])
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(gait_module, "_plan_gait", _no_plan)
        mp.setattr(trajopt_module, "_optimize_jit", _no_plan)
        mp.setattr(trajopt_module, "_optimize_batch", _no_plan)
        with raises_naming(case[1]), no_compile():
            call(bad)


def test_integer_arguments_accept_numpy_ints():
    """NumPy integers are integers (the checks return Python ints)."""
    assert ojax.trajopt_config(K=np.int64(2), m=np.int32(12), steps=np.int16(9)).K == 2
    assert ojax.time_grid(np.int64(8)).shape == (8,)
    assert ojax.random_trajectory(KEY, np.int8(2)).shape == (5, 3)
