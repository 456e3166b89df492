"""Smooth periodic joint trajectories (ojax.trajectory): periodicity, limits, derivatives, fits."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import ojax
from ojax.swim import trajectory as tj

D64 = ojax.ArmDesign().astype(jnp.float64)


def _coef(seed, K, scale):
    return np.random.default_rng(seed).normal(size=(2 * K + 1, 3)) * scale


def numpy_fourier(t, coef, T):
    """Independent float64 evaluation of z(t) = c0 + sum a_k cos(k w t) + b_k sin(k w t)."""
    K = (coef.shape[0] - 1) // 2
    w = 2 * np.pi / T
    z = np.tile(coef[0], (len(t), 1))
    for k in range(1, K + 1):
        z = z + np.outer(np.cos(k * w * t), coef[k]) + np.outer(np.sin(k * w * t), coef[K + k])
    return z


@settings(max_examples=12, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    K=st.integers(1, 5),
    T=st.floats(0.2, 5.0),
    scale=st.floats(0.1, 20.0),
)
def test_periodic_within_limits_and_matches_numpy(seed, K, T, scale):
    coef = _coef(seed, K, scale)
    t = np.concatenate([np.linspace(0, T, 37), [0.0, T]])
    tr = ojax.evaluate_trajectory(jnp.asarray(coef), jnp.asarray(t), D64, T)
    q = np.asarray(tr.q)
    lo, hi = np.asarray(D64.q_min), np.asarray(D64.q_max)
    # joint limits never violated, for any coefficients (smooth reparametrization, no clip)
    assert np.all(q >= lo - 1e-12) and np.all(q <= hi + 1e-12)
    # reference: q = qc + qr sin(z) with z from an independent NumPy Fourier sum
    qref = 0.5 * (lo + hi) + 0.5 * (hi - lo) * np.sin(numpy_fourier(t, coef, T))
    np.testing.assert_allclose(q, qref, atol=1e-12)
    # periodicity: q(0) = q(T) with matching first and second derivatives
    for arr in (tr.q, tr.qd, tr.qdd):
        a = np.asarray(arr)
        scale_a = 1 + np.max(np.abs(a))
        np.testing.assert_allclose(a[-2], a[-1], atol=1e-9 * scale_a)


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 10_000), K=st.integers(1, 4))
def test_time_derivatives_against_central_differences(seed, K):
    T = 0.8
    coef = jnp.asarray(_coef(seed, K, 1.5))
    t = jnp.linspace(0.03, T - 0.03, 11)
    h = 2e-6

    def q_at(tt):
        return ojax.evaluate_trajectory(coef, tt, D64, T)

    tr = q_at(t)
    qd_fd = (q_at(t + h).q - q_at(t - h).q) / (2 * h)
    qdd_fd = (q_at(t + h).qd - q_at(t - h).qd) / (2 * h)
    np.testing.assert_allclose(tr.qd, qd_fd, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(tr.qdd, qdd_fd, rtol=1e-5, atol=1e-4)


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 10_000), K=st.integers(1, 4))
def test_fit_recovers_coefficients_on_the_principal_branch(seed, K):
    rng = np.random.default_rng(seed)
    coef = rng.normal(size=(2 * K + 1, 3)) * 0.15  # |z| < pi/2: arcsin inverts sin
    m = 4 * K + 3
    t = np.arange(m) / m
    q = ojax.evaluate_trajectory(jnp.asarray(coef), jnp.asarray(t), D64, 1.0).q
    fitted = ojax.fit_trajectory(q, jnp.asarray(t), D64, K, 1.0)
    np.testing.assert_allclose(fitted, coef, atol=1e-10)


def test_from_path_follows_a_closed_polyline_and_stays_inside():
    lo, hi = np.asarray(D64.q_min), np.asarray(D64.q_max)
    # a triangle touching the joint limits
    path = np.array([lo + 0.2 * (hi - lo), [hi[0], lo[1], hi[2]], [lo[0], hi[1], 0.5 * hi[2]]])
    coef = ojax.trajectory_from_path(path, D64, K=6)
    m = 64
    tr = ojax.evaluate_trajectory(coef, tj.time_grid(m, 1.0), D64, 1.0)
    ref = tj.resample_closed_path(path, m, 1.0)
    q = np.asarray(tr.q)
    assert np.all(q >= lo - 1e-12) and np.all(q <= hi + 1e-12)
    # rounded corners: close on average, never far
    err = np.abs(q - ref)
    assert err.mean() < 0.05 * (hi - lo).max()
    assert err.max() < 0.35 * (hi - lo).max()
    # the fit beats a constant (mean) trajectory by far
    assert err.mean() < 0.2 * np.abs(ref - ref.mean(0)).mean()


def test_path_times_constant_speed():
    path = np.array([[0.0, 0, 0], [1.0, 0, 0], [1.0, 2.0, 0]])
    t = tj.path_times(path, 2.0)
    # loop length 1 + 2 + sqrt(5)
    L = 3 + np.sqrt(5)
    np.testing.assert_allclose(t, [0.0, 2.0 / L, 6.0 / L])


def test_random_seed_is_deterministic_and_float32():
    a = ojax.random_trajectory(jax.random.PRNGKey(3), 3, dtype=jnp.float32)
    b = ojax.random_trajectory(jax.random.PRNGKey(3), 3, dtype=jnp.float32)
    assert a.dtype == jnp.float32 and a.shape == (7, 3)
    np.testing.assert_array_equal(a, b)
    d32 = ojax.ArmDesign.create(jnp.float32)
    tr = ojax.evaluate_trajectory(a, tj.time_grid(8, 1.0, jnp.float32), d32)
    assert tr.q.dtype == jnp.float32


def test_bad_input_raises_value_error():
    with pytest.raises(ValueError, match="2K\\+1"):
        ojax.evaluate_trajectory(jnp.zeros((4, 3)), jnp.zeros(3), D64)
    with pytest.raises(ValueError, match="m \\(samples"):
        tj.time_grid(2)
    with pytest.raises(ValueError, match="at least 2K"):
        ojax.fit_trajectory(jnp.zeros((3, 3)), jnp.zeros(3), D64, 3)
    with pytest.raises(ValueError, match="distinct"):
        tj.path_times(np.zeros((3, 3)))


def test_stroke_gif_frames_come_from_the_fk(tmp_path):
    from PIL import Image

    from ojax.cli import trajopt as ct
    from ojax.viz import trajopt as tp

    coef = jnp.asarray(_coef(11, 2, 1.0))
    q = ojax.evaluate_trajectory(coef, jnp.array([0.1, 0.6]), D64).q
    for qi in np.asarray(q):
        pts = ct.arm_points(qi, D64)  # chained DH frames (Eq. 19) drawn in the GIF
        assert pts.shape == (7, 3)
        np.testing.assert_allclose(pts[-1], ojax.arm_fk(jnp.asarray(qi), D64)[:3, 3], atol=1e-12)
    path = tp.animate_stroke(ct.stroke_frames(coef, D64, frames=4), tmp_path / "s.gif", dpi=30)
    with Image.open(path) as im:
        assert im.n_frames == 4


def test_cli_rejects_bad_arguments_with_exit_2(capsys):
    from ojax.cli.main import main

    with pytest.raises(SystemExit) as e:
        main(["trajopt", "--K", "0"])
    assert e.value.code == 2
    assert "--K" in capsys.readouterr().err
