"""Time integration: symplectic kick-drift-kick leapfrog with a velocity/density predictor
for the rate-dependent terms, and the CFL time-step rule."""
from __future__ import annotations

CFL_MAX = 0.4          # largest admissible C in dt = C h / (c0 + v_max)
VISCOUS_MAX = 0.125    # dt <= 0.125 h^2 / nu (Morris et al. 1997)
FORCE_MAX = 0.25       # dt <= 0.25 sqrt(h / |a|) (Monaghan 1992)


def courant_number(dt, smoothing_length, sound_speed, max_speed):
    """C = dt (c0 + v_max) / h, the acoustic Courant number of a step."""
    return dt * (sound_speed + max_speed) / smoothing_length


def kick_drift(position, velocity, density, acceleration, density_rate, dt, evolve_density: bool):
    """First half kick and full drift.

    Returns (x_{n+1}, v_{n+1/2}, rho_{n+1/2}); rho is only advanced when it is evolved
    by the continuity equation.
    """
    v_half = velocity + 0.5 * dt * acceleration
    rho_half = density + 0.5 * dt * density_rate if evolve_density else density
    return position + dt * v_half, v_half, rho_half


def predict(v_half, rho_half, acceleration, density_rate, dt, evolve_density: bool):
    """Predicted v_{n+1}, rho_{n+1} used to evaluate rate-dependent terms (viscosity,
    continuity) at the end of the step, so that each step costs one evaluation."""
    v = v_half + 0.5 * dt * acceleration
    rho = rho_half + 0.5 * dt * density_rate if evolve_density else rho_half
    return v, rho


def kick(v_half, rho_half, acceleration, density_rate, dt, evolve_density: bool):
    """Second half kick with the new rates."""
    return predict(v_half, rho_half, acceleration, density_rate, dt, evolve_density)


__all__ = ["CFL_MAX", "FORCE_MAX", "VISCOUS_MAX", "courant_number", "kick_drift", "predict", "kick"]
