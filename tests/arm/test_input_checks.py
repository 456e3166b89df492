"""Bad input to the arm model: a ValueError naming the argument."""

import math

import jax.numpy as jnp
import numpy as np
import pytest

import ojax


@pytest.mark.parametrize("shape", [(2,), (4,), (5, 2), ()])
def test_arm_fk_needs_three_joints(shape):
    with pytest.raises(ValueError, match="q"):
        ojax.arm_fk(jnp.zeros(shape), ojax.ArmDesign())


@pytest.mark.parametrize("n", [2.5, 1, 0, -3, True, "8"])
def test_workspace_rejects_bad_n(n):
    with pytest.raises(ValueError, match="n"):
        ojax.workspace(ojax.ArmDesign(), n)


@pytest.mark.parametrize("area", [-1e-6, math.nan, math.inf, np.array([0.1, -0.2])])
def test_thrust_rejects_negative_or_non_finite_area(area):
    with pytest.raises(ValueError, match="area"):
        ojax.thrust(area, 0.1, ojax.Fluid())


def test_thrust_of_a_valid_area_is_the_formula():
    f = ojax.Fluid()
    np.testing.assert_allclose(
        ojax.thrust(np.array([0.0, 2e-4]), 0.3, f),
        0.5 * float(f.C_d) * float(f.rho) * np.array([0.0, 2e-4]) * 0.09,
        rtol=1e-6,
    )
