"""Benchmark of ojax.shortest_path and ojax.plan_gait against scipy / networkx peers.

    python experiments/bench_search.py --json bench_search_cpu.json          # 2-core CPU
    python experiments/bench_search.py --json bench_search_gpu.json --gpu    # accelerator

Runs :func:`ojax.benchmarks.search.measure` (also part of ``ojax bench``) and writes the JSON
after every section (atomically), so a time-out keeps the sections already measured.
"""

from __future__ import annotations

import argparse

from ojax.benchmarks.search import measure
from ojax.chunkstore import save_json_atomic


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--json", required=True, help="output JSON path")
    p.add_argument("--gpu", action="store_true", help="accelerator sizes (100^3)")
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--quick", action="store_true", help="tiny sizes (smoke test)")
    a = p.parse_args()
    measure(a.gpu, a.quick, a.repeats, on_section=lambda out: save_json_atomic(a.json, out))
    print(f"wrote {a.json}")


if __name__ == "__main__":
    main()
