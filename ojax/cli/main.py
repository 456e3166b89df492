"""The ``ojax`` console script: one subcommand per experiment, plus ``reproduce``.

Each subcommand lives in a module of :mod:`ojax.cli` that exposes
``register(subparsers)`` (adds its parser and sets ``func``) and, if it makes figures,
``reproduce(out_dir) -> dict`` (used by ``ojax reproduce``).
"""

from __future__ import annotations

import argparse
import importlib
import sys
import time
from pathlib import Path

from ojax.sweep.store import save_json_atomic

#: Command modules, in the order ``ojax reproduce`` runs them.
COMMAND_MODULES = [
    "ojax.cli.workspace",
    "ojax.cli.bench",
    "ojax.cli.crawl",
    "ojax.cli.sweep",
    "ojax.cli.gait",
    "ojax.cli.trajopt",
    "ojax.cli.robot",
    "ojax.cli.arm_sweep",
]


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line reason and exit status 2 on a bad argument."""

    def error(self, message):  # noqa: D401 - argparse API
        self.exit(2, f"{self.prog}: error: {message}\n")


def _modules():
    return [importlib.import_module(m) for m in COMMAND_MODULES]


def _reproduce(args) -> int:
    out = Path(args.out)
    metrics = {}
    for mod in _modules():
        fn = getattr(mod, "reproduce", None)
        if fn is None:
            continue
        name = mod.__name__.rsplit(".", 1)[-1]
        t0 = time.perf_counter()
        print(f"[reproduce] {name} ...", flush=True)
        metrics[name] = fn(out / name, quick=args.quick)
        metrics[name]["wall_s"] = time.perf_counter() - t0
    save_json_atomic(out / "metrics.json", metrics)
    print(f"[reproduce] wrote {out / 'metrics.json'}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="ojax", description="Differentiable origami-robot simulator (JAX).")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    r = sub.add_parser("reproduce", help="run every figure experiment into results/")
    r.add_argument("--out", default="results", help="output folder (default: results)")
    r.add_argument("--quick", action="store_true", help="small grids, for a smoke run")
    r.set_defaults(func=_reproduce)
    for mod in _modules():
        mod.register(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``ojax`` console script; returns the exit status."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except ValueError as e:  # bad input found past argparse: one line, exit 2
        print(f"ojax {args.command}: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
