"""A bracketed scalar root finder with implicit-function-theorem derivatives.

:func:`bracketed_root` solves ``f(x, *args) = 0`` for ``x`` in ``[lo, hi]`` by a
safeguarded Newton method (Newton steps that leave the current sign-change bracket, or
do not shrink it fast enough, are replaced by bisection; "rtsafe"). The number of
iterations is bounded (``max_iter``), the loop is a ``lax.while_loop`` so it is jit- and
vmap-able, and failure (no sign change on the bracket, or no convergence) is reported in
the ``converged`` mask instead of a NaN.

Derivatives do not flow through the iterations: a ``jax.custom_jvp`` rule applies the
implicit function theorem at the returned root,

    dx/dargs = -(df/dargs) / (df/dx),

so forward and reverse mode (``jax.grad``) give the exact derivative of the root at the
cost of one extra evaluation of ``f``. Where the root did not converge the tangent is 0.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from typing import NamedTuple

import jax
import jax.numpy as jnp


class RootResult(NamedTuple):
    """Result of :func:`bracketed_root` (all arrays have the batch shape of the inputs).

    Attributes:
        x: the root (same units as ``lo``/``hi``); the clipped initial guess where not
            converged.
        converged: True where a sign change was bracketed and the bracket shrank below
            the tolerance within ``max_iter`` iterations.
        n_iter: iterations used (int32).
        residual: ``f(x, *args)`` at the returned ``x``.
    """

    x: jax.Array
    converged: jax.Array
    n_iter: jax.Array
    residual: jax.Array


def _default_xtol(dtype) -> float:
    return float(64 * jnp.finfo(dtype).eps)


@partial(jax.jit, static_argnums=(0, 5, 6))
def _solve(f, lo, hi, x0, args, xtol, max_iter):
    """The safeguarded Newton iteration (no derivative rule; see bracketed_root).

    Compiled once per ``f``, tolerance, bound and argument shapes: an eager call of
    :func:`bracketed_root` reuses the program instead of compiling its loop again."""
    dfdx = jax.grad(lambda x: f(x, *args))
    f_lo = f(lo, *args)
    f_hi = f(hi, *args)
    bracketed = (jnp.sign(f_lo) * jnp.sign(f_hi)) <= 0
    # Orient the bracket so that f(xl) <= 0 <= f(xh).
    swap = f_lo > 0
    xl = jnp.where(swap, hi, lo)
    xh = jnp.where(swap, lo, hi)
    x = jnp.clip(x0, jnp.minimum(lo, hi), jnp.maximum(lo, hi))
    width = jnp.abs(hi - lo)
    tol = xtol * (1.0 + jnp.abs(x))

    def cond(state):
        x, xl, xh, dx_old, it, done = state
        return (~done) & (it < max_iter)

    def body(state):
        x, xl, xh, dx_old, it, done = state
        fx = f(x, *args)
        d = dfdx(x)
        # Shrink the bracket with the sign of f at the current iterate.
        xl = jnp.where(fx < 0, x, xl)
        xh = jnp.where(fx > 0, x, xh)
        safe_d = jnp.where(d == 0, 1.0, d)
        x_newton = x - fx / safe_d
        inside = (x_newton - xl) * (x_newton - xh) < 0
        fast = jnp.abs(fx / safe_d) < 0.5 * jnp.abs(dx_old)
        tiny = (d != 0) & (jnp.abs(fx / safe_d) <= tol)  # Newton has converged
        use_newton = (inside & fast & (d != 0)) | tiny
        x_bis = 0.5 * (xl + xh)
        x_new = jnp.where(use_newton, x_newton, x_bis)
        dx = jnp.abs(x_new - x)
        done = (dx <= tol) | (fx == 0) | (jnp.abs(xh - xl) <= tol)
        x_new = jnp.where(fx == 0, x, x_new)
        return x_new, xl, xh, dx, it + 1, done

    state0 = (x, xl, xh, 2.0 * width + 1.0, jnp.int32(0), ~bracketed)
    x, xl, xh, _, it, done = jax.lax.while_loop(cond, body, state0)
    converged = bracketed & done
    x = jnp.where(bracketed, x, jnp.clip(x0, jnp.minimum(lo, hi), jnp.maximum(lo, hi)))
    return x, converged, it


@partial(jax.custom_jvp, nondiff_argnums=(0, 5, 6))
def _root(f, lo, hi, x0, args, xtol, max_iter):
    x, converged, it = _solve(f, lo, hi, x0, args, xtol, max_iter)
    return x, converged.astype(x.dtype), it.astype(x.dtype)


@_root.defjvp
def _root_jvp(f, xtol, max_iter, primals, tangents):
    lo, hi, x0, args = primals
    _, _, _, args_dot = tangents
    x, conv, it = _root(f, lo, hi, x0, args, xtol, max_iter)
    fx_x = jax.grad(lambda x_: f(x_, *args))(x)
    _, f_dot = jax.jvp(lambda a: f(x, *a), (args,), (args_dot,))
    ok = (conv > 0) & (fx_x != 0)
    x_dot = jnp.where(ok, -f_dot / jnp.where(fx_x == 0, 1.0, fx_x), 0.0)
    return (x, conv, it), (x_dot, jnp.zeros_like(conv), jnp.zeros_like(it))


def bracketed_root(
    f: Callable[..., jax.Array],
    lo,
    hi,
    args: tuple = (),
    *,
    x0=None,
    xtol: float | None = None,
    max_iter: int = 60,
) -> RootResult:
    """Solve the scalar equation ``f(x, *args) = 0`` on the bracket ``[lo, hi]``.

    Safeguarded Newton / bisection with at most ``max_iter`` iterations; derivatives of
    the root with respect to ``args`` (not ``lo``, ``hi``, ``x0``) by the implicit
    function theorem. Scalar per call: use ``jax.vmap`` for batches.

    Arguments:
        f: scalar function ``f(x, *args) -> ()``, differentiable in ``x`` and ``args``.
            Must be a hashable callable (a module-level function, not a fresh lambda per
            call, to avoid recompiles).
        lo, hi: bracket ends (scalars); ``f(lo)`` and ``f(hi)`` must differ in sign.
        args: tuple of array arguments (a pytree) of ``f``.
        x0: initial guess (default: the bracket midpoint); clipped to the bracket.
        xtol: absolute/relative step tolerance (default ``64 * eps`` of the dtype).
        max_iter: iteration bound.

    Returns:
        :class:`RootResult`.

    Example:
        >>> import jax.numpy as jnp
        >>> def f(x, c):
        ...     return x**2 - c
        >>> r = bracketed_root(f, 0.0, 2.0, (jnp.float32(2.0),))
        >>> bool(r.converged), round(float(r.x), 5)
        (True, 1.41421)
    """
    lo = jnp.asarray(lo)
    hi = jnp.asarray(hi)
    dtype = jnp.result_type(lo, hi, *jax.tree_util.tree_leaves(args))
    if not jnp.issubdtype(dtype, jnp.floating):
        dtype = jnp.float32
    lo = lo.astype(dtype)
    hi = hi.astype(dtype)
    x0 = 0.5 * (lo + hi) if x0 is None else jnp.asarray(x0, dtype)
    if xtol is None:
        xtol = _default_xtol(dtype)
    args = jax.tree_util.tree_map(lambda a: jnp.asarray(a, dtype), tuple(args))
    x, conv, it = _root(f, lo, hi, x0, args, float(xtol), int(max_iter))
    return RootResult(x, conv > 0, it.astype(jnp.int32), f(x, *args))
