"""Wave initial conditions: the solitary wave (Boussinesq/KdV) over still water.

eta(x) = H sech^2(k (x - x1)) with k d = sqrt(3 H / (4 d)), and the matching
depth-averaged velocity u = sqrt(g / d) eta (along the propagation direction).
Celerity c = sqrt(g (d + H)).
"""
from __future__ import annotations

import math

import numpy as np


def solitary_wavenumber(height: float, depth: float) -> float:
    """k in 1/m from k d = sqrt(3 H / (4 d))."""
    return math.sqrt(3.0 * height / (4.0 * depth)) / depth


def solitary_celerity(height: float, depth: float, g: float = 9.81) -> float:
    """c = sqrt(g (d + H)) in m/s (Rayleigh/Boussinesq)."""
    return math.sqrt(g * (depth + height))


def solitary_surface(x, height: float, depth: float, crest: float):
    """Surface elevation eta(x) above still water, m, for x in m (any shape)."""
    k = solitary_wavenumber(height, depth)
    return height / np.cosh(k * (np.asarray(x) - crest)) ** 2


def solitary_velocity(x, height: float, depth: float, crest: float, g: float = 9.81):
    """Depth-averaged horizontal velocity u = sqrt(g/d) eta, m/s."""
    return math.sqrt(g / depth) * solitary_surface(x, height, depth, crest)


def solitary_half_length(height: float, depth: float) -> float:
    """Distance from the crest at which eta falls to 5 % of H (arccosh(sqrt 20)/k), m."""
    return math.acosh(math.sqrt(20.0)) / solitary_wavenumber(height, depth)


# ------------------------------------------------------------------ piston wavemakers
def goring_paddle(height: float, depth: float, duration: float, x0: float | None = None, g: float = 9.81,
                  step: float | None = None):
    """Trajectory of Goring's (1978) piston paddle that makes a solitary wave.

    The paddle moves with the depth-averaged velocity of the wave it makes at its own
    position: dX/dt = c eta(X, t) / (d + eta(X, t)), eta(x, t) = H sech^2(k (c t - x - x0)),
    X(0) = 0, integrated here by classical Runge-Kutta (4th order) on a uniform grid.  Its
    stroke is about 2 H / (k d) = sqrt(16 H d / 3); the crest leaves the paddle at t ~ x0 / c.

    Args:
      height: wave height H, m.  depth: still-water depth d, m.
      duration: time covered by the table, s (the paddle keeps moving by the formula until
        then; it comes to rest as eta(X, t) falls off behind the crest).
      x0: phase offset, m: eta at the paddle at t = 0 is H sech^2(k x0).  Default
        arccosh(10)/k, i.e. 1 % of H, so the paddle starts almost at rest.
      g: gravity, m/s^2.
      step: table spacing, s (default duration/4000, at most 1/(200 k c)).

    Returns:
      (t, X): (M,) times in s and paddle displacements in m; the paddle's velocity is the
      slope of the linear interpolation between them (see :func:`paddle_state`).
    """
    k = solitary_wavenumber(height, depth)
    c = solitary_celerity(height, depth, g)
    x0 = math.acosh(10.0) / k if x0 is None else float(x0)
    step = min(duration / 4000.0, 1.0 / (200.0 * k * c)) if step is None else float(step)
    n = max(int(math.ceil(duration / step)), 2)
    t = np.linspace(0.0, duration, n + 1)
    h = t[1] - t[0]

    def rate(ti, xi):
        eta = height / math.cosh(k * (c * ti - xi - x0)) ** 2
        return c * eta / (depth + eta)

    x = np.zeros_like(t)
    for i in range(n):
        ti, xi = t[i], x[i]
        a = rate(ti, xi)
        b = rate(ti + 0.5 * h, xi + 0.5 * h * a)
        cc = rate(ti + 0.5 * h, xi + 0.5 * h * b)
        dd = rate(ti + h, xi + h * cc)
        x[i + 1] = xi + h * (a + 2 * b + 2 * cc + dd) / 6.0
    return t, x


def read_paddle_series(path):
    """A paddle trajectory from a CSV file of (t in s, x in m) rows; a header line and
    ``#`` comments are skipped.  Times must increase strictly.

    Returns:
      (t, x): (M,) arrays, M >= 2.

    Raises:
      ValueError: fewer than two rows, or times that do not increase.
    """
    rows = []
    for line in open(path, encoding="utf-8"):
        text = line.split("#", 1)[0].strip()
        if not text:
            continue
        parts = [p for p in text.replace(";", ",").replace("\t", ",").split(",") if p.strip()]
        try:
            rows.append([float(parts[0]), float(parts[1])])
        except (ValueError, IndexError):
            if rows:
                raise ValueError(f"{path}: cannot read the row {text!r} as (t, x)") from None
            continue            # a header
    arr = np.asarray(rows, float)
    if arr.shape[0] < 2:
        raise ValueError(f"{path}: a paddle series needs at least two (t, x) rows")
    if np.any(np.diff(arr[:, 0]) <= 0):
        raise ValueError(f"{path}: the times of a paddle series must increase strictly")
    return arr[:, 0], arr[:, 1]


def paddle_state(times, positions, t):
    """Position (m) and velocity (m/s) of a paddle that moves linearly between the samples
    (``times`` (M,) s, ``positions`` (M,) m) at time ``t`` (s, a scalar; numpy or jax).

    Before the first sample and after the last one the paddle stands at the end value with
    zero velocity; in between its velocity is the slope of the current segment, so that
    the position is exactly the integral of the velocity.
    """
    import jax.numpy as jnp

    tt = jnp.asarray(times)
    xx = jnp.asarray(positions)
    x = jnp.interp(t, tt, xx)
    i = jnp.clip(jnp.searchsorted(tt, t, side="right") - 1, 0, tt.shape[0] - 2)
    slope = (xx[i + 1] - xx[i]) / (tt[i + 1] - tt[i])
    u = jnp.where((t >= tt[0]) & (t < tt[-1]), slope, 0.0)
    return x, u
