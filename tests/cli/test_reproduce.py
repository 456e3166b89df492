"""``ojax reproduce --quick`` end to end, as a user runs it (a subprocess).

Its own file so that pytest-xdist runs it beside the other tests (``--dist loadfile``).
The other commands at their smallest size: ``test_smoke.py``.

A green suite with a broken main command is a defect: these tests run the console script
itself (float32, JAX's default), so an import error, a crash or a missing output of any
command fails here.
"""

import json

from tests.cli.console import ojax


def test_reproduce_quick_writes_every_result(tmp_path):
    """``ojax reproduce --quick``: every figure command, metrics.json with each of them."""
    out = tmp_path / "results"
    ojax("reproduce", "--quick", "--out", out)
    metrics = json.loads((out / "metrics.json").read_text())
    expected = {"workspace", "crawl", "gait", "trajopt", "robot", "arm_sweep", "swim"}
    assert expected <= set(metrics), sorted(metrics)
    for name in expected:
        assert metrics[name]["wall_s"] > 0
        pngs = list((out / name).rglob("*.png"))
        assert pngs, f"{name} wrote no figure"
        assert all(p.stat().st_size > 5_000 for p in pngs), pngs
    assert metrics["gait"]["found"] if "found" in metrics["gait"] else True
    assert (out / "robot" / "robot.xml").stat().st_size > 1_000
