"""Array helpers on grids shared by the engines: shifted copies, static windows of padded
arrays, the first argmin over candidate arrays and invalid (NaN or negative) costs as
missing edges."""

from __future__ import annotations

import jax
import jax.numpy as jnp
from jax import lax

__all__ = ["first_argmin", "no_nan", "shift", "windows"]


def shift(a: jax.Array, r: tuple[int, ...], fill) -> jax.Array:
    """out[y] = a[y - r] (``fill`` where y - r leaves the array); static r."""
    if not any(r):
        return a
    pads = [(max(ri, 0), max(-ri, 0)) for ri in r]
    p = jnp.pad(a, pads, constant_values=fill)
    idx = tuple(slice(max(-ri, 0), max(-ri, 0) + n) for ri, n in zip(r, a.shape, strict=True))
    return p[idx]


def windows(offsets, pad, shape):
    """Static windows w_k of the padded labels with dp[w_k][v] = d[v - o_k]."""
    return [
        tuple(slice(p - oi, p - oi + n) for p, oi, n in zip(pad, o, shape, strict=True))
        for o in offsets
    ]


def first_argmin(cands, shape, dtype, K: int) -> jax.Array:
    """Index of the smallest of the K candidate arrays ``cands`` (an iterable, so that
    each is formed only when used), first one on ties; -1 where all are inf.
    int8 (int32 for K >= 127) of ``shape``."""
    best = jnp.full(shape, jnp.inf, dtype)
    arg = jnp.full(shape, -1, jnp.int8 if K < 127 else jnp.int32)
    for k, cand in enumerate(cands):  # lax.select: no broadcasting wrapper per move
        better = cand < best
        best = lax.select(better, cand, best)
        arg = lax.select(better, jnp.full(shape, k, arg.dtype), arg)
    return arg


def no_nan(x: jax.Array) -> jax.Array:
    """Costs outside the valid range [0, inf] (NaN or negative: no edge) as +inf."""
    return jnp.where(x >= 0, x, jnp.asarray(jnp.inf, x.dtype))
