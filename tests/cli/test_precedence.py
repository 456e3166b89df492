"""The sweeps' settings: a flag given wins over the ``--config`` file, the file over the
defaults; the help shows the real defaults and imports no JAX; ``--version``; MuJoCo's
import notices stay off stdout. Parse-only: no sweep runs here.
"""

import argparse
import subprocess
import sys

import pytest

from ojax.cli.arm_sweep import ARM_DEFAULTS, config_from_args
from ojax.cli.main import build_parser, main
from ojax.cli.sweep import CRAWL_DEFAULTS, crawl_config


def _args(argv):
    return build_parser().parse_args([str(a) for a in argv])


def _toml(tmp_path, text):
    p = tmp_path / "c.toml"
    p.write_text(text)
    return p


def test_crawl_flags_beat_the_file_and_the_file_beats_the_defaults(tmp_path):
    cfg = _toml(
        tmp_path,
        'seed = 5\nchunk = 100\nperiod = 2.0\nrear = "printed"\n[range]\nL = [0.04, 0.08]\n',
    )
    base = ["sweep", "crawl", "--out", tmp_path / "o"]
    assert crawl_config(_args(base))["seed"] == CRAWL_DEFAULTS["seed"]
    c = crawl_config(_args(base + ["--config", cfg]))
    assert (c["seed"], c["chunk"], c["period"], c["rear"]) == (5, 100, 2.0, "printed")
    assert c["range.L"] == [0.04, 0.08] and c["n_designs"] == CRAWL_DEFAULTS["n_designs"]
    # flags equal to their defaults still win over the file
    c = crawl_config(_args(base + ["--config", cfg, "--seed", "0", "--chunk", "65536"]))
    assert (c["seed"], c["chunk"], c["period"], c["rear"]) == (0, 65536, 2.0, "printed")
    c = crawl_config(_args(base + ["--config", cfg, "--rear", "mirror", "--period", "1"]))
    assert (c["rear"], c["period"], c["seed"]) == ("mirror", 1.0, 5)


def test_arm_flags_beat_the_file_and_the_file_beats_the_defaults(tmp_path):
    cfg = _toml(tmp_path, 'seed = 5\ngrid = 8\nmethod = "grid"\n[range]\nb = [0.014, 0.016]\n')
    base = ["sweep", "arm", "--out", tmp_path / "o"]
    assert config_from_args(_args(base)) == config_from_args(_args(base + ["--grid", "12"]))
    c = config_from_args(_args(base + ["--config", cfg]))
    assert (c["seed"], c["grid"], c["method"], c["range.b"]) == (5, 8, "grid", [0.014, 0.016])
    c = config_from_args(_args(base + ["--config", cfg, "--seed", "0", "--grid", "12"]))
    assert (c["seed"], c["grid"], c["method"]) == (0, 12, "grid")
    assert _args(base).contact_k == 3


def test_the_help_defaults_are_the_schemas():
    from ojax.crawl.geometry import REAR_READINGS
    from ojax.crawl.sweep import crawl_sweep_schema
    from ojax.mjx.mjcf import MODES
    from ojax.sweep.config import validate_config
    from ojax.swim.arm_sweep import ARM_SWEEP_SCHEMA

    crawl = validate_config({}, crawl_sweep_schema())
    assert CRAWL_DEFAULTS == {k: crawl[k] for k in CRAWL_DEFAULTS}
    arm = validate_config({}, ARM_SWEEP_SCHEMA)
    assert ARM_DEFAULTS == {k: arm[k] for k in ARM_DEFAULTS}
    from ojax.cli import robot, sweep

    assert sweep.REAR_READINGS == REAR_READINGS and robot.MODES == MODES


def _parsers(p):
    yield p
    for a in p._actions:
        if isinstance(a, argparse._SubParsersAction):
            for sub in a.choices.values():
                yield from _parsers(sub)


def test_every_flag_has_help_and_the_help_shows_defaults(capsys):
    for p in _parsers(build_parser()):
        for a in p._actions:
            if not isinstance(a, argparse._SubParsersAction):
                assert a.help, (p.prog, a.option_strings)
    with pytest.raises(SystemExit) as e:
        main(["sweep", "crawl", "--help"])
    assert e.value.code == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "(default: 65536; file key chunk)" in text and "(default: results/sweep_crawl)" in text
    with pytest.raises(SystemExit):
        main(["sweep", "arm", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "K best designs (0: none) (default: 3)" in text and "--overwrite" in text


def test_version(capsys):
    import ojax

    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0 and capsys.readouterr().out.strip() == f"ojax {ojax.__version__}"


def test_help_imports_no_jax():
    code = (
        "import sys; import ojax, ojax.cli; from ojax.cli.main import build_parser; "
        "build_parser(); print('jax' in sys.modules, 'numpy' in sys.modules)"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and r.stdout.split() == ["False", "False"], r.stderr


def test_import_notices_go_to_stderr(tmp_path, monkeypatch, capsys):
    """``quiet_import`` (used for ``mujoco.mjx``, which prints "Failed to import warp")."""
    from ojax.cli._io import quiet_import

    (tmp_path / "ojax_noisy_test_module.py").write_text("print('Failed to import warp: none')\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(sys.modules, "ojax_noisy_test_module", raising=False)
    quiet_import("ojax_noisy_test_module")
    quiet_import("ojax_no_such_module_for_the_test")
    cap = capsys.readouterr()
    assert cap.out == "" and "Failed to import warp" in cap.err
    assert "ojax_noisy_test_module" in sys.modules


def test_crawl_overwrite_and_resume(tmp_path, capsys):
    """A changed sweep is refused, ``--overwrite`` starts it afresh, a rerun resumes it."""
    argv = ["sweep", "crawl", "--n-designs", "64", "--chunk", "32", "--refine-k", "0"]
    argv += ["--top-k", "1", "--no-progress", "--out", str(tmp_path)]
    assert main(argv) == 0
    capsys.readouterr()
    assert main(argv + ["--seed", "3"]) == 2
    assert "--overwrite" in capsys.readouterr().err
    assert main(argv + ["--seed", "3", "--overwrite"]) == 0
    assert "resumed" not in capsys.readouterr().err
    assert main(argv + ["--seed", "3"]) == 0
    err = capsys.readouterr().err
    assert f"resumed: 2 of 2 chunks from {tmp_path / 'chunks'}" in err
    assert "ojax sweep crawl: sweeping 64 designs" in err
