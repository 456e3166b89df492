"""``ojax bench``: every benchmark of the project on the current backend, one table."""

from __future__ import annotations


def register(sub) -> None:
    from ojax.benchmarks import build_parser, run_cli

    p = sub.add_parser("bench", help="run the benchmark suite (one table, JSON per backend)")
    build_parser(p)
    p.set_defaults(func=run_cli)
