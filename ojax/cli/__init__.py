"""The ``ojax`` console script: one module per subcommand, plus ``ojax reproduce``.

Why a room of its own: the command line is the top layer. It may import every other room
(models, sweeps, figures); nothing imports it. Each command module exposes
``register(subparsers)`` and, if it makes figures, ``reproduce(out_dir, quick) -> dict``.
"""

from ojax.cli.main import build_parser, main

__all__ = ["build_parser", "main"]
