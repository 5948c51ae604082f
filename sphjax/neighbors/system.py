"""The neighbour system of one scene: the static LP grid and capacities policy, allocation on
the host, and the Verlet-skin update inside jit (rebuild, cell reorder, loud overflow)."""
from __future__ import annotations

import dataclasses
import functools

import jax
import jax.numpy as jnp
import numpy as np

from sphjax.neighbors import build as _build
from sphjax.neighbors.capacity import capacities, jittered, split_rows
from sphjax.neighbors.cells import CellGrid
from sphjax.neighbors.lists import Neighbours
from sphjax.state import permute


@dataclasses.dataclass(frozen=True)
class NeighbourSystem:
    """Static neighbour-list builder for one scene.

    Attributes:
      origin: (D,) position of the neighbour box's lower corner, m.
      box: (D,) neighbour box size, m (domain plus a margin on walled axes).
      periodic: per-axis periodicity.
      cutoff: interaction radius (kernel support) R, m.
      skin: Verlet skin, m; the list is rebuilt once a particle has moved skin/2.
      capacity_factor: head-room of allocated buffers over the counts at allocation.
      format: ``half`` (each pair once, reduced at both ends) or ``full`` (every ordered pair).
      reorder: permute the particle state into cell order at every rebuild.
      count_jitter: jitter, in lattice spacings, of a second partner count at allocation
        (see :meth:`allocate`); 0 counts the positions as they are.
      cell_divisions: w, cells per (cutoff + skin): one number for all axes, (w along
        axis 0, w along the other axes), or one per axis.  Finer cells across the rows
        waste fewer candidates and make the half-format rows more even (less padding),
        but split the stencil into more ranges.  The default (1, 3) was the fastest of
        those tried on the 2D and 3D dam breaks.
    """

    origin: tuple
    box: tuple
    periodic: tuple
    cutoff: float
    skin: float
    capacity_factor: float = 1.15
    format: str = "half"
    reorder: bool = True
    cell_divisions: int | tuple = (1, 3)
    count_jitter: float = 0.0

    @classmethod
    def for_scene(cls, scene) -> "NeighbourSystem":
        """The system of a scene: the domain plus, on walled axes, a margin of cutoff + skin."""
        conf = scene.config.neighbours
        lower, upper = np.asarray(scene.lower), np.asarray(scene.upper)
        per = np.asarray(scene.periodic)
        margin = np.where(per, 0.0, scene.cutoff + conf.skin * scene.smoothing_length)
        return cls(origin=tuple((lower - margin).tolist()), box=tuple((upper - lower + 2 * margin).tolist()),
                   periodic=tuple(bool(p) for p in per), cutoff=scene.cutoff,
                   skin=conf.skin * scene.smoothing_length, capacity_factor=conf.capacity_factor,
                   format=conf.format, reorder=conf.reorder, count_jitter=conf.count_jitter)

    @property
    def radius(self) -> float:
        """Neighbour radius cutoff + skin, m."""
        return self.cutoff + self.skin

    @property
    def cells(self) -> CellGrid:
        """The static cell grid (the LP grid)."""
        return CellGrid(self.origin, self.box, self.periodic, self.radius, self.cell_divisions)

    @property
    def half(self) -> bool:
        return self.format == "half"

    def displacement(self, a, b, **unused):
        """Minimum-image displacement a - b for one pair (periodic axes wrap)."""
        return self.cells.displacement(a, b)

    def cell_order(self, position):
        """Permutation (N,) that sorts particles by grid cell, axis 0 fastest (the storage
        order after a rebuild with ``reorder``)."""
        return self.cells.order(position)

    # ------------------------------------------------------------ allocation (host)
    def max_candidates(self, position) -> int:
        """Most candidates of one particle for ``position`` (N, D) (host side)."""
        return int(_host_jit(self, "_max_candidates")(jnp.asarray(position)))

    def _max_candidates(self, position):
        return _build.max_candidates(self.cells, self.half, position)

    def _build_lists(self, x, candidate_capacity, row_capacity, spill_capacity):
        return _build.build_lists(self.cells, self.half, x, candidate_capacity, row_capacity, spill_capacity)

    def allocate(self, position, capacity_factor: float | None = None,
                 volume: float | None = None) -> Neighbours:
        """Allocate buffers for ``position`` (N, D) in storage order (host side: the
        capacities depend on values; :func:`~sphjax.neighbors.capacity.capacities`).  Storage
        is not reordered here.  A run that outgrows the capacities overflows loudly and is
        re-allocated by the host driver.

        With ``count_jitter`` > 0, ``volume`` (per particle, m^D) sets the lattice spacing
        V^(1/D) for a second count on the positions jittered by ``count_jitter`` spacings
        (fixed seed); C and K take the larger of the two counts.  On a lattice start the
        partner counts are degenerate (whole shells sit just beyond cutoff + skin, so every
        particle has the same count, and no spill), and the first disorder moves them in: in
        the 2D tsunami beach the lattice gave K = 12 and the spill then reached 0.51 N within
        0.2 s and 0.66 N by 0.8 s (re-allocations, each a recompile); the jittered count
        (0.05 spacings) gives K = 13, and the spill stays below 0.47 N = 0.13 N sqrt(K) to
        the end.  It is off by default: in the 2D dam break the lattice counts serve (K = 12,
        no re-allocation) and K = 13 made the 20k-particle benchmark ~10 % slower.
        """
        cf = capacity_factor or self.capacity_factor
        x = jax.device_put(position)
        # exact counts now: candidates from the cell ranges, then every partner in its row
        # (one compiled build serves both counts: the same shapes and candidate slots)
        xs = [x]
        if volume is not None and self.count_jitter > 0:
            xs.append(jittered(x, volume, self.count_jitter))
        max_cand = max(max(self.max_candidates(xi) for xi in xs), 1)
        build = _host_jit(self, "_build_lists", static_argnums=(1, 2, 3))
        built_all = [build(xi, max_cand, max_cand, 1) for xi in xs]
        cap_c, cap_k, cap_s = capacities(max_cand, [np.asarray(b["count"]) for b in built_all], x.shape[1], cf)
        return self._host_neighbours(split_rows(built_all[0], cap_k, cap_s), x, candidate_capacity=cap_c)

    def _host_neighbours(self, built: dict, reference, candidate_capacity: int) -> Neighbours:
        """:meth:`_neighbours` of an allocation, in numpy on the host (storage order), then put
        on the device in one transfer: no op compiled per allocation."""
        built = {k: np.asarray(v) for k, v in built.items()}
        order = built["order"]
        inverse = np.empty_like(order)
        inverse[order] = np.arange(order.shape[0], dtype=order.dtype)
        i32 = np.int32
        fields = dict(
            j=order[built["rows"]][inverse], mask=built["mask"][inverse],
            spill_i=order[built["spill_i"]], spill_j=order[built["spill_j"]], spill_mask=built["spill_mask"],
            n_pairs=built["n_pairs"], n_spill=built["n_spill"], max_candidates=built["max_candidates"],
            max_partners=built["max_partners"],
            overflow=(built["max_candidates"] > candidate_capacity) | (built["n_spill"] > built["spill_mask"].shape[0]),
            rebuilds=np.zeros((), i32))
        nbrs = Neighbours(**jax.device_put(fields), reference_position=jax.device_put(reference),
                          candidate_capacity=candidate_capacity)
        return nbrs

    def _neighbours(self, built: dict, reference, nbrs: Neighbours | None = None, in_sorted_order=False,
                    candidate_capacity: int = 0) -> Neighbours:
        """Neighbours from a :func:`~sphjax.neighbors.build.build_lists` result, in storage
        order (``in_sorted_order``: the storage has been permuted into the sorted order)."""
        rows, mask = built["rows"], built["mask"]
        spill_i, spill_j = built["spill_i"], built["spill_j"]
        if not in_sorted_order:
            order = built["order"]
            inverse = jnp.zeros_like(order).at[order].set(jnp.arange(order.shape[0], dtype=order.dtype))
            rows, mask = order[rows][inverse], mask[inverse]
            spill_i, spill_j = order[spill_i], order[spill_j]
        overflow = ((built["max_candidates"] > candidate_capacity)
                    | (built["n_spill"] > built["spill_mask"].shape[0]))
        fields = dict(j=rows, mask=mask, spill_i=spill_i, spill_j=spill_j, spill_mask=built["spill_mask"],
                      reference_position=reference, n_pairs=built["n_pairs"], n_spill=built["n_spill"],
                      max_candidates=built["max_candidates"], max_partners=built["max_partners"])
        if nbrs is None:
            return Neighbours(**fields, overflow=overflow, rebuilds=jnp.zeros((), jnp.int32),
                              candidate_capacity=candidate_capacity)
        return nbrs.replace(**fields, overflow=nbrs.overflow | overflow, rebuilds=nbrs.rebuilds + 1)

    # ------------------------------------------------------------ update (jit)
    def moved_too_far(self, position, nbrs: Neighbours):
        """True once any particle has moved more than skin/2 since the last rebuild."""
        d = jax.vmap(self.displacement)(position, nbrs.reference_position)
        r2 = d[:, 0] * d[:, 0]
        for a in range(1, d.shape[1]):
            r2 = r2 + d[:, a] * d[:, a]
        return jnp.any(r2 > (0.5 * self.skin) ** 2)

    def update(self, state, nbrs: Neighbours, force: bool = False):
        """Rebuild the list if any particle moved more than skin/2 (or if ``force``).

        Args:
          state: a :class:`~sphjax.state.ParticleState` (only ``position`` is read).
          nbrs: the current list.

        Returns:
          (state, nbrs): with ``reorder``, a rebuild also permutes every per-particle
          array of ``state`` into the new cell order.
        """
        caps = (nbrs.candidate_capacity, nbrs.j.shape[1], nbrs.spill_i.shape[0])

        @jax.named_scope("rebuild")
        def rebuild(args):
            st, nb = args
            built = self._build_lists(st.position, *caps)
            if self.reorder:
                st = permute(st, built["order"])
            return st, self._neighbours(built, st.position, nb, in_sorted_order=self.reorder,
                                        candidate_capacity=caps[0])

        if force:
            return rebuild((state, nbrs))
        return jax.lax.cond(self.moved_too_far(state.position, nbrs), rebuild, lambda a: a, (state, nbrs))


@functools.lru_cache(maxsize=64)
def _host_jit(system: NeighbourSystem, method: str, static_argnums=()):
    """``jax.jit`` of a method of ``system``, cached per (system, method), so that host-side
    allocations (at start and at every re-allocation) reuse one compiled function."""
    return jax.jit(getattr(system, method), static_argnums=static_argnums)
