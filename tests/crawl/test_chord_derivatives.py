"""Eq. 13's chord a = (L / theta) sin theta: value and derivatives in float32 and float64.

References: the closed-form derivatives of sin(x)/x in extended precision (numpy longdouble)
where they are well conditioned (x >= 0.05), and the Taylor series summed in exact rational
arithmetic below.
"""

import math
from fractions import Fraction

import jax
import jax.numpy as jnp
import numpy as np

import ojax

THETA = np.concatenate([np.geomspace(1e-6, 1.0, 40), [0.999, 1.0, 1.001], np.linspace(1.0, 1.6, 7)])


def _derivatives(dtype):
    f = lambda t: ojax.chord_length(t, jnp.asarray(1.0, dtype))  # noqa: E731
    d1, d2 = jax.grad(f), jax.grad(jax.grad(f))
    run = jax.jit(jax.vmap(lambda t: jnp.stack([f(t), d1(t), d2(t)])))
    return np.asarray(run(jnp.asarray(THETA, dtype)), np.float64)  # (T, 3)


def _series(x: float, k_max: int = 12):
    """sin(x)/x and its first two derivatives from the Taylor series, exact rationals."""
    xq = Fraction(x)
    v = d1 = d2 = Fraction(0)
    for k in range(k_max):
        c = Fraction((-1) ** k, math.factorial(2 * k + 1))
        v += c * xq ** (2 * k)
        if k >= 1:
            d1 += c * 2 * k * xq ** (2 * k - 1)
            d2 += c * 2 * k * (2 * k - 1) * xq ** (2 * k - 2)
    return float(v), float(d1), float(d2)


def _closed(x: float):
    x = np.longdouble(x)
    s, c = np.sin(x), np.cos(x)
    return float(s / x), float(c / x - s / x**2), float(-s / x - 2 * c / x**2 + 2 * s / x**3)


def test_float32_and_float64_derivatives_agree():
    """Relative 1e-5 across theta, also just above and below the series switch."""
    d32, d64 = _derivatives(jnp.float32), _derivatives(jnp.float64)
    assert np.all(np.isfinite(d32)) and np.all(np.isfinite(d64))
    # relative to each derivative's own scale near theta (d1 ~ -theta/3 -> 0 at 0)
    scale = np.maximum(np.abs(d64), np.array([1.0, 1e-30, 1e-30]))
    np.testing.assert_array_less(np.abs(d32 - d64) / scale, 1e-5)


def test_float64_against_extended_precision():
    got = _derivatives(jnp.float64)
    for k, x in enumerate(THETA):
        ref = _closed(float(x)) if x >= 0.05 else _series(float(x))
        # float64 round-off of each form: 1e-13 relative (d2's closed form cancels to about
        # 1e-15 relative at x = 0.05 in longdouble)
        np.testing.assert_allclose(got[k], ref, rtol=1e-12, err_msg=f"theta = {x}")
