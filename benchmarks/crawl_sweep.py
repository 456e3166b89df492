"""Benchmark: the 1e6-design crawl sweep (jit + vmap, chunked, sharded) against the
obvious baseline, a per-design Python loop (NumPy + scipy.optimize.brentq for beta) of
the same model, timed on a subset and extrapolated per design.

The baseline re-implements ``crawl_objectives`` in NumPy (so it doubles as a float64
reference: :func:`measure` checks that both agree). ``python -m benchmarks.bench_crawl_sweep``
runs :func:`measure` standalone; :func:`run` gives the rows of ``ojax bench``.
"""

from __future__ import annotations

import os
import platform
import statistics
import time

import numpy as np
import scipy
import scipy.optimize

import ojax

# ------------------------------------------------------------------ NumPy/scipy baseline
G = 9.8


def _leg(alpha, h, H, b, r):
    m = h * np.cos(alpha) - (b - r) * np.sin(alpha) + (H + r) * np.cos(alpha)
    n = h * np.sin(alpha) + (b - r) * np.cos(alpha) + (H + r) * np.sin(alpha)
    return np.hypot(m, n), np.arctan2(n, m), m


def _g(beta, theta, d):
    _, _, mf = _leg(theta - beta, d["h_f"], d["H_f"], d["b_f"], d["r_f"])
    _, _, mr = _leg(theta + beta, d["h_r"], d["H_r"], d["b_r"], d["r_r"])
    a = d["L"] * (np.sin(theta) / theta if theta != 0 else 1.0)
    return a * np.sin(beta) - (mf - mr)


def numpy_objectives(d: dict, theta0=0.1, theta1=0.5, n_half=8, period=1.0, tau=0.02):
    """crawl_objectives of one design in NumPy/scipy (brentq for beta); (stride, sway, ok)."""
    k = np.arange(2 * n_half)
    th = theta0 + (theta1 - theta0) * 0.5 * (1 - np.cos(np.pi * k / n_half))
    half = np.pi / 2 - np.abs(th) - 1e-4
    beta = np.empty_like(th)
    ok = True
    for i, t in enumerate(th[: n_half + 1]):  # symmetric profile: solve once per state
        ga, gb = _g(-half[i], t, d), _g(half[i], t, d)
        if ga * gb > 0:
            return 0.0, 0.0, False
        beta[i] = scipy.optimize.brentq(_g, -half[i], half[i], args=(t, d), xtol=1e-12)
    beta[n_half + 1 :] = beta[1:n_half][::-1]
    lf, af, _ = _leg(th - beta, d["h_f"], d["H_f"], d["b_f"], d["r_f"])
    lr, ar, _ = _leg(th + beta, d["h_r"], d["H_r"], d["b_r"], d["r_r"])
    a = d["L"] * np.sin(th) / th
    Xf = lf * np.sin(af) + d["r_f"] * af - a / 2 * np.cos(beta)
    # the rear leg mirrors the front one (Eqs. 15-16 with the erratum of MODEL.md)
    Xr = -(lr * np.sin(ar) + d["r_r"] * ar) + a / 2 * np.cos(beta)
    Y = 0.5 * (lf * np.cos(af) + lr * np.cos(ar))
    phase = np.where(np.roll(th, -1) >= th, 0, 1)
    dXf, dXr = np.roll(Xf, -1) - Xf, np.roll(Xr, -1) - Xr
    anc = np.where(phase == 0, dXf, dXr)
    oth = np.where(phase == 0, dXr, dXf)
    dT = period / (2 * n_half)
    m = d["mass"]

    def dd(x, shift):
        return (np.r_[x[1:], x[0] + shift] - 2 * x + np.r_[x[-1] - shift, x[:-1]]) / dT**2

    def traj(dX):
        x = np.r_[0.0, np.cumsum(dX)[:-1]]
        return x, dX.sum(), dd(x, dX.sum())

    def forces(xdd, ydd):
        fa = phase == 0
        mu_s = np.where(fa, d["mu_toe_r"], d["mu_toe_f"])
        mu_a = np.where(fa, d["mu_sole_f"], d["mu_sole_r"])
        s = np.where(fa, 1.0, -1.0)
        Ff = m / 2 * (ydd + G + s * xdd / mu_s)
        Fr = m / 2 * (ydd + G - s * xdd / mu_s)
        Fs, Fa = np.where(fa, Fr, Ff), np.where(fa, Ff, Fr)
        return Ff, Fr, mu_a * Fa - np.abs(m * xdd + mu_s * Fs)

    ydd = dd(Y, 0.0)
    _, _, xdd0 = traj(anc)
    _, _, margin = forces(xdd0, ydd)
    hold = 1 / (1 + np.exp(-margin / (tau * m * G)))
    _, stride, xdd = traj(hold * anc + (1 - hold) * oth)
    Ff, Fr, _ = forces(xdd, ydd)
    sag = d["L"] * (1 - np.cos(th)) / (2 * th)
    height = np.max(np.maximum(lf * np.cos(af), lr * np.cos(ar)) + np.abs(sag))
    length = np.max(a * np.cos(beta) + np.abs(lf * np.sin(af)) + np.abs(lr * np.sin(ar)))
    ok = (
        np.all(Ff > 0)
        and np.all(Fr > 0)
        and np.all(lf * np.cos(af) > 0)
        and np.all(lr * np.cos(ar) > 0)
        and height <= 0.085
        and length <= 0.110
        and np.all(np.abs(np.roll(beta, -1) - beta) <= 0.25)
    )
    return (stride, Y.max() - Y.min(), True) if ok else (0.0, 0.0, False)


def measure(n_designs=1_000_000, chunk_arg=None, repeats=3, baseline_n=300) -> dict:
    """ojax's sweep (Newton and closed-form beta) against the NumPy + brentq loop, same run."""
    import jax

    backend = jax.default_backend()
    chunk = chunk_arg or (1 << 20 if backend == "gpu" else 65536)

    t = time.perf_counter()
    designs = ojax.uniform_batch(ojax.SWEEP_LO, ojax.SWEEP_HI, n_designs, seed=0)
    sample_s = time.perf_counter() - t

    def fn(d):
        return ojax.crawl_objectives(d)

    # JAX sweep and the baseline (first baseline_n designs) alternate, repeat by repeat,
    # so both see the same (shared-machine) load; medians of the repeats.
    n_b = min(baseline_n, n_designs)
    rows = [
        {
            f: float(np.asarray(getattr(designs, f))[i])
            for f in ojax.CrawlDesign.__dataclass_fields__
        }
        for i in range(n_b)
    ]
    runs, base_runs, compile_s, ref = [], [], None, None
    for _ in range(repeats):
        r = ojax.run_sweep(fn, designs, chunk=chunk, progress=False)
        compile_s = r.compile_s if compile_s is None else compile_s
        runs.append(r.run_s)
        t = time.perf_counter()
        ref = [numpy_objectives(row) for row in rows]
        base_runs.append(time.perf_counter() - t)
    jax_s = statistics.median(runs)
    out = r.outputs
    # the same sweep with the closed-form beta (MODEL.md), same load conditions
    closed_runs = []
    for _ in range(repeats):
        rc = ojax.run_sweep(
            lambda d: ojax.crawl_objectives(d, solver="closed"), designs, chunk=chunk,
            progress=False,
        )  # fmt: skip
        closed_runs.append(rc.run_s)
    closed_same = bool(np.array_equal(rc.outputs.feasible, out.feasible))
    base_per_design = statistics.median(base_runs) / n_b
    base_total = base_per_design * n_designs

    ref_stride = np.array([x[0] for x in ref])
    ref_ok = np.array([x[2] for x in ref])
    agree_feasible = float(np.mean(ref_ok == np.asarray(out.feasible[:n_b])))
    both = ref_ok & np.asarray(out.feasible[:n_b])
    max_abs = float(np.max(np.abs(ref_stride[both] - out.stride[:n_b][both]), initial=0.0))

    res = {
        "n_designs": n_designs,
        "chunk": r.chunk,
        "n_devices": r.n_devices,
        "backend": backend,
        "device": str(jax.devices()[0].device_kind),
        "jax": jax.__version__,
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "python": platform.python_version(),
        "cpu_count": os.cpu_count(),
        "compile_s": compile_s,
        "sweep_s_median": jax_s,
        "sweep_s_runs": runs,
        "design_sampling_s": sample_s,
        "designs_per_s": n_designs / jax_s,
        "n_feasible": int(np.sum(out.feasible)),
        "closed_form_sweep_s_median": statistics.median(closed_runs),
        "closed_form_sweep_s_runs": closed_runs,
        "closed_form_compile_s": rc.compile_s,
        "closed_form_same_feasible": closed_same,
        "closed_form_max_abs_stride_diff_m": float(np.max(np.abs(rc.outputs.stride - out.stride))),
        "baseline_n": n_b,
        "baseline_runs_s": base_runs,
        "baseline_per_design_s": base_per_design,
        "baseline_extrapolated_s": base_total,
        "speedup": base_total / jax_s,
        "baseline_feasible_agreement": agree_feasible,
        "baseline_max_abs_stride_diff_m": max_abs,
    }
    return res


def run(quick: bool = False, gpu: bool = False) -> list[dict]:
    """Rows for ``ojax bench``: sweep throughput vs the per-design loop (extrapolated)."""
    n = 20_000 if quick else 1_000_000
    return rows(measure(n, None, 2 if quick else 3, 50 if quick else 300))


def rows(m: dict) -> list[dict]:
    """Suite rows from a :func:`measure` record (also from a saved JSON of one)."""
    from benchmarks._util import row

    n = m["n_designs"]
    per = m["baseline_per_design_s"]
    note = (f"{m['n_feasible']} feasible; loop timed on {m['baseline_n']} designs (host CPU); "
            f"max |stride diff| {m['baseline_max_abs_stride_diff_m']:.1e} m")  # fmt: skip
    out = [
        row("crawl_sweep", f"{n} designs (Newton beta)", "designs/s", m["designs_per_s"],
            "NumPy + brentq loop", 1 / per, compile_s=m["compile_s"], notes=note),
    ]  # fmt: skip
    if "closed_form_sweep_s_median" in m:
        out.append(
            row("crawl_sweep", f"{n} designs (closed-form beta)", "designs/s",
                n / m["closed_form_sweep_s_median"], "NumPy + brentq loop", 1 / per,
                compile_s=m["closed_form_compile_s"])
        )  # fmt: skip
    return out
