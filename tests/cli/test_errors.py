"""Every user error of the console script: exit 2, one line on stderr naming the command and
the flag or file, no traceback, and no work done first.

In-process (``ojax.cli.main.main``) except one subprocess for the exit status of the
console script itself.
"""

import json
import os
import shutil
import subprocess
import sys
from types import SimpleNamespace

import pytest

from ojax.cli.main import main

ROOT_USER = hasattr(os, "geteuid") and os.geteuid() == 0

#: command -> argv before ``--out`` (the smallest run of each command).
COMMANDS = {
    "workspace": ["workspace", "--n", "4"],
    "gait": ["gait", "--n", "3"],
    "crawl": ["crawl"],
    "trajopt": ["trajopt", "--n", "4"],
    "robot": ["robot", "--crawl"],
    "sweep crawl": ["sweep", "crawl", "--n-designs", "8"],
    "sweep arm": ["sweep", "arm", "--n-designs", "8"],
    "swim": ["swim", "--quick"],
    "reproduce": ["reproduce", "--quick"],
}


def _run(argv, capsys):
    try:
        rc = main([str(a) for a in argv])
    except SystemExit as e:
        rc = e.code
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def _one_line_error(rc, err, command, *names):
    assert rc == 2, err
    assert "Traceback" not in err, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"ojax {command}: error: "), lines[0]
    for name in names:
        assert str(name) in lines[0], (name, lines[0])
    return lines[0]


@pytest.mark.parametrize("command", COMMANDS)
def test_out_an_existing_file(tmp_path, capsys, command):
    f = tmp_path / "afile"
    f.write_text("x")
    rc, out, err = _run(COMMANDS[command] + ["--out", f], capsys)
    _one_line_error(rc, err, command, "--out", f)
    assert out == "" and f.read_text() == "x"


@pytest.mark.parametrize("command", ["workspace", "sweep crawl", "sweep arm", "reproduce"])
def test_out_unwritable(tmp_path, capsys, command):
    if ROOT_USER:  # root writes through permissions: a path below a regular file fails for all
        (tmp_path / "afile").write_text("x")
        out_path = tmp_path / "afile" / "sub"
    else:
        locked = tmp_path / "locked"
        locked.mkdir()
        locked.chmod(0o500)
        out_path = locked / "sub"
    try:
        rc, _, err = _run(COMMANDS[command] + ["--out", out_path], capsys)
    finally:
        if not ROOT_USER:
            (tmp_path / "locked").chmod(0o700)
    _one_line_error(rc, err, command, "--out", out_path)


def test_output_files_that_are_folders(tmp_path, capsys):
    rc, _, err = _run(["robot", "--mjcf", tmp_path], capsys)
    _one_line_error(rc, err, "robot", "--mjcf", tmp_path)
    rc, _, err = _run(["crawl", "--figure", tmp_path, "--out", tmp_path / "o"], capsys)
    _one_line_error(rc, err, "crawl", "--figure", tmp_path)


@pytest.mark.parametrize("model", ["crawl", "arm"])
def test_config_a_folder_a_missing_file_and_truncated_toml(tmp_path, capsys, model):
    out = tmp_path / "o"
    rc, _, err = _run(["sweep", model, "--config", tmp_path, "--out", out], capsys)
    _one_line_error(rc, err, f"sweep {model}", "--config", tmp_path)
    rc, _, err = _run(["sweep", model, "--config", tmp_path / "no.toml", "--out", out], capsys)
    _one_line_error(rc, err, f"sweep {model}", "--config", "no.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("n_designs = 10\nchunk = \n")
    rc, _, err = _run(["sweep", model, "--config", bad, "--out", out], capsys)
    _one_line_error(rc, err, f"sweep {model}", "--config", bad, "not valid TOML")
    bad.write_bytes(b"\xff\xfe\x00 = 1")
    rc, _, err = _run(["sweep", model, "--config", bad, "--out", out], capsys)
    _one_line_error(rc, err, f"sweep {model}", "--config", bad)
    assert not out.exists()


@pytest.mark.parametrize("model", ["crawl", "arm"])
def test_truncated_manifest(tmp_path, capsys, model):
    chunks = tmp_path / "chunks"
    chunks.mkdir()
    (chunks / "manifest.json").write_text('{"hash": "abc", "config": {"n_designs": 8,')
    rc, _, err = _run(["sweep", model, "--n-designs", "8", "--out", tmp_path], capsys)
    line = _one_line_error(rc, err, f"sweep {model}", chunks / "manifest.json", "--overwrite")
    assert "JSON" in line or "Expecting" in line


def test_chunk_folder_a_file(tmp_path, capsys):
    (tmp_path / "chunks").write_text("x")
    rc, _, err = _run(["sweep", "crawl", "--n-designs", "8", "--out", tmp_path], capsys)
    _one_line_error(rc, err, "sweep crawl", tmp_path / "chunks")


def test_n_designs_too_large_for_the_disk_or_the_memory(tmp_path, capsys, monkeypatch):
    from ojax.cli import _io

    argv = ["sweep", "crawl", "--n-designs", "1e9", "--out", tmp_path / "o"]
    monkeypatch.setattr(shutil, "disk_usage", lambda p: SimpleNamespace(free=10**9))
    rc, _, err = _run(argv, capsys)
    _one_line_error(rc, err, "sweep crawl", "n_designs = 1000000000", "disk")
    monkeypatch.setattr(shutil, "disk_usage", lambda p: SimpleNamespace(free=10**14))
    monkeypatch.setattr(_io, "available_memory", lambda: 10**9)
    rc, _, err = _run(argv, capsys)
    _one_line_error(rc, err, "sweep crawl", "n_designs = 1000000000", "memory")
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    ("argv", "names"),
    [
        (["sweep", "crawl", "--chunk", "0"], ["--chunk"]),
        (["sweep", "crawl", "--chunk", "1e30"], ["--chunk", "16777216"]),
        (["sweep", "crawl", "--n-designs", "many"], ["--n-designs"]),
        (["sweep", "crawl", "--seed", "-1"], ["--seed"]),
        (["sweep", "crawl", "--rear", "flipped"], ["--rear"]),
        (["sweep", "crawl", "--theta0", "0.7"], ["theta0"]),
        (["sweep", "arm", "--grid", "100"], ["--grid", "[3, 64]"]),
        (["sweep", "arm", "--method", "sobol"], ["--method"]),
        (["sweep", "arm", "--contact-check", "-1"], ["--contact-check"]),
        (["workspace", "--n", "1"], ["--n"]),
        (["robot", "--contacts", "99"], ["--contacts"]),
        (["robot"], ["--mjcf"]),
        (["bench", "--only", "nothing"], ["--only"]),
    ],
)
def test_bad_flags(tmp_path, capsys, argv, names):
    command = " ".join(argv[: 2 if argv[0] == "sweep" else 1])
    rc, _, err = _run(argv + ([] if argv[0] == "bench" else ["--out", tmp_path / "o"]), capsys)
    _one_line_error(rc, err, command, *names)


def test_errors_inside_a_run_are_one_line(tmp_path, capsys, monkeypatch):
    from ojax.cli import workspace

    def denied(out, n):
        raise PermissionError(13, "Permission denied", str(tmp_path / "x.png"))

    monkeypatch.setattr(workspace, "run", denied)
    rc, _, err = _run(["workspace", "--out", tmp_path], capsys)
    _one_line_error(rc, err, "workspace", tmp_path / "x.png", "Permission denied")

    def warns(out, n):
        import warnings

        warnings.warn("chunk file c.npz is unreadable:\n recomputing it", UserWarning, stacklevel=2)
        return 0

    monkeypatch.setattr(workspace, "run", warns)
    rc, _, err = _run(["workspace", "--out", tmp_path], capsys)
    assert (
        rc == 0
        and err == "ojax workspace: warning: chunk file c.npz is unreadable: recomputing it\n"
    )

    def interrupted(out, n):
        raise KeyboardInterrupt

    monkeypatch.setattr(workspace, "run", interrupted)
    rc, _, err = _run(["workspace", "--out", tmp_path], capsys)
    assert rc == 130 and err.strip() == "ojax workspace: interrupted"


@pytest.mark.parametrize("model", ["crawl", "arm"])
def test_a_refused_sweep_folder_names_the_settings_and_suggests_overwrite(tmp_path, capsys, model):
    from ojax.sweep.store import ChunkStore

    ChunkStore(tmp_path / "chunks", {"n_designs": 8, "seed": 99}, n_chunks=1)
    argv = ["sweep", model, "--n-designs", "8", "--no-progress"]
    argv += ["--refine-k", "0"] if model == "crawl" else ["--contact-check", "0"]
    rc, out, err = _run(argv + ["--out", tmp_path], capsys)
    # one line: the folder is refused before the note of the work ahead
    _one_line_error(rc, err, f"sweep {model}", "seed: 99 in the folder", "--overwrite")
    assert out == ""
    assert json.loads((tmp_path / "chunks" / "manifest.json").read_text())["config"]["seed"] == 99
    if model == "crawl":  # --overwrite takes the folder over, through the chunk store
        rc, _, err = _run(argv + ["--top-k", "1", "--out", tmp_path, "--overwrite"], capsys)
        assert rc == 0, err
        assert err.startswith("ojax sweep crawl: sweeping 8 designs"), err
        manifest = json.loads((tmp_path / "chunks" / "manifest.json").read_text())
        assert manifest["config"]["seed"] == 0


def test_console_script_exit_status_and_one_line(tmp_path):
    f = tmp_path / "afile"
    f.write_text("x")
    r = subprocess.run(
        [sys.executable, "-m", "ojax", "sweep", "arm", "--out", str(f)],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr
    assert r.stderr.startswith("ojax sweep arm: error: argument --out: ")
