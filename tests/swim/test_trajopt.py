"""Velocity-dependent hydrodynamics, gradient stroke optimization and co-design gradients."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import ojax
from ojax.swim import codesign as cd
from ojax.swim import trajopt as to

D64 = ojax.ArmDesign().astype(jnp.float64)
F64 = ojax.Fluid().astype(jnp.float64)
K, M = 2, 24
STEPS = (60, 30)
PAPER_K, PAPER_REG = 6, 1e-3  # the pinned paper-metric runs
REOPT = 60  # warm-started L-BFGS steps (one compiled configuration for all re-optimizations)
REG = 1.0


def cfg(**kw):
    base = dict(K=K, m=M, steps=STEPS, reg=REG)
    base.update(kw)
    return to.make_config(**base)


def opt(design=D64, init=None, **kw):
    base = dict(K=K, m=M, reg=REG, fluid=F64)
    base.update(kw)
    steps = base.pop("steps", STEPS)
    return ojax.optimize_gait(design, init, steps, **base)


def seed_coef(seed=0, scale=1.0):
    return np.random.default_rng(seed).normal(size=(2 * K + 1, 3)) * scale


# ---------------------------------------------------------------- hydrodynamics


def numpy_cycle_impulse(coef, design, fluid, T, n=4000):
    """Independent float64 reference: dense samples of the FK position, periodic central
    differences for the velocity, quasi-steady drag, rectangle rule; and the paper's node
    rule -sum dy * mean(A_p) on the dense closed polyline."""
    t = np.arange(n) * T / n
    q = np.asarray(ojax.evaluate_trajectory(jnp.asarray(coef), jnp.asarray(t), design, T).q)
    Tm = np.asarray(ojax.arm_fk(jnp.asarray(q), design))
    p, nrm = Tm[:, :3, 3], Tm[:, :3, 0]
    dt = T / n
    v = (np.roll(p, -1, 0) - np.roll(p, 1, 0)) / (2 * dt)
    vn = np.sum(v * nrm, 1)
    S = float(design.plate_area)
    F = -0.5 * float(fluid.rho) * float(fluid.C_d) * S * (np.abs(vn) * vn)[:, None] * nrm
    J = F[:, 1].sum() * dt
    A = S * np.abs(nrm[:, 1])
    y = p[:, 1]
    dy = np.roll(y, -1) - y
    paper = -np.sum(dy * 0.5 * (A + np.roll(A, -1)))
    return J, paper


def test_paddle_velocity_is_the_time_derivative_of_the_fk():
    coef = jnp.asarray(seed_coef(1))
    T, h = 1.0, 1e-6
    t = jnp.linspace(0.05, 0.95, 9)

    def pos(tt):
        return ojax.arm_fk(ojax.evaluate_trajectory(coef, tt, D64, T).q, D64)[..., :3, 3]

    tr = ojax.evaluate_trajectory(coef, t, D64, T)
    st = ojax.paddle_state(tr.q, tr.qd, D64)
    np.testing.assert_allclose(st.velocity, (pos(t + h) - pos(t - h)) / (2 * h), atol=1e-8)
    np.testing.assert_allclose(jnp.linalg.norm(st.normal, axis=-1), 1.0, atol=1e-12)


def test_force_sign_and_the_paper_limit():
    # plate facing +-y, moving toward -y at V: forward thrust 1/2 C_d rho S V^2 (paper Eq.)
    V = 0.3
    for n_y in (1.0, -1.0):
        F = ojax.paddle_force(jnp.array([0.0, -V, 0.0]), jnp.array([0.0, n_y, 0.0]), D64, F64)
        ref = 0.5 * float(F64.C_d) * float(F64.rho) * float(D64.plate_area) * V**2
        np.testing.assert_allclose(F, [0.0, ref, 0.0], rtol=1e-12)
        np.testing.assert_allclose(F[1], ojax.thrust(D64.plate_area, V, F64), rtol=1e-12)
    # edge-on (normal perpendicular to the motion): no force
    F = ojax.paddle_force(jnp.array([0.0, -V, 0.0]), jnp.array([1.0, 0.0, 0.0]), D64, F64)
    np.testing.assert_allclose(F, 0.0, atol=1e-15)


@pytest.mark.parametrize("seed", [0, 1])
def test_cycle_metrics_against_numpy_reference(seed):
    coef = seed_coef(seed)
    # both quadratures converge as 1/m^2: 1024 samples against 16000 agree to ~1e-5 relative
    # (the net impulse is a small difference of thrust and drag, so 256 samples are not enough)
    met = ojax.cycle_metrics(jnp.asarray(coef), D64, F64, 1.0, 1024)
    J, paper = numpy_cycle_impulse(coef, D64, F64, 1.0, n=16000)
    np.testing.assert_allclose(met.impulse, J, rtol=1e-4, atol=1e-9)
    np.testing.assert_allclose(met.paper_net, paper, rtol=1e-3, atol=1e-10)
    np.testing.assert_allclose(met.impulse, met.thrust_impulse - met.drag_impulse, rtol=1e-12)
    np.testing.assert_allclose(met.paper_net, met.paper_thrust - met.paper_drag, rtol=1e-10)
    assert met.work > 0  # a drag force never does positive work on the plate


def test_polyline_metrics_node_rule_and_convergence():
    coef = seed_coef(2)
    n = 2000
    t = np.arange(n) / n
    q = np.asarray(ojax.evaluate_trajectory(jnp.asarray(coef), jnp.asarray(t), D64, 1.0).q)
    pm = ojax.polyline_metrics(q, D64, F64, 1.0)
    sm = ojax.cycle_metrics(jnp.asarray(coef), D64, F64, 1.0, 256)
    # the paper's node rule on a fine polyline converges to the smooth line integral
    np.testing.assert_allclose(pm.paper_net, sm.paper_net, rtol=2e-3, atol=1e-10)
    # constant joint speed differs from the Fourier timing, so impulses differ; but an
    # explicitly closed copy of the loop (last = first) gives the same metrics
    pm2 = ojax.polyline_metrics(np.concatenate([q, q[:1]]), D64, F64, 1.0)
    np.testing.assert_allclose(pm2.impulse, pm.impulse, rtol=1e-12)
    # node rule by hand on a 3-node loop
    tri = np.array([[0.2, 0.1, 0.3], [1.0, 0.2, 1.1], [0.5, 1.0, 0.1]])
    Tm = np.asarray(ojax.arm_fk(jnp.asarray(tri), D64))
    y, A = Tm[:, 1, 3], float(D64.plate_area) * np.abs(Tm[:, 1, 0])
    dy = np.roll(y, -1) - y
    push = dy * 0.5 * (A + np.roll(A, -1))
    pt = ojax.polyline_metrics(tri, D64, F64, 1.0)
    np.testing.assert_allclose(pt.paper_thrust, np.sum(np.maximum(-push, 0)), rtol=1e-12)
    np.testing.assert_allclose(pt.paper_drag, np.sum(np.maximum(push, 0)), rtol=1e-12)


# ---------------------------------------------------------------- objective gradients


@pytest.mark.parametrize("metric", ["impulse", "paper", "effort"])
def test_objective_gradient_against_central_differences(metric):
    c = cfg(metric=metric)
    coef = jnp.asarray(seed_coef(3))
    pin = to.make_pin(jnp.array([1.2, 0.0, 1.2]), jnp.array([1.0, 1.2, 0.0]), 0.45, D64)
    for p in (None, pin):
        f = jax.jit(lambda x, p=p: to.objective(x, D64, F64, p, c)[0])
        g = np.asarray(jax.jit(jax.grad(f))(coef))
        rng = np.random.default_rng(0)
        for _ in range(3):
            u = rng.normal(size=coef.shape)
            h = 1e-6
            fd = (f(coef + h * u) - f(coef - h * u)) / (2 * h)
            np.testing.assert_allclose(np.sum(g * u), fd, rtol=1e-6, atol=1e-7)


# ---------------------------------------------------------------- optimizer


def test_optimized_no_worse_than_init_within_limits_and_deterministic():
    init = jnp.asarray(seed_coef(4))
    r1 = opt(init=init)
    r2 = opt(init=init)
    assert float(r1.objective) >= float(r1.init_objective)
    np.testing.assert_allclose(r1.history[0], r1.init_objective, rtol=1e-12)
    assert float(r1.objective) >= float(np.max(r1.history)) - 1e-12
    # it actually improved a random seed, to a net forward impulse
    assert float(r1.objective) > float(r1.init_objective) + 1.0
    assert float(r1.metrics.impulse) > 0
    q = np.asarray(r1.trajectory.q)
    assert np.all(q >= np.asarray(D64.q_min)) and np.all(q <= np.asarray(D64.q_max))
    # deterministic: bit-identical re-run
    np.testing.assert_array_equal(r1.coef, r2.coef)
    np.testing.assert_array_equal(r1.history, r2.history)
    # and under a fixed random seed key
    ra = opt(init=None, key=jax.random.PRNGKey(7))
    rb = opt(init=None, key=jax.random.PRNGKey(7))
    np.testing.assert_array_equal(ra.coef, rb.coef)


def test_pinned_start_and_end_points_are_exact():
    qs, qe = np.array([1.2, 0.0, 1.2]), np.array([1.02, 1.2, 0.0])
    pin = to.make_pin(jnp.asarray(qs), jnp.asarray(qe), 0.4, D64)
    init = np.random.default_rng(5).normal(size=(2 * PAPER_K + 1, 3))
    # the configuration of the pinned run of compare_with_astar (one compilation for both)
    r = opt(init=jnp.asarray(init), pin=pin, metric="paper", K=PAPER_K, m=8 * PAPER_K,
            reg=PAPER_REG)  # fmt: skip
    T = jnp.array([0.0, 0.4, 1.0])
    q = np.asarray(ojax.evaluate_trajectory(r.coef, T, D64, 1.0).q)
    np.testing.assert_allclose(q[0], qs, atol=1e-9)
    np.testing.assert_allclose(q[1], qe, atol=1e-9)
    np.testing.assert_allclose(q[2], qs, atol=1e-9)  # periodic
    assert float(r.objective) >= float(r.init_objective)


def test_vmap_over_designs_equals_loop():
    designs = [
        D64,
        dataclasses.replace(D64, L_p=jnp.float64(0.026), plate_area=jnp.float64(6e-4)),
        dataclasses.replace(D64, a=jnp.float64(0.013), L_s=jnp.float64(0.012)),
    ]
    batch = jax.tree_util.tree_map(lambda *x: jnp.stack(x), *designs)
    init = jnp.asarray(seed_coef(6))
    rb = ojax.optimize_gait_batch(batch, init, STEPS, fluid=F64, K=K, m=M, reg=REG)
    for i, d in enumerate(designs):
        ri = opt(design=d, init=init)
        np.testing.assert_allclose(rb.coef[i], ri.coef, rtol=1e-7, atol=1e-9)
        np.testing.assert_allclose(rb.objective[i], ri.objective, rtol=1e-9)
        np.testing.assert_allclose(rb.metrics.impulse[i], ri.metrics.impulse, rtol=1e-8)


def test_float32_design_metrics_and_gradient():
    d32, f32 = ojax.ArmDesign.create(jnp.float32), ojax.Fluid.create(jnp.float32)
    coef = jnp.asarray(seed_coef(8), jnp.float32)
    met = ojax.cycle_metrics(coef, d32, f32, 1.0, M)
    met64 = ojax.cycle_metrics(coef.astype(jnp.float64), D64, F64, 1.0, M)
    assert met.impulse.dtype == jnp.float32
    np.testing.assert_allclose(met.impulse, met64.impulse, rtol=1e-4)
    c = cfg()
    g = jax.jit(jax.grad(lambda x: to.objective(x, d32, f32, None, c)[0]))(coef)
    g64 = jax.jit(jax.grad(lambda x: to.objective(x, D64, F64, None, c)[0]))(
        coef.astype(jnp.float64)
    )
    assert g.dtype == jnp.float32
    np.testing.assert_allclose(g, g64, rtol=1e-3, atol=1e-3 * float(jnp.max(jnp.abs(g64))))


def test_bad_input_raises_value_error():
    with pytest.raises(ValueError, match="metric"):
        ojax.optimize_gait(D64, metric="speed")
    with pytest.raises(ValueError, match="m \\(samples"):
        ojax.optimize_gait(D64, K=4, m=10)
    with pytest.raises(ValueError, match="steps"):
        ojax.optimize_gait(D64, steps=(0, 0))
    with pytest.raises(ValueError, match="init"):
        ojax.optimize_gait(D64, init=jnp.zeros((4, 2)))
    with pytest.raises(ValueError, match="plate_area"):
        ojax.optimize_gait(dataclasses.replace(D64, plate_area=jnp.float64(-1.0)))
    batch = jax.tree_util.tree_map(lambda x: jnp.stack([x, x]), D64)
    with pytest.raises(ValueError, match="optimize_gait_batch"):
        ojax.optimize_gait(batch)
    with pytest.raises(ValueError, match="batch axis"):
        ojax.optimize_gait_batch(D64, jnp.zeros((5, 3)))
    pin = to.make_pin(jnp.zeros(3), jnp.ones(3), 2.0, D64)
    with pytest.raises(ValueError, match="t_end"):
        ojax.optimize_gait(D64, pin=pin)


# ---------------------------------------------------------------- co-design


def test_codesign_gradients_against_finite_differences_of_reoptimized_results():
    c = cfg()
    r = opt(init=jnp.asarray(seed_coef(0)))
    for _ in range(3):
        r = cd.reoptimize(r.coef, D64, F64, c, lbfgs_steps=REOPT)
    assert float(r.grad_norm) < 1e-8  # a stationary point, as the envelope theorem needs
    g = ojax.design_gradient(r.coef, D64, F64, c)
    fd = cd.finite_difference_check(r.coef, D64, F64, c, lbfgs_steps=REOPT)
    for f in cd.DESIGN_FIELDS:
        env, ift = float(getattr(g.d_objective, f)), float(getattr(g.d_value, f))
        np.testing.assert_allclose(env, fd[f][0], rtol=1e-5, err_msg=f)
        np.testing.assert_allclose(ift, fd[f][1], rtol=1e-3, err_msg=f)
    # the impulse is proportional to the plate area at a fixed stroke, so the envelope
    # theorem gives dPhi*/dS = J* / (S scale) exactly
    np.testing.assert_allclose(
        float(g.d_objective.plate_area),
        float(g.value) / float(D64.plate_area) / c.scale,
        rtol=1e-9,
    )


def test_design_loop_improves():
    c = cfg()
    r = opt(init=jnp.asarray(seed_coef(0)))
    res = ojax.improve_design(D64, r.coef, F64, c, steps=3, lbfgs_steps=REOPT)
    assert len(res.history) >= 2
    assert np.all(np.diff(res.history) > 0)
    res.design.validate()
    for f, v in res.designs[-1].items():
        p0 = float(getattr(D64, f))
        assert 0.5 * p0 - 1e-12 <= v <= 1.5 * p0 + 1e-12


# ---------------------------------------------------------------- beside the A* gait


def test_against_the_astar_gait_on_the_same_metrics():
    from ojax.swim import compare as tc

    n = 9
    plan = ojax.plan_gait(D64, n=n, fluid=F64)
    assert bool(plan.found)
    q_path, q_end = tc.gait_cycle_path(plan), tc.gait_end_point(plan)
    c = tc.compare_with_astar(
        D64, q_path, F64, q_end=q_end, K=K, steps=STEPS, m=M, reg=REG, paper_reg=PAPER_REG,
        paper_K=PAPER_K,
    )  # fmt: skip
    # the A* polyline scored by the paper's signed node rule is the planner's net strength
    # (sum |dy| x mean area per stroke) plus twice the drag stroke's backward (dy < 0) steps,
    # which the signed rule counts as thrust: a NumPy re-derivation from the stroke's nodes
    k = int(plan.drag.length)
    y = np.asarray(plan.drag.position)[:k, 1]
    area = np.asarray(plan.drag.area)[:k]
    dy, mean_area = np.diff(y), 0.5 * (area[1:] + area[:-1])
    backward = np.sum(np.where(dy < 0, -dy, 0.0) * mean_area)
    ref = float(plan.net_strength) + 2.0 * backward
    np.testing.assert_allclose(c.astar.paper_net, ref, rtol=1e-9)
    # pinned: the smooth stroke passes through the A* start and end points
    q = np.asarray(ojax.evaluate_trajectory(c.paper_opt.coef, jnp.array([0.0, c.t_end]), D64).q)
    np.testing.assert_allclose(q[0], q_path[0], atol=1e-9)
    np.testing.assert_allclose(q[1], q_end, atol=1e-9)
    # paper metric: at least as good as A* up to the grid resolution (one grid step of
    # y times the largest area bounds what a grid path can lose against a smooth one)
    ws = ojax.workspace(D64, n)
    y = np.asarray(ws.position[:, 1])
    dy_grid = (y.max() - y.min()) / (n - 1)
    tol = dy_grid * float(plan.area_max)
    assert float(c.paper_opt.metrics.paper_net) >= float(plan.net_strength) - tol
    # velocity-dependent metric: better than the A* gait at constant joint speed
    assert float(c.impulse_opt.metrics.impulse) > float(c.astar.impulse)
    assert float(c.impulse_opt.objective) >= float(c.impulse_opt.init_objective)


def test_design_loop_with_a_length_budget_keeps_it_and_improves():
    c = cfg()
    r = opt(init=jnp.asarray(seed_coef(0)))
    w = {"b": 3.0, "L_s": 2.0, "L_p": 1.0}
    res = ojax.improve_design(D64, r.coef, F64, c, steps=2, lbfgs_steps=REOPT, budget=w)
    assert len(res.history) >= 2 and np.all(np.diff(res.history) > 0)
    b0 = sum(wi * float(getattr(D64, f)) for f, wi in w.items())
    for dd in res.designs:
        np.testing.assert_allclose(sum(wi * dd[f] for f, wi in w.items()), b0, rtol=1e-9)
