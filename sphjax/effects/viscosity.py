"""Viscosity: Monaghan's artificial viscosity (alpha, beta) or Morris et al. (1997) laminar
viscosity, each with its terms against the walls' ghost lattice."""
from __future__ import annotations

import dataclasses
from typing import ClassVar

import jax.numpy as jnp

from sphjax.effects.base import Effect, antisymmetric
from sphjax.effects.walls.bodies import minimum

EPS = 0.01  # regularisation eta^2 = EPS h^2 in the 1/r^2 terms


@dataclasses.dataclass(frozen=True)
class ArtificialViscosity(Effect):
    """Pi_ij = (-alpha c0 mu_ij + beta mu_ij^2) / rho_bar for approaching pairs,
    mu_ij = h v_ij . x_ij / (r^2 + 0.01 h^2); a_i -= sum_j m_j Pi_ij grad_i W.

    The linear (alpha) term damps acoustic noise in smooth flow.  The quadratic (beta) term
    of Monaghan & Gingold (1983), the von Neumann-Richtmyer viscosity of SPH, acts on
    impacts: it grows with the square of the approach speed, so it is negligible in smooth
    flow (|mu| of order h |grad v|) and makes a collision of fluid elements at a relative
    speed of order the flow speed inelastic, as the low-dissipation Riemann solvers of SPH do
    (Zhang, Hu & Adams 2017: dissipation rho eta dU^2 / 2 below their limiter, eta = 3,
    i.e. beta ~ eta (r/h)^2).  Without it the weakly compressible model stores the normal
    kinetic energy of a stopped fluid element elastically (delta rho / rho ~ dU / c0, the
    water hammer) and gives it back; in a box corner the successive particles of a thin
    film hand it on to the leading one, which leaves along the wall at twice the film's
    speed (issue 5, the violent impact).  beta = 0 (the default) is not traced.

    Against the walls, the ghosts approach with the mirrored normal velocity:
    a += (2 alpha c0 h m/rho) min(v.n, 0) Fss_eta n - (4 beta h^2 m/rho) min(v.n, 0)^2 Fsss_eta2 n
    per body.  Like the pair term it has no box-corner correction (the quadrant beyond both
    planes is counted by both walls, i.e. twice)."""
    alpha: float = 0.02
    beta: float = 0.0

    name: ClassVar[str] = "viscosity.artificial"
    section: ClassVar[str] = "artificial_viscosity"

    def pair(self, ctx):
        h = ctx.h
        rho_i, rho_j = ctx.rho
        m_i, m_j = ctx.m
        vr = jnp.sum(ctx.dv * ctx.dx, axis=-1)
        mu = h * vr / (ctx.r2 + EPS * h * h)
        visc = -self.alpha * ctx.c0 * mu
        if self.beta > 0.0:          # static: scenes without the quadratic term never trace it
            visc = visc + self.beta * mu * mu
        pi = jnp.where(vr < 0.0, visc / (0.5 * (rho_i + rho_j)), 0.0)
        coef = -pi * ctx.grad_over_r("pressure")
        return {"acceleration": antisymmetric(coef[:, None] * ctx.dx, m_i, m_j)}

    def wall_keys(self):
        # the quadratic term's key rides in the same table gather (a second gather costs more
        # than the term itself)
        return {"pressure": ("Fss_eta", "Fsss_eta2") if self.beta > 0.0 else ("Fss_eta",)}

    def wall(self, w):
        scene = w.scene
        h, c0, m, rho = scene.smoothing_length, scene.sound_speed, w.ghost_mass, w.density
        sums = w.sums("pressure")
        approach = minimum(w.normal_velocity, 0.0)
        mag = (2.0 * self.alpha * c0 * h * m / rho) * approach * sums.row("Fss_eta")
        if self.beta > 0.0:
            # the quadratic term summed over the ghosts: mu_g = 2 h (v.n) s / (r^2 + eta^2)
            mag = mag + (-4.0 * self.beta * h * h * m / rho) * approach ** 2 * sums.row("Fsss_eta2")
        return {"acceleration": w.along_normal(mag)}


@dataclasses.dataclass(frozen=True)
class LaminarViscosity(Effect):
    """Morris et al. (1997): a_i += sum_j m_j (mu_i + mu_j)/(rho_i rho_j)
    x_ij . grad_i W / (r^2 + 0.01 h^2) v_ij with mu = rho nu (``material.viscosity``).

    Against the walls (the viscosity kernel's ghost sums):
    a += (4 nu m/rho) F_eta (v.n) n per body with free-slip walls, or (4 nu m/rho) F_eta v
    with ``walls.no_slip`` (the box corners' quadrant shared half to each wall)."""
    viscosity: float = 0.0
    no_slip: bool = False

    name: ClassVar[str] = "viscosity.laminar"

    @classmethod
    def from_scene(cls, scene):
        return cls(viscosity=scene.config.material.viscosity, no_slip=scene.config.walls.no_slip)

    def pair(self, ctx):
        h = ctx.h
        rho_i, rho_j = ctx.rho
        m_i, m_j = ctx.m
        f = ctx.grad_over_r("viscosity") * ctx.r2 / (ctx.r2 + EPS * h * h)
        coef = self.viscosity * (rho_i + rho_j) / (rho_i * rho_j) * f
        return {"acceleration": antisymmetric(coef[:, None] * ctx.dv, m_i, m_j)}

    def wall_keys(self):
        return {"viscosity": ("F_eta",)}

    def wall(self, w):
        sums = w.sums("viscosity")
        nu4 = 4.0 * self.viscosity * w.ghost_mass / w.density
        coef = nu4 * sums.row("F_eta")
        if not self.no_slip:
            return {"acceleration": w.along_normal(coef * w.normal_velocity)}
        if w.corners:                     # the corner quadrant, half to each wall
            half = 0.5 * nu4 * sums.corner("F_eta")
            coef = coef.deduct_at_corners(w.corners, half, half)
        return {"acceleration": [coef * rel for rel in w.relative_velocity]}
