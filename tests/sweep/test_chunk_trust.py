"""A sweep uses a stored chunk only if it provably belongs to its configuration and code.

Every corruption of a chunk is recomputed with a warning naming the file, and the result
is bit-identical to a clean run; a lost manifest lets no other configuration reuse the
chunks; two configurations racing on one new folder: exactly one is accepted; identical
ones both succeed; killed writers' temporary files are removed; overwrite starts afresh.
"""

import io
import multiprocessing as mp
import os
import re
import shutil
import signal
import subprocess
import sys
import textwrap
import threading
import warnings
from pathlib import Path

import jax.numpy as jnp
import numpy as np
import pytest

from ojax.sweep import ChunkStore, ChunkWarning, run_sweep
from ojax.sweep.store import atomic_write, digest_arrays

ROOT = Path(__file__).resolve().parents[2]
N, CHUNK, N_CHUNKS = 37, 8, 5
CFG = {"model": "toy", "seed": 0}


def _toy(d):
    """A tiny per-design function: a bool, a float and a (3,) float output (keys 0, 1, 2)."""
    return {"s": jnp.sin(d["a"]) * d["b"][0], "v": d["b"] * d["a"], "ok": d["a"] > 0.5}


def _batch(seed):
    rng = np.random.default_rng(seed)
    return {"a": rng.random(N), "b": rng.random((N, 3))}


def _sweep(folder, config=CFG, seed=0, **kw):
    def store(n, overwrite=False):
        return ChunkStore(folder, config, n, overwrite=overwrite)

    return run_sweep(
        _toy, _batch(seed), chunk=CHUNK, progress=False, store=store, finite=True, **kw
    )


@pytest.fixture(scope="module")
def clean():
    """The outputs of a sweep without a store: the independent reference."""
    return run_sweep(_toy, _batch(0), chunk=CHUNK, progress=False).outputs


def _assert_identical(out, ref):
    assert sorted(out) == sorted(ref)
    for k in ref:
        assert out[k].dtype == ref[k].dtype and out[k].shape == ref[k].shape, k
        assert out[k].tobytes() == ref[k].tobytes(), k  # bit-identical


def _arrays(path):
    with np.load(path) as z:
        return {k: z[k] for k in z.files}


# --- every kind of corrupted chunk -------------------------------------------------------


def _resave(store, i, change):
    """Chunk ``i`` changed by ``change`` and saved through the store (valid tags)."""
    data = store.load(i)
    change(data)
    store.save(i, data, inputs=_inputs(i))


def _inputs(i):
    b = _batch(0)
    s, e = i * CHUNK, min((i + 1) * CHUNK, N)
    return digest_arrays({"0": b["a"][s:e], "1": b["b"][s:e]})


def _raw(path, change):
    """The npz rewritten with ``change`` applied, tags and digest kept as they were."""
    data = _arrays(path)
    change(data)
    np.savez(path, **data)


def _other_config_chunk(folder, path):
    other = folder.parent / "other"
    _sweep(other, {**CFG, "seed": 1}, seed=1)
    shutil.copyfile(other / path.name, path)


def _npy_bytes():
    buf = io.BytesIO()
    np.save(buf, np.arange(8))
    return buf.getvalue()


def _nan(d, k="1"):
    d[k] = d[k].copy()
    d[k][3] = np.nan


CORRUPTIONS = {
    "wrong_rows_shifted": (lambda s, p: _raw(p, lambda d: d.update({"1": np.roll(d["1"], 1)})), "digest"),
    "wrong_rows_other_index": (lambda s, p: shutil.copyfile(s.path(1), p), "holds chunk 1"),
    "wrong_rows_fewer": (lambda s, p: _resave(s, 2, lambda d: d.update({k: v[:5] for k, v in d.items()})), "expected"),
    "wrong_dtype": (lambda s, p: _resave(s, 2, lambda d: d.update({"1": d["1"].astype(np.float32)})), "float32"),
    "wrong_shape": (lambda s, p: _resave(s, 2, lambda d: d.update({"2": d["2"][:, :2]})), "expected"),
    "missing_key": (lambda s, p: _resave(s, 2, lambda d: d.pop("2")), "missing"),
    "extra_key": (lambda s, p: _resave(s, 2, lambda d: d.update({"3": d["1"]})), "unexpected"),
    "nan_injected": (lambda s, p: _raw(p, _nan), "digest"),
    "nan_saved_with_tags": (lambda s, p: _resave(s, 2, _nan), "non-finite"),
    "other_config": (lambda s, p: _other_config_chunk(s.root, p), "belongs to configuration"),
    "other_inputs": (lambda s, p: _raw(p, lambda d: d.update({"__inputs__": np.asarray("0" * 64)})), "other input"),
    "untagged": (lambda s, p: np.savez(p, **{k: v for k, v in s.load(2).items()}), "no chunk tags"),
    "truncated": (lambda s, p: p.write_bytes(p.read_bytes()[: p.stat().st_size // 2]), "unreadable"),
    "zero_byte": (lambda s, p: p.write_bytes(b""), "unreadable"),
    "garbage": (lambda s, p: p.write_bytes(np.random.default_rng(0).bytes(3000)), "unreadable"),
    "npy_not_npz": (lambda s, p: p.write_bytes(_npy_bytes()), "unreadable"),
}  # fmt: skip


@pytest.mark.parametrize("case", sorted(CORRUPTIONS))
def test_corrupted_chunk_is_recomputed_with_a_warning_naming_it(case, tmp_path, clean, capfd):
    folder = tmp_path / "chunks"
    _sweep(folder)
    s = ChunkStore(folder, CFG, N_CHUNKS)
    path = s.path(2)
    corrupt, why = CORRUPTIONS[case]
    corrupt(s, path)
    capfd.readouterr()
    with pytest.warns(ChunkWarning) as rec:
        r = _sweep(folder)
    msgs = [str(w.message) for w in rec if issubclass(w.category, ChunkWarning)]
    assert len(msgs) == 1 and str(path) in msgs[0], msgs
    assert re.search(why, msgs[0]), msgs[0]
    _assert_identical(r.outputs, clean)
    assert r.resumed == N_CHUNKS - 1
    assert f"resumed: {N_CHUNKS - 1} of {N_CHUNKS} chunks from {folder}" in capfd.readouterr().err
    with warnings.catch_warnings():  # the recomputed chunk is whole again: a third run
        warnings.simplefilter("error", ChunkWarning)  # takes every chunk, warning-free
        again = _sweep(folder)
    assert again.resumed == N_CHUNKS
    _assert_identical(again.outputs, clean)


def test_a_clean_resume_uses_every_chunk_silently(tmp_path, clean, capfd):
    first = _sweep(tmp_path)
    assert first.resumed == 0 and "resumed" not in capfd.readouterr().err
    with warnings.catch_warnings():
        warnings.simplefilter("error", ChunkWarning)
        r = _sweep(tmp_path)
    assert r.resumed == N_CHUNKS
    _assert_identical(r.outputs, clean)


def test_a_computed_non_finite_output_breaks_the_declared_contract(tmp_path):
    def bad(d):
        return {"x": jnp.where(d["a"] > 0.5, jnp.nan, d["a"])}

    with pytest.raises(ValueError, match=r"output \['x'\] of chunk 0 .* not finite"):
        run_sweep(bad, _batch(0), chunk=CHUNK, progress=False, finite=True)
    r = run_sweep(bad, _batch(0), chunk=CHUNK, progress=False)  # finite not declared
    assert np.isnan(r.outputs["x"]).any()


# --- the manifest ------------------------------------------------------------------------


def test_lost_manifest_lets_no_other_configuration_use_the_chunks(tmp_path):
    _sweep(tmp_path)
    (tmp_path / "manifest.json").unlink()
    other = {**CFG, "seed": 7}
    with pytest.warns(ChunkWarning) as rec:
        r = _sweep(tmp_path, other, seed=7)
    msgs = [str(w.message) for w in rec if issubclass(w.category, ChunkWarning)]
    assert len(msgs) == N_CHUNKS and all("belongs to configuration" in m for m in msgs)
    assert r.resumed == 0
    ref = run_sweep(_toy, _batch(7), chunk=CHUNK, progress=False).outputs
    _assert_identical(r.outputs, ref)
    # the same configuration after a lost manifest: its own chunks are still good
    (tmp_path / "manifest.json").unlink()
    with warnings.catch_warnings():
        warnings.simplefilter("error", ChunkWarning)
        assert _sweep(tmp_path, other, seed=7).resumed == N_CHUNKS


def test_another_configuration_is_refused_naming_the_settings_that_differ(tmp_path):
    _sweep(tmp_path)
    with pytest.raises(ValueError) as e:
        ChunkStore(tmp_path, {**CFG, "seed": 7, "extra": [1, 2]}, N_CHUNKS)
    msg = str(e.value)
    assert str(tmp_path) in msg and "another configuration" in msg
    assert "seed: 0 in the folder, 7 now" in msg and "extra: " in msg
    assert "model" not in msg  # equal settings are not listed
    assert msg.endswith(
        "use another output folder, or overwrite=True / --overwrite to start afresh"
    )
    with pytest.raises(ValueError, match=r"n_chunks: 5 in the folder, 6 now"):
        ChunkStore(tmp_path, CFG, N_CHUNKS + 1)
    (tmp_path / "manifest.json").write_text("{not json")
    with pytest.raises(ValueError, match="manifest.json is unreadable"):
        ChunkStore(tmp_path, CFG, N_CHUNKS)


def test_overwrite_starts_afresh(tmp_path, clean):
    _sweep(tmp_path, {**CFG, "seed": 7}, seed=7)
    with pytest.raises(ValueError, match="another configuration"):
        _sweep(tmp_path)
    r = _sweep(tmp_path, overwrite=True)  # another configuration taken over
    assert r.resumed == 0
    _assert_identical(r.outputs, clean)
    shutil.copyfile(tmp_path / "chunk_000000.npz", tmp_path / "chunk_000009.npz")
    r = _sweep(tmp_path, overwrite=True)  # the same configuration: recomputed, not resumed
    assert r.resumed == 0
    _assert_identical(r.outputs, clean)
    assert sorted(p.name for p in tmp_path.glob("chunk_*.npz")) == [
        f"chunk_{i:06d}.npz" for i in range(N_CHUNKS)
    ]  # every old chunk deleted, this sweep's written anew
    (tmp_path / "notes.txt").write_text("kept")
    ChunkStore(tmp_path, {"x": 1}, 2, overwrite=True).clear()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]


# --- races between processes -------------------------------------------------------------


def _open_after_barrier(barrier, folders, config, queue, save):
    for t, folder in enumerate(folders):  # one race per folder, the racers released together
        barrier.wait(timeout=30)
        try:
            s = ChunkStore(folder, config, 3)
        except ValueError as e:
            queue.put((t, "refused", str(e)))
            continue
        if save:  # identical sweeps write the same chunks into one folder at the same time
            for i in range(3):
                s.save(i, {"x": np.arange(4.0) + i})
            g = s.gather()
            queue.put((t, "ok", digest_arrays(g)))
        else:
            queue.put((t, "ok", ""))


# the forked children touch NumPy and the file system only, never JAX's threads
_FORK_OK = pytest.mark.filterwarnings("ignore:os.fork:RuntimeWarning")


def _race(folders, configs, save=False):
    """One process per configuration races the others on each new folder in turn (a barrier
    before each folder); returns, per folder, the (outcome, message) of every process."""
    ctx = mp.get_context("fork")
    barrier, queue = ctx.Barrier(len(configs)), ctx.Queue()
    procs = [
        ctx.Process(target=_open_after_barrier, args=(barrier, folders, c, queue, save))
        for c in configs
    ]
    for p in procs:
        p.start()
    out = [[] for _ in folders]
    for _ in range(len(folders) * len(procs)):
        t, kind, msg = queue.get(timeout=60)
        out[t].append((kind, msg))
    for p in procs:
        p.join(timeout=60)
        assert p.exitcode == 0
    return out


@_FORK_OK
def test_two_configurations_racing_on_a_new_folder_exactly_one_is_accepted(tmp_path):
    folders = [tmp_path / f"t{t}" for t in range(20)]
    for folder, out in zip(folders, _race(folders, [{"who": 0}, {"who": 1}]), strict=True):
        assert sorted(o[0] for o in out) == ["ok", "refused"], out
        msg = next(m for kind, m in out if kind == "refused")
        assert str(folder) in msg and re.search(r"who: \d in the folder, \d now", msg)
        assert sorted(p.name for p in folder.iterdir()) == ["manifest.json"]


@_FORK_OK
def test_identical_configurations_racing_both_succeed_with_identical_results(tmp_path):
    folders = [tmp_path / f"t{t}" for t in range(10)]
    outs = _race(folders, [{"who": "same"}, {"who": "same"}], save=True)
    for folder, out in zip(folders, outs, strict=True):
        assert [o[0] for o in out] == ["ok", "ok"] and out[0][1] == out[1][1], out
        assert not list(folder.glob(".*.tmp"))


def test_identical_sweeps_in_two_threads_into_one_folder(tmp_path, clean):
    results, errors = [None, None], []
    barrier = threading.Barrier(2)

    def go(k):
        try:
            barrier.wait(timeout=30)
            results[k] = _sweep(tmp_path)
        except BaseException as e:  # pragma: no cover - reported below
            errors.append(e)

    threads = [threading.Thread(target=go, args=(k,)) for k in (0, 1)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors
    for r in results:
        _assert_identical(r.outputs, clean)
    assert not list(tmp_path.glob(".*.tmp"))


# --- temporary files ---------------------------------------------------------------------


def test_two_concurrent_writers_use_two_temporary_names(tmp_path):
    path = tmp_path / "x.png"
    inside = threading.Barrier(2)
    seen, errors = [], []

    def write(k):
        def fill(f):
            f.write(bytes([k]) * 1000)
            inside.wait(timeout=30)  # both temporary files are open now
            seen.append(sorted(p.name for p in tmp_path.glob(".x.png.*.tmp")))
            inside.wait(timeout=30)

        try:
            atomic_write(path, fill)
        except BaseException as e:  # pragma: no cover - reported below
            errors.append(e)

    threads = [threading.Thread(target=write, args=(k,)) for k in (1, 2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors and len(seen[0]) == 2 and seen[0] == seen[1]
    assert path.read_bytes() in (b"\x01" * 1000, b"\x02" * 1000)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.png"]


def test_a_failing_figure_leaves_no_temporary_file(tmp_path):
    from ojax.viz.common import plt, save_figure

    fig, ax = plt.subplots()
    ax.plot([0, 1])
    with pytest.raises(ValueError, match="not supported"):
        save_figure(fig, tmp_path / "a.notaformat")
    assert list(tmp_path.iterdir()) == []


_KILLED_WRITER = textwrap.dedent(
    """
    import sys, time
    from ojax.sweep.store import atomic_write

    def fill(f):
        f.write(b"half a chunk")
        f.flush()
        print("writing", flush=True)
        time.sleep(600)

    atomic_write(sys.argv[1], fill)
    """
)


def test_temporary_files_of_a_killed_writer_are_removed_when_a_sweep_opens_the_folder(
    tmp_path, clean
):
    folder = tmp_path / "chunks"
    p = subprocess.Popen(
        [sys.executable, "-c", _KILLED_WRITER, str(folder / "chunk_000001.npz")],
        cwd=ROOT, stdout=subprocess.PIPE, text=True,
    )  # fmt: skip
    assert p.stdout.readline().strip() == "writing"
    os.kill(p.pid, signal.SIGKILL)
    p.wait(timeout=30)
    p.stdout.close()
    killed = list(folder.glob(".chunk_000001.npz.*.tmp"))
    assert len(killed) == 1
    (folder / ".chunk_000003.npz.abc.tmp").write_bytes(b"junk")  # a name with no writer
    (folder / ".manifest.json.xyz.tmp").write_bytes(b"{")
    (folder / "notes.tmp").write_text("not a temporary file of the writer")
    # a live writer's temporary file survives a store opening the folder meanwhile
    inside, release, errors = threading.Event(), threading.Event(), []

    def fill(f):
        f.write(b"live")
        inside.set()
        release.wait(timeout=30)

    def live():
        try:
            atomic_write(folder / "live.bin", fill)
        except BaseException as e:  # pragma: no cover - reported below
            errors.append(e)

    t = threading.Thread(target=live)
    t.start()
    assert inside.wait(timeout=30)
    r = _sweep(folder)
    release.set()
    t.join()
    assert not errors and (folder / "live.bin").read_bytes() == b"live"
    names = sorted(q.name for q in folder.iterdir())
    expected = [f"chunk_{i:06d}.npz" for i in range(N_CHUNKS)]
    assert names == sorted(["live.bin", "manifest.json", "notes.tmp", *expected])
    _assert_identical(r.outputs, clean)


# --- permissions -------------------------------------------------------------------------

_MODES = textwrap.dedent(
    """
    import json, os, stat, sys, tempfile
    from pathlib import Path
    import numpy as np
    from ojax.sweep.store import ChunkStore, save_json_atomic, save_npz_atomic, save_text_atomic
    from ojax.viz.common import plt, save_figure

    out = {}
    for umask in (0o022, 0o002, 0o077):
        os.umask(umask)
        d = Path(tempfile.mkdtemp(dir=sys.argv[1]))
        with open(d / "plain.txt", "w") as f:
            f.write("x")
        fig, ax = plt.subplots()
        s = ChunkStore(d / "chunks", {"u": umask}, 1)
        s.save(0, {"x": np.arange(2)})
        paths = [d / "plain.txt", save_npz_atomic(d / "a.npz", {"x": np.arange(2)}),
                 save_json_atomic(d / "a.json", {}), save_text_atomic(d / "a.txt", "t"),
                 save_figure(fig, d / "a.png"), s.path(0), s.root / "manifest.json"]
        out[oct(umask)] = {p.name: oct(stat.S_IMODE(p.stat().st_mode)) for p in paths}
    print(json.dumps(out))
    """
)


def test_every_written_file_gets_the_mode_of_a_plain_open_under_any_umask(tmp_path):
    import json

    r = subprocess.run(
        [sys.executable, "-c", _MODES, str(tmp_path)],
        cwd=ROOT, capture_output=True, text=True, timeout=300, env={**os.environ, "MPLBACKEND": "Agg"},
    )  # fmt: skip
    assert r.returncode == 0, r.stderr[-2000:]
    modes = json.loads(r.stdout.strip().splitlines()[-1])
    for umask, files in modes.items():
        want = oct(0o666 & ~int(umask, 8))
        assert files == dict.fromkeys(files, want), (umask, files)


# --- end to end --------------------------------------------------------------------------


def test_crawl_sweep_lost_manifest_and_a_corrupt_chunk(tmp_path):
    from ojax.crawl.sweep import run_crawl_sweep

    folder = tmp_path / "chunks"
    run_crawl_sweep(96, chunk=32, seed=0, progress=False, store_dir=folder)
    (folder / "manifest.json").unlink()
    # seed 7 into seed 0's chunks: none is used
    with pytest.warns(ChunkWarning, match="belongs to configuration"):
        r7 = run_crawl_sweep(96, chunk=32, seed=7, progress=False, store_dir=folder)
    ref7 = run_crawl_sweep(96, chunk=32, seed=7, progress=False)
    for a, b in zip(r7.objectives, ref7.objectives, strict=True):
        assert np.asarray(a).tobytes() == np.asarray(b).tobytes()
    # a chunk of the seed-7 sweep with the wrong rows: recomputed, the same result
    p = folder / "chunk_000001.npz"
    d = _arrays(p)
    np.savez(p, **{k: (v[::-1] if k[0] != "_" else v) for k, v in d.items()})
    with pytest.warns(ChunkWarning, match=re.escape(str(p))):
        again = run_crawl_sweep(96, chunk=32, seed=7, progress=False, store_dir=folder)
    for a, b in zip(again.objectives, ref7.objectives, strict=True):
        assert np.asarray(a).tobytes() == np.asarray(b).tobytes()
