"""What an effect is: a small pure function of (scene, params, particles, pairs) that adds
terms to the particle rates.  Pair terms are written for one pair and vectorised."""
from __future__ import annotations

import dataclasses
from functools import cached_property
from typing import ClassVar

import jax
import jax.numpy as jnp


class PairContext:
    """Per-pair quantities gathered once and shared by all pair effects.

    Pairs come in one of two layouts (chosen by the neighbour list):

    * a pair list: ``i, j, mask`` all (P,), one entry per pair;
    * rows: ``i=None`` and ``j, mask`` (N, K), row ``a`` holding the partners of
      particle ``a``; the pairs are the P = N*K flattened entries (``ctx.i``, ``ctx.j``,
      ``ctx.mask`` are then the flattened (P,) arrays), and the i-end fields are
      broadcasts (no gather).

    Attributes (P pairs, D dims): ``mask`` (P,) bool, ``dx`` (P, D) displacement
    x_i - x_j (minimum image) in m, ``r2`` (P,) m^2, ``r`` (P,) m (floored at
    1e-6 h), ``rho``, ``p``, ``m`` pairs of (P,) arrays (i end, j end), ``v`` a pair
    of (P, D) arrays, ``dv`` (P, D) v_i - v_j.  ``grad_over_r(q)`` gives W'(r)/r for
    the kernel of quantity q, so that grad_i W = grad_over_r * dx.  All per-pair
    arrays are zero-safe on padding (mask False) entries.
    """

    def __init__(self, scene, params, fields, i, j, mask, displacement):
        self.scene, self.params = scene, params
        self.fields = fields
        x = fields["position"]
        n = x.shape[0]
        self.rows = i is None
        if self.rows:
            self.n_rows, self.row_width = j.shape
            i = jnp.broadcast_to(jnp.arange(n, dtype=j.dtype)[:, None], j.shape).reshape(-1)
            j = j.reshape(-1)
            mask = mask.reshape(-1)
        self.i, self.j, self.mask = i, j, mask
        # one gather per field and pair end (packing the fields into one gather was
        # measured slower on XLA:CPU: the packed columns are read with a stride)
        self._ends = {}
        xi, xj = self.gather("position")
        self.dx = jax.vmap(displacement)(xi, xj)
        # explicit component sum: XLA:CPU handles a reduction over a size-D axis poorly
        r2 = self.dx[:, 0] * self.dx[:, 0]
        for d in range(1, self.dx.shape[1]):
            r2 = r2 + self.dx[:, d] * self.dx[:, d]
        self.r2 = r2
        # safe at r = 0 (padding pairs and coincident particles)
        self.r = jnp.sqrt(jnp.maximum(r2, (1e-6 * scene.smoothing_length) ** 2))
        self._grad = {}

    def _end_i(self, a):
        """Values of the per-particle array ``a`` (N, ...) at the i end of every pair."""
        if self.rows:
            k = self.row_width
            return jnp.broadcast_to(a[:, None], (a.shape[0], k) + a.shape[1:]).reshape((-1,) + a.shape[1:])
        return a[self.i]

    def ends(self, a):
        """(a_i, a_j): the per-particle array ``a`` (N, ...) at both ends of every pair,
        each (P, ...).  Prefer this to ``a[ctx.i]``: in the rows layout the i end is a
        broadcast, not a gather."""
        return self._end_i(a), a[self.j]

    def gather(self, name):
        """(a_i, a_j) of the per-particle field ``name``, each (P, ...)."""
        if name not in self._ends:
            self._ends[name] = self.ends(self.fields[name])
        return self._ends[name]

    @cached_property
    def rho(self):
        return self.gather("density")

    @cached_property
    def p(self):
        return self.gather("pressure")

    @cached_property
    def m(self):
        return self.gather("mass")

    @cached_property
    def v(self):
        return self.gather("velocity")

    @cached_property
    def dv(self):
        vi, vj = self.v
        return vi - vj

    def grad_over_r(self, quantity: str):
        """W'(r)/r, (P,), for the kernel that ``quantity`` uses; zero on padding pairs."""
        if quantity not in self._grad:
            k = self.scene.kernels[quantity]
            f = k.grad_over_r(self.r, self.scene.smoothing_length, self.scene.dim)
            self._grad[quantity] = jnp.where(self.mask & (self.r < k.support(self.scene.smoothing_length)), f, 0.0)
        return self._grad[quantity]

    def w(self, quantity: str):
        """W(r), (P,), zero on padding pairs."""
        k = self.scene.kernels[quantity]
        return jnp.where(self.mask, k.w(self.r, self.scene.smoothing_length, self.scene.dim), 0.0)


@dataclasses.dataclass(frozen=True)
class Effect:
    """Base class of physics terms.  Subclasses override any of the hooks:

    * ``pair(ctx)`` -> {quantity: (to_i, to_j)} per-pair contributions
    * ``particle(scene, params, fields, walls)`` -> {quantity: (N, ...) array}
    * ``constrain(scene, params, position, velocity, walls_fn)`` -> (position, velocity)
    * ``after_pairs(scene, params, fields, walls, reduced, own)`` -> {quantity: (N, ...) array},
      called once the pair sums are reduced; ``reduced[name]`` holds the reduced pair
      terms of each effect named in ``reads_reduced`` ({quantity: (N, ...)}), and ``own``
      is what this effect's ``particle`` returned (so work shared by both is done once).  A term that
      is a per-particle linear map of another effect's pair sum belongs here, not in
      ``pair``: applied per pair it costs a gather and a small matrix product per pair.

    Quantities are ``acceleration`` (N, D) in m/s^2 and ``density_rate`` (N,) in kg/m^3/s.
    """

    name: str = "effect"
    reads_reduced: ClassVar[tuple] = ()

    def pair(self, ctx: PairContext) -> dict:
        return {}

    def after_pairs(self, scene, params, fields, walls, reduced, own) -> dict:
        return {}

    def particle(self, scene, params, fields, walls) -> dict:
        return {}

    def constrain(self, scene, params, position, velocity, walls_fn):
        return position, velocity


def antisymmetric(term, m_i, m_j):
    """Pair term T_ij with a_i += m_j T and a_j -= m_i T (momentum-conserving)."""
    return m_j[:, None] * term, -m_i[:, None] * term
