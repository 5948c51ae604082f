"""The walls' ghost tables: kernel sums over the virtual mirror lattice beyond a plane wall
(and beyond both planes of a box corner), tabulated once per kernel and resolution, and
their lookup at the particles' wall distances.

Each wall body is treated as its local tangent plane at the particle.  The part of the
kernel support beyond the plane is filled with virtual ghost particles: the mirror image
of an ideal fluid lattice (spacing Delta = V^(1/D), V the lattice volume per particle)
whose first row sits Delta/2 from the wall, i.e. ghost rows at (k + 1/2) Delta beyond the
wall, fixed in the wall's frame, and tangentially on the lattice through the particle.
Every sum over the ghosts depends only on the distance d to the wall, so it is a table
of d; the effects read the sums they need through :class:`Lookup` (docs/walls.md has the
derivation and why this method).
"""
from __future__ import annotations

import dataclasses
import functools
import math

import jax
import jax.numpy as jnp
import numpy as np

from sphjax.effects.walls.bodies import PerBody, PerCorner

EPS = 0.01               # eta^2 = EPS h^2, as in the viscosity and diffusion pair terms


ROW_KEYS = ("W", "Fs", "Fss", "Ftt", "Fss_eta", "Fs_eta", "F_eta", "Fsss_eta2")
CORNER_KEYS = ("W", "Fs1", "Fs2", "Fs1s1", "Fs1s2", "Fs2s2", "Ftt", "Fs1_eta", "Fs2_eta", "F_eta")
#: the corner sums that correct each row sum in box corners
CORNERS_OF = {"W": ("W",), "Fs": ("Fs1", "Fs2"), "Fss": ("Fs1s1", "Fs1s2", "Fs2s2"), "Ftt": ("Ftt",),
              "Fs_eta": ("Fs1_eta", "Fs2_eta"), "F_eta": ("F_eta",), "Fss_eta": (), "Fsss_eta2": ()}


@dataclasses.dataclass(frozen=True)
class GhostTables:
    """Kernel sums over the virtual ghost lattice of one wall (or one box corner), for
    one kernel at the scene's h and lattice spacing Delta.

    The ghosts of a plane wall sit on rows at distance (k + 1/2) Delta *beyond* the
    wall (k = 0, 1, ...), i.e. at normal offset s = d + (k + 1/2) Delta from a particle
    at distance d, and on the tangential lattice t = Delta Z^(D-1) around the particle.
    With F = W'(r)/r and eta^2 = EPS h^2, ``single[key]`` tabulates on ``grid`` (d in m)
    the sum over all ghosts of: ``W`` W [1/m^D]; ``Fs`` F s [1/m^(D+1)]; ``Fss`` F s^2
    and ``Ftt`` F t_1^2 [1/m^D]; ``Fss_eta`` F s^2/(r^2+eta^2) [1/m^(D+2)]; ``Fs_eta``
    F s r^2/(r^2+eta^2) [1/m^(D+1)]; ``F_eta`` F r^2/(r^2+eta^2) [1/m^(D+2)]; ``Fsss_eta2``
    F s^3/(r^2+eta^2)^2 [1/m^(D+3)] (the quadratic artificial viscosity).
    ``corner[key]`` tabulates on grid x grid (d1, d2) the same sums over the ghosts
    beyond *both* planes of a box corner (s1, s2 the two normal offsets, summed along
    the edge in 3D; ``Ftt`` along the edge).

    Attributes:
      spacing: Delta, m.  grid: (G,) distances, m.  corner_grid: (C,) distances, m.
      single: key -> (G,).  corner: key -> (C, C).
      moment: M_lat = -V sum F x_1^2 over the unbounded lattice (1 for exact sums).
      mass: V sum W over the unbounded lattice, self included (1 for exact sums).
    """

    spacing: float
    grid: np.ndarray
    corner_grid: np.ndarray
    single: dict
    corner: dict
    moment: float
    mass: float


def ghost_tables(scene, quantity: str) -> GhostTables:
    """Ghost tables for the kernel that ``quantity`` uses in ``scene``."""
    spacing = scene.volume ** (1.0 / scene.dim)
    return _ghost_tables(scene.kernels[quantity].name, scene.dim, float(scene.smoothing_length), float(spacing))


@functools.lru_cache(maxsize=None)
def _ghost_tables(name: str, dim: int, h: float, spacing: float, n_grid: int = 513, n_corner: int = 49) -> GhostTables:
    from sphjax.kernels import get_kernel
    kernel = get_kernel(name)
    R = kernel.support(h)
    eta2 = EPS * h * h
    n_t = int(math.ceil(R / spacing))

    def wf(r2):
        """W and F = W'/r (float64 numpy) at squared distances r2 (any shape)."""
        r = np.sqrt(np.asarray(r2, float))
        w = np.asarray(kernel.w(r, h, dim), float)
        f = np.asarray(kernel.grad_over_r(r, h, dim), float)
        inside = np.sqrt(r2) < R
        return np.where(inside, w, 0.0), np.where(inside, f, 0.0)

    k = np.arange(-n_t, n_t + 1) * spacing
    tang = np.stack(np.meshgrid(*([k] * (dim - 1)), indexing="ij"), -1).reshape(-1, dim - 1)
    t1, t2 = tang[:, 0], np.sum(tang**2, axis=1)
    rows = (np.arange(n_t + 1) + 0.5) * spacing

    grid = np.linspace(0.0, R, n_grid)
    s = grid[:, None, None] + rows[None, :, None]                  # (G, rows, 1)
    r2 = s * s + t2[None, None, :]
    w, f = wf(r2)
    single = {
        "W": w, "Fs": f * s, "Fss": f * s * s, "Ftt": f * t1**2, "Fss_eta": f * s * s / (r2 + eta2),
        "Fs_eta": f * s * r2 / (r2 + eta2), "F_eta": f * r2 / (r2 + eta2),
        "Fsss_eta2": f * s**3 / (r2 + eta2) ** 2}
    single = {key: v.sum(axis=(1, 2)) for key, v in single.items()}

    cgrid = np.linspace(0.0, R, n_corner)
    edge = k if dim == 3 else np.zeros(1)
    s1 = (cgrid[:, None] + rows[None, :])[:, None, :, None, None]   # (C, 1, rows, 1, 1)
    s2 = (cgrid[:, None] + rows[None, :])[None, :, None, :, None]   # (1, C, 1, rows, 1)
    e2 = (edge**2)[None, None, None, None, :]
    r2 = s1 * s1 + s2 * s2 + e2
    w, f = wf(r2)
    corner = {
        "W": w, "Fs1": f * s1, "Fs2": f * s2, "Fs1s1": f * s1 * s1, "Fs1s2": f * s1 * s2,
        "Fs2s2": f * s2 * s2, "Ftt": f * e2, "Fs1_eta": f * s1 * r2 / (r2 + eta2),
        "Fs2_eta": f * s2 * r2 / (r2 + eta2), "F_eta": f * r2 / (r2 + eta2)}
    corner = {key: np.broadcast_to(v, r2.shape).sum(axis=(2, 3, 4)) for key, v in corner.items()}

    full = np.stack(np.meshgrid(*([k] * dim), indexing="ij"), -1).reshape(-1, dim)
    w, f = wf(np.sum(full**2, axis=1))
    vol = spacing**dim
    moment = float(-vol * np.sum(f * full[:, 0] ** 2))
    mass = float(vol * np.sum(w))
    return GhostTables(spacing, grid, cgrid, single, corner, moment, mass)




class Lookup:
    """The ghost sums of one kernel at the particles' wall distances, interpolated linearly
    in the distance (bilinearly for box corners) from the tables' uniform grids, every key
    gathered at once (so differentiable in the distances).

    ``row(key)`` is the sum beyond each wall body on its own, a :class:`PerBody`;
    ``corner(key)`` the sum beyond both planes of each box corner, a :class:`PerCorner`;
    ``row_array`` and ``corner_array`` the same as (N, B) and (N, C) arrays.

    Args:
      tables: the kernel's :class:`GhostTables`.
      distance: (N, B) distance of each particle to each wall body, m.
      corners: the box corners, pairs of body indices (:func:`corner_pairs`).
      keys: the row keys to gather (``ROW_KEYS`` entries); the corner keys that correct
        them (``CORNERS_OF``) are gathered with them where the scene has corners.
      layout: ``lists`` or ``axis`` (:mod:`sphjax.effects.walls.bodies`).
    """

    def __init__(self, tables, distance, corners, keys=ROW_KEYS, layout: str = "lists"):
        self.tables, self.corners, self.layout = tables, corners, layout
        self.keys = tuple(k for k in ROW_KEYS if k in set(keys))
        self.corner_keys = tuple(k for k in CORNER_KEYS if any(k in CORNERS_OF[r] for r in self.keys))
        dt = distance.dtype
        n_grid = tables.grid.size
        u = jnp.clip(distance / float(tables.grid[1]), 0.0, n_grid - 1.0)
        i0 = jnp.minimum(jnp.floor(u).astype(jnp.int32), n_grid - 2)
        f = (u - i0)[..., None]
        stack = jnp.asarray(np.stack([tables.single[k] for k in self.keys], axis=-1), dt)      # (G, K)
        rows = (1.0 - f) * stack[i0] + f * stack[i0 + 1]                                      # (N, B, K)
        self._corners = None
        if corners and self.corner_keys:
            # every corner at once, from one table of 2x2 patches: one row gather per
            # particle and corner (four separate gathers per corner, each fused into every
            # consumer of every key, cost XLA:CPU several times the rest of the walls)
            cg = tables.corner_grid
            n = cg.size
            b1 = np.array([c[0] for c in corners])
            b2 = np.array([c[1] for c in corners])
            u = jnp.clip(distance[:, b1] / float(cg[1]), 0.0, n - 1.0)                       # (N, C)
            w = jnp.clip(distance[:, b2] / float(cg[1]), 0.0, n - 1.0)
            i0 = jnp.minimum(jnp.floor(u).astype(jnp.int32), n - 2)
            j0 = jnp.minimum(jnp.floor(w).astype(jnp.int32), n - 2)
            fu, fw = (u - i0)[..., None], (w - j0)[..., None]
            patch = jnp.asarray(_corner_patches(tables, self.corner_keys), dt)               # (P, 4, K)
            q = patch.at[i0 * (n - 1) + j0].get(mode="promise_in_bounds")                     # (N, C, 4, K)
            self._corners = ((1 - fu) * (1 - fw) * q[..., 0, :] + fu * (1 - fw) * q[..., 1, :]
                             + (1 - fu) * fw * q[..., 2, :] + fu * fw * q[..., 3, :])         # (N, C, K)
            rows, self._corners = jax.lax.optimization_barrier((rows, self._corners))
        else:
            rows = jax.lax.optimization_barrier(rows)
        self._rows = rows

    def row_array(self, key):
        """(N, B) sums of ``key`` beyond each body."""
        return self._rows[..., self.keys.index(key)]

    def row(self, key) -> PerBody:
        """The sums of ``key`` beyond each body, per body."""
        return PerBody.from_columns(self._rows, self.layout, self.keys.index(key))

    def row_sum(self, key):
        """(N,) the sum over the bodies of :meth:`row_array`."""
        return jnp.sum(self.row_array(key), axis=1)

    def corner_array(self, key):
        """(N, C) sums of ``key`` beyond both planes of each corner."""
        return self._corners[:, :, self.corner_keys.index(key)]

    def corner(self, key) -> PerCorner:
        """The sums of ``key`` beyond both planes of each corner, per corner."""
        return PerCorner.from_columns(self._corners, self.layout, self.corner_keys.index(key))


def _corner_patches(tables, keys=CORNER_KEYS):
    """The corner table as 2x2 patches, (C-1)^2 x 4 x K: patch i*(C-1)+j holds the entries
    (i, j), (i+1, j), (i, j+1), (i+1, j+1) of every key (the bilinear stencil)."""
    t = np.stack([tables.corner[k] for k in keys], axis=-1)                                  # (C, C, K)
    p = np.stack([t[:-1, :-1], t[1:, :-1], t[:-1, 1:], t[1:, 1:]], axis=2)
    return p.reshape(-1, 4, t.shape[-1])


def cut_fraction(scene, quantity, distance):
    """Share of the kernel mass of an unbounded lattice that lies beyond the walls, (N,),
    for the renormalisation of summation density (and the colour function); ``distance``
    is (N, B) in m."""
    from sphjax.effects.walls.geometry import corner_pairs
    corners = corner_pairs(scene)
    lat = ghost_tables(scene, quantity)
    sums = Lookup(lat, distance, corners, keys=("W",))
    vol = scene.volume
    ghost = vol * jnp.sum(sums.row_array("W"), axis=1)
    for c in range(len(corners)):
        ghost = ghost - vol * sums.corner_array("W")[:, c]
    return ghost / lat.mass
