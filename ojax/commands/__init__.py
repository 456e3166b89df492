"""Subcommands of the ``ojax`` console script (see :mod:`ojax.cli`)."""
