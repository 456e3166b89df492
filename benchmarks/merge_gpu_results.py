"""Merge the GPU measurements of one device run into one ``ojax bench`` record.

The GPU run executes the benchmarks as separate scripts (one JSON each, see
``benchmarks/gpu_run.sh``); this turns them into the suite's row format so that
``ojax bench --render`` can draw BENCHMARKS.md's GPU table.

    python -m benchmarks.merge_gpu_results --out experiments/results/bench_gpu_h100.json \\
        --suite experiments/results/gpu_h100_workspace.json experiments/results/gpu_h100_arm_sweep.json \\
        --trajopt experiments/results/gpu_h100_trajopt.json --mjx experiments/results/gpu_h100_mjx.json \\
        --crawl experiments/results/gpu_h100_crawl.json [--search experiments/results/gpu_h100_search.json]
"""

from __future__ import annotations

import argparse
import json

from benchmarks import crawl_sweep, mjx, search
from ojax.sweep import save_json_atomic


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", required=True)
    p.add_argument("--suite", nargs="*", default=[], help="files already in the suite format")
    p.add_argument("--trajopt", default=None)
    p.add_argument("--mjx", default=None)
    p.add_argument("--crawl", default=None)
    p.add_argument("--search", default=None, help="JSON of python -m benchmarks.search")
    p.add_argument("--search-note", default="", help="appended to the notes of the search rows")
    a = p.parse_args(argv)
    recs = [json.load(open(f)) for f in a.suite]
    out = {"date": recs[0]["date"], "machine": recs[0]["machine"], "quick": False, "rows": []}
    for r in recs:
        out["rows"] += r["rows"]
    if a.crawl:
        out["rows"] += crawl_sweep.rows(json.load(open(a.crawl)))
    if a.trajopt:
        out["rows"] += json.load(open(a.trajopt))["rows"]
    if a.mjx:
        out["rows"] += mjx.rows(json.load(open(a.mjx)))
    if a.search:
        s = json.load(open(a.search))
        rows = s["rows"] if "rows" in s else search.rows(s)
        for r in rows:
            r["notes"] = "; ".join(x for x in (r["notes"], a.search_note) if x)
        out["rows"] += rows
    out["sources"] = a.suite + [x for x in (a.crawl, a.trajopt, a.mjx, a.search) if x]
    save_json_atomic(a.out, out)
    print(f"wrote {a.out}: {len(out['rows'])} rows")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
