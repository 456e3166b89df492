"""Benchmark: the arm workspace grid (Eq. 18-21 + projected area) against NumPy and a loop.

Peers, measured in the same run on the same points:
- a plain vectorized NumPy (float32) evaluation of Eq. 21 per point (q, position, normal, area);
- a per-point Python loop over six 4x4 DH products (the paper's MATLAB-style evaluation).

Usage:
    python experiments/bench_workspace.py [--n 128] [--json out.json]
    python experiments/bench_workspace.py --gpu --json gpu.json   # 256^3 and 512^3
"""

from __future__ import annotations

import argparse
import time

import jax
import numpy as np
from _bench import machine, timeit, write_json

import ojax


def numpy_workspace(design: ojax.ArmDesign, n: int):
    """Vectorized NumPy float32: Eq. 20 + Eq. 21 evaluated independently at every point."""
    f = np.float32
    axes = [
        np.linspace(lo, hi, n, dtype=f) for lo, hi in zip(design.q_min, design.q_max, strict=True)
    ]
    q = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    th = f(design.theta_int) + q
    R = f(design.a) / (2 * np.sin(np.pi / design.n, dtype=f))
    H = np.sqrt(f(design.b) ** 2 - 2 * R**2 * (1 - np.cos(th)))
    d0, d1, d2 = H[:, 0] + f(design.L_s), H[:, 1] + f(design.L_s), H[:, 2] + f(design.L_p)
    c, s = np.cos(th), np.sin(th)
    c0, c1, c2, s0, s1, s2 = c[:, 0], c[:, 1], c[:, 2], s[:, 0], s[:, 1], s[:, 2]
    ha = f(0.5) * f(design.a)
    pos = np.stack(
        [-d2 * c0 * s1 - ha * s0 + d1 * s0, -d2 * s0 * s1 + ha * c0 - d1 * c0, d2 * c1 - ha + d0],
        -1,
    )
    nrm = np.stack([c0 * c1 * c2 - s0 * s2, s0 * c1 * c2 + c0 * s2, s1 * c2], -1)
    area = f(design.plate_area) * np.abs(nrm[:, 1])
    return q, pos, nrm, area


def _dh(alpha, a, d, theta):
    ca, sa, ct, st = np.cos(alpha), np.sin(alpha), np.cos(theta), np.sin(theta)
    return np.array(
        [
            [ct, -ca * st, sa * st, a * ct],
            [st, ca * ct, -sa * ct, a * st],
            [0, sa, ca, d],
            [0, 0, 0, 1],
        ]
    )


def loop_workspace(design: ojax.ArmDesign, n: int):
    """Per point: the six-row DH table, six 4x4 products (Eq. 19), area from the normal."""
    axes = [np.linspace(lo, hi, n) for lo, hi in zip(design.q_min, design.q_max, strict=True)]
    out = []
    a, b, L_s, L_p = float(design.a), float(design.b), float(design.L_s), float(design.L_p)
    R = a / (2 * np.sin(np.pi / design.n))
    for q0 in axes[0]:
        for q1 in axes[1]:
            for q2 in axes[2]:
                th = float(design.theta_int) + np.array([q0, q1, q2])
                H = np.sqrt(b**2 - 2 * R**2 * (1 - np.cos(th)))
                rows = [
                    (0, 0, H[0], 0),
                    (np.pi / 2, 0, L_s, th[0]),
                    (0, a / 2, H[1], -np.pi / 2),
                    (-np.pi / 2, 0, L_s - a / 2, th[1] + np.pi / 2),
                    (0, 0, H[2], 0),
                    (0, 0, L_p, th[2]),
                ]
                T = np.eye(4)
                for r in rows:
                    T = T @ _dh(*r)
                out.append((T[:3, 3], T[:3, 0], float(design.plate_area) * abs(T[1, 0])))
    return out


def bench_cpu(n: int, loop_n: int, repeats: int) -> dict:
    design = ojax.ArmDesign()  # float32 leaves
    t0 = time.perf_counter()
    compiled = ojax.workspace.lower(design, n=n).compile()
    compile_s = time.perf_counter() - t0
    t_jax = timeit(lambda: compiled(design), repeats=repeats)
    t_np = timeit(lambda: numpy_workspace(design, n), repeats=max(3, repeats // 2))
    # same points, same answers
    ws = compiled(design)
    q, pos, nrm, area = numpy_workspace(design, n)
    err = float(np.max(np.abs(np.asarray(ws.position) - pos)))
    t0 = time.perf_counter()
    loop_workspace(design, loop_n)
    t_loop = (time.perf_counter() - t0) / loop_n**3  # per configuration
    small = jax.block_until_ready(ojax.workspace(design, loop_n))
    t_small = timeit(lambda: ojax.workspace(design, loop_n), repeats=repeats)
    N = n**3
    res = {
        "n": n,
        "configurations": N,
        "compile_s": compile_s,
        "ojax_s": t_jax,
        "ojax_configs_per_s": N / t_jax,
        "numpy_s": t_np,
        "numpy_configs_per_s": N / t_np,
        "speedup_vs_numpy": t_np / t_jax,
        "max_abs_diff_vs_numpy_m": err,
        "loop_n": loop_n,
        "loop_configs_per_s": 1 / t_loop,
        "ojax_small_configs_per_s": loop_n**3 / t_small,
        "speedup_vs_loop_same_grid": (t_loop * loop_n**3) / t_small,
        "speedup_vs_loop_per_config": (N / t_jax) * t_loop,
    }
    del small
    return res


def bench_gpu(sizes, repeats: int) -> list[dict]:
    design = ojax.ArmDesign()
    rows = []
    for n in sizes:
        t0 = time.perf_counter()
        compiled = ojax.workspace.lower(design, n=n).compile()
        compile_s = time.perf_counter() - t0
        t = timeit(lambda c=compiled: c(design), repeats=repeats)
        rows.append(
            {
                "n": n,
                "configurations": n**3,
                "compile_s": compile_s,
                "ojax_s": t,
                "configs_per_s": n**3 / t,
            }
        )
        print(
            f"n={n}: {n**3 / t:.3e} configs/s ({t * 1e3:.2f} ms), compile {compile_s:.2f} s",
            flush=True,
        )
    return rows


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, default=128)
    p.add_argument("--loop-n", type=int, default=12)
    p.add_argument("--repeats", type=int, default=7)
    p.add_argument("--gpu", action="store_true", help="GPU sizes 256^3, 512^3")
    p.add_argument("--json", default=None)
    a = p.parse_args()
    out = {"machine": machine(), "dtype": "float32"}
    if a.gpu:
        out["gpu"] = bench_gpu([128, 256, 512], a.repeats)
        out["cpu_peer_note"] = "peers are CPU-only; see the CPU run"
    else:
        r = bench_cpu(a.n, a.loop_n, a.repeats)
        out["cpu"] = r
        print(
            f"workspace {a.n}^3 float32 on {out['machine']['device']}: ojax {r['ojax_s'] * 1e3:.1f} ms "
            f"({r['ojax_configs_per_s']:.3e}/s), numpy {r['numpy_s'] * 1e3:.1f} ms -> "
            f"{r['speedup_vs_numpy']:.1f}x; loop {r['loop_configs_per_s']:.3e}/s -> "
            f"{r['speedup_vs_loop_same_grid']:.0f}x on {a.loop_n}^3; compile {r['compile_s']:.2f} s"
        )
    if a.json:
        write_json(a.json, out)


if __name__ == "__main__":
    main()
