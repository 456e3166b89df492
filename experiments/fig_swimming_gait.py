"""Fig. "Swimming" (A, B, C) of the paper from ojax.plan_gait.

python experiments/fig_swimming_gait.py --out results/gait [--n 32]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ojax.cli.gait import run


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--out", default="results/gait", help="output folder")
    p.add_argument("--n", type=int, default=32, help="grid points per joint")
    a = p.parse_args()
    run(Path(a.out), a.n)


if __name__ == "__main__":
    main()
