"""Walls from signed-distance functions, as kernel sums over a virtual mirror lattice.

Each wall body is treated as its local tangent plane at the particle.  The part of the
kernel support beyond the plane is filled with virtual ghost particles: the mirror image
of an ideal fluid lattice (spacing Delta = V^(1/D), V the lattice volume per particle)
whose first row sits Delta/2 from the wall, i.e. ghost rows at (k + 1/2) Delta beyond the
wall, fixed in the wall's frame, and tangentially on the lattice through the particle.
The ghosts carry the particle's mass and mirrored velocity and a pressure extrapolated
from the particle: the wall-normal gradient from the Neumann condition dP/dn = rho g.n,
the tangential gradient from the fluid's own pressure sum, renormalised for the missing
kernel support.  All sums over ghosts depend only on the distance to the wall; they are
tabulated once per kernel and resolution, so a wall costs per-particle work plus one pair
term (the tangential gradient).  Summation density is renormalised by the ghosts' share
of the kernel mass (:func:`cut_fraction`).

Why this method (rather than ghost particles in the pair list, repulsive walls, or the
continuum kernel integrals this module used before):
  * a fluid lattice at rest against a flat wall feels exactly the kernel sums of an
    unbounded lattice, so a hydrostatic tank starts in equilibrium.  Continuum integrals
    differ from the lattice sums by ~5 % of the kernel-gradient integral in the first
    two layers (about 8 m/s^2 at the bottom of a 1 m tank), which drives a permanent
    circulation;
  * the mirrored normal velocity doubles the continuity term of a wall at rest
    (2 m v.n sum F s rather than half that), so a layer pressed against the wall is as
    stiff as the bulk; with the plain integral the whole tank bounces slowly on a soft
    layer and p(y) is off by tens of per cent;
  * for the continuity term, where a particle approaches the wall in a flow that turns
    along it (a stagnation flow), the ghosts' velocities are the mirror image of the
    fluid's velocity field at their mirror points (linear from the particle with the
    fluid's velocity gradient), not of the particle's own velocity alone: with the latter
    such a flow reads as a compression, and a particle that reaches the wall from the bulk
    keeps a density surplus that holds the first layer off the wall at too high a pressure
    (:func:`_extrapolated_ghost_rate`, which also says why flows leaving a wall keep the
    mirrored particle velocity);
  * ghosts fixed in the wall frame come closer as a particle approaches, so the wall
    push grows smoothly as the distance shrinks (ghosts locked to the particle leave it
    flat below Delta/2 and an unstable mode along the wall);
  * at corners of the domain box the region beyond both planes is counted once
    (inclusion-exclusion with the doubly mirrored quadrant, a wedge along 3D edges);
  * mirror ghosts in the pair list would need every pair evaluated once per wall and
    corner (4-8x the pair work in a box), and repulsive walls get the pressure wrong.
Limits: three-plane corners in 3D (octants) and corners involving curved solids are not
corrected; a curved wall is its tangent plane at each particle; the virtual lattice is
square (cubic), so hex / HCP fills see a slightly different ghost lattice.
Distances and normals come from the SDF, so the wall terms are differentiable in the
SDF's parameters (the tables are interpolated linearly in the distance).  A position
projection is the last line of defence that keeps particles out.
"""
from __future__ import annotations

import dataclasses
import functools
import itertools
import math
from typing import ClassVar

import jax
import jax.numpy as jnp
import numpy as np

from sphjax.impulse import recorded_bodies
from sphjax.neighbors import materialise

from sphjax.effects.base import Effect
from sphjax.geometry.sdf import safe_norm, shape_sdf

PROJECTION_MARGIN = 0.1  # keep particles at least 0.1 dx from every wall
EPS = 0.01               # eta^2 = EPS h^2, as in the viscosity and diffusion pair terms
GRADIENT_FLOOR = 0.1     # regularisation of the fluid moment matrix in the walls' velocity gradient
MOMENT_FLOOR = 0.1       # the walls' fluid moment matrix is kept >= 0.1 M_lat (see _floored)


# ------------------------------------------------------------------ ghost tables
ROW_KEYS = ("W", "Fs", "Fss", "Ftt", "Fss_eta", "Fs_eta", "F_eta")
CORNER_KEYS = ("W", "Fs1", "Fs2", "Fs1s1", "Fs1s2", "Fs2s2", "Ftt", "Fs1_eta", "Fs2_eta", "F_eta")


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
    F s^3/(r^2+eta^2)^2 [1/m^(D+3)] (the quadratic artificial viscosity, not in ``ROW_KEYS``).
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
        with jax.ensure_compile_time_eval():
            r = jnp.asarray(np.sqrt(r2))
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


# ------------------------------------------------------------------ geometry
def wall_geometry(scene, params, position):
    """Distance (N, B) in m and unit normal into the fluid (N, B, D) for every wall body."""
    ds, ns = [], []
    dim = scene.dim
    for body in scene.walls:
        if body.kind == "plane":
            x = position[:, body.axis]
            d = (x - body.value) if body.side < 0 else (body.value - x)
            nrm = jnp.zeros((dim,), position.dtype).at[body.axis].set(-float(body.side))
            ds.append(d)
            ns.append(jnp.broadcast_to(nrm, position.shape))
        elif body.kind == "piston":
            # the moving paddle x[axis] = X(t), fluid on the side of larger x
            d = position[:, body.axis] - _piston(params)["position"].astype(position.dtype)
            nrm = jnp.zeros((dim,), position.dtype).at[body.axis].set(1.0)
            ds.append(d)
            ns.append(jnp.broadcast_to(nrm, position.shape))
        else:
            p = params["solids"][body.name]
            f = lambda x, kind=body.kind, p=p: shape_sdf(kind, x, p)
            d, g = jax.vmap(jax.value_and_grad(f))(position)
            ds.append(d)
            ns.append(g / safe_norm(g)[:, None])
    if not ds:
        n = position.shape[0]
        return jnp.zeros((n, 0), position.dtype), jnp.zeros((n, 0, dim), position.dtype)
    return jnp.stack(ds, axis=1), jnp.stack(ns, axis=1)


def _piston(params):
    if "wavemaker" not in params:
        raise ValueError("a piston wall needs the paddle's state at the current time in params['wavemaker'] "
                         "(use Simulation.at_time(params, time))")
    return params["wavemaker"]


def wall_velocity(scene, params, dtype):
    """Velocity of every wall body (B, D) in m/s, or None when all walls are at rest (the
    moving one is the ``piston`` of the wavemaker, along its axis)."""
    moving = [k for k, b in enumerate(scene.walls) if b.kind == "piston"]
    if not moving:
        return None
    u = jnp.zeros((len(scene.walls), scene.dim), dtype)
    for k in moving:
        u = u.at[k, scene.walls[k].axis].set(_piston(params)["velocity"].astype(dtype))
    return u


def corner_pairs(scene) -> tuple:
    """Index pairs (b1, b2) of domain-box planes (the piston counts as the lower x face) on
    different axes (perpendicular walls)."""
    planes = [(k, b.axis) for k, b in enumerate(scene.walls) if b.kind in ("plane", "piston")]
    return tuple((a, b) for (a, ax_a), (b, ax_b) in itertools.combinations(planes, 2) if ax_a != ax_b)


class _Sums:
    """Ghost sums of one kernel at the current distances: ``row(key)`` (N, B), one entry
    per wall body, and ``corner(key, c)`` (N,) for box-corner pair c.  Linear (bilinear
    for corners) interpolation on the tables' uniform grids, all keys gathered at once,
    so differentiable in the distances.  ``keys`` are the row keys gathered (default
    ``ROW_KEYS``)."""

    def __init__(self, tables, distance, corners, keys=ROW_KEYS):
        self.tables, self.corners, self.keys = tables, corners, keys
        self.d = distance                                     # (N, B)
        dt = distance.dtype
        n_grid = tables.grid.size
        u = jnp.clip(distance / float(tables.grid[1]), 0.0, n_grid - 1.0)
        i0 = jnp.minimum(jnp.floor(u).astype(jnp.int32), n_grid - 2)
        f = (u - i0)[..., None]
        stack = jnp.asarray(np.stack([tables.single[k] for k in keys], axis=-1), dt)         # (G, K)
        rows = (1.0 - f) * stack[i0] + f * stack[i0 + 1]                                    # (N, B, K)
        self._corners = None
        if corners:
            # every corner at once, from one table of 2x2 patches: one row gather per
            # particle and corner (four separate gathers per corner, each fused into every
            # consumer of every key, cost XLA:CPU several times the rest of the walls)
            cg = tables.corner_grid
            n = cg.size
            b1 = np.array([c[0] for c in corners])
            b2 = np.array([c[1] for c in corners])
            u = jnp.clip(distance[:, b1] / float(cg[1]), 0.0, n - 1.0)                     # (N, C)
            w = jnp.clip(distance[:, b2] / float(cg[1]), 0.0, n - 1.0)
            i0 = jnp.minimum(jnp.floor(u).astype(jnp.int32), n - 2)
            j0 = jnp.minimum(jnp.floor(w).astype(jnp.int32), n - 2)
            fu, fw = (u - i0)[..., None], (w - j0)[..., None]
            patch = jnp.asarray(_corner_patches(tables), dt)                                # (P, 4, K)
            q = patch.at[i0 * (n - 1) + j0].get(mode="promise_in_bounds")                   # (N, C, 4, K)
            self._corners = ((1 - fu) * (1 - fw) * q[..., 0, :] + fu * (1 - fw) * q[..., 1, :]
                             + (1 - fu) * fw * q[..., 2, :] + fu * fw * q[..., 3, :])       # (N, C, K)
            rows, self._corners = jax.lax.optimization_barrier((rows, self._corners))
        else:
            rows = jax.lax.optimization_barrier(rows)
        self._rows = rows

    def row(self, key):
        return self._rows[..., self.keys.index(key)]

    def corner(self, key, c):
        return self._corners[:, c, CORNER_KEYS.index(key)]


def _corner_patches(tables):
    """The corner table as 2x2 patches, (C-1)^2 x 4 x K: patch i*(C-1)+j holds the entries
    (i, j), (i+1, j), (i, j+1), (i+1, j+1) of every key (the bilinear stencil)."""
    t = np.stack([tables.corner[k] for k in CORNER_KEYS], axis=-1)                          # (C, C, K)
    p = np.stack([t[:-1, :-1], t[1:, :-1], t[:-1, 1:], t[1:, 1:]], axis=2)
    return p.reshape(-1, 4, t.shape[-1])


def cut_fraction(scene, quantity, distance):
    """Share of the kernel mass of an unbounded lattice that lies beyond the walls, (N,),
    for the renormalisation of summation density; ``distance`` is (N, B) in m."""
    lat = ghost_tables(scene, quantity)
    corners = corner_pairs(scene)
    sums = _Sums(lat, distance, corners)
    vol = scene.volume
    ghost = vol * jnp.sum(sums.row("W"), axis=1)
    for c in range(len(corners)):
        ghost = ghost - vol * sums.corner("W", c)
    return ghost / lat.mass


def body_cut_fractions(scene, quantity, distance):
    """Share of the kernel mass of an unbounded lattice that lies beyond each wall body on
    its own (its tangent plane; no corner correction), (N, B) for ``distance`` (N, B) in m."""
    lat = ghost_tables(scene, quantity)
    return scene.volume * _Sums(lat, distance, (), keys=("W",)).row("W") / lat.mass


# ------------------------------------------------------------------ the effect
def _pair_ends(ctx, a):
    """(a at the i end, a at the j end), each (P, ...), of a per-particle array (N, ...),
    for either pair layout of :class:`PairContext` (pair list, or rows with i = None)."""
    if ctx.i is None:
        k = ctx.j.shape[0] // a.shape[0]
        a_i = jnp.broadcast_to(a[:, None], (a.shape[0], k) + a.shape[1:]).reshape((-1,) + a.shape[1:])
    else:
        a_i = a[ctx.i]
    return a_i, a[ctx.j]


def _components(n):
    """Per-body unit normals (N, B, D) as nested lists [b][k] of (N,) arrays.

    The wall terms are written component by component on (N,) arrays: XLA:CPU turns
    einsums and matmuls over (N, B, D, D) batches of tiny matrices into batched dots that
    cost more than all the fluid pair terms together (measured: the walls' per-particle
    terms took 71 % of the 20k-particle dam-break rates this way), while elementwise code
    on (N,) arrays fuses into a few loops."""
    return [[n[:, b, k] for k in range(n.shape[2])] for b in range(n.shape[1])]


def _gain_lists(scene, fields, n, sums):
    """K_i, dimensionless, as nested lists K[i][k] of (N,) arrays: maps the pressure
    acceleration of particle i to the extra acceleration from the ghosts' tangential
    pressure gradient.

    For a pressure field of gradient G the symmetric fluid sum
    A_i = -sum_j m_j (P_i/rho_i^2 + P_j/rho_j^2) grad W_ij, plus the ghosts' constant
    term (which cancels its wall-normal imbalance), equals -(1/rho) M_F G, with M_F the
    fluid's moment matrix (the unbounded lattice's M_lat I minus the ghosts').  The ghosts'
    tangential share is (m/rho^2) T G with T = sum_b Ftt_b (I - n_b n_b) (minus corner
    wedges), so K = -(m/rho) T M_F^{-1}.  Using the symmetric rather than the difference
    form lets a particle where the wall meets the free surface see ghosts truncated like
    its fluid neighbours.  K vanishes away from walls.

    Box corners: the ghosts beyond both planes are the doubly mirrored fluid, whose
    pressure follows the Neumann condition dP/dn = rho g.n across both planes, so they
    carry no share of the fluid's tangential-gradient estimate along either normal (only
    along a 3D edge, tangential to both).  Each plane's row sums do extrapolate the
    estimate into that quadrant (plane 1's ghosts there along n2, plane 2's along n1), so
    their quadrant parts, sum over the quadrant of F (t t - s n t) for each plane, are
    removed from T and the edge part kept once (and the quadrant's hydrostatic term needs
    no correction).  At an impact in a corner the estimate is dominated by the impact and
    by the thin film's missing neighbours, not by a pressure gradient; extrapolated beyond
    the other wall it pushed the film's particles into the corner and up the wall with work
    that no continuity term pays for (issue 5, the violent impact).

    ``n`` (N, B, D) are the walls' normals and ``sums`` the pressure kernel's
    :class:`_Sums` at their distances, shared with the other wall terms (computed once:
    XLA does not always merge a second evaluation of the SDF and the table lookups).
    """
    lat = sums.tables
    corners = sums.corners
    dim = scene.dim
    nb = _components(n)
    fss, ftt = sums.row("Fss"), sums.row("Ftt")           # (N, B)
    eye = lambda i, j: 1.0 if i == j else 0.0
    tang = [[sum(ftt[:, b] * (eye(i, j) - nb[b][i] * nb[b][j]) for b in range(len(nb)))
             for j in range(dim)] for i in range(dim)]
    ghost = [[sum(fss[:, b] * nb[b][i] * nb[b][j] for b in range(len(nb))) + tang[i][j]
              for j in range(dim)] for i in range(dim)]
    for c, (b1, b2) in enumerate(corners):
        n1, n2 = nb[b1], nb[b2]
        f11, f12, f22, fe = (sums.corner(k, c) for k in ("Fs1s1", "Fs1s2", "Fs2s2", "Ftt"))
        for i in range(dim):
            for j in range(dim):
                qtt = fe * (eye(i, j) - n1[i] * n1[j] - n2[i] * n2[j])
                ghost[i][j] = ghost[i][j] - (f11 * n1[i] * n1[j] + f12 * (n1[i] * n2[j] + n2[i] * n1[j])
                                             + f22 * n2[i] * n2[j] + qtt)
                # the quadrant's share of both planes' tangential sums, sum F (t t - s n t):
                # plane b1's ghosts there sit at t = -s2 n2 (+ edge), so f22 n2 n2 + f12 n1 n2,
                # plane b2's give f11 n1 n1 + f12 n2 n1, and each the edge part qtt, which the
                # doubly mirrored quadrant keeps once (see the docstring)
                tang[i][j] = tang[i][j] - (f11 * n1[i] * n1[j] + f12 * (n1[i] * n2[j] + n2[i] * n1[j])
                                           + f22 * n2[i] * n2[j] + qtt)
    return _gain_from(lat, fields, ghost, tang)


def _gain_from(lat, fields, ghost, tang):
    """K = -(m/rho) T M_F^{-1} (:func:`_gain_lists`) from the ghosts' moment sums ``ghost`` and
    their tangential part ``tang``, nested lists [i][j] of (N,) arrays."""
    dim = len(ghost)
    eye = lambda i, j: 1.0 if i == j else 0.0
    if dim == 3:
        # fusion barriers: XLA:CPU otherwise copies the moment sums and the adjugate into
        # each of K's nine components (the 3D coast's step: 12 fused loops of ~750
        # instructions each); with them the 3D step runs ~10 % faster (tsunami_coast_3d,
        # 20 steps, in-process A/B, 2026-12-18).  In 2D (four components) they made the
        # design flume's forward rollout 4-13 % slower, so 2D goes without.
        ghost, tang = materialise((ghost, tang))
    vol = fields["mass"] / fields["density"]
    fluid = [[lat.moment * eye(i, j) + vol * ghost[i][j] for j in range(dim)] for i in range(dim)]
    inv = _inverse_small(_floored(fluid, MOMENT_FLOOR * lat.moment))
    if dim == 3:
        inv = materialise(inv)
    return [[-vol * sum(tang[i][j] * inv[j][k] for j in range(dim)) for k in range(dim)] for i in range(dim)]


def _floored(m, floor):
    """m + lam I with lam = max(0, floor - g), g = min_i (m_ii - sum_{j != i} |m_ij|) the
    Gershgorin lower bound of the symmetric matrix m's smallest eigenvalue: its
    eigenvalues are then at least ``floor``.  Nested lists m[i][j] of (N,) arrays.

    The walls' fluid moment matrix M_F is the full lattice's M_lat I minus every body's
    ghost moments.  Against one wall, or in a box corner (corrected by inclusion-exclusion),
    the bound stays well above the floor of 0.1 M_lat (``MOMENT_FLOOR``): its smallest value
    over the frames of the 2D dam break, hydrostatic tank and beach was 0.21-0.29 M_lat
    (2026-12-17), so the floor changes nothing there.  Where the ghost regions of two
    or three solids overlap (a pocket between a breakwater's foot and a beach toe, with
    particles within 0.7 dx of three walls) the sum counts the overlap more than once,
    M_F nears singular or turns indefinite, and its inverse in the tangential gain K
    threw the pocket's particles out at hundreds of m/s within a few steps."""
    dim = len(m)
    g = None
    for i in range(dim):
        row = m[i][i] - sum(jnp.abs(m[i][j]) for j in range(dim) if j != i)
        g = row if g is None else jnp.minimum(g, row)
    lam = jnp.maximum(floor - g, 0.0)
    return [[m[i][j] + (lam if i == j else 0.0) for j in range(dim)] for i in range(dim)]


def _inverse_small(m):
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
    raise ValueError(f"walls: no closed-form inverse for dimension {dim}")


def _velocity_gradient(gradient_sum, dim, lattice_moment):
    """G[k][p] = d v_k / d x_p, nested lists of (N,) arrays: S (M + GRADIENT_FLOOR M_lat I)^{-1}
    from the walls' pair sum (see :func:`_extrapolated_ghost_rate`)."""
    pairs = _upper(dim)
    moment = [[gradient_sum[:, dim * dim + pairs.index((min(k, q), max(k, q)))] + (GRADIENT_FLOOR * lattice_moment
                                                                                  if k == q else 0.0)
               for q in range(dim)] for k in range(dim)]
    inv = _inverse_small(moment)
    return [[sum(gradient_sum[:, k * dim + q] * inv[q][p] for q in range(dim)) for p in range(dim)]
            for k in range(dim)]


def _extrapolated_ghost_rate(gradient_sum, nb, normal, lattice_moment, own_fill, lattice_fill, wall_strain):
    """The share of the walls' continuity rate that follows from the fluid's velocity
    gradient, (N,) kg/m^3/s: in a stagnation flow against a wall, the ghosts' spreading
    along it.

    A ghost at normal offset s and tangential offset t from particle i (wall at distance
    d, normal n) carries the mirror image of the velocity at its mirror point
    x_i + (s - 2d) n + t, extrapolated linearly from the particle with the velocity
    gradient G (G_kq = dv_k/dx_q).  Then
      v_i - v_g = [2 v.n + (s - 2d) n.G.n + n.G.t] n - (s - 2d) (G n)_t - G_tt t,
    and the sum of m (v_i - v_g) . grad_i W over the ghost lattice, grad_i W = F (s n - t),
    is (terms odd in t cancel)
      2 m (v.n) Fs + m (n.G.n) (Fss - 2 d Fs) + m tr_t(G) Ftt.
    The first term is the mirrored particle velocity (in :meth:`Walls._body_lists`); this
    returns the rest with the ghosts' tangential divergence from incompressibility,
    tr_t(G) = -n.G.n:  m (n.G.n) (Fss - 2 d Fs - Ftt) (at d = dx/2, Wendland C2,
    h = 1.3 dx: -0.035 rho n.G.n from the normal part, +0.21 rho n.G.n from the tangential
    one).  The measured trace of G is not used for tr_t: it is the O(Ma^2) compression
    plus noise, and feeding it back stiffens the wall layer's acoustic response (the long
    still-water tank's start-up transient grew from 0.0092 to 0.0113 sqrt(gH) with it).

    The normal strain rate that the ghosts are extrapolated with is limited: it is the
    minmod of two one-sided estimates, the bulk side n.G.n (from the fluid neighbours) and
    the wall side (v - U).n / d (the no-penetration condition: the normal velocity goes
    from 0 at the wall to (v - U).n at the particle), and it is used only where both are
    compressive, min(0, max(n.G.n, (v - U).n / d)).  That is the stagnation flow of a
    particle approaching the wall while the flow turns along it (the run-up at the far
    wall of a dam break), where the mirrored particle velocity alone reads a compression
    of about 0.18 rho |n.G.n|: a particle that reaches the wall from the bulk then
    carries a density surplus that the wall force, from the ghosts' fixed lattice,
    answers by holding the first layer farther out at a higher pressure (the Buchner probe
    read 0.75-0.77 for 0.54), and the no-tension floor (rho >= rho0) keeps every such
    compression.  The limiter takes the smaller slope, as in a MUSCL reconstruction, so
    the ghosts' field is never steeper than the particle's own approach to the wall
    supports, and it is continuous in v, d and G.  Where the flow leaves a wall
    (n.G.n > 0: the back wall of a collapsing column) the mirrored particle velocity
    misses the ghosts' convergence along the wall and reads a false expansion, which the
    floor bounds by the particle's own pressure; the share is not applied there.  Applied
    there it does harm: on a first layer that lags behind the receding bulk (measured at
    the back wall of the 2D dam break: the first layer at 0.003 m/s, the second and third
    at 0.02-0.035 m/s) n.G.n is the layers' separation rate, and the compression it adds
    holds the first layer at a higher pressure, which drives the layers apart.  The
    column height at the back wall then ran 14.7 % above Martin & Moyce's Table 6 with
    the unlimited two-sided share (12.5 % with the measured tangential trace instead of
    -n.G.n, 10.8 % with the minmod of both signs, 9.2 % without any share; limit 10 %).

    G = S (M + 0.1 M_lat I)^{-1}: S = sum_j V_j (v_j - v_i) (x) grad_i W_ij and
    M = -sum_j V_j F_ij x_ij (x) x_ij, the fluid's own moment matrix (both from
    :meth:`Walls.pair`), so G is first-order exact where the wall or a free surface cuts the
    support.  The floor keeps G bounded where the support is nearly empty (for a linear
    field G = G_true M (M + 0.1 M_lat I)^{-1}, never larger than G_true); the lattice's moment
    matrix with the ghosts removed is not used: where two bodies' ghost lattices overlap (a
    solid on the floor) it is near singular.  The share is scaled by the fluid's fill of the
    support, (V_i W(0) + sum_j V_j W_ij) / (the kernel mass a full lattice puts on the fluid
    side), clipped to [0, 1]: the ghost sums mirror a full lattice, and where a free surface
    cuts the support (the top of a column at a wall, a run-up sheet, a splash) the mirrored
    fluid is cut too.  Box-corner quadrants are counted once per wall in this share (no
    inclusion-exclusion).

    Args:
      gradient_sum: (N, D*D + D(D+1)/2 + 1): S_kq at index k*D + q, then the upper triangle
        of M (:func:`_upper` order), then sum_j V_j W_ij; 1/s, dimensionless, dimensionless.
      nb: wall normals [b][k] of (N,) arrays.
      normal: per body b, m (Fss - 2 d Fs - Ftt), (N,) kg/m^3.
      lattice_moment: M_lat of the ghost tables.
      own_fill: V_i W(0), (N,).  lattice_fill: the lattice's kernel mass on the fluid side, (N,).
      wall_strain: per body b, the wall-side slope (v - U).n / d, (N,) 1/s (d at least the
        projection margin).
    """
    dim = len(nb[0])
    grad = _velocity_gradient(gradient_sum, dim, lattice_moment)   # G[k][p] = d v_k / d x_p
    rate = jnp.zeros_like(gradient_sum[:, 0])
    for b, n in enumerate(nb):
        strain = sum(n[k] * grad[k][p] * n[p] for k in range(dim) for p in range(dim))   # n.G.n, 1/s
        # minmod of the bulk-side and wall-side slopes, compressive only
        rate = rate + normal[b] * jnp.minimum(0.0, jnp.maximum(strain, wall_strain[b]))
    fill = jnp.clip((own_fill + gradient_sum[:, -1]) / lattice_fill, 0.0, 1.0)
    return fill * rate


def _wall_setup(scene, rho, d):
    """What both layouts of the wall terms start from: the ghosts' mass m, the box corners,
    the quadratic viscosity's beta and the pressure kernel's :class:`_Sums` at ``d``."""
    # the ghosts are the wall's own lattice: they carry the lattice mass rho0 V, not the
    # particle's (the same in ordinary scenes; a design study's partly removed fluid
    # particles still feel the full wall)
    m = jnp.asarray(scene.mass, rho.dtype)
    corners = corner_pairs(scene)
    beta = scene.config.artificial_viscosity.beta if scene.has("viscosity.artificial") else 0.0
    # the quadratic viscosity's key rides in the same table gather (a second gather costs
    # more than the term itself)
    keys = ROW_KEYS + ("Fsss_eta2",) if beta > 0.0 else ROW_KEYS
    return m, corners, beta, _Sums(ghost_tables(scene, "pressure"), d, corners, keys=keys)


def _upper(dim):
    """Index pairs (k, l), k <= l, of the independent entries of a symmetric D x D matrix."""
    return [(k, l) for k in range(dim) for l in range(k, dim)]


def _stack_bodies(acc_b):
    """Lists acc[b][k] of (N,) arrays -> (N, B, D)."""
    return jnp.stack([jnp.stack(acc, -1) for acc in acc_b], 1)


@dataclasses.dataclass(frozen=True)
class Walls(Effect):
    """Wall terms of the virtual mirror lattice (see the module docstring).

    Per particle i and wall b at distance d with normal n (into the fluid), ghosts at
    x_g = x_i - s n + t carry the lattice mass m = rho0 V, density rho_i, the mirrored velocity
    (v_i - v_g = 2 (v.n) n; 2 v for no-slip) and pressure P_g = P_i - rho_i (g.n) s + G_t.t.
    With the tabulated ghost sums of :class:`GhostTables` (minus corner quadrants):
      pressure     a += -(2 m P/rho^2) Fs n + (m/rho) (g.n) Fss n + K (A + const)
      continuity   drho/dt += 2 m (v.n) Fs + m e (Fss - 2 d Fs - Ftt),  e = min(0, max(n.G.n, v.n / d))
      artificial   a += (2 alpha c0 h m/rho) min(v.n, 0) Fss_eta n
                   - (4 beta h^2 m/rho) min(v.n, 0)^2 Fsss_eta2 n   (quadratic term, beta > 0)
      laminar      a += (4 nu m/rho) F_eta (v.n) n  (free slip) or (4 nu m/rho) F_eta v
      Molteni      drho/dt += 2 delta h c0 m rho0 (g.n) Fs_eta / (rho c0^2)
    For a moving wall (the wavemaker's piston, velocity U) the ghosts mirror the velocity
    relative to the wall: v.n becomes (v - U).n (and v becomes v - U in the no-slip term).
    where K is :func:`_gain_lists` (applied in ``after_pairs`` to the fluid pressure sum A)
    and G the fluid's velocity gradient (:func:`_extrapolated_ghost_rate`, also applied in
    ``after_pairs``, from the pair sum of :meth:`pair`).
    Fourtakas diffusion sees no wall term: the ghosts are hydrostatic.  Units: SI, with
    a in m/s^2 and drho/dt in kg/m^3/s.
    """

    name: str = "walls"

    reads_reduced: ClassVar[tuple] = ("pressure", "walls")

    def pair(self, ctx):
        """With continuity density and ``walls.stagnation_continuity``: the fluid's velocity-gradient sum
        sum_j V_j (v_j - v_i) (x) grad_i W_ij (D*D entries, row-major, 1/s) and its moment
        matrix -sum_j V_j F_ij x_ij (x) x_ij (the upper triangle) and the Shepard sum
        sum_j V_j W_ij, at both ends of every pair, (P, D*D + D(D+1)/2 + 1): :meth:`after_pairs` makes the velocity gradient that the ghosts'
        velocities are extrapolated with (:func:`_extrapolated_ghost_rate`)."""
        s = ctx.scene
        if s.density_method != "continuity" or not s.walls or not s.config.walls.stagnation_continuity:
            return {}
        f = ctx.grad_over_r("pressure")
        (rho_i, rho_j), (m_i, m_j) = ctx.rho, ctx.m
        dim = s.dim
        t = jnp.stack([-ctx.dv[:, k] * ctx.dx[:, l] * f for k in range(dim) for l in range(dim)]
                      + [-ctx.dx[:, k] * ctx.dx[:, l] * f for k, l in _upper(dim)] + [ctx.w("pressure")], -1)
        return {"velocity_gradient_sum": ((m_j / rho_j)[:, None] * t, (m_i / rho_i)[:, None] * t)}

    def after_pairs(self, scene, params, fields, walls, reduced, own):
        """K_i A_i: the tangential gain (:func:`_gain_lists`, per particle, computed once in
        :meth:`particle` and handed back as ``own["wall_gain"]``) applied to the fluid's
        symmetric pressure sum A_i (the pressure effect's reduced pair terms).  Summed per
        pair this would be sum_j K_i m_j T_ij = K_i A_i, so it is applied once per particle,
        after the reduction.  Returns (N, D) m/s^2 as ``acceleration`` and again as
        ``wall_pair_acceleration`` (for the impulse record).  With continuity density also
        the velocity-gradient share of the walls' continuity term (N,) kg/m^3/s as
        ``density_rate`` (:func:`_extrapolated_ghost_rate`, from this effect's own pair sum)."""
        dim = scene.dim
        out = {}
        gain = own.get("wall_gain")                              # [i][k] of (N,)
        if gain is not None and "acceleration" in reduced.get("pressure", {}):
            a_p = reduced["pressure"]["acceleration"]           # (N, D)
            acc = jnp.stack([sum(gain[i][k] * a_p[:, k] for k in range(dim)) for i in range(dim)], -1)
            out.update(acceleration=acc, wall_pair_acceleration=acc)
        cont = own.get("wall_continuity")
        if cont is not None and "velocity_gradient_sum" in reduced.get("walls", {}):
            rate_fn = _ghost_rate_axis if _body_axis(scene) else _extrapolated_ghost_rate
            out["density_rate"] = rate_fn(reduced["walls"]["velocity_gradient_sum"], *cont)
        return out

    def particle(self, scene, params, fields, walls):
        """Per-particle wall terms: ``acceleration`` (N, D), ``density_rate`` (N,) with
        continuity density, per-body ``wall_acceleration`` (N, B, D) when the scene records
        the impulse (box-corner corrections go to the body whose normal they act along, so
        the bodies' sum is the particle's wall term), and ``wall_gain`` and
        ``wall_continuity`` (the coefficients of :func:`_extrapolated_ghost_rate`) for
        :meth:`after_pairs`."""
        d, n = walls                                   # (N, B), (N, B, D)
        if d.shape[1] == 0:
            return {}
        if _body_axis(scene):
            acc_k, drho, gain, cont = _body_axis_terms(scene, params, fields, walls)
            out = {"acceleration": jnp.stack([jnp.sum(a, axis=0) for a in acc_k], -1)}
        else:
            acc_b, drho, gain, cont = self._body_lists(scene, params, fields, walls)
            out = {"acceleration": jnp.stack([sum(acc[k] for acc in acc_b) for k in range(scene.dim)], -1)}
        if scene.density_method == "continuity":
            out["density_rate"] = drho
            if cont is not None:
                out["wall_continuity"] = cont
        if scene.has("impulse"):
            # per recorded wall (impulse.parts), for the impulse record, and the total, from
            # which the record takes the share of the walls it lumps together.  XLA:CPU
            # recomputes each split-out body's terms in this second consumer (+17 % flops in
            # the 2D beach's rates with all five walls split out); optimization barriers do
            # not stop it (they are gone from the compiled module), and summing the total
            # from the stack instead made it worse (+27 %), so only the walls the record
            # needs one by one are split out
            rec = list(recorded_bodies(scene))
            out["wall_particle_acceleration"] = out["acceleration"]
            if not rec:
                out["wall_acceleration"] = jnp.zeros((d.shape[0], 0, scene.dim), d.dtype)
            elif _body_axis(scene):
                out["wall_acceleration"] = jnp.transpose(jnp.stack([a[jnp.asarray(rec)] for a in acc_k], -1),
                                                         (1, 0, 2))
            else:
                out["wall_acceleration"] = _stack_bodies([acc_b[k] for k in rec])
        if gain is not None:
            out["wall_gain"] = gain
        return out

    def body_terms(self, scene, params, fields, walls):
        """Acceleration of each particle due to each wall body (N, B, D), m/s^2, and the
        wall density rate (N,), kg/m^3/s, without the tangential gain's share of the
        fluid pressure sum (:meth:`after_pairs`, which acts along the walls) and without
        the velocity-gradient share of the continuity term (which needs the pair sums).  Box-corner
        corrections go to the body whose normal they act along, so the bodies' sum is the
        particle's per-particle wall term.  Used by :func:`sphjax.recorders.wall_pressure`."""
        if _body_axis(scene):
            acc_k, drho, _, _ = _body_axis_terms(scene, params, fields, walls)
            return jnp.transpose(jnp.stack(acc_k, -1), (1, 0, 2)), drho
        acc_b, drho, _, _ = self._body_lists(scene, params, fields, walls)
        return _stack_bodies(acc_b), drho

    def _body_lists(self, scene, params, fields, walls):
        """Wall terms as lists: acc[b][k] (N,) per body and component, drho (N,) (without
        the velocity-gradient share, :func:`_extrapolated_ghost_rate`), the tangential gain
        K[i][k] (:func:`_gain_lists`; None without the pressure effect) and the
        coefficients of the velocity-gradient share (None unless continuity density and
        ``walls.stagnation_continuity``)."""
        d, n = walls
        dim, n_body = scene.dim, d.shape[1]
        rho, p, v = fields["density"], fields["pressure"], fields["velocity"]
        m, corners, beta, sums = _wall_setup(scene, rho, d)
        nb = _components(n)
        g = params["gravity"]
        vk = [v[:, k] for k in range(dim)]
        gn = [sum(nb[b][k] * g[k] for k in range(dim)) for b in range(n_body)]
        wall_v = wall_velocity(scene, params, v.dtype)
        if wall_v is not None:          # ghosts mirror the velocity relative to a moving wall
            rel = [[vk[k] - wall_v[b, k] for k in range(dim)] for b in range(n_body)]
        else:
            rel = [vk] * n_body
        vn = [sum(nb[b][k] * rel[b][k] for k in range(dim)) for b in range(n_body)]
        acc = [[jnp.zeros_like(rho) for _ in range(dim)] for _ in range(n_body)]
        drho = jnp.zeros_like(rho)
        gain = cont = None

        def add_along_normal(b, mag):
            for k in range(dim):
                acc[b][k] = acc[b][k] + mag * nb[b][k]

        if scene.has("pressure"):
            c_p, c_g = -2.0 * m * p / rho**2, m / rho
            fs, fss = sums.row("Fs"), sums.row("Fss")
            const_mag = [c_p * fs[:, b] for b in range(n_body)]
            hydro_mag = [c_g * gn[b] * fss[:, b] for b in range(n_body)]
            for c, (b1, b2) in enumerate(corners):
                q = lambda key: sums.corner(key, c)
                # the quadrant's P_i is counted by both planes, so once too many; its
                # hydrostatic parts, -rho (g.n1) s1 from plane b1 and -rho (g.n2) s2 from b2,
                # are each counted once, which is the doubly mirrored ghosts' pressure
                # (no correction; the tangential-gradient share is removed in _gain_lists)
                const_mag[b1] = const_mag[b1] - c_p * q("Fs1")
                const_mag[b2] = const_mag[b2] - c_p * q("Fs2")
            # the tangential gain (see ``after_pairs``) acts on the fluid's symmetric pressure
            # acceleration plus these constant terms, which cancel its wall-normal part
            gain = _gain_lists(scene, fields, n, sums)
            for b in range(n_body):
                const = [const_mag[b] * nb[b][k] for k in range(dim)]
                for i in range(dim):
                    acc[b][i] = (acc[b][i] + const[i] + hydro_mag[b] * nb[b][i]
                                 + sum(gain[i][k] * const[k] for k in range(dim)))
        if scene.density_method == "continuity":
            fs = sums.row("Fs")
            drho = drho + 2.0 * m * sum(vn[b] * fs[:, b] for b in range(n_body))
        if scene.density_method == "continuity" and scene.config.walls.stagnation_continuity:
            fss, ftt = sums.row("Fss"), sums.row("Ftt")
            normal = [m * (fss[:, b] - 2.0 * d[:, b] * fs[:, b] - ftt[:, b]) for b in range(n_body)]
            # the fluid's kernel mass that a full lattice would put inside the support
            vol = fields["mass"] / rho
            lattice_fill = sums.tables.mass - vol * jnp.sum(sums.row("W"), axis=1)
            for c in range(len(corners)):
                lattice_fill = lattice_fill + vol * sums.corner("W", c)
            own_fill = vol * scene.kernels["pressure"].w(0.0, scene.smoothing_length, dim)
            near = jnp.maximum(d, PROJECTION_MARGIN * scene.spacing)
            wall_strain = [vn[b] / near[:, b] for b in range(n_body)]
            cont = (nb, normal, sums.tables.moment, own_fill, lattice_fill, wall_strain)
        if scene.has("viscosity.artificial"):
            h, c0 = scene.smoothing_length, scene.sound_speed
            alpha = scene.config.artificial_viscosity.alpha
            coef, fe = 2.0 * alpha * c0 * h * m / rho, sums.row("Fss_eta")
            for b in range(n_body):
                add_along_normal(b, coef * jnp.minimum(vn[b], 0.0) * fe[:, b])
            if beta > 0.0:
                # the quadratic term of the pair (see ArtificialViscosity) summed over the
                # ghosts: mu_g = 2 h (v.n) s / (r^2 + eta^2) for the mirrored velocity.  Like
                # the linear term it has no box-corner correction (the quadrant beyond both
                # planes is counted by both walls, i.e. twice)
                quad = sums.row("Fsss_eta2")
                coef_q = -4.0 * beta * h * h * m / rho
                for b in range(n_body):
                    add_along_normal(b, coef_q * jnp.minimum(vn[b], 0.0) ** 2 * quad[:, b])
        if scene.has("viscosity.laminar"):
            vs = _Sums(ghost_tables(scene, "viscosity"), d, corners)
            nu4 = 4.0 * scene.config.material.viscosity * m / rho
            fe = vs.row("F_eta")
            coef = [nu4 * fe[:, b] for b in range(n_body)]                    # (N,) per body
            if scene.config.walls.no_slip:
                for c, (b1, b2) in enumerate(corners):    # the corner quadrant, half to each wall
                    half = 0.5 * nu4 * vs.corner("F_eta", c)
                    coef[b1], coef[b2] = coef[b1] - half, coef[b2] - half
                for b in range(n_body):
                    for k in range(dim):
                        acc[b][k] = acc[b][k] + coef[b] * rel[b][k]
            else:
                for b in range(n_body):
                    add_along_normal(b, coef[b] * vn[b])
        if scene.has("density_diffusion.molteni"):
            eos = scene.eos
            k = (2.0 * scene.config.density_diffusion.delta * scene.smoothing_length * eos.sound_speed
                 * eos.rest_density / eos.sound_speed**2) * m / rho
            fe = sums.row("Fs_eta")
            rate = sum(gn[b] * fe[:, b] for b in range(n_body))
            for c, (b1, b2) in enumerate(corners):
                rate = rate - gn[b1] * sums.corner("Fs1_eta", c) - gn[b2] * sums.corner("Fs2_eta", c)
            drho = drho + k * rate
        return acc, drho, gain, cont

    def constrain(self, scene, params, position, velocity, walls_fn):
        margin = PROJECTION_MARGIN * scene.spacing
        d, n = walls_fn(position)
        wall_v = wall_velocity(scene, params, velocity.dtype)
        for b in range(d.shape[1]):
            db, nb = d[:, b], n[:, b]
            push = jnp.maximum(margin - db, 0.0)
            position = position + push[:, None] * nb
            rel = velocity if wall_v is None else velocity - wall_v[b]
            vn = jnp.sum(rel * nb, axis=-1)
            velocity = velocity - jnp.where((push > 0) & (vn < 0), vn, 0.0)[:, None] * nb
        return position, velocity


# ------------------------------------------------------------------ body-axis form
# ``walls.body_axis``: the wall terms written over the body axis, per-body quantities as
# (B, N) arrays (one per vector component) and sums over the bodies as reductions over axis
# 0, instead of per-body lists of (N,) arrays (Walls._body_lists).  The same maths.  Reverse
# mode of the lists assembles the cotangents of B x K table slices and B x D normal slices,
# each in its own zero-padding loop that recomputes the shared backward expression; over the
# body axis there are K and D of them.  Measured 2026-12-18, 2 cores, each in one process:
# the flume's 100-step step-checkpointed gradient 0.64x the time (gradient / forward 6.91 ->
# 4.39, experiments/design/gradient_breakdown.py), the design study's 2,576-step gradient
# 0.72x (8.47 -> 6.14) and its compile 22 s instead of 32 s (gradient_cost.py --body-axis);
# the forward step 1.26x slower on the 20k dam break and 1.14x on the beach (XLA:CPU fuses
# the per-body lists into fewer loops than the reductions over B), so forward runs keep the
# lists.


def _body_axis(scene) -> bool:
    return scene.config.walls.body_axis is True


def _corner_index(corners):
    """The box corners' body indices (b1, b2), two (C,) arrays."""
    return np.array([c[0] for c in corners], np.int32), np.array([c[1] for c in corners], np.int32)


def _to_bodies(q, idx, n_body):
    """(C, N) corner values added onto the bodies ``idx`` (C,) -> (B, N)."""
    rows = [jnp.zeros_like(q[0])] * n_body
    for c, b in enumerate(idx):
        rows[b] = rows[b] + q[c]
    return jnp.stack(rows, 0)


def _gain_axis(scene, fields, nk, sums):
    """:func:`_gain_lists` with the normals as nk[k] (B, N)."""
    lat = sums.tables
    corners = sums.corners
    dim = scene.dim
    fss, ftt = sums.row("Fss").T, sums.row("Ftt").T       # (B, N)
    eye = lambda i, j: 1.0 if i == j else 0.0
    tang = [[jnp.sum(ftt * (eye(i, j) - nk[i] * nk[j]), axis=0) for j in range(dim)] for i in range(dim)]
    ghost = [[jnp.sum(fss * nk[i] * nk[j], axis=0) + tang[i][j] for j in range(dim)] for i in range(dim)]
    if corners:
        b1, b2 = _corner_index(corners)
        n1 = [jnp.stack([nk[k][b] for b in b1]) for k in range(dim)]     # (C, N)
        n2 = [jnp.stack([nk[k][b] for b in b2]) for k in range(dim)]
        f11, f12, f22, fe = (sums._corners[:, :, CORNER_KEYS.index(k)].T for k in ("Fs1s1", "Fs1s2", "Fs2s2", "Ftt"))
        for i in range(dim):
            for j in range(dim):
                q = jnp.sum(f11 * n1[i] * n1[j] + f12 * (n1[i] * n2[j] + n2[i] * n1[j]) + f22 * n2[i] * n2[j]
                            + fe * (eye(i, j) - n1[i] * n1[j] - n2[i] * n2[j]), axis=0)
                ghost[i][j] = ghost[i][j] - q
                tang[i][j] = tang[i][j] - q
    return _gain_from(lat, fields, ghost, tang)


def _ghost_rate_axis(gradient_sum, nk, normal, lattice_moment, own_fill, lattice_fill, wall_strain):
    """:func:`_extrapolated_ghost_rate` with nk[k], ``normal`` and ``wall_strain`` (B, N)."""
    dim = len(nk)
    grad = _velocity_gradient(gradient_sum, dim, lattice_moment)
    strain = sum(nk[k] * grad[k][p][None, :] * nk[p] for k in range(dim) for p in range(dim))   # (B, N)
    rate = jnp.sum(normal * jnp.minimum(0.0, jnp.maximum(strain, wall_strain)), axis=0)
    fill = jnp.clip((own_fill + gradient_sum[:, -1]) / lattice_fill, 0.0, 1.0)
    return fill * rate


def _body_axis_terms(scene, params, fields, walls):
    """:meth:`Walls._body_lists` over the body axis (``walls.body_axis``): acc[k] (B, N) per
    component, drho (N,), the gain K[i][k] (N,) and the coefficients of
    :func:`_ghost_rate_axis` (or None)."""
    d, n = walls
    dim, n_body = scene.dim, d.shape[1]
    rho, p, v = fields["density"], fields["pressure"], fields["velocity"]
    m, corners, beta, sums = _wall_setup(scene, rho, d)
    row = lambda ss, key: ss.row(key).T                     # (B, N)
    cor = lambda ss, key: ss._corners[:, :, CORNER_KEYS.index(key)].T     # (C, N)
    nk = [n[:, :, k].T for k in range(dim)]                # (B, N)
    dT = d.T
    g = params["gravity"]
    gn = sum(nk[k] * g[k] for k in range(dim))
    wall_v = wall_velocity(scene, params, v.dtype)
    if wall_v is not None:
        rel = [v[None, :, k] - wall_v[:, k, None] for k in range(dim)]
    else:
        rel = [v[None, :, k] for k in range(dim)]          # (1, N), broadcast over the bodies
    vn = sum(nk[k] * rel[k] for k in range(dim))
    acc = [jnp.zeros_like(dT) for _ in range(dim)]
    drho = jnp.zeros_like(rho)
    gain = cont = None
    b1, b2 = _corner_index(corners) if corners else (None, None)
    col = lambda a: a[None, :]

    if scene.has("pressure"):
        c_p, c_g = -2.0 * m * p / rho**2, m / rho
        fs, fss = row(sums, "Fs"), row(sums, "Fss")
        const_mag = col(c_p) * fs
        hydro_mag = col(c_g) * gn * fss
        if corners:
            q1, q2 = cor(sums, "Fs1"), cor(sums, "Fs2")
            const_mag = const_mag - col(c_p) * (_to_bodies(q1, b1, n_body) + _to_bodies(q2, b2, n_body))
        gain = _gain_axis(scene, fields, nk, sums)
        const = [const_mag * nk[k] for k in range(dim)]
        for i in range(dim):
            acc[i] = acc[i] + const[i] + hydro_mag * nk[i] + sum(col(gain[i][k]) * const[k] for k in range(dim))
    if scene.density_method == "continuity":
        fs = row(sums, "Fs")
        drho = drho + 2.0 * m * jnp.sum(vn * fs, axis=0)
    if scene.density_method == "continuity" and scene.config.walls.stagnation_continuity:
        fss, ftt = row(sums, "Fss"), row(sums, "Ftt")
        normal = m * (fss - 2.0 * dT * fs - ftt)
        vol = fields["mass"] / rho
        lattice_fill = sums.tables.mass - vol * jnp.sum(row(sums, "W"), axis=0)
        if corners:
            lattice_fill = lattice_fill + vol * jnp.sum(cor(sums, "W"), axis=0)
        own_fill = vol * scene.kernels["pressure"].w(0.0, scene.smoothing_length, dim)
        near = jnp.maximum(dT, PROJECTION_MARGIN * scene.spacing)
        cont = (nk, normal, sums.tables.moment, own_fill, lattice_fill, vn / near)
    if scene.has("viscosity.artificial"):
        h, c0 = scene.smoothing_length, scene.sound_speed
        alpha = scene.config.artificial_viscosity.alpha
        mag = col(2.0 * alpha * c0 * h * m / rho) * jnp.minimum(vn, 0.0) * row(sums, "Fss_eta")
        if beta > 0.0:
            mag = mag + col(-4.0 * beta * h * h * m / rho) * jnp.minimum(vn, 0.0) ** 2 * row(sums, "Fsss_eta2")
        for k in range(dim):
            acc[k] = acc[k] + mag * nk[k]
    if scene.has("viscosity.laminar"):
        vs = _Sums(ghost_tables(scene, "viscosity"), d, corners)
        nu4 = 4.0 * scene.config.material.viscosity * m / rho
        coef = col(nu4) * row(vs, "F_eta")
        if scene.config.walls.no_slip:
            if corners:
                half = 0.5 * col(nu4) * cor(vs, "F_eta")
                coef = coef - _to_bodies(half, b1, n_body) - _to_bodies(half, b2, n_body)
            for k in range(dim):
                acc[k] = acc[k] + coef * rel[k]
        else:
            for k in range(dim):
                acc[k] = acc[k] + coef * vn * nk[k]
    if scene.has("density_diffusion.molteni"):
        eos = scene.eos
        kk = (2.0 * scene.config.density_diffusion.delta * scene.smoothing_length * eos.sound_speed
              * eos.rest_density / eos.sound_speed**2) * m / rho
        rate = jnp.sum(gn * row(sums, "Fs_eta"), axis=0)
        if corners:
            g1, g2 = jnp.stack([gn[b] for b in b1]), jnp.stack([gn[b] for b in b2])
            rate = rate - jnp.sum(g1 * cor(sums, "Fs1_eta") + g2 * cor(sums, "Fs2_eta"), axis=0)
        drho = drho + kk * rate
    return acc, drho, gain, cont
