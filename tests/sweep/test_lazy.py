"""Designs as a function of the rows: one chunk of designs on the host at a time.

``run_sweep(fn, designs(start, stop), n=N)`` gives the results of the same rows as a batch,
bit for bit, and each form resumes the other's chunks; the function is asked for one chunk
at a time, only when that chunk is computed or its stored copy checked, so a sweep of 1e7
designs stopped early has never held more than a chunk of them. The crawl sweep draws its
sample this way and its result's designs are drawn on demand.
"""

import sys
import tracemalloc
import warnings
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from ojax.crawl import sweep as crawl_sweep
from ojax.crawl.sweep import SWEEP_HI, SWEEP_LO, SampleColumn, best_designs, sample_designs
from ojax.sweep import ChunkStore, ChunkWarning, run_sweep, uniform_batch
from ojax.sweep.runner import announce_start

N, CHUNK, N_CHUNKS = 37, 8, 5
CFG = {"model": "toy"}
LO = {"a": np.float64(-1.0), "b": np.zeros(3, np.float32)}
HI = {"a": np.float64(2.0), "b": np.ones(3, np.float32)}


def _toy(d):
    return {"s": jnp.sin(d["a"]) * d["b"][0], "v": d["b"] * d["a"], "ok": d["a"] > 0.5}


class Recorder:
    """A designs function (rows of ``sample_designs``) that records every block asked for
    and raises :class:`Stop` once it is asked for a row at or past ``stop_at``."""

    class Stop(Exception):
        pass

    def __init__(self, n, seed=0, stop_at=None):
        self.n, self.seed, self.stop_at, self.calls = n, seed, stop_at, []

    def __call__(self, start, stop):
        self.calls.append((start, stop))
        if self.stop_at is not None and stop > self.stop_at:
            raise Recorder.Stop(start)
        return sample_designs(LO, HI, self.n, self.seed, start, stop)


def _store(folder):
    def store(n_chunks, overwrite=False):
        return ChunkStore(folder, CFG, n_chunks, overwrite=overwrite)

    return store


def _assert_identical(out, ref):
    assert sorted(out) == sorted(ref)
    for k in ref:
        assert out[k].dtype == ref[k].dtype and out[k].shape == ref[k].shape, k
        assert out[k].tobytes() == ref[k].tobytes(), k


@pytest.fixture(scope="module")
def clean():
    """The concrete batch's outputs, without a store: the reference."""
    return run_sweep(_toy, uniform_batch(LO, HI, N, seed=0), chunk=CHUNK, progress=False).outputs


def test_the_function_form_equals_the_batch_bit_for_bit(clean):
    rec = Recorder(N)
    r = run_sweep(_toy, rec, n=N, chunk=CHUNK, progress=False)
    _assert_identical(r.outputs, clean)
    assert r.n == N and r.resumed == 0
    assert rec.calls == [(s, min(s + CHUNK, N)) for s in range(0, N, CHUNK)]  # once each
    # a partial of the sampler fits as it is
    lazy = run_sweep(_toy, partial(sample_designs, LO, HI, N, 0), n=N, chunk=CHUNK, progress=False)
    _assert_identical(lazy.outputs, clean)


def test_bad_function_forms_are_refused():
    batch = uniform_batch(LO, HI, N, seed=0)
    with pytest.raises(ValueError, match="n: the number of designs is required"):
        run_sweep(_toy, Recorder(N), chunk=CHUNK, progress=False)
    with pytest.raises(ValueError, match="n = 36, but the batch of designs holds 37"):
        run_sweep(_toy, batch, n=36, progress=False)
    assert run_sweep(_toy, batch, n=N, chunk=CHUNK, progress=False).n == N
    with pytest.raises(ValueError, match=r"designs\(0, 8\) must give 8 rows"):
        run_sweep(_toy, lambda a, b: sample_designs(LO, HI, N, 0, a, b + 1), n=N, chunk=CHUNK)


def test_each_form_resumes_the_other_after_a_partial_run(tmp_path, clean, capfd):
    # the function form stops while fetching chunk 3: chunks 0 and 1 are stored
    stopped = Recorder(N, stop_at=3 * CHUNK)
    with pytest.raises(Recorder.Stop):
        run_sweep(_toy, stopped, n=N, chunk=CHUNK, progress=False, store=_store(tmp_path))
    assert sorted(p.name for p in tmp_path.glob("chunk_*.npz")) == [
        "chunk_000000.npz",
        "chunk_000001.npz",
    ]
    # the batch form resumes them (same input digests) and computes the rest
    batch = uniform_batch(LO, HI, N, seed=0)
    with warnings.catch_warnings():
        warnings.simplefilter("error", ChunkWarning)
        r = run_sweep(_toy, batch, chunk=CHUNK, progress=False, store=_store(tmp_path))
    assert r.resumed == 2
    _assert_identical(r.outputs, clean)
    # and the other way round: two chunks lost, the function form resumes the three others,
    # fetching every chunk once (stored ones to check their input digest)
    (tmp_path / "chunk_000001.npz").unlink()
    (tmp_path / "chunk_000003.npz").unlink()
    rec = Recorder(N)
    capfd.readouterr()
    with warnings.catch_warnings():
        warnings.simplefilter("error", ChunkWarning)
        r = run_sweep(_toy, rec, n=N, chunk=CHUNK, progress=False, store=_store(tmp_path))
    assert r.resumed == 3
    assert f"resumed: 3 of {N_CHUNKS} chunks" in capfd.readouterr().err
    _assert_identical(r.outputs, clean)
    assert sorted(rec.calls) == [(s, min(s + CHUNK, N)) for s in range(0, N, CHUNK)]
    # stored chunks of other designs (another seed) are checked and recomputed
    with pytest.warns(ChunkWarning, match="other input designs") as warned:
        other = run_sweep(
            _toy, Recorder(N, seed=1), n=N, chunk=CHUNK, progress=False, store=_store(tmp_path)
        )
    assert sum(issubclass(w.category, ChunkWarning) for w in warned) == N_CHUNKS
    assert other.resumed == 0
    ref = run_sweep(_toy, uniform_batch(LO, HI, N, seed=1), chunk=CHUNK, progress=False)
    _assert_identical(other.outputs, ref.outputs)


def test_a_large_sweep_stopped_early_holds_one_chunk_of_designs(tmp_path):
    """1e7 designs (200 MB as a batch), stopped while fetching its third chunk."""
    n, chunk = 10**7, 1000
    rec = Recorder(n, stop_at=2 * chunk)

    def fn(d):  # one float32 output: 40 MB of results for n designs
        return (d["a"] * d["b"][1]).astype(jnp.float32)

    tracemalloc.start()
    try:
        with pytest.raises(Recorder.Stop):
            run_sweep(fn, rec, n=n, chunk=chunk, progress=False, store=_store(tmp_path))
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert rec.calls == [(0, chunk), (chunk, 2 * chunk), (2 * chunk, 3 * chunk)]
    assert max(b - a for a, b in rec.calls) <= chunk
    assert peak < n * 8, peak  # less than one float64 input column of n designs
    assert sorted(p.name for p in tmp_path.glob("chunk_*.npz")) == ["chunk_000000.npz"]
    assert ChunkStore(tmp_path, CFG, n // chunk).load(0)["0"].shape == (chunk,)


def test_a_chunk_store_asks_for_input_digests_only_to_check_its_own_chunks(tmp_path):
    store = ChunkStore(tmp_path, CFG, 2)
    asked = []

    def digest():
        asked.append(1)
        return "d0"

    assert store.load(0, inputs=digest) is None and asked == []  # no file: no digest
    store.save(0, {"x": np.arange(3.0)}, inputs="d0")
    other = ChunkStore(tmp_path / "other", {"model": "other"}, 2)
    other.save(1, {"x": np.arange(3.0)}, inputs="d0")
    (tmp_path / "other" / "chunk_000001.npz").rename(store.path(1))
    with pytest.warns(ChunkWarning, match="belongs to configuration"):
        assert store.load(1, inputs=digest) is None
    assert asked == []  # another configuration's chunk: rejected before its inputs
    assert store.load(0, inputs=digest)["x"].tolist() == [0.0, 1.0, 2.0] and asked == [1]

    def broken():
        raise OSError("the designs are unreachable")

    with pytest.raises(OSError, match="unreachable"):  # the caller's failure, not a corrupt chunk
        store.load(0, inputs=broken)


def test_the_start_is_announced_once_the_store_accepts_its_folder(tmp_path, capfd):
    batch = uniform_batch(LO, HI, N, seed=0)
    said = []
    ChunkStore(tmp_path, {"model": "another"}, N_CHUNKS)
    with announce_start(lambda: said.append("start")), pytest.raises(ValueError) as e:
        run_sweep(_toy, batch, chunk=CHUNK, progress=False, store=_store(tmp_path))
    assert said == []  # refused folder: nothing announced
    assert "use another output folder, or overwrite=True / --overwrite to start afresh" in str(
        e.value
    )
    run_sweep(_toy, batch, chunk=CHUNK, progress=False, store=_store(tmp_path), overwrite=True)
    capfd.readouterr()
    with announce_start(lambda: print("ANNOUNCED", file=sys.stderr)):
        run_sweep(_toy, batch, chunk=CHUNK, progress=False, store=_store(tmp_path))
        run_sweep(_toy, batch, chunk=CHUNK, progress=False)  # announced once only
    err = capfd.readouterr().err
    assert err.count("ANNOUNCED") == 1 and err.index("ANNOUNCED") < err.index("resumed: 5 of 5")
    run_sweep(_toy, batch, chunk=CHUNK, progress=False)  # outside the block: silent
    assert "ANNOUNCED" not in capfd.readouterr().err


def test_the_crawl_sweep_draws_its_sample_chunk_by_chunk(tmp_path, monkeypatch):
    n, chunk, seed = 300, 128, 3
    asked = []

    def recording(lo, hi, n_, seed_, start=0, stop=None, **kw):
        asked.append((start, n_ if stop is None else stop))
        return sample_designs(lo, hi, n_, seed_, start, stop, **kw)

    monkeypatch.setattr(crawl_sweep, "sample_designs", recording)
    r = crawl_sweep.run_crawl_sweep(n, chunk=chunk, seed=seed, progress=False, store_dir=tmp_path)
    assert max(b - a for a, b in asked) <= chunk
    assert asked == [(0, 128), (128, 256), (256, 300)]
    # the result's designs are columns drawn on demand: the rows of the whole batch
    ref = uniform_batch(SWEEP_LO, SWEEP_HI, n, seed=seed)
    assert all(isinstance(c, SampleColumn) for c in jax.tree_util.tree_leaves(r.designs))
    for f in ("h_f", "L", "mu_sole_r"):
        assert np.asarray(getattr(r.designs, f)).tobytes() == getattr(ref, f).tobytes()
    for row in best_designs(r, 3):
        assert row["L"] == float(ref.L[row["index"]])
        assert row["mu_toe_r"] == float(ref.mu_toe_r[row["index"]])
    # the friction finding, read block by block, is the one of the whole columns
    got = crawl_sweep.friction_finding(r, top_fraction=0.1, block=64)
    feas = np.flatnonzero(r.objectives.feasible)
    top = feas[np.argsort(-r.objectives.stride[feas])[: got["n_top"]]]
    for part, ix in (("top", top), ("all_feasible", feas)):
        sf, tf, sr, tr = (getattr(ref, f)[ix] for f in crawl_sweep._MU)
        assert got[part]["frac_both_cross"] == np.mean((sf > tr) & (sr > tf))
        assert got[part]["frac_sole_f_gt_toe_f"] == np.mean(sf > tf)
        want = float(np.mean(sr - tr))
        assert got[part]["mean_sole_minus_toe_r"] == pytest.approx(want, rel=1e-5, abs=1e-6)
    # a rerun resumes every chunk (the same input digests) to the same objectives
    monkeypatch.setattr(crawl_sweep, "sample_designs", sample_designs)
    with warnings.catch_warnings():
        warnings.simplefilter("error", ChunkWarning)
        again = crawl_sweep.run_crawl_sweep(
            n, chunk=chunk, seed=seed, progress=False, store_dir=tmp_path
        )
    for a, b in zip(again.objectives, r.objectives, strict=True):
        assert np.asarray(a).tobytes() == np.asarray(b).tobytes()


def test_the_sweep_file_is_written_by_rows(tmp_path, monkeypatch):
    from ojax.cli.sweep import save_npz_by_rows

    column = crawl_sweep.design_sample(SWEEP_LO, SWEEP_HI, 1000, 5).L
    drawn = []
    rows = SampleColumn.rows

    def recording(self, start, stop):
        drawn.append(stop - start)
        return rows(self, start, stop)

    monkeypatch.setattr(SampleColumn, "rows", recording)
    flags = np.arange(1000) % 3 == 0
    save_npz_by_rows(tmp_path / "s.npz", {"L": column, "flag": flags}, block=256)
    assert drawn == [256, 256, 256, 232]
    with np.load(tmp_path / "s.npz") as z:
        assert sorted(z.files) == ["L", "flag"]
        ref = uniform_batch(SWEEP_LO, SWEEP_HI, 1000, seed=5).L
        assert z["L"].dtype == np.float32 and z["L"].tobytes() == ref.tobytes()
        assert z["flag"].tobytes() == flags.tobytes()
