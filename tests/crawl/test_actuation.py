"""The crawl actuation (one Actuation for every crawl function), Fig. 6's forces and the
sweep experiment as data."""

import json

import jax
import numpy as np
import pytest

import ojax
from ojax.crawl import (
    DEFAULT_ACTUATION,
    Actuation,
    crawl_experiment,
    fig6_forces,
)


def test_actuation_defaults_profile_and_dt():
    a = Actuation()
    assert a == DEFAULT_ACTUATION == (0.1, 0.5, 8, 1.0)
    assert a.validate() is a
    np.testing.assert_array_equal(a.profile(), ojax.actuation_profile(0.1, 0.5, 8))
    assert a.dt == pytest.approx(1.0 / 16)
    b = Actuation(theta0=0.2, theta1=0.7, n_half=5, period=2.5)
    # the cosine profile written out independently: bends in n_half steps and back
    k = np.arange(10)
    ref = 0.2 + 0.5 * 0.5 * (1 - np.cos(np.pi * k / 5))
    np.testing.assert_allclose(np.asarray(b.profile()), ref, rtol=1e-6)
    assert b.dt == pytest.approx(0.25)


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"theta0": -0.1}, r"theta0 must be in \[0, 1.5\) rad"),
        ({"theta0": float("nan")}, r"theta0 must be in"),
        ({"theta1": 1.6}, r"theta1 must be in \(0, 1.5\] rad"),
        ({"theta0": 0.6, "theta1": 0.5}, r"theta0 must be below theta1"),
        ({"theta0": 0.5, "theta1": 0.5}, r"theta0 must be below theta1"),
        ({"n_half": 1}, r"n_half must be an integer >= 2"),
        ({"n_half": 8.0}, r"n_half must be an integer >= 2"),
        ({"period": 0.0}, r"period must be finite and > 0 s"),
        ({"period": float("inf")}, r"period must be finite and > 0 s"),
        ({"period": "fast"}, r"period must be a real number"),
    ],
)
def test_actuation_validate_names_the_field_and_range(kw, match):
    with pytest.raises(ValueError, match=match):
        Actuation(**kw).validate()


def test_every_crawl_function_takes_the_actuation():
    a = Actuation(theta0=0.15, theta1=0.45, n_half=6, period=0.8)
    d = ojax.CrawlDesign()
    o = ojax.crawl_objectives(d, a)
    c = ojax.crawl_cycle(ojax.actuation_profile(0.15, 0.45, 6), 0.8 / 12, d)
    np.testing.assert_allclose(o.stride, c.stride, rtol=1e-5)
    assert bool(o.feasible) == bool(c.feasible)
    # another actuation gives another stride: the argument is used
    assert abs(float(ojax.crawl_objectives(d).stride) - float(o.stride)) > 1e-5
    start = jax.tree_util.tree_map(lambda x: np.asarray(x)[None], d)
    ref = ojax.refine_designs(start, ojax.SWEEP_LO, ojax.SWEEP_HI, steps=0, actuation=a)
    np.testing.assert_allclose(ref.stride0[0], o.stride, rtol=1e-5)
    r = ojax.run_crawl_sweep(64, chunk=64, progress=False, actuation=a)
    i = int(np.flatnonzero(r.objectives.feasible)[0])
    di = jax.tree_util.tree_map(lambda x: np.asarray(x)[i], r.designs)
    np.testing.assert_allclose(
        r.objectives.stride[i], ojax.crawl_objectives(di, a).stride, rtol=1e-4, atol=1e-7
    )
    with pytest.raises(ValueError, match="theta0"):
        ojax.refine_designs(start, ojax.SWEEP_LO, ojax.SWEEP_HI, actuation=Actuation(0.6, 0.5))


def test_fig6_forces_are_the_cycles_forces_per_mu():
    a = Actuation(n_half=6)
    f = fig6_forces(mus=(0.2, 0.4), actuation=a, rear="printed")
    assert f.F_R_front.shape == (2, 12) and f.theta.shape == (12,) and f.phase.shape == (12,)
    np.testing.assert_array_equal(f.mus, [0.2, 0.4])
    m = np.float32(0.4)
    d = ojax.CrawlDesign().replace(mu_toe_f=m, mu_sole_f=m, mu_toe_r=m, mu_sole_r=m)
    c = ojax.crawl_cycle(a.profile(), a.dt, d, rear="printed", anchoring="no_slip")
    for k in ("F_R_front", "F_R_rear", "F_F_front", "F_F_rear"):
        np.testing.assert_allclose(getattr(f, k)[1], getattr(c, k), rtol=1e-6)
    # Newton's vertical law: the normal forces carry the weight on average over a cycle
    total = f.F_R_front + f.F_R_rear
    np.testing.assert_allclose(total.mean(axis=1), 0.1 * 9.8, rtol=1e-4)
    with pytest.raises(ValueError, match="mus"):
        fig6_forces(mus=())


def test_crawl_experiment_returns_data_and_json_metrics(tmp_path):
    a = Actuation(theta0=0.1, theta1=0.5, n_half=4)
    res = crawl_experiment(
        300, chunk=300, actuation=a, top_k=2, refine_k=1, refine_steps=2, progress=False,
        store_dir=tmp_path / "chunks",
    )  # fmt: skip
    m = res.metrics
    assert m["n_designs"] == 300 and m["n_feasible"] == res.sweep.n_feasible > 0
    assert m["actuation"] == {"theta0": 0.1, "theta1": 0.5, "n_half": 4, "period": 1.0}
    assert len(m["best"]) == 2 and m["refinement"]["steps"] == 2
    assert res.refinement.history.shape == (3, 1)
    # every design of the refinement stays inside the sweep box
    for f, v in m["refinement"]["designs"][0].items():
        assert float(getattr(ojax.SWEEP_LO, f)) <= v <= float(getattr(ojax.SWEEP_HI, f))
    json.dumps(m)  # JSON-able as it is
    assert (tmp_path / "chunks" / "manifest.json").exists()
