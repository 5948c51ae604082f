"""Gradient estimators of the design loss that need no reverse mode: central differences of
the (ensemble) loss along every design variable, all points in one vmapped call (or spread
over devices, :mod:`sphjax.parallel`)."""
from __future__ import annotations

import jax
import jax.numpy as jnp

from sphjax.parallel import map_members


def central_difference_fn(fun, step: dict, lower: dict, upper: dict, valid=None, batch: int | None = None,
                          mesh=None):
    """Central differences of ``fun`` along every component of its argument at the
    2 P + 1 points (the centre, then +step and -step along each of the P components),
    all in one vmapped call, or ``batch`` at a time.

    Args:
      fun: a pure, vmappable ``variables -> (value, aux)``, variables a dict of arrays and
        value a scalar.
      step, lower, upper: dicts with the keys of ``variables`` (values broadcast to their
        shapes): the step and the bounds; a point is clipped to its bounds, so the
        difference is one-sided at a bound (and zero where lower == upper).
      valid: optional ``aux -> bool`` (traced), whether a point's value can be used (e.g.
        its rollout stayed clean).  Along a component with one bad side the difference is
        one-sided from the centre (the good side against the centre); with both sides bad
        that component of the gradient is 0.  The centre itself is not checked here (the
        caller decides what a bad centre means).
      batch: None: every point in one vmapped call; k: ``jax.lax.map`` over the points, k
        of them vmapped at a time (1: one after another, compiled once).  The same values
        either way, up to the rounding of a vmapped against a plain evaluation.
      mesh: a :func:`sphjax.parallel.members_mesh`: the points are spread over its devices
        (``batch`` then counts the points per call on each device); None: one device.

    Returns:
      ``variables -> (value, aux, grad, aux_all)``: value and aux at ``variables``, the
      gradient (a dict like ``variables``) and aux at every point (leading axis 2 P + 1).
    """
    from jax.flatten_util import ravel_pytree

    def fd(variables):
        x, unravel = ravel_pytree(variables)
        flat = lambda d: ravel_pytree({k: jnp.broadcast_to(jnp.asarray(d[k], x.dtype), jnp.shape(variables[k]))
                                       for k in variables})[0]
        s, lo, hi = flat(step), flat(lower), flat(upper)
        up, down = jnp.minimum(x + s, hi) - x, x - jnp.maximum(x - s, lo)
        eye = jnp.eye(x.size, dtype=x.dtype)
        points = jnp.concatenate([x[None], x + eye * up[:, None], x - eye * down[:, None]])
        values, aux = map_members(lambda xi: fun(unravel(xi)), mesh, batch)(points)
        n = x.size
        centre, plus, minus = values[0], values[1:n + 1], values[n + 1:]
        if valid is None:
            ok_p = ok_m = jnp.ones((n,), bool)
        else:
            ok = jax.vmap(valid)(aux) & jnp.isfinite(values)
            ok_p, ok_m = ok[1:n + 1], ok[n + 1:]
        # each side's reach: 0 where it is bad, so the difference falls back on the centre
        reach_p, reach_m = jnp.where(ok_p, up, 0.0), jnp.where(ok_m, down, 0.0)
        span = reach_p + reach_m
        top = jnp.where(ok_p, plus, centre)
        bottom = jnp.where(ok_m, minus, centre)
        g = jnp.where(span > 0, (top - bottom) / jnp.where(span > 0, span, 1), 0.0)
        return centre, jax.tree.map(lambda a: a[0], aux), unravel(g), aux
    return fd
