"""Diagnostic, not a benchmark (uses private functions): where a 100^3 search spends time.

    python -m ojax.benchmarks.search_diag 100 OUT.json   # on the GPU

Times (median ms, first call s) of: the relaxation with growing boxes and on the full
grid, 64 full-grid steps with one convergence check (the per-step cost), the jitted
search with each path read-back and max_len, 64 vmapped pairs with each read-back, the
public call (with and without the octile heuristic) and the input check.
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


def main(argv) -> dict:
    """Run every timing; ``argv = [n, OUT.json]`` (both optional); returns the record."""
    from ojax.chunkstore import save_json_atomic

    n = int(argv[0]) if argv else 100
    out = {"device": str(jax.devices()[0].device_kind), "n": n}
    offs, cost = bs.random_grid(n)
    c = jnp.asarray(cost)
    s, g = jnp.zeros(3, jnp.int32), jnp.full(3, n - 1, jnp.int32)
    st = tuple(tuple(int(v) for v in o) for o in offs)
    h0 = jnp.zeros((), jnp.float32)
    d0 = jnp.full((n, n, n), jnp.inf, jnp.float32).at[0, 0, 0].set(0)
    cin = jax.block_until_ready(jax.jit(lambda c: search._incoming(c, st))(c))
    fp = jax.jit(lambda cin, d0, g: search._relax(cin, h0, d0, g, st, 8, False))
    gf = jnp.int32(n**3 - 1)
    out["relax_boxes_ms"] = T(lambda: fp(cin, d0, gf))
    out["relax_boxes_steps"] = int(fp(cin, d0, gf)[1])
    # full-grid step cost: the batched relaxation (no boxes) with B = 1, 64 steps, 1 check
    fp64 = jax.jit(lambda cin, d0, g: search._relax(cin, h0, d0[..., None], g[None], st, 64, True))
    out["relax_full_64steps_1check_ms"] = T(lambda: fp64(cin, d0, jnp.int32(0)))
    fpf = jax.jit(lambda cin, d0, g: search._relax(cin, h0, d0[..., None], g[None], st, 8, True))
    out["relax_full_ms"] = T(lambda: fpf(cin, d0, gf))
    for ext in ("doubling", "loop"):
        for L in (4 * n, n**3):
            f = jax.jit(
                lambda c, s, g, L=L, ext=ext: search._shortest_path_jit(
                    c, s, g, h0, offsets=st, max_len=L, inner=8, extract=ext
                )
            )
            out[f"jit_{ext}_L{L}_ms"] = T(lambda f=f: f(c, s, g), r=5)
    rng = np.random.default_rng(4)
    S = jnp.asarray(rng.integers(0, n, (64, 3)), jnp.int32)
    G = jnp.asarray(rng.integers(0, n, (64, 3)), jnp.int32)
    for ext in ("doubling", "loop"):
        f = jax.jit(
            jax.vmap(
                lambda s, g, ext=ext: search._shortest_path_jit(
                    c, s, g, h0, offsets=st, max_len=4 * n, inner=8, extract=ext
                )
            )
        )
        out[f"pairs64_{ext}_ms"] = T(lambda f=f: f(S, G), r=3)
    out["api_ms"] = T(lambda: ojax.shortest_path(c, offs, s, g))
    out["api_L4n_ms"] = T(lambda: ojax.shortest_path(c, offs, s, g, max_len=4 * n))
    out["api_octile_ms"] = T(lambda: ojax.shortest_path(c, offs, s, g, bs.octile))
    out["check_ms"] = T(lambda: search._any_negative_or_nan(c))
    print(json.dumps(out, indent=1))
    if len(argv) > 1:
        save_json_atomic(argv[1], out)
    return out


if __name__ == "__main__":
    main(sys.argv[1:])
