"""Diagnostic, not a benchmark (uses private functions): where a 100^3 search spends time.

    python -m ojax.benchmarks.search_diag 100 OUT.json [single | quick | tiled]   # on the GPU

Times (median ms, first call s) of: the jitted search with each engine (dense steps on
growing boxes; block-sparse with several chunk sizes) and path read-back, 64 vmapped
start/goal pairs, 64 vmapped cost arrays per engine against one of them, the public call
(with and without the octile heuristic) and the input check.
"""

import cProfile
import functools
import io
import json
import pstats
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np
from jax import lax

import ojax  # noqa: E402
from ojax import _tiled, search  # noqa: E402
from ojax._inputs import _check_flags  # noqa: E402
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


# XLA compiler options tried on the whole search: the while loops as CUDA graphs with
# conditional nodes (no host synchronisation per loop iteration, one graph launch)
COMPILER_OPTIONS = {
    "cb": {"xla_gpu_enable_command_buffer": "FUSION,CUSTOM_CALL,WHILE,CONDITIONAL"},
    "cbm": {
        "xla_gpu_enable_command_buffer": "FUSION,CUSTOM_CALL,WHILE,CONDITIONAL",
        "xla_gpu_graph_min_graph_size": "1",
    },
}


def _jit_search(offsets, max_len, h, engine, extract="doubling", copts=None):
    """The jitted private search (no input checks, no custom VJP) for one engine tuple,
    with optional XLA ``compiler_options``."""
    return jax.jit(
        lambda c, s, g: search._shortest_path_jit(
            c, s, g, h, offsets=offsets, max_len=max_len, inner=8, extract=extract,
            engine=engine,
        ),
        compiler_options=copts,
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
    out["check_ms"] = T(lambda: _check_flags(("cost",), (c,)))
    print(json.dumps(out, indent=1))
    save(out)
    return out


# name -> the options of ojax._tiled.tiled_options after "tiled": (tile, local sweeps,
# rounds per loop iteration, warps, reload costs per sweep, one program per tile and
# member, fused activity[, volatile label loads, packed side flags]); the most
# informative first
TILED_VARIANTS = {
    "base": ((4, 8, 32), 4, 2, 4, False, False, False),
    "w8": ((4, 8, 32), 4, 2, 8, False, False, False),
    "reload": ((4, 8, 32), 4, 2, 4, True, False, False),
    "fused_u4": ((4, 8, 32), 4, 4, 4, False, False, True),
    "fused_u4_reload_w8": ((4, 8, 32), 4, 4, 8, True, False, True),
    "reload_w8": ((4, 8, 32), 4, 2, 8, True, False, False),
    "fused_u4_reload": ((4, 8, 32), 4, 4, 4, True, False, True),
    "fused_u4_w8": ((4, 8, 32), 4, 4, 8, False, False, True),
    "fused_u4_l8_reload_w8": ((4, 8, 32), 8, 4, 8, True, False, True),
    "fused_u4_2x8x32": ((2, 8, 32), 4, 4, 4, False, False, True),
    "fused_u8_reload_w8": ((4, 8, 32), 4, 8, 8, True, False, True),
    "fused_u4_8x8x16_reload_w8": ((8, 8, 16), 4, 4, 8, True, False, True),
    "fused_u4_4x8x64_reload_w8": ((4, 8, 64), 4, 4, 8, True, False, True),
    "fused_u4_l2_reload_w8": ((4, 8, 32), 2, 4, 8, True, False, True),
    # H100, 12 Dec 2026 (third tiled session): fused (2, 8, 32) 2.98 ms (51 rounds) against
    # 4.06 ms for "base" in the same run; reloading costs and 8 warps lost everywhere
    "fused_u4_2x4x32": ((2, 4, 32), 4, 4, 4, False, False, True),
    "fused_u4_1x8x32": ((1, 8, 32), 4, 4, 4, False, False, True),
    "fused_u4_2x8x32_w2": ((2, 8, 32), 4, 4, 2, False, False, True),
    "fused_u4_2x8x32_l6": ((2, 8, 32), 6, 4, 4, False, False, True),
    "fused_u4_4x4x32": ((4, 4, 32), 4, 4, 4, False, False, True),
    "fused_u4_2x8x16": ((2, 8, 16), 4, 4, 4, False, False, True),
    "fused_u4_2x8x64_w8": ((2, 8, 64), 4, 4, 8, False, False, True),
    "fused_u4_2x8x32_l3": ((2, 8, 32), 3, 4, 4, False, False, True),
    "fused_u4_2x8x32_cg": ((2, 8, 32), 4, 4, 4, False, False, True, True),
    "fused_u4_4x8x32_cg": ((4, 8, 32), 4, 4, 4, False, False, True, True),
    "fused_u4_2x8x32_l6_cg": ((2, 8, 32), 6, 4, 4, False, False, True, True),
    # H200, same day: fused (2, 8, 32) 2.45 ms, the best; (2, 4, 32) 2.49, (4, 4, 32) 2.91,
    # (1, 8, 32) 3.36 (101 rounds), 3 sweeps 2.80; volatile label loads lost (3.16)
    "nf_2x8x32": ((2, 8, 32), 4, 2, 4, False, False, False),
    "fused_u4_2x8x32_packed": ((2, 8, 32), 4, 4, 4, False, False, True, False, True),
    "fused_u4_2x8x16_packed": ((2, 8, 16), 4, 4, 4, False, False, True, False, True),
    "fused_u4_4x8x32_packed": ((4, 8, 32), 4, 4, 4, False, False, True, False, True),
    "fused_u4_2x4x32_packed": ((2, 4, 32), 4, 4, 4, False, False, True, False, True),
    # H100 run 4: packed flags 2.57 ms against 2.78 ms with max reductions (the default)
    "fused_u8_2x8x32_packed": ((2, 8, 32), 4, 8, 4, False, False, True, False, True),
    "fused_u16_2x8x32_packed": ((2, 8, 32), 4, 16, 4, False, False, True, False, True),
    "fused_u4_2x8x32_packed_w8": ((2, 8, 32), 4, 4, 8, False, False, True, False, True),
    "fused_u4_2x8x32_packed_l5": ((2, 8, 32), 5, 4, 4, False, False, True, False, True),
    # batches on a list of active (tile, member) items, on P programs (the single search
    # fused as above)
    "default": ((2, 8, 32), 4, 4, 4, False, False, True, False, True, False),
    "wl1024": ((2, 8, 32), 4, 4, 4, False, False, True, False, True, False, True, 1024),
    "wl512": ((2, 8, 32), 4, 4, 4, False, False, True, False, True, False, True, 512),
    "wl2048": ((2, 8, 32), 4, 4, 4, False, False, True, False, True, False, True, 2048),
    "wl4096": ((2, 8, 32), 4, 4, 4, False, False, True, False, True, False, True, 4096),
    "nowl": ((2, 8, 32), 4, 4, 4, False, False, True, False, True, False, False),
    # the public call's engine on a GPU (tile and local sweeps are shortest_path's defaults)
    "public": ((2, 8, 32), 4) + search._TILED_DEFAULTS,
    "public_u8": ((2, 8, 32), 4, 8) + search._TILED_DEFAULTS[1:],  # rounds per host sync
    "public_u12": ((2, 8, 32), 4, 12) + search._TILED_DEFAULTS[1:],  # = public (the default)
    "public_u16": ((2, 8, 32), 4, 16) + search._TILED_DEFAULTS[1:],
    "masked": ((2, 8, 32), 4, 4, 4, False, False, True, False, True, False, None, 1024, True),
    "masked_u8": ((2, 8, 32), 4, 8, 4, False, False, True, False, True, False, None, 1024, True),
    "masked_wl": ((2, 8, 32), 4, 4, 4, False, False, True, False, True, False, True, 1024, True),
    "masked_u8_wl": ((2, 8, 32), 4, 8, 4, False, False, True, False, True, False, True, 1024, True),
    "wl1024_4x8x32": ((4, 8, 32), 4, 4, 4, False, False, True, False, True, False, True, 1024),
    # batch layouts with smaller tiles (more items, less idle work per item)
    "m_2x4x32": ((2, 4, 32), 4, 4, 4, False, False, True, False, True, False, None, 1024, True),
    "m_1x8x32": ((1, 8, 32), 4, 4, 4, False, False, True, False, True, False, None, 1024, True),
    "m_2x8x16": ((2, 8, 16), 4, 4, 4, False, False, True, False, True, False, None, 1024, True),
    "m_wl_2x4x32": ((2, 4, 32), 4, 4, 4, False, False, True, False, True, False, True, 2048, True),
    "m_l2": ((2, 8, 32), 2, 4, 4, False, False, True, False, True, False, None, 1024, True),
}


def _engine(v):
    return ("tiled",) + tuple(v)


def _count_kernels(text: str, top: int = 12) -> dict:
    """Of an optimized HLO module, the instructions that launch work (fusions, custom calls
    such as the Pallas kernels, copies, scatters, gathers, reductions, dynamic-update
    slices) and the control flow (whiles, conditionals), counted per computation that runs
    them: the entry and the loop bodies, conditions and branches (fused computations'
    insides launch nothing of their own). The ``top`` computations with the most, as
    ``{name: "fusion=3 while=1 ..."}``: what a search launches outside and inside its loops."""
    ops = ("fusion", "custom-call", "copy", "while", "conditional", "scatter", "reduce",
           "dynamic-update-slice", "gather")  # fmt: skip
    counts, comp = {}, None
    for line in text.splitlines():
        if line and not line.startswith(" ") and "{" in line:  # a computation's header
            head = line.split(" ", 2)
            comp = head[1] if head[0] == "ENTRY" else head[0]
            if comp.startswith(("%fused", "%wrapped", "fused", "wrapped")):
                comp = None  # inside one kernel
            continue
        if comp is None or "=" not in line:
            continue
        rhs = line.split("=", 1)[1]
        for op in ops:
            if f" {op}(" in rhs:
                counts.setdefault(comp, {}).setdefault(op, 0)
                counts[comp][op] += 1
    ranked = sorted(counts.items(), key=lambda kv: -sum(kv[1].values()))[:top]
    return {k: " ".join(f"{op}={n}" for op, n in v.items()) for k, v in ranked}


def _trace(fn, calls: int = 3) -> dict:
    """The profiler's view of ``fn`` (warm): the device kernels of the last of ``calls``
    calls as ``[start us after the call began, duration us, name]`` rows, the busy and
    total time of that call, and the host events of that call with the most total time
    (where the host waits: the loops' predicate copies)."""
    import collections
    import glob
    import gzip
    import tempfile

    jax.block_until_ready(fn())
    log = tempfile.mkdtemp()
    with jax.profiler.trace(log, create_perfetto_trace=True):
        for i in range(calls):
            with jax.profiler.TraceAnnotation(f"ojax_call{i}"):
                jax.block_until_ready(fn())
    path = glob.glob(log + "/**/perfetto_trace.json.gz", recursive=True)[0]
    with gzip.open(path) as fh:
        events = json.load(fh)
    events = events["traceEvents"] if isinstance(events, dict) else events
    procs = {
        e["pid"]: e["args"]["name"]
        for e in events
        if e.get("ph") == "M" and e.get("name") == "process_name"
    }
    spans = [e for e in events if e.get("ph") == "X"]
    mark = [e for e in spans if e["name"] == f"ojax_call{calls - 1}"][0]
    t0, t1 = mark["ts"], mark["ts"] + mark["dur"]
    inside = [e for e in spans if t0 <= e["ts"] <= t1 and e is not mark]
    device = sorted(
        (e for e in inside if "host" not in procs.get(e["pid"], "host").lower()),
        key=lambda e: e["ts"],
    )
    host = collections.Counter()
    for e in inside:
        if "host" in procs.get(e["pid"], "host").lower():
            host[e["name"][:60]] += e["dur"]
    return {
        "call_us": round(mark["dur"], 1),
        "device_busy_us": round(sum(e["dur"] for e in device), 1),
        "processes": sorted(set(procs.values())),
        "device": [[round(e["ts"] - t0, 1), round(e["dur"], 1), e["name"][:50]] for e in device][
            :600
        ],
        "host_top": [[k, round(v, 1)] for k, v in host.most_common(25)],
    }


def _full_variant(v) -> tuple:
    """Variant ``v`` with every engine option, padded with the options' defaults; a short
    variant (no batch_fused entry) batches as it runs alone: batch_fused = its fused."""
    at = _tiled._OPTIONS.index
    full = list(v) + list(_tiled._OPTION_DEFAULTS[len(v) :])
    if len(v) <= at("batch_fused"):
        full[at("batch_fused")] = bool(v[at("fused")])
    return tuple(full)


def _set_option(v, name, value) -> tuple:
    """:func:`_full_variant` of ``v`` with engine option ``name`` set to ``value``. Another
    option is another engine tuple, so another trace (no cached trace is reused)."""
    full = list(_full_variant(v))
    full[_tiled._OPTIONS.index(name)] = value
    return tuple(full)


def tiled(argv) -> dict:
    """The tiled engine (:mod:`ojax._tiled`): the kernel variants of
    :data:`TILED_VARIANTS` on one 100^3 search; where the public call's time goes
    (labels only, path read-back of 400 and 10^6 rows, input checks); 64 pairs and 64 cost
    arrays per kernel layout against 8 one-at-a-time searches of the same layout.
    ``argv = [n, OUT.json, "tiled", seconds, variant names...]``: stops starting sections
    after ``seconds``; the batches and read-back use the named variants (default base).
    Flags among the names: ``noreadback``, ``nobatch`` (skip those sections), ``profile``
    (the first named variant's relaxation timed against a cap on its rounds: the cost of
    each group of rounds), ``hlo`` (write each single search's optimized module and count
    its kernels), ``trace`` (each single search's device timeline, :func:`_trace`),
    ``variants=a,b`` (the single-search variants to time)."""
    from ojax.chunkstore import save_json_atomic

    t_end = time.time() + (float(argv[3]) if len(argv) > 3 else 400)
    flags = ("noreadback", "profile", "nobatch", "flags27", "batchwalks", "hlo", "trace")
    opt_names = [a.split("=", 1)[1].split(",") for a in argv[4:] if a.startswith("copts=")]
    opt_names = opt_names[0] if opt_names else []  # each variant also with these options
    batch_unrolls = [a.split("=", 1)[1].split(",") for a in argv[4:] if a.startswith("bu=")]
    batch_unrolls = [int(u) for u in batch_unrolls[0]] if batch_unrolls else []
    walks = [a.split("=", 1)[1].split(",") for a in argv[4:] if a.startswith("walks=")]
    walks = walks[0] if walks else ["doubling"]  # path read-backs (suffix but doubling)
    picks = [a for a in argv[4:] if "=" not in a and a not in flags]
    picks = picks or ["base"]
    no_readback = "noreadback" in argv[4:]
    chosen = [a.split("=", 1)[1].split(",") for a in argv[4:] if a.startswith("variants=")]
    variants = {k: TILED_VARIANTS[k] for k in chosen[0]} if chosen else TILED_VARIANTS
    n = int(argv[0])
    out = {"device": str(jax.devices()[0].device_kind), "n": n, "jax": jax.__version__}
    offs, cost = bs.random_grid(n)
    c = jnp.asarray(cost)
    s, g = jnp.zeros(3, jnp.int32), jnp.full(3, n - 1, jnp.int32)
    h0 = jnp.zeros((), jnp.float32)
    st = tuple(tuple(int(v) for v in o) for o in offs)
    L, N = 4 * n, n**3

    def save():
        save_json_atomic(argv[1], out)

    def section(name, fn):  # record errors and time-outs, save after each
        if time.time() > t_end:
            out[name + "_skipped"] = "time budget"
            return
        try:
            fn()
        except Exception as e:  # noqa: BLE001 - record and go on
            out[name + "_error"] = f"{type(e).__name__}: {str(e)[-1500:]}"
        print(name, {k: v for k, v in out.items() if k.startswith(name)}, flush=True)
        save()

    f = _jit_search(st, L, h0, ("dense",))
    out["dense_ms"] = T(lambda: f(c, s, g), r=5)
    ref = float(f(c, s, g).cost)
    print("dense", out["dense_ms"], flush=True)

    def single(name, v, copts=None, walk="doubling"):
        f = _jit_search(st, L, h0, _engine(v), walk, copts=copts)
        out[name + "_ms"] = T(lambda: f(c, s, g), r=7)
        r = f(c, s, g)
        out[name + "_rounds"] = int(r.rounds)
        out[name + "_exact"] = float(r.cost) == ref
        if "hlo" in argv[4:]:  # the optimized module: what runs outside and inside the loops
            text = f.lower(c, s, g).compile().as_text()
            with open(f"{argv[1]}.{name}.hlo.txt", "w") as fh:
                fh.write(text)
            out[name + "_hlo_ops"] = _count_kernels(text)
        if "trace" in argv[4:]:  # the device's timeline of one call (profiler, CUPTI)
            out[name + "_trace"] = _trace(lambda: f(c, s, g))

    def suffix(walk):
        return "" if walk == "doubling" else "_" + walk

    for name, v in variants.items():
        for w in walks:
            nw = name + suffix(w)
            section(nw, lambda nw=nw, v=v, w=w: single(nw, v, walk=w))
            for o in opt_names:
                section(
                    f"{nw}_{o}",
                    lambda nw=nw, v=v, o=o, w=w: single(f"{nw}_{o}", v, COMPILER_OPTIONS[o], w),
                )

    def readback(name, v):  # where the public call's time goes
        kw = {k: x for k, x in _tiled.tiled_options(_engine(v)).items() if "batch" not in k}
        relax = jax.jit(
            lambda c: _tiled.relax_tiled(c, h0, s, g, (n,) * 3, st, jnp.asarray(True), **kw)
        )
        out[name + "_relax_only_ms"] = T(lambda: relax(c))
        for rows, ext in ((N, "doubling"), (N, "kernel"), (L, "kernel"), (L, "doubling")):
            static = (st, rows, 8, ext, _engine(v))
            out[f"{name}_solve_rows{rows}_{ext}_ms"] = T(
                lambda st_=static: search._solve(c, s, g, h0, st_)
            )

    def fastest(fused):  # "best" / "best_fused" picks: the fastest exact variant measured
        ok = [k for k, v in TILED_VARIANTS.items() if out.get(k + "_exact") and v[6] == fused]
        return min(ok, key=lambda k: out[k + "_ms"][0], default="base")

    picks = [fastest(p == "best_fused") if p.startswith("best") else p for p in picks]
    api = "api" in picks
    picks = [p for p in dict.fromkeys(picks) if p != "api"]
    out["picks"] = picks

    def profile(name, v):  # time against a cap on the rounds: the cost of each round
        kw = {k: x for k, x in _tiled.tiled_options(_engine(v)).items() if "batch" not in k}
        relax = jax.jit(
            lambda c, cap: _tiled.relax_tiled(
                c, h0, s, g, (n,) * 3, st, jnp.asarray(True), max_rounds=cap, **kw
            )[:2]
        )
        u = int(v[2])
        total = int(relax(c, jnp.int32(N + 1))[1])
        caps = sorted({*range(0, total + u, u), total + u})
        out[name + "_profile"] = [
            (cap, int(relax(c, jnp.int32(cap))[1]), T(lambda cap=cap: relax(c, jnp.int32(cap)))[0])
            for cap in caps
        ]  # (cap, rounds run, median ms)
        # the fixed part: the padded copy of the costs, the tight predecessors
        ts, nt, _ = _tiled.tile_geometry((n,) * 3, kw["tile"])
        pad = jax.jit(lambda c: _tiled._pad(c[None], (n,) * 3, ts, nt, jnp.inf))
        out[name + "_pad_ms"] = T(lambda: pad(c))
        cp = pad(c)
        Dp = _tiled._pad(relax(c, jnp.int32(N + 1))[0][None], (n,) * 3, ts, nt, jnp.inf)
        pred = jax.jit(lambda D, cp: _tiled._tight_predecessors(D, cp, (n,) * 3, st))
        out[name + "_pred_ms"] = T(lambda: pred(Dp, cp))
        init = jax.jit(
            lambda: jnp.full((1,) + Dp.shape[1:], jnp.inf, jnp.float32).at[0, 1, 1, 1].set(0)
        )
        out[name + "_init_ms"] = T(init)

    if "profile" in argv[4:]:
        for name in picks[:1]:
            section(name + "_profile", lambda name=name: profile(name, TILED_VARIANTS[name]))
    for name in [] if no_readback else picks:
        section(name + "_readback", lambda name=name: readback(name, TILED_VARIANTS[name]))

    def api_modes():  # the public call: checks first or inside the search; jitted
        for first in (True, False):
            search._CHECKS_FIRST = first
            out[f"api_checks_first_{first}_ms"] = T(lambda: ojax.shortest_path(c, offs, s, g))
        search._CHECKS_FIRST = True
        jitted = jax.jit(lambda c, s, g: ojax.shortest_path(c, offs, s, g))
        out["api_jitted_ms"] = T(lambda: jitted(c, s, g))
        astar = jax.jit(lambda c, s, g: ojax.shortest_path(c, offs, s, g, bs.octile))
        out["api_jitted_astar_ms"] = T(lambda: astar(c, s, g))  # A*: the octile heuristic
        out["api_jitted_astar_rounds"] = int(astar(c, s, g).rounds)
        small = jnp.ones(3)
        out["read_small_ms"] = T(lambda: np.asarray(small + 1))  # one tiny op and its D2H
        out["ready_ms"] = T(lambda: small)  # block_until_ready on a ready array
        # the floor of any executable here: one tiny jitted op, and a while loop of 14
        # trips of tiny steps (the host syncs of a 53-round search at 4 rounds per sync)
        tiny = jax.jit(lambda x: x + 1)
        out["floor_jit_ms"] = T(lambda: tiny(small))
        loop = jax.jit(
            lambda x: lax.while_loop(lambda v: v[0] < 14, lambda v: v + 1, x)
        )  # fmt: skip
        out["floor_while14_ms"] = T(lambda: loop(jnp.zeros(3)))

    if api:  # the public call with its default engine
        section("api", api_modes)
    section("check", lambda: out.update(check_ms=T(lambda: _check_flags(("cost",), (c,)))))

    rng = np.random.default_rng(4)
    S = jnp.asarray(rng.integers(0, n, (64, 3)), jnp.int32)
    G = jnp.asarray(rng.integers(0, n, (64, 3)), jnp.int32)
    lengths = jnp.asarray(np.linalg.norm(offs, axis=1), jnp.float32).reshape(1, -1, 1, 1, 1)
    u = jax.random.uniform(jax.random.key(3), (64, len(offs), n, n, n), jnp.float32, 1, 2)
    cs = jax.block_until_ready(lengths * u)
    del u

    # one at a time: the default single-search engine (the public call's on a GPU), jitted,
    # with the batches' walk (the last named; "labels" is the public default on a GPU)
    base_static = (st, L, 8, walks[-1], _engine(TILED_VARIANTS["public"]))
    one = jax.jit(lambda c, s, g: search._solve(c, s, g, h0, base_static))
    base = {}

    def baseline():
        out["one_pairs_x8_ms"] = T(lambda: [one(c, S[i], G[i]) for i in range(8)], r=3)
        out["one_costs_x8_ms"] = T(lambda: [one(cs[i], S[0], G[0]) for i in range(8)], r=3)
        base["pairs"] = [float(one(c, S[i], G[i]).cost) for i in range(4)]
        base["costs"] = [float(one(cs[i], S[0], G[0]).cost) for i in range(4)]

    def batches(name, v, copts=None, walk="doubling"):  # fused variants: batch_fused
        static = (st, L, 8, walk, _engine(_full_variant(v)))
        jit = functools.partial(jax.jit, compiler_options=copts)
        pairs = jit(jax.vmap(lambda s, g: search._solve(c, s, g, h0, static)))
        costs = jit(jax.vmap(lambda cc: search._solve(cc, S[0], G[0], h0, static)))
        for what, f in (("pairs", lambda: pairs(S, G)), ("costs", lambda: costs(cs))):
            out[f"{name}_{what}64_ms"] = T(f, r=3)
            got = f().cost
            out[f"{name}_{what}_exact"] = [float(got[i]) for i in range(4)] == base[what]
            if f"one_{what}_x8_ms" in out:
                ratio = out[f"one_{what}_x8_ms"][0] / 8 * 64 / out[f"{name}_{what}64_ms"][0]
                out[f"{name}_{what}_ratio"] = round(ratio, 2)

    batch_names = picks + [p + "_grid" for p in picks if not TILED_VARIANTS[p][6]]
    if "nobatch" not in argv[4:]:
        section("one", baseline)
    for name in [] if "nobatch" in argv[4:] else batch_names:
        v = TILED_VARIANTS[name.removesuffix("_grid")]
        if name.endswith("_grid"):
            v = v[:5] + (True,) + v[6:]
        for w in walks if "batchwalks" in argv[4:] else walks[-1:]:  # flag: every walk
            nw = name + suffix(w)
            section(nw + "_batch", lambda nw=nw, v=v, w=w: batches(nw, v, walk=w))
        if "flags27" in argv[4:] and name == batch_names[0]:  # the other unfused layout
            masks = _full_variant(v)[_tiled._OPTIONS.index("bitmasks")]
            tag = "_flags27" if masks else "_bitmasks"
            v2 = _set_option(v, "bitmasks", not masks)
            nw = name + suffix(walks[-1]) + tag
            section(name + "_flags27_batch", lambda nw=nw, v2=v2: batches(nw, v2, walk=walks[-1]))
        for u in batch_unrolls if name == batch_names[0] else []:  # rounds per host sync
            nw = name + suffix(walks[-1]) + f"_bu{u}"
            vu = _set_option(v, "batch_unroll", u)
            section(nw + "_batch", lambda nw=nw, vu=vu: batches(nw, vu, walk=walks[-1]))
        for o in opt_names if name == batch_names[0] else []:  # the first pick only
            nw = name + suffix(walks[-1])
            section(
                f"{nw}_{o}_batch",
                lambda nw=nw, v=v, o=o: batches(f"{nw}_{o}", v, COMPILER_OPTIONS[o], walks[-1]),
            )
    print(json.dumps(out, indent=1))
    return out


def api_parts(argv) -> dict:
    """Where the public call's time goes beyond the jitted search: the jitted private
    solve (10^6 and 400 path rows) against the public call (same rows), and both on a
    tiny 8^3 grid (fixed overheads). ``argv = [n, OUT.json]``."""
    from ojax.chunkstore import save_json_atomic

    n = int(argv[0])
    out = {"device": str(jax.devices()[0].device_kind), "n": n, "jax": jax.__version__}
    h0 = jnp.zeros((), jnp.float32)

    def grid(m):
        offs, cost = bs.random_grid(m)
        c = jnp.asarray(cost)
        st = tuple(tuple(int(v) for v in o) for o in offs)
        s, g = jnp.zeros(3, jnp.int32), jnp.full(3, m - 1, jnp.int32)
        eng = ("tiled", (2, 8, 32), 4, 4, 4, False, False, True)
        for rows in (m**3, 4 * m):
            static = (st, rows, 8, "doubling", eng)
            out[f"n{m}_solve_rows{rows}_ms"] = T(lambda: search._solve(c, s, g, h0, static))  # noqa: B023
            out[f"n{m}_api_rows{rows}_ms"] = T(
                lambda: ojax.shortest_path(c, offs, s, g, max_len=rows)  # noqa: B023
            )
            print(m, rows, {k: v for k, v in out.items() if k.startswith(f"n{m}")}, flush=True)
            save_json_atomic(argv[1], out)

        def checks():  # the public call's value checks (one executable) and its read-back
            grid = ("outside", (m,) * 3)
            return np.asarray(_check_flags(("cost", grid, grid), (c, s, g)))

        out[f"n{m}_checks_ms"] = T(checks)
        out[f"n{m}_zeros_ms"] = T(lambda: jnp.zeros((), jnp.float32))
        # the host's view of 20 public calls: where the Python thread waits or works
        prof = cProfile.Profile()
        prof.enable()
        for _ in range(20):
            jax.block_until_ready(ojax.shortest_path(c, offs, s, g, max_len=4 * m))
        prof.disable()
        text = io.StringIO()
        pstats.Stats(prof, stream=text).sort_stats("tottime").print_stats(25)
        out[f"n{m}_api_profile"] = text.getvalue().splitlines()[-40:]
        save_json_atomic(argv[1], out)

    for m in (n, 8):
        grid(m)
    return out


if __name__ == "__main__":
    if len(sys.argv) > 3 and sys.argv[3] == "api_parts":
        api_parts(sys.argv[1:])
    elif len(sys.argv) > 3 and sys.argv[3] == "tiled":
        tiled(sys.argv[1:])
    else:
        main(sys.argv[1:])
