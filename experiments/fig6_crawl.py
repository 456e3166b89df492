"""Fig. 6 of the paper: ground reaction forces of both feet in both half cycles against
the body angle, for mu in {0.1, ..., 0.5}, and the friction forces (panel B).

    python experiments/fig6_crawl.py --out results/crawl

Same as ``ojax crawl --out DIR``.
"""

from __future__ import annotations

import argparse

from ojax.cli.main import main as ojax_main


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description="Fig. 6 (crawl forces)")
    p.add_argument("--out", default="results/crawl")
    args = p.parse_args(argv)
    return ojax_main(["crawl", "--out", args.out])


if __name__ == "__main__":
    raise SystemExit(main())
