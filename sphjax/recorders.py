"""Host-side measurements on saved frames: surge-front position, residual column height
and kernel-weighted pressure probes, as used by the dam-break validations.

Every function here takes numpy arrays from :attr:`sphjax.runner.Result.frames` (or the
matching variables of ``result.nc``) and returns numpy arrays in SI units.
"""
from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from sphjax.kernels import get_kernel

#: particles closer than LINK_FACTOR * spacing belong to the same body of water
LINK_FACTOR = 1.5


def main_body(position: np.ndarray, spacing: float, link_factor: float = LINK_FACTOR) -> np.ndarray:
    """Mask of the particles in the largest connected body of water at one instant.

    Two particles are connected when they are closer than ``link_factor * spacing``;
    spray (drops and isolated particles that left the bulk) forms separate, smaller
    components and is excluded.

    Args:
      position: (N, D) particle positions, m.
      spacing: initial lattice spacing dx, m.
      link_factor: linking distance in units of dx.

    Returns:
      (N,) bool, True for the particles of the largest component.
    """
    n = position.shape[0]
    pairs = cKDTree(position).query_pairs(link_factor * spacing, output_type="ndarray")
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    return labels == np.argmax(np.bincount(labels))


def surge_front(positions: np.ndarray, spacing: float, floor: float = 0.0, band: float | None = None,
                axis: int = 0, vertical: int = 1) -> np.ndarray:
    """Surge-front position along ``axis`` for each frame.

    The front is the largest ``x`` of main-body particles (see :func:`main_body`) within
    ``band`` of the floor, plus half a spacing (a particle centre sits dx/2 inside the
    water it represents), so that the initial column face at x = a gives exactly a.

    Args:
      positions: (T, N, D) particle positions over T frames, m.
      spacing: lattice spacing dx, m.
      floor: height of the floor along ``vertical``, m.
      band: height above the floor, m, within which particles count (default 3 dx).
      axis: horizontal axis along which the front runs.
      vertical: the vertical axis (1 in 2D, the gravity axis in 3D, e.g. 2).

    Returns:
      (T,) front position, m (NaN for a frame with no main-body particle near the floor).
    """
    band = 3.0 * spacing if band is None else band
    out = np.empty(positions.shape[0])
    for k, x in enumerate(positions):
        sel = main_body(x, spacing) & (x[:, vertical] - floor < band)
        out[k] = x[sel, axis].max() + 0.5 * spacing if sel.any() else np.nan
    return out


def column_height(positions: np.ndarray, spacing: float, wall: float = 0.0, band: float | None = None,
                  axis: int = 0, vertical: int = 1, floor: float = 0.0) -> np.ndarray:
    """Residual water height at a vertical wall for each frame.

    The height is the largest ``y`` of main-body particles within ``band`` of the wall
    (plane ``x[axis] = wall``, water on the side of larger x), plus half a spacing, minus
    the floor height.

    Args:
      positions: (T, N, D) particle positions, m.
      spacing: lattice spacing dx, m.
      wall: position of the wall along ``axis``, m.
      band: distance from the wall, m, within which particles count (default 3 dx).
      axis, vertical: horizontal axis normal to the wall and vertical axis.
      floor: floor height along ``vertical``, m.

    Returns:
      (T,) water height at the wall, m (0 where no main-body particle is near the wall).
    """
    band = 3.0 * spacing if band is None else band
    out = np.empty(positions.shape[0])
    for k, x in enumerate(positions):
        sel = main_body(x, spacing) & (x[:, axis] - wall < band)
        out[k] = x[sel, vertical].max() + 0.5 * spacing - floor if sel.any() else 0.0
    return out


def probe_pressure(frames: dict, point, h: float, mass=None, kernel: str = "wendland_c2",
                   min_fill: float = 0.1) -> np.ndarray:
    """Pressure at a fixed point by a Shepard (kernel-normalised) average of particle pressures.

    ``p(x0) = sum_j p_j W(|x0 - x_j|, h) V_j / sum_j W(|x0 - x_j|, h) V_j`` with
    ``V_j = m_j / rho_j``.  The normalisation makes the estimate consistent at a wall,
    where only part of the kernel support holds fluid.  Where the support holds little
    fluid (``sum_j W V_j < min_fill``) the probe is dry and reads 0 (gauge pressure).

    Args:
      frames: dict with ``position`` (T, N, D) in m, ``pressure`` (T, N) in Pa and
        ``density`` (T, N) in kg/m^3, e.g. :attr:`sphjax.runner.Result.frames`.
      point: (D,) probe position in m, e.g. a point on a wall.
      h: smoothing length in m (the support is that of ``kernel``: 2h for Wendland C2).
      mass: particle mass in kg, a scalar or (N,); defaults to ``frames["mass"]``.
      kernel: kernel name from :mod:`sphjax.kernels`.
      min_fill: smallest Shepard sum ``sum_j W V_j`` (dimensionless: 1 in the bulk, about
        1/2 on a flat wall under water) for which the probe counts as wet.

    Returns:
      (T,) pressure in Pa.
    """
    if mass is None:
        if "mass" not in frames:
            raise ValueError("probe_pressure needs the particle mass (frames['mass'] or mass=)")
        mass = frames["mass"]
    k = get_kernel(kernel)
    pos = np.asarray(frames["position"], float)
    pres = np.asarray(frames["pressure"], float)
    rho = np.asarray(frames["density"], float)
    mass = np.broadcast_to(np.asarray(mass, float), rho.shape[-1:])
    point = np.asarray(point, float)
    dim = pos.shape[-1]
    support = k.support(h)
    out = np.zeros(pos.shape[0])
    for t in range(pos.shape[0]):
        r = np.linalg.norm(pos[t] - point, axis=-1)
        near = r < support
        if not np.any(near):
            continue
        wv = np.asarray(k.w(r[near], h, dim), float) * mass[near] / rho[t, near]
        if wv.sum() >= min_fill:
            out[t] = np.sum(pres[t, near] * wv) / wv.sum()
    return out


def surface_elevation(positions: np.ndarray, spacing: float, x_bins: np.ndarray, level: float = 0.0,
                      axis: int = 0, vertical: int = 1) -> np.ndarray:
    """Free-surface elevation above still water in bins along ``axis`` for each frame.

    In every bin the surface is the highest main-body particle (see :func:`main_body`, so
    spray does not count) plus half a spacing, the top of the water that particle
    represents; a bin without main-body particles reads NaN.

    Args:
      positions: (T, N, D) or (N, D) particle positions, m.
      spacing: lattice spacing dx, m.
      x_bins: (B + 1,) bin edges along ``axis``, m.
      level: still-water level, m (subtracted, so the result is eta).
      axis: horizontal axis of the bins.  vertical: the vertical axis (the last in 3D: 2).

    Returns:
      (T, B) elevation eta in m ((B,) for a single frame).
    """
    positions = np.asarray(positions, float)
    single = positions.ndim == 2
    frames = positions[None] if single else positions
    edges = np.asarray(x_bins, float)
    out = np.full((frames.shape[0], edges.size - 1), np.nan)
    for k, x in enumerate(frames):
        body = x[main_body(x, spacing)]
        b = np.digitize(body[:, axis], edges) - 1
        ok = (b >= 0) & (b < edges.size - 1)
        top = np.full(edges.size - 1, -np.inf)
        np.maximum.at(top, b[ok], body[ok, vertical])
        out[k] = np.where(np.isfinite(top), top + 0.5 * spacing - level, np.nan)
    return out[0] if single else out


def wave_crest(positions: np.ndarray, spacing: float, x_bins: np.ndarray, level: float = 0.0,
               axis: int = 0, vertical: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Crest position and height of a wave for each frame, from :func:`surface_elevation`.

    The crest is the vertex of the parabola through the highest bin and its two
    neighbours (sub-bin accuracy); bins must be wider than the spacing so that every
    bin under water holds a particle.

    Returns:
      (x_crest (T,), eta_crest (T,)), m.
    """
    eta = np.atleast_2d(surface_elevation(positions, spacing, x_bins, level, axis, vertical))
    centres = 0.5 * (np.asarray(x_bins)[1:] + np.asarray(x_bins)[:-1])
    width = centres[1] - centres[0]
    xc, hc = np.empty(eta.shape[0]), np.empty(eta.shape[0])
    for k, e in enumerate(np.nan_to_num(eta, nan=-np.inf)):
        i = int(np.argmax(e))
        xc[k], hc[k] = centres[i], e[i]
        if 0 < i < e.size - 1 and np.all(np.isfinite(e[i - 1:i + 2])):
            a, b, c = e[i - 1], e[i], e[i + 1]
            den = a - 2 * b + c
            if den < 0:
                s = 0.5 * (a - c) / den
                xc[k] = centres[i] + s * width
                hc[k] = b - 0.25 * (a - c) * s
    return xc, hc


def shoreline(positions: np.ndarray, spacing: float, axis: int = 0, vertical: int = 1) -> np.ndarray:
    """Position of the water's landward tip for each frame: the main-body particle
    (see :func:`main_body`) farthest along ``axis``.

    The run-up is the largest ``[..., 1] - level`` over time (the tip's height above the
    still-water level, to within half a spacing).

    Args:
      positions: (T, N, D) particle positions, m.

    Returns:
      (T, 2) the tip's (position along ``axis``, height along ``vertical``), m.
    """
    out = np.empty((positions.shape[0], 2))
    for k, x in enumerate(np.asarray(positions, float)):
        body = x[main_body(x, spacing)]
        i = int(np.argmax(body[:, axis]))
        out[k] = body[i, axis], body[i, vertical]
    return out
