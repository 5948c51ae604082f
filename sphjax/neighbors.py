"""The LP grid: particles stored in cell order, each particle's neighbour candidates read
off contiguous runs of cells, a Verlet skin, explicit capacities and loud overflow.

How a rebuild works (all inside jit, shapes fixed by the capacities):

1. Bin the particles into a grid of cells of edge >= (cutoff + skin) / w, w =
   ``cell_divisions``, and sort them by cell index (axis 0 fastest).  With
   ``reorder`` the particle state itself is permuted into this order, so storage
   is cell-contiguous (the LP grid's locality property).
2. In sorted order the cells of one grid row (fixed cell index on axes 1..D-1) that
   lie within +-w of a particle's own cell are one contiguous index range (two on a
   periodic axis 0).  A particle's candidates are the concatenation of a few such
   ranges: for the ``half`` format only the "forward" half of the stencil (rows
   later in the cell order, and the later part of its own row), so that every
   unordered pair is found exactly once; for ``full`` the whole stencil.
3. Candidates closer than cutoff + skin are compacted into rows of the (N, K) array
   ``j``.  A particle with more than C candidates or K partners sets the overflow
   flag; the host re-allocates larger buffers and re-runs (nothing is ever dropped
   silently).
"""
from __future__ import annotations

import dataclasses
import functools
import itertools
import math

import jax
import jax.numpy as jnp
import numpy as np

from sphjax.state import permute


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
    candidate_capacity: int = 0

    def replace(self, **kw) -> "Neighbours":
        return dataclasses.replace(self, **kw)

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
                 "n_spill", "max_candidates", "max_partners", "overflow", "rebuilds", "i"],
    meta_fields=["candidate_capacity"])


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

    # ------------------------------------------------------------ geometry
    def displacement(self, a, b, **unused):
        """Minimum-image displacement a - b for one pair (periodic axes wrap)."""
        d = a - b
        box = jnp.asarray(self.box, d.dtype)
        per = jnp.asarray(self.periodic)
        return jnp.where(per, d - box * jnp.round(d / box), d)

    def to_box(self, position):
        """Positions relative to the neighbour box origin, wrapped on periodic axes."""
        x = position - jnp.asarray(self.origin, position.dtype)
        box = jnp.asarray(self.box, position.dtype)
        return jnp.where(jnp.asarray(self.periodic), jnp.mod(x, box), x)

    @property
    def radius(self) -> float:
        """Neighbour radius cutoff + skin, m."""
        return self.cutoff + self.skin

    @property
    def grid(self):
        """(cells per axis, window per axis): the static cell grid.

        An axis has ``floor(box / (radius / w))`` cells and a stencil of +-w cells; a
        periodic axis too short for 2w + 1 cells gets a single cell (window 0), so that
        no cell is reached twice through the wrap.
        """
        dim = len(self.box)
        w = np.atleast_1d(np.asarray(self.cell_divisions, int))
        if w.size != dim:           # one for all axes, or (axis 0, the others)
            w = np.concatenate([w[:1], np.broadcast_to(w[-1], (dim - 1,))])
        n = np.maximum(np.floor(np.asarray(self.box) / (self.radius / w)), 1).astype(int)
        win = w.copy()
        short = np.asarray(self.periodic) & (n < 2 * w + 1)
        n = np.where(short, 1, n)
        win = np.where(short, 0, win)
        return tuple(int(a) for a in n), tuple(int(a) for a in win)

    def cells(self, position):
        """Integer cell coordinates (N, D) and flat cell index (N,) of positions (m)."""
        n, _ = self.grid
        n_arr = np.asarray(n)
        x = self.to_box(position)
        size = jnp.asarray(np.asarray(self.box) / n_arr, x.dtype)
        c = jnp.clip(jnp.floor(x / size).astype(jnp.int32), 0, jnp.asarray(n_arr - 1, jnp.int32))
        mult = np.cumprod(np.concatenate([[1], n_arr[:-1]])).astype(np.int32)
        return c, jnp.sum(c * jnp.asarray(mult), axis=-1, dtype=jnp.int32)

    def cell_order(self, position):
        """Permutation (N,) that sorts particles by grid cell, axis 0 fastest (the storage
        order after a rebuild with ``reorder``)."""
        _, key = self.cells(position)
        n = key.shape[0]
        ncell = int(np.prod(self.grid[0]))
        if ncell * n < 2**31:
            # sorting one packed int32 key is several times faster on CPU than argsort
            return jnp.sort(key * n + jnp.arange(n, dtype=jnp.int32)) % n
        return jax.lax.sort((key, jnp.arange(n, dtype=jnp.int32)), num_keys=1, is_stable=True)[1]

    # ------------------------------------------------------------ stencil
    def _row_offsets(self):
        """Static offsets (axes 1..D-1) of the grid rows in the stencil, and for each
        whether the whole row window is used (False: the particle's own row, of which
        the half format takes only the later part)."""
        _, win = self.grid
        axes = [range(-w, w + 1) for w in win[1:]]
        out = []
        for e in itertools.product(*axes):
            e = tuple(e)
            if self.format == "full":
                out.append((e, True))
                continue
            nz = [a for a in reversed(e) if a != 0]   # most significant axis is the last
            if not nz:
                out.append((e, False))
            elif nz[0] > 0:
                out.append((e, True))
        return out

    def _ranges(self, c, cell_start, p):
        """Candidate index ranges of sorted particles.

        Args:
          c: (N, D) int32 cell coordinates (sorted order).
          cell_start: (ncell + 1,) int32, first sorted index of every cell.
          p: (N,) int32, the particles' sorted indices.

        Returns:
          starts, lengths: lists of (N,) int32, one per range.
        """
        n, win = self.grid
        periodic = self.periodic
        mult = np.cumprod(np.concatenate([[1], np.asarray(n[:-1])])).astype(int)
        starts, lengths = [], []
        for e, whole in self._row_offsets():
            ok = jnp.ones(c.shape[0], bool)
            base = jnp.zeros(c.shape[0], jnp.int32)
            for a in range(1, len(n)):
                r = c[:, a] + e[a - 1]
                if periodic[a]:
                    r = jnp.mod(r, n[a])
                else:
                    ok = ok & (r >= 0) & (r < n[a])
                    r = jnp.clip(r, 0, n[a] - 1)
                base = base + r * int(mult[a])
            lo = c[:, 0] - win[0] if whole else c[:, 0]
            hi = c[:, 0] + win[0]
            pieces = [(jnp.maximum(lo, 0), jnp.minimum(hi, n[0] - 1))]
            if periodic[0] and win[0] > 0:
                # the part of the window that wraps around (at most one side does)
                pieces.append((jnp.where(lo < 0, lo + n[0], 0),
                               jnp.where(lo < 0, n[0] - 1, jnp.where(hi >= n[0], hi - n[0], -1))))
            for k, (a, b) in enumerate(pieces):
                s = cell_start[base + a]
                if not whole and k == 0:
                    s = p + 1                          # later particles of the own cell onwards
                end = cell_start[base + b + 1]
                starts.append(s)
                lengths.append(jnp.where(ok & (b >= a), jnp.maximum(end - s, 0), 0))
        return starts, lengths

    def _sorted_ranges(self, x):
        """Sort particles by cell and find their candidate ranges.

        Args:
          x: (N, D) positions, m, in storage order.

        Returns:
          order (N,) sort permutation (sorted index -> storage index), xs (N, D) sorted
          positions, p (N,) sorted indices, and the lists of (N,) range starts and lengths.
        """
        n_part = x.shape[0]
        order = self.cell_order(x)
        xs = x[order]
        c, key = self.cells(xs)
        ncell = int(np.prod(self.grid[0]))
        counts = jax.ops.segment_sum(jnp.ones_like(key), key, ncell, indices_are_sorted=True).astype(jnp.int32)
        cell_start = jnp.concatenate([jnp.zeros(1, jnp.int32), jnp.cumsum(counts, dtype=jnp.int32)])
        p = jnp.arange(n_part, dtype=jnp.int32)
        starts, lengths = self._ranges(c, cell_start, p)
        return order, xs, p, starts, lengths

    def _build(self, x, candidate_capacity: int, row_capacity: int, spill_capacity: int):
        """Neighbour rows and spill list in cell-sorted order.

        Args:
          x: (N, D) positions, m, in storage order.
          candidate_capacity: C, candidate slots per particle.
          row_capacity: K, row slots per particle.
          spill_capacity: S, spill list length.

        Returns:
          dict with ``order`` (N,) the sort permutation (sorted index -> storage index);
          ``rows``, ``mask`` (N, K), ``spill_i``, ``spill_j``, ``spill_mask`` (S,) in sorted
          indices; ``count`` (N,) partners per particle; and the () int32 statistics
          ``n_pairs``, ``n_spill``, ``max_candidates``, ``max_partners``.
        """
        order, xs, p, starts, lengths = self._sorted_ranges(x)
        n_part = xs.shape[0]
        # slot s of a particle lies in range r where cum_end[r-1] <= s < cum_end[r]; its
        # candidate is s + start_r - cum_begin_r: `bases` holds start_r - cum_begin_r and
        # `ends` cum_end_r, each (N,) per range
        # the ranges' cumulative lengths as one cumsum over the (R, N) stacks: a chain of R
        # additions gave XLA one fused copy of the whole chain (and of every range's
        # gathers) in each of the 2R + 1 materialised consumers, O(R^2) fused code (the 3D
        # periodic build of tests/test_neighbors.py, R = 98: 110k HLO lines and 30 s to
        # compile, against 27k and 7 s; the 2D builds, R <= 4, are unchanged, and the 3D
        # dam break's build, R = 25, runs at the same speed)
        starts, lengths = jnp.stack(starts), jnp.stack(lengths)
        ends = jnp.cumsum(lengths, axis=0, dtype=jnp.int32)
        bases = starts - (ends - lengths)
        # materialise the per-particle range data, one (N,) array per range: XLA would
        # otherwise recompute it for every one of the C slots of a particle inside the (N, C)
        # loops below (slices of one (R, N) array instead run the 3D build 50 % slower)
        bases, ends = materialise((list(bases), list(ends)))
        total = ends[-1]

        def candidate(slot, owner=None):
            """Sorted candidate index of slots: (N, S) slots of every particle, or (M,)
            slots of the particles ``owner`` (M,).  Unused slots give the owner itself."""
            if owner is None:
                per = lambda a: a[:, None]
                owner = p[:, None]
            else:
                per = lambda a: a[owner]
            idx = slot + per(bases[0])
            for r in range(1, len(bases)):
                idx = idx + jnp.where(slot >= per(ends[r - 1]), per(bases[r] - bases[r - 1]), 0)
            return jnp.where(slot < per(total), idx, owner)

        slot = jnp.broadcast_to(jnp.arange(candidate_capacity, dtype=jnp.int32), (n_part, candidate_capacity))
        cand = candidate(slot)
        d = jax.vmap(jax.vmap(self.displacement, (None, 0)))(xs, xs[cand])
        r2 = d[..., 0] * d[..., 0]
        for a in range(1, d.shape[-1]):
            r2 = r2 + d[..., a] * d[..., a]
        near = (slot < total[:, None]) & (r2 < self.radius**2)
        if self.format == "full":
            near = near & (cand != p[:, None])
        prefix = _row_prefix(near)
        count = prefix[:, -1]
        # compact the slot numbers (cheap to scatter; a flat 1-D scatter avoids a slow
        # layout copy of the (N, C) updates), then map the kept slots to indices
        flat_slot = jnp.arange(n_part * candidate_capacity, dtype=jnp.int32) % candidate_capacity
        size = n_part * row_capacity
        dest = jnp.where(near & (prefix <= row_capacity), p[:, None] * row_capacity + prefix - 1, size)
        kept = jnp.full((size,), candidate_capacity, jnp.int32)
        kept = kept.at[dest.reshape(-1)].set(flat_slot, mode="drop").reshape(n_part, row_capacity)
        rows = candidate(kept)
        mask = jnp.arange(row_capacity, dtype=jnp.int32)[None, :] < count[:, None]
        # partners beyond the K row slots: to the spill list, particle by particle
        extra = jnp.maximum(count - row_capacity, 0)
        first = materialise(jnp.cumsum(extra, dtype=jnp.int32) - extra)
        n_spill = jnp.sum(extra, dtype=jnp.int32)
        dest = jnp.where(near & (prefix > row_capacity), first[:, None] + prefix - row_capacity - 1, spill_capacity)
        dest = dest.reshape(-1)
        spill_slot = jnp.full((spill_capacity,), candidate_capacity, jnp.int32).at[dest].set(flat_slot, mode="drop")
        spill_i = jnp.zeros((spill_capacity,), jnp.int32).at[dest].set(
            jnp.arange(n_part * candidate_capacity, dtype=jnp.int32) // candidate_capacity, mode="drop")
        spill_j = candidate(spill_slot, owner=spill_i)
        spill_mask = jnp.arange(spill_capacity, dtype=jnp.int32) < n_spill
        return {"order": order, "rows": rows, "mask": mask, "spill_i": spill_i, "spill_j": spill_j,
                "spill_mask": spill_mask, "count": count, "n_pairs": jnp.sum(count, dtype=jnp.int32),
                "n_spill": n_spill, "max_candidates": jnp.max(total), "max_partners": jnp.max(count)}

    def max_candidates(self, position) -> int:
        """Most candidates of one particle for ``position`` (N, D) (host side)."""
        return int(_host_jit(self, "_max_candidates")(jnp.asarray(position)))

    def _max_candidates(self, position):
        _, _, _, _, lengths = self._sorted_ranges(position)
        return jnp.max(sum(lengths))

    def _neighbours(self, built: dict, reference, nbrs: Neighbours | None = None, in_sorted_order=False,
                    candidate_capacity: int = 0) -> Neighbours:
        """Neighbours from a :meth:`_build` result, in storage order (``in_sorted_order``:
        the storage has been permuted into the sorted order already)."""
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

    # ------------------------------------------------------------ allocation (host)
    def allocate(self, position, capacity_factor: float | None = None,
                 volume: float | None = None) -> Neighbours:
        """Allocate buffers for ``position`` (N, D) in storage order (host side: the
        capacities depend on values).  Storage is not reordered here.

        Capacities, from the counts now: candidates C = (``capacity_factor`` + 0.15) x
        the most of one particle, + 1 (in the 2D dam break the most candidates grow by
        ~20 % from the lattice start to the disordered flow); row slots K = the 90th
        percentile of the partner count (the spill list takes the rest); spill S =
        ``capacity_factor`` x the larger of the spill now and 0.12 N sqrt(K) (0.2 N sqrt(K)
        in 3D), + 16.  The
        spill is about 0.05 N sigma for a partner count of spread sigma; it grows from 0
        at a lattice start to ~0.02-0.15 N in the 2D dam break (K = 12) and ~0.5 N in
        3D (K = 80).  A run that outgrows the capacities overflows loudly and is
        re-allocated by the host.
        With ``count_jitter`` > 0, ``volume`` (per particle, m^D) sets the lattice spacing
        V^(1/D) for a second count on the positions jittered by ``count_jitter`` spacings
        (fixed seed); C and K take the larger of the two counts.  On a lattice start the partner counts are
        degenerate (whole shells sit just beyond cutoff + skin, so every particle has the
        same count, and no spill), and the first disorder moves them in: in the 2D
        tsunami beach the lattice gave K = 12 and the spill then reached 0.51 N within
        0.2 s and 0.66 N by 0.8 s (re-allocations, each a recompile); the jittered count
        (0.05 spacings) gives K = 13, and the spill stays below 0.47 N = 0.13 N sqrt(K)
        to the end.  It is off by default: in the 2D dam break the lattice counts serve
        (K = 12, no re-allocation) and K = 13 made the 20k-particle benchmark ~10 % slower.
        """
        cf = capacity_factor or self.capacity_factor
        x = jnp.asarray(position)
        n_part = x.shape[0]
        # exact counts now: candidates from the cell ranges, then every partner in its row
        # (one compiled build serves both counts: the same shapes and candidate slots)
        xs = [x]
        if volume is not None and self.count_jitter > 0:
            spacing = float(volume) ** (1.0 / x.shape[1])
            noise = np.random.default_rng(0).normal(size=x.shape) * self.count_jitter * spacing
            xs.append(jnp.asarray((np.asarray(x, float) + noise).astype(x.dtype)))   # periodic axes wrap in _build
        max_cand = max(max(self.max_candidates(xi) for xi in xs), 1)
        build = _host_jit(self, "_build", static_argnums=(1, 2, 3))
        built_all = [build(xi, max_cand, max_cand, 1) for xi in xs]
        built = built_all[0]
        counts = [np.asarray(b["count"]) for b in built_all]
        count = counts[0]
        cap_c = int(math.ceil(max_cand * (cf + 0.15))) + 1
        cap_k = max(max(int(math.ceil(np.percentile(c, 90))) for c in counts), 1)
        spill_now = int(np.maximum(count - cap_k, 0).sum())          # the floor covers the rest
        # from a lattice start the spill grows fastest in 3D (the bay coast at d/dx = 4 outgrew
        # 0.12 N sqrt(K) x 1.5 within ~0.2 s and re-allocated, i.e. compiled twice)
        spill_floor = (0.12 if x.shape[1] < 3 else 0.2) * n_part * math.sqrt(cap_k)
        cap_s = int(math.ceil(cf * max(spill_now, spill_floor))) + 16
        # split the rows at K on the host, as _build(x, cap_c, cap_k, cap_s) would
        rows, mask = np.asarray(built["rows"]), np.asarray(built["mask"])
        extra = mask[:, cap_k:]
        spill_i = np.zeros(cap_s, np.int32)
        spill_j = np.zeros(cap_s, np.int32)
        owner, slot = np.nonzero(extra)
        m = min(owner.size, cap_s)
        spill_i[:m], spill_j[:m] = owner[:m], rows[:, cap_k:][owner, slot][:m]
        built.update(rows=jnp.asarray(rows[:, :cap_k]), mask=jnp.asarray(mask[:, :cap_k]),
                     spill_i=jnp.asarray(spill_i), spill_j=jnp.asarray(spill_j),
                     spill_mask=jnp.asarray(np.arange(cap_s) < owner.size),
                     n_spill=jnp.asarray(owner.size, jnp.int32))
        return self._neighbours(built, x, candidate_capacity=cap_c)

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
            built = self._build(st.position, *caps)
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


def _row_prefix(flags, block: int = 64):
    """Inclusive prefix count along axis 1 of (N, C) booleans, (N, C) int32.

    Computed as products with triangular matrices of ones (exact in float32 for counts
    below 2^24), ~2.5x faster than ``cumsum`` on XLA:CPU; rows longer than ``block``
    are split into blocks, so the work stays O(N C block) instead of O(N C^2).
    """
    n, c = flags.shape
    f = flags.astype(jnp.float32)
    hi = jax.lax.Precision.HIGHEST
    if c <= block:
        return jnp.dot(f, jnp.triu(jnp.ones((c, c), jnp.float32)), precision=hi).astype(jnp.int32)
    nb = -(-c // block)
    f = jnp.pad(f, ((0, 0), (0, nb * block - c))).reshape(n, nb, block)
    inner = jnp.einsum("nkb,bc->nkc", f, jnp.triu(jnp.ones((block, block), jnp.float32)), precision=hi)
    before = jnp.dot(inner[:, :, -1], jnp.triu(jnp.ones((nb, nb), jnp.float32), 1), precision=hi)
    return (inner + before[:, :, None]).reshape(n, nb * block)[:, :c].astype(jnp.int32)


def materialise(tree):
    """The arrays of ``tree``, computed once into memory (an identity scatter along each
    array's first axis, usually the particles).

    XLA:CPU fuses cheap per-particle arithmetic into every consumer, so per-particle
    values used inside (N, C) loops are recomputed C times; an identity scatter is a
    fusion boundary (``optimization_barrier`` is not one on CPU).
    """
    def one(a):
        return jnp.zeros_like(a).at[jnp.arange(a.shape[0])].set(a, unique_indices=True, indices_are_sorted=True)
    return jax.tree_util.tree_map(one, tree)


def pairs_all(n: int):
    """Every pair i<j of n particles, as (i, j, mask) (P,) arrays, for all-pairs reference results."""
    i, j = np.triu_indices(n, k=1)
    return jnp.asarray(i, jnp.int32), jnp.asarray(j, jnp.int32), jnp.ones(i.size, bool)
