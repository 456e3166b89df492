"""Fig. "Swimming"-A without the gait: the arm workspace coloured by projected area.

    python experiments/fig_workspace.py --out results/workspace [--n 48]

Same as ``ojax workspace --out DIR``; prints the extents in mm.
"""

from __future__ import annotations

import argparse

from ojax.cli.main import main as ojax_main


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description="Fig. Swimming-A (workspace)")
    p.add_argument("--out", default="results/workspace")
    p.add_argument("--n", default="48", help="grid points per joint")
    args = p.parse_args(argv)
    return ojax_main(["workspace", "--out", args.out, "--n", args.n])


if __name__ == "__main__":
    raise SystemExit(main())
