"""Building the neighbour list inside jit: the particles sorted by cell, each particle's
candidate index ranges read off the sorted cells, and the candidates within cutoff + skin
compacted into fixed-width rows plus a spill list.

1. Bin the particles into the cells of the :class:`~sphjax.neighbors.cells.CellGrid` and
   sort them by cell index (axis 0 fastest).
2. A particle's candidates are a few contiguous index ranges of the sorted particles
   (:func:`candidate_ranges`): for the ``half`` format only the "forward" half of the
   stencil, so that every unordered pair is found exactly once; for ``full`` the whole one.
3. Candidates closer than cutoff + skin are compacted into rows of the (N, K) array ``j``
   and a spill list (:func:`build_lists`).  More than C candidates or S spill entries set
   the overflow statistics; nothing is ever dropped silently.
"""
from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from sphjax.xla import materialise


def candidate_ranges(grid, half: bool, c, cell_start, p):
    """Candidate index ranges of sorted particles.

    In sorted order the cells of one grid row (fixed cell index on axes 1..D-1) that lie
    within +-w of a particle's own cell are one contiguous index range (two on a periodic
    axis 0); a particle's candidates are the concatenation of a few such ranges.

    Args:
      grid: the :class:`~sphjax.neighbors.cells.CellGrid`.  half: the ``half`` format.
      c: (N, D) int32 cell coordinates (sorted order).
      cell_start: (ncell + 1,) int32, first sorted index of every cell.
      p: (N,) int32, the particles' sorted indices.

    Returns:
      starts, lengths: lists of (N,) int32, one per range.
    """
    n, win = grid.shape
    periodic = grid.periodic
    mult = np.cumprod(np.concatenate([[1], np.asarray(n[:-1])])).astype(int)
    starts, lengths = [], []
    for e, whole in grid.stencil_rows(half):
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


def sorted_ranges(grid, half: bool, x):
    """Sort particles by cell and find their candidate ranges.

    Args:
      x: (N, D) positions, m, in storage order.

    Returns:
      order (N,) sort permutation (sorted index -> storage index), xs (N, D) sorted
      positions, p (N,) sorted indices, and the lists of (N,) range starts and lengths.
    """
    n_part = x.shape[0]
    order = grid.order(x)
    xs = x[order]
    c, key = grid.cells(xs)
    cell_start = grid.starts(key)
    p = jnp.arange(n_part, dtype=jnp.int32)
    starts, lengths = candidate_ranges(grid, half, c, cell_start, p)
    return order, xs, p, starts, lengths


def max_candidates(grid, half: bool, position):
    """() int32: the most candidates of one particle at ``position`` (N, D)."""
    _, _, _, _, lengths = sorted_ranges(grid, half, position)
    return jnp.max(sum(lengths))


def build_lists(grid, half: bool, x, candidate_capacity: int, row_capacity: int, spill_capacity: int):
    """Neighbour rows and spill list in cell-sorted order: the candidates closer than
    cutoff + skin, compacted into rows of K slots, the rest into the spill list.

    Args:
      grid: the :class:`~sphjax.neighbors.cells.CellGrid`.  half: the ``half`` format.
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
    order, xs, p, starts, lengths = sorted_ranges(grid, half, x)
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
    d = jax.vmap(jax.vmap(grid.displacement, (None, 0)))(xs, xs[cand])
    r2 = d[..., 0] * d[..., 0]
    for a in range(1, d.shape[-1]):
        r2 = r2 + d[..., a] * d[..., a]
    near = (slot < total[:, None]) & (r2 < grid.radius**2)
    if not half:
        near = near & (cand != p[:, None])
    prefix = row_prefix(near)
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


def row_prefix(flags, block: int = 64):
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

