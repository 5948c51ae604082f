"""Small matrices per particle, written as nested lists m[i][j] of (N,) arrays: the closed-form
inverse of 2x2 and 3x3 matrices, a Gershgorin floor on their eigenvalues, and the index pairs of
a symmetric matrix's upper triangle.

The wall terms are written component by component on (N,) arrays: XLA:CPU turns einsums and
matmuls over (N, D, D) batches of tiny matrices into batched dots that cost more than all the
fluid pair terms together (measured: the walls' per-particle terms took 71 % of the 20k-particle
dam-break rates that way), while elementwise code on (N,) arrays fuses into a few loops.
"""
from __future__ import annotations

import jax.numpy as jnp


def inverse_small(m):
    """Inverse of a 2x2 or 3x3 matrix given as nested lists m[i][j] of (N,) arrays, by
    the adjugate; returns the same layout.

    Not ``jnp.linalg.inv``: on XLA:CPU its batched LAPACK LU splits the batch over the
    intra-op thread pool from inside the running computation, which deadlocked a 3D run of
    8.5k particles on 2 cores (all threads waiting in jax::ParallelBatchMap); the closed
    form is also cheaper for D <= 3 and fuses with its neighbours."""
    dim = len(m)
    if dim == 2:
        det = m[0][0] * m[1][1] - m[0][1] * m[1][0]
        return [[m[1][1] / det, -m[0][1] / det], [-m[1][0] / det, m[0][0] / det]]
    if dim == 3:
        cof = [[m[(i + 1) % 3][(j + 1) % 3] * m[(i + 2) % 3][(j + 2) % 3]
                - m[(i + 1) % 3][(j + 2) % 3] * m[(i + 2) % 3][(j + 1) % 3] for j in range(3)] for i in range(3)]
        det = m[0][0] * cof[0][0] + m[0][1] * cof[0][1] + m[0][2] * cof[0][2]
        return [[cof[j][i] / det for j in range(3)] for i in range(3)]
    raise ValueError(f"no closed-form inverse for dimension {dim}")


def floored(m, floor):
    """m + lam I with lam = max(0, floor - g), g = min_i (m_ii - sum_{j != i} |m_ij|) the
    Gershgorin lower bound of the symmetric matrix m's smallest eigenvalue: its eigenvalues
    are then at least ``floor``.  Nested lists m[i][j] of (N,) arrays."""
    dim = len(m)
    g = None
    for i in range(dim):
        row = m[i][i] - sum(jnp.abs(m[i][j]) for j in range(dim) if j != i)
        g = row if g is None else jnp.minimum(g, row)
    lam = jnp.maximum(floor - g, 0.0)
    return [[m[i][j] + (lam if i == j else 0.0) for j in range(dim)] for i in range(dim)]


def upper_pairs(dim):
    """Index pairs (k, l), k <= l, of the independent entries of a symmetric D x D matrix."""
    return [(k, l) for k in range(dim) for l in range(k, dim)]


def eye(i, j) -> float:
    """The identity's entry (i, j)."""
    return 1.0 if i == j else 0.0
