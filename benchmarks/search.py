"""Benchmark of ``ojax.shortest_path`` and ``ojax.plan_gait`` against scipy / networkx peers.

CPU: a corner-to-corner search on a random 64^3 26-connected grid (cost = step length x
U[1, 2]) against scipy.sparse.csgraph.dijkstra from the same start (CSR construction
excluded), same optimum; networkx.astar_path on a 24^3 grid; vmap over 64 start/goal
pairs and over 64 cost arrays against one-at-a-time; plan_gait end to end (n = 32).
GPU: the same on a 100^3 grid (the scipy peer runs on the host CPU).
Times are medians of ``repeats`` runs after a warm-up; compile time is reported apart.
Public ``ojax`` API only. :func:`run` gives the rows of ``ojax bench``; standalone, from the
repository root, :func:`measure` writes its record after every section (atomically, so a
time-out keeps the sections already measured):

    python -m benchmarks.search --json bench_search_cpu.json          # CPU
    python -m benchmarks.search --json bench_search_gpu.json --gpu    # accelerator
    python -m benchmarks.search --json bench_search_quick.json --quick
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import jax
import jax.numpy as jnp
import numpy as np

import ojax
from benchmarks._util import row, timed


def random_grid(n, seed=0, batch=None, dtype=np.float32):
    offsets = ojax.grid_offsets(3, 26)
    lengths = np.linalg.norm(offsets, axis=1).reshape(-1, 1, 1, 1)
    rng = np.random.default_rng(seed)
    size = (len(offsets), n, n, n) if batch is None else (batch, len(offsets), n, n, n)
    return offsets, (lengths * rng.uniform(1.0, 2.0, size)).astype(dtype)


def octile(coords, goal):
    """Admissible here (cost >= step length): cheapest cover of the displacement."""
    a = jnp.sort(jnp.abs(coords - goal), axis=-1).astype(jnp.float32)
    r2, r3 = np.float32(np.sqrt(2.0)), np.float32(np.sqrt(3.0))
    return (a[..., 2] - a[..., 1]) + r2 * (a[..., 1] - a[..., 0]) + r3 * a[..., 0]


def csr(cost, offsets):
    import scipy.sparse as sp

    shape = cost.shape[1:]
    idx = np.arange(int(np.prod(shape))).reshape(shape)
    rows, cols, vals = [], [], []
    for k, o in enumerate(offsets):
        src = tuple(slice(max(0, -a), n - max(0, a)) for a, n in zip(o, shape, strict=True))
        dst = tuple(slice(max(0, a), n - max(0, -a)) for a, n in zip(o, shape, strict=True))
        rows.append(idx[src].ravel())
        cols.append(idx[dst].ravel())
        vals.append(cost[k][src].ravel().astype(np.float64))
    N = idx.size
    return sp.csr_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(N, N)
    )


def bench_single(n, repeats, out, astar: bool = True):
    """One corner-to-corner search against scipy's Dijkstra, the runs interleaved (scipy,
    ojax, ojax A*, scipy, ...) so that a slow phase of a shared machine hits both; medians
    of ``2 * repeats + 1`` rounds, the first (compiling) call timed apart."""
    from scipy.sparse.csgraph import dijkstra

    offsets, cost = random_grid(n)
    c = jnp.asarray(cost)
    s, g = jnp.zeros(3, jnp.int32), jnp.full(3, n - 1, jnp.int32)
    A = csr(cost, offsets)
    d = dijkstra(A, indices=0)
    ref = float(d[-1])
    res = {"grid": f"{n}^3", "connectivity": 26, "optimum": ref, "interleaved": True}
    runs = {"scipy_dijkstra": lambda: dijkstra(A, indices=0)}
    for name, h in (("ojax", None), ("ojax_astar_octile", octile))[: 2 if astar else 1]:
        runs[name] = lambda h=h: ojax.shortest_path(c, offsets, s, g, h)
        t0 = time.perf_counter()
        r = jax.block_until_ready(runs[name]())
        res[f"{name}_first_s"] = time.perf_counter() - t0
        res[f"{name}_steps"] = int(r.rounds)
        res[f"{name}_cost"] = float(r.cost)
        res[f"{name}_rel_err"] = abs(float(r.cost) - ref) / ref
    times = {name: [] for name in runs}
    for _ in range(2 * repeats + 1):
        for name, fn in runs.items():
            t0 = time.perf_counter()
            jax.block_until_ready(fn())
            times[name].append(time.perf_counter() - t0)
    res["scipy_dijkstra_s"] = t_sp = float(np.median(times["scipy_dijkstra"]))
    for name in runs:
        if name == "scipy_dijkstra":
            continue
        t = float(np.median(times[name]))
        res[f"{name}_s"] = t
        res[f"{name}_compile_s"] = res.pop(f"{name}_first_s") - t
        res[f"{name}_vs_scipy"] = t / t_sp  # < 1: faster than scipy
        # the ratio of each round (same phase of the machine), its median and spread
        per = np.asarray(times[name]) / np.asarray(times["scipy_dijkstra"])
        res[f"{name}_vs_scipy_rounds"] = [float(np.min(per)), float(np.median(per)),
                                          float(np.max(per))]  # fmt: skip
    out["single"] = res
    print(json.dumps(res, indent=1), flush=True)


def bench_networkx(n, repeats, out):
    import networkx as nx

    offsets, cost = random_grid(n, seed=1)
    G = nx.DiGraph()
    shape = (n, n, n)
    for k, o in enumerate(offsets):
        for u in np.ndindex(shape):
            v = tuple(int(a + b) for a, b in zip(u, o, strict=True))
            if all(0 <= vi < n for vi in v):
                G.add_edge(u, v, weight=float(cost[k][u]))
    goal = (n - 1,) * 3

    def h_nx(u, v):
        a = sorted(abs(x - y) for x, y in zip(u, v, strict=True))
        return (a[2] - a[1]) + np.sqrt(2) * (a[1] - a[0]) + np.sqrt(3) * a[0]

    t0 = time.perf_counter()
    p = nx.astar_path(G, (0, 0, 0), goal, heuristic=h_nx, weight="weight")
    t_nx = time.perf_counter() - t0  # one run: it takes seconds
    ref = nx.path_weight(G, p, "weight")
    c = jnp.asarray(cost)
    s, g = jnp.zeros(3, jnp.int32), jnp.full(3, n - 1, jnp.int32)
    t, first, r = timed(lambda: ojax.shortest_path(c, offsets, s, g, octile), repeats)
    res = {
        "grid": f"{n}^3",
        "networkx_astar_s": t_nx,
        "ojax_astar_s": t,
        "ojax_compile_s": first - t,
        "speedup_vs_networkx": t_nx / t,
        "rel_err": abs(float(r.cost) - ref) / ref,
    }
    out["networkx"] = res
    print(json.dumps(res, indent=1), flush=True)


def bench_batch(n, batch, repeats, out):
    offsets, cost = random_grid(n, seed=2)
    c = jnp.asarray(cost)
    # the batch of cost arrays is drawn on the device (64 x 26 x 100^3 would be 7 GB on host)
    lengths = jnp.asarray(np.linalg.norm(offsets, axis=1), jnp.float32).reshape(1, -1, 1, 1, 1)
    u = jax.random.uniform(jax.random.key(3), (batch, len(offsets), n, n, n), jnp.float32, 1, 2)
    cs = jax.block_until_ready(lengths * u)
    del u
    rng = np.random.default_rng(4)
    starts = jnp.asarray(rng.integers(0, n, (batch, 3)), jnp.int32)
    goals = jnp.asarray(rng.integers(0, n, (batch, 3)), jnp.int32)
    L = 4 * n  # paths here have at most ~2n nodes; keeps the batch's path buffers small

    def one(cc, s, g):
        return ojax.shortest_path(cc, offsets, s, g, max_len=L)

    pairs = jax.jit(jax.vmap(one, in_axes=(None, 0, 0)))
    costs_b = jax.jit(jax.vmap(one, in_axes=(0, None, None)))
    single = jax.jit(one)
    k = min(batch, 8)  # the one-at-a-time rate, from k different problems
    t_pairs, _, rp = timed(lambda: pairs(c, starts, goals), repeats)
    t_costs, _, rc = timed(lambda: costs_b(cs, starts[0], goals[0]), repeats)
    t_1p, _, _ = timed(lambda: [single(c, starts[i], goals[i]) for i in range(k)], repeats)
    t_1c, _, _ = timed(lambda: [single(cs[i], starts[0], goals[0]) for i in range(k)], repeats)
    assert bool(jnp.all(rp.found)) and bool(jnp.all(rc.found))
    for i in range(min(3, batch)):  # batched == one at a time
        assert float(rp.cost[i]) == float(single(c, starts[i], goals[i]).cost)
        assert float(rc.cost[i]) == float(single(cs[i], starts[0], goals[0]).cost)
    res = {
        "grid": f"{n}^3",
        "batch": batch,
        "pairs_batch_s": t_pairs,
        "pairs_one_at_a_time_s_each": t_1p / k,
        "pairs_throughput_ratio": (t_1p / k) * batch / t_pairs,
        "costs_batch_s": t_costs,
        "costs_one_at_a_time_s_each": t_1c / k,
        "costs_throughput_ratio": (t_1c / k) * batch / t_costs,
    }
    out["batch"] = res
    print(json.dumps(res, indent=1), flush=True)


def bench_gait(n, repeats, out):
    design = ojax.ArmDesign()
    t, first, plan = timed(lambda: ojax.plan_gait(design, n=n), repeats)
    res = {
        "n": n,
        "nodes": n**3,
        "plan_gait_s": t,
        "plan_gait_compile_s": first - t,
        "found": bool(plan.found),
        "thrust_strength_m3": float(plan.thrust.strength),
        "drag_strength_m3": float(plan.drag.strength),
    }
    out["plan_gait"] = res
    print(json.dumps(res, indent=1), flush=True)


def measure(gpu: bool = False, quick: bool = False, repeats: int = 5, on_section=None) -> dict:
    """Every section; ``on_section(out)`` is called after each (to save partial results).

    One failing section (e.g. out of memory) is recorded as ``{"error": ...}`` and does not
    lose the others.
    """
    n_single = 16 if quick else (100 if gpu else 64)
    n_batch = 8 if quick else (100 if gpu else 24)
    out = {
        "backend": jax.default_backend(),
        "device": str(jax.devices()[0].device_kind),
        "jax": jax.__version__,
        "python": platform.python_version(),
        "cpu_count": os.cpu_count(),
        "dtype": "float32",
        "repeats": repeats,
        # what engine="auto" picks for a 3-D 26-connected grid on this backend
        "engine": {"cpu": "block-sparse", "gpu": "tiled"}.get(jax.default_backend(), "dense"),
    }
    runs = [
        ("single", lambda: bench_single(n_single, repeats, out, astar=not quick)),
        ("networkx", lambda: bench_networkx(24, repeats, out)),
        ("batch", lambda: bench_batch(n_batch, 64, repeats, out)),
        ("plan_gait", lambda: bench_gait(8 if quick else 32, repeats, out)),
    ]
    if quick:  # a smoke run: two compilations (one search, one plan) instead of seven
        runs = [runs[0], runs[3]]
    for name, fn in runs:
        if gpu and name == "networkx":
            continue  # a host-only peer; its CPU number is in the CPU run
        try:
            fn()
        except Exception as e:  # noqa: BLE001
            out[name] = {"error": f"{type(e).__name__}: {str(e)[:500]}"}
            print(f"[{name}] failed: {out[name]['error']}")
        if on_section is not None:
            on_section(out)
    return out


def _round_note(r) -> str:
    """Spread of the per-round time ratios ojax / scipy (interleaved runs)."""
    if not r:
        return ""
    return f"; time ratio per round min/median/max {r[0]:.2f}/{r[1]:.2f}/{r[2]:.2f}"


def rows(out: dict) -> list[dict]:
    """Suite rows from a :func:`measure` record (also from a saved JSON of one)."""
    r = []
    s = out.get("single", {})
    # the default engine of the record's backend
    engine = out.get("engine") or ("tiled" if out.get("backend") == "gpu" else "block-sparse")
    if "ojax_s" in s:
        for name, label in (
            ("ojax", f"{engine} engine"),
            ("ojax_astar_octile", "A*, octile heuristic"),
        ):
            if f"{name}_s" not in s:
                continue
            r.append(
                row("search", f"{s['grid']} corner to corner, {label}", "s", s[f"{name}_s"],
                    "scipy Dijkstra (CSR built outside)", s["scipy_dijkstra_s"],
                    higher_is_better=False, compile_s=s[f"{name}_compile_s"],
                    notes=f"{s[f'{name}_steps']} steps; rel. err {s[f'{name}_rel_err']:.1e}"
                    + _round_note(s.get(f"{name}_vs_scipy_rounds")))
            )  # fmt: skip
    x = out.get("networkx", {})
    if "ojax_astar_s" in x:
        r.append(
            row("search", f"{x['grid']} A*", "s", x["ojax_astar_s"], "networkx.astar_path",
                x["networkx_astar_s"], higher_is_better=False, compile_s=x["ojax_compile_s"])
        )  # fmt: skip
    b = out.get("batch", {})
    if "pairs_batch_s" in b:
        for kind in ("pairs", "costs"):
            what = "start/goal pairs" if kind == "pairs" else "cost arrays"
            r.append(
                row("search", f"{b['grid']}, vmap over {b['batch']} {what}", "searches/s",
                    b["batch"] / b[f"{kind}_batch_s"], "one at a time (same compiled search)",
                    1 / b[f"{kind}_one_at_a_time_s_each"])
            )  # fmt: skip
    g = out.get("plan_gait", {})
    if "plan_gait_s" in g:
        r.append(
            row("plan_gait", f"default arm, n = {g['n']}", "s", g["plan_gait_s"],
                higher_is_better=False, compile_s=g["plan_gait_compile_s"],
                notes=f"thrust {g['thrust_strength_m3'] * 1e9:.0f} mm^3, drag "
                f"{g['drag_strength_m3'] * 1e9:.0f} mm^3")
        )  # fmt: skip
    return r


def run(quick: bool = False, gpu: bool = False) -> list[dict]:
    """The rows of ``ojax bench``."""
    return rows(measure(gpu, quick, 3 if quick else 5))


def main(argv=None) -> None:
    from ojax.sweep import save_json_atomic

    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--json", required=True, help="output JSON path")
    p.add_argument("--gpu", action="store_true", help="accelerator sizes (100^3)")
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--quick", action="store_true", help="tiny sizes (smoke test)")
    a = p.parse_args(argv)
    measure(a.gpu, a.quick, a.repeats, on_section=lambda out: save_json_atomic(a.json, out))
    print(f"wrote {a.json}")


if __name__ == "__main__":
    main()
