"""Allocating the neighbour list on the host: the buffer capacities from the counts at the
start (or at a re-allocation), with head-room, and the first list split into rows and spill."""
from __future__ import annotations

import math

import jax
import numpy as np

SPILL_FLOOR_2D = 0.12    # spill S >= this x N sqrt(K) in 2D ...
SPILL_FLOOR_3D = 0.2     # ... and this in 3D


def capacities(max_candidates: int, counts: list, dim: int, capacity_factor: float) -> tuple[int, int, int]:
    """(C, K, S): candidate slots per particle, row slots per particle and spill length.

    Candidates C = (``capacity_factor`` + 0.15) x the most of one particle, + 1 (in the 2D
    dam break the most candidates grow by ~20 % from the lattice start to the disordered
    flow); row slots K = the 90th percentile of the partner count (the spill list takes the
    rest); spill S = ``capacity_factor`` x the larger of the spill now and 0.12 N sqrt(K)
    (0.2 N sqrt(K) in 3D), + 16.  The spill is about 0.05 N sigma for a partner count of
    spread sigma; it grows from 0 at a lattice start to ~0.02-0.15 N in the 2D dam break
    (K = 12) and ~0.5 N in 3D (K = 80).

    Args:
      max_candidates: the most candidates of one particle.
      counts: (N,) partner counts per particle, one array per counted position set (the
        positions, and their jittered copy with ``count_jitter``); K takes the largest.
    """
    n_part = counts[0].size
    cap_c = int(math.ceil(max_candidates * (capacity_factor + 0.15))) + 1
    cap_k = max(max(int(math.ceil(np.percentile(c, 90))) for c in counts), 1)
    spill_now = int(np.maximum(counts[0] - cap_k, 0).sum())          # the floor covers the rest
    # from a lattice start the spill grows fastest in 3D (the bay coast at d/dx = 4 outgrew
    # 0.12 N sqrt(K) x 1.5 within ~0.2 s and re-allocated, i.e. compiled twice)
    spill_floor = (SPILL_FLOOR_2D if dim < 3 else SPILL_FLOOR_3D) * n_part * math.sqrt(cap_k)
    cap_s = int(math.ceil(capacity_factor * max(spill_now, spill_floor))) + 16
    return cap_c, cap_k, cap_s


def split_rows(built: dict, row_capacity: int, spill_capacity: int) -> dict:
    """A build with rows as wide as the most partners of a particle, cut to K row slots with
    the rest moved to a spill list of S entries, on the host (as a build with those
    capacities would give)."""
    rows, mask = np.asarray(built["rows"]), np.asarray(built["mask"])
    extra = mask[:, row_capacity:]
    spill_i = np.zeros(spill_capacity, np.int32)
    spill_j = np.zeros(spill_capacity, np.int32)
    owner, slot = np.nonzero(extra)
    m = min(owner.size, spill_capacity)
    spill_i[:m], spill_j[:m] = owner[:m], rows[:, row_capacity:][owner, slot][:m]
    return {**built, "rows": rows[:, :row_capacity], "mask": mask[:, :row_capacity],
            "spill_i": spill_i, "spill_j": spill_j, "spill_mask": np.arange(spill_capacity) < owner.size,
            "n_spill": np.asarray(owner.size, np.int32)}


def jittered(position, volume: float, jitter: float):
    """A copy of ``position`` (N, D) jittered by ``jitter`` lattice spacings V^(1/D) (fixed
    seed), for a second partner count at allocation (periodic axes wrap in the build)."""
    x = np.asarray(position, float)
    spacing = float(volume) ** (1.0 / x.shape[1])
    noise = np.random.default_rng(0).normal(size=x.shape) * jitter * spacing
    return jax.device_put((x + noise).astype(np.asarray(position).dtype))
