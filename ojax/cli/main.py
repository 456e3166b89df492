"""The ``ojax`` console script: one subcommand per experiment, plus ``reproduce``.

Each subcommand lives in a module of :mod:`ojax.cli` that exposes
``register(subparsers)`` (adds its parser and sets ``func``) and, if it makes figures,
``reproduce(out_dir, quick) -> dict`` (used by ``ojax reproduce``). Building the parser
imports no JAX (``ojax --help`` and ``ojax --version`` answer at once): the command
modules import the models inside their run functions.

Every user error (a bad flag, an unusable path, a bad file, a refused sweep folder) is one
line ``ojax <command>: error: <reason>`` on stderr and exit status 2; a warning is one
line ``ojax <command>: warning: <message>``; an interrupted command exits 130 with one
line.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import time
import warnings
from pathlib import Path

import ojax
from ojax.cli._args import HelpFormatter, check_path, out_dir
from ojax.cli._cache import enable_compilation_cache, resolve_cache_dir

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
    "ojax.cli.swim",
]


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line reason, exit status 2 and defaults in the help."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", HelpFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message):  # noqa: D401 - argparse API
        self.exit(2, f"{self.prog}: error: {message}\n")


def _modules():
    return [importlib.import_module(m) for m in COMMAND_MODULES]


def _reproduce(args) -> int:
    from ojax.sweep.store import save_json_atomic

    out = Path(args.out)
    steps = []
    for mod in _modules():
        fn = getattr(mod, "reproduce", None)
        if fn is not None:
            name = mod.__name__.rsplit(".", 1)[-1]
            steps.append((name, fn))
            check_path(out_dir, str(out / name), "--out")  # all, before the first runs
    metrics = {}
    for name, fn in steps:
        t0 = time.perf_counter()
        print(f"[reproduce] {name} ...", flush=True)
        metrics[name] = fn(out / name, quick=args.quick)
        metrics[name]["wall_s"] = time.perf_counter() - t0
    save_json_atomic(out / "metrics.json", metrics)
    print(f"[reproduce] wrote {out / 'metrics.json'}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The parser of every subcommand (imports no JAX)."""
    p = _Parser(prog="ojax", description="Differentiable origami-robot simulator (JAX).")
    p.add_argument("--version", action="version", version=f"ojax {ojax.__version__}")
    p.add_argument(
        "--cache-dir",
        metavar="DIR",
        help="JAX's persistent compilation cache (default: $OJAX_CACHE_DIR, else "
        "~/.cache/ojax/jax; 'off' disables it)",
    )
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    r = sub.add_parser("reproduce", help="run every figure experiment into results/")
    r.add_argument("--out", type=out_dir, default="results", help="output folder")
    r.add_argument("--quick", action="store_true", help="small grids, for a smoke run")
    r.set_defaults(func=_reproduce)
    for mod in _modules():
        mod.register(sub)
    return p


def _prog(args) -> str:
    words = ["ojax", getattr(args, "command", None), getattr(args, "model", None)]
    return " ".join(w for w in words if w)


def _reason(e: BaseException) -> str:
    """One line: an OSError as ``<file>: <reason>``, anything else as its message."""
    if isinstance(e, OSError) and e.strerror:
        files = [str(f) for f in (e.filename, e.filename2) if f is not None]
        text = f"{' -> '.join(files)}: {e.strerror}" if files else e.strerror
    else:
        text = str(e) or type(e).__name__
    return " ".join(text.split())


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``ojax`` console script; returns the exit status."""
    args = build_parser().parse_args(argv)
    prog = _prog(args)
    enable_compilation_cache(resolve_cache_dir(args.cache_dir))

    def one_line_warning(message, category, *_, **__):  # e.g. a stored chunk recomputed
        print(f"{prog}: warning: {' '.join(str(message).split())}", file=sys.stderr)

    try:
        with warnings.catch_warnings():
            warnings.showwarning = one_line_warning
            return int(args.func(args) or 0)
    except (ValueError, OSError) as e:  # bad input found past argparse: one line, exit 2
        print(f"{prog}: error: {_reason(e)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
