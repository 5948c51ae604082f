"""Equations of state for weakly compressible SPH: pressure from density.

Linear ``P = c0^2 (rho - rho0)`` and Tait ``P = B((rho/rho0)^gamma - 1)`` with
``B = rho0 c0^2 / gamma``; both have sound speed c0 at rest density.
"""
from __future__ import annotations

import dataclasses

import jax.numpy as jnp


@dataclasses.dataclass(frozen=True)
class EquationOfState:
    """Barotropic equation of state.

    Attributes:
      kind: ``"tait"`` or ``"linear"``.
      rest_density: rho0 in kg/m^3.
      sound_speed: c0 in m/s.
      gamma: Tait exponent (ignored by the linear law).
      background_pressure: constant added to P, in Pa.
      allow_tension: if False the gauge pressure is clamped at >= 0 (no tension: in
        free-surface flows a splashed particle's low density would otherwise pull it back
        onto the bulk or onto a wall and fling it along it).
    """

    kind: str
    rest_density: float
    sound_speed: float
    gamma: float = 7.0
    background_pressure: float = 0.0
    allow_tension: bool = True

    @property
    def stiffness(self) -> float:
        """B = rho0 c0^2 / gamma (Tait) or k = c0^2 (linear, per unit density)."""
        if self.kind == "tait":
            return self.rest_density * self.sound_speed**2 / self.gamma
        return self.sound_speed**2

    def pressure(self, density):
        """Pressure in Pa from density in kg/m^3 (any shape)."""
        rho0 = self.rest_density
        if self.kind == "tait":
            p = self.stiffness * ((density / rho0) ** self.gamma - 1.0)
        else:
            p = self.stiffness * (density - rho0)
        if not self.allow_tension:
            p = jnp.maximum(p, 0.0)
        return p + self.background_pressure

    def density(self, pressure):
        """Inverse law: density in kg/m^3 for a gauge pressure in Pa."""
        rho0 = self.rest_density
        p = pressure - self.background_pressure
        if self.kind == "tait":
            return rho0 * (1.0 + p / self.stiffness) ** (1.0 / self.gamma)
        return rho0 + p / self.stiffness
