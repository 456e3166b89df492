"""Crawling geometry (Eqs. 8-17) and the implicit-diff root finder, against independent
NumPy/scipy float64 references."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.optimize
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st

import ojax
from ojax.crawl.geometry import beta_closed_form, beta_residual, body_path
from ojax.numerics.rootfind import bracketed_root
from tests.crawl.strategies import designs, to_design

MM = 1e-3


# ----------------------------------------------------------------------------- references
def np_leg(alpha, h, H, b, r):
    """Eqs. 8-9 written out in NumPy."""
    m = h * np.cos(alpha) - (b - r) * np.sin(alpha) + (H + r) * np.cos(alpha)
    n = h * np.sin(alpha) + (b - r) * np.cos(alpha) + (H + r) * np.sin(alpha)
    return np.sqrt(m**2 + n**2), np.arctan(n / m), m, n


def np_g(beta, theta, d):
    """Eq. 12 (chord form) with Eq. 14 substituted, NumPy."""
    lf, af, _, _ = np_leg(theta - beta, d["h_f"], d["H_f"], d["b_f"], d["r_f"])
    lr, ar, _, _ = np_leg(theta + beta, d["h_r"], d["H_r"], d["b_r"], d["r_r"])
    a = d["L"] / theta * np.sin(theta)
    return a * np.sin(beta) - (lf * np.cos(af) - lr * np.cos(ar))


def np_beta(theta, d):
    """Eq. 12's root on the bracket of ``body_state`` (legs within +-90 deg of vertical), or
    None where Eq. 12 keeps one sign over it (its root lies outside)."""
    half = np.pi / 2 - abs(theta) - 1e-4
    try:
        return scipy.optimize.brentq(np_g, -half, half, args=(theta, d), xtol=1e-15, rtol=1e-14)
    except ValueError:  # f(a) and f(b) of one sign
        return None


def np_half_cycle(theta0, theta1, d):
    """Eqs. 15-17 as printed (dx), with the CoG height as mean of the end heights (dy)."""
    out = {}
    for k, th in ((0, theta0), (1, theta1)):
        b = np_beta(th, d)
        lf, af, _, _ = np_leg(th - b, d["h_f"], d["H_f"], d["b_f"], d["r_f"])
        lr, ar, _, _ = np_leg(th + b, d["h_r"], d["H_r"], d["b_r"], d["r_r"])
        out[k] = dict(b=b, a=d["L"] / th * np.sin(th), lf=lf, af=af, lr=lr, ar=ar)
    s0, s1 = out[0], out[1]
    chord = s0["a"] / 2 * np.cos(s0["b"]) - s1["a"] / 2 * np.cos(s1["b"])
    dx1 = (
        s1["lf"] * np.sin(s1["af"])
        - s0["lf"] * np.sin(s0["af"])
        + chord
        + d["r_f"] * (s1["af"] - s0["af"])
    )
    dx2 = (
        s0["lr"] * np.sin(s0["ar"])
        - s1["lr"] * np.sin(s1["ar"])
        + chord
        + d["r_r"] * (s0["ar"] - s1["ar"])
    )

    def y(s):
        return 0.5 * (s["lf"] * np.cos(s["af"]) + s["lr"] * np.cos(s["ar"]))

    def e(s):
        return s["lf"] * np.cos(s["af"]) - s["lr"] * np.cos(s["ar"])

    return dx1, dx2, y(s1) - y(s0), 0.5 * (e(s1) - e(s0))


# ---------------------------------------------------------------------------------- tests
@settings(max_examples=25, deadline=None)
@given(
    alpha=st.floats(-1.2, 1.2),
    h=st.floats(1 * MM, 40 * MM),
    H=st.floats(1 * MM, 40 * MM),
    b=st.floats(1 * MM, 30 * MM),
    r=st.floats(0.5 * MM, 10 * MM),
)
def test_leg_equivalent_matches_numpy(alpha, h, H, b, r):
    e = ojax.leg_equivalent(jnp.float64(alpha), h, H, b, r)
    l, a, m, n = np_leg(alpha, h, H, b, r)
    np.testing.assert_allclose([e.l, e.m, e.n], [l, m, n], rtol=1e-12, atol=1e-15)
    if m > 0:  # arctan(n/m) and arctan2 agree on m > 0
        np.testing.assert_allclose(e.alpha_eq, a, rtol=1e-12, atol=1e-14)
    # l does not depend on alpha; alpha' = alpha + arctan((b - r) / (h + H + r))
    np.testing.assert_allclose(e.l, np.hypot(h + H + r, b - r), rtol=1e-12)
    np.testing.assert_allclose(e.alpha_eq, alpha + np.arctan2(b - r, h + H + r), atol=1e-12)


#: A design whose only root of NumPy's Eq. 12 has the rear end below the ground.
NO_FEASIBLE_ROOT = dict(
    h_f=0.0234375, H_f=0.01953125, b_f=0.0078125, r_f=0.00390625, h_r=0.015625,
    H_r=0.015625, b_r=0.01171875, r_r=0.00390625, L=0.0703125,
)  # fmt: skip


@settings(max_examples=20, deadline=None)
@given(d=designs, theta=st.floats(0.02, 0.7))
@example(d=NO_FEASIBLE_ROOT, theta=0.625)
def test_body_state_residuals_and_brentq(d, theta):
    design = to_design(d)
    s = ojax.body_state(jnp.float64(theta), design)
    ref = np_beta(theta, d)
    if ref is None:  # no root on the bracket: none for body_state either
        assert not bool(s.converged)
        return
    # Eq. 9's arctan(n/m) equals arctan2 only while both body ends are above the ground
    # (m > 0); below it the state is infeasible (crawl_cycle's contact mask)
    ref_ok = (
        np_leg(theta - ref, d["h_f"], d["H_f"], d["b_f"], d["r_f"])[2] > 0
        and np_leg(theta + ref, d["h_r"], d["H_r"], d["b_r"], d["r_r"])[2] > 0
    )
    if not bool(s.converged):
        # no root with both legs within +-90 deg of vertical (the contract): then NumPy's
        # root is one of arctan's other branch, and Eq. 12 has one sign over the bracket
        assert not ref_ok
        half = np.pi / 2 - theta - 1e-4
        ends = [
            float(beta_residual(jnp.float64(b), jnp.float64(theta), design)) for b in (-half, half)
        ]
        assert ends[0] * ends[1] > 0
        return
    m_ok = [np_leg(theta - b, d["h_f"], d["H_f"], d["b_f"], d["r_f"])[2] > 0 for b in (ref, s.beta)]
    m_ok += [
        np_leg(theta + b, d["h_r"], d["H_r"], d["b_r"], d["r_r"])[2] > 0 for b in (ref, s.beta)
    ]
    assume(all(m_ok))
    np.testing.assert_allclose(s.beta, ref, atol=1e-10)
    # Eq. 13 chord, Eq. 14 angle sums, Eq. 12 residual (direct form and NumPy form)
    np.testing.assert_allclose(s.chord, d["L"] / theta * np.sin(theta), rtol=1e-12)
    np.testing.assert_allclose(s.alpha_f + s.beta, theta, atol=1e-14)
    np.testing.assert_allclose(s.alpha_r - s.beta, theta, atol=1e-14)
    assert abs(float(beta_residual(s.beta, jnp.float64(theta), design))) < 1e-13
    assert abs(np_g(float(s.beta), theta, d)) < 1e-13
    np.testing.assert_allclose(beta_closed_form(jnp.float64(theta), design), ref, atol=1e-10)


def test_theta_zero_limit_is_finite():
    d = ojax.CrawlDesign().astype(jnp.float64).replace(h_f=jnp.float64(0.02))
    th = jnp.array([0.0, 1e-9, 1e-4, 2e-3])
    s = ojax.body_state(th, d)
    assert np.all(np.asarray(s.converged))
    np.testing.assert_allclose(s.chord, d.L * np.sinc(np.asarray(th) / np.pi), rtol=1e-12)
    g = jax.grad(lambda t: ojax.body_state(t, d).beta)(0.0)
    assert np.isfinite(g)
    np.testing.assert_allclose(s.beta[0], s.beta[1], atol=1e-8)


def fd(f, x, eps=1e-6):
    return (f(x + eps) - f(x - eps)) / (2 * eps)


@pytest.mark.parametrize("field", ["theta", "h_f", "b_r", "L", "r_f"])
def test_beta_implicit_gradient_matches_fd(field):
    base = ojax.CrawlDesign().astype(jnp.float64).replace(h_f=jnp.float64(0.02))
    th0 = 0.35

    def beta_of(x):
        if field == "theta":
            return ojax.body_state(x, base).beta
        return ojax.body_state(jnp.float64(th0), base.replace(**{field: x})).beta

    x0 = th0 if field == "theta" else float(getattr(base, field))
    g = jax.grad(beta_of)(jnp.float64(x0))
    ref = fd(lambda x: float(beta_of(jnp.float64(x))), x0, 1e-7)
    np.testing.assert_allclose(g, ref, rtol=1e-6, atol=1e-8)


def test_stride_gradient_matches_fd():
    base = ojax.CrawlDesign().astype(jnp.float64).replace(h_f=jnp.float64(0.018))

    def stride(d):
        hc = ojax.half_cycle_displacement(0.1, 0.5, d, rear="mirror")
        return hc.dx_1 + hc.dx_2 + 0.3 * hc.dy

    g = jax.grad(stride)(base)
    for f in ("h_f", "H_r", "b_f", "r_r", "L"):
        x0 = float(getattr(base, f))
        ref = fd(lambda x, f=f: float(stride(base.replace(**{f: jnp.float64(x)}))), x0, 1e-7)
        np.testing.assert_allclose(getattr(g, f), ref, rtol=1e-6, atol=1e-9)


@settings(max_examples=10, deadline=None)
@given(d=designs, th=st.tuples(st.floats(0.05, 0.3), st.floats(0.35, 0.7)))
def test_half_cycle_matches_numpy(d, th):
    for t in th:  # both body ends above the ground (see test_body_state_residuals_and_brentq)
        b = np_beta(t, d)
        assume(b is not None)
        assume(np_leg(t - b, d["h_f"], d["H_f"], d["b_f"], d["r_f"])[2] > 0)
        assume(np_leg(t + b, d["h_r"], d["H_r"], d["b_r"], d["r_r"])[2] > 0)
    hc = ojax.half_cycle_displacement(
        jnp.float64(th[0]), jnp.float64(th[1]), to_design(d), rear="printed"
    )
    np.testing.assert_allclose(
        [hc.dx_1, hc.dx_2, hc.dy, hc.dy_printed], np_half_cycle(th[0], th[1], d), atol=1e-12
    )


def test_symmetric_design_printed_stride_is_chord_change():
    d = ojax.CrawlDesign().astype(jnp.float64)
    hc = ojax.half_cycle_displacement(0.1, 0.5, d, rear="printed")
    assert abs(float(hc.dy_printed)) < 1e-15  # symmetric legs: beta = 0
    np.testing.assert_allclose(
        hc.dx_1 + hc.dx_2, d.L * (np.sin(0.1) / 0.1 - np.sin(0.5) / 0.5), rtol=1e-12
    )


def test_jit_vmap_loop_and_float32():
    # float32 leaves (the default design follows JAX's default dtype: float64 under x64)
    d = ojax.CrawlDesign().astype(jnp.float32).replace(h_f=np.float32(0.02))
    th = jnp.linspace(0.0, 0.8, 5, dtype=jnp.float32)
    with jax.disable_jit():  # op by op (ojax.body_state is compiled)
        eager = ojax.body_state(th, d)
    jitted = jax.jit(ojax.body_state)(th, d)
    loop = [ojax.body_state(t, d).beta for t in th]
    assert eager.beta.dtype == jnp.float32
    np.testing.assert_allclose(eager.beta, jitted.beta, atol=1e-6)
    np.testing.assert_allclose(eager.beta, np.array(loop), atol=1e-6)
    s64 = ojax.body_state(th.astype(jnp.float64), d.astype(jnp.float64))
    np.testing.assert_allclose(eager.beta, s64.beta, atol=1e-5)
    # a batch of designs: vmap == loop, and body_path == pointwise solves
    ds = [d.replace(h_r=np.float32(v)) for v in (0.01, 0.015, 0.02)]
    batch = jax.tree_util.tree_map(lambda *x: jnp.stack(x), *ds)
    vm = jax.vmap(lambda dd: body_path(th, dd).beta)(batch)
    for k, dd in enumerate(ds):
        pt = ojax.body_state(th, dd)
        ok = np.asarray(pt.converged)
        assert ok[:3].all()
        np.testing.assert_allclose(vm[k][ok], pt.beta[ok], atol=1e-6)


def test_no_root_is_a_mask_not_nan():
    # a long front leg: at theta = 0.6 the root (closed form) needs a leg beyond 90 deg
    d = ojax.CrawlDesign().astype(jnp.float64).replace(h_f=jnp.float64(0.06))
    th = jnp.array([0.6, 1.2, 1.7])
    s = ojax.body_state(th, d)
    outside = np.abs(np.asarray(beta_closed_form(th, d))) > np.pi / 2 - np.asarray(th)
    np.testing.assert_array_equal(np.asarray(s.converged), [False, True, False])
    assert outside[0] and not outside[1]
    for v in s:
        assert np.all(np.isfinite(np.asarray(v, dtype=np.float64)))


# ------------------------------------------------------------------------- root finder
def _cubic(x, c):
    return x**3 - c * x - 1.0


@settings(max_examples=20, deadline=None)
@given(c=st.floats(-2.0, 5.0))
def test_bracketed_root_matches_brentq_and_fd(c):
    r = bracketed_root(_cubic, 0.0, 4.0, (jnp.float64(c),))
    ref = scipy.optimize.brentq(lambda x: x**3 - c * x - 1.0, 0.0, 4.0, xtol=1e-15)
    assert bool(r.converged)
    np.testing.assert_allclose(r.x, ref, atol=1e-12)
    g = jax.grad(lambda cc: bracketed_root(_cubic, 0.0, 4.0, (cc,)).x)(jnp.float64(c))
    # implicit function theorem, by hand: dx/dc = x / (3 x^2 - c)
    np.testing.assert_allclose(g, ref / (3 * ref**2 - c), rtol=1e-9)


def test_bracketed_root_unbracketed_is_masked():
    r = jax.vmap(lambda c: bracketed_root(_cubic, 0.0, 1.0, (c,)))(jnp.array([10.0, 0.0]))
    assert not bool(r.converged[0]) and bool(r.converged[1])
    assert np.all(np.isfinite(np.asarray(r.x)))
    g = jax.grad(lambda c: bracketed_root(_cubic, 0.0, 1.0, (c,)).x)(10.0)
    assert float(g) == 0.0
