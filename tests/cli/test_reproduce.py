"""``ojax reproduce --quick`` end to end, as a user runs it (a subprocess).

Its own file so that pytest-xdist runs it beside the other tests (``--dist loadfile``).
The other commands at their smallest size: ``test_smoke.py``.

A green suite with a broken main command is a defect: these tests run the console script
itself (float32, JAX's default), so an import error, a crash or a missing output of any
command fails here.
"""

import json

import numpy as np

import ojax as ojax_api
from tests.cli.console import ojax


def test_reproduce_quick_writes_every_result(tmp_path):
    """``ojax reproduce --quick``: every figure command, metrics.json with each of them."""
    out = tmp_path / "results"
    # without the console script's compilation cache: within one run each program compiles
    # once, so a fresh cache only costs (every program serialized, hashed and written); the
    # other console-script tests run with it (tests/conftest.py)
    ojax("--cache-dir", "off", "reproduce", "--quick", "--out", out)
    metrics = json.loads((out / "metrics.json").read_text())
    expected = {"workspace", "crawl", "gait", "trajopt", "robot", "arm_sweep", "swim"}
    assert expected <= set(metrics), sorted(metrics)
    for name in expected:
        assert metrics[name]["wall_s"] > 0
        pngs = list((out / name).rglob("*.png"))
        assert pngs, f"{name} wrote no figure"
        assert all(p.stat().st_size > 5_000 for p in pngs), pngs
    assert metrics["gait"]["found"] if "found" in metrics["gait"] else True
    # ojax gait: its JSON is plan_gait's (float32 in the command, float64 here)
    g = json.loads((out / "gait" / "gait.json").read_text())
    plan = ojax_api.plan_gait(n=g["n"])
    np.testing.assert_allclose(
        g["thrust_strength_mm3"], float(plan.thrust.strength) * 1e9, rtol=1e-4
    )
    np.testing.assert_allclose(g["net_strength_mm3"], float(plan.net_strength) * 1e9, rtol=1e-4)
    assert g["thrust_nodes"] == int(plan.thrust.length)
    assert (out / "gait" / "fig_swimming_gait.png").stat().st_size > 10_000
    assert (out / "robot" / "robot.xml").stat().st_size > 1_000
