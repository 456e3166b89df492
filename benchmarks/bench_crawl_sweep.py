"""Benchmark: the 1e6-design crawl sweep against a per-design NumPy + brentq loop.

    python -m benchmarks.bench_crawl_sweep --json OUT.json          # CPU
    python -m benchmarks.bench_crawl_sweep --json OUT.json --gpu    # GPU (asserts one)

Runs :func:`benchmarks.crawl_sweep.measure` (also part of ``ojax bench``).
"""

from __future__ import annotations

import argparse
import json
import sys

import jax

from benchmarks.crawl_sweep import measure
from ojax.sweep import save_json_atomic


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--n-designs", type=int, default=1_000_000)
    p.add_argument("--chunk", type=int, default=None, help="default 65536 (CPU), 2^20 (GPU)")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--baseline-n", type=int, default=300, help="designs timed in the loop")
    p.add_argument("--json", default=None, help="write results here")
    p.add_argument("--gpu", action="store_true", help="require a GPU backend")
    args = p.parse_args(argv)
    if args.gpu and jax.default_backend() != "gpu":
        print(f"--gpu given but the JAX backend is {jax.default_backend()!r}", file=sys.stderr)
        return 2
    res = measure(args.n_designs, args.chunk, args.repeats, args.baseline_n)
    print(json.dumps(res, indent=2))
    if args.json:
        save_json_atomic(args.json, res)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
