"""Path following: the rollout over periods against :func:`ojax.swim_simulate`, the stroke
blend against an independent Fourier evaluation, gradients of the path loss against central
differences (float64), the optimizer on a tiny course, bad input.

Compilation dominates: the tiny cases share one stroke size (K = 2), one step count and
one jitted loss-and-gradient.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import ojax
from ojax.swim.selfprop_path import (
    PathConfig,
    blend_strokes,
    course_length,
    figure_eight_course,
    follow_path,
    path_loss,
    reference_points,
    reverse_stroke,
    rollout_cycles,
    square_course,
)
from tests.swim.strokes import smooth_pair

ARM = ojax.ArmDesign.create(dtype=np.float64)
FL = ojax.Fluid.create(dtype=np.float64)
BODY = ojax.SwimBody.create(dtype=np.float64)
_rng = np.random.default_rng(3)
C1, C2 = smooth_pair(2, _rng, noise=0.1, spread=0.25)
STEPS = 16


def _fourier_q(coef, t, period=1.0):
    """q(t) (n, 3) of (2K+1, 3) coefficients, NumPy float64 (q = qc + qr sin(B c))."""
    K = (coef.shape[0] - 1) // 2
    w = 2 * np.pi / period
    k = np.arange(1, K + 1)
    B = np.concatenate(
        [np.ones((len(t), 1)), np.cos(w * np.outer(t, k)), np.sin(w * np.outer(t, k))], 1
    )
    lo, hi = np.asarray(ARM.q_min), np.asarray(ARM.q_max)
    return 0.5 * (lo + hi) + 0.5 * (hi - lo) * np.sin(B @ coef)


def test_reverse_stroke_is_the_time_reversal_and_the_blend_keeps_q0():
    t = np.linspace(0.0, 1.0, 11)
    np.testing.assert_allclose(
        _fourier_q(np.asarray(reverse_stroke(C1)), t), _fourier_q(C1, -t), atol=1e-14
    )
    L, R = blend_strokes(jnp.asarray(C1), jnp.asarray([[0.0, 1.0], [0.3, 0.7]]))
    np.testing.assert_array_equal(np.asarray(L[0]), C1)
    np.testing.assert_allclose(np.asarray(R[0]), np.asarray(reverse_stroke(C1)), atol=0)
    for c in (L[1], R[1]):  # every blend starts the period where the base stroke does
        np.testing.assert_allclose(
            _fourier_q(np.asarray(c), [0.0]), _fourier_q(C1, [0.0]), atol=1e-14
        )


def test_rollout_with_the_same_strokes_every_period_is_swim_simulates_run():
    n = 3
    roll = jax.jit(rollout_cycles, static_argnames=("period", "steps"))(
        jnp.tile(C1, (n, 1, 1)), jnp.tile(C2, (n, 1, 1)), ARM, BODY, FL, period=1.0, steps=STEPS
    )
    ref = ojax.swim_simulate(C1, C2, ARM, BODY, FL, n_cycles=n, dt=1 / STEPS, newton_steps=2)
    np.testing.assert_allclose(np.asarray(roll.t), np.asarray(ref.t), atol=1e-15)
    np.testing.assert_allclose(np.asarray(roll.pose), np.asarray(ref.pose), rtol=0, atol=1e-13)
    np.testing.assert_allclose(np.asarray(roll.velocity), np.asarray(ref.velocity), atol=1e-13)
    np.testing.assert_allclose(
        np.asarray(roll.cycle_pose), np.asarray(ref.pose)[::STEPS], atol=1e-13
    )
    assert bool(roll.ok) and abs(float(ref.pose[-1, 2])) > 1e-3  # an asymmetric pair turns


@pytest.fixture(scope="module")
def loss_and_grad():
    cfg = PathConfig(period=1.0, steps=8)
    ref = jnp.asarray([[0.02, 0.005], [0.05, 0.02]])

    def f(p):
        return path_loss(p, jnp.asarray(C1), ref, 0.1, ARM, BODY, FL, cfg)[0]

    return jax.jit(jax.value_and_grad(f))


def test_path_loss_gradient_matches_central_differences(loss_and_grad):
    vg = loss_and_grad
    p = jnp.asarray(_rng.normal(size=(2, 2)))
    v, g = vg(p)
    h = 1e-5
    fd = np.zeros((2, 2))
    for i in range(2):
        for j in range(2):
            e = jnp.zeros((2, 2)).at[i, j].set(h)
            fd[i, j] = (float(vg(p + e)[0]) - float(vg(p - e)[0])) / (2 * h)  # one compile
    np.testing.assert_allclose(np.asarray(g), fd, rtol=1e-6, atol=1e-9 * np.max(np.abs(fd)))
    assert np.isfinite(float(v)) and np.max(np.abs(fd)) > 0


def test_courses_and_reference_points():
    sq = square_course(0.3)
    assert course_length(sq) == pytest.approx(1.2)
    ref = reference_points(sq, 0.1, 1.0, 14)
    np.testing.assert_allclose(ref[2], [0.3, 0.0], atol=1e-15)  # 0.3 m along: the first corner
    np.testing.assert_allclose(ref[4], [0.3, 0.2], atol=1e-15)
    np.testing.assert_allclose(ref[-1], [0.0, 0.0], atol=1e-15)  # past the end: the last waypoint
    e8 = figure_eight_course(0.3, 16)
    np.testing.assert_allclose(e8[0], e8[-1], atol=1e-15)
    assert np.ptp(e8[:, 0]) == pytest.approx(0.6) and np.ptp(e8[:, 1]) == pytest.approx(0.3)


def test_follow_path_lowers_the_loss_on_a_tiny_course():
    r = follow_path(
        C1, [[0.0, 0.0], [0.03, 0.01]], ARM, BODY, FL, speed=0.02, n_cycles=2, steps=8,
        adam_steps=4, stages=2,
    )  # fmt: skip
    assert bool(r.converged) and float(r.loss) <= float(r.init_loss)
    assert r.beta.shape == (2, 2) and np.all((np.asarray(r.beta) > 0) & (np.asarray(r.beta) < 1))
    assert r.waypoint_error.shape == (2,) and float(r.waypoint_error[0]) == 0.0
    assert np.isfinite(float(r.rms_error)) and float(r.max_error) >= float(r.rms_error)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(base=np.zeros((4, 3))), "base"),
        (dict(base=np.full((3, 3), np.nan)), "base"),
        (dict(waypoints=[[0.1, 0.0], [0.2, 0.0]]), "waypoints"),
        (dict(waypoints=[[0.0, 0.0], [np.nan, 0.0]]), "waypoints"),
        (dict(waypoints=[[0.0, 0.0]]), "waypoints"),
        (dict(speed=0.0), "speed"),
        (dict(steps=2), "steps"),
        (dict(adam_steps=2, stages=3), "adam_steps"),
        (dict(n_cycles=0), "n_cycles"),
        (dict(body=ojax.SwimBody.create(surge_drag=-1.0)), "surge_drag"),
    ],
)
def test_follow_path_bad_input_names_the_field(kwargs, field):
    args = dict(base=np.zeros((3, 3)), waypoints=[[0.0, 0.0], [0.1, 0.0]])
    args.update(kwargs)
    with pytest.raises(ValueError, match=field):
        follow_path(args.pop("base"), args.pop("waypoints"), **args)
