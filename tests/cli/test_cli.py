"""Infrastructure: the CLI contract, the crash-safe chunk store, TOML configs, bench tables."""

import json
import subprocess
import sys

import jax
import pytest

from benchmarks import format_table, render_markdown, update_markdown
from ojax.cli.main import main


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


def test_bench_markdown_generation(tmp_path):
    from benchmarks._util import machine, row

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


def test_sweep_crawl_config_keys_build_the_actuation(tmp_path):
    cfg = tmp_path / "crawl.toml"
    cfg.write_text("theta0 = 0.2\ntheta1 = 0.6\nn_half = 4\nperiod = 0.5\n")
    out = tmp_path / "out"
    argv = ["sweep", "crawl", "--config", str(cfg), "--n-designs", "64", "--chunk", "64"]
    argv += ["--refine-k", "0", "--top-k", "1", "--no-progress", "--out", str(out)]
    assert main(argv) == 0
    m = json.loads((out / "crawl_sweep.json").read_text())
    assert m["actuation"] == {"theta0": 0.2, "theta1": 0.6, "n_half": 4, "period": 0.5}
    assert m["refinement"] is None and not (out / "crawl_refine.png").exists()
    cfg.write_text("theta0 = 0.6\ntheta1 = 0.5\n")  # in the schema's ranges, but not ordered
    assert main(["sweep", "crawl", "--config", str(cfg), "--out", str(tmp_path / "o2")]) == 2


def test_cache_dir_precedence(tmp_path, monkeypatch):
    """--cache-dir over OJAX_CACHE_DIR over the XDG default; "off" disables either."""
    from ojax.cli._cache import default_cache_dir, enable_compilation_cache, resolve_cache_dir

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    monkeypatch.delenv("OJAX_CACHE_DIR", raising=False)
    assert resolve_cache_dir(None) == default_cache_dir() == tmp_path / "xdg" / "ojax" / "jax"
    monkeypatch.setenv("OJAX_CACHE_DIR", str(tmp_path / "env"))
    assert resolve_cache_dir(None) == tmp_path / "env"
    assert resolve_cache_dir(str(tmp_path / "flag")) == tmp_path / "flag"
    assert resolve_cache_dir("off") is None and resolve_cache_dir(" OFF ") is None
    monkeypatch.setenv("OJAX_CACHE_DIR", "0")
    assert resolve_cache_dir(None) is None
    blocked = tmp_path / "file"
    blocked.write_text("")
    was = jax.config.jax_enable_compilation_cache
    try:
        assert enable_compilation_cache(None) is None
        assert jax.config.jax_enable_compilation_cache is False  # no hashing for no cache
        jax.config.update("jax_enable_compilation_cache", True)
        assert enable_compilation_cache(blocked / "sub") is None  # cannot be created: off
        assert jax.config.jax_enable_compilation_cache is False
    finally:
        jax.config.update("jax_enable_compilation_cache", was)
