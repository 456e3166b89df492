"""Matplotlib figures that reproduce the paper's (and ojax's own) plots.

Why a room of its own: plotting needs matplotlib and nothing else in ojax does, so figures
are imported only by the command line (:mod:`ojax.cli`) and the scripts in ``experiments/``.
Every module here draws from results that the models compute; none computes a model.
"""
