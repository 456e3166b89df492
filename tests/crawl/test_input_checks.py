"""Bad input to the crawl model: a ValueError naming the argument, before any compile."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import ojax

TH = ojax.actuation_profile(0.1, 0.5, 4)
BAD_POSITIVE = st.sampled_from([0.0, -1.0, -1e-9, math.nan, math.inf, -math.inf])


@settings(max_examples=12, deadline=None)
@given(name=st.sampled_from(["dT", "tau", "g"]), value=BAD_POSITIVE)
def test_crawl_cycle_rejects_non_positive_scalars(name, value):
    kw = {"dT": 1.0 / 8, "tau": 0.02, "g": 9.81}
    kw[name] = value
    with pytest.raises(ValueError, match=name):
        ojax.crawl_cycle(TH, kw.pop("dT"), ojax.CrawlDesign(), **kw)


@pytest.mark.parametrize(
    "theta", [jnp.array([0.1, 0.5]), jnp.array([0.1, 0.3, 0.5]), jnp.zeros((2, 4))]
)
def test_crawl_cycle_needs_two_samples_per_half(theta):
    with pytest.raises(ValueError, match="theta"):
        ojax.crawl_cycle(theta, 0.125, ojax.CrawlDesign())


def test_traced_dT_is_not_checked_on_the_host():
    """Under jit the check steps aside (no concretization error); the result is finite."""
    f = jax.jit(lambda dt: ojax.crawl_cycle(TH, dt, ojax.CrawlDesign()).stride)
    assert np.isfinite(float(f(0.125)))


@pytest.mark.parametrize("n_half", [0, -1, 2.5, 3.0, True, "4"])
def test_actuation_profile_rejects_bad_n_half(n_half):
    with pytest.raises(ValueError, match="n_half"):
        ojax.actuation_profile(0.1, 0.5, n_half)
