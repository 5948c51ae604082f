"""What an effect is: a physics term of the step, built from its own config section, with
hooks that return its terms for one pair (vectorised over the pairs), for each particle, and
against the walls.  The step is composed at trace time from the effects a scene lists, so an
effect that is not listed is never traced.

The hooks (every one optional; the defaults contribute nothing):

* ``pair(ctx: PairContext)`` -> {quantity: (to_i, to_j)}: per-pair terms, reduced onto both
  ends of every pair (the ``half`` pair list holds each pair once);
* ``particle(ctx: ParticleContext)`` -> {quantity: (N, ...)}: per-particle terms;
* ``wall(ctx: WallContext)`` -> {"acceleration": per-body vector, "density_rate": (N,), ...}:
  the terms against every wall body (:mod:`sphjax.effects.walls.context`);
* ``after_pairs(ctx: ParticleContext, reduced, own)`` -> {quantity: (N, ...)}: terms that are a
  per-particle map of reduced pair sums (``reduced``: this effect's own pair sums of the
  quantities in ``own_reduced``, and every by-product quantity summed over all effects;
  ``own``: what this effect's ``particle`` and ``wall`` returned besides rates).  The wall
  terms are evaluated for the particles within the cutoff of some wall only (every other
  particle's are zero); an effect whose ``wall`` returned by-products has its
  ``after_pairs`` evaluated for those particles too, so its terms there must be wall terms;
* ``kinematics(time)`` -> {wall name: state}: the state of walls the effect moves, at ``time``
  (``Params.moving``);
* ``constrain(scene, params, position, velocity, walls_fn)`` -> (position, velocity): a
  projection after the drift;
* ``shift_pair(ctx)``, ``shift_wall(ctx)``, ``shift_limit(shift)``: a position shift applied
  after the step, for effects that declare ``shifts = True`` (particle shifting).

Quantities are ``acceleration`` (N, D) in m/s^2 and ``density_rate`` (N,) in kg/m^3/s; any
other key is a by-product (e.g. a pair sum that ``after_pairs`` reads).
"""
from __future__ import annotations

import dataclasses
from functools import cached_property
from typing import ClassVar

import jax
import jax.numpy as jnp

QUANTITIES = ("acceleration", "density_rate")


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
    the kernel of quantity q, so that grad_i W = grad_over_r * dx.  ``h``, ``c0``, ``dim``:
    the scene's smoothing length (m), sound speed (m/s) and dimension.  All per-pair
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

    @property
    def h(self) -> float:
        return self.scene.smoothing_length

    @property
    def c0(self) -> float:
        return self.scene.sound_speed

    @property
    def dim(self) -> int:
        return self.scene.dim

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
class ParticleContext:
    """What per-particle terms read: the scene, the params, the particles' fields
    (``position``, ``velocity``, ``density``, ``pressure``, ``mass``; (N, D) or (N,)) and
    ``walls``, every effect's wall terms with the context they were computed in
    (:class:`sphjax.rates.WallTerms`; None without walls)."""

    scene: object
    params: object
    fields: dict
    walls: object = None

    @property
    def position(self):
        return self.fields["position"]

    @property
    def velocity(self):
        return self.fields["velocity"]

    @property
    def density(self):
        return self.fields["density"]

    @property
    def mass(self):
        return self.fields["mass"]

    def of(self, wall_terms) -> "ParticleContext":
        """This context for the particles the wall terms ``wall_terms`` were evaluated for
        (those near a wall, :meth:`sphjax.rates.WallTerms.of_these`), without ``walls``."""
        return ParticleContext(self.scene, self.params, {k: wall_terms.of_these(v) for k, v in self.fields.items()})


@dataclasses.dataclass(frozen=True)
class Effect:
    """Base class of the physics terms (the hooks are listed in the module docstring).

    Class attributes:
      name: the name a scene's ``effects`` list gives it.
      section: the config section it is built from (an attribute of
        :class:`~sphjax.config.SceneConfig`), or None.
      shifts: it moves particles after the step (``shift_*`` hooks).
    Instance attribute:
      own_reduced: quantities of its own pair terms that ``after_pairs`` reads, reduced
        apart from the other effects' terms.
    """

    name: ClassVar[str] = "effect"
    section: ClassVar[str | None] = None
    shifts: ClassVar[bool] = False

    @classmethod
    def from_scene(cls, scene) -> "Effect":
        """The effect configured for ``scene``: by default from its config section's fields
        (which must be the effect's fields), else with no fields."""
        if cls.section is None:
            return cls()
        return cls(**getattr(scene.config, cls.section).model_dump())

    @property
    def own_reduced(self) -> tuple:
        return ()

    def wall_keys(self) -> dict:
        """The ghost sums the ``wall`` hook reads: kernel quantity -> table row keys
        (:data:`sphjax.effects.walls.tables.ROW_KEYS`), gathered once for all effects."""
        return {}

    def pair(self, ctx: PairContext) -> dict:
        return {}

    def particle(self, ctx: ParticleContext) -> dict:
        return {}

    def wall(self, ctx) -> dict:
        return {}

    def after_pairs(self, ctx: ParticleContext, reduced: dict, own: dict) -> dict:
        return {}

    def kinematics(self, time) -> dict:
        return {}

    def constrain(self, scene, params, position, velocity, walls_fn):
        return position, velocity


def antisymmetric(term, m_i, m_j):
    """Pair term T_ij with a_i += m_j T and a_j -= m_i T (momentum-conserving)."""
    return m_j[:, None] * term, -m_i[:, None] * term
