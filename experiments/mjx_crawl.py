"""MJX crawl rollouts vs the analytic crawling model: stride per cycle over toe x sole friction.

Writes ``crawl_stride.csv``, ``crawl_stride.md`` (the table of README/MODEL.md) and
``fig_mjx_crawl.png`` into ``--out``, and the metrics as ``crawl_metrics.json``.

Usage::

    python experiments/mjx_crawl.py --out results/mjx_crawl [--quick]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ojax.cli.studies import crawl_study
from ojax.crawl import Actuation
from ojax.sweep import save_json_atomic


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", default="results/mjx_crawl")
    p.add_argument("--quick", action="store_true", help="3 x 3 friction grid, 2 cycles")
    p.add_argument("--theta0", type=float, default=0.1, help="least bent body angle (rad)")
    p.add_argument("--theta1", type=float, default=0.5, help="most bent body angle (rad)")
    p.add_argument("--period", type=float, default=1.0, help="cycle period (s)")
    a = p.parse_args()
    actuation = Actuation(theta0=a.theta0, theta1=a.theta1, period=a.period)
    res = crawl_study(Path(a.out), quick=a.quick, actuation=actuation)
    print((Path(a.out) / "crawl_stride.md").read_text())
    path = save_json_atomic(Path(a.out) / "crawl_metrics.json", res)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
