"""Input checks of :func:`ojax.shortest_path`: Python-level checks of static arguments
and of shapes and dtypes (:func:`count`, :func:`grid_point_meta`), and the checks that
need values: small jitted reductions on the device, in one executable dispatched before
the search, whose flags are copied to the host while the search runs."""

from __future__ import annotations

import functools
import operator

import jax
import jax.numpy as jnp
import numpy as np

__all__ = [
    "NEGATIVE_COST",
    "check_flags",
    "concrete",
    "count",
    "grid_point_meta",
    "out_of_grid",
    "outside_host",
]


def count(name: str, value, minimum: int) -> int:
    """``value`` as a Python int, for a static integer argument ``name``.

    Accepts Python ints, NumPy integers and concrete 0-d integer arrays; rejects bools,
    floats (also integral ones such as 3.0), traced values and anything else, and values
    below ``minimum``, with a ValueError naming ``name`` and its valid range.
    """
    valid = f"{name} must be an integer >= {minimum} (valid range [{minimum}, inf))"
    if isinstance(value, bool | np.bool_) or getattr(value, "dtype", None) == np.bool_:
        raise ValueError(f"{valid}, got the bool {value!r}")
    try:
        v = operator.index(value)
    except TypeError:  # floats, tracers, arrays of more than one element, ...
        raise ValueError(f"{valid}, got {value!r} of type {type(value).__name__}") from None
    if v < minimum:
        raise ValueError(f"{valid}, got {v}")
    return v


def grid_point_meta(name: str, shape, dtype, ndim: int) -> None:
    """Static check of a grid point ``name`` (start or goal) from its shape and dtype only
    (so it applies to traced points too): an (ndim,) integer array."""
    if tuple(shape) != (ndim,) or not np.issubdtype(dtype, np.integer):
        raise ValueError(
            f"{name} must be an int array of shape ({ndim},) (grid indices), "
            f"got {np.dtype(dtype)} {tuple(shape)}"
        )


@jax.jit
def _any_negative_or_nan(c):
    # two float reductions (vectorized) instead of a boolean one: the sum is NaN iff a
    # cost is NaN or both +inf and -inf occur, and -inf is caught by the minimum
    return (jnp.min(c, initial=jnp.inf) < 0) | jnp.isnan(jnp.sum(c))


@jax.jit
def _any_nan(h):
    return jnp.any(jnp.isnan(h))


@functools.partial(jax.jit, static_argnums=1)
def _outside(p, shape):
    return jnp.any((p < 0) | (p >= jnp.asarray(shape)))


def outside_host(p: np.ndarray, shape) -> bool:
    """Whether a host grid point lies outside ``[0, shape)`` (the host twin of
    :func:`_outside`)."""
    return bool(np.any(p < 0) or np.any(p >= np.asarray(shape)))


NEGATIVE_COST = "edge_cost must be >= 0 or inf (valid range [0, inf]); got negative/NaN"


def out_of_grid(name, p, shape):
    return lambda: f"{name} must lie in the grid [0, {tuple(shape)}), got {np.asarray(p)}"


def concrete(x) -> np.ndarray | None:
    """NumPy value of ``x`` when it is concrete (not traced), else None."""
    if isinstance(x, jax.core.Tracer):
        return None
    try:
        return np.asarray(x)
    except Exception:  # noqa: BLE001 - any non-materialisable value is "traced"
        return None


def _flag(kind, x) -> jax.Array:
    """One input check of the public call, as a device bool: ``"cost"`` (negative or NaN),
    ``"nan"`` (a NaN heuristic) or ``("outside", grid shape)`` (a grid point)."""
    if kind == "cost":
        return _any_negative_or_nan(x)
    if kind == "nan":
        return _any_nan(x)
    return _outside(x, kind[1])  # ("outside", grid shape)


@functools.partial(jax.jit, static_argnums=0)
def check_flags(kinds, operands):
    """The public call's input checks in one executable: (len(kinds),) bool flags."""
    return jnp.stack([_flag(k, x) for k, x in zip(kinds, operands, strict=True)])
