"""Infrastructure: the CLI contract, the crash-safe chunk store, TOML configs, bench tables."""

import json
import subprocess
import sys

import numpy as np
import pytest

from ojax.benchmarks import format_table, render_markdown, update_markdown
from ojax.chunkstore import ChunkStore, config_hash
from ojax.cli import main
from ojax.config import Param, load_config, validate_config


def test_cli_help_lists_subcommands(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--help"])
    assert e.value.code == 0
    out = capsys.readouterr().out
    for cmd in ("reproduce", "workspace", "bench"):
        assert cmd in out


@pytest.mark.parametrize(
    "argv",
    [["nonsense"], ["workspace", "--n", "1"], ["workspace", "--n", "x"], ["workspace", "--bogus"]],
)
def test_cli_bad_argument_exits_2_with_one_line(argv, capsys):
    with pytest.raises(SystemExit) as e:
        main(argv)
    assert e.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "error" in err


def test_cli_workspace_writes_figure(tmp_path, capsys):
    assert main(["workspace", "--out", str(tmp_path), "--n", "6"]) == 0
    assert (tmp_path / "fig_swimming_A_workspace.png").stat().st_size > 10_000
    out = capsys.readouterr().out
    assert "mm" in out and "x:" in out


def test_console_script_module_entry():
    r = subprocess.run(
        [sys.executable, "-m", "ojax", "workspace", "--n", "0"], capture_output=True, text=True
    )
    assert r.returncode == 2 and r.stderr.count("\n") == 1


# --- chunk store -------------------------------------------------------------------------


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
    # a torn write (killed mid-write) leaves a truncated file or a temp file: neither counts
    s.path(0).write_bytes(b"PK\x03\x04 truncated")
    (tmp_path / ".chunk_000001.npz.abc.tmp").write_bytes(b"junk")
    assert s.missing() == [0, 1]
    with pytest.raises(ValueError, match="another configuration"):
        ChunkStore(tmp_path, {"a": 2}, n_chunks=2)
    with pytest.raises(ValueError, match="not finished"):
        s.gather()
    assert config_hash({"a": 1, "b": 2}) == config_hash({"b": 2, "a": 1})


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


def test_bench_markdown_generation(tmp_path):
    from ojax.benchmarks._util import machine, row

    rec = {
        "date": "2026-12-12T00:00:00+00:00",
        "machine": machine(),
        "quick": True,
        "rows": [row("workspace", "8^3", "configs/s", 2e6, "NumPy", 1e5, compile_s=0.5)],
    }
    assert rec["rows"][0]["ratio"] == pytest.approx(20.0)
    slower = row("x", "c", "s", 2.0, "peer", 1.0, higher_is_better=False)
    assert slower["ratio"] == pytest.approx(0.5)
    assert "| workspace | 8^3 | configs/s | 2e+06 | NumPy |" in format_table(rec["rows"])
    f = tmp_path / "b.json"
    f.write_text(json.dumps(rec))
    md = tmp_path / "B.md"
    md.write_text("# Benchmarks\n\nhand-written notes\n")
    update_markdown(md, [f])
    update_markdown(md, [f])  # idempotent: the generated block is replaced, not appended
    text = md.read_text()
    assert text.count("| workspace | 8^3 |") == 1 and "hand-written notes" in text
    assert render_markdown([rec]).startswith("### CPU")
