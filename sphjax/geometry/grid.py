"""Signed-distance fields sampled once on a regular grid and interpolated inside jit.

Multilinear interpolation (bilinear in 2D, trilinear in 3D) of the sampled values; the
value is continuous everywhere and its gradient is piecewise smooth, so with a grid
spacing at or below the particle spacing the wall normals are smooth enough for wall
forces.  Points outside the grid are clamped to its boundary and extended linearly
along the outward direction (distance grows with the distance to the grid).
"""
from __future__ import annotations

import dataclasses

import jax.numpy as jnp
import numpy as np


@dataclasses.dataclass(frozen=True)
class GridSDF:
    """A sampled SDF (negative inside the solid).

    Attributes:
      origin: (D,) position of grid node (0, ..., 0), m.
      spacing: (D,) node spacing per axis, m.
      values: numpy array of shape (n_0, ..., n_{D-1}), signed distance at the nodes, m.
    """

    origin: np.ndarray
    spacing: np.ndarray
    values: np.ndarray

    @property
    def dim(self) -> int:
        return self.values.ndim

    @property
    def upper(self) -> np.ndarray:
        return self.origin + self.spacing * (np.asarray(self.values.shape) - 1)

    def params(self, dtype=jnp.float32) -> dict:
        """The arrays that :func:`grid_sdf` reads, as a params sub-dict."""
        return {"origin": jnp.asarray(self.origin, dtype), "spacing": jnp.asarray(self.spacing, dtype),
                "values": jnp.asarray(self.values, dtype)}


def sample_grid(sdf_fn, lower, upper, spacing) -> GridSDF:
    """Sample a vectorised SDF ``sdf_fn((M, D) points) -> (M,)`` on the box [lower, upper].

    The node spacing is at most ``spacing`` on each axis (the box is covered exactly).
    """
    lower = np.asarray(lower, float)
    upper = np.asarray(upper, float)
    n = np.maximum(np.ceil((upper - lower) / spacing).astype(int), 1) + 1
    h = (upper - lower) / (n - 1)
    axes = [lower[k] + h[k] * np.arange(n[k]) for k in range(lower.size)]
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, lower.size)
    vals = np.asarray(sdf_fn(pts), float).reshape(tuple(n))
    return GridSDF(origin=lower, spacing=h, values=vals)


def grid_sdf(x, origin, spacing, values):
    """Interpolated signed distance at one point ``x`` (D,), differentiable in x.

    Args:
      x: (D,) point, m.
      origin, spacing: (D,) grid geometry, m.
      values: (n_0, ..., n_{D-1}) node values, m.
    """
    dim = x.shape[0]
    shape = jnp.asarray(values.shape)
    upper = origin + spacing * (shape - 1)
    xc = jnp.clip(x, origin, upper)
    u = (xc - origin) / spacing
    i0 = jnp.clip(jnp.floor(u).astype(jnp.int32), 0, shape - 2)
    t = u - i0
    val = 0.0
    for corner in range(2**dim):
        bits = [(corner >> k) & 1 for k in range(dim)]
        idx = tuple(i0[k] + bits[k] for k in range(dim))
        w = 1.0
        for k in range(dim):
            w = w * (t[k] if bits[k] else 1.0 - t[k])
        val = val + w * values[idx]
    # outside the grid: add the distance from the clamped point
    out = x - xc
    outside = jnp.sqrt(jnp.sum(out * out) + 1e-30) - 1e-15
    return val + jnp.where(jnp.any(out != 0.0), outside, 0.0)
