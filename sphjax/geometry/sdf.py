"""Signed-distance primitives (negative inside the shape), differentiable in point and parameters.

Every primitive takes one point ``x`` of shape (D,) plus array parameters, so it can
be vmapped over particles and differentiated with respect to its parameters.
"""
from __future__ import annotations

import jax.numpy as jnp


def safe_norm(v, axis=-1, eps=1e-12):
    """Euclidean norm with a finite gradient at v = 0."""
    sq = jnp.sum(v * v, axis=axis)
    return jnp.sqrt(jnp.maximum(sq, eps * eps))


def box(x, center, half_size):
    """Axis-aligned box; ``center`` and ``half_size`` are (D,) in m."""
    q = jnp.abs(x - center) - half_size
    outside = safe_norm(jnp.maximum(q, 0.0))
    outside = jnp.where(jnp.all(q <= 0.0), 0.0, outside)
    inside = jnp.minimum(jnp.max(q), 0.0)
    return outside + inside


def rounded_box(x, center, half_size, radius):
    """Box with edges rounded by ``radius`` (m); the outer extent stays ``half_size``."""
    return box(x, center, half_size - radius) - radius


def sphere(x, center, radius):
    """Ball (a disc in 2D) of ``radius`` (m) about ``center`` (D,)."""
    return safe_norm(x - center) - radius


def halfspace(x, point, normal):
    """Solid below the plane through ``point`` with outward ``normal`` (normalised here),
    e.g. a sloped beach plane."""
    n = normal / safe_norm(normal)
    return jnp.dot(x - point, n)


def capsule(x, a, b, radius):
    """Segment from ``a`` to ``b`` (D,) thickened by ``radius`` (m)."""
    ab = b - a
    t = jnp.clip(jnp.dot(x - a, ab) / jnp.maximum(jnp.dot(ab, ab), 1e-30), 0.0, 1.0)
    return safe_norm(x - (a + t * ab)) - radius


def cylinder(x, center, radius, half_height):
    """Cylinder whose axis is the last coordinate (vertical in 3D); in 2D a rectangle."""
    radial = safe_norm(x[:-1] - center[:-1]) if x.shape[0] > 2 else jnp.abs(x[0] - center[0])
    d = jnp.stack([radial - radius, jnp.abs(x[-1] - center[-1]) - half_height])
    return jnp.minimum(jnp.max(d), 0.0) + jnp.where(jnp.all(d <= 0), 0.0, safe_norm(jnp.maximum(d, 0.0)))


def smooth_union(a, b, k):
    """Polynomial smooth minimum of two distances with blend width ``k`` (m); k -> 0 is min."""
    k = jnp.maximum(k, 1e-12)
    hmix = jnp.clip(0.5 + 0.5 * (b - a) / k, 0.0, 1.0)
    return b * (1.0 - hmix) + a * hmix - k * hmix * (1.0 - hmix)


def smooth_subtract(a, b, k):
    """Shape ``a`` with shape ``b`` carved out, blended over width ``k`` (m)."""
    return -smooth_union(-a, b, k)


def polygon(p, vertices):
    """Closed 2D polygon with (K, 2) ``vertices`` (either orientation), at a 2D point ``p``:
    distance to the nearest edge, negative inside (even-odd rule)."""
    a = vertices
    b = jnp.roll(vertices, -1, axis=0)
    e = b - a
    w = p[None, :] - a
    t = jnp.clip(jnp.sum(w * e, axis=1) / jnp.maximum(jnp.sum(e * e, axis=1), 1e-30), 0.0, 1.0)
    dist = jnp.min(safe_norm(w - t[:, None] * e))
    # even-odd crossings of the ray from p along +x
    up = (a[:, 1] <= p[1]) != (b[:, 1] <= p[1])
    x_cross = a[:, 0] + (p[1] - a[:, 1]) * e[:, 0] / jnp.where(e[:, 1] == 0, 1.0, e[:, 1])
    inside = jnp.sum(up & (p[0] < x_cross)) % 2 == 1
    return jnp.where(inside, -dist, dist)


def extrude(x, section_sdf, center, half_length, angle):
    """A 2D cross-section in the (u, z) plane extruded along v over 2 ``half_length`` (m),
    where (u, v) are plan coordinates about ``center`` (x, y) turned by ``angle`` (rad,
    about z; u is across the crest).  Exact outside and inside for a convex section."""
    c, s_ = jnp.cos(angle), jnp.sin(angle)
    dx, dy = x[0] - center[0], x[1] - center[1]
    u = c * dx + s_ * dy
    v = -s_ * dx + c * dy
    d2 = section_sdf(jnp.stack([u, x[2]]))
    q = jnp.stack([d2, jnp.abs(v) - half_length])
    return jnp.minimum(jnp.max(q), 0.0) + jnp.where(jnp.all(q <= 0), 0.0, safe_norm(jnp.maximum(q, 0.0)))


def mound_section(center, base, crest_height, crest_width, slope):
    """(4, 2) vertices of a trapezoidal mound: crest ``crest_width`` wide at
    ``base + crest_height``, side slopes ``slope`` (horizontal : vertical), centred at u = center."""
    half_top = 0.5 * crest_width
    half_bot = half_top + slope * crest_height
    top = base + crest_height
    return jnp.stack([jnp.stack([center - half_bot, base]), jnp.stack([center + half_bot, base]),
                      jnp.stack([center + half_top, top]), jnp.stack([center - half_top, top])])


def mound(x, center, base, crest_height, crest_width, slope, half_length, angle):
    """A rubble-mound breakwater of trapezoidal section (:func:`mound_section`).

    2D: ``center`` (1,) is its x.  3D: ``center`` (2,) is the (x, y) of the crest's
    middle; the section is extruded over 2 ``half_length`` along the crest, which is
    turned by ``angle`` (rad) from the y axis.  ``half_length`` and ``angle`` are unused in 2D.
    """
    if x.shape[0] == 3:
        section = mound_section(jnp.zeros_like(base), base, crest_height, crest_width, slope)
        return extrude(x, lambda q: polygon(q, section), center, half_length, angle)
    return polygon(x, mound_section(center[0], base, crest_height, crest_width, slope))


def crest_section(center, base, width, heights):
    """(K + 2, 2) vertices of a mound whose crest is a polyline through the K ``heights``
    (above ``base``), equally spaced across ``width`` and falling to the base at both ends."""
    k = heights.shape[0]
    u = center - 0.5 * width + width * jnp.arange(1, k + 1) / (k + 1)
    top = jnp.stack([u, base + heights], axis=1)[::-1]
    feet = jnp.stack([jnp.stack([center - 0.5 * width, base]), jnp.stack([center + 0.5 * width, base])])
    return jnp.concatenate([feet, top], axis=0)


def crest_profile(x, center, base, width, heights, half_length, angle):
    """A free-form breakwater with the section of :func:`crest_section`; 3D as :func:`mound`."""
    if x.shape[0] == 3:
        section = crest_section(jnp.zeros_like(base), base, width, heights)
        return extrude(x, lambda q: polygon(q, section), center, half_length, angle)
    return polygon(x, crest_section(center[0], base, width, heights))


def polygon_area(vertices):
    """Signed-area magnitude of a (K, 2) polygon (shoelace), m^2."""
    a, b = vertices, jnp.roll(vertices, -1, axis=0)
    return 0.5 * jnp.abs(jnp.sum(a[:, 0] * b[:, 1] - b[:, 0] * a[:, 1]))
