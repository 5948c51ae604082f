"""The pressure gradient: the symmetric pair sum a_i = -sum_j m_j (P_i/rho_i^2 + P_j/rho_j^2)
grad_i W_ij, and its continuation onto the walls' ghost lattice.

Against a wall body at distance d with normal n, the ghosts carry the pressure
P_g = P_i - rho_i (g.n) s + G_t.t: the particle's, with the wall-normal gradient of the
Neumann condition dP/dn = rho g.n and the tangential gradient G_t of the fluid's own
pressure sum.  Summed over the ghost lattice (tables ``Fs``, ``Fss``, minus the box corners'
quadrants):

  a += -(2 m P/rho^2) Fs n + (m/rho) (g.n) Fss n + K (A + const),

where A is the fluid's pressure sum (the pair terms, reduced) and K the tangential gain
(:func:`tangential_gain`), applied to A once per particle after the reduction.
"""
from __future__ import annotations

import dataclasses
from typing import ClassVar

import jax.numpy as jnp

from sphjax.effects.base import Effect, antisymmetric
from sphjax.effects.walls.matrices import eye, floored, inverse_small
from sphjax.xla import materialise

MOMENT_FLOOR = 0.1       # the walls' fluid moment matrix is kept >= 0.1 M_lat (see tangential_gain)


@dataclasses.dataclass(frozen=True)
class Pressure(Effect):
    """The pressure gradient; ``walls``: the scene has wall bodies (the tangential gain then
    reads this effect's reduced pair sum)."""
    walls: bool = False

    name: ClassVar[str] = "pressure"

    @classmethod
    def from_scene(cls, scene):
        return cls(walls=bool(scene.walls))

    @property
    def own_reduced(self):
        return ("acceleration",) if self.walls else ()

    def pair(self, ctx):
        rho_i, rho_j = ctx.rho
        p_i, p_j = ctx.p
        m_i, m_j = ctx.m
        coef = -(p_i / rho_i**2 + p_j / rho_j**2) * ctx.grad_over_r("pressure")
        return {"acceleration": antisymmetric(coef[:, None] * ctx.dx, m_i, m_j)}

    def wall_keys(self):
        return {"pressure": ("Fs", "Fss", "Ftt")}

    def wall(self, w):
        """The ghosts' pressure: its constant and hydrostatic parts per body, with the
        tangential gain's share of the constant part (which cancels its wall-normal
        imbalance); ``wall_gain`` for :meth:`after_pairs`."""
        sums = w.sums("pressure")
        m, rho, p = w.ghost_mass, w.density, w.pressure
        c_p, c_g = -2.0 * m * p / rho**2, m / rho
        const_mag = c_p * sums.row("Fs")
        hydro_mag = c_g * w.gravity_normal * sums.row("Fss")
        if w.corners:
            # the quadrant's P_i is counted by both planes, so once too many; its hydrostatic
            # parts, -rho (g.n1) s1 from plane b1 and -rho (g.n2) s2 from b2, are each counted
            # once, which is the doubly mirrored ghosts' pressure (no correction; the
            # tangential-gradient share is removed in tangential_gain)
            const_mag = const_mag.deduct_at_corners(w.corners, c_p * sums.corner("Fs1"), c_p * sums.corner("Fs2"))
        gain = tangential_gain(w, sums)
        const = [const_mag * n for n in w.normal]
        dim = w.dim
        acc = [const[i] + hydro_mag * w.normal[i] + sum(gain[i][k] * const[k] for k in range(dim))
               for i in range(dim)]
        return {"acceleration": acc, "wall_gain": gain}

    def after_pairs(self, ctx, reduced, own):
        """K_i A_i: the tangential gain applied to the fluid's symmetric pressure sum A_i (this
        effect's reduced pair terms).  Summed per pair this would be sum_j K_i m_j T_ij =
        K_i A_i, so it is applied once per particle, after the reduction.  Also returned as
        ``wall_acceleration``: a wall force with no per-body split (the impulse record books
        it to each particle's nearest wall)."""
        gain = own.get("wall_gain")
        if gain is None or "acceleration" not in reduced:
            return {}
        a_p = reduced["acceleration"]
        dim = a_p.shape[1]
        acc = jnp.stack([sum(gain[i][k] * a_p[:, k] for k in range(dim)) for i in range(dim)], -1)
        return {"acceleration": acc, "wall_acceleration": acc}


def tangential_gain(w, sums):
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

    The moment matrix M_F is the full lattice's M_lat I minus every body's ghost moments.
    Against one wall, or in a box corner (corrected by inclusion-exclusion), its smallest
    eigenvalue stays well above 0.1 M_lat: its Gershgorin bound's smallest value over the
    frames of the 2D dam break, hydrostatic tank and beach was 0.21-0.29 M_lat
    (2026-12-17).  Where the ghost regions of two or three solids overlap (a pocket between
    a breakwater's foot and a beach toe, with particles within 0.7 dx of three walls) the
    sum counts the overlap more than once, M_F nears singular or turns indefinite, and its
    inverse threw the pocket's particles out at hundreds of m/s within a few steps; so its
    eigenvalues are kept >= ``MOMENT_FLOOR`` M_lat (:func:`~.walls.matrices.floored`).

    Args:
      w: the :class:`~sphjax.effects.walls.context.WallContext`.
      sums: the pressure kernel's :class:`~sphjax.effects.walls.tables.Lookup` at the wall
        distances (shared with the other wall terms).
    """
    dim = w.dim
    n = w.normal
    fss, ftt = sums.row("Fss"), sums.row("Ftt")
    tang = [[(ftt * (eye(i, j) - n[i] * n[j])).total() for j in range(dim)] for i in range(dim)]
    ghost = [[(fss * n[i] * n[j]).total() + tang[i][j] for j in range(dim)] for i in range(dim)]
    if w.corners:
        n1 = [n[k].at_corners(w.corners, 0) for k in range(dim)]
        n2 = [n[k].at_corners(w.corners, 1) for k in range(dim)]
        f11, f12, f22, fe = (sums.corner(k) for k in ("Fs1s1", "Fs1s2", "Fs2s2", "Ftt"))
        for i in range(dim):
            for j in range(dim):
                qtt = fe * (eye(i, j) - n1[i] * n1[j] - n2[i] * n2[j])
                # the quadrant's share of both planes' tangential sums, sum F (t t - s n t):
                # plane b1's ghosts there sit at t = -s2 n2 (+ edge), so f22 n2 n2 + f12 n1 n2,
                # plane b2's give f11 n1 n1 + f12 n2 n1, and each the edge part qtt, which the
                # doubly mirrored quadrant keeps once (see the docstring)
                quadrant = (f11 * n1[i] * n1[j] + f12 * (n1[i] * n2[j] + n2[i] * n1[j])
                            + f22 * n2[i] * n2[j] + qtt)
                ghost[i][j] = quadrant.deduct_from(ghost[i][j])
                tang[i][j] = quadrant.deduct_from(tang[i][j])
    return _gain_from(sums.tables, w.fields, ghost, tang)


def _gain_from(lat, fields, ghost, tang):
    """K = -(m/rho) T M_F^{-1} (:func:`tangential_gain`) from the ghosts' moment sums ``ghost``
    and their tangential part ``tang``, nested lists [i][j] of (N,) arrays."""
    dim = len(ghost)
    if dim == 3:
        # fusion barriers: XLA:CPU otherwise copies the moment sums and the adjugate into
        # each of K's nine components (the 3D coast's step: 12 fused loops of ~750
        # instructions each); with them the 3D step runs ~10 % faster (tsunami_coast_3d,
        # 20 steps, in-process A/B, 2026-12-18).  In 2D (four components) they made the
        # design flume's forward rollout 4-13 % slower, so 2D goes without.
        ghost, tang = materialise((ghost, tang))
    vol = fields["mass"] / fields["density"]
    fluid = [[lat.moment * eye(i, j) + vol * ghost[i][j] for j in range(dim)] for i in range(dim)]
    inv = inverse_small(floored(fluid, MOMENT_FLOOR * lat.moment))
    if dim == 3:
        inv = materialise(inv)
    return [[-vol * sum(tang[i][j] * inv[j][k] for j in range(dim)) for k in range(dim)] for i in range(dim)]
