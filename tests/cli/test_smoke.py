"""Every ``ojax`` command end to end at its smallest size, as a user runs it (subprocess).

A green suite with a broken main command is a defect: these tests run the console script
itself (float32, JAX's default), so an import error, a crash or a missing output of any
command fails here.
"""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
# one-line reasons are on stderr; MJX prints its optional-backend notices there too
ENV = {**os.environ, "MPLBACKEND": "Agg", "JAX_ENABLE_X64": "0"}


def ojax(*argv, cwd=ROOT, timeout=900):
    exe = shutil.which("ojax")
    cmd = [exe] if exe else [sys.executable, "-m", "ojax"]
    r = subprocess.run(
        cmd + [str(a) for a in argv], capture_output=True, text=True, cwd=cwd, env=ENV,
        timeout=timeout,
    )  # fmt: skip
    assert r.returncode == 0, f"ojax {' '.join(map(str, argv))} exited {r.returncode}:\n{r.stderr}"
    return r


def test_reproduce_quick_writes_every_result(tmp_path):
    """``ojax reproduce --quick``: every figure command, metrics.json with each of them."""
    out = tmp_path / "results"
    ojax("reproduce", "--quick", "--out", out)
    metrics = json.loads((out / "metrics.json").read_text())
    expected = {"workspace", "crawl", "gait", "trajopt", "robot", "arm_sweep"}
    assert expected <= set(metrics), sorted(metrics)
    for name in expected:
        assert metrics[name]["wall_s"] > 0
        pngs = list((out / name).rglob("*.png"))
        assert pngs, f"{name} wrote no figure"
        assert all(p.stat().st_size > 5_000 for p in pngs), pngs
    assert metrics["gait"]["found"] if "found" in metrics["gait"] else True
    assert (out / "robot" / "robot.xml").stat().st_size > 1_000


def test_robot_mjcf_loads_in_mujoco(tmp_path):
    import mujoco

    path = tmp_path / "robot.xml"
    r = ojax("robot", "--mjcf", path, "--mode", "swim")
    assert "wrote" in r.stdout
    m = mujoco.MjModel.from_xml_path(str(path))
    assert m.njnt > 0 and m.nbody > 1


def test_bench_quick_writes_a_table(tmp_path):
    """``ojax bench --quick`` of the cheapest benchmark, then ``--render`` of its JSON."""
    js = tmp_path / "bench.json"
    r = ojax("bench", "--quick", "--only", "workspace", "--json", js)
    rec = json.loads(js.read_text())
    assert rec["rows"] and all(row["ojax"] > 0 for row in rec["rows"])
    assert "| benchmark |" in r.stdout
    md = tmp_path / "B.md"
    ojax("bench", "--render", js, "--md", md)
    assert "workspace" in md.read_text()


def test_sweep_commands_smallest_size(tmp_path):
    """Both sweeps through their own flags (the parser path that reproduce does not take)."""
    crawl = tmp_path / "crawl"
    ojax("sweep", "crawl", "--n-designs", 256, "--chunk", 128, "--refine-k", 0, "--no-progress",
         "--out", crawl)  # fmt: skip
    assert (crawl / "crawl_sweep.npz").is_file() and (crawl / "crawl_sweep.json").is_file()
    arm = tmp_path / "arm"
    ojax("sweep", "arm", "--n-designs", 8, "--grid", 4, "--chunk", 8, "--contact-check", 0,
         "--no-progress", "--out", arm)  # fmt: skip
    assert (arm / "arm_sweep.npz").is_file() and (arm / "arm_sweep.json").is_file()
