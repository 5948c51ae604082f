"""Density evolution: the continuity equation (with its wall terms, and the velocity-gradient
share of those in stagnation flows) and delta-SPH density diffusion (Molteni & Colagrossi
2009; Fourtakas et al. 2019)."""
from __future__ import annotations

import dataclasses
from typing import ClassVar

import jax.numpy as jnp

from sphjax.effects.base import Effect
from sphjax.effects.walls.bodies import maximum, minimum
from sphjax.effects.walls.matrices import inverse_small, upper_pairs

EPS = 0.01
GRADIENT_FLOOR = 0.1     # regularisation of the fluid moment matrix in the velocity gradient (stagnation_rate)


@dataclasses.dataclass(frozen=True)
class Continuity(Effect):
    """d rho_i/dt = sum_j m_j v_ij . grad_i W_ij (symmetric in i, j).

    Against the walls, each ghost carries the particle's mirrored velocity:
    drho/dt += 2 m (v - U).n Fs per body (the relative velocity for a moving wall).  With
    ``stagnation`` (``walls.stagnation_continuity``) the ghosts carry the fluid's velocity
    field extrapolated with a limited wall-normal strain rate where a particle approaches a
    wall in a stagnation flow, which needs one more pair sum (:func:`stagnation_rate`)."""
    stagnation: bool = False

    name: ClassVar[str] = "density.continuity"

    @classmethod
    def from_scene(cls, scene):
        return cls(stagnation=bool(scene.walls) and scene.config.walls.stagnation_continuity)

    def pair(self, ctx):
        m_i, m_j = ctx.m
        f = ctx.grad_over_r("pressure")
        div = jnp.sum(ctx.dv * ctx.dx, axis=-1) * f
        out = {"density_rate": (m_j * div, m_i * div)}
        if self.stagnation:
            # the fluid's velocity-gradient sum sum_j V_j (v_j - v_i) (x) grad_i W_ij (D*D entries,
            # row-major, 1/s), its moment matrix -sum_j V_j F_ij x_ij (x) x_ij (the upper
            # triangle) and the Shepard sum sum_j V_j W_ij, at both ends of every pair
            (rho_i, rho_j) = ctx.rho
            dim = ctx.dim
            t = jnp.stack([-ctx.dv[:, k] * ctx.dx[:, l] * f for k in range(dim) for l in range(dim)]
                          + [-ctx.dx[:, k] * ctx.dx[:, l] * f for k, l in upper_pairs(dim)] + [ctx.w("pressure")],
                          -1)
            out["velocity_gradient_sum"] = ((m_j / rho_j)[:, None] * t, (m_i / rho_i)[:, None] * t)
        return out

    def wall_keys(self):
        return {"pressure": ("Fs", "Fss", "Ftt", "W") if self.stagnation else ("Fs",)}

    def wall(self, w):
        sums = w.sums("pressure")
        m = w.ghost_mass
        fs = sums.row("Fs")
        out = {"density_rate": 2.0 * m * (w.normal_velocity * fs).total()}
        if self.stagnation:
            scene, rho = w.scene, w.density
            normal = m * (sums.row("Fss") - 2.0 * w.distance * fs - sums.row("Ftt"))
            # the fluid's kernel mass that a full lattice would put inside the support
            vol = w.mass / rho
            lattice_fill = sums.tables.mass - vol * sums.row_sum("W")
            if w.corners:
                lattice_fill = (vol * sums.corner("W")).add_to(lattice_fill)
            own_fill = vol * scene.kernels["pressure"].w(0.0, scene.smoothing_length, scene.dim)
            wall_strain = w.normal_velocity / w.near_distance()
            out["stagnation"] = (w.normal, normal, sums.tables.moment, own_fill, lattice_fill, wall_strain)
        return out

    def after_pairs(self, ctx, reduced, own):
        if "stagnation" not in own or "velocity_gradient_sum" not in reduced:
            return {}
        return {"density_rate": stagnation_rate(reduced["velocity_gradient_sum"], *own["stagnation"])}


def velocity_gradient(gradient_sum, dim, lattice_moment):
    """G[k][p] = d v_k / d x_p, nested lists of (N,) arrays: S (M + GRADIENT_FLOOR M_lat I)^{-1}
    from the pair sum of :meth:`Continuity.pair` (see :func:`stagnation_rate`)."""
    pairs = upper_pairs(dim)
    moment = [[gradient_sum[:, dim * dim + pairs.index((min(k, q), max(k, q)))] + (GRADIENT_FLOOR * lattice_moment
                                                                                  if k == q else 0.0)
               for q in range(dim)] for k in range(dim)]
    inv = inverse_small(moment)
    return [[sum(gradient_sum[:, k * dim + q] * inv[q][p] for q in range(dim)) for p in range(dim)]
            for k in range(dim)]


def stagnation_rate(gradient_sum, normals, normal, lattice_moment, own_fill, lattice_fill, wall_strain):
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
    The first term is the mirrored particle velocity (:meth:`Continuity.wall`); this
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
    :meth:`Continuity.pair`), so G is first-order exact where the wall or a free surface
    cuts the support.  The floor keeps G bounded where the support is nearly empty (for a
    linear field G = G_true M (M + 0.1 M_lat I)^{-1}, never larger than G_true); the
    lattice's moment matrix with the ghosts removed is not used: where two bodies' ghost
    lattices overlap (a solid on the floor) it is near singular.  The share is scaled by the
    fluid's fill of the support, (V_i W(0) + sum_j V_j W_ij) / (the kernel mass a full
    lattice puts on the fluid side), clipped to [0, 1]: the ghost sums mirror a full
    lattice, and where a free surface cuts the support (the top of a column at a wall, a
    run-up sheet, a splash) the mirrored fluid is cut too.  Box-corner quadrants are counted
    once per wall in this share (no inclusion-exclusion).

    Args:
      gradient_sum: (N, D*D + D(D+1)/2 + 1): S_kq at index k*D + q, then the upper triangle
        of M (:func:`~sphjax.effects.walls.matrices.upper_pairs` order), then
        sum_j V_j W_ij; 1/s, dimensionless, dimensionless.
      normals: the wall normals, a list of D PerBody.
      normal: m (Fss - 2 d Fs - Ftt) per body, kg/m^3.
      lattice_moment: M_lat of the ghost tables.
      own_fill: V_i W(0), (N,).  lattice_fill: the lattice's kernel mass on the fluid side, (N,).
      wall_strain: the wall-side slope (v - U).n / d per body, 1/s (d at least the
        projection margin).
    """
    dim = len(normals)
    grad = velocity_gradient(gradient_sum, dim, lattice_moment)   # G[k][p] = d v_k / d x_p
    strain = sum(normals[k] * grad[k][p] * normals[p] for k in range(dim) for p in range(dim))   # n.G.n, 1/s
    # minmod of the bulk-side and wall-side slopes, compressive only
    rate = (normal * minimum(0.0, maximum(strain, wall_strain))).total()
    fill = jnp.clip((own_fill + gradient_sum[:, -1]) / lattice_fill, 0.0, 1.0)
    return fill * rate


def hydrostatic_density_difference(eos, gravity, dx, rho, p):
    """rho^H_j - rho^H_i, (P,) in kg/m^3: the density difference of a fluid at rest in
    ``gravity`` (D,) m/s^2 between the ends of pairs with displacement ``dx`` = x_i - x_j
    (P, D) in m, given the pairs' densities and pressures ``rho``, ``p`` ((P,), (P,)).

    The hydrostatic pressure difference dp = -rho_bar g . dx is split symmetrically about
    the pair's mean pressure and mapped through the equation of state, so the result is
    antisymmetric in (i, j) and exact to O(dp^3) at any depth.  (Linearising the Tait
    law about rho0 instead is ~3 % off at 1 m depth when c0 = 10 sqrt(2 g H), which
    near a wall leaves a one-sided diffusion flux that drifts the density.)
    """
    rho_i, rho_j = rho
    p_i, p_j = p
    dp = -0.5 * (rho_i + rho_j) * jnp.sum(dx * gravity, axis=-1)
    if eos.kind != "tait":
        return dp / eos.stiffness
    base = 1.0 + (0.5 * (p_i + p_j) - eos.background_pressure) / eos.stiffness
    hi = jnp.maximum(base + 0.5 * dp / eos.stiffness, 1e-6)
    lo = jnp.maximum(base - 0.5 * dp / eos.stiffness, 1e-6)
    return eos.rest_density * (hi ** (1.0 / eos.gamma) - lo ** (1.0 / eos.gamma))


@dataclasses.dataclass(frozen=True)
class MolteniDiffusion(Effect):
    """D_i = delta h c0 sum_j psi_ij . grad_i W_ij V_j, psi_ij = 2 (rho_j - rho_i) x_ji / r^2
    (Molteni & Colagrossi 2009), ``delta`` from the ``density_diffusion`` section.

    Against the walls the ghosts' density follows the hydrostatic pressure, so their flux is
    drho/dt += 2 delta h c0 m rho0 (g.n) Fs_eta / (rho c0^2) per body."""
    delta: float = 0.1

    name: ClassVar[str] = "density_diffusion.molteni"
    section: ClassVar[str] = "density_diffusion"
    hydrostatic: ClassVar[bool] = False

    def pair(self, ctx):
        h = ctx.h
        rho_i, rho_j = ctx.rho
        m_i, m_j = ctx.m
        drho = rho_j - rho_i
        if self.hydrostatic:
            drho = drho - hydrostatic_density_difference(ctx.scene.eos, ctx.params.gravity, ctx.dx, ctx.rho, ctx.p)
        f = -2.0 * drho * ctx.grad_over_r("pressure") * ctx.r2 / (ctx.r2 + EPS * h * h)
        f = self.delta * h * ctx.c0 * f
        return {"density_rate": (f * m_j / rho_j, -f * m_i / rho_i)}

    def wall_keys(self):
        return {} if self.hydrostatic else {"pressure": ("Fs_eta",)}

    def wall(self, w):
        if self.hydrostatic:
            return {}
        scene = w.scene
        eos = scene.eos
        k = (2.0 * self.delta * scene.smoothing_length * eos.sound_speed
             * eos.rest_density / eos.sound_speed**2) * w.ghost_mass / w.density
        sums = w.sums("pressure")
        gn = w.gravity_normal
        rate = (gn * sums.row("Fs_eta")).total()
        if w.corners:
            rate = (gn.at_corners(w.corners, 0) * sums.corner("Fs1_eta")).deduct_from(
                rate, gn.at_corners(w.corners, 1) * sums.corner("Fs2_eta"))
        return {"density_rate": k * rate}


@dataclasses.dataclass(frozen=True)
class FourtakasDiffusion(MolteniDiffusion):
    """Molteni's diffusion less the hydrostatic density difference (Fourtakas et al. 2019,
    :func:`hydrostatic_density_difference`); no wall term: the ghosts are hydrostatic."""
    name: ClassVar[str] = "density_diffusion.fourtakas"
    hydrostatic: ClassVar[bool] = True
