"""Values held per wall body (and per box corner), in one of two layouts that share one
arithmetic, so that every wall term is written once.

The wall terms of an effect are per particle and per wall body: B values of N particles.
``lists`` holds them as B arrays of shape (N,), one per body; ``axis`` as one (B, N)
array, sums over the bodies being reductions over axis 0.  They are the same maths (float64
rates and gradients agree to 1e-12), but XLA:CPU compiles them differently: the lists fuse
into fewer loops forward, the body axis has far fewer (and cheaper) loops in reverse mode
(docs/walls.md has the side-by-side figures).  ``walls.body_axis`` picks the layout.

A :class:`PerBody` combines elementwise with another of the same layout, with a
per-particle (N,) array (broadcast over the bodies) or with a scalar.  :class:`PerCorner`
is the same for the box corners (pairs of perpendicular planes, :func:`corner_pairs`).
"""
from __future__ import annotations

import operator

import jax.numpy as jnp
import numpy as np

LAYOUTS = ("lists", "axis")


class _PerItem:
    """B (or C) values of N particles: ``items`` a tuple of (N,) arrays, or ``stack`` one
    (B, N) array."""

    __slots__ = ("items", "stack")
    __array_priority__ = 1000            # numpy and jax defer to our reflected operators

    def __init__(self, items=None, stack=None):
        self.items = None if items is None else tuple(items)
        self.stack = stack

    # ------------------------------------------------------------ construction
    @classmethod
    def from_columns(cls, a, layout: str, *index):
        """From an (N, B, ...) array: column b holds body b; ``index`` picks the trailing entry
        (e.g. the component k of (N, B, D) normals).  Each body's values are sliced straight
        from ``a``: a slice of a slice (``a[:, :, k]`` then ``[:, b]``) made XLA:CPU fuse the
        wall terms into ~40 more loops and run the 2D dam break's step 1.3x slower."""
        if layout == "axis":
            return cls(stack=a[(slice(None), slice(None)) + index].T)
        return cls(items=[a[(slice(None), b) + index] for b in range(a.shape[1])])

    def _new(self, items=None, stack=None):
        return type(self)(items=items, stack=stack)

    @property
    def layout(self) -> str:
        return "axis" if self.stack is not None else "lists"

    def __len__(self):
        return self.stack.shape[0] if self.stack is not None else len(self.items)

    # ------------------------------------------------------------ arithmetic
    def _binary(self, other, op, reflected=False):
        f = (lambda a, b: op(b, a)) if reflected else op
        if isinstance(other, _PerItem):
            if type(other) is not type(self) or other.layout != self.layout:
                raise TypeError(f"cannot combine a {type(self).__name__} ({self.layout}) with a "
                                f"{type(other).__name__} ({other.layout})")
            if self.stack is not None:
                return self._new(stack=f(self.stack, other.stack))
            return self._new(items=[f(a, b) for a, b in zip(self.items, other.items)])
        if self.stack is not None:
            return self._new(stack=f(self.stack, other))
        return self._new(items=[f(a, other) for a in self.items])

    def __add__(self, o): return self._binary(o, operator.add)
    def __radd__(self, o): return self._binary(o, operator.add, True)
    def __sub__(self, o): return self._binary(o, operator.sub)
    def __rsub__(self, o): return self._binary(o, operator.sub, True)
    def __mul__(self, o): return self._binary(o, operator.mul)
    def __rmul__(self, o): return self._binary(o, operator.mul, True)
    def __truediv__(self, o): return self._binary(o, operator.truediv)
    def __rtruediv__(self, o): return self._binary(o, operator.truediv, True)
    def __pow__(self, o): return self._binary(o, operator.pow)

    def __neg__(self):
        if self.stack is not None:
            return self._new(stack=-self.stack)
        return self._new(items=[-a for a in self.items])

    def map(self, fn):
        """``fn`` applied to the values (elementwise functions only)."""
        if self.stack is not None:
            return self._new(stack=fn(self.stack))
        return self._new(items=[fn(a) for a in self.items])

    # ------------------------------------------------------------ reductions
    def total(self):
        """The sum over the bodies (corners), (N,)."""
        if self.stack is not None:
            return jnp.sum(self.stack, axis=0)
        return sum(self.items)

    def item(self, k):
        """The values of body (corner) k, (N,)."""
        return self.stack[k] if self.stack is not None else self.items[k]


def minimum(a, b):
    """Elementwise minimum of per-body values (either argument may be a scalar or (N,) array)."""
    return _elementwise(jnp.minimum, a, b)


def maximum(a, b):
    """Elementwise maximum of per-body values."""
    return _elementwise(jnp.maximum, a, b)


def _elementwise(fn, a, b):
    if isinstance(a, _PerItem):
        return a._binary(b, fn)
    if isinstance(b, _PerItem):
        return b._binary(a, fn, reflected=True)
    return fn(a, b)


class PerBody(_PerItem):
    """Values of N particles for each of B wall bodies (see the module docstring)."""

    def columns(self, bodies=None):
        """The values of ``bodies`` (default all) as an (N, R) array."""
        bodies = range(len(self)) if bodies is None else bodies
        if self.stack is not None:
            return self.stack[np.asarray(list(bodies), np.int32)].T
        return jnp.stack([self.items[b] for b in bodies], axis=1)

    def at_corners(self, corners, end: int) -> "PerCorner":
        """The values of each corner's first (``end`` 0) or second (1) body."""
        idx = [c[end] for c in corners]
        if self.stack is not None:
            return PerCorner(stack=jnp.stack([self.stack[b] for b in idx]))
        return PerCorner(items=[self.items[b] for b in idx])

    def deduct_at_corners(self, corners, first: "PerCorner", second: "PerCorner") -> "PerBody":
        """These values less each corner's ``first`` on its first body and ``second`` on its
        second: the box-corner corrections of a wall term, booked to the body whose normal
        they act along."""
        if self.stack is not None:
            n = len(self)
            return self._new(stack=self.stack - (_to_bodies(first.stack, [c[0] for c in corners], n)
                                                 + _to_bodies(second.stack, [c[1] for c in corners], n)))
        items = list(self.items)
        for c, (b1, b2) in enumerate(corners):
            items[b1] = items[b1] - first.items[c]
            items[b2] = items[b2] - second.items[c]
        return self._new(items=items)


class PerCorner(_PerItem):
    """Values of N particles for each of C box corners (see :func:`corner_pairs`)."""

    def deduct_from(self, x, *more: "PerCorner"):
        """x less the sum over the corners of these values (and of ``more``'s), (N,)."""
        if self.stack is not None:
            total = self.stack
            for m in more:
                total = total + m.stack
            return x - jnp.sum(total, axis=0)
        for c in range(len(self.items)):
            x = x - self.items[c]
            for m in more:
                x = x - m.items[c]
        return x

    def add_to(self, x):
        """x plus the sum over the corners, (N,)."""
        if self.stack is not None:
            return x + jnp.sum(self.stack, axis=0)
        for a in self.items:
            x = x + a
        return x


def _to_bodies(q, idx, n_body):
    """(C, N) corner values added onto the bodies ``idx`` (C,) -> (B, N)."""
    rows = [jnp.zeros_like(q[0])] * n_body
    for c, b in enumerate(idx):
        rows[b] = rows[b] + q[c]
    return jnp.stack(rows, 0)


def vector_total(vector):
    """(N, D) per-particle sum over the bodies of a per-body vector (a list of D PerBody)."""
    return jnp.stack([v.total() for v in vector], -1)


def vector_columns(vector, bodies):
    """(N, R, D): the per-body vector (a list of D PerBody) of the bodies ``bodies``."""
    bodies = list(bodies)
    if not bodies:
        n = vector[0].item(0).shape[0]
        return jnp.zeros((n, 0, len(vector)), vector[0].item(0).dtype)
    if vector[0].stack is not None:
        idx = jnp.asarray(bodies)
        return jnp.transpose(jnp.stack([v.stack[idx] for v in vector], -1), (1, 0, 2))
    return jnp.stack([jnp.stack([v.items[b] for v in vector], -1) for b in bodies], 1)


def vector_from_array(a, layout: str):
    """A per-body vector (a list of D PerBody) from an (N, B, D) array."""
    return [PerBody.from_columns(a, layout, k) for k in range(a.shape[2])]
