"""Swimming arm: Eq. 18 (tower height), Eqs. 19-21 (kinematics), projected area, thrust.

References are independent float64 NumPy re-derivations: the arm as a product of elementary
rotations/translations read off the geometry (not the DH table), the printed Table 2 with
its offsets as a literal NumPy DH chain, and Eq. 18 from the vertex coordinates of a
Kresling tower.
"""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import ojax

# float64 round-off of a chain of six 4x4 products of O(1) entries and O(0.1 m) offsets
TOL_FK = 1e-12


def design64(**kw):
    return ojax.ArmDesign.create(jnp.float64, **kw)


# --- independent NumPy references ---------------------------------------------------


def np_height(theta, a, b, n):
    """Eq. 18 from vertex coordinates: a bottom vertex and the top vertex above it, twisted."""
    R = a / (2 * np.sin(np.pi / n))
    p0 = np.array([R, 0.0])
    p1 = R * np.array([np.cos(theta), np.sin(theta)])
    with np.errstate(invalid="ignore"):
        return np.sqrt(b**2 - np.sum((p1 - p0) ** 2))


def _rz(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def _ry(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, 0, s, 0], [0, 1, 0, 0], [-s, 0, c, 0], [0, 0, 0, 1.0]])


def _tr(x, y, z):
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


#: Table 2's offsets of rows 1' and 3' (180 deg, -80 deg) turn the paddle about its axis.
PADDLE_TWIST_REF = np.pi + np.deg2rad(-80.0)


def np_fk(q, d, twist=PADDLE_TWIST_REF):
    """Tower 1 rises d_0 and twists about z; tower 2 hangs off its side face (inradius a/2
    of the square) along -y, twisting about -y; tower 3 feathers the paddle about its axis,
    and the paddle frame is turned about that axis by ``twist`` (0: the printed Eq. 21)."""
    a, L_s, L_p = float(d.a), float(d.L_s), float(d.L_p)
    th = float(d.theta_int) + np.asarray(q, float)
    H = [np_height(t, a, float(d.b), d.n) for t in th]
    d0, d1, d2 = H[0] + L_s, H[1] + L_s, H[2] + L_p
    return (
        _tr(0, 0, d0)
        @ _rz(th[0])
        @ _tr(0, -(d1 - a / 2), -a / 2)
        @ _ry(-th[1])
        @ _rz(th[2] + twist)
        @ _tr(0, 0, d2)
    )


def _np_dh(alpha, a, d, theta):
    ca, sa, ct, st = np.cos(alpha), np.sin(alpha), np.cos(theta), np.sin(theta)
    return np.array(
        [[ct, -ca * st, sa * st, a * ct], [st, ca * ct, -sa * ct, a * st], [0, sa, ca, d],
         [0, 0, 0, 1.0]]
    )  # fmt: skip


def np_table2_fk(q, d):
    """Table 2 as printed (offsets 180, 90, -80 deg; alpha_2' = +90 deg) with its three
    corrections: alpha_1' = -90 deg, row 2 (a, theta) = (-a/2, -90 deg), d_2 = H_2."""
    a, L_s, L_p = float(d.a), float(d.L_s), float(d.L_p)
    th = float(d.theta_int) + np.asarray(q, float)
    H = [np_height(t, a, float(d.b), d.n) for t in th]
    deg = np.deg2rad
    rows = [
        (0, 0, H[0], 0),
        (deg(-90), 0, L_s, th[0] + deg(180)),
        (0, -a / 2, H[1], deg(-90)),
        (deg(90), 0, L_s - a / 2, th[1] + deg(90)),
        (0, 0, H[2], 0),
        (0, 0, L_p, th[2] + deg(-80)),
    ]
    T = np.eye(4)
    for r in rows:
        T = T @ _np_dh(*r)
    return T


q_strategy = st.lists(st.floats(0.0, 1.2), min_size=3, max_size=3)


# --- Eq. 18 ---------------------------------------------------------------------------


def test_tower_height_limits():
    d = design64()
    assert float(ojax.tower_height(0.0, d)) == pytest.approx(float(d.b), rel=1e-15)
    # a = b: the tower closes flat when the twist reaches one polygon sector, 2 pi / n
    assert float(ojax.tower_height(2 * np.pi / d.n, d)) == pytest.approx(0.0, abs=1e-9)
    th = np.linspace(0, 1.4, 50)
    H = np.asarray(ojax.tower_height(th, d))
    assert np.all(np.diff(H) < 0)
    np.testing.assert_allclose(H, [np_height(t, 0.015, 0.015, 4) for t in th], rtol=1e-12)


@settings(max_examples=30, deadline=None)
@given(
    theta=st.floats(-1.0, 1.0),
    a=st.floats(0.005, 0.03),
    ratio=st.floats(1.0, 2.0),
    n=st.integers(3, 9),
)
def test_tower_height_random(theta, a, ratio, n):
    d = design64(a=a, b=a * ratio, n=n)
    ref = np_height(theta, a, a * ratio, n)
    got = float(ojax.tower_height(theta, d))
    if np.isfinite(ref):
        assert got == pytest.approx(ref, rel=1e-10, abs=1e-15)
        assert bool(ojax.tower_feasible(theta, d)) == (ref > 0)


def test_tower_height_infeasible_is_masked_not_nan():
    d = design64()
    th = jnp.array(1.7)  # beyond the collapse twist pi/2 of the default square tower
    assert not bool(ojax.tower_feasible(th, d))
    assert float(ojax.tower_height(th, d)) == 0.0
    g = jax.grad(ojax.tower_height)(th, d)
    assert np.isfinite(float(g))


def test_theta_int_derivation():
    th = ojax.derive_theta_int(0.015, 0.015, 4)
    assert np.rad2deg(th) == pytest.approx(7.0666, abs=1e-3)
    # the tower's height at theta_int equals b sin(95 deg): b leans 5 deg past vertical
    d = design64()
    assert float(ojax.tower_height(th, d)) == pytest.approx(0.015 * np.sin(np.deg2rad(95)))


# --- Eqs. 19-21 ---------------------------------------------------------------------


@settings(max_examples=40, deadline=None)
@given(q=q_strategy)
def test_fk_closed_form_equals_dh_chain_and_reference(q):
    d = design64()
    q = jnp.asarray(q)
    T21 = np.asarray(ojax.arm_fk(q, d))
    Tdh = np.asarray(ojax.arm_fk_dh(q, d))
    np.testing.assert_allclose(T21, Tdh, atol=TOL_FK)
    np.testing.assert_allclose(T21, np_fk(np.asarray(q), d), atol=TOL_FK)
    np.testing.assert_allclose(T21, np_table2_fk(np.asarray(q), d), atol=TOL_FK)
    R = T21[:3, :3]
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=TOL_FK)
    assert np.linalg.det(R) == pytest.approx(1.0, abs=TOL_FK)


def test_dh_table_rows_match_eq20():
    d = design64()
    q = jnp.array([0.1, 0.5, 0.9])
    tab = np.asarray(ojax.arm_dh_table(q, d))
    assert tab.shape == (6, 4)
    th = float(d.theta_int) + np.asarray(q)
    H = [np_height(t, 0.015, 0.015, 4) for t in th]
    np.testing.assert_allclose(
        tab[:, 2], [H[0], 0.016, H[1], 0.016 - 0.0075, H[2], 0.02], atol=1e-15
    )
    offs = np.deg2rad([180.0, 90.0, -80.0])  # Table 2's offset column
    np.testing.assert_allclose(tab[[1, 3, 5], 3], th + offs, atol=1e-15)


def test_printed_eq21_and_paddle_twist():
    """Table 2's offsets leave Eq. 21's translation and turn its rotation about z_end."""
    from ojax.arm.kinematics import PADDLE_TWIST, arm_fk_from_joints

    d = design64()
    q = np.array([0.2, 0.9, 0.5])
    j = ojax.arm_joints(jnp.asarray(q), d)
    T0 = np.asarray(arm_fk_from_joints(j.theta_t, j.d, d.a, paddle_twist=0.0))
    np.testing.assert_allclose(T0, np_fk(q, d, twist=0.0), atol=TOL_FK)  # printed Eq. 21
    T = np.asarray(ojax.arm_fk(jnp.asarray(q), d))
    np.testing.assert_allclose(T[:3, 3], T0[:3, 3], atol=TOL_FK)
    assert PADDLE_TWIST == pytest.approx(np.deg2rad(100.0), abs=1e-15)
    np.testing.assert_allclose(T0[:3, :3].T @ T[:3, :3], _rz(PADDLE_TWIST_REF)[:3, :3], atol=1e-12)


def test_fk_broadcasts_over_leading_axes():
    d = design64()
    q = jax.random.uniform(jax.random.PRNGKey(1), (2, 5, 3), jnp.float64, 0.0, 1.2)
    T = ojax.arm_fk(q, d)
    assert T.shape == (2, 5, 4, 4)
    np.testing.assert_allclose(T[1, 3], ojax.arm_fk(q[1, 3], d), atol=TOL_FK)


def test_jit_equals_eager():
    d = design64()
    q = jax.random.uniform(jax.random.PRNGKey(2), (7, 3), jnp.float64, 0.0, 1.2)
    with jax.disable_jit():  # op by op (arm_fk and projected_area are compiled)
        fk, area = ojax.arm_fk(q, d), ojax.projected_area(q, d)
    np.testing.assert_allclose(jax.jit(ojax.arm_fk)(q, d), fk, atol=1e-15)
    np.testing.assert_allclose(jax.jit(ojax.projected_area)(q, d), area, atol=1e-18)


def test_defaults_follow_jax_default_float_and_run_in_both():
    # the suite runs under jax_enable_x64: defaults are float64 there (Eq. 18 to round-off)
    d64 = ojax.ArmDesign()
    assert all(x.dtype == np.float64 for x in jax.tree_util.tree_leaves(d64))
    assert ojax.Fluid().rho.dtype == np.float64 and ojax.CrawlDesign().L.dtype == np.float64
    np.testing.assert_array_equal(d64.a, ojax.ArmDesign.create(jnp.float64).a)  # exact values
    with jax.enable_x64(False):  # JAX's default float32: float32 leaves
        d32 = ojax.ArmDesign()
        assert all(x.dtype == np.float32 for x in jax.tree_util.tree_leaves(d32))
        assert ojax.ArmDesign.create().a.dtype == np.float32
    q32 = jnp.full((3,), 0.3, jnp.float32)
    assert ojax.arm_fk(q32, d32).dtype == jnp.float32
    assert ojax.workspace(d32, 4).position.dtype == jnp.float32
    assert ojax.arm_fk(q32.astype(jnp.float64), d64).dtype == jnp.float64
    # float32 agrees with float64 to single precision (positions ~ 0.05 m)
    np.testing.assert_allclose(
        ojax.arm_fk(q32, d32), ojax.arm_fk(q32.astype(jnp.float64), d64), atol=2e-7
    )


def _random_designs(k, seed=0):
    rng = np.random.default_rng(seed)
    return [
        design64(
            a=rng.uniform(0.012, 0.018),
            b=rng.uniform(0.018, 0.022),
            L_s=rng.uniform(0.012, 0.02),
            L_p=rng.uniform(0.01, 0.03),
            plate_area=rng.uniform(4e-4, 1.6e-3),
        )
        for _ in range(k)
    ]


def test_vmap_over_designs_equals_loop():
    designs = _random_designs(5)
    batch = jax.tree_util.tree_map(lambda *x: jnp.stack(x), *designs)
    q = jnp.array([0.2, 0.7, 1.1])
    Tb = jax.vmap(ojax.arm_fk, in_axes=(None, 0))(q, batch)
    Ab = jax.vmap(ojax.projected_area, in_axes=(None, 0))(q, batch)
    for i, d in enumerate(designs):
        np.testing.assert_allclose(Tb[i], ojax.arm_fk(q, d), atol=1e-15)
        np.testing.assert_allclose(Ab[i], ojax.projected_area(q, d), atol=1e-18)
    wsb = jax.vmap(ojax.workspace, in_axes=(0, None))(batch, 4)
    for i, d in enumerate(designs):
        np.testing.assert_allclose(wsb.position[i], ojax.workspace(d, 4).position, atol=1e-15)


# --- gradients: central finite differences in float64 ------------------------------


def central_fd(f, x, eps=1e-6):
    x = np.asarray(x, float)
    g = np.zeros(x.shape + np.shape(f(x)))
    for i in np.ndindex(x.shape):
        e = np.zeros_like(x)
        e[i] = eps
        g[i] = (np.asarray(f(x + e)) - np.asarray(f(x - e))) / (2 * eps)
    return g


def _pos(q, d):
    return ojax.arm_fk(q, d)[:3, 3]


# compiled once at module level: hypothesis examples reuse them
_area_j = jax.jit(ojax.projected_area)
_pos_j = jax.jit(_pos)
_grad_area = jax.jit(jax.grad(ojax.projected_area))
_jac_fwd = jax.jit(jax.jacfwd(_pos))
_jac_rev = jax.jit(jax.jacrev(_pos))


@settings(max_examples=10, deadline=None)
@given(q=st.lists(st.floats(0.05, 1.15), min_size=3, max_size=3))
def test_grad_wrt_q_matches_fd(q):
    d = design64()
    q = np.asarray(q)
    if abs(float(ojax.arm_fk(jnp.asarray(q), d)[1, 0])) < 1e-3:
        return  # |.| kink of the projected area: no derivative there
    fd_area = central_fd(lambda x: _area_j(jnp.asarray(x), d), q)
    fd_pos = central_fd(lambda x: _pos_j(jnp.asarray(x), d), q)
    np.testing.assert_allclose(_grad_area(jnp.asarray(q), d), fd_area, atol=1e-9)
    np.testing.assert_allclose(_jac_fwd(jnp.asarray(q), d).T, fd_pos, atol=1e-8)
    np.testing.assert_allclose(_jac_rev(jnp.asarray(q), d).T, fd_pos, atol=1e-8)


@pytest.mark.parametrize("field", ["a", "b", "L_s", "L_p", "theta_int", "plate_area"])
def test_grad_wrt_design_matches_fd(field):
    d = design64()
    q = jnp.array([0.3, 0.8, 0.4])

    def f(design):
        T = ojax.arm_fk(q, design)
        return jnp.concatenate([T[:3, 3], ojax.projected_area(q, design)[None] * 100])

    g = jax.jit(jax.jacfwd(f))(d)
    g_rev = jax.jit(jax.jacrev(f))(d)

    @jax.jit
    def f_field(x):
        return f(dataclasses.replace(d, **{field: jnp.asarray(x)[()]}))

    x0 = np.asarray(getattr(d, field), float)
    np.testing.assert_allclose(getattr(g, field), central_fd(f_field, x0, eps=1e-7), atol=1e-7)
    np.testing.assert_allclose(getattr(g_rev, field), getattr(g, field), atol=1e-12)


# --- projected area and thrust ------------------------------------------------------


def test_projected_area_reference_and_feathering():
    d = design64()
    q = np.array([0.4, 0.6, 0.2])
    T = np_fk(q, d)
    assert float(ojax.projected_area(jnp.asarray(q), d)) == pytest.approx(
        float(d.plate_area) * abs(T[1, 0]), rel=1e-12
    )
    # the third joint alone sweeps the area across a wide range (it feathers the paddle)
    q3 = np.linspace(0, 1.2, 25)
    A = np.asarray(
        ojax.projected_area(jnp.stack([jnp.full(25, 0.4), jnp.full(25, 0.6), q3], -1), d)
    )
    assert A.max() - A.min() > 0.4 * float(d.plate_area)


def test_thrust_formula():
    fl = ojax.Fluid.create(jnp.float64)
    A, V = 1e-3, 0.3
    assert float(ojax.thrust(A, V, fl)) == pytest.approx(0.5 * 1.2 * 1000 * A * V**2, rel=1e-12)
    np.testing.assert_allclose(
        ojax.thrust(jnp.array([1e-3, 2e-3]), V, fl), [0.054, 0.108], rtol=1e-7
    )


# --- workspace ------------------------------------------------------------------------


def test_workspace_agrees_with_fk_point_by_point():
    d = design64()
    n = 6
    ws = ojax.workspace(d, n)
    assert ws.q.shape == (n**3, 3) and ws.area.shape == (n**3,)
    grid = np.linspace(0, 1.2, n)
    # C order: joint 0 slowest
    np.testing.assert_allclose(ws.q[n * n + 2 * n + 3], [grid[1], grid[2], grid[3]], atol=1e-15)
    T = ojax.arm_fk(ws.q, d)
    np.testing.assert_allclose(ws.position, T[:, :3, 3], atol=1e-15)
    np.testing.assert_allclose(ws.normal, T[:, :3, 0], atol=1e-15)
    np.testing.assert_allclose(ws.area, ojax.projected_area(ws.q, d), atol=1e-18)
    assert bool(np.all(ws.feasible))
    for i in (0, 77, n**3 - 1):
        np.testing.assert_allclose(ws.position[i], np_fk(np.asarray(ws.q[i]), d)[:3, 3], atol=1e-14)


def test_workspace_marks_infeasible_nodes():
    d = design64(q_max=np.array([1.2, 1.2, 1.6]))  # twist > pi/2 collapses the third tower
    ws = ojax.workspace(d, 5)
    assert not bool(np.all(ws.feasible)) and bool(np.any(ws.feasible))
    assert np.all(np.isfinite(np.asarray(ws.position)))
    with pytest.raises(ValueError, match=r"^q_max \(joint range\) reaches the flat fold"):
        d.validate()


# --- validation -----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("changes", "field"),
    [
        (dict(a=-0.01), "a"),
        (dict(b=0.0), "b"),
        (dict(L_p=-1.0), "L_p"),
        (dict(plate_area=0.0), "plate_area"),
        (dict(b=0.008), "q_max"),  # the flat fold at 44 deg < theta_int + 1.2 rad
        (dict(b=0.001), "b"),  # too short for theta_int itself
        (dict(q_min=np.array([-1.7, 0.0, 0.0])), "q_min"),
        (dict(q_min=np.array([0.0, 0.5, 0.0]), q_max=np.array([1.0, 0.4, 1.0])), "q_min"),
        (dict(q_max=np.array([1.0, 1.0])), "q_max"),
        (dict(n=2), "n"),
        (dict(a=float("nan")), "a"),
    ],
)
def test_invalid_designs_raise_naming_the_field(changes, field):
    with pytest.raises(ValueError, match=rf"^{field}\b"):
        ojax.ArmDesign(**changes).validate()


def test_valid_default_and_batch_validate():
    ojax.ArmDesign().validate()
    batch = jax.tree_util.tree_map(lambda *x: jnp.stack(x), *_random_designs(3))
    batch.validate()
    ojax.Fluid().validate()
    with pytest.raises(ValueError, match="rho"):
        ojax.Fluid(rho=-1.0).validate()


@settings(max_examples=6, deadline=None)
@given(n=st.integers(2, 5), seed=st.integers(0, 1000))
def test_workspace_random_designs_match_fk(n, seed):
    d = _random_designs(1, seed)[0]
    rng = np.random.default_rng(seed)
    lo = rng.uniform(0.0, 0.4, 3)
    d = dataclasses.replace(
        d, q_min=jnp.asarray(lo), q_max=jnp.asarray(lo + rng.uniform(0.1, 0.8, 3))
    )
    ws = ojax.workspace(d.validate(), n)
    T = ojax.arm_fk(ws.q, d)
    np.testing.assert_allclose(ws.position, T[:, :3, 3], atol=1e-15)
    np.testing.assert_allclose(ws.normal, T[:, :3, 0], atol=1e-15)
    np.testing.assert_allclose(ws.area, ojax.projected_area(ws.q, d), atol=1e-18)
    np.testing.assert_allclose(ws.axes, np.linspace(d.q_min, d.q_max, n).T, rtol=1e-15, atol=1e-15)
