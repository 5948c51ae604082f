"""The LP grid's cells: a static grid of cells of edge >= (cutoff + skin) / w over the
neighbour box, the minimum-image displacement, and the binning that sorts particles into
cell order (axis 0 fastest), so that storage can be kept cell-contiguous."""
from __future__ import annotations

import dataclasses
import itertools

import jax
import jax.numpy as jnp
import numpy as np


@dataclasses.dataclass(frozen=True)
class CellGrid:
    """The static cell grid of one neighbour box.

    Attributes:
      origin: (D,) the box's lower corner, m.  box: (D,) its size, m.
      periodic: per-axis periodicity.
      radius: neighbour radius cutoff + skin, m.
      divisions: w, cells per radius: one number, (axis 0, the others), or one per axis.
    """

    origin: tuple
    box: tuple
    periodic: tuple
    radius: float
    divisions: int | tuple = (1, 3)

    def displacement(self, a, b, **unused):
        """Minimum-image displacement a - b for one pair (periodic axes wrap)."""
        d = a - b
        box = jnp.asarray(self.box, d.dtype)
        per = jnp.asarray(self.periodic)
        return jnp.where(per, d - box * jnp.round(d / box), d)

    def to_box(self, position):
        """Positions relative to the box origin, wrapped on periodic axes."""
        x = position - jnp.asarray(self.origin, position.dtype)
        box = jnp.asarray(self.box, position.dtype)
        return jnp.where(jnp.asarray(self.periodic), jnp.mod(x, box), x)

    @property
    def shape(self):
        """(cells per axis, window per axis).

        An axis has ``floor(box / (radius / w))`` cells and a stencil of +-w cells; a
        periodic axis too short for 2w + 1 cells gets a single cell (window 0), so that
        no cell is reached twice through the wrap.
        """
        dim = len(self.box)
        w = np.atleast_1d(np.asarray(self.divisions, int))
        if w.size != dim:           # one for all axes, or (axis 0, the others)
            w = np.concatenate([w[:1], np.broadcast_to(w[-1], (dim - 1,))])
        n = np.maximum(np.floor(np.asarray(self.box) / (self.radius / w)), 1).astype(int)
        win = w.copy()
        short = np.asarray(self.periodic) & (n < 2 * w + 1)
        n = np.where(short, 1, n)
        win = np.where(short, 0, win)
        return tuple(int(a) for a in n), tuple(int(a) for a in win)

    @property
    def n_cells(self) -> int:
        return int(np.prod(self.shape[0]))

    def cells(self, position):
        """Integer cell coordinates (N, D) and flat cell index (N,) of positions (m)."""
        n, _ = self.shape
        n_arr = np.asarray(n)
        x = self.to_box(position)
        size = jnp.asarray(np.asarray(self.box) / n_arr, x.dtype)
        c = jnp.clip(jnp.floor(x / size).astype(jnp.int32), 0, jnp.asarray(n_arr - 1, jnp.int32))
        mult = np.cumprod(np.concatenate([[1], n_arr[:-1]])).astype(np.int32)
        return c, jnp.sum(c * jnp.asarray(mult), axis=-1, dtype=jnp.int32)

    def order(self, position):
        """Permutation (N,) that sorts particles by cell, axis 0 fastest."""
        _, key = self.cells(position)
        n = key.shape[0]
        if self.n_cells * n < 2**31:
            # sorting one packed int32 key is several times faster on CPU than argsort
            return jnp.sort(key * n + jnp.arange(n, dtype=jnp.int32)) % n
        return jax.lax.sort((key, jnp.arange(n, dtype=jnp.int32)), num_keys=1, is_stable=True)[1]

    def host_order(self, position) -> np.ndarray:
        """:meth:`order` on the host, in numpy (the same permutation, without compiling)."""
        x = np.asarray(position)
        dt = x.dtype
        n_arr = np.asarray(self.shape[0])
        x = x - np.asarray(self.origin, dt)
        box = np.asarray(self.box, dt)
        x = np.where(np.asarray(self.periodic), np.mod(x, box), x)
        size = np.asarray(np.asarray(self.box) / n_arr, dt)
        c = np.clip(np.floor(x / size).astype(np.int32), 0, (n_arr - 1).astype(np.int32))
        mult = np.cumprod(np.concatenate([[1], n_arr[:-1]])).astype(np.int64)
        key = np.sum(c.astype(np.int64) * mult, axis=-1)
        return np.argsort(key, kind="stable").astype(np.int32)

    def starts(self, key):
        """(n_cells + 1,) int32: the first sorted index of every cell, from the sorted flat
        cell indices ``key`` (N,)."""
        counts = jax.ops.segment_sum(jnp.ones_like(key), key, self.n_cells, indices_are_sorted=True).astype(jnp.int32)
        return jnp.concatenate([jnp.zeros(1, jnp.int32), jnp.cumsum(counts, dtype=jnp.int32)])

    def stencil_rows(self, half: bool):
        """Static offsets (axes 1..D-1) of the grid rows in a particle's stencil, and for each
        whether the whole row window is used (False: the particle's own row, of which the
        half format takes only the later part, so that every unordered pair is found once)."""
        _, win = self.shape
        axes = [range(-w, w + 1) for w in win[1:]]
        out = []
        for e in itertools.product(*axes):
            e = tuple(e)
            if not half:
                out.append((e, True))
                continue
            nz = [a for a in reversed(e) if a != 0]   # most significant axis is the last
            if not nz:
                out.append((e, False))
            elif nz[0] > 0:
                out.append((e, True))
        return out
