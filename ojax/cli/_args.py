"""Argument types shared by the subcommands (argparse turns their errors into exit 2)."""

from __future__ import annotations

import argparse
import math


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
