"""Diagnostic, not a benchmark (uses private functions): where a 100^3 search spends time.

    python -m ojax.benchmarks.search_diag 100 OUT.json [single | quick | tiled]   # on the GPU

Times (median ms, first call s) of: the jitted search with each engine (dense steps on
growing boxes; block-sparse with several chunk sizes) and path read-back, 64 vmapped
start/goal pairs, 64 vmapped cost arrays per engine against one of them, the public call
(with and without the octile heuristic) and the input check.
"""

import json
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np

import ojax  # noqa: E402
from ojax import search  # noqa: E402
from ojax.benchmarks import search as bs  # noqa: E402


def T(f, r=7):
    t0 = time.perf_counter()
    jax.block_until_ready(f())
    first = time.perf_counter() - t0
    ts = []
    for _ in range(r):
        t0 = time.perf_counter()
        jax.block_until_ready(f())
        ts.append(time.perf_counter() - t0)
    return round(float(np.median(ts)) * 1e3, 3), round(first, 2)


def _jit_search(offsets, max_len, h, engine, extract="doubling"):
    """The jitted private search (no input checks, no custom VJP) for one engine tuple."""
    return jax.jit(
        lambda c, s, g: search._shortest_path_jit(
            c, s, g, h, offsets=offsets, max_len=max_len, inner=8, extract=extract,
            engine=engine,
        )
    )  # fmt: skip


def main(argv) -> dict:
    """Run every timing; ``argv = [n, OUT.json]`` (both optional); returns the record."""
    from ojax.chunkstore import save_json_atomic

    n = int(argv[0]) if argv else 100

    def save(rec):  # after every section, so a time-out keeps what was measured
        if len(argv) > 1:
            save_json_atomic(argv[1], rec)

    out = {"device": str(jax.devices()[0].device_kind), "n": n}
    offs, cost = bs.random_grid(n)
    c = jnp.asarray(cost)
    s, g = jnp.zeros(3, jnp.int32), jnp.full(3, n - 1, jnp.int32)
    h0 = jnp.zeros((), jnp.float32)
    st = tuple(tuple(int(v) for v in o) for o in offs)
    nb = (-(-n // 8)) ** 3
    L = 4 * n
    engines = [("dense", ("dense",))]
    engines += [(f"blocks8_c{C}", ("blocks", 8, C, 1, 1)) for C in (64, 512, nb)]
    engines += [(f"blocks8_call_u{u}_l{m}", ("blocks", 8, nb, u, m)) for u, m in
                ((4, 1), (8, 1), (4, 2), (4, 4), (2, 8))]  # fmt: skip
    engines += [
        (f"blocks16_call_u4_l{m}", ("blocks", 16, (-(-n // 16)) ** 3, 4, m)) for m in (1, 4)
    ]
    quick = len(argv) > 2 and argv[2] == "quick"  # few variants, one read-back
    if quick:
        keep = ("dense", "blocks8_c512", "blocks8_call_u8_l1", "blocks8_call_u4_l4")
        engines = [e for e in engines if e[0] in keep]
    for name, eng in engines:
        for ext in ("doubling",) if quick else ("doubling", "loop"):
            f = _jit_search(st, L, h0, eng, ext)
            out[f"single_{name}_{ext}_ms"] = T(lambda f=f: f(c, s, g), r=5)
        r = f(c, s, g)
        out[f"single_{name}_steps"] = int(r.rounds)
        out[f"single_{name}_cost"] = float(r.cost)
        print(name, out[f"single_{name}_doubling_ms"], flush=True)
        save(out)
    if len(argv) > 2 and argv[2] == "single":  # the single searches only
        print(json.dumps(out, indent=1))
        save(out)
        return out
    rng = np.random.default_rng(4)
    S = jnp.asarray(rng.integers(0, n, (64, 3)), jnp.int32)
    G = jnp.asarray(rng.integers(0, n, (64, 3)), jnp.int32)
    pairs = jax.jit(jax.vmap(lambda s, g: ojax.shortest_path(c, offs, s, g, max_len=L)))
    out["pairs64_ms"] = T(lambda: pairs(S, G), r=3)
    print("pairs", out["pairs64_ms"], flush=True)
    save(out)
    lengths = jnp.asarray(np.linalg.norm(offs, axis=1), jnp.float32).reshape(1, -1, 1, 1, 1)
    u = jax.random.uniform(jax.random.key(3), (64, len(offs), n, n, n), jnp.float32, 1, 2)
    cs = jax.block_until_ready(lengths * u)
    del u
    for name, kw in (("blocks_c512", {"chunk": 512}), ("blocks_call", {"chunk": nb}),
                     ("dense", {"engine": "dense"})):  # fmt: skip
        f = jax.jit(
            jax.vmap(lambda cc, kw=kw: ojax.shortest_path(cc, offs, S[0], G[0], max_len=L, **kw))
        )
        one = jax.jit(lambda cc, kw=kw: ojax.shortest_path(cc, offs, S[0], G[0], max_len=L, **kw))
        out[f"costs64_{name}_ms"] = T(lambda f=f: f(cs), r=3)
        out[f"costs_one_{name}_ms"] = T(lambda one=one: one(cs[0]), r=3)
        print("costs", name, out[f"costs64_{name}_ms"], out[f"costs_one_{name}_ms"], flush=True)
        save(out)
    out["api_ms"] = T(lambda: ojax.shortest_path(c, offs, s, g))
    out["api_L4n_ms"] = T(lambda: ojax.shortest_path(c, offs, s, g, max_len=4 * n))
    out["api_octile_ms"] = T(lambda: ojax.shortest_path(c, offs, s, g, bs.octile))
    out["check_ms"] = T(lambda: search._any_negative_or_nan(c))
    print(json.dumps(out, indent=1))
    save(out)
    return out


def tiled(argv) -> dict:
    """The tiled engine (:mod:`ojax._tiled`): tile shapes and sweeps per round (with
    ``more``: rounds per loop iteration, warps); 64 pairs in one kernel against the dense
    trailing-axis batch (same costs?); the public call.
    ``argv = [n, OUT.json, "tiled", ["more"]]``."""
    from ojax.chunkstore import save_json_atomic

    n = int(argv[0])
    out = {"device": str(jax.devices()[0].device_kind), "n": n, "jax": jax.__version__}
    offs, cost = bs.random_grid(n)
    c = jnp.asarray(cost)
    s, g = jnp.zeros(3, jnp.int32), jnp.full(3, n - 1, jnp.int32)
    h0 = jnp.zeros((), jnp.float32)
    st = tuple(tuple(int(v) for v in o) for o in offs)
    L = 4 * n

    f = _jit_search(st, L, h0, ("dense",))
    out["dense_ms"] = T(lambda: f(c, s, g), r=5)
    ref = float(f(c, s, g).cost)
    print("dense", out["dense_ms"], flush=True)
    # (tile, sweeps per round, rounds per host sync, warps); H100, 12 Dec 2026: (8, 8, 16)
    # 4 sweeps 5.33 ms, 2 sweeps 7.30 ms; (4, 8, 32) 4 sweeps 3.44 ms (the default)
    variants = [((4, 8, 32), 4, 2, 4), ((8, 8, 16), 4, 2, 4)]
    if len(argv) > 3 and argv[3] == "more":
        variants += [((4, 8, 32), 8, 2, 4), ((4, 8, 32), 4, 4, 4), ((4, 8, 32), 4, 2, 8)]
        variants += [((8, 4, 32), 4, 2, 4), ((4, 4, 64), 4, 2, 4), ((2, 8, 32), 4, 2, 4)]
    for tile, m, u, w in variants:
        name = f"tiled_{'x'.join(map(str, tile))}_l{m}_u{u}_w{w}"
        try:
            f = _jit_search(st, L, h0, ("tiled", tile, m, u, w))
            out[name + "_ms"] = T(lambda f=f: f(c, s, g), r=5)
            r = f(c, s, g)
            out[name + "_rounds"] = int(r.rounds)
            out[name + "_exact"] = float(r.cost) == ref
        except Exception as e:  # noqa: BLE001 - record and go on
            out[name + "_error"] = f"{type(e).__name__}: {str(e)[-1500:]}"
        print(name, {k: v for k, v in out.items() if k.startswith(name)}, flush=True)
        save_json_atomic(argv[1], out)
    rng = np.random.default_rng(4)
    S = jnp.asarray(rng.integers(0, n, (64, 3)), jnp.int32)
    G = jnp.asarray(rng.integers(0, n, (64, 3)), jnp.int32)
    pairs = jax.jit(jax.vmap(lambda s, g: ojax.shortest_path(c, offs, s, g, max_len=L)))
    out["pairs64_default_ms"] = T(lambda: pairs(S, G), r=3)
    pd = jax.jit(
        jax.vmap(lambda s, g: ojax.shortest_path(c, offs, s, g, max_len=L, engine="dense"))
    )
    out["pairs64_dense_ms"] = T(lambda: pd(S, G), r=3)
    out["pairs64_exact"] = bool(jnp.all(pairs(S, G).cost == pd(S, G).cost))
    one = jax.jit(lambda s, g: ojax.shortest_path(c, offs, s, g, max_len=L))
    out["pairs_one_x8_ms"] = T(lambda: [one(S[i], G[i]) for i in range(8)], r=3)
    print("pairs", {k: v for k, v in out.items() if "pair" in k}, flush=True)
    save_json_atomic(argv[1], out)
    out["api_ms"] = T(lambda: ojax.shortest_path(c, offs, s, g))
    out["api_exact"] = float(ojax.shortest_path(c, offs, s, g).cost) == ref
    print(json.dumps(out, indent=1))
    save_json_atomic(argv[1], out)
    return out


if __name__ == "__main__":
    if len(sys.argv) > 3 and sys.argv[3] == "tiled":
        tiled(sys.argv[1:])
    else:
        main(sys.argv[1:])
