"""Argument checks of the swim room's public functions, at the boundary.

Python-level only: static arguments (integers, floats of a configuration) always, array
values only when they are concrete (not traced), so that a jitted caller pays nothing.
Every error is a ValueError whose message names the argument and its valid range.
"""

from __future__ import annotations

import math
import operator

import jax
import numpy as np

__all__ = ["check_finite", "check_int", "check_real", "is_concrete"]


def is_concrete(x) -> bool:
    """Whether ``x`` has a value now (not a tracer of jit, vmap or grad)."""
    return not isinstance(x, jax.core.Tracer)


def check_int(name: str, value, minimum: int) -> int:
    """``value`` as a Python int: an int, NumPy integer or concrete 0-d integer array
    (not a bool, not a float even if integral) >= ``minimum``."""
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


def check_real(name: str, value, low: float = -math.inf, *, strict: bool = False):
    """A finite real scalar >= ``low`` (> ``low`` if ``strict``), returned as a float when
    concrete; a traced value passes unchecked (None)."""
    valid = f"{name} must be a finite real number in {'(' if strict else '['}{low}, inf)"
    if not is_concrete(value):
        return None
    if isinstance(value, bool | np.bool_) or getattr(value, "dtype", None) == np.bool_:
        raise ValueError(f"{valid}, got the bool {value!r}")
    try:
        arr = np.asarray(value)
    except Exception:  # noqa: BLE001 - anything not an array is a bad value
        raise ValueError(f"{valid}, got {value!r}") from None
    if arr.shape != () or not (
        np.issubdtype(arr.dtype, np.floating) or np.issubdtype(arr.dtype, np.integer)
    ):
        raise ValueError(f"{valid} (a scalar), got {arr.dtype} {arr.shape}")
    v = float(arr)
    if not (math.isfinite(v) and (v > low if strict else v >= low)):
        raise ValueError(f"{valid}, got {v}")
    return v


def check_finite(name: str, x, shape: str = "") -> None:
    """A real array without NaN or inf, when concrete (a traced one passes unchecked)."""
    if not is_concrete(x) or x is None:
        return
    arr = np.asarray(x)
    if not (np.issubdtype(arr.dtype, np.floating) or np.issubdtype(arr.dtype, np.integer)):
        raise ValueError(f"{name} must be a real array{shape}, got dtype {arr.dtype}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite (no NaN or inf){shape}")
