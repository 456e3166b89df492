"""Crawling dynamics: Newton's law (Eqs. 5-6), Eq. 7, the crawl cycle and its masks."""

import jax
import jax.numpy as jnp
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

import ojax
from ojax.crawl.dynamics import second_difference
from ojax.crawl.geometry import body_state, cog_offsets


@settings(max_examples=30, deadline=None)
@given(
    xdd=st.floats(-3.0, 3.0),
    ydd=st.floats(-3.0, 3.0),
    mu=st.floats(0.05, 1.0),
    m=st.floats(0.01, 1.0),
    phase=st.sampled_from([0, 1]),
)
def test_newton_residual_both_phases(xdd, ydd, mu, m, phase):
    g = 9.8
    F = ojax.ground_reaction_forces(xdd, ydd, mu, m, phase, g)
    Ff, Fr = float(F.F_front), float(F.F_rear)
    # Eq. 5 with F_F = mu F_R; the anchored foot's friction is the forward one
    # (phase 0: front, phase 1: rear; Fig. 3B/C)
    if phase == 0:
        fx = mu * Ff - mu * Fr
        printed = (m / 2 * (xdd / mu + ydd + g), m / 2 * (-xdd / mu + ydd + g))
        np.testing.assert_allclose([Ff, Fr], printed, rtol=1e-12)  # Eq. 6 lines 1-2
    else:
        fx = mu * Fr - mu * Ff
    np.testing.assert_allclose(fx, m * xdd, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(Ff + Fr - m * g, m * ydd, rtol=1e-10, atol=1e-12)


def test_printed_second_half_violates_newton():
    # Eq. 6 lines 3-4 as printed (2/mu) break the x equation unless xdd = 0
    m, mu, xdd, ydd, g = 0.1, 0.3, 0.7, 0.2, 9.8
    Ff = m / 2 * (-2 / mu * xdd + ydd + g)
    Fr = m / 2 * (2 / mu * xdd + ydd + g)
    assert abs(mu * (Fr - Ff) - m * xdd) > 0.5 * m * xdd
    F = ojax.ground_reaction_forces(xdd, ydd, mu, m, 1, g)
    np.testing.assert_allclose(mu * (F.F_rear - F.F_front), m * xdd, rtol=1e-12)


def test_second_difference_periodic_matches_numpy():
    K, dT, stride = 12, 0.05, 0.3
    t = np.arange(K) * dT
    x = stride * t / (K * dT) + 0.01 * np.sin(2 * np.pi * t / (K * dT))
    ext = np.concatenate([[x[-1] - stride], x, [x[0] + stride]])
    ref = (ext[2:] - 2 * ext[1:-1] + ext[:-2]) / dT**2
    np.testing.assert_allclose(second_difference(jnp.asarray(x), dT, stride), ref, rtol=1e-12)


def _grippy(d, sole=1.5, toe=0.1):
    f = np.float64
    return d.replace(mu_toe_f=f(toe), mu_toe_r=f(toe), mu_sole_f=f(sole), mu_sole_r=f(sole))


def test_cycle_no_slip_stride_and_newton():
    d = _grippy(ojax.CrawlDesign().astype(jnp.float64).replace(h_f=jnp.float64(0.018)))
    n = 12
    th = ojax.actuation_profile(0.1, 0.5, n)
    c = ojax.crawl_cycle(th, 1.0 / (2 * n), d)
    assert bool(c.feasible) and float(c.hold.min()) > 0.999
    hc = ojax.half_cycle_displacement(0.1, 0.5, d)
    np.testing.assert_allclose(c.stride, hc.dx_1 + hc.dx_2, rtol=2e-3)
    np.testing.assert_allclose(c.dy, hc.dy, atol=1e-12)
    # Newton's law per sample: x with the anchored foot's friction forward, y with weight
    m, g = float(d.mass), 9.8
    fx = np.where(c.phase == 0, c.F_F_front - c.F_F_rear, c.F_F_rear - c.F_F_front)
    np.testing.assert_allclose(fx, m * np.asarray(c.xdd), atol=1e-12)
    np.testing.assert_allclose(c.F_R_front + c.F_R_rear - m * g, m * np.asarray(c.ydd), atol=1e-12)
    # sliding toe: F_F = mu_toe F_R
    slide = np.where(c.phase == 0, c.F_F_rear / c.F_R_rear, c.F_F_front / c.F_R_front)
    np.testing.assert_allclose(slide, 0.1, rtol=1e-12)
    # x follows the anchored foot's CoG offsets (Eqs. 15-16)
    st_ = body_state(c.theta, d)
    co = cog_offsets(st_, d)
    k = n // 2
    np.testing.assert_allclose(c.x[k] - c.x[0], co.X_f[k] - co.X_f[0], rtol=1e-3)


def test_cycle_reverse_friction_reverses_gait():
    base = ojax.CrawlDesign().astype(jnp.float64).replace(h_f=jnp.float64(0.018))
    th = ojax.actuation_profile(0.1, 0.5, 8)
    fwd = ojax.crawl_cycle(th, 1 / 16, _grippy(base))
    rev = ojax.crawl_cycle(th, 1 / 16, _grippy(base, sole=0.1, toe=1.5))
    assert float(rev.hold.max()) < 1e-3  # no sole can hold: the toes anchor instead
    np.testing.assert_allclose(rev.stride, -fwd.stride, rtol=5e-3)


def test_objectives_mask_infeasible_without_nan():
    d = ojax.CrawlDesign()
    bad = [
        d,  # feasible reference
        d.replace(L=np.float32(0.2)),  # too long for the 110 mm envelope
        d.replace(h_f=np.float32(0.09), h_r=np.float32(0.09)),  # too tall
        d.replace(b_f=np.float32(-0.01)),  # invalid parameter
        d.replace(mu_toe_f=np.float32(np.nan)),  # NaN input
        d.replace(h_f=np.float32(0.06)),  # no Eq. 12 root with legs within 90 deg
    ]
    batch = jax.tree_util.tree_map(lambda *x: jnp.stack(x), *bad)
    o = jax.jit(jax.vmap(ojax.crawl_objectives))(batch)
    np.testing.assert_array_equal(np.asarray(o.feasible), [True] + [False] * 5)
    for v in o:
        assert np.all(np.isfinite(np.asarray(v, dtype=np.float64)))
    assert float(o.stride[0]) > 0
    # vmap == loop
    for k, dd in enumerate(bad[:2]):
        ok = ojax.crawl_objectives(dd)
        np.testing.assert_allclose(o.stride[k], ok.stride, rtol=1e-5)


def test_cycle_stride_gradient_matches_fd():
    d = ojax.CrawlDesign().astype(jnp.float64).replace(h_f=jnp.float64(0.018))
    th = ojax.actuation_profile(0.1, 0.5, 6)

    def stride(dd):
        return ojax.crawl_cycle(th, 1 / 12, dd).stride

    g = jax.grad(stride)(d)
    for f in ("h_f", "L", "mu_sole_f", "mu_toe_r"):
        x0 = float(getattr(d, f))
        e = 1e-6
        ref = (
            float(stride(d.replace(**{f: jnp.float64(x0 + e)})))
            - float(stride(d.replace(**{f: jnp.float64(x0 - e)})))
        ) / (2 * e)
        np.testing.assert_allclose(getattr(g, f), ref, rtol=1e-5, atol=1e-10)


def test_closed_form_solver_equals_newton_with_gradients():
    d = ojax.CrawlDesign().astype(jnp.float64).replace(h_f=jnp.float64(0.019))
    bad = d.replace(h_f=jnp.float64(0.06))  # no root inside the bracket
    batch = jax.tree_util.tree_map(lambda *x: jnp.stack(x), d, bad)
    on = jax.vmap(lambda dd: ojax.crawl_objectives(dd, solver="newton"))(batch)
    oc = jax.vmap(lambda dd: ojax.crawl_objectives(dd, solver="closed"))(batch)
    np.testing.assert_array_equal(np.asarray(on.feasible), np.asarray(oc.feasible))
    np.testing.assert_allclose(oc.stride, on.stride, rtol=1e-10, atol=1e-14)
    gn = jax.grad(lambda dd: ojax.crawl_objectives(dd, solver="newton").stride)(d)
    gc = jax.grad(lambda dd: ojax.crawl_objectives(dd, solver="closed").stride)(d)
    for name in ("h_f", "L", "b_r"):
        np.testing.assert_allclose(getattr(gc, name), getattr(gn, name), rtol=1e-8)
