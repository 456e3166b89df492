"""``ojax bench``: every benchmark of the project on the current backend, one table.

The benchmarks live outside the package, in the repository's ``benchmarks/`` folder (they use
only the public ``ojax`` API). ``ojax bench`` finds that folder beside the installed package
(an editable install of a clone) or in the current directory.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ojax.cli._args import HelpFormatter, check_path, in_file, out_file
from ojax.cli._io import note, quiet_mjx

#: benchmark names, in the order ``ojax bench`` runs them (``benchmarks.BENCHMARKS``' keys).
NAMES = (
    "workspace",
    "search",
    "crawl_sweep",
    "arm_sweep",
    "trajopt",
    "mjx",
    "contacts",
    "selfprop",
)


def _benchmarks_root() -> Path:
    """The folder that holds ``benchmarks/``: beside the package, else the current directory."""
    for root in (Path(__file__).resolve().parents[2], Path.cwd()):
        if (root / "benchmarks" / "__init__.py").is_file():
            return root
    raise ValueError(
        "the benchmarks/ folder was not found beside the ojax package or in the current "
        "directory: run `ojax bench` from a clone of the repository"
    )


def _import_benchmarks():
    root = str(_benchmarks_root())
    if root not in sys.path:
        sys.path.insert(0, root)
    import benchmarks

    return benchmarks


def build_parser(p: argparse.ArgumentParser | None = None) -> argparse.ArgumentParser:
    """The flags of ``ojax bench`` (also used by ``python -m benchmarks``)."""
    p = p or argparse.ArgumentParser(prog="ojax bench", formatter_class=HelpFormatter)
    p.add_argument("--quick", action="store_true", help="small sizes (a smoke run on a CPU)")
    p.add_argument("--gpu", action="store_true", help="the accelerator sizes (run on a GPU)")
    p.add_argument(
        "--only", nargs="+", metavar="NAME", choices=NAMES, help=f"subset of {list(NAMES)}"
    )
    p.add_argument(
        "--json",
        type=out_file,
        default=None,
        help="output file (default: results/bench/bench_<backend>.json)",
    )
    p.add_argument(
        "--render",
        nargs="+",
        metavar="JSON",
        type=in_file,
        help="instead of running: regenerate BENCHMARKS.md's tables from these JSON files",
    )
    p.add_argument("--md", default="BENCHMARKS.md", help="markdown file for --render")
    return p


def _run(args) -> int:
    if args.render:
        check_path(out_file, args.md, "--md")
    else:
        quiet_mjx()
        note(
            "ojax bench", f"running {', '.join(args.only or NAMES)} (compiles on the first run) ..."
        )
    return _import_benchmarks().run_cli(args)


def register(sub) -> None:
    p = sub.add_parser("bench", help="run the benchmark suite (one table, JSON per backend)")
    build_parser(p)
    p.set_defaults(func=_run)
