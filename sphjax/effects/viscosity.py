"""Viscosity: Monaghan's artificial viscosity (alpha) or Morris et al. (1997) laminar viscosity."""
from __future__ import annotations

import dataclasses

import jax.numpy as jnp

from sphjax.effects.base import Effect, antisymmetric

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
    speed (issue 5, the violent impact).  beta = 0 (the default) is not traced."""
    name: str = "viscosity.artificial"

    def pair(self, ctx):
        s = ctx.scene
        h = s.smoothing_length
        alpha = s.config.artificial_viscosity.alpha
        rho_i, rho_j = ctx.rho
        m_i, m_j = ctx.m
        beta = s.config.artificial_viscosity.beta
        vr = jnp.sum(ctx.dv * ctx.dx, axis=-1)
        mu = h * vr / (ctx.r2 + EPS * h * h)
        visc = -alpha * s.sound_speed * mu
        if beta > 0.0:          # static: scenes without the quadratic term never trace it
            visc = visc + beta * mu * mu
        pi = jnp.where(vr < 0.0, visc / (0.5 * (rho_i + rho_j)), 0.0)
        coef = -pi * ctx.grad_over_r("pressure")
        return {"acceleration": antisymmetric(coef[:, None] * ctx.dx, m_i, m_j)}


@dataclasses.dataclass(frozen=True)
class LaminarViscosity(Effect):
    """Morris et al. (1997): a_i += sum_j m_j (mu_i + mu_j)/(rho_i rho_j)
    x_ij . grad_i W / (r^2 + 0.01 h^2) v_ij with mu = rho nu."""
    name: str = "viscosity.laminar"

    def pair(self, ctx):
        s = ctx.scene
        h = s.smoothing_length
        nu = s.config.material.viscosity
        rho_i, rho_j = ctx.rho
        m_i, m_j = ctx.m
        f = ctx.grad_over_r("viscosity") * ctx.r2 / (ctx.r2 + EPS * h * h)
        coef = nu * (rho_i + rho_j) / (rho_i * rho_j) * f
        return {"acceleration": antisymmetric(coef[:, None] * ctx.dv, m_i, m_j)}
