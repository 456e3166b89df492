"""The crawl sweep's design sample, drawn chunk by chunk: the whole batch's, bit for bit."""

import tracemalloc

import jax
import numpy as np
import pytest

from ojax.crawl.sweep import (
    DESIGN_BYTES,
    OBJECTIVE_BYTES,
    PARETO_BYTES,
    SWEEP_HI,
    SWEEP_LO,
    SampleColumn,
    design_sample,
    sample_designs,
    sweep_footprint,
)
from ojax.sweep.runner import pareto_mask, uniform_batch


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


def test_columns_draw_the_rows_asked_for(monkeypatch):
    ref = uniform_batch(SWEEP_LO, SWEEP_HI, 1000, seed=4)
    cols = design_sample(SWEEP_LO, SWEEP_HI, 1000, 4, block=64)
    L, want = cols.L, ref.L
    assert isinstance(L, SampleColumn) and L.shape == (1000,) and L.dtype == np.float32
    assert len(L) == 1000 and L.ndim == 1
    drawn = []
    rows = SampleColumn.rows

    def recording(self, start, stop):
        drawn.append(stop - start)
        return rows(self, start, stop)

    monkeypatch.setattr(SampleColumn, "rows", recording)
    assert L[7] == want[7] and L[-1] == want[-1] and drawn == [1, 1]
    assert L[100:300].tobytes() == want[100:300].tobytes()
    assert L[990:2000].tobytes() == want[990:].tobytes() and L[5:2].shape == (0,)
    assert L[3:900:7].tobytes() == want[3:900:7].tobytes()
    idx = np.array([[999, 0, 5], [-2, 5, 640]])
    assert L[idx].tobytes() == want[idx].tobytes() and L[idx].shape == (2, 3)
    mask = want > np.median(want)
    assert L[mask].tobytes() == want[mask].tobytes() and L[[]].shape == (0,)
    drawn.clear()
    L[np.arange(0, 1000, 10)]  # scattered rows: at most one block drawn at a time
    assert max(drawn) <= 64 and len(drawn) == 16
    assert np.asarray(L).tobytes() == want.tobytes()
    assert np.asarray(L, np.float64).dtype == np.float64
    for bad, err in ((1000, IndexError), (-1001, IndexError), ("x", TypeError)):
        with pytest.raises(err):
            L[bad]
    with pytest.raises(IndexError, match="out of range"):
        L[np.array([3, 1000])]
    with pytest.raises(IndexError, match="boolean mask"):
        L[np.ones(3, bool)]
    with pytest.raises(ValueError, match="n_designs"):
        design_sample(SWEEP_LO, SWEEP_HI, 0)


def test_footprint_counts_results_not_the_designs():
    assert DESIGN_BYTES == 14 * 4 and OBJECTIVE_BYTES == 25
    disk, memory = sweep_footprint(10**6)
    # disk: crawl_sweep.npz holds the designs, the objectives are in it and in the chunks
    assert 10**6 * (DESIGN_BYTES + 2 * OBJECTIVE_BYTES) < disk < 10**6 * 200
    # memory: the objectives and the Pareto front's work arrays, no design
    assert 10**6 * (OBJECTIVE_BYTES + PARETO_BYTES) < memory < disk


def test_the_pareto_front_works_within_its_estimate():
    n = 200_000
    rng = np.random.default_rng(0)
    stride, sway = rng.random(n, np.float32), rng.random(n, np.float32)
    valid = np.ones(n, bool)
    tracemalloc.start()
    try:
        mask = pareto_mask(stride, sway, valid)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert mask.sum() >= 1 and peak <= n * (PARETO_BYTES + 1), peak / n
