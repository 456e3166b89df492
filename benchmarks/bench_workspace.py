"""Benchmark the arm workspace grid: ``python -m benchmarks.bench_workspace [--quick] [--gpu]``.

Runs :mod:`benchmarks.workspace` (ojax vs vectorized NumPy and a Python DH loop on CPU;
256^3 and 512^3 on a GPU) and prints the table; ``--json FILE`` saves it.
"""

import argparse

import benchmarks as bench

p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
p.add_argument("--quick", action="store_true")
p.add_argument("--gpu", action="store_true")
p.add_argument("--json", default=None)
a = p.parse_args()
bench.main(["--only", "workspace"] + (["--quick"] if a.quick else []) + (["--gpu"] if a.gpu else [])
           + (["--json", a.json] if a.json else []))  # fmt: skip
