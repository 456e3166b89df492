"""Argument types and the help formatter shared by the subcommands (standard library only).

An argparse ``type`` that raises :class:`argparse.ArgumentTypeError` becomes a one-line
``ojax <command>: error: argument --flag: <reason>`` and exit status 2, before any work.
The path types check what they can without writing: a path that later proves unwritable
(a read-only mount seen by root, a full disk) fails with a one-line ``OSError`` report
from :func:`ojax.cli.main.main`.
"""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path

#: ``--quick`` sizes that several commands share, so that ``ojax reproduce --quick`` compiles
#: each program once: the A* grid (``gait``, ``trajopt``, ``robot``, ``swim``) and the impulse
#: optimization's harmonics and (Adam, L-BFGS) steps (``trajopt``, ``robot``, ``swim``).
QUICK_GRID = 8
QUICK_K = 2
QUICK_STEPS = (40, 20)


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Shows ``(default: X)`` after every flag's help, except defaults that say nothing.

    None, False (an off switch) and ``argparse.SUPPRESS`` are not shown, nor a default
    the help text already names (``%(default)s`` or ``(default``).
    """

    def _get_help_string(self, action):
        text = action.help or ""
        d = action.default
        if "%(default)" in text or "(default" in text or d is None or d is False:
            return text
        if d is argparse.SUPPRESS or not (action.option_strings or action.nargs in ("?", "*")):
            return text
        return text + " (default: %(default)s)"


def int_range(lo: int, hi: float = math.inf, what: str = "value"):
    """An argparse ``type``: an integer in [lo, hi], else a one-line error naming the range."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            try:  # "1e6" is an integer too
                f = float(text)
            except ValueError:
                f = math.nan
            if not (math.isfinite(f) and f.is_integer()):
                raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
            v = int(f)
        if not lo <= v <= hi:
            top = "inf" if hi == math.inf else int(hi)
            raise argparse.ArgumentTypeError(f"{what} must be in [{lo}, {top}], got {v}")
        return v

    return parse


def _creatable(path: Path, text: str) -> None:
    """Raise ArgumentTypeError unless the missing ``path`` could be created as a folder."""
    parent = path.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        raise argparse.ArgumentTypeError(f"cannot create {text}: {parent} is not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise argparse.ArgumentTypeError(f"cannot create {text}: {parent} is not writable")


def out_dir(text: str) -> str:
    """An argparse ``type`` for an output folder: an existing writable folder, or a path
    whose nearest existing parent is a writable folder. Returns ``text``."""
    path = Path(text).expanduser()
    if path.exists():
        if not path.is_dir():
            raise argparse.ArgumentTypeError(f"{text} exists and is not a folder")
        if not os.access(path, os.W_OK | os.X_OK):
            raise argparse.ArgumentTypeError(f"folder {text} is not writable")
    else:
        _creatable(path, text)
    return text


def out_file(text: str) -> str:
    """An argparse ``type`` for an output file: not a folder, in a folder that exists
    writable or can be created. Returns ``text``."""
    path = Path(text).expanduser()
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"{text} is a folder, expected a file name")
    if path.exists():
        if not os.access(path, os.W_OK) or not os.access(path.parent, os.W_OK | os.X_OK):
            raise argparse.ArgumentTypeError(f"{text} is not writable")
    elif path.parent.exists():
        if not path.parent.is_dir() or not os.access(path.parent, os.W_OK | os.X_OK):
            raise argparse.ArgumentTypeError(f"cannot write {text}: {path.parent} is not writable")
    else:
        _creatable(path.parent, text)
    return text


def in_file(text: str) -> str:
    """An argparse ``type`` for an input file: it exists, is a file and is readable."""
    path = Path(text).expanduser()
    if not path.exists():
        raise argparse.ArgumentTypeError(f"no such file {text}")
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"{text} is a folder, expected a file")
    if not os.access(path, os.R_OK):
        raise argparse.ArgumentTypeError(f"{text} is not readable")
    return text


def check_path(kind, text: str, flag: str) -> str:
    """``kind(text)`` (one of the path types above) past argparse: a ValueError naming
    ``flag`` instead of an ArgumentTypeError."""
    try:
        return kind(text)
    except argparse.ArgumentTypeError as e:
        raise ValueError(f"{flag}: {e}") from None
