"""The generic chunked/sharded sweep driver and the crawl sweep."""

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import ojax
from ojax.crawl import Actuation
from ojax.crawl.sweep import SWEEP_HI, SWEEP_LO, friction_finding, run_crawl_sweep
from ojax.sweep.runner import pareto_mask, run_sweep, save_npz_atomic, uniform_batch
from tests.compiles import count_compiles

ROOT = Path(__file__).resolve().parent.parent


def _toy(d):
    return {"s": jnp.sin(d["a"]) * d["b"][0], "v": d["b"] * d["a"]}


def test_sweep_equals_vmap_with_padding():
    rng = np.random.default_rng(1)
    batch = {"a": rng.random(37), "b": rng.random((37, 3))}
    r = run_sweep(_toy, batch, chunk=8, progress=False)
    ref = jax.vmap(_toy)(batch)
    assert r.n == 37 and r.chunk % r.n_devices == 0
    np.testing.assert_allclose(r.outputs["s"], ref["s"], rtol=1e-14)
    np.testing.assert_allclose(r.outputs["v"], ref["v"], rtol=1e-14)
    with pytest.raises(ValueError, match="chunk"):
        run_sweep(_toy, batch, chunk=0)
    with pytest.raises(ValueError, match="leading size"):
        run_sweep(_toy, {"a": np.zeros(3), "b": np.zeros((4, 3))})


def test_a_repeated_sweep_reuses_its_compiled_program():
    """run_sweep and run_crawl_sweep: the same function (and setting) again compiles nothing."""
    batch = {"a": np.arange(6.0), "b": np.ones((6, 3))}
    first = run_sweep(_toy, batch, chunk=4, progress=False)
    with count_compiles() as log:
        again = run_sweep(_toy, batch, chunk=4, progress=False)
    assert not log, log
    np.testing.assert_array_equal(again.outputs["v"], first.outputs["v"])
    crawl = run_crawl_sweep(64, chunk=32, progress=False)
    with count_compiles() as log:
        crawl2 = run_crawl_sweep(64, chunk=32, progress=False)
    assert not log, log
    np.testing.assert_array_equal(crawl2.objectives.stride, crawl.objectives.stride)
    with count_compiles() as log:  # another actuation: another program
        run_crawl_sweep(64, chunk=32, progress=False, actuation=Actuation(0.1, 0.4, 16, 1.0))
    assert log


def test_uniform_batch_reproducible_and_bounded():
    a = uniform_batch(SWEEP_LO, SWEEP_HI, 500, seed=3)
    b = uniform_batch(SWEEP_LO, SWEEP_HI, 500, seed=3)
    for f in ("h_f", "L", "mu_sole_r", "mass"):
        x = np.asarray(getattr(a, f))
        np.testing.assert_array_equal(x, getattr(b, f))
        assert x.dtype == np.float32
        assert np.all(x >= getattr(SWEEP_LO, f)) and np.all(x <= getattr(SWEEP_HI, f))
    with pytest.raises(ValueError, match="n_designs"):
        uniform_batch(SWEEP_LO, SWEEP_HI, 0)


def test_pareto_mask_matches_brute_force():
    rng = np.random.default_rng(0)
    f1, f2 = rng.random(300), rng.random(300)
    valid = rng.random(300) > 0.3
    m = pareto_mask(f1, f2, valid)
    brute = np.array(
        [
            valid[i]
            and not np.any(valid & (f1 >= f1[i]) & (f2 <= f2[i]) & ((f1 > f1[i]) | (f2 < f2[i])))
            for i in range(300)
        ]
    )
    np.testing.assert_array_equal(m, brute)


def test_save_npz_atomic(tmp_path):
    p = tmp_path / "sub" / "x.npz"
    save_npz_atomic(p, a=np.arange(3), b=np.ones((2, 2)))
    with np.load(p) as z:
        np.testing.assert_array_equal(z["a"], np.arange(3))
    assert [q.name for q in p.parent.iterdir()] == ["x.npz"]


def test_crawl_sweep_masks_and_counts():
    r = run_crawl_sweep(1500, chunk=512, seed=5, progress=False)
    o = r.objectives
    assert r.n == 1500 and 0 < r.n_feasible < 1500
    assert r.n_feasible == int(np.sum(o.feasible))
    for v in o:
        assert np.all(np.isfinite(np.asarray(v, dtype=np.float64)))
    assert np.all(o.stride[~o.feasible] == 0)
    assert np.all(o.height[o.feasible] <= 0.085) and np.all(o.length[o.feasible] <= 0.110)
    assert r.pareto.sum() >= 1 and not np.any(r.pareto & ~o.feasible)
    # the sweep equals per-design evaluation (vmap == loop) on a few designs
    for i in np.flatnonzero(o.feasible)[:3]:
        d = jax.tree_util.tree_map(lambda x, i=i: np.asarray(x)[i], r.designs)
        np.testing.assert_allclose(
            ojax.crawl_objectives(d).stride, o.stride[i], rtol=1e-4, atol=1e-7
        )
    f = friction_finding(r, top_fraction=0.05)
    assert 0 <= f["top"]["frac_both_cross"] <= 1
    with pytest.raises(ValueError, match="theta0"):
        run_crawl_sweep(10, actuation=Actuation(theta0=0.6, theta1=0.5))


_SHARDED = textwrap.dedent(
    """
    import json, sys
    import jax, numpy as np
    from ojax.crawl.sweep import run_crawl_sweep
    from ojax.sweep.runner import make_mesh
    assert len(jax.devices()) == 4, jax.devices()
    a = run_crawl_sweep(1000, chunk=256, seed=2, progress=False)
    b = run_crawl_sweep(1000, chunk=256, seed=2, progress=False,
                        mesh=make_mesh(jax.devices()[:1]))
    same = all(np.array_equal(np.asarray(x), np.asarray(y))
               for x, y in zip(a.objectives, b.objectives))
    # float32: the per-shard loop may vectorize differently (last-bit differences)
    close = all(np.allclose(np.asarray(x), np.asarray(y), rtol=1e-5, atol=1e-7)
                for x, y in zip(a.objectives, b.objectives))
    close = close and np.array_equal(a.objectives.feasible, b.objectives.feasible)
    print(json.dumps({"n_devices": [a.n_devices, b.n_devices], "same": same, "close": close,
                      "feasible": [a.n_feasible, b.n_feasible]}))
    """
)


def test_sharded_sweep_equals_unsharded_in_subprocess():
    env = dict(os.environ)
    env["XLA_FLAGS"] = env.get("XLA_FLAGS", "") + " --xla_force_host_platform_device_count=4"
    env["JAX_PLATFORMS"] = "cpu"
    out = subprocess.run(
        [sys.executable, "-c", _SHARDED],
        env=env,
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    res = json.loads(out.stdout.strip().splitlines()[-1])
    assert res["n_devices"] == [4, 1]
    assert res["close"] and res["feasible"][0] == res["feasible"][1]


def test_cli_sweep_crawl(tmp_path):
    from ojax.cli.main import main

    rc = main(
        [
            "sweep", "crawl", "--n-designs", "400", "--chunk", "200", "--top-k", "3",
            "--refine-k", "1", "--refine-steps", "3", "--out", str(tmp_path), "--no-progress",
        ]
    )  # fmt: skip
    assert rc == 0
    m = json.loads((tmp_path / "crawl_sweep.json").read_text())
    assert m["n_designs"] == 400 and m["n_feasible"] + m["n_infeasible"] == 400
    assert len(m["best"]) == 3 and m["refinement"]["steps"] == 3
    assert m["refinement"]["feasible"] == [True]
    refined = m["refinement"]["designs"][0]
    assert all(
        float(getattr(SWEEP_LO, f)) <= refined[f] <= float(getattr(SWEEP_HI, f)) for f in refined
    )
    assert sum(m["n_infeasible_by_reason"].values()) >= m["n_infeasible"]
    with np.load(tmp_path / "crawl_sweep.npz") as z:
        assert z["obj_stride"].shape == (400,) and z["pareto"].dtype == bool
    assert (tmp_path / "crawl_pareto.png").stat().st_size > 0
    assert main(["sweep", "crawl", "--theta0", "0.7", "--out", str(tmp_path)]) == 2


def test_refinement_improves_stride_inside_box():
    start = jax.tree_util.tree_map(lambda x: np.asarray(x)[None], ojax.CrawlDesign())
    ref = ojax.refine_designs(start, SWEEP_LO, SWEEP_HI, steps=8)
    assert bool(ref.feasible[0])
    assert ref.stride[0] > 1.1 * ref.stride0[0] > 0  # mirror reading: 29.0 mm to start
    for f in ("h_f", "L", "mu_sole_f"):
        v = float(np.asarray(getattr(ref.designs, f))[0])
        assert float(getattr(SWEEP_LO, f)) <= v <= float(getattr(SWEEP_HI, f))
    assert float(np.asarray(ref.designs.mass)[0]) == pytest.approx(0.1)  # fixed (lo == hi)
    # the reported stride is the exact objective of the returned design
    d = jax.tree_util.tree_map(lambda x: np.asarray(x)[0], ref.designs)
    np.testing.assert_allclose(ojax.crawl_objectives(d).stride, ref.stride[0], rtol=1e-5)


def test_cli_crawl_fig6(tmp_path):
    from ojax.cli.main import main

    assert main(["crawl", "--out", str(tmp_path)]) == 0
    m = json.loads((tmp_path / "fig6_crawl.json").read_text())
    assert m["mus"] == [0.1, 0.2, 0.3, 0.4, 0.5] and m["default_design"]["feasible"]
    lo, hi = m["F_R_range_N"]["F_R_front"]
    assert 0 < lo < 0.5 * 0.1 * 9.8 < hi  # forces straddle the static share m g / 2
    assert (tmp_path / "fig6_crawl_forces.png").stat().st_size > 0


def test_register_sweep_hook_adds_a_subcommand():
    from ojax.cli import sweep as sweep_cmd
    from ojax.cli.main import main

    calls = []

    def configure(p):
        p.add_argument("--n", type=int, default=3)
        p.set_defaults(func=lambda args: calls.append(args.n) or 0)

    sweep_cmd.register_sweep("dummy_test", configure, help="test only")
    try:
        with pytest.raises(ValueError, match="already registered"):
            sweep_cmd.register_sweep("dummy_test", configure)
        assert main(["sweep", "dummy_test", "--n", "7"]) == 0 and calls == [7]
    finally:
        sweep_cmd._SWEEPS.pop("dummy_test", None)
