"""TOML configurations of the sweeps and the crawl sweep's resume path."""

import numpy as np
import pytest

from ojax.cli.main import main


def _write(tmp_path, text):
    p = tmp_path / "c.toml"
    p.write_text(text)
    return str(p)


@pytest.mark.parametrize(
    ("model", "text", "match"),
    [
        ("crawl", "n_design = 10\n", "unknown key"),
        ("crawl", "[range]\nL = [0.03, 0.9]\n", r"range.L must be a pair .*within \[0.0, 0.5\]"),
        ("crawl", 'solver = "secant"\n', "solver must be one of"),
        ("crawl", 'rear = "flipped"\n', r"rear must be one of \['mirror', 'printed'\]"),
        ("arm", "grid = 100\n", r"grid must be in \[3, 64\]"),
        ("arm", "[range]\nb = [0.02, 0.01]\n", "range.b must be a pair"),
        ("arm", "colour = 3\n", "unknown key"),
    ],
)
def test_bad_config_exits_2_naming_the_key(tmp_path, capsys, model, text, match):
    rc = main(["sweep", model, "--config", _write(tmp_path, text), "--out", str(tmp_path / "o")])
    assert rc == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    import re

    assert re.search(match, err), err


def test_crawl_config_run_and_resume(tmp_path):
    cfg = _write(
        tmp_path,
        "n_designs = 3000\nchunk = 1000\nrefine_k = 0\ntop_k = 3\n[range]\nL = [0.04, 0.08]\n",
    )
    out = tmp_path / "run"
    assert main(["sweep", "crawl", "--config", cfg, "--out", str(out), "--no-progress"]) == 0
    z = np.load(out / "crawl_sweep.npz")
    assert z["design_L"].shape == (3000,)
    assert z["design_L"].min() >= 0.04 and z["design_L"].max() <= 0.08
    # the designs written by rows are the sample of the box, bit for bit
    from ojax.crawl.sweep import SWEEP_HI, SWEEP_LO
    from ojax.sweep import uniform_batch

    lo, hi = SWEEP_LO.replace(L=np.float32(0.04)), SWEEP_HI.replace(L=np.float32(0.08))
    ref = uniform_batch(lo, hi, 3000, seed=0)
    for f in ("L", "h_f", "mu_sole_r"):
        assert z[f"design_{f}"].tobytes() == getattr(ref, f).tobytes(), f
    chunks = sorted((out / "chunks").glob("chunk_*.npz"))
    assert len(chunks) == 3
    stamps = [c.stat().st_mtime_ns for c in chunks]
    # a second run of the same configuration reuses every finished chunk
    assert main(["sweep", "crawl", "--config", cfg, "--out", str(out), "--no-progress"]) == 0
    assert [c.stat().st_mtime_ns for c in chunks] == stamps
    z2 = np.load(out / "crawl_sweep.npz")
    for k in z.files:
        np.testing.assert_array_equal(z[k], z2[k], err_msg=k)
    # a flag on the command line wins over the file, and a changed sweep is refused here
    assert main(["sweep", "crawl", "--config", cfg, "--seed", "1", "--out", str(out)]) == 2
