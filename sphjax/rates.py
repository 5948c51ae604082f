"""The right-hand side of the step: the effects a scene lists, composed at trace time into
each particle's acceleration and density rate.

Per evaluation: the walls' geometry, the density (summation, or the evolved one) and
pressure; every effect's wall terms (one :class:`~sphjax.effects.walls.context.WallContext`
for all), pair terms (one :class:`~sphjax.effects.base.PairContext` per stored pair set,
summed per pair and reduced once) and per-particle terms; then the terms that map reduced
pair sums (``after_pairs``).  An effect that is not listed is never traced.
"""
from __future__ import annotations

import dataclasses
from collections import defaultdict

import jax
import jax.numpy as jnp

from sphjax.effects.base import QUANTITIES, PairContext, ParticleContext
from sphjax.effects.walls.bodies import vector_columns, vector_total
from sphjax.effects.walls.context import WallContext
from sphjax.effects.walls.geometry import wall_geometry
from sphjax.effects.walls.tables import cut_fraction


class WallTerms:
    """Every effect's wall terms, added up per body in effect order.

    With ``index`` the terms were evaluated for the particles near some wall only (their
    storage indices, (C,), padded with N); the totals are scattered back to all N particles,
    every other particle's terms being zero.

    Attributes:
      context: the :class:`WallContext` they were computed in (of the C particles with
        ``index``).
      acceleration: a per-body vector (a list of D PerBody), m/s^2, or None (of the C
        particles with ``index``).
      density_rate: (N,) kg/m^3/s, or None.
      by_effect: effect name -> what its ``wall`` hook returned besides the rates (of the C
        particles with ``index``).
      index, n: the particles the terms are of ((C,) int32, or None: all N), and N.
    """

    def __init__(self, context: WallContext, effects, index=None, n: int | None = None):
        self.context = context
        self.index = index
        self.n = context.velocity.shape[0] if n is None else n
        self.acceleration = None
        self._density_rate = None
        self.by_effect = {}
        for eff in effects:
            with jax.named_scope(f"effect.{eff.name}"):
                out = dict(eff.wall(context))
            acc, drho = out.pop("acceleration", None), out.pop("density_rate", None)
            if acc is not None:
                self.acceleration = acc if self.acceleration is None else [a + b for a, b in
                                                                           zip(self.acceleration, acc)]
            if drho is not None:
                self._density_rate = drho if self._density_rate is None else self._density_rate + drho
            self.by_effect[eff.name] = out

    def to_all(self, a):
        """(C, ...) values of the terms' particles -> (N, ...), zero for every other particle."""
        if self.index is None:
            return a
        return jnp.zeros((self.n,) + a.shape[1:], a.dtype).at[self.index].add(a, mode="drop")

    def of_these(self, a):
        """(N, ...) values -> (C, ...) of the terms' particles."""
        if self.index is None:
            return a
        return a[jnp.minimum(self.index, self.n - 1)]

    @property
    def density_rate(self):
        return None if self._density_rate is None else self.to_all(self._density_rate)

    def acceleration_total(self):
        """(N, D): each particle's wall acceleration, summed over the bodies."""
        if self.acceleration is None:
            v = self.context.velocity
            return jnp.zeros((self.n, v.shape[1]), v.dtype)
        return self.to_all(vector_total(self.acceleration))

    def body_acceleration(self, bodies):
        """(N, R, D): the wall acceleration due to each of the bodies ``bodies``."""
        if self.acceleration is None:
            v = self.context.velocity
            return jnp.zeros((self.n, len(list(bodies)), v.shape[1]), v.dtype)
        return self.to_all(vector_columns(self.acceleration, bodies))


#: the distance (in cutoffs) the by-products of a culled evaluation give the particles far from
#: every wall (finite: a far particle's contact point, position - distance x normal, is its position)
FAR_CUTOFFS = 1.0e6


@dataclasses.dataclass
class RatesAux:
    """By-products of a rate evaluation, for observers and recorders.

    Attributes:
      walls: (distance (N, B) m, normal (N, B, D)), or None without walls.  Evaluated with a
        culled list (``Neighbours.wall_index``), the particles not in it are given the
        distance ``FAR_CUTOFFS`` cutoffs and a zero normal (their wall terms are zero).
      wall_terms: :class:`WallTerms`, or None.
      wall_unsplit_acceleration: (N, D) wall forces with no per-body split (the pressure's
        tangential continuation), m/s^2.
      extra: every other by-product an effect returned (name -> array).
    """

    walls: object
    wall_terms: object
    wall_unsplit_acceleration: object
    extra: dict

    @property
    def wall_acceleration(self):
        """(N, D) each particle's per-body wall terms, summed."""
        return self.wall_terms.acceleration_total()

    def wall_body_acceleration(self, bodies):
        """(N, R, D) the wall terms of the bodies ``bodies``."""
        return self.wall_terms.body_acceleration(bodies)


@dataclasses.dataclass(frozen=True, eq=False)
class RateModel:
    """The rate evaluation of one scene: its effects, the neighbour list's pair layout
    (``format``) and displacement, and the walls' geometry."""

    scene: object
    effects: tuple
    neighbours: object
    geometry: object = None          # (params, position) -> walls; default wall_geometry

    def walls_fn(self, params, position):
        """Distance (N, B) and normal (N, B, D) of every wall body at ``position``."""
        if self.geometry is not None:
            return self.geometry(params, position)
        return wall_geometry(self.scene, params, position)

    @property
    def layout(self) -> str:
        walls = [e for e in self.effects if e.name == "walls"]
        return walls[0].layout if walls else "lists"

    def wall_keys(self) -> dict:
        """Kernel quantity -> every ghost-table key some effect's wall terms read."""
        keys = defaultdict(set)
        for eff in self.effects:
            for q, ks in eff.wall_keys().items():
                keys[q].update(ks)
        return {q: tuple(sorted(ks)) for q, ks in keys.items()}

    def wall_context(self, params, fields, walls):
        """The :class:`WallContext` of one evaluation, or None without wall bodies."""
        if walls is None or walls[0].shape[1] == 0:
            return None
        return WallContext(self.scene, params, fields, walls, self.wall_keys(), self.layout)

    def near_walls(self, walls, size: int, margin: float = 0.0):
        """The particles within ``cutoff + margin`` of some wall body: (index, count).

        ``index`` (size,) int32 holds their storage indices in order, padded with N (the last
        ones left out where ``count`` > ``size``).  Every wall term of a particle beyond the
        cutoff of every wall is zero (the ghosts lie beyond its kernel support), which
        tests/test_walls.py checks.
        """
        near = jnp.min(walls[0], axis=1) < self.scene.cutoff + margin
        n = near.shape[0]
        index = jnp.nonzero(near, size=size, fill_value=n)[0].astype(jnp.int32)
        return index, jnp.sum(near)

    def wall_terms(self, params, fields, walls=None) -> WallTerms | None:
        """Every effect's wall terms at ``fields`` (position, velocity, density, pressure, mass),
        without the terms that need the pair sums (the pressure's tangential continuation of
        the fluid's pressure sum, the stagnation share of the continuity term)."""
        if walls is None and self.scene.walls:
            walls = self.walls_fn(params, fields["position"])
        ctx = self.wall_context(params, fields, walls)
        return None if ctx is None else WallTerms(ctx, self.effects)

    # ------------------------------------------------------------ pairs
    def reduce(self, pairs, contributions, n, trailing):
        """Sum per-pair contributions of one pair set onto particles.

        Args:
          pairs: (i, j, mask) of one set from ``Neighbours.pair_sets()``: ``i=None`` for
            (N, K) rows, else a (P,) pair list.
          contributions: list of (to_i, to_j), each (P,) + trailing; the j ends are used
            by the ``half`` format only (each pair once, reduced at both ends).
          n: number of particles N.
          trailing: shape of one particle's value, () or (F,).

        Returns:
          (N,) + trailing sums.
        """
        i, j, _ = pairs
        to_i = sum(c[0] for c in contributions)
        if i is None:
            # rows: the i end is a dense sum over each particle's row, no scatter
            out = to_i.reshape((n, j.shape[1]) + trailing).sum(axis=1)
            j = j.reshape(-1)
        else:
            out = jax.ops.segment_sum(to_i, i, n)
        if self.neighbours.format == "half":
            out = out + jax.ops.segment_sum(sum(c[1] for c in contributions), j, n)
        return out

    def pair_contexts(self, params, fields, nbrs):
        """One :class:`PairContext` per stored pair set (the rows and the spill list)."""
        return [(pairs, PairContext(self.scene, params, fields, *pairs, self.neighbours.displacement))
                for pairs in nbrs.pair_sets()]

    def summation_density(self, params, position, mass, nbrs, walls):
        """rho_i = sum_j m_j W_ij (self included), renormalised by the wall cut-off."""
        s = self.scene
        with jax.named_scope("density.summation"):
            fields = {"position": position, "mass": mass}
            n = position.shape[0]
            rho = mass * s.kernels["density"].w(0.0, s.smoothing_length, s.dim)
            for pairs, ctx in self.pair_contexts(params, fields, nbrs):
                w = ctx.w("density")
                m_i, m_j = ctx.m
                rho = rho + self.reduce(pairs, [(m_j * w, m_i * w)], n, ())
            if walls is not None:
                rho = rho / jnp.maximum(1.0 - cut_fraction(s, "density", walls[0]), 0.3)
        return rho

    # ------------------------------------------------------------ the rates
    def __call__(self, params, position, velocity, density, mass, nbrs, with_aux: bool = False):
        """Acceleration (N, D), density rate (N,), density and pressure (N,) at one state;
        with ``with_aux`` also a :class:`RatesAux`."""
        s = self.scene
        n = position.shape[0]
        index = getattr(nbrs, "wall_index", None)
        # culled: the walls' geometry and terms of the particles near a wall only (every other
        # one's terms are zero); the summation density reads every particle's walls
        culled = bool(s.walls) and index is not None and s.density_method != "summation"
        take = jnp.minimum(index, n - 1) if culled else None
        near = self.walls_fn(params, position[take]) if culled else None
        walls = self.walls_fn(params, position) if s.walls and not culled else None
        if s.density_method == "summation":
            density = self.summation_density(params, position, mass, nbrs, walls)
        pressure = s.eos.pressure(density)
        fields = {"position": position, "velocity": velocity, "density": density, "pressure": pressure,
                  "mass": mass}
        with jax.named_scope("walls"):
            if culled and near[0].shape[1]:
                near_fields = {k: v[take] for k, v in fields.items()}
                wall_ctx = self.wall_context(params, near_fields, near)
                wall_terms = WallTerms(wall_ctx, self.effects, index, n)
            elif culled:
                wall_ctx = wall_terms = None
            else:
                wall_ctx = self.wall_context(params, fields, walls)
                wall_terms = None if wall_ctx is None else WallTerms(wall_ctx, self.effects)
        pctx = ParticleContext(s, params, fields, wall_terms)
        with jax.named_scope("pairs"):
            contexts = self.pair_contexts(params, fields, nbrs)
        # the quantities an effect's after_pairs reads from its own pair terms are reduced
        # apart; every other pair term is summed per pair and reduced once
        groups = [None] + sorted(e.name for e in self.effects if e.own_reduced)
        pair_terms = {g: [defaultdict(list) for _ in contexts] for g in groups}
        particle_terms = {q: [] for q in QUANTITIES}
        extra, own = {}, {}
        for eff in self.effects:
            with jax.named_scope(f"effect.{eff.name}"):
                for k, (_, ctx) in enumerate(contexts):
                    for q, c in eff.pair(ctx).items():
                        pair_terms[eff.name if q in eff.own_reduced else None][k][q].append(c)
                own[eff.name] = dict(wall_terms.by_effect.get(eff.name, {})) if wall_terms is not None else {}
                for q, c in eff.particle(pctx).items():
                    if q in particle_terms:
                        particle_terms[q].append(c)
                    else:
                        own[eff.name][q] = c
                        extra[q] = c
        reduced, by_group = {}, {}
        with jax.named_scope("reduce"):
            for g in groups:
                part = {}
                for terms, (pairs, _) in zip(pair_terms[g], contexts):
                    for q, t in terms.items():
                        if not t:
                            continue
                        v = self.reduce(pairs, t, n, t[0][0].shape[1:])
                        part[q] = part[q] + v if q in part else v
                by_group[g] = part
                for q, v in part.items():
                    reduced[q] = reduced[q] + v if q in reduced else v
        unsplit = []
        for eff in self.effects:
            seen = {**reduced, **by_group.get(eff.name, {})}
            with jax.named_scope(f"effect.{eff.name}"):
                for q, c in self._after_pairs(eff, pctx, seen, own[eff.name], wall_terms).items():
                    if q in particle_terms:
                        particle_terms[q].append(c)
                    elif q == "wall_acceleration":
                        unsplit.append(c)
                    else:
                        extra[q] = c
        acc = reduced.get("acceleration", jnp.zeros_like(position))
        drho = reduced.get("density_rate", jnp.zeros_like(density))
        acc = acc + sum(particle_terms["acceleration"], jnp.zeros_like(position))
        drho = drho + sum(particle_terms["density_rate"], jnp.zeros_like(density))
        if not with_aux:
            return acc, drho, density, pressure
        if culled:          # every particle's walls for the observers: the unlisted ones far away
            far = jnp.asarray(FAR_CUTOFFS * s.cutoff, position.dtype)
            walls = (jnp.full((n, near[0].shape[1]), far, near[0].dtype).at[index].set(near[0], mode="drop"),
                     jnp.zeros((n, *near[1].shape[1:]), near[1].dtype).at[index].set(near[1], mode="drop"))
        aux = RatesAux(walls=walls, wall_terms=wall_terms,
                       wall_unsplit_acceleration=sum(unsplit) if unsplit else jnp.zeros_like(position), extra=extra)
        return acc, drho, density, pressure, aux

    @staticmethod
    def _after_pairs(eff, pctx, reduced, own, wall_terms):
        """``eff.after_pairs``; where the wall terms are of the particles near a wall only and
        the effect's wall hook returned by-products, it is evaluated for those particles (its
        terms being wall terms, zero elsewhere) and scattered back to all N."""
        if wall_terms is None or wall_terms.index is None or not wall_terms.by_effect.get(eff.name):
            return eff.after_pairs(pctx, reduced, own)
        wall_own = wall_terms.by_effect[eff.name]
        near = {k: (v if k in wall_own else wall_terms.of_these(v)) for k, v in own.items()}
        out = eff.after_pairs(pctx.of(wall_terms), {k: wall_terms.of_these(v) for k, v in reduced.items()}, near)
        return {q: wall_terms.to_all(c) for q, c in out.items()}
