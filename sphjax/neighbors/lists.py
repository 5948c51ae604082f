"""The neighbour list the step reads: each particle's partners in rows of fixed width, plus a
short spill list, with the counts and the overflow flag of the last rebuild."""
from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np


@dataclasses.dataclass(frozen=True)
class Neighbours:
    """Neighbour rows of N particles, in storage order, plus a short spill list.

    Most partners of particle a sit in row a of ``j``; the few beyond a row's K slots
    (particles with more partners than usual) go to the spill list.  K is chosen near
    the 90th percentile of the partner count, so rows carry little padding.

    Attributes:
      j: (N, K) int32; row a lists partners of particle a.  ``half`` format: each
        unordered pair is stored once (in a row or in the spill list); ``full``: in
        both directions.  Padding entries hold a itself and have mask False.
      mask: (N, K) bool, True for partners within cutoff + skin at the last rebuild.
      spill_i, spill_j: (S,) int32, the pairs that did not fit in their row.
      spill_mask: (S,) bool, True for real entries.
      reference_position: (N, D) positions (m) at the last rebuild.
      n_pairs: () int32, pairs stored at the last rebuild (rows and spill).
      n_spill: () int32, spill entries needed at the last rebuild (may exceed S on overflow).
      max_candidates: () int32, most candidates of one particle at the last rebuild.
      max_partners: () int32, most partners of one particle at the last rebuild.
      overflow: () bool, the candidate or spill capacity was exceeded at some rebuild
        since allocation (the host then re-allocates and re-runs).
      rebuilds: () int32, rebuild counter.
      i: None for rows.  Reference computations may instead pass a complete pair list
        ``i``, ``j``, ``mask`` all (P,) (e.g. :func:`pairs_all`); the spill list is then
        ignored.
      candidate_capacity: static C, candidate slots per particle.
      wall_index: (W,) int32, the particles the walls' terms are evaluated for, in storage
        order, padded with N (every other particle is beyond the cutoff of every wall, so its
        wall terms are zero); None: every particle.  Kept by the step
        (:meth:`sphjax.simulate.Simulation.refresh_wall_index`).
      wall_count: () int32, most particles near a wall at any making of ``wall_index`` since
        allocation (may exceed W on overflow; a re-allocation makes room for it); None with it.
    """

    j: jax.Array
    mask: jax.Array
    spill_i: jax.Array
    spill_j: jax.Array
    spill_mask: jax.Array
    reference_position: jax.Array
    n_pairs: jax.Array
    n_spill: jax.Array
    max_candidates: jax.Array
    max_partners: jax.Array
    overflow: jax.Array
    rebuilds: jax.Array
    i: jax.Array | None = None
    wall_index: jax.Array | None = None
    wall_count: jax.Array | None = None
    candidate_capacity: int = 0

    def replace(self, **kw) -> "Neighbours":
        return dataclasses.replace(self, **kw)

    @property
    def wall_overflow(self) -> bool:
        """On the host: more particles came near a wall than ``wall_index`` has room for."""
        return self.wall_index is not None and int(self.wall_count) > int(self.wall_index.shape[0])

    @property
    def capacity(self) -> int:
        """Stored pair slots: N*K + S for rows, P for a pair list."""
        if self.i is not None:
            return int(self.j.shape[0])
        return int(np.prod(self.j.shape)) + int(self.spill_i.shape[0])

    def pair_sets(self):
        """The stored pairs as [(i, j, mask)]: ``i=None`` marks the (N, K) rows, the
        others are (P,) pair lists."""
        if self.i is not None:
            return [(self.i, self.j, self.mask)]
        return [(None, self.j, self.mask), (self.spill_i, self.spill_j, self.spill_mask)]


jax.tree_util.register_dataclass(
    Neighbours,
    data_fields=["j", "mask", "spill_i", "spill_j", "spill_mask", "reference_position", "n_pairs",
                 "n_spill", "max_candidates", "max_partners", "overflow", "rebuilds", "i", "wall_index",
                 "wall_count"],
    meta_fields=["candidate_capacity"])


def pairs_all(n: int):
    """Every pair i<j of n particles, as (i, j, mask) (P,) arrays, for all-pairs reference results."""
    i, j = np.triu_indices(n, k=1)
    return jnp.asarray(i, jnp.int32), jnp.asarray(j, jnp.int32), jnp.ones(i.size, bool)
