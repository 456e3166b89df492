"""Benchmark: MJX env-steps/s of the robot and contact-check throughput vs C MuJoCo.

    python -m benchmarks.bench_mjx --json bench_mjx_cpu.json          # CPU, short
    python -m benchmarks.bench_mjx --json bench_mjx_gpu.json --gpu    # H100

Runs :func:`benchmarks.mjx.measure` (also part of ``ojax bench``; its docstring says what
is measured against which peer).
"""

from __future__ import annotations

import argparse
import os
import sys


def _parse():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--json", required=True, help="output JSON path")
    p.add_argument("--gpu", action="store_true", help="run MJX on the GPU (float32)")
    p.add_argument("--batches", default=None, help="comma-separated batch sizes")
    p.add_argument("--steps", type=int, default=None, help="MJX steps per call")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--contact-batches", default=None, help="batch sizes of the contact check")
    p.add_argument("--c-batches", default=None, help="batch sizes of the C MuJoCo peer")
    p.add_argument("--x64", action="store_true", help="float64 (default float32)")
    return p.parse_args()


def main() -> int:
    args = _parse()
    if not args.gpu:
        os.environ.setdefault("JAX_PLATFORMS", "cpu")
    import jax

    if args.x64:  # an entry point may set x64; the library never does
        jax.config.update("jax_enable_x64", True)
    if args.gpu and jax.default_backend() != "gpu":
        print(f"--gpu given but JAX backend is {jax.default_backend()}", file=sys.stderr)
        return 1
    from benchmarks.mjx import measure
    from ojax.sweep import save_json_atomic

    def ints(s):
        return [int(b) for b in s.split(",")] if s else None

    res = measure(args.gpu, ints(args.batches), args.steps, args.repeats,
                  ints(args.contact_batches), ints(args.c_batches))  # fmt: skip
    save_json_atomic(args.json, res)
    print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
