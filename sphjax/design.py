"""Breakwater design by gradient: the accumulated shore impulse as a differentiable
function of a structure's shape parameters, and an optax loop that minimises it under
a material budget, bounds, keep-out zones and the rule that the structure stays wet.

The objective is a whole rollout: ``loss_fn(scene)`` returns a pure ``params -> loss``
that fills the fluid once on the host, removes (smoothly, through the particle masses)
the fluid that the current structure displaces, runs the checkpointed rollout and
reads the shore-impulse record (:mod:`sphjax.impulse`).

Free-surface SPH is chaotic, so the gradient of one long rollout is noisy (see the
README's design section).  The loss can be averaged over ``members`` rollouts whose
initial particle positions are jittered by ``sigma`` lattice spacings (common random
numbers, fixed across iterations, so the smoothed objective is deterministic), vmapped
in one compiled call.  Its gradient is taken in reverse mode (``smoothing.gradient:
pathwise``, optionally over truncated windows, ``smoothing.truncate``) or by central
differences of the smoothed loss (``finite_difference``: forward rollouts only, the
remedy measured to work on long horizons, :func:`central_difference_fn`); optionally
the update is clipped by its global norm.
"""
from __future__ import annotations

import copy
import dataclasses
import json
import math
import os
import tempfile
import time
from pathlib import Path
from typing import Literal, Optional, Union

import jax
import jax.numpy as jnp
import numpy as np
import yaml
from pydantic import Field, ValidationError, model_validator

from sphjax import impulse
from sphjax.config import ConfigError, SceneConfig, _format_error, _Model, apply_overrides, parse_config
from sphjax.geometry import sdf as sdf_lib
from sphjax.scene import Scene, build_scene
from sphjax.simulate import build
from sphjax.simulate import jit as sim_jit
from sphjax.state import Status


# ---------------------------------------------------------------- config
class Bounds(_Model):
    lower: Union[float, list[float]]
    upper: Union[float, list[float]]


class LossConfig(_Model):
    """``kind``: total, peak or protected shore impulse (``impulse.protected``); ``part``:
    which wall part (default the scene's shore); ``material_weight``: cost per m^2 (2D)
    or m^3 (3D) of structure, in units of the initial loss; ``normalise``: divide the
    impulse by its value for the initial design, so the loss starts at 1."""
    kind: Literal["total", "peak", "protected"] = "total"
    part: Optional[str] = None
    material_weight: float = Field(0.0, ge=0)
    normalise: bool = True


class Zone(_Model):
    """A plan-view box, [x] or [x, y] bounds in m."""
    lower: list[float]
    upper: list[float]


class Constraints(_Model):
    """``method``: ``projection`` (bounds clipped, budget met by scaling the structure's
    size variables, 2D keep-out/wet rules met by moving it; with ``slide`` the gradient
    is also projected onto the budget while it binds) or ``penalty``
    (``penalty_weight`` x squared violation, relative to the budget or the zone size)."""
    method: Literal["projection", "penalty"] = "projection"
    penalty_weight: float = Field(100.0, gt=0)
    budget: Optional[float] = Field(None, gt=0, description="largest section area (2D, m^2) or volume (3D, m^3)")
    keep_out: list[Zone] = []
    in_water: bool = True
    slide: bool = Field(False, description="projection: while the budget binds, drop the gradient's component "
                                           "that would spend more material (in the optimiser's coordinates), so "
                                           "the optimiser trades one size for another along the budget instead "
                                           "of pushing into it and being scaled back")


class OptimizerConfig(_Model):
    name: str = "adam"
    learning_rate: float = Field(0.01, gt=0)
    options: dict = {}
    clip: Optional[float] = Field(None, gt=0, description="clip updates by this global gradient norm")
    normalise: bool = Field(False, description="optimise in coordinates scaled to each variable's bound range, "
                                               "u = (v - lower) / (upper - lower), so that one learning rate "
                                               "suits variables of different units (a step of learning_rate "
                                               "is that fraction of the range for Adam)")


class Smoothing(_Model):
    """How the design gradient is taken.  ``members``, ``sigma``, ``seed``: the loss is
    the mean over ``members`` rollouts with initial positions jittered by ``sigma``
    lattice spacings (fixed draws: common random numbers).  ``gradient``: ``pathwise``
    (reverse mode through the rollout; with ``truncate``, the gradient through the
    fluid state is stopped every ``truncate`` frames) or ``finite_difference`` (central
    differences of that ensemble loss, a step of ``step`` x each variable's bound range,
    one-sided at a bound: forward rollouts only, (2 P + 1) x members of them for P
    variable components; the material and penalty terms keep their exact gradients).
    ``batch``: how many of those 2 P + 1 points are evaluated together (vmapped); None,
    the default, evaluates all of them in one vmapped call, 1 one after another in a
    compiled loop (``jax.lax.map``: one rollout's compile and memory, 2 P + 1 times its
    run time), which is what a large 3D scene on a CPU needs (README).  Measured on the 2D flume (README, gradient_remedy.py): at
    1,288 steps reverse-mode gradients of single rollouts are 0.4-12 % of the smoothed
    slope and disagree in sign, truncated ones 1-12 %; central differences of single
    jittered rollouts have its sign in every draw and lie within a factor 1.6 of it (at
    2,576 steps: reverse mode -395, +990, -30; 10 % differences CV 0.21, 8/8 signs)."""
    members: int = Field(1, ge=1, le=64)
    sigma: float = Field(0.05, ge=0, le=0.5, description="position jitter, lattice spacings")
    seed: int = 0
    gradient: Literal["pathwise", "finite_difference"] = "pathwise"
    step: float = Field(0.1, gt=0, le=0.5, description="finite-difference step, fraction of the bound range")
    truncate: Optional[int] = Field(None, ge=1, description="pathwise: frames per gradient window")
    batch: Optional[int] = Field(None, ge=1, description="finite_difference: points per vmapped call "
                                 "(None: all at once; 1: one after another)")

    @model_validator(mode="after")
    def _truncate_is_pathwise(self):
        if self.truncate is not None and self.gradient != "pathwise":
            raise ValueError("truncate applies to the pathwise gradient only")
        if self.batch is not None and self.gradient != "finite_difference":
            raise ValueError("batch applies to the finite_difference gradient only")
        return self


class DesignConfig(_Model):
    scene: str
    set: list[str] = []
    structure: str
    variables: dict[str, Bounds] = Field(min_length=1)
    loss: LossConfig = LossConfig()
    constraints: Constraints = Constraints()
    optimizer: OptimizerConfig = OptimizerConfig()
    smoothing: Smoothing = Smoothing()
    iterations: int = Field(20, ge=1)


SIZE_VARIABLES = ("crest_height", "crest_width", "heights", "width", "half_length", "half_size", "radius")
MATERIAL_SHAPES = ("mound", "crest_profile", "box", "rounded_box")


@dataclasses.dataclass
class Study:
    """A loaded design study: its config, the scene and the file it came from."""

    config: DesignConfig
    scene: Scene
    path: Path
    scene_raw: dict


def load_study(path, overrides: list[str] | None = None) -> Study:
    """Read a design YAML, load its scene (relative to it) and check the names it uses.

    With a pathwise gradient the study's scene gets ``walls.body_axis: true`` unless its
    config sets it (the wall terms over the body axis: the same maths, reverse mode 1.4-1.6x
    faster; see :mod:`sphjax.effects.walls`); ``Study.scene_raw`` (the best design's
    config) stays as written."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"design file {str(path)!r} does not exist")
    try:
        raw = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as e:
        raise ConfigError(f"design file {str(path)!r} is not valid YAML: {e}") from None
    raw = apply_overrides(raw, overrides or [])
    try:
        conf = DesignConfig.model_validate(raw)
    except ValidationError as e:
        raise ConfigError(_format_error(e, str(path))) from None
    scene_path = (path.parent / conf.scene).resolve()
    from sphjax.config import load_config
    sconf = load_config(scene_path, conf.set)
    names = [s.name for s in sconf.solids]
    if conf.structure not in names:
        raise ConfigError(f"{path}: structure: no solid named {conf.structure!r} in {conf.scene}; "
                          f"solids are {names or 'none'}")
    if "impulse" not in sconf.effects:
        raise ConfigError(f"{path}: the scene {conf.scene} must list the 'impulse' effect")
    shape = next(s.shape for s in sconf.solids if s.name == conf.structure)
    _, p = shape.sdf_params()
    for k, b in conf.variables.items():
        if k not in p:
            raise ConfigError(f"{path}: variables.{k}: the {shape.type} {conf.structure!r} has parameters "
                              f"{', '.join(p)}")
        lo, hi = np.broadcast_to(b.lower, np.shape(p[k])), np.broadcast_to(b.upper, np.shape(p[k]))
        if np.any(lo > hi):
            raise ConfigError(f"{path}: variables.{k}: lower > upper")
    dump = sconf.model_dump(mode="json")        # as written (the best design's config is a forward run)
    if conf.smoothing.gradient == "pathwise" and sconf.walls.body_axis is None:
        # reverse mode of the wall terms is 1.4-1.6x faster written over the body axis
        sconf = sconf.model_copy(update={"walls": sconf.walls.model_copy(update={"body_axis": True})})
    scene = build_scene(sconf)
    try:        # the loss's part (default: the shore) must be one the record keeps on its own
        impulse.part_index(scene, conf.loss.part or impulse.shore_name(scene))
    except KeyError as e:
        raise ConfigError(f"{path}: loss.part: {e.args[0]}") from None
    return Study(conf, scene, path, dump)


# ---------------------------------------------------------------- the objective
def _structure_sdf(scene, params, name, x):
    body = next(b for b in scene.walls if b.name == name)
    return jax.vmap(lambda p: sdf_lib.shape_sdf(body.kind, p, params["solids"][name]))(x)


def open_water_scene(scene: Scene, structure: str) -> Scene:
    """The scene with its fluid filled as if ``structure`` were absent (the structure
    itself stays): the design loss then removes whatever fluid the current shape displaces."""
    raw = scene.config.model_dump(mode="json")
    raw["solids"] = [s for s in raw["solids"] if s["name"] != structure]
    free = build_scene(parse_config(raw))
    return dataclasses.replace(scene, initial_position=free.initial_position, initial_velocity=free.initial_velocity,
                               initial_density=free.initial_density)


def displaced_mass(scene, params, structure, position, mass):
    """Particle masses with the fluid the structure displaces removed: m s(t), s the
    smooth step 3t^2 - 2t^3 of t = (d - dx/4) / (dx/2) clipped to [0, 1], d the distance to
    the structure.  The step is centred on the filling rule of a scene built with the
    structure in place (particles closer than dx/2 to a solid are not placed), so it
    tends to that fill as its width goes to zero: no massive particle starts closer than
    dx/4 to the structure.  (A step from 0 at the surface to 1 at dx/2 let nearly full
    particles start 0.46 dx from a mound's foot, in its corner with the floor, where the
    walls flung them out within ten steps: 13 of 144 random designs of the equal-budget
    experiment blew up.)"""
    d = _structure_sdf(scene, params, structure, position)
    t = jnp.clip((d - 0.25 * scene.spacing) / (0.5 * scene.spacing), 0.0, 1.0)
    return mass * t * t * (3.0 - 2.0 * t)


def material(scene, params, structure):
    """Cross-section area (2D, m^2) or volume (3D, m^3) of the structure."""
    body = next(b for b in scene.walls if b.name == structure)
    p = params["solids"][structure]
    if body.kind == "mound":
        area = sdf_lib.polygon_area(sdf_lib.mound_section(0.0, p["base"], p["crest_height"], p["crest_width"], p["slope"]))
    elif body.kind == "crest_profile":
        area = sdf_lib.polygon_area(sdf_lib.crest_section(0.0, p["base"], p["width"], p["heights"]))
    elif body.kind in ("box", "rounded_box"):
        hs = p["half_size"]
        return jnp.prod(2.0 * hs)
    else:
        raise ValueError(f"no material measure for a {body.kind!r} structure")
    return area * (2.0 * p["half_length"]) if scene.dim == 3 else area


def footprint(scene, params, structure):
    """Plan-view extent of the structure: (lower, upper) along x in 2D; in 3D the corners
    (4, 2) of its rotated footprint."""
    body = next(b for b in scene.walls if b.name == structure)
    p = params["solids"][structure]
    if body.kind == "mound":
        half = 0.5 * p["crest_width"] + p["slope"] * p["crest_height"]
    elif body.kind == "crest_profile":
        half = 0.5 * p["width"]
    else:
        c, hs = p["center"], p["half_size"]
        return (c[0] - hs[0], c[0] + hs[0]) if scene.dim == 2 else jnp.stack(
            [c[:2] + jnp.stack([sx * hs[0], sy * hs[1]]) for sx in (-1, 1) for sy in (-1, 1)])
    c = p["center"]
    if scene.dim == 2:
        return c[0] - half, c[0] + half
    ca, sa = jnp.cos(p["angle"]), jnp.sin(p["angle"])
    u, v = jnp.stack([ca, sa]), jnp.stack([-sa, ca])
    return jnp.stack([c + su * half * u + sv * p["half_length"] * v for su in (-1, 1) for sv in (-1, 1)])


def _wet_interval(scene, structure=None):
    """x range (2D) where the still-water line lies outside every solid but ``structure``:
    where the ground is below the water, so a structure's footprint may sit there."""
    levels = [b.region.level for b in scene.config.fluid if b.region.type == "water"]
    if not levels:
        return float(scene.lower[0]), float(scene.upper[0])
    from sphjax.scene import _solid_sdf_np
    conf = scene.config.model_copy(update={"solids": [s for s in scene.config.solids if s.name != structure]})
    f = _solid_sdf_np(conf, scene.grids)
    if f is None:
        return float(scene.lower[0]), float(scene.upper[0])
    xs = np.linspace(scene.lower[0], scene.upper[0], 2001)
    wet = f(np.stack([xs, np.full_like(xs, levels[0])], axis=1)) > 0
    if not wet.any():
        return float(scene.lower[0]), float(scene.upper[0])
    # the wet stretch that holds the most water: the longest run of wet samples
    edges = np.flatnonzero(np.diff(np.concatenate([[0], wet.astype(int), [0]])))
    runs = edges.reshape(-1, 2)
    k = int(np.argmax(runs[:, 1] - runs[:, 0]))
    return float(xs[runs[k, 0]]), float(xs[runs[k, 1] - 1])


def constraint_values(study_or_scene, conf: DesignConfig, params):
    """Named constraint values g (<= 0 is satisfied; > 0 is the violation) in physical
    units: budget (m^2 or m^3), keep-out overlaps (m), wet rule (m), and bounds (the
    largest excess over a bound)."""
    scene = study_or_scene.scene if isinstance(study_or_scene, Study) else study_or_scene
    name = conf.structure
    p = params["solids"][name]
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
            wlo, whi = _wet_interval(scene, name)
            out["in_water"] = jnp.maximum(wlo - lo, hi - whi)
    else:
        corners = footprint(scene, params, name)
        for i, z in enumerate(c.keep_out):
            zl, zu = jnp.asarray(z.lower[:2]), jnp.asarray(z.upper[:2])
            ov = jnp.minimum(corners.max(0), zu) - jnp.maximum(corners.min(0), zl)
            out[f"keep_out.{i}"] = jnp.min(ov)
        if c.in_water and scene.grids:
            grid = next(iter(scene.grids.values()))
            level = [b.region.level for b in scene.config.fluid if b.region.type == "water"]
            if level:
                from sphjax.geometry.grid import grid_sdf
                gp = params["solids"][next(iter(scene.grids))]
                pts = jnp.concatenate([corners, jnp.full((4, 1), level[0], corners.dtype)], axis=1)
                d = jax.vmap(lambda q: grid_sdf(q, gp["origin"], gp["spacing"], gp["values"]))(pts)
                out["in_water"] = jnp.max(-d)            # corners at the water line must be in water
    return out


def with_variables(params, structure, variables: dict):
    """params with the structure's design variables replaced.  Values may be arrays,
    numbers or lists (e.g. read back from design.nc, where a scalar is a 1-vector): each
    is reshaped to its parameter's shape and given its dtype."""
    solids = dict(params["solids"])
    own = solids[structure]
    new = {}
    for k, v in variables.items():
        ref = own[k]
        v = jnp.asarray(v, ref.dtype)
        new[k] = v.reshape(jnp.shape(ref)) if v.shape != jnp.shape(ref) else v
    solids[structure] = {**own, **new}
    return {**params, "solids": solids}


def _cut_gradient(state, cut):
    """The state with the gradient through its dynamic fields (position, velocity,
    density and their rates) stopped where ``cut`` (a traced bool) holds.  The masses
    (a direct function of the design through :func:`displaced_mass`) and the running
    records keep theirs, so the impulse accumulated after the cut still reaches the
    parameters through the walls and the masses, and the impulse before it is kept."""
    def cut_(x):
        return jnp.where(cut, jax.lax.stop_gradient(x), x)
    return state.replace(position=cut_(state.position), velocity=cut_(state.velocity), density=cut_(state.density),
                         acceleration=cut_(state.acceleration), density_rate=cut_(state.density_rate))


def loss_fn(scene: Scene, kind: str = "total", part: str | None = None, structure: str | None = None,
            members: int = 1, sigma: float = 0.0, seed: int = 0, capacity_factor: float | None = None,
            with_status: bool = False, truncate: int | None = None):
    """A pure ``params -> loss`` (shore impulse in N s, or N s per metre in 2D) of a whole
    rollout of ``scene`` to its end time.

    Args:
      scene: a scene that lists the ``impulse`` effect.
      kind, part: see :func:`sphjax.impulse.shore_impulse`.
      structure: the designed solid; if given the fluid is filled as if it were absent
        and what the current shape displaces is removed (:func:`displaced_mass`).
      members, sigma, seed: ensemble smoothing (mean over ``members`` rollouts with
        initial positions jittered by ``sigma`` spacings, drawn from ``seed``); sigma = 0
        (or 1 member and sigma = 0) is the plain rollout, 1 member with sigma > 0 one
        jittered rollout.
      capacity_factor: neighbour-buffer head-room (the ensemble shares one allocation).
      with_status: return ``(loss, status)``, status the OR of the members' bitmasks
        (non-zero: the rollout was not clean and its gradient is not to be trusted).
      truncate: truncated-horizon gradient: every ``truncate`` frames the gradient
        through the fluid state is stopped (:func:`_cut_gradient`), so reverse mode
        returns the sum of the windows' sensitivities (each window's impulse to the
        design, given the state it starts from).  The loss value is unchanged; None,
        or ``truncate >= scene.n_frames``, is the full gradient.

    The function is jittable and differentiable (reverse mode, checkpointed per frame
    and step, so memory grows with the number of frames).  The loss is piecewise smooth:
    a wall's normal is only continuous on the normal rays of a polygon's vertices, so at
    a design whose rays pass through lattice points (round numbers on the lattice) it has
    a kink and reverse mode gives one one-sided derivative; and with ``structure`` the
    partly massive particles within half a spacing of it make it rough on micrometre
    scales, where central differences need steps of 1e-6 m or less to find the local
    slope (experiments/design/masked_gradient_check.py).  Jit it with :func:`sphjax.jit`
    (``jax.jit`` with the simulator's XLA options), not a plain ``jax.jit``, which runs it
    slower on CPU.
    """
    if not scene.has("impulse"):
        raise ValueError(f"scene {scene.name}: the design loss needs the 'impulse' effect in its effect list")
    if structure is not None:
        scene = open_water_scene(scene, structure)
    sim = dataclasses.replace(build(scene), freeze_massless=structure is not None)
    _, state0, nbrs0 = sim.init(capacity_factor=capacity_factor if capacity_factor else 1.5)
    n_frames = scene.n_frames

    def draw_offsets(m, sig, sd):
        """(m, N, D) initial-position offsets, m: ``sig`` spacings, normal, from seed ``sd``."""
        return np.random.default_rng(sd).normal(size=(m,) + state0.position.shape) * sig * scene.spacing

    jitter = draw_offsets(members, sigma, seed) if sigma > 0 else None

    def one(params, offset):
        st = state0
        if structure is not None:
            st = st.replace(mass=displaced_mass(scene, params, structure, st.position, st.mass))
        if offset is not None:      # jitter the fluid (not the removed particles inside the structure)
            x, v = st.position + jnp.asarray(offset, st.position.dtype), st.velocity
            for eff in sim.effects:
                x, v = eff.constrain(scene, params, x, v, lambda p: sim.walls_fn(params, p))
            st = st.replace(position=jnp.where((st.mass > 0)[:, None], x, st.position))
        st = sim.prime_fn(params, st, nbrs0)

        def body(c, i):
            s_, nb = c
            if truncate:            # static: an untruncated rollout never traces the cut
                s_ = _cut_gradient(s_, (i > 0) & (i % truncate == 0))
            s_, nb, _ = sim.frame_fn(params, s_, nb)
            return (s_, nb), None
        (st, _), _ = jax.lax.scan(body, (st, nbrs0), jnp.arange(n_frames))
        return st

    def one_loss(params, offset):
        st = one(params, offset)
        return impulse.shore_impulse(scene, st.records, kind, part), st.status

    def with_jitter(params, offsets):
        """The loss with explicit initial-position offsets: ``offsets`` (M, N, D) in m (one
        rollout per member, averaged) or None (the plain rollout).  Jitting this once
        serves every draw of the same size."""
        if offsets is None:
            loss, status = one_loss(params, None)
        else:
            losses, statuses = jax.vmap(lambda o: one_loss(params, o))(jnp.asarray(offsets, state0.position.dtype))
            loss, status = jnp.mean(losses), jax.lax.reduce(statuses, np.int32(0), jax.lax.bitwise_or, (0,))
        return (loss, status) if with_status else loss

    def f(params):
        return with_jitter(params, jitter)
    f.with_jitter = with_jitter
    f.draw_offsets = draw_offsets
    f.scene = scene
    f.simulation = sim
    f.final_state = lambda params: one(params, None)      # the plain rollout's last state (records)
    return f


def central_difference_fn(fun, step: dict, lower: dict, upper: dict, valid=None, batch: int | None = None):
    """Central differences of ``fun`` along every component of its argument at the
    2 P + 1 points (the centre, then +step and -step along each of the P components),
    all in one vmapped call, or ``batch`` at a time.

    Args:
      fun: a pure, vmappable ``variables -> (value, aux)``, variables a dict of arrays and
        value a scalar.
      step, lower, upper: dicts with the keys of ``variables`` (values broadcast to their
        shapes): the step and the bounds; a point is clipped to its bounds, so the
        difference is one-sided at a bound (and zero where lower == upper).
      valid: optional ``aux -> bool`` (traced), whether a point's value can be used (e.g.
        its rollout stayed clean).  Along a component with one bad side the difference is
        one-sided from the centre (the good side against the centre); with both sides bad
        that component of the gradient is 0.  The centre itself is not checked here (the
        caller decides what a bad centre means).
      batch: None: every point in one vmapped call; k: ``jax.lax.map`` over the points, k
        of them vmapped at a time (1: one after another, compiled once).  The same values
        either way, up to the rounding of a vmapped against a plain evaluation.

    Returns:
      ``variables -> (value, aux, grad, aux_all)``: value and aux at ``variables``, the
      gradient (a dict like ``variables``) and aux at every point (leading axis 2 P + 1).
    """
    from jax.flatten_util import ravel_pytree

    def fd(variables):
        x, unravel = ravel_pytree(variables)
        flat = lambda d: ravel_pytree({k: jnp.broadcast_to(jnp.asarray(d[k], x.dtype), jnp.shape(variables[k]))
                                       for k in variables})[0]
        s, lo, hi = flat(step), flat(lower), flat(upper)
        up, down = jnp.minimum(x + s, hi) - x, x - jnp.maximum(x - s, lo)
        eye = jnp.eye(x.size, dtype=x.dtype)
        points = jnp.concatenate([x[None], x + eye * up[:, None], x - eye * down[:, None]])
        one = lambda xi: fun(unravel(xi))
        if batch is None or batch >= points.shape[0]:
            values, aux = jax.vmap(one)(points)
        else:
            values, aux = jax.lax.map(one, points, batch_size=None if batch == 1 else batch)
        n = x.size
        centre, plus, minus = values[0], values[1:n + 1], values[n + 1:]
        if valid is None:
            ok_p = ok_m = jnp.ones((n,), bool)
        else:
            ok = jax.vmap(valid)(aux) & jnp.isfinite(values)
            ok_p, ok_m = ok[1:n + 1], ok[n + 1:]
        # each side's reach: 0 where it is bad, so the difference falls back on the centre
        reach_p, reach_m = jnp.where(ok_p, up, 0.0), jnp.where(ok_m, down, 0.0)
        span = reach_p + reach_m
        top = jnp.where(ok_p, plus, centre)
        bottom = jnp.where(ok_m, minus, centre)
        g = jnp.where(span > 0, (top - bottom) / jnp.where(span > 0, span, 1), 0.0)
        return centre, jax.tree.map(lambda a: a[0], aux), unravel(g), aux
    return fd


# ---------------------------------------------------------------- projection
def project(scene, conf: DesignConfig, params):
    """Satisfy the constraints by projection (host side, numpy): clip to bounds, scale
    the size variables down to the budget (bisection on a common factor), and in 2D move
    the footprint out of keep-out zones and into the water."""
    name = conf.structure
    p = {k: np.asarray(v, float) for k, v in params["solids"][name].items()}

    def clip(q):
        for k, b in conf.variables.items():
            q[k] = np.clip(q[k], b.lower, b.upper)
        return q

    def full(q):
        return with_variables(params, name, {k: jnp.asarray(v, params["solids"][name][k].dtype) for k, v in q.items()})

    p = clip(p)
    c = conf.constraints
    if c.budget is not None:
        sizes = [k for k in conf.variables if k in SIZE_VARIABLES]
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
                wlo, whi = _wet_interval(scene, name)
                x = float(np.clip(p["center"][0], wlo + half, whi - half))
                p["center"] = np.array([x])
            p = clip(p)
    return full(p)


def penalty(scene, conf: DesignConfig, params):
    """Squared constraint violations, each relative to its natural scale."""
    g = constraint_values(scene, conf, params)
    total = 0.0
    for k, v in g.items():
        if k.startswith("bounds."):
            continue
        scale = conf.constraints.budget if k == "budget" else scene.spacing * 4
        total = total + jnp.maximum(v / scale, 0.0) ** 2
    return conf.constraints.penalty_weight * total


# ---------------------------------------------------------------- the study
def make_optimizer(conf: OptimizerConfig):
    """An optax optimiser by name (any ``optax.<name>(learning_rate, **options)``)."""
    import optax
    if not hasattr(optax, conf.name):
        raise ConfigError(f"optimizer.name: optax has no optimiser {conf.name!r}")
    opt = getattr(optax, conf.name)(learning_rate=conf.learning_rate, **conf.options)
    if conf.clip:
        opt = optax.chain(optax.clip_by_global_norm(conf.clip), opt)
    return opt


def _bound_scales(conf, vars_):
    """Each variable's lower bound and bound range (1 where the range is empty), shaped
    and typed like the variable: the map to the optimiser's normalised coordinates."""
    lowers, ranges = {}, {}
    for k, b in conf.variables.items():
        shape, dtype = np.shape(vars_[k]), vars_[k].dtype
        span = np.broadcast_to(np.asarray(b.upper, float) - np.asarray(b.lower, float), shape)
        lowers[k] = jnp.asarray(np.broadcast_to(b.lower, shape), dtype)
        ranges[k] = jnp.asarray(np.where(span > 0, span, 1.0), dtype)
    return lowers, ranges


def _slide_along(g, n):
    """``g`` with its component along ``n`` removed when a descent step (along -g) would
    increase the constrained quantity (n . g < 0); else ``g`` unchanged."""
    dot = sum(jnp.vdot(a, b) for a, b in zip(jax.tree.leaves(g), jax.tree.leaves(n)))
    nn = sum(jnp.vdot(b, b) for b in jax.tree.leaves(n))
    c = jnp.where((dot < 0) & (nn > 0), dot / jnp.where(nn > 0, nn, 1.0), 0.0)
    return jax.tree.map(lambda a, b: a - c * b, g, n)


def _vars_of(params, conf):
    return {k: params["solids"][conf.structure][k] for k in conf.variables}


def _atomic_write(ds, path):
    from sphjax.io import write_netcdf
    write_netcdf(ds, path)


def design_dataset(history: list[dict], conf: DesignConfig):
    """Per-iteration record as an xarray Dataset (``design.nc``)."""
    import xarray as xr
    it = np.arange(len(history))
    data = {
        "loss": ("iteration", [h["loss"] for h in history], {"long_name": "objective (impulse part + material + penalty)"}),
        "impulse": ("iteration", [h["impulse"] for h in history], {"units": "N s", "long_name": "shore impulse"}),
        "loss_impulse": ("iteration", [h["parts"]["impulse"] for h in history]),
        "loss_material": ("iteration", [h["parts"]["material"] for h in history]),
        "loss_penalty": ("iteration", [h["parts"]["penalty"] for h in history]),
        "material": ("iteration", [h["material"] for h in history], {"long_name": "section area (2D, m2) or volume (3D, m3)"}),
        "grad_norm": ("iteration", [h["grad_norm"] for h in history]),
        "wall_time": ("iteration", [h["wall_time"] for h in history], {"units": "s"}),
        "status": ("iteration", [h["status"] for h in history]),
        "fd_dropped": ("iteration", [h.get("fd_dropped", 0) for h in history],
                       {"long_name": "finite-difference points left out (their rollouts went bad)"}),
    }
    ds = xr.Dataset({k: xr.Variable(*v) for k, v in data.items()}, coords={"iteration": it})
    for k in conf.variables:
        vals = np.stack([np.atleast_1d(h["params"][k]) for h in history])
        grads = np.stack([np.atleast_1d(h["grad"][k]) for h in history])
        dim = f"{k}_component"
        ds[f"param_{k}"] = xr.Variable(("iteration", dim), vals)
        ds[f"grad_{k}"] = xr.Variable(("iteration", dim), grads)
    for k in history[0]["constraints"]:
        ds[f"constraint_{k.replace('.', '_')}"] = xr.Variable(
            ("iteration",), [h["constraints"][k] for h in history],
            {"long_name": f"constraint {k} (<= 0 satisfied; the margin to binding)"})
    ds.attrs["design_config"] = json.dumps(conf.model_dump(mode="json"))
    return ds


def run_study(study: Study, out: Path, resume: bool = False, progress: bool = True, iterations: int | None = None,
              log=print, capacity_factor: float | None = None) -> dict:
    """Run (or resume) a design study into ``out``: design.nc, best_design.yaml,
    state.npz (for --resume), impulse_comparison.png.  Returns a summary dict.
    ``capacity_factor``: the neighbour buffers' first head-room (default 1.3 x the
    scene's); an overflow re-allocates them 1.5x larger and repeats the evaluation."""
    import optax
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    conf, scene = study.config, study.scene
    name = conf.structure
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    cap = [capacity_factor or scene.config.neighbours.capacity_factor * 1.3]

    sm = conf.smoothing

    def make():
        return loss_fn(scene, conf.loss.kind, conf.loss.part, structure=name, members=sm.members,
                       sigma=sm.sigma if sm.members > 1 else 0.0, seed=sm.seed, capacity_factor=cap[0],
                       with_status=True, truncate=sm.truncate)
    f = make()
    params0 = scene.initial_params()
    opt = make_optimizer(conf.optimizer)
    n_iter = iterations or conf.iterations
    history, start = [], 0
    if conf.constraints.method == "projection":      # start from a feasible design
        params0 = project(scene, conf, params0)
    vars_ = _vars_of(params0, conf)
    opt_state = opt.init(vars_)
    lowers, ranges = _bound_scales(conf, vars_)
    scales = ranges if conf.optimizer.normalise else jax.tree.map(jnp.ones_like, ranges)
    slide = conf.constraints.method == "projection" and conf.constraints.budget is not None \
        and conf.constraints.slide and scene.walls
    material_grad = jax.jit(jax.grad(lambda v: material(scene, with_variables(params0, name, v), name)))
    state_file = out / "state.npz"
    if resume:
        if not state_file.is_file():
            raise ConfigError(f"--resume: no {state_file} to resume from")
        saved = np.load(state_file, allow_pickle=False)
        history = json.loads(str(saved["history"]))
        leaves, treedef = jax.tree.flatten(opt_state)
        opt_state = jax.tree.unflatten(treedef, [jnp.asarray(saved[f"opt_{i}"]) for i in range(len(leaves))])
        vars_ = {k: jnp.asarray(saved[f"var_{k}"], params0["solids"][name][k].dtype) for k in conf.variables}
        start = len(history)
        log(f"resuming {out} at iteration {start}")

    impulse0 = None
    if history:
        impulse0 = history[0]["impulse"]

    def impulse_objective(v, ref):
        imp, status = f(with_variables(params0, name, v))
        return (imp / ref if conf.loss.normalise else imp), (imp, status)

    def other_objective(v):
        params = with_variables(params0, name, v)
        mat = material(scene, params, name) if scene.walls else jnp.zeros(())
        part_mat = conf.loss.material_weight * mat
        part_pen = penalty(scene, conf, params) if conf.constraints.method == "penalty" else jnp.zeros(())
        return part_mat + part_pen, (part_mat, part_pen, mat)

    def objective(v, ref):
        part_imp, (imp, status) = impulse_objective(v, ref)
        other, (part_mat, part_pen, mat) = other_objective(v)
        return part_imp + other, (imp, status, part_imp, part_mat, part_pen, mat, jnp.zeros((0,), jnp.int32))

    def smoothed_value_and_grad(v, ref):
        """smoothing.gradient = finite_difference: central differences of the (ensemble)
        impulse term, exact gradients of the material and penalty terms."""
        fd = central_difference_fn(lambda u: impulse_objective(u, ref),
                                   {k: sm.step * (np.asarray(b.upper, float) - np.asarray(b.lower, float))
                                    for k, b in conf.variables.items()},
                                   {k: b.lower for k, b in conf.variables.items()},
                                   {k: b.upper for k, b in conf.variables.items()},
                                   valid=lambda aux: aux[1] == 0, batch=sm.batch)
        part_imp, (imp, _), g_imp, (_, statuses) = fd(v)
        # an overflow at any point re-allocates and repeats the whole evaluation; a
        # perturbed design whose rollout went bad otherwise (a blow-up, e.g. a gap between
        # two solids too narrow for the walls) is left out of its component's difference
        # (one-sided from the centre); a bad centre stops the study
        overflow = jnp.any(statuses == Status.NEIGHBOUR_OVERFLOW)
        status = jnp.where(overflow, np.int32(Status.NEIGHBOUR_OVERFLOW), statuses[0])
        (other, (part_mat, part_pen, mat)), g_other = jax.value_and_grad(other_objective, has_aux=True)(v)
        grad = jax.tree.map(jnp.add, g_imp, g_other)
        return (part_imp + other, (imp, status, part_imp, part_mat, part_pen, mat, statuses[1:])), grad

    def make_grad_fn():
        # a fresh closure each time: jax caches traces by function, and the trace holds
        # the neighbour buffers of the loss it was made with (after grow(), a re-jit of
        # the same function would silently reuse the old, too small buffers)
        if sm.gradient == "finite_difference":
            return sim_jit(lambda v, ref: smoothed_value_and_grad(v, ref))
        return sim_jit(jax.value_and_grad(lambda v, ref: objective(v, ref), has_aux=True))

    grad_fn = make_grad_fn()

    def grow():
        """Re-allocate the neighbour buffers 1.5x larger (an overflow is never accepted)."""
        nonlocal f, grad_fn
        if cap[0] > 8.0:
            raise RuntimeError("the neighbour list keeps overflowing after re-allocation")
        cap[0] *= 1.5
        log(f"neighbour list overflowed: re-allocating with capacity factor {cap[0]:.2f}")
        f = make()
        grad_fn = make_grad_fn()

    if impulse0 is None:
        t0 = time.perf_counter()
        while True:
            imp0, st0 = sim_jit(f)(params0)
            if int(st0) == Status.NEIGHBOUR_OVERFLOW:       # an overflow alone (a blow-up sets more bits)
                grow()
                continue
            break
        if int(st0):
            raise RuntimeError(f"the initial design's rollout is not clean: {Status.describe(int(st0))}")
        impulse0 = float(imp0)
        log(f"initial design: shore impulse {impulse0:.5g} N s (rollout {time.perf_counter() - t0:.1f} s incl. compile)")
    ref = jnp.asarray(max(abs(impulse0), 1e-12), jnp.float32 if scene.dtype == "float32" else jnp.float64)
    cols = [TextColumn("iter {task.completed}/{task.total}"), BarColumn(),
            TextColumn("loss {task.fields[loss]:.5g}  |g| {task.fields[gnorm]:.3g}  {task.fields[sec]:.1f} s/iter"),
            TimeRemainingColumn()]
    with Progress(*cols, disable=not progress) as bar:
        task = bar.add_task("design", total=n_iter, completed=start, loss=float("nan"), gnorm=float("nan"), sec=0.0)
        for it in range(start, n_iter):
            t0 = time.perf_counter()
            while True:
                (loss, aux), grad = grad_fn(vars_, ref)
                imp, status, p_imp, p_mat, p_pen, mat, fd_status = aux
                jax.block_until_ready(grad)
                if int(status) == Status.NEIGHBOUR_OVERFLOW:
                    grow()
                    continue
                break
            gnorm = float(optax.tree.norm(grad))
            params = with_variables(params0, name, vars_)
            cons = {k: float(v) for k, v in constraint_values(scene, conf, params).items()}
            rec = {"loss": float(loss), "impulse": float(imp), "status": int(status),
                   "parts": {"impulse": float(p_imp), "material": float(p_mat), "penalty": float(p_pen)},
                   "material": float(mat), "grad_norm": gnorm,
                   "params": {k: np.asarray(v).tolist() for k, v in vars_.items()},
                   "grad": {k: np.asarray(g).tolist() for k, g in grad.items()},
                   "constraints": cons}
            dropped = [int(c) for c in np.asarray(fd_status) if int(c)]
            if dropped:
                rec["fd_dropped"] = len(dropped)
                log(f"iteration {it}: {len(dropped)} of {np.asarray(fd_status).size} finite-difference points "
                    f"went bad ({Status.describe(int(np.bitwise_or.reduce(dropped)))}); their components "
                    f"use one-sided differences")
            if int(status) or not np.isfinite(gnorm):
                rec["wall_time"] = time.perf_counter() - t0
                history.append(rec)
                _save(out, history, conf, vars_, opt_state)
                raise RuntimeError(f"iteration {it}: the rollout went bad ({Status.describe(int(status))}, "
                                   f"|g| = {gnorm:g}); design.nc keeps the iterations up to it")
            # the optimiser's coordinates: u = (v - lower) / range with optimizer.normalise, else v
            g_opt = jax.tree.map(jnp.multiply, grad, scales)
            if slide and cons.get("budget", -np.inf) >= -1e-3 * conf.constraints.budget:
                g_opt = _slide_along(g_opt, jax.tree.map(jnp.multiply, material_grad(vars_), scales))
            u = jax.tree.map(lambda v, lo, r: (v - lo) / r, vars_, lowers, ranges) if conf.optimizer.normalise else vars_
            upd, opt_state = opt.update(g_opt, opt_state, u)
            new = optax.apply_updates(vars_, jax.tree.map(jnp.multiply, upd, scales))
            if conf.constraints.method == "projection":
                new = _vars_of(project(scene, conf, with_variables(params0, name, new)), conf)
            else:   # bounds are always enforced by clipping
                new = {k: jnp.clip(v, jnp.asarray(conf.variables[k].lower, v.dtype),
                                   jnp.asarray(conf.variables[k].upper, v.dtype)) for k, v in new.items()}
            rec["wall_time"] = time.perf_counter() - t0
            history.append(rec)
            vars_ = new
            _save(out, history, conf, vars_, opt_state)
            bar.update(task, completed=it + 1, loss=float(loss), gnorm=gnorm, sec=rec["wall_time"])
            if not progress:
                log(f"iter {it:3d}  loss {float(loss):.5g}  impulse {float(imp):.5g} N s  |g| {gnorm:.3g}  "
                    f"{rec['wall_time']:.1f} s")
    best = min(range(len(history)), key=lambda i: history[i]["loss"])
    best_vars = {k: np.asarray(history[best]["params"][k]) for k in conf.variables}
    _write_best(study, out, best_vars)
    summary = {"iterations": len(history), "initial_impulse": history[0]["impulse"],
               "best_iteration": best, "best_impulse": history[best]["impulse"],
               "ratio": history[best]["impulse"] / history[0]["impulse"], "best_params": {k: v.tolist() for k, v in best_vars.items()}}
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    return summary


def _save(out, history, conf, vars_, opt_state):
    """design.nc and the resume state, each written atomically."""
    _atomic_write(design_dataset(history, conf), out / "design.nc")
    leaves = jax.tree.leaves(opt_state)
    arrays = {f"opt_{i}": np.asarray(a) for i, a in enumerate(leaves)}
    arrays.update({f"var_{k}": np.asarray(v) for k, v in vars_.items()})
    fd, tmp = tempfile.mkstemp(suffix=".npz", dir=out)
    os.close(fd)
    try:
        np.savez(tmp, history=np.asarray(json.dumps(history)), **arrays)
        os.replace(tmp, out / "state.npz")
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


def best_scene_dict(study: Study, best_vars: dict) -> dict:
    """The scene config (raw dict) with the structure set to a design's parameters."""
    raw = copy.deepcopy(study.scene_raw)
    solid = next(s for s in raw["solids"] if s["name"] == study.config.structure)
    shape = solid["shape"]
    for k, v in best_vars.items():
        v = np.asarray(v, float)
        if k == "half_length":
            shape["length"] = float(2 * v)
        elif k == "angle":
            shape["angle"] = float(np.rad2deg(v))
        elif k == "center" and shape["type"] in ("box", "rounded_box"):
            half = 0.5 * (np.asarray(shape["upper"]) - np.asarray(shape["lower"]))
            shape["lower"], shape["upper"] = (v - half).tolist(), (v + half).tolist()
        elif k == "half_size":
            c = 0.5 * (np.asarray(shape["upper"]) + np.asarray(shape["lower"]))
            shape["lower"], shape["upper"] = (c - v).tolist(), (c + v).tolist()
        else:
            shape[k] = v.tolist() if v.ndim else float(v)
    parse_config(raw)            # the best design must be a valid scene
    return raw


def _write_best(study, out, best_vars):
    raw = best_scene_dict(study, best_vars)
    text = ("# best design found by `sphjax optimize " + str(study.path) + "`; run it with\n"
            f"#   sphjax run {out / 'best_design.yaml'}\n" + yaml.safe_dump(raw, sort_keys=False))
    # the coast paths were resolved to absolute paths on loading, so the file runs from anywhere
    (out / "best_design.yaml").write_text(text)


def shore_profile(study: Study, params) -> tuple[np.ndarray, np.ndarray]:
    """(bin centres along the shore's first bin axis, normal impulse per bin) of the
    design objective's rollout at ``params`` (the plain rollout, no ensemble)."""
    c = study.config
    f = loss_fn(study.scene, c.loss.kind, c.loss.part, structure=c.structure)
    st = sim_jit(f.final_state)(params)
    scene = f.scene
    part = c.loss.part or impulse.shore_name(scene)
    k = impulse.part_index(scene, part)
    grid = impulse.layout(scene)[k]
    bins = np.asarray(st.records["normal_impulse"][k])[: grid.n_bins].reshape(grid.shape)
    while bins.ndim > 1:
        bins = bins.sum(axis=-1)
    return grid.centres(0), bins


def comparison_figure(study: Study, summary: dict, path) -> Path:
    """Shore impulse per bin for the initial and the best design (PNG)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    p0 = study.scene.initial_params()
    best = with_variables(p0, study.config.structure,
                          {k: jnp.asarray(v, p0["solids"][study.config.structure][k].dtype)
                           for k, v in summary["best_params"].items()})
    x0, b0 = shore_profile(study, p0)
    x1, b1 = shore_profile(study, best)
    axis = "xyz"[impulse.layout(study.scene)[impulse.part_index(study.scene, study.config.loss.part or
                                                                impulse.shore_name(study.scene))].axes[0]]
    fig, ax = plt.subplots(figsize=(7, 3.5), constrained_layout=True)
    ax.step(x0, b0, where="mid", label=f"initial design (total {b0.sum():.4g} N s)")
    ax.step(x1, b1, where="mid", label=f"best design, iteration {summary['best_iteration']} (total {b1.sum():.4g} N s)")
    ax.set_xlabel(f"{axis} along the shore (m)")
    ax.set_ylabel("normal impulse per bin (N s" + (" per m)" if study.scene.dim == 2 else ")"))
    ax.set_title(f"shore impulse, {study.scene.name}: ratio {b1.sum() / max(b0.sum(), 1e-30):.3f}")
    ax.legend()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
