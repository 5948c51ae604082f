"""A design's constraints: their values (<= 0 satisfied) in physical units, a penalty, the
projection onto the feasible set, and both ways of enforcing them in the optimiser as optax
transformations: sliding along the material budget while it binds, and projecting each
update onto the feasible set."""
from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import optax

from sphjax.design.problem import Study, footprint, material, structure_shape, wet_interval


def constraint_values(study_or_scene, conf, params):
    """Named constraint values g (<= 0 is satisfied; > 0 is the violation) in physical
    units: budget (m^2 or m^3), keep-out overlaps (m), wet rule (m), and bounds (the
    largest excess over a bound)."""
    scene = study_or_scene.scene if isinstance(study_or_scene, Study) else study_or_scene
    name = conf.structure
    p = params.solids[name]
    out = {}
    for k, b in conf.variables.items():
        lo, hi = jnp.asarray(b.lower, p[k].dtype), jnp.asarray(b.upper, p[k].dtype)
        out[f"bounds.{k}"] = jnp.max(jnp.maximum(lo - p[k], p[k] - hi))
    c = conf.constraints
    if c.budget is not None:
        out["budget"] = material(scene, params, name) - c.budget
    if scene.dim == 2:
        lo, hi = footprint(scene, params, name)
        for i, z in enumerate(c.keep_out):
            out[f"keep_out.{i}"] = jnp.minimum(hi, z.upper[0]) - jnp.maximum(lo, z.lower[0])
        if c.in_water:
            wlo, whi = wet_interval(scene, name)
            out["in_water"] = jnp.maximum(wlo - lo, hi - whi)
    else:
        corners = footprint(scene, params, name)
        for i, z in enumerate(c.keep_out):
            zl, zu = jnp.asarray(z.lower[:2]), jnp.asarray(z.upper[:2])
            ov = jnp.minimum(corners.max(0), zu) - jnp.maximum(corners.min(0), zl)
            out[f"keep_out.{i}"] = jnp.min(ov)
        if c.in_water and scene.grids:
            level = [b.region.level for b in scene.config.fluid if b.region.type == "water"]
            if level:
                from sphjax.geometry.grid import grid_sdf
                gp = params.solids[next(iter(scene.grids))]
                pts = jnp.concatenate([corners, jnp.full((4, 1), level[0], corners.dtype)], axis=1)
                d = jax.vmap(lambda q: grid_sdf(q, gp["origin"], gp["spacing"], gp["values"]))(pts)
                out["in_water"] = jnp.max(-d)            # corners at the water line must be in water
    return out


def penalty(scene, conf, params):
    """Squared constraint violations, each relative to its natural scale."""
    g = constraint_values(scene, conf, params)
    total = 0.0
    for k, v in g.items():
        if k.startswith("bounds."):
            continue
        scale = conf.constraints.budget if k == "budget" else scene.spacing * 4
        total = total + jnp.maximum(v / scale, 0.0) ** 2
    return conf.constraints.penalty_weight * total


def project(scene, conf, params):
    """Satisfy the constraints by projection (host side, numpy): clip to bounds, scale
    the size variables down to the budget (bisection on a common factor), and in 2D move
    the footprint out of keep-out zones and into the water."""
    name = conf.structure
    own = params.solids[name]
    p = {k: np.asarray(v, float) for k, v in own.items()}

    def clip(q):
        for k, b in conf.variables.items():
            q[k] = np.clip(q[k], b.lower, b.upper)
        return q

    def full(q):
        return params.with_solid(name, {k: jnp.asarray(v, own[k].dtype) for k, v in q.items()})

    p = clip(p)
    c = conf.constraints
    if c.budget is not None:
        shape = structure_shape(scene, name)
        sizes = [k for k in conf.variables if k in shape.sizes]
        if sizes and float(material(scene, full(p), name)) > c.budget:
            lo, hi = 0.0, 1.0
            base = {k: p[k].copy() for k in sizes}
            for _ in range(40):
                mid = 0.5 * (lo + hi)
                q = {**p, **{k: base[k] * mid for k in sizes}}
                lo, hi = (mid, hi) if float(material(scene, full(q), name)) <= c.budget else (lo, mid)
            p = {**p, **{k: base[k] * lo for k in sizes}}
    if scene.dim == 2 and "center" in conf.variables:
        for _ in range(3):
            lo_, hi_ = (float(v) for v in footprint(scene, full(p), name))
            half = 0.5 * (hi_ - lo_)
            for z in c.keep_out:
                if min(hi_, z.upper[0]) > max(lo_, z.lower[0]):           # overlap: move to the nearer side
                    left, right = z.lower[0] - half, z.upper[0] + half
                    x = p["center"][0]
                    p["center"] = np.array([left if abs(x - left) <= abs(x - right) else right])
            if c.in_water:
                wlo, whi = wet_interval(scene, name)
                x = float(np.clip(p["center"][0], wlo + half, whi - half))
                p["center"] = np.array([x])
            p = clip(p)
    return full(p)


def clip_to_bounds(conf, variables: dict) -> dict:
    """The variables clipped to their bounds."""
    return {k: jnp.clip(v, jnp.asarray(conf.variables[k].lower, v.dtype), jnp.asarray(conf.variables[k].upper, v.dtype))
            for k, v in variables.items()}


def slide_along(g, n):
    """``g`` with its component along ``n`` removed when a descent step (along -g) would
    increase the constrained quantity (n . g < 0); else ``g`` unchanged."""
    dot = sum(jnp.vdot(a, b) for a, b in zip(jax.tree.leaves(g), jax.tree.leaves(n)))
    nn = sum(jnp.vdot(b, b) for b in jax.tree.leaves(n))
    c = jnp.where((dot < 0) & (nn > 0), dot / jnp.where(nn > 0, nn, 1.0), 0.0)
    return jax.tree.map(lambda a, b: a - c * b, g, n)


class Coordinates(NamedTuple):
    """The optimiser's coordinates u of the design variables v: u = (v - lower) / range with
    ``optimizer.normalise`` (range 1 where a variable's bounds coincide), else u = v."""

    lower: dict
    scale: dict

    @classmethod
    def of(cls, conf, variables: dict) -> "Coordinates":
        lowers, ranges = {}, {}
        for k, b in conf.variables.items():
            shape, dtype = np.shape(variables[k]), variables[k].dtype
            span = np.broadcast_to(np.asarray(b.upper, float) - np.asarray(b.lower, float), shape)
            lowers[k] = jnp.asarray(np.broadcast_to(b.lower, shape), dtype)
            ranges[k] = jnp.asarray(np.where(span > 0, span, 1.0), dtype)
        if not conf.optimizer.normalise:
            lowers = jax.tree.map(jnp.zeros_like, lowers)
            ranges = jax.tree.map(jnp.ones_like, ranges)
        return cls(lowers, ranges)

    def to_u(self, v):
        return jax.tree.map(lambda a, lo, r: (a - lo) / r, v, self.lower, self.scale)

    def to_v(self, u):
        return jax.tree.map(lambda a, lo, r: lo + a * r, u, self.lower, self.scale)

    def gradient(self, g_v):
        """A gradient with respect to v as one with respect to u."""
        return jax.tree.map(jnp.multiply, g_v, self.scale)


def slide_along_budget(study: Study, coords: Coordinates, params0, tolerance: float = 1e-3) \
        -> optax.GradientTransformation:
    """An optax transformation of gradients (in the optimiser's coordinates, ``params`` =
    u): while the budget binds (within ``tolerance`` of it), drop the component that would
    spend more material, so that the optimiser trades one size for another along the budget
    instead of pushing into it and being scaled back (``constraints.slide``)."""
    conf = study.config
    name, budget = conf.structure, conf.constraints.budget
    material_grad = jax.jit(jax.grad(lambda v: material(study.scene, params0.with_solid(name, v), name)))

    def update(updates, state, params=None):
        v = coords.to_v(params)
        if float(material(study.scene, params0.with_solid(name, v), name)) - budget >= -tolerance * budget:
            updates = slide_along(updates, coords.gradient(material_grad(v)))
        return updates, state

    return optax.GradientTransformation(lambda params: optax.EmptyState(), update)


def project_updates(study: Study, coords: Coordinates, params0) -> optax.GradientTransformation:
    """An optax transformation of updates (the last of the chain): each update is replaced by
    the step to the feasible point nearest its target, so the design stays feasible:
    :func:`project` with ``constraints.method: projection``, else the bounds' clip."""
    conf = study.config
    name = conf.structure

    def update(updates, state, params=None):
        target = coords.to_v(optax.apply_updates(params, updates))
        if conf.constraints.method == "projection":
            own = project(study.scene, conf, params0.with_solid(name, target)).solids[name]
            feasible = {k: own[k] for k in conf.variables}
        else:
            feasible = clip_to_bounds(conf, target)
        return jax.tree.map(jnp.subtract, coords.to_u(feasible), params), state

    return optax.GradientTransformation(lambda params: optax.EmptyState(), update)
