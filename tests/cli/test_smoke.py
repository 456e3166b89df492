"""``ojax robot --mjcf`` and ``ojax bench`` end to end, as a user runs them (subprocess).

The figure commands run in ``test_reproduce.py`` (``ojax reproduce --quick``); the sweep
commands through their flags in ``tests/sweep/test_runner.py`` (crawl) and
``tests/swim/test_arm_sweep.py`` (arm, killed and resumed).

A green suite with a broken main command is a defect: these tests run the console script
itself (float32, JAX's default), so an import error, a crash or a missing output of any
command fails here.
"""

import json

from tests.cli.console import ojax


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
