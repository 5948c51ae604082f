"""The initial particle lattices: square and hexagonal in 2D, cubic and HCP in 3D, clipped
to a region given by a signed-distance function."""
from __future__ import annotations

import numpy as np


def lattice_points(kind: str, lower, upper, spacing: float) -> tuple[np.ndarray, float]:
    """Lattice points inside the box [lower, upper] and the volume per point.

    Args:
      kind: ``square`` / ``cubic`` (simple cubic), ``hex`` (2D triangular) or ``hcp`` (3D).
      lower, upper: (D,) box corners in m.
      spacing: nearest-neighbour distance dx in m.

    Returns:
      points (M, D) in m, and the volume (area in 2D) per point in m^D. Points sit
      half a layer in from the box faces.
    """
    lower = np.asarray(lower, float)
    upper = np.asarray(upper, float)
    dim = lower.size
    dx = spacing
    if kind in ("square", "cubic"):
        axes = [np.arange(lo + 0.5 * dx, hi - 0.25 * dx, dx) for lo, hi in zip(lower, upper)]
        pts = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, dim)
        return pts, dx**dim
    if kind == "hex" and dim == 2:
        dy = dx * np.sqrt(3.0) / 2.0
        ys = np.arange(lower[1] + 0.5 * dy, upper[1] - 0.25 * dy, dy)
        rows = []
        for k, y in enumerate(ys):
            off = 0.25 * dx if k % 2 == 0 else 0.75 * dx
            xs = np.arange(lower[0] + off, upper[0] - 0.25 * dx, dx)
            rows.append(np.stack([xs, np.full_like(xs, y)], -1))
        return np.concatenate(rows), dx * dy
    if kind == "hcp" and dim == 3:
        dy = dx * np.sqrt(3.0) / 2.0
        dz = dx * np.sqrt(2.0 / 3.0)
        zs = np.arange(lower[2] + 0.5 * dz, upper[2] - 0.25 * dz, dz)
        ys = np.arange(lower[1] + 0.5 * dy, upper[1] - 0.25 * dy, dy)
        layers = []
        for kz, z in enumerate(zs):
            # A-B stacking: B layers shift by (dx/2, dy/3)
            sx, sy = (0.0, 0.0) if kz % 2 == 0 else (0.5 * dx, dy / 3.0)
            for ky, y in enumerate(ys):
                off = (0.25 * dx if ky % 2 == 0 else 0.75 * dx) + sx
                xs = np.arange(lower[0] + off, upper[0] - 0.25 * dx, dx)
                yy = y + sy
                if yy > upper[1] - 0.25 * dy:
                    continue
                layers.append(np.stack([xs, np.full_like(xs, yy), np.full_like(xs, z)], -1))
        return np.concatenate(layers), dx**3 / np.sqrt(2.0)
    raise ValueError(f"unknown lattice {kind!r} for dimension {dim}")


def fill_region(kind: str, bounds_lower, bounds_upper, spacing: float, inside_fn,
                keep_fn=None) -> tuple[np.ndarray, float]:
    """Lattice points of ``kind`` in the bounding box where ``inside_fn(points) < 0``.

    Args:
      inside_fn: vectorised SDF of the region, (M, D) -> (M,), negative inside.
      keep_fn: optional extra (M, D) -> bool mask (e.g. clear of solids).

    Returns:
      points (M, D) and volume per point, as :func:`lattice_points`.
    """
    pts, vol = lattice_points(kind, bounds_lower, bounds_upper, spacing)
    mask = inside_fn(pts) < 1e-9 * spacing
    if keep_fn is not None:
        mask &= keep_fn(pts)
    return pts[mask], vol
