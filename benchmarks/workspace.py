"""Benchmark: the arm workspace grid (Eq. 18-21 + projected area).

Peers, measured in the same run on the same points:
- a plain vectorized NumPy (float32) evaluation of Eq. 21 at every point;
- a per-point Python loop over six 4x4 DH products (the paper's MATLAB-style evaluation).
"""

from __future__ import annotations

import numpy as np

from benchmarks._util import compile_time, row, timeit
from ojax import ArmDesign, workspace


def numpy_workspace(design: ArmDesign, n: int):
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
    feasible = np.all(H > 0, axis=1)  # ojax returns this mask too
    return q, pos, nrm, area, feasible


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


def loop_workspace(design: ArmDesign, n: int) -> list:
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


def _interleaved(f, g, repeats: int) -> tuple[float, float]:
    """Median times of ``f`` and ``g`` measured alternately (after one warm-up each)."""
    import statistics
    import time

    import jax

    jax.block_until_ready(f())
    g()
    tf, tg = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        jax.block_until_ready(f())
        tf.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        g()
        tg.append(time.perf_counter() - t0)
    return statistics.median(tf), statistics.median(tg)


def run(quick: bool = False, gpu: bool = False) -> list[dict]:
    """Rows: configurations/s of ``workspace`` vs NumPy and vs a Python DH loop; GPU sizes."""
    import time

    design = ArmDesign()  # float32 leaves
    repeats = 3 if quick else 9
    rows = []
    sizes = ([64, 128] if quick else [128, 256, 512]) if gpu else ([64] if quick else [128])
    for n in sizes:
        compiled, c_s = compile_time(workspace, design, n=n)
        N = n**3
        if gpu:
            t = timeit(lambda c=compiled: c(design), repeats=repeats)
            rows.append(
                row("workspace", f"{n}^3 float32", "configs/s", N / t, compile_s=c_s,
                    notes=f"{t * 1e3:.2f} ms; writes 41 B/config")
            )  # fmt: skip
            continue
        # ojax and NumPy alternate, repeat by repeat, so both see the same machine load
        t, t_np = _interleaved(lambda c=compiled: c(design), lambda n=n: numpy_workspace(design, n),
                               repeats)  # fmt: skip
        ws = compiled(design)
        err = float(np.max(np.abs(np.asarray(ws.position) - numpy_workspace(design, n)[1])))
        rows.append(
            row("workspace", f"{n}^3 float32", "configs/s", N / t, "NumPy vectorized Eq. 21",
                N / t_np, compile_s=c_s, notes=f"max |dp| vs NumPy {err:.1e} m")
        )  # fmt: skip
    if not gpu:
        m = 8 if quick else 12
        t0 = time.perf_counter()
        loop_workspace(design, m)
        t_loop = time.perf_counter() - t0
        compiled, c_s = compile_time(workspace, design, n=m)
        t = timeit(lambda: compiled(design), repeats=repeats)
        rows.append(
            row("workspace", f"{m}^3 float32", "configs/s", m**3 / t,
                "Python loop of 4x4 DH products", m**3 / t_loop, compile_s=c_s)
        )  # fmt: skip
    return rows
