"""Arm design sweep: feasibility mask, batching, and resuming after a kill."""

import signal
import subprocess
import sys
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import ojax
from ojax.sweep.config import validate_config
from ojax.swim.arm_sweep import (
    ARM_SWEEP_SCHEMA,
    ArmContactRow,
    ArmSweepRow,
    arm_design_feasible,
    arm_sweep_metrics,
    design_at,
    sample_arm_designs,
    theta_int_batch,
)
from tests.cli.console import ENV
from tests.compiles import count_compiles


def _cfg(**kw):
    return validate_config(kw, ARM_SWEEP_SCHEMA)


def test_theta_int_batch_matches_scalar():
    a = np.array([0.012, 0.015, 0.018])
    b = np.array([0.015, 0.015, 0.02])
    for n in (4, 6):
        ref = [ojax.derive_theta_int(x, y, n) for x, y in zip(a, b, strict=True)]
        np.testing.assert_allclose(theta_int_batch(a, b, n), ref, rtol=1e-14)


def test_feasible_mask_agrees_with_validate():
    rng = np.random.default_rng(0)
    feas_f = jax.jit(arm_design_feasible)
    n_bad = 0
    for _ in range(40):
        d = ojax.ArmDesign.create(
            jnp.float64,
            a=rng.uniform(0.01, 0.02),
            b=rng.uniform(0.005, 0.02),
            q_max=np.full(3, rng.uniform(0.3, 1.6)),
            L_p=rng.choice([0.02, -0.01]),
        )
        try:
            d.validate()
            ok = True
        except ValueError:
            ok = False
            n_bad += 1
        assert bool(feas_f(d)) == ok
    assert 5 < n_bad < 35  # both branches exercised


def test_sampling_grid_and_random():
    d = sample_arm_designs(_cfg(n_designs=100, method="grid"))
    assert d.a.shape == (100,) and d.q_max.shape == (100, 3)
    assert d.a.min() == pytest.approx(0.012) and d.a.dtype == np.float32
    r1 = sample_arm_designs(_cfg(n_designs=50, seed=3))
    r2 = sample_arm_designs(_cfg(n_designs=50, seed=3))
    np.testing.assert_array_equal(r1.b, r2.b)
    assert np.all((r1.L_p >= 0.010) & (r1.L_p <= 0.030))


#: One design's sweep metrics on a 3^3 grid (one compiled program for the tests below).
metrics3 = jax.jit(lambda d: arm_sweep_metrics(d, 3))


def test_metrics_vmap_equals_loop_and_plan_gait():
    designs = sample_arm_designs(_cfg(n_designs=3, seed=1))
    designs = jax.tree_util.tree_map(lambda x: jnp.asarray(x, jnp.float64), designs)
    f = metrics3
    batch = jax.vmap(f)(designs)
    for i in range(3):
        d = design_at(designs, i)
        one = f(d)
        for name in one._fields:
            np.testing.assert_allclose(getattr(batch, name)[i], getattr(one, name), rtol=1e-6)
        plan = ojax.plan_gait(d, n=3)
        assert bool(one.found) == bool(plan.found)
        np.testing.assert_allclose(one.thrust, plan.thrust.strength, rtol=1e-6)
        np.testing.assert_allclose(one.net, plan.net_strength, rtol=1e-6)


def test_infeasible_design_is_masked_not_nan():
    bad = ojax.ArmDesign.create(jnp.float64, b=0.006)  # Eq. 18 fails over the range
    row = metrics3(bad)  # the program compiled above
    assert not bool(row.feasible) and not bool(row.found)
    for v in row:
        assert np.all(np.isfinite(np.asarray(v, float)))
    assert float(row.thrust) == 0.0 and float(row.net) == 0.0


def _sweep_cmd(out: Path):
    return [
        sys.executable, "-m", "ojax", "sweep", "arm", "--n-designs", "64", "--grid", "8",
        "--chunk", "4", "--seed", "5", "--contact-check", "0", "--no-contacts", "--no-figures",
        "--out", str(out), "--no-progress",
    ]  # fmt: skip


def test_sweep_resumes_after_kill_with_identical_results(tmp_path):
    env = dict(ENV)  # the console script's environment: float32, the suite's compile flags
    ref, cut = tmp_path / "ref", tmp_path / "cut"
    subprocess.run(_sweep_cmd(ref), env=env, check=True, capture_output=True, timeout=600)
    assert (ref / "arm_sweep.json").exists() and not list(ref.glob("*.png"))  # --no-figures
    # start again into another folder and SIGKILL it once a few chunks are on disk
    p = subprocess.Popen(
        _sweep_cmd(cut), env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE
    )
    chunks = cut / "chunks"
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and p.poll() is None:
        if len(list(chunks.glob("chunk_*.npz"))) >= 3:
            p.send_signal(signal.SIGKILL)
            break
        time.sleep(0.005)
    p.wait(timeout=60)
    assert p.returncode == -signal.SIGKILL, "the sweep finished before it could be killed"
    done = sorted(chunks.glob("chunk_*.npz"))
    assert 3 <= len(done) < 16 and not (cut / "arm_sweep.npz").exists()
    # resume: same configuration, same folder
    subprocess.run(_sweep_cmd(cut), env=env, check=True, capture_output=True, timeout=600)
    a, b = np.load(ref / "arm_sweep.npz"), np.load(cut / "arm_sweep.npz")
    assert sorted(a.files) == sorted(b.files)
    for k in a.files:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)
    # a different configuration in the same folder is refused (exit 2, one line)
    r = subprocess.run(
        _sweep_cmd(cut)[:-3] + ["--seed", "6", "--out", str(cut)], env=env, capture_output=True,
        text=True, timeout=600,
    )  # fmt: skip
    assert r.returncode == 2 and "another configuration" in r.stderr


def test_contact_check_of_the_best_designs_without_contacts(tmp_path):
    """--no-contacts: the K best plain cycles checked on one batched MJX model."""
    from ojax.cli.arm_sweep import run_arm_experiment

    cfg = _cfg(n_designs=4, grid=4, chunk=4, seed=2, contacts=False)
    m = run_arm_experiment(cfg, tmp_path, progress=False, top_k=2, contact_k=1)
    assert {p.name for p in tmp_path.glob("*.png")} == {
        "arm_sweep_params.png",
        "arm_sweep_best.png",
    }
    c = m["contact_check_of_best"]
    assert c["n_checked"] == 1 and 0 <= c["n_colliding"] <= 1 and m["contacts"] is None
    row = m["best"][0]
    assert row["contact_free"] == (min(row["min_distance_m"].values()) >= 0.0)
    assert set(row["min_distance_m"]) == {"arm_body", "arm_arm", "arm_leg", "arm_ground"}
    assert "contact_free" not in m["best"][1]


def test_sweep_with_contacts_plans_around_each_designs_contacts(tmp_path):
    """Every design's row == plan_gait on its own node mask (batched contact_node_mask);
    designs whose plain start or goal collides are masked; a resumed sweep is identical."""
    from ojax.cli.arm_sweep import run_arm_experiment
    from ojax.swim.arm_sweep import contact_node_masks, run_arm_sweep

    cfg = _cfg(n_designs=8, grid=4, chunk=4, seed=7)
    assert cfg["contacts"] is True  # the default
    # the data only (the figures with contacts: ojax reproduce --quick, tests/cli)
    m = run_arm_experiment(cfg, tmp_path, progress=False, top_k=3, contact_k=2, figures=False)
    assert not list(tmp_path.glob("*.png"))
    a = dict(np.load(tmp_path / "arm_sweep.npz"))
    rows = ArmSweepRow(*(a[k] for k in ArmSweepRow._fields))
    c = ArmContactRow(*(a[f"contact_{k}"] for k in ArmContactRow._fields))
    ok = np.flatnonzero(rows.feasible)
    assert 4 <= ok.size < 8  # infeasible designs too: masked, counted, 0
    bad = ~rows.feasible
    assert not (rows.found[bad].any() or c.changed[bad].any() or c.contact_nodes[bad].any())
    designs = jax.tree_util.tree_map(lambda x: np.asarray(x)[ok], sample_arm_designs(cfg))
    hit = ojax.contact_node_mask(designs, 4)
    assert hit.shape == (ok.size, 64)
    np.testing.assert_array_equal(c.contact_nodes[ok], hit.sum(axis=1))
    # the node masks the sweep keeps (bit-packed) are the per-node check's, node for node
    np.testing.assert_array_equal(contact_node_masks(c, 4)[ok], hit)
    assert not contact_node_masks(c, 4)[bad].any()
    with pytest.raises(ValueError, match="grid = 5"):
        contact_node_masks(c, 5)
    for j, i in enumerate(ok):
        d = design_at(designs, j)
        hit_i = hit[j]
        plain = ojax.plan_gait(d, n=4)
        plan = ojax.plan_gait(d, n=4, node_mask=~hit_i)
        ends = hit_i[int(plain.start)] or hit_i[int(plain.goal)]
        assert bool(c.start_goal_contact[i]) == bool(ends)
        assert bool(rows.found[i]) == (bool(plan.found) and not ends)
        assert bool(c.found_plain[i]) == bool(plain.found)
        nodes = np.asarray(plain.cycle.node)[: int(plain.cycle.length)]
        assert bool(c.changed[i]) == (bool(plain.found) and bool(hit_i[nodes].any()))
        if rows.found[i]:
            np.testing.assert_allclose(rows.net[i], plan.net_strength, rtol=1e-5)
            np.testing.assert_allclose(rows.thrust[i], plan.thrust.strength, rtol=1e-5)
            q = np.asarray(plan.cycle.q)[: int(plan.cycle.length)]
            assert not bool(np.asarray(ojax.check_contacts(q[None], _batch(d)).any).any())
        np.testing.assert_allclose(c.net_plain[i], plain.net_strength if plain.found else 0.0,
                                   rtol=1e-5)  # fmt: skip
        for v in (rows.net[i], c.net_plain[i], *c.min_distance[i]):
            assert np.isfinite(v)
    s = m["contacts"]
    assert s["n_changed"] == int(c.changed.sum()) and s["n_start_goal_contact"] == int(
        c.start_goal_contact.sum()
    )
    assert s["n_changed"] > 0 and s["n_found"] == int(rows.found.sum())
    assert all(row["contact_free"] for row in m["best"])
    assert m["contact_check_of_best"]["n_colliding"] == 0
    # resumed after losing a chunk: the same rows, bit for bit
    (tmp_path / "chunks" / "chunk_000001.npz").unlink()
    with count_compiles() as log:  # the same setting: the program compiled above
        r = run_arm_sweep(cfg, store_dir=tmp_path / "chunks", progress=False)
    assert not log, log
    for name, got in (*r.rows._asdict().items(),
                      *((f"contact_{k}", v) for k, v in r.contact._asdict().items())):  # fmt: skip
        np.testing.assert_array_equal(got, a[name], err_msg=name)
    # contacts are part of the store's key: the plain sweep is another configuration
    with pytest.raises(ValueError, match="another configuration"):
        run_arm_sweep(_cfg(n_designs=8, grid=4, chunk=4, seed=7, contacts=False),
                      store_dir=tmp_path / "chunks", progress=False)  # fmt: skip


def _batch(d):
    return jax.tree_util.tree_map(lambda x: np.asarray(x)[None], d)
