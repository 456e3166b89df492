"""Fig. 6 of the paper: ground reaction forces of both feet in both half cycles against
the body angle, for mu in {0.1, ..., 0.5}, and the friction forces (panel B), with the
paper's no-slip anchoring (front foot in the first half, rear foot in the second).

    python experiments/fig6_crawl.py --out results/crawl --figure experiments/results/fig6_crawl.png

Same as ``ojax crawl --out DIR [--figure PATH] [--rear {mirror,printed}]``.
"""

from __future__ import annotations

import argparse

from ojax.cli.main import main as ojax_main


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description="Fig. 6 (crawl forces)")
    p.add_argument("--out", default="results/crawl")
    p.add_argument("--figure", default=None, help="figure path (default OUT/fig6_crawl_forces.png)")
    p.add_argument("--rear", choices=("mirror", "printed"), default="mirror")
    args = p.parse_args(argv)
    extra = [] if args.figure is None else ["--figure", args.figure]
    return ojax_main(["crawl", "--out", args.out, "--rear", args.rear, *extra])


if __name__ == "__main__":
    raise SystemExit(main())
