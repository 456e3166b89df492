"""Turning and co-design of the self-propelled swimmer.

Turning: mirror symmetry (swapping the arms' strokes flips yaw rate and sway and keeps the
surge, in the model and through the whole optimizer), the optimizer's reported state
against an independent :func:`ojax.swim_simulate` run of its strokes, the optimized turn
at least as fast as a simple one (one arm's stroke weakened, to the same yaw rate by
Brent's method), an unreachable target flagged (never NaN), bad input. Co-design: the projection onto box and envelope
against SciPy's SLSQP, the box's designs feasible, bad input. One compiled optimizer batch
(three targets) serves the turning tests.
"""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.optimize import brentq, minimize

import ojax
from ojax.swim.arm_sweep import arm_design_feasible
from ojax.swim.selfprop_codesign import (
    CODESIGN_BOX,
    CODESIGN_FIELDS,
    LENGTH_WEIGHTS,
    MAX_ARM_LENGTH,
    codesign,
    design_params,
    project_unit,
    with_params,
)
from ojax.swim.selfprop_turn import TurnConfig, optimize_turn, turn_state
from tests.swim.strokes import smooth_pair

ARM = ojax.ArmDesign.create(dtype=np.float64)
FL = ojax.Fluid.create(dtype=np.float64)
BODY = ojax.SwimBody.create(dtype=np.float64)
_rng = np.random.default_rng(11)
C1, C2 = smooth_pair(1, _rng, noise=0.0, spread=0.3)
KW = dict(base=C1, steps=40, lr=0.05, grid=2, dt=1 / 16, m=8, newton_steps=5, n_cycles=2)
# rad/s; 50 rad/s (2900 deg/s) is out of reach; 0.1 rad/s (5.7 deg/s) a weaker left arm
# reaches (0.25 rad/s at rest)
TARGETS = [0.3, -0.3, 50.0, 0.1]


@pytest.fixture(scope="module")
def turns():
    return optimize_turn(ARM, TARGETS, body=BODY, fluid=FL, **KW)


def test_swapping_the_strokes_mirrors_the_turn():
    cfg = TurnConfig(steps=16, newton_steps=6)
    f = jax.jit(lambda a, b: turn_state(a, b, ARM, BODY, FL, jnp.zeros(3), cfg))
    _, u, v, r, res = f(C1, C2)
    _, u2, v2, r2, res2 = f(C2, C1)
    assert float(res) < 1e-4 and float(res2) < 1e-4
    assert abs(float(r)) > 1e-3
    np.testing.assert_allclose([float(u2), float(v2), float(r2)], [float(u), -float(v), -float(r)],
                               rtol=1e-9, atol=1e-13)  # fmt: skip


def test_the_optimizer_is_mirror_symmetric_and_reaches_its_targets(turns):
    t = turns
    assert t.left.shape == (len(TARGETS), 3, 3)
    np.testing.assert_allclose(np.asarray(t.left[0]), np.asarray(t.right[1]), atol=1e-9)
    np.testing.assert_allclose(np.asarray(t.right[0]), np.asarray(t.left[1]), atol=1e-9)
    np.testing.assert_allclose(float(t.yaw_rate[1]), -float(t.yaw_rate[0]), rtol=1e-8)
    for i in (0, 1):
        assert bool(t.converged[i]), (i, float(t.yaw_rate[i]))
        assert abs(float(t.yaw_rate[i]) - TARGETS[i]) <= math.radians(0.5)
        assert float(t.objective[i]) >= float(t.init_objective[i])


def test_the_reported_turn_is_swim_simulates(turns):
    """An independent run (start-up from rest, then the periodic orbit) of the strokes."""
    ref = ojax.swim_simulate(turns.left[0], turns.right[0], ARM, BODY, FL, n_cycles=2,
                             dt=1 / 16, newton_steps=8)  # fmt: skip
    assert bool(ref.converged)
    for a, b in ((turns.cruise_speed[0], ref.cruise_speed), (turns.yaw_rate[0], ref.yaw_rate),
                 (turns.sway_speed[0], ref.sway_speed)):  # fmt: skip
        np.testing.assert_allclose(float(a), float(b), rtol=1e-4, atol=1e-7)
    R = math.hypot(float(ref.cruise_speed), float(ref.sway_speed)) / abs(float(ref.yaw_rate))
    assert float(turns.turning_radius[0]) == pytest.approx(R, rel=1e-4)


def test_the_turn_is_at_least_as_fast_as_one_weaker_arm(turns):
    """The simple turn: the left arm's harmonics scaled by s in [0, 1] (the right arm's
    stroke the base), s from Brent's method on swim_simulate's yaw rate = the optimizer's."""
    r_opt, u_opt = float(turns.yaw_rate[3]), float(turns.cruise_speed[3])
    assert bool(turns.converged[3])

    def simple(s):
        c = C1.copy()
        c[1:] *= s
        return ojax.swim_simulate(c, C1, ARM, BODY, FL, n_cycles=2, dt=1 / 16, newton_steps=8)

    s = brentq(lambda s: float(simple(s).yaw_rate) - r_opt, 0.0, 1.0, xtol=1e-8)
    ref = simple(s)
    assert bool(ref.converged) and float(ref.yaw_rate) == pytest.approx(r_opt, rel=1e-6)
    # the straight stroke swims faster, and the turn keeps more of it than the simple one
    u_straight = float(simple(1.0).cruise_speed)
    assert float(ref.cruise_speed) < u_opt < u_straight
    np.testing.assert_allclose(float(turns.straight_speed[3]), u_straight, rtol=1e-6)


def test_an_unreachable_target_is_flagged_not_nan(turns):
    assert not bool(turns.converged[2])
    for field in turns._fields:
        assert np.all(np.isfinite(np.asarray(getattr(turns, field), dtype=np.float64)[2])), field
    assert abs(float(turns.yaw_rate[2])) < TARGETS[2]


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(target_yaw_rate=float("nan")), "target_yaw_rate"),
        (dict(target_yaw_rate=[0.1, float("inf")]), r"target_yaw_rate\[1\]"),
        (dict(target_yaw_rate=[]), "target_yaw_rate"),
        (dict(base=np.zeros((4, 3))), "base"),
        (dict(base=np.full((3, 3), np.nan)), "base"),
        (dict(steps=0), "steps"),
        (dict(grid=1), "grid"),
        (dict(lr=-1.0), "lr"),
        (dict(rate_tol=0.0), "rate_tol"),
        (dict(ramp=0.0), "ramp"),
        (dict(penalty_start=20.0), "penalty_start"),
        (dict(lr_decay=1.5), "lr_decay"),
        (dict(dt=2.0), "dt"),
        (dict(fluid=ojax.Fluid.create(C_d=-1.0)), "C_d"),
    ],
)
def test_optimize_turn_bad_input_names_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        optimize_turn(**{"target_yaw_rate": 0.2, **kwargs})


# ------------------------------------------------------------------------------ co-design
def _box():
    lo = np.array([CODESIGN_BOX[f][0] for f in CODESIGN_FIELDS])
    hi = np.array([CODESIGN_BOX[f][1] for f in CODESIGN_FIELDS])
    return lo, hi


def test_projection_onto_box_and_envelope_matches_slsqp():
    lo, hi = _box()
    c = np.asarray(LENGTH_WEIGHTS) * (hi - lo)
    d = MAX_ARM_LENGTH - np.dot(LENGTH_WEIGHTS, lo)
    proj = jax.jit(jax.vmap(project_unit))
    xs = _rng.uniform(-0.5, 1.5, size=(6, 5))
    ys = np.asarray(proj(jnp.asarray(xs)))
    for x, y in zip(xs, ys, strict=True):
        ref = minimize(lambda z, x=x: np.sum((z - x) ** 2), np.full(5, 0.2), method="SLSQP",
                       jac=lambda z, x=x: 2 * (z - x), bounds=[(0, 1)] * 5,
                       constraints=[{"type": "ineq", "fun": lambda z: d - c @ z, "jac": lambda z: -c}],
                       options={"ftol": 1e-14, "maxiter": 500})  # fmt: skip
        np.testing.assert_allclose(y, ref.x, atol=1e-7)
        assert c @ y <= d + 1e-12 and np.all((y >= 0) & (y <= 1))
    np.testing.assert_allclose(np.asarray(proj(jnp.asarray(ys))), ys, atol=1e-12)  # idempotent


def test_every_design_of_the_box_is_feasible():
    corners = np.array(np.meshgrid(*[[0.0, 1.0]] * 5, indexing="ij")).reshape(5, -1).T
    feas = jax.vmap(lambda x: arm_design_feasible(with_params(ARM, design_params(x))))(
        jnp.asarray(corners)
    )
    assert bool(jnp.all(feas))


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(base=np.zeros((2, 3))), "base"),
        (dict(start=[0.015, 0.02, 0.02, 0.03, 1e-3]), "start"),  # 130 mm > 110 mm
        (dict(start=[0.03, 0.015, 0.016, 0.02, 9e-4]), "start"),  # a outside the box
        (dict(steps=0), "steps"),
        (dict(dt=0.0), "dt"),
    ],
)
def test_codesign_bad_input_names_the_field(kwargs, field):
    args = {"base": np.zeros((3, 3)), **kwargs}
    with pytest.raises(ValueError, match=field):
        codesign(args.pop("base"), **args)
