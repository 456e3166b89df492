"""Strong and weak scaling of the sharded sweeps over the local devices (issue 7).

For k = 1, 2, 4, ... up to all local devices, runs on a 1-D mesh of the first k devices:
- the crawl sweep (closed-form model), strong scaling (N designs in total) and weak scaling
  (N/D designs per device);
- the arm sweep (workspace + A* gait per design), strong and weak, likewise;
and checks that every sharded result equals the 1-device one. Compile time is excluded
(each configuration runs once to compile, then is timed).

    python experiments/scaling.py --json OUT.json [--crawl-n 10000000] [--arm-n 1024]
    XLA_FLAGS=--xla_force_host_platform_device_count=4 python experiments/scaling.py ...  # CPU test
"""

from __future__ import annotations

import argparse
import time

import jax
import numpy as np

import ojax
from benchmarks import machine
from ojax.sweep.store import save_json_atomic


def _time_sweep(fn, designs, mesh, chunk, batch_size=None):
    r = ojax.run_sweep(fn, designs, chunk=chunk, mesh=mesh, progress=False, batch_size=batch_size)
    t0 = time.perf_counter()
    r2 = ojax.run_sweep(fn, designs, chunk=chunk, mesh=mesh, progress=False, batch_size=batch_size)
    wall = time.perf_counter() - t0 - r2.compile_s
    return r2, wall, r.compile_s


def _equal(a, b) -> bool:
    la, lb = jax.tree_util.tree_leaves(a), jax.tree_util.tree_leaves(b)
    return all(np.allclose(x, y, rtol=1e-5, atol=1e-7) for x, y in zip(la, lb, strict=True))


def scaling(name, make_designs, fn, n_total, chunk_per_device, batch_size=None) -> list[dict]:
    devs = jax.devices()
    counts = [k for k in (1, 2, 4, 8, 16, 32) if k <= len(devs)]
    rows, ref = [], {}
    for mode in ("strong", "weak"):
        for k in counts:
            n = n_total if mode == "strong" else (n_total // counts[-1]) * k
            designs = make_designs(n)
            mesh = ojax.make_mesh(devs[:k])
            r, wall, comp = _time_sweep(fn, designs, mesh, chunk_per_device * k, batch_size)
            same = None  # equality is checked in strong scaling: same designs, k devices
            if mode == "strong" and k == 1:
                ref[mode] = r.outputs
            elif mode == "strong":
                same = _equal(r.outputs, ref[mode])
            rows.append({"sweep": name, "mode": mode, "devices": k, "designs": n, "run_s": wall,
                         "designs_per_s": n / wall, "compile_s": comp, "equal_to_1_device": same})  # fmt: skip
            print(f"{name:6s} {mode:6s} devices={k:2d} designs={n:9d} run {wall:8.3f} s "
                  f"({n / wall:.3e}/s) equal={same}", flush=True)  # fmt: skip
    base = {
        m: next(r for r in rows if r["mode"] == m and r["devices"] == 1) for m in ("strong", "weak")
    }
    for r in rows:
        b = base[r["mode"]]
        r["speedup"] = b["run_s"] / r["run_s"] if r["mode"] == "strong" else None
        r["efficiency"] = (
            b["run_s"] / (r["devices"] * r["run_s"])
            if r["mode"] == "strong"
            else b["run_s"] / r["run_s"]
        )
    return rows


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--crawl-n", type=int, default=1_000_000)
    p.add_argument("--arm-n", type=int, default=256)
    p.add_argument("--arm-grid", type=int, default=12)
    p.add_argument("--json", default=None)
    a = p.parse_args(argv)

    def crawl_designs(n):
        return ojax.uniform_batch(ojax.SWEEP_LO, ojax.SWEEP_HI, n, seed=0)

    def arm_designs(n):
        cfg = ojax.validate_config({"n_designs": n, "seed": 0}, ojax.ARM_SWEEP_SCHEMA)
        return ojax.sample_arm_designs(cfg)

    cpu = jax.default_backend() == "cpu"
    rows = scaling("crawl", crawl_designs, lambda d: ojax.crawl_objectives(d, solver="closed"),
                   a.crawl_n, 1 << 16 if cpu else 1 << 20)  # fmt: skip
    rows += scaling("arm", arm_designs, lambda d: ojax.arm_sweep_metrics(d, a.arm_grid), a.arm_n,
                    max(1, a.arm_n // max(1, len(jax.devices()))), 1 if cpu else None)  # fmt: skip
    out = {"machine": machine(), "rows": rows, "args": vars(a)}
    if a.json:
        save_json_atomic(a.json, out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
