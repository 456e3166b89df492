"""Strokes optimized through the self-propelled swimmer: speed and efficiency objectives.

One compiled optimizer (the objective's weights are arrays, so both objectives share it), a
few Adam steps from the impulse optimum; references: the swimmer itself (the optimum's
reported speed is ``swim_simulate``'s) and ``cycle_metrics``' smoothness.
"""

import jax.numpy as jnp
import numpy as np
import pytest

import ojax
from ojax.swim.selfprop_opt import COT_SCALE, SPEED_PENALTY, SPEED_SCALE, smoothness
from tests.swim.strokes import IMPULSE

ARM = ojax.ArmDesign.create(dtype=np.float64)
FL = ojax.Fluid.create(dtype=np.float64)
BODY = ojax.SwimBody.create(dtype=np.float64)
KW = dict(body=BODY, fluid=FL, K=3, dt=1 / 32, newton_steps=6, m=32, steps=(4, 0), lr=0.02)


def test_smoothness_is_cycle_metrics_smoothness():
    np.testing.assert_allclose(
        float(smoothness(jnp.asarray(IMPULSE), ARM, 1.0, 64)),
        float(ojax.cycle_metrics(IMPULSE, ARM, FL, m=64).smoothness),
        rtol=1e-12,
    )


def test_speed_and_efficiency_objectives_improve_on_their_start():
    spd = ojax.optimize_swim_stroke(ARM, IMPULSE, objective="speed", **KW)
    R0 = float(smoothness(jnp.asarray(IMPULSE), ARM, 1.0, 32))
    u0 = (float(spd.init_objective) + 5.0 * R0) * SPEED_SCALE  # the start's cruising speed
    assert 0.11 < u0 < 0.125  # the impulse optimum swims at 117 mm/s (MODEL.md)
    assert float(spd.objective) > float(spd.init_objective)
    assert bool(np.all(np.isfinite(np.asarray(spd.history))))
    assert float(spd.objective) == pytest.approx(float(np.max(spd.history)), rel=1e-12)
    # Phi = u / SPEED_SCALE - reg R at the returned stroke, through the swimmer itself
    r = spd.swim
    R = float(smoothness(spd.coef, ARM, 1.0, 32))
    np.testing.assert_allclose(
        float(spd.objective), float(r.cruise_speed) / SPEED_SCALE - 5.0 * R, rtol=1e-8
    )
    assert bool(r.converged) and float(r.cruise_speed) > u0  # faster than the start
    # efficiency at 80 % of the start's speed: the penalty pulls the speed down
    target = 0.8 * u0
    eff = ojax.optimize_swim_stroke(ARM, IMPULSE, objective="efficiency", target_speed=target, **KW)
    assert float(eff.objective) > float(eff.init_objective)
    e = eff.swim
    phi = (
        -float(e.cost_of_transport) / COT_SCALE
        - SPEED_PENALTY * (float(e.cruise_speed) / target - 1.0) ** 2
        - 5.0 * float(smoothness(eff.coef, ARM, 1.0, 32))
    )
    np.testing.assert_allclose(float(eff.objective), phi, rtol=1e-8)
    assert abs(float(e.cruise_speed) / target - 1.0) < abs(u0 / target - 1.0)


def test_bad_input_raises_value_error():
    with pytest.raises(ValueError, match="objective must be one of"):
        ojax.optimize_swim_stroke(ARM, objective="fast")
    with pytest.raises(ValueError, match="target_speed"):
        ojax.optimize_swim_stroke(ARM, objective="efficiency")
    with pytest.raises(ValueError, match="target_speed must be a finite real number"):
        ojax.optimize_swim_stroke(ARM, objective="efficiency", target_speed=-0.1)
    with pytest.raises(ValueError, match="body: surge_drag must be >= 0"):
        ojax.optimize_swim_stroke(ARM, body=BODY.replace(surge_drag=np.float64(-1.0)))
    with pytest.raises(ValueError, match="steps"):
        ojax.optimize_swim_stroke(ARM, steps=(0, 0))
    with pytest.raises(ValueError, match="init must be"):
        ojax.optimize_swim_stroke(ARM, init=np.zeros((4, 2)))
