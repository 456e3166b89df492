"""Side flags and tile activity of the tiled engine (:mod:`ojax.search._tiled`): the 27
side flags of a tile from its changed cells (packed class counts), the next round's
activity from the flags (one bit mask per tile) and the list of active (tile, member)
items of a work-list round."""

from __future__ import annotations

import itertools
import math

import jax
import jax.numpy as jnp
import numpy as np
from jax import lax

__all__ = ["SIDES", "class_fields", "reduce_sides", "spread_masks", "work_list"]

SIDES = list(itertools.product((-1, 0, 1), repeat=3))  # displacement of each side flag


def _axis_classes(t: int):
    """Cell classes along a tile axis of t cells: (sizes, index of the class holding the
    first cell, index of the class holding the last): one class for t = 1, (first, last)
    for t = 2, (first, middle, last) otherwise."""
    if t == 1:
        return (1,), 0, 0
    if t == 2:
        return (1, 1), 0, 1
    return (1, t - 2, 1), 0, 2


def class_fields(ts):
    """Static layout of :func:`reduce_sides`: for each of the tile's cell classes
    (products of the axis classes, C order), its (int32 word, bit offset, bit width); the
    width holds the class's cell count, so a sum of one-hot counts never carries."""
    sizes = [_axis_classes(t)[0] for t in ts]
    fields, word, used = [], 0, 0
    for cls in itertools.product(*[range(len(s)) for s in sizes]):
        width = math.prod(s[c] for s, c in zip(sizes, cls, strict=True)).bit_length()
        if used + width > 31:  # keep the sign bit clear
            word, used = word + 1, 0
        fields.append((word, used, width))
        used += width
    return fields, word + 1


def reduce_sides(ch: jax.Array, ts) -> list:
    """27 int32 scalars (0 or 1), one per side of :data:`SIDES`: whether ``ch`` (TX, TY,
    TZ) is non-zero in the layer facing that side (the whole tile along axes where its
    displacement is 0). A few sum reductions: each changed cell adds 1 to its class's bit
    field of an int32 word (one word holds many classes); a side flag is then whether any
    class inside the layer facing it counted a cell (scalar bit operations)."""
    fields, words = class_fields(ts)
    axes = [_axis_classes(t) for t in ts]
    cls = jnp.zeros(ts, jnp.int32)
    for a, (t, (sizes, _, _)) in enumerate(zip(ts, axes, strict=True)):
        u = lax.broadcasted_iota(jnp.int32, ts, a)
        ca = u if t <= 2 else jnp.where(u == 0, 0, jnp.where(u == t - 1, 2, 1))
        cls = cls * len(sizes) + ca
    word_of = jnp.zeros(ts, jnp.int32)
    shift = jnp.zeros(ts, jnp.int32)
    for c, (w, off, _) in enumerate(fields):  # static table lookup by a select chain
        word_of = jnp.where(cls == c, w, word_of) if words > 1 else word_of
        shift = jnp.where(cls == c, off, shift)
    one = jnp.left_shift(jnp.ones(ts, jnp.int32), shift)
    changed = ch != 0
    sums = [jnp.sum(jnp.where(changed & (word_of == w), one, 0)) for w in range(words)]
    hit = [((sums[w] >> off) & ((1 << width) - 1)) != 0 for w, off, width in fields]
    shape_cls = [len(sizes) for sizes, _, _ in axes]
    out = []
    for delta in SIDES:
        allowed = [
            range(n) if d == 0 else [first if d < 0 else last]
            for d, n, (_, first, last) in zip(delta, shape_cls, axes, strict=True)
        ]
        flag = jnp.bool_(False)
        for cl in itertools.product(*allowed):
            flag = flag | hit[int(np.ravel_multi_index(cl, shape_cls))]
        out.append(flag.astype(jnp.int32))
    return out


def spread_masks(Fw: jax.Array, nt) -> jax.Array:
    """(B, nx + 2, ny + 2, nz + 2) bordered flag masks (bit s = side s) -> (B, nx, ny, nz)
    int32 activity of the next round: act[t] = OR over s of bit s of Fw[t - delta_s]."""
    act = jnp.zeros((Fw.shape[0],) + tuple(nt), jnp.int32)
    for s, (dx, dy, dz) in enumerate(SIDES):
        w = Fw[:, 1 - dx : 1 - dx + nt[0], 1 - dy : 1 - dy + nt[1], 1 - dz : 1 - dz + nt[2]]
        act = act | ((w >> s) & 1)
    return act


def work_list(act: jax.Array):
    """(B, nx, ny, nz) activity -> (count (1,) int32, (B * T,) int32 items q = tile * B
    + member of the active ones, tile-major, in the first ``count`` entries)."""
    flat = jnp.moveaxis(act, 0, -1).reshape(-1) != 0
    pos = jnp.cumsum(flat.astype(jnp.int32)) - 1
    W = flat.shape[0]
    work = (
        jnp.zeros(W, jnp.int32)
        .at[jnp.where(flat, pos, W)]
        .set(jnp.arange(W, dtype=jnp.int32), mode="drop")
    )
    return (pos[-1] + 1).reshape(1), work
