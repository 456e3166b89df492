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

__all__ = [
    "check_finite",
    "check_int",
    "check_real",
    "check_static_reals",
    "check_steps_per_period",
    "is_concrete",
]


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


def check_static_reals(*specs) -> dict:
    """Concrete (static) non-negative reals, by name: ``specs`` are ``(name, value, strict)``
    triples (``strict``: > 0, else >= 0). Returns ``{name: float}``.

    A traced value is refused: these settings shape a compiled program.
    """
    vals = {}
    for name, value, strict in specs:
        if not is_concrete(value):
            raise ValueError(f"{name} must be a concrete number (static), not traced")
        vals[name] = check_real(name, value, 0, strict=strict)
    return vals


def check_steps_per_period(period: float, dt, default: int) -> int:
    """The Runge-Kutta steps per period of a step bound ``dt`` in (0, period] s: the fewest
    steps of at most ``dt`` (``dt`` None: ``default`` steps)."""
    dt = period / default if dt is None else dt
    dt = check_real("dt", dt, 0, strict=True)
    if dt is None or dt > period:
        raise ValueError(f"dt must be a concrete number in (0, period] s, got {dt}")
    return max(1, math.ceil(period / dt - 1e-9))
