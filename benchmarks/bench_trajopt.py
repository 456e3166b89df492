"""Benchmark the trajectory optimization: ``python -m benchmarks.bench_trajopt [--gpu]``.

Runs :mod:`benchmarks.trajopt`: (1) time to converge for the default design on this
device, compile time separately, against scipy L-BFGS-B driving the same jitted objective
from the host; (2) B designs optimized in one ``jax.vmap``-ed call against the same designs
one at a time with the same compiled optimizer (throughput ratio). CPU: B = 32; ``--gpu``:
B = 256. ``--json FILE`` saves rows and raw numbers.
"""

import argparse

from benchmarks import format_table, machine
from benchmarks.trajopt import run
from ojax.sweep import save_json_atomic as write_json_atomic

p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
p.add_argument("--quick", action="store_true")
p.add_argument("--gpu", action="store_true")
p.add_argument("--designs", type=int, default=None, help="batch size B")
p.add_argument("--loop", type=int, default=None, help="designs timed one at a time")
p.add_argument("--repeats", type=int, default=3)
p.add_argument("--json", default=None)
a = p.parse_args()
details: dict = {}
rows = run(a.quick, a.gpu, a.designs, a.loop, repeats=a.repeats, details=details)
print(format_table(rows))
print(details)
if a.json:
    write_json_atomic(a.json, {"machine": machine(), "rows": rows, "details": details})
