"""The crawl sweep's design sample, drawn chunk by chunk: the whole batch's, bit for bit."""

import jax
import numpy as np
import pytest

from ojax.crawl.sweep import DESIGN_BYTES, SWEEP_HI, SWEEP_LO, sample_designs, sweep_footprint
from ojax.sweep.runner import uniform_batch


def _bytes(tree):
    return [np.asarray(x).tobytes() for x in jax.tree_util.tree_leaves(tree)]


@pytest.mark.parametrize("block", [1, 7, 256, 5000])
def test_blocks_draw_the_uniform_batch(block):
    ref = uniform_batch(SWEEP_LO, SWEEP_HI, 1000, seed=7)
    assert _bytes(sample_designs(SWEEP_LO, SWEEP_HI, 1000, 7, block=block)) == _bytes(ref)
    part = sample_designs(SWEEP_LO, SWEEP_HI, 1000, 7, 300, 333, block=10)
    assert _bytes(part) == _bytes(jax.tree_util.tree_map(lambda x: x[300:333], ref))


def test_vector_leaves_and_bad_rows():
    lo = {"x": np.zeros(3, np.float32), "y": np.float32(1)}
    hi = {"x": np.ones(3, np.float32), "y": np.float32(2)}
    assert _bytes(sample_designs(lo, hi, 50, 3, block=4)) == _bytes(uniform_batch(lo, hi, 50, 3))
    with pytest.raises(ValueError, match="out of range"):
        sample_designs(lo, hi, 50, 3, 40, 60)
    with pytest.raises(ValueError, match="hi must be >= lo"):
        sample_designs(hi, lo, 50, 3)


def test_footprint_counts_designs_and_results():
    assert DESIGN_BYTES == 14 * 4
    disk, memory = sweep_footprint(10**6)
    assert 10**6 * DESIGN_BYTES < disk < memory < 10**6 * 200
