"""Particle shifting: a small displacement of every particle down its concentration gradient
that keeps the particle distribution regular (Lind et al. 2012, Sun et al. 2017).

Lagrangian particles are stretched without limit near hyperbolic stagnation points (in a
Taylor-Green vortex the strain there grows like e^{2 pi U t / L}); within a few tenths of a
time unit the lattice turns into lines and voids and the kinetic energy is lost to noise.
Shifting moves particles, not momentum: it declares ``shifts``, and the step applies its
``shift_pair``, ``shift_wall`` and ``shift_limit`` hooks after each step
(:meth:`sphjax.simulate.Simulation.shift_fn`).
"""
from __future__ import annotations

import dataclasses
from typing import ClassVar

import jax.numpy as jnp

from sphjax.effects.base import Effect


@dataclasses.dataclass(frozen=True)
class ParticleShifting(Effect):
    """delta r_i = -A h U dt sum_j V_j [1 + R (W_ij / W(Delta))^n] grad_i W_ij, limited to
    ``max_step`` Delta per step (Sun et al. 2017, with A = CFL Ma (2h)^2 / (h U dt) = 4).

    A = ``shifting.coefficient``, R = ``shifting.anti_clumping`` and n = 4; U is the
    scene's design speed (not the local speed, which vanishes at the stagnation points
    where shifting is needed), Delta the lattice spacing, V_j = m_j / rho_j.  Near walls
    the virtual ghosts of :mod:`sphjax.effects.walls` complete the sum, so particles are
    not drawn into walls.  There is no free-surface correction: use it for confined or
    periodic flows.
    """
    coefficient: float = 4.0
    anti_clumping: float = 0.2
    max_step: float = 0.05

    name: ClassVar[str] = "shifting"
    section: ClassVar[str] = "shifting"
    shifts: ClassVar[bool] = True

    def _scale(self, scene):
        return self.coefficient * scene.smoothing_length * scene.max_speed * scene.dt

    def shift_pair(self, ctx):
        """Per-pair displacement contributions (to_i, to_j), each (P, D) in m."""
        s = ctx.scene
        h, dim = s.smoothing_length, s.dim
        kernel = s.kernels["pressure"]
        spacing = s.volume ** (1.0 / dim)
        rho_i, rho_j = ctx.rho
        m_i, m_j = ctx.m
        w_ref = kernel.w(spacing, h, dim)
        w = ctx.w("pressure")
        clump = 1.0 + self.anti_clumping * (w / w_ref) ** 4
        g = (clump * ctx.grad_over_r("pressure"))[:, None] * ctx.dx      # grad_i W_ij (1 + R (W/W0)^4)
        c = -self._scale(s)
        return c * (m_j / rho_j)[:, None] * g, -c * (m_i / rho_i)[:, None] * g

    def wall_keys(self):
        return {"pressure": ("Fs",)}

    def shift_wall(self, w):
        """Per-particle displacement (N, D) in m from the wall ghosts."""
        sums = w.sums("pressure")
        n = w.normal_array
        vol = w.mass / w.density
        grad = jnp.einsum("nb,nbd->nd", sums.row_array("Fs"), n)            # ghost sum of grad W / V
        if w.corners:
            fs1, fs2 = sums.corner_array("Fs1"), sums.corner_array("Fs2")
            for c, (b1, b2) in enumerate(w.corners):
                grad = grad - fs1[:, c, None] * n[:, b1] - fs2[:, c, None] * n[:, b2]
        return -self._scale(w.scene) * vol[:, None] * grad

    def shift_limit(self, scene, shift):
        """Cap each particle's displacement (N, D) at ``max_step`` lattice spacings."""
        cap = self.max_step * scene.volume ** (1.0 / scene.dim)
        norm = jnp.sqrt(jnp.sum(shift * shift, axis=-1, keepdims=True) + (1e-6 * cap) ** 2)
        return shift * jnp.minimum(1.0, cap / norm)
