"""Benchmark: batched MJX contact checks of an arm sweep vs one MJCF per design.

    python -m benchmarks.bench_contacts --json bench_contacts_cpu.json            # 64 x 8^3
    python -m benchmarks.bench_contacts --json bench_contacts_gpu.json --gpu      # 4096 x 12^3
    python -m benchmarks.bench_contacts --json out.json --designs 512 --grid 10 --loop 1

Runs :func:`benchmarks.contacts.measure` (also ``ojax bench``'s ``contacts`` rows; its
docstring says what is measured against which peer) and prints the rows.
"""

from __future__ import annotations

import argparse
import os
import sys


def _parse():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--json", required=True, help="output JSON path")
    p.add_argument("--gpu", action="store_true", help="the accelerator size (4096 x 12^3)")
    p.add_argument("--quick", action="store_true", help="8 designs x 4^3 (a smoke run)")
    p.add_argument("--designs", type=int, default=None, help="designs of the sweep")
    p.add_argument("--grid", type=int, default=None, help="joint-grid points per joint")
    p.add_argument("--loop", type=int, default=None, help="designs of the per-design loop")
    return p.parse_args()


def main() -> int:
    args = _parse()
    if not args.gpu:
        os.environ.setdefault("JAX_PLATFORMS", "cpu")
    import jax

    if args.gpu and jax.default_backend() != "gpu":
        print(f"--gpu given but JAX backend is {jax.default_backend()}", file=sys.stderr)
        return 1
    from benchmarks import format_table, machine
    from benchmarks.contacts import SIZES, measure, rows
    from ojax.sweep import save_json_atomic

    size = SIZES["quick" if args.quick else ("gpu" if args.gpu else "cpu")]
    n_designs, grid, n_loop = (v if a is None else a for v, a in
                               zip(size, (args.designs, args.grid, args.loop), strict=True))  # fmt: skip
    res = measure(n_designs, grid, n_loop)
    table = rows(res)
    print(format_table(table))
    save_json_atomic(args.json, {"machine": machine(), "result": res, "rows": table})
    print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
