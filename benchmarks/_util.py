"""Shared helpers of the benchmark suite: timing, machine info, result rows."""

from __future__ import annotations

import os
import platform
import statistics
import time
from typing import Any

import jax
import numpy as np


def timeit(fn, repeats: int = 5, warmup: int = 1) -> float:
    """Median wall time (s) of ``fn()``; its result is blocked on (``jax.block_until_ready``)."""
    for _ in range(warmup):
        jax.block_until_ready(fn())
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        jax.block_until_ready(fn())
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)


def timed(fn, repeats):
    """(median seconds, first-call seconds incl. compile, result)."""
    t0 = time.perf_counter()
    out = jax.block_until_ready(fn())
    first = time.perf_counter() - t0
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = jax.block_until_ready(fn())
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts)), first, out


def compile_time(jitted, *args, **kwargs) -> tuple[Any, float]:
    """(compiled executable, seconds to lower + compile) of a ``jax.jit`` function."""
    t0 = time.perf_counter()
    compiled = jitted.lower(*args, **kwargs).compile()
    return compiled, time.perf_counter() - t0


def machine() -> dict:
    """Backend, device, host and versions, for every benchmark record."""
    import importlib.metadata as md

    dev = jax.devices()[0]
    vers = {}
    for pkg in ("jax", "jaxlib", "numpy", "scipy", "networkx", "optax", "mujoco", "mujoco-mjx"):
        try:
            vers[pkg] = md.version(pkg)
        except md.PackageNotFoundError:
            pass
    try:
        load = os.getloadavg()[0]
    except OSError:  # pragma: no cover - not on every OS
        load = float("nan")
    return {
        "backend": jax.default_backend(),
        "device": getattr(dev, "device_kind", str(dev)),
        "device_count": jax.device_count(),
        "cpu_count": os.cpu_count(),
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "python": platform.python_version(),
        "versions": vers,
        "loadavg_1min_at_start": load,
    }


def row(
    benchmark: str,
    case: str,
    metric: str,
    ojax: float,
    peer: str | None = None,
    peer_value: float | None = None,
    *,
    higher_is_better: bool = True,
    compile_s: float | None = None,
    notes: str = "",
) -> dict:
    """One result row; ``ratio`` is how many times better ojax is than the peer."""
    ratio = None
    if peer_value is not None and ojax and peer_value:
        ratio = ojax / peer_value if higher_is_better else peer_value / ojax
    return {
        "benchmark": benchmark,
        "case": case,
        "metric": metric,
        "ojax": float(ojax),
        "peer": peer,
        "peer_value": None if peer_value is None else float(peer_value),
        "ratio": ratio,
        "compile_s": compile_s,
        "notes": notes,
    }


def as_float(x) -> float:
    return float(np.asarray(x))
