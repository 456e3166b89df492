"""Run the ``ojax`` console script as a user does (a subprocess, float32, no display)."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
# one-line reasons are on stderr; MJX prints its optional-backend notices there too.
# float32 as a user runs it; compiled without most of XLA's optimizing passes (as the
# in-process tests are, tests/conftest.py): compilation, not execution, is the time of a
# smallest-size run, and the passes change no result's meaning. OJAX_TEST_XLA_OPT=1 keeps them.
ENV = {**os.environ, "MPLBACKEND": "Agg", "JAX_ENABLE_X64": "0"}
if os.environ.get("OJAX_TEST_XLA_OPT", "0") != "1":
    ENV["JAX_DISABLE_MOST_OPTIMIZATIONS"] = "1"


def ojax(*argv, cwd=ROOT, timeout=900):
    exe = shutil.which("ojax")
    cmd = [exe] if exe else [sys.executable, "-m", "ojax"]
    r = subprocess.run(
        cmd + [str(a) for a in argv], capture_output=True, text=True, cwd=cwd, env=ENV,
        timeout=timeout,
    )  # fmt: skip
    assert r.returncode == 0, f"ojax {' '.join(map(str, argv))} exited {r.returncode}:\n{r.stderr}"
    return r
