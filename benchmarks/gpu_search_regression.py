"""GPU regression check of ``ojax.shortest_path`` at its default settings: one tree per run.

Times, with the public API only (calls valid in every version of it), on a random
``n``^3 26-connected grid (float32; cost = step length x U[1, 2]):

* ``single_jit``: one corner-to-corner search inside ``jax.jit`` (and ``single_eager``: the
  public call as a user makes it, input checks included);
* ``pairs_batch``: ``jax.vmap`` over ``batch`` start/goal pairs sharing the costs, against
  ``pairs_loop``, the same ``batch`` searches one at a time (jitted, dispatched in a loop);
* ``costs_batch``: ``jax.vmap`` over ``batch`` cost arrays (drawn on the device), against
  ``costs_loop``, one at a time.

Each time is the median of ``repeats`` warm runs (``jax.block_until_ready``); the first
call's excess over that median is reported as ``*_compile_s``. The batches keep
``max_len = 4 n`` path rows per member (paths here have about 2 n nodes), as in
``benchmarks/search.py``. One run measures one tree::

    python benchmarks/gpu_search_regression.py --tree DIR --json OUT [--label NAME]

``DIR`` is a checkout (its ``ojax`` package is imported, whatever is installed); run it
in a fresh process per tree, interleaving the trees on one warm GPU
(``benchmarks/gpu_search_regression.sh`` does), then::

    python benchmarks/gpu_search_regression.py --compare A.json B.json ...

prints, per label, the median over its runs of each time and the ratio of each label to
the first one (the baseline). On the CPU, ``--n 12 --batch 4`` is a smoke test.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

METRICS = (
    "single_jit_s",
    "single_eager_s",
    "pairs_batch_s",
    "pairs_loop_s",
    "costs_batch_s",
    "costs_loop_s",
    "pairs_throughput_ratio",
    "costs_throughput_ratio",
)


def _commit(tree: Path) -> str | None:
    """The tree's git commit, with ``+dirty`` if its ojax/ differs from it (None: no git)."""

    def git(*args):
        cmd = ["git", "-C", str(tree), *args]
        return subprocess.run(cmd, capture_output=True, text=True, timeout=30).stdout.strip()

    try:
        head = git("rev-parse", "HEAD")
        dirty = git("status", "--porcelain", "--", "ojax")
    except (OSError, subprocess.SubprocessError):
        return None
    return (head + ("+dirty" if dirty else "")) or None


def _source_hash(package: Path) -> str:
    """sha256 of the package's Python sources (names and contents): which code ran, also
    where git does not know (a copied tree)."""
    h = hashlib.sha256()
    for f in sorted(package.rglob("*.py")):
        h.update(str(f.relative_to(package)).encode() + b"\0" + f.read_bytes())
    return h.hexdigest()


def measure(tree: Path, n: int, batch: int, repeats: int, seed: int) -> dict:
    """Every timing of the module docstring, for the ``ojax`` package of ``tree``."""
    sys.path.insert(0, str(tree))
    import jax
    import jax.numpy as jnp
    import numpy as np

    import ojax

    # the suite's timer (after ojax: benchmarks.search uses the tree's package imported here)
    sys.path.append(str(Path(__file__).resolve().parents[1]))
    from benchmarks.search import timed

    where = Path(ojax.__file__).resolve()
    if tree.resolve() not in where.parents:
        raise RuntimeError(f"imported ojax from {where}, not from the tree {tree}")
    rec = {
        "tree": str(tree),
        "commit": _commit(tree),
        "ojax_sha256": _source_hash(where.parent),
        "ojax_file": str(where),
        "backend": jax.default_backend(),
        "device": str(jax.devices()[0].device_kind),
        "jax": jax.__version__,
        "n": n,
        "batch": batch,
        "repeats": repeats,
        "dtype": "float32",
    }
    offsets = ojax.grid_offsets(3, 26)
    lengths = np.linalg.norm(offsets, axis=1).astype(np.float32)
    rng = np.random.default_rng(seed)
    cost = jnp.asarray(lengths.reshape(-1, 1, 1, 1) * rng.uniform(1, 2, (26, n, n, n)), jnp.float32)
    s, g = jnp.zeros(3, jnp.int32), jnp.full(3, n - 1, jnp.int32)

    # one search
    single = jax.jit(lambda c, s, g: ojax.shortest_path(c, offsets, s, g))
    t, first, r = timed(lambda: single(cost, s, g), repeats)
    rec.update(single_jit_s=t, single_jit_compile_s=first - t)
    rec.update(single_cost=float(r.cost), single_rounds=int(r.rounds), single_found=bool(r.found))
    t, first, r2 = timed(lambda: ojax.shortest_path(cost, offsets, s, g), repeats)
    rec.update(single_eager_s=t, single_eager_compile_s=first - t)
    rec["single_eager_equal_jit"] = float(r2.cost) == float(r.cost)

    # batches: max_len = 4 n rows per member
    L = 4 * n

    def one(c, s, g):
        return ojax.shortest_path(c, offsets, s, g, max_len=L)

    one_jit = jax.jit(one)
    starts = jnp.asarray(rng.integers(0, n, (batch, 3)), jnp.int32)
    goals = jnp.asarray(rng.integers(0, n, (batch, 3)), jnp.int32)
    pairs = jax.jit(jax.vmap(one, in_axes=(None, 0, 0)))
    t, first, rp = timed(lambda: pairs(cost, starts, goals), repeats)
    rec.update(pairs_batch_s=t, pairs_batch_compile_s=first - t)
    pair_list = [(starts[i], goals[i]) for i in range(batch)]
    t1, first, lp = timed(lambda: [one_jit(cost, a, b) for a, b in pair_list], repeats)
    rec.update(pairs_loop_s=t1, pairs_loop_compile_s=first - t1, pairs_throughput_ratio=t1 / t)
    ok = [float(rp.cost[i]) == float(lp[i].cost) for i in range(batch)]
    rec.update(pairs_found=int(np.sum(np.asarray(rp.found))), pairs_equal_loop=int(sum(ok)))

    # cost arrays drawn on the device (batch x 26 x n^3 floats)
    u = jax.random.uniform(jax.random.key(seed + 1), (batch, 26, n, n, n), jnp.float32, 1, 2)
    costs = jax.block_until_ready(jnp.asarray(lengths).reshape(1, -1, 1, 1, 1) * u)
    del u
    cost_list = jax.block_until_ready([costs[i] for i in range(batch)])
    costs_b = jax.jit(jax.vmap(one, in_axes=(0, None, None)))
    t, first, rc = timed(lambda: costs_b(costs, s, g), repeats)
    rec.update(costs_batch_s=t, costs_batch_compile_s=first - t)
    t1, first, lc = timed(lambda: [one_jit(c, s, g) for c in cost_list], repeats)
    rec.update(costs_loop_s=t1, costs_loop_compile_s=first - t1, costs_throughput_ratio=t1 / t)
    ok = [float(rc.cost[i]) == float(lc[i].cost) for i in range(batch)]
    rec.update(costs_found=int(np.sum(np.asarray(rc.found))), costs_equal_loop=int(sum(ok)))
    rec["pairs_costs_sum"] = float(np.sum(np.asarray(rp.cost)))
    rec["costs_costs_sum"] = float(np.sum(np.asarray(rc.cost)))
    return rec


def _short(commit: str | None) -> str:
    if not commit:
        return "?"
    head, _, dirty = commit.partition("+")
    return head[:10] + ("+" + dirty if dirty else "")


def compare(paths) -> str:
    """A markdown table: per label (in order of first appearance; the first is the
    baseline), the median over its runs of each metric, and its ratio to the baseline."""
    runs = [json.loads(Path(p).read_text()) for p in paths]
    labels = list(dict.fromkeys(r["label"] for r in runs))
    med = {
        lab: {
            m: statistics.median(r[m] for r in runs if r["label"] == lab and m in r)
            for m in METRICS
            if any(m in r for r in runs if r["label"] == lab)
        }
        for lab in labels
    }
    base = labels[0]
    head = ["metric"] + [
        f"{lab} (median of {sum(r['label'] == lab for r in runs)})" for lab in labels
    ]
    head += [f"{lab} / {base}" for lab in labels[1:]]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for m in METRICS:
        if not all(m in med[lab] for lab in labels):
            continue
        unit = "ms" if m.endswith("_s") else ""
        scale = 1e3 if unit else 1.0
        cells = [m.removesuffix("_s") + (f" ({unit})" if unit else "")]
        cells += [f"{med[lab][m] * scale:.3f}" for lab in labels]
        cells += [f"{med[lab][m] / med[base][m]:.3f}" for lab in labels[1:]]
        lines.append("| " + " | ".join(cells) + " |")
    first = runs[0]
    notes = [
        f"device {first.get('device')}, jax {first.get('jax')}, n = {first.get('n')}, "
        f"batch {first.get('batch')}, {first.get('repeats')} warm runs per time",
    ]
    for lab in labels:
        r = next(r for r in runs if r["label"] == lab)
        notes.append(
            f"{lab}: {r.get('tree')} (git {_short(r.get('commit'))}, ojax sources "
            f"{(r.get('ojax_sha256') or '?')[:10]}); single cost "
            f"{r.get('single_cost')}, rounds {r.get('single_rounds')}; batch members equal to "
            f"one at a time: pairs {r.get('pairs_equal_loop')}/{r.get('batch')}, cost arrays "
            f"{r.get('costs_equal_loop')}/{r.get('batch')}"
        )
    costs = {lab: next(r for r in runs if r["label"] == lab).get("single_cost") for lab in labels}
    if len(set(costs.values())) > 1:
        notes.append(f"WARNING: the single-search optima differ between labels: {costs}")
    notes.append("ratios: times below 1 are faster; throughput ratios above 1 are better")
    return "\n".join(lines) + "\n\n" + "\n".join(f"- {x}" for x in notes)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--tree", type=Path, help="checkout whose ojax package is measured")
    p.add_argument("--json", type=Path, help="output JSON of this run")
    p.add_argument("--label", default=None, help="name of the tree in --compare (default: dir)")
    p.add_argument("--n", type=int, default=100, help="grid side (default 100)")
    p.add_argument("--batch", type=int, default=64, help="members of each vmap (default 64)")
    p.add_argument("--repeats", type=int, default=7, help="warm runs per time (default 7)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--compare", nargs="+", metavar="JSON", help="print the table of these runs")
    a = p.parse_args(argv)
    if a.compare:
        print(compare(a.compare))
        return 0
    if a.tree is None or a.json is None:
        p.error("--tree and --json are required (or --compare)")
    rec = measure(a.tree, a.n, a.batch, a.repeats, a.seed)
    rec["label"] = a.label or a.tree.resolve().name
    a.json.parent.mkdir(parents=True, exist_ok=True)
    tmp = a.json.with_suffix(a.json.suffix + f".tmp{os.getpid()}")
    tmp.write_text(json.dumps(rec, indent=1))
    os.replace(tmp, a.json)
    print(json.dumps({k: rec[k] for k in ("label", "device", *METRICS) if k in rec}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
