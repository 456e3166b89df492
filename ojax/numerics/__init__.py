"""Generic numerics used by the models, with no robot in them.

Why a room of its own: a safeguarded scalar root finder with implicit-function-theorem
derivatives is useful beyond Eq. 12 (the crawl body's bending), and keeping it robot-free
keeps it reusable and testable on its own.
"""

from ojax.numerics.rootfind import RootResult, bracketed_root

__all__ = ["RootResult", "bracketed_root"]
