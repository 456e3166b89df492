"""The chunk store (resume, partial files, other configurations), the one atomic writer
(races, failures, permissions) and TOML configurations."""

import json
import os
import stat
import threading

import numpy as np
import pytest

from ojax.sweep import runner, store
from ojax.sweep.config import Param, load_config, validate_config
from ojax.sweep.store import (
    ChunkStore,
    ChunkWarning,
    atomic_write,
    config_hash,
    save_json_atomic,
    save_npz_atomic,
    save_text_atomic,
)


def test_chunkstore_roundtrip_and_resume(tmp_path):
    cfg = {"n": 10, "seed": 3}
    s = ChunkStore(tmp_path, cfg, n_chunks=3)
    assert s.missing() == [0, 1, 2]
    s.save(1, {"x": np.arange(3), "y": np.ones(3)})
    # a second handle on the same folder (a restarted process) sees the finished chunk
    s2 = ChunkStore(tmp_path, cfg, n_chunks=3)
    assert s2.missing() == [0, 2]
    s2.save(0, {"x": np.arange(2), "y": np.zeros(2)})
    s2.save(2, {"x": np.arange(1), "y": np.full(1, 2.0)})
    g = s2.gather()
    np.testing.assert_array_equal(g["x"], [0, 1, 0, 1, 2, 0])
    np.testing.assert_array_equal(g["y"], [0, 0, 1, 1, 1, 2])


def test_chunkstore_ignores_partial_files_and_rejects_other_configs(tmp_path):
    s = ChunkStore(tmp_path, {"a": 1}, n_chunks=2)
    # a truncated chunk file or a temp file: neither counts (the first is named)
    s.path(0).write_bytes(b"PK\x03\x04 truncated")
    (tmp_path / ".chunk_000001.npz.abc.tmp").write_bytes(b"junk")
    with pytest.warns(ChunkWarning, match="chunk_000000.npz is unreadable"):
        assert s.missing() == [0, 1]
    with pytest.raises(ValueError, match="another configuration"):
        ChunkStore(tmp_path, {"a": 2}, n_chunks=2)
    with pytest.raises(ValueError, match="not finished"), pytest.warns(ChunkWarning):
        s.gather()
    assert config_hash({"a": 1, "b": 2}) == config_hash({"b": 2, "a": 1})


# --- the atomic writer -------------------------------------------------------------------


def _names(folder):
    return sorted(p.name for p in folder.iterdir())


def test_two_writers_racing_leave_one_whole_payload_and_no_temp_file(tmp_path):
    path = tmp_path / "x.npz"
    payloads = [np.full(200_000, k, np.int32) for k in (1, 2)]
    seen, errors = set(), []
    done = threading.Event()

    def writer(k):
        try:
            for _ in range(15):
                save_npz_atomic(path, {"a": payloads[k]})
        except BaseException as e:  # pragma: no cover - reported below
            errors.append(e)

    def reader():  # every read is a whole file: one of the payloads, never a mix
        try:
            while not done.is_set():
                if path.exists():
                    with np.load(path) as z:
                        a = z["a"]
                    assert a.shape == (200_000,) and a.min() == a.max()
                    seen.add(int(a[0]))
        except BaseException as e:  # pragma: no cover - reported below
            errors.append(e)

    threads = [threading.Thread(target=writer, args=(k,)) for k in (0, 1)]
    r = threading.Thread(target=reader)
    r.start()
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    done.set()
    r.join()
    assert not errors
    with np.load(path) as z:
        assert int(z["a"][0]) in (1, 2) and z["a"].min() == z["a"].max()
    assert seen <= {1, 2}
    assert _names(tmp_path) == ["x.npz"]  # no temporary file left


def test_a_failing_writer_leaves_the_old_file_and_no_temp_file(tmp_path):
    path = save_text_atomic(tmp_path / "m.json", "old")

    def broken(f):
        f.write(b"half a fi")
        raise RuntimeError("disk on fire")

    with pytest.raises(RuntimeError, match="disk on fire"):
        atomic_write(path, broken)
    with pytest.raises(TypeError):  # not JSON-able: fails before the rename
        save_json_atomic(path, {"x": object()})
    assert path.read_text() == "old"
    assert _names(tmp_path) == ["m.json"]
    # a first write that fails leaves nothing at all
    with pytest.raises(RuntimeError):
        atomic_write(tmp_path / "new.bin", broken)
    assert _names(tmp_path) == ["m.json"]


def test_every_file_kind_gets_the_same_ordinary_permissions(tmp_path):
    from ojax.viz.common import plt, save_figure

    umask = os.umask(0)
    os.umask(umask)
    with open(tmp_path / "plain.txt", "w") as f:  # what an ordinary open() gives
        f.write("x")
    expected = stat.S_IMODE((tmp_path / "plain.txt").stat().st_mode)
    assert expected == 0o666 & ~umask
    fig, ax = plt.subplots()
    ax.plot([0, 1])
    paths = [
        save_npz_atomic(tmp_path / "a.npz", {"x": np.arange(3)}),
        save_json_atomic(tmp_path / "a.json", {"x": 1}),
        save_text_atomic(tmp_path / "a.txt", "hello"),
        save_figure(fig, tmp_path / "a.png"),
        atomic_write(tmp_path / "b.txt", lambda f: f.write("text mode"), mode="w"),
    ]
    assert {p.name: stat.S_IMODE(p.stat().st_mode) for p in paths} == {
        p.name: expected for p in paths
    }
    assert (tmp_path / "a.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert json.loads((tmp_path / "a.json").read_text()) == {"x": 1}
    assert (tmp_path / "b.txt").read_text() == "text mode"


def test_one_npz_writer_both_call_styles(tmp_path):
    assert runner.save_npz_atomic is store.save_npz_atomic
    p = save_npz_atomic(tmp_path / "d.npz", {"a": np.arange(2)}, b=np.ones(2))
    with np.load(p) as z:
        assert sorted(z.files) == ["a", "b"]
    with pytest.raises(ValueError, match="mode"):
        atomic_write(tmp_path / "x", lambda f: None, mode="a")


# --- TOML configs ------------------------------------------------------------------------

SCHEMA = {
    "n_designs": Param("int", 4096, 1, 10**8),
    "seed": Param("int", 0, 0, 2**31 - 1),
    "grid": Param("int", 16, 2, 256),
    "range.a": Param("interval", [0.012, 0.018], 0.005, 0.05),
    "method": Param("str", "grid", choices=("grid", "random")),
    "optimize": Param("bool", False),
}


def test_config_defaults_and_values(tmp_path):
    p = tmp_path / "c.toml"
    p.write_text('n_designs = 100\nmethod = "random"\n[range]\na = [0.01, 0.02]\n')
    c = load_config(p, SCHEMA)
    assert c["n_designs"] == 100 and c["method"] == "random" and c["range.a"] == [0.01, 0.02]
    assert c["grid"] == 16 and c["optimize"] is False


@pytest.mark.parametrize(
    ("raw", "match"),
    [
        ({"n_desings": 3}, r"unknown key.*n_desings"),
        ({"grid": 1}, r"grid must be in \[2, 256\]"),
        ({"grid": 3.5}, r"grid must be an integer"),
        ({"range": {"a": [0.02, 0.01]}}, r"range.a must be a pair"),
        ({"range": {"a": [0.001, 0.01]}}, r"range.a must be a pair .*within \[0.005, 0.05\]"),
        ({"method": "sobol"}, r"method must be one of"),
        ({"optimize": 1}, r"optimize must be true or false"),
    ],
)
def test_config_rejects_bad_values_naming_the_key(raw, match):
    with pytest.raises(ValueError, match=match):
        validate_config(raw, SCHEMA)


def test_config_bad_toml(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("n_designs = = 3")
    with pytest.raises(ValueError, match="not valid TOML"):
        load_config(p, SCHEMA)


# --- benchmark tables --------------------------------------------------------------------
