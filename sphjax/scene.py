"""Scene: the static description of a run (resolution, effects, kernels, dt), built once
from a validated config, plus its initial particles and differentiable params.
"""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from sphjax import config as cfg
from sphjax.config import ConfigError, SceneConfig
from sphjax.eos import EquationOfState
from sphjax.fluid import fill_region
from sphjax.geometry.sdf import shape_sdf
from sphjax.impulse import OTHER
from sphjax.kernels import Kernel, get_kernel
from sphjax.waves import (goring_paddle, read_paddle_series, solitary_celerity, solitary_surface,
                          solitary_velocity)

CFL_MAX = 0.4          # largest admissible C in dt = C h / (c0 + v_max)
VISCOUS_MAX = 0.125    # dt <= 0.125 h^2 / nu (Morris et al. 1997)
FORCE_MAX = 0.25       # dt <= 0.25 sqrt(h / |a|) (Monaghan 1992)


@dataclasses.dataclass(frozen=True)
class WallBody:
    """One solid surface seen by the wall effect.

    ``kind == "plane"``: a face of the domain box, ``axis`` and ``side`` (-1 lower,
    +1 upper), fixed in space.  ``kind == "piston"``: the moving plane x[axis] = X(t)
    of the ``wavemaker.piston`` effect (fluid on the side of larger x), whose position and
    velocity are ``params["wavemaker"]`` at the time of evaluation (``value`` is its rest
    position).  Otherwise ``kind`` names an SDF primitive whose parameters are
    ``params["solids"][name]``.
    """

    name: str
    kind: str
    axis: int = -1
    side: int = 0
    value: float = 0.0


@dataclasses.dataclass(frozen=True, eq=False)
class PaddleMotion:
    """Trajectory of a piston wavemaker: paddle positions ``position`` (M,) in m (absolute
    x) at times ``time`` (M,) in s, linear in between (see :func:`sphjax.waves.paddle_state`)."""

    time: np.ndarray
    position: np.ndarray

    def at(self, t):
        """Paddle (position m, velocity m/s) at time t (s), numpy or jax scalars."""
        from sphjax.waves import paddle_state
        return paddle_state(self.time, self.position, t)


@dataclasses.dataclass(frozen=True)
class Scene:
    """Static settings of a run.  Arrays that change or are differentiated live elsewhere.

    Attributes:
      config: the resolved, validated config (travels with every output).
      dim: 2 or 3.  dtype: numpy dtype name.
      spacing: dx, m.  smoothing_length: h, m.  volume: lattice volume per particle.
      kernels: quantity -> Kernel for ``density``, ``pressure`` and ``viscosity``.
      cutoff: neighbour radius R, m (largest support of the kernels in use).
      eos: equation of state.  max_speed: design maximum speed, m/s.
      effects: ordered effect names (trace-time composition).
      density_method: ``continuity`` or ``summation``.
      walls: wall bodies (domain faces, then solids).
      dt: time step, s.  steps_per_frame, n_frames: rollout shape.
      lower, upper: domain corners.  periodic: per-axis.
      wavemaker: the piston's :class:`PaddleMotion` (``wavemaker.piston`` scenes), else None.
    """

    config: SceneConfig
    dim: int
    dtype: str
    spacing: float
    smoothing_length: float
    volume: float
    kernels: dict
    cutoff: float
    eos: EquationOfState
    max_speed: float
    effects: tuple
    density_method: str
    walls: tuple
    dt: float
    dt_limit: float
    steps_per_frame: int
    n_frames: int
    lower: tuple
    upper: tuple
    periodic: tuple
    initial_position: np.ndarray = dataclasses.field(repr=False, compare=False, hash=False)
    initial_velocity: np.ndarray = dataclasses.field(repr=False, compare=False, hash=False)
    initial_density: np.ndarray = dataclasses.field(repr=False, compare=False, hash=False)
    mass: float = 0.0
    grids: dict = dataclasses.field(default_factory=dict, repr=False, compare=False, hash=False)
    notes: tuple = ()
    wavemaker: PaddleMotion | None = dataclasses.field(default=None, repr=False, compare=False, hash=False)

    def __hash__(self):
        return id(self)

    @property
    def name(self) -> str:
        return self.config.name

    @property
    def n_particles(self) -> int:
        return int(self.initial_position.shape[0])

    @property
    def sound_speed(self) -> float:
        return self.eos.sound_speed

    @property
    def gravity(self) -> np.ndarray:
        g = self.config.gravity
        return np.zeros(self.dim) if (g is None or "gravity" not in self.effects) else np.asarray(g, float)

    def has(self, effect: str) -> bool:
        return effect in self.effects

    def initial_params(self) -> dict:
        """Differentiable parameters: gravity vector and solid shape parameters."""
        dt = jnp.dtype(self.dtype)
        solids = {}
        for s in self.config.solids:
            _, p = s.shape.sdf_params()
            solids[s.name] = {k: jnp.asarray(v, dt) for k, v in p.items()}
        for name, grid in self.grids.items():
            solids[name] = grid.params(dt)
        return {"gravity": jnp.asarray(self.gravity, dt), "solids": solids}

    def with_config(self, **changes) -> "Scene":
        """Rebuild the scene from a modified config (``section=dict`` replaces)."""
        raw = self.config.model_dump()
        raw.update(changes)
        return build_scene(cfg.parse_config(raw))


def load_scene(path: str | Path, overrides: list[str] | None = None) -> Scene:
    """Load a YAML scene file (with ``key.path=value`` overrides) and build it."""
    return build_scene(cfg.load_config(path, overrides))


def _solid_sdf_np(conf: SceneConfig, grids: dict):
    """Vectorised numpy SDF of the union of solids, (M, D) -> (M,), for the fill."""
    shapes = [s.shape.sdf_params() for s in conf.solids] + [("grid", {"origin": g.origin, "spacing": g.spacing, "values": g.values}) for g in grids.values()]
    if not shapes:
        return None

    def f(points):
        vals = []
        for kind, p in shapes:
            pj = {k: jnp.asarray(v, jnp.float64 if jax.config.jax_enable_x64 else jnp.float32) for k, v in p.items()}
            vals.append(np.asarray(jax.vmap(lambda x: shape_sdf(kind, x, pj))(jnp.asarray(points))))
        return np.min(np.stack(vals), axis=0)
    return f


def _dithered_surface(surface, level: float, x_lower: float, x_upper: float, z_lower: float, spacing: float):
    """Fill height per lattice column that carries a wave's volume to within one particle.

    A square lattice holds whole particles, so cutting it at ``surface(x)`` rounds the
    elevation eta = surface - level to whole layers in each column: a wave lower than a
    layer (H/dx = 1.6 at d/dx = 16 and H/d = 0.1) would start as a flat-topped hump of one
    layer.  Here the still water keeps its whole layers (flat at rest) and the extra layers
    eta/dx are distributed over the columns by error diffusion along x, so that the number
    of particles up to any column matches the integral of eta to within one particle; the
    columns' one-layer steps are noise at the particle scale, the wave's shape is exact on
    average.

    Args:
      surface: vectorised z(x) of the water surface, m.  level: still-water level, m.
      x_lower, x_upper: extent of the lattice along x, m.  z_lower: its bottom, m.
      spacing: lattice spacing dx, m.

    Returns:
      a vectorised function x -> fill height (m): lattice points below it are water.
    """
    dx = spacing
    xc = np.arange(x_lower + 0.5 * dx, x_upper - 0.25 * dx, dx)
    base = z_lower + np.ceil((level - z_lower) / dx - 0.5) * dx      # top of the still-water layers
    extra = np.diff(np.round(np.concatenate([[0.0], np.cumsum((surface(xc) - level) / dx)])))
    tops = base + extra * dx

    def fill_top(x):
        i = np.clip(np.floor((np.asarray(x) - x_lower) / dx).astype(int), 0, xc.size - 1)
        return tops[i]
    return fill_top


def _region_bounds(region, lower, upper):
    if region.type in ("box", "rounded_box"):
        return np.asarray(region.lower, float), np.asarray(region.upper, float)
    return np.asarray(lower, float), np.asarray(upper, float)


def _check_impulse_parts(conf, names: list[str]) -> None:
    """The walls that ``impulse.shore`` and ``impulse.parts`` name must exist."""
    known = ", ".join(names)
    if OTHER in names:
        raise ConfigError(f"impulse: a wall named {OTHER!r} clashes with the record's part of that name "
                          "(the walls not recorded on their own); rename the solid")
    if conf.shore is not None and conf.shore not in names:
        raise ConfigError(f"impulse.shore: no wall named {conf.shore!r}; the walls are {known}")
    if isinstance(conf.parts, list):
        for k, name in enumerate(conf.parts):
            if name not in names:
                raise ConfigError(f"impulse.parts.{k}: no wall named {name!r}; the walls are {known}")


def build_scene(conf: SceneConfig) -> Scene:
    """Turn a validated config into a Scene: fill the fluid, derive h, c0, mass and dt.

    Raises:
      ConfigError: fluid outside the domain or inside a solid, no particles, no
        speed scale for c0, or a config dt above the stability limit.
    """
    dim = conf.dim
    dx = conf.particles.spacing
    h = conf.particles.hdx * dx
    kernels = {q: get_kernel(conf.kernels.for_quantity(q)) for q in ("density", "pressure", "viscosity")}
    used = ["pressure"]
    if conf.density.method == "summation":
        used.append("density")
    if "viscosity.laminar" in conf.effects:
        used.append("viscosity")
    cutoff = max(kernels[q].support(h) for q in used)
    periodic = conf.periodic
    notes = []
    grids = {}
    if conf.coast is not None:
        from sphjax.geometry.coast import build_coast
        if conf.coast.name in {s.name for s in conf.solids}:
            raise ConfigError(f"coast.name: {conf.coast.name!r} is also the name of a solid")
        levels = [b.region.level for b in conf.fluid if b.region.type == "water"]
        wave = max([b.initial.height or 0.0 for b in conf.fluid], default=0.0)
        dom = None if conf.domain is None else (conf.domain.lower, conf.domain.upper)
        grid, lower, upper = build_coast(conf.coast, dim, dx, padding=2.0 * cutoff, domain=dom,
                                         water_level=levels[0] if levels else None,
                                         headroom=max(20 * dx, 3 * wave))
        grids[conf.coast.name] = grid
        if dom is None:
            notes.append(f"domain derived from the coast: lower {np.round(lower, 6).tolist()} m, "
                         f"upper {np.round(upper, 6).tolist()} m")
    else:
        lower = np.asarray(conf.domain.lower, float)
        upper = np.asarray(conf.domain.upper, float)
    solid_sdf = _solid_sdf_np(conf, grids)
    g_vec = np.asarray(conf.gravity, float) if (conf.gravity is not None and "gravity" in conf.effects) else None
    paddle = _paddle_motion(conf, lower, upper, g_vec) if "wavemaker.piston" in conf.effects else None

    positions, velocities, pressures_hydro, volumes = [], [], [], []
    g = np.asarray(conf.gravity, float) if (conf.gravity is not None and "gravity" in conf.effects) else np.zeros(dim)
    gnorm = float(np.linalg.norm(g))
    flow_speeds = []
    for bi, block in enumerate(conf.fluid):
        init = block.initial
        surface = None                       # water regions: free-surface height z(x), m
        if block.region.type == "water":
            v = dim - 1
            if gnorm == 0 or not np.allclose(g[:v], 0.0) or g[v] >= 0:
                raise ConfigError(f"fluid.{bi}.region: a water region needs gravity along -{'yz'[dim - 2]}")
            level = block.region.level
            if not lower[v] < level <= upper[v]:
                raise ConfigError(f"fluid.{bi}.region.level = {level:g} m lies outside the domain's vertical "
                                  f"extent [{lower[v]:g}, {upper[v]:g}] m")
            if init.type == "solitary_wave":
                depth = init.depth or level - lower[v]
                surface = lambda x, depth=depth: level + solitary_surface(x, init.height, depth, init.crest)
                top = level + init.height
            else:
                surface = lambda x: np.full_like(x, level)
                top = level
            if top > upper[v]:
                raise ConfigError(f"fluid.{bi}: the water surface reaches {top:g} m, above the domain top "
                                  f"{upper[v]:g} m")
            lo, hi = lower.copy(), upper.copy()
            hi[v] = top
            fill_top = surface
            if init.type == "solitary_wave" and block.lattice in ("square", "cubic"):
                fill_top = _dithered_surface(surface, level, lower[0], upper[0], lower[v], dx)
                hi[v] = min(top + dx, upper[v])
            inside = lambda pts, fill_top=fill_top, v=v: pts[:, v] - fill_top(pts[:, 0])
        else:
            lo, hi = _region_bounds(block.region, lower, upper)
            kind, p = block.region.sdf_params()
            pj = {k: jnp.asarray(v) for k, v in p.items()}
            inside = lambda pts, kind=kind, pj=pj: np.asarray(jax.vmap(lambda x: shape_sdf(kind, x, pj))(jnp.asarray(pts)))
        tol = 1e-9 * max(1.0, float(np.max(np.abs(upper - lower))))
        if np.any(lo < lower - tol) or np.any(hi > upper + tol):
            raise ConfigError(f"fluid.{bi}.region: the fluid region [{lo.tolist()}, {hi.tolist()}] lies (partly) "
                              f"outside the domain [{lower.tolist()}, {upper.tolist()}]")
        keep = None
        if solid_sdf is not None:
            keep = lambda pts: solid_sdf(pts) > 0.5 * dx
        if paddle is not None:            # no water behind the paddle's start position
            x_start = float(paddle.position[0])
            solid_keep = keep
            keep = lambda pts, k=solid_keep: (pts[:, 0] > x_start + 0.25 * dx) & (True if k is None else k(pts))
        lattice = {"square": "square", "cubic": "square"}.get(block.lattice, block.lattice)
        pts, vol = fill_region(lattice, lo, hi, dx, inside, keep)
        if pts.shape[0] == 0:
            what = "inside a solid" if solid_sdf is not None else "too small for the spacing"
            raise ConfigError(f"fluid.{bi}.region: no particles were placed (the region is {what})")
        if solid_sdf is not None and surface is None:
            raw, _ = fill_region(lattice, lo, hi, dx, inside)
            if pts.shape[0] < 0.5 * raw.shape[0]:
                raise ConfigError(f"fluid.{bi}.region: more than half of the fluid region lies inside a solid")
        vel = np.zeros_like(pts) + (np.asarray(init.velocity, float) if init.velocity is not None else 0.0)
        p_h = np.zeros(pts.shape[0])
        if surface is not None:
            v = dim - 1
            eta_top = surface(pts[:, 0])
            p_h = conf.material.rest_density * gnorm * (eta_top - pts[:, v])
            flow_speeds.append(math.sqrt(2.0 * gnorm * (np.max(eta_top) - lower[v])))
            if init.type == "solitary_wave":
                depth = init.depth or block.region.level - lower[v]
                vel[:, 0] += init.direction * solitary_velocity(pts[:, 0], init.height, depth, init.crest, gnorm)
                flow_speeds.append(solitary_celerity(init.height, depth, gnorm))
        elif init.type == "hydrostatic" and gnorm > 0:
            ghat = g / gnorm
            top = np.max(-(pts @ ghat)) + 0.5 * dx
            p_h = conf.material.rest_density * gnorm * (top + pts @ ghat)
            flow_speeds.append(math.sqrt(2.0 * gnorm * (np.ptp(pts @ ghat) + dx)))
        elif init.type == "taylor_green":
            if dim != 2:
                raise ConfigError(f"fluid.{bi}.initial.type: taylor_green is a 2D initial condition")
            U, L = init.speed, init.length
            kx = 2.0 * np.pi / L
            x, y = pts[:, 0], pts[:, 1]
            vel = np.stack([-U * np.cos(kx * x) * np.sin(kx * y), U * np.sin(kx * x) * np.cos(kx * y)], -1)
            p_h = -0.25 * conf.material.rest_density * U**2 * (np.cos(2 * kx * x) + np.cos(2 * kx * y))
            flow_speeds.append(U)
        elif gnorm > 0:
            flow_speeds.append(math.sqrt(2.0 * gnorm * (np.ptp(pts @ (g / gnorm)) + dx)))
        if init.velocity is not None:
            flow_speeds.append(float(np.linalg.norm(init.velocity)))
        positions.append(pts); velocities.append(vel); pressures_hydro.append(p_h); volumes.append(vol)

    if len(set(round(v, 15) for v in volumes)) > 1:
        raise ConfigError("fluid: all blocks must use lattices with the same volume per particle")
    pos = np.concatenate(positions)
    vel = np.concatenate(velocities)
    p0 = np.concatenate(pressures_hydro)
    outside = np.any((pos < lower) | (pos > upper), axis=1)
    if np.any(outside):
        raise ConfigError(f"fluid: {int(outside.sum())} particles lie outside the domain")

    e = conf.eos
    max_speed = e.max_speed or (max(flow_speeds) if flow_speeds and max(flow_speeds) > 0 else None)
    if e.sound_speed is None and max_speed is None:
        raise ConfigError("eos.max_speed: cannot derive the sound speed (no gravity and no initial flow); "
                          "give eos.max_speed or eos.sound_speed")
    max_speed = max_speed or e.sound_speed / e.speed_factor
    c0 = e.sound_speed if e.sound_speed is not None else e.speed_factor * max_speed
    eos = EquationOfState(e.type, conf.material.rest_density, float(c0), e.gamma, e.background_pressure,
                          e.allow_tension)
    rho = np.asarray(eos.density(p0 + e.background_pressure), float)

    # time step: CFL, viscous and body-force limits
    nu = conf.material.viscosity if "viscosity.laminar" in conf.effects else 0.0
    limits = {"CFL": CFL_MAX * h / (c0 + max_speed)}
    auto = {"CFL": conf.solver.dt_factor * h / (c0 + max_speed)}
    if nu > 0:
        limits["viscous"] = VISCOUS_MAX * h * h / nu
        auto["viscous"] = limits["viscous"] * conf.solver.dt_factor / CFL_MAX
    if gnorm > 0:
        limits["force"] = FORCE_MAX * math.sqrt(h / gnorm)
        auto["force"] = limits["force"] * conf.solver.dt_factor / CFL_MAX
    dt_limit = min(limits.values())
    if conf.solver.dt is not None:
        if conf.solver.dt > dt_limit * (1 + 1e-12):
            which = min(limits, key=limits.get)
            raise ConfigError(f"solver.dt = {conf.solver.dt:g} s exceeds the {which} stability limit "
                              f"{dt_limit:.4g} s (h = {h:g} m, c0 = {c0:g} m/s, v_max = {max_speed:g} m/s)")
        dt = conf.solver.dt
    else:
        dt = min(auto.values())
    steps = max(1, int(math.ceil(conf.solver.frame_interval / dt - 1e-9)))
    dt = conf.solver.frame_interval / steps
    n_frames = max(1, int(round(conf.solver.t_end / conf.solver.frame_interval)))

    walls = []
    if "walls" in conf.effects:
        for ax in range(dim):
            if not periodic[ax]:
                if ax == 0 and paddle is not None:      # the piston replaces the lower x face
                    walls.append(WallBody("wavemaker", "piston", 0, -1, float(paddle.position[0])))
                else:
                    walls.append(WallBody(f"domain.lower.{ax}", "plane", ax, -1, float(lower[ax])))
                walls.append(WallBody(f"domain.upper.{ax}", "plane", ax, +1, float(upper[ax])))
        for s in conf.solids:
            walls.append(WallBody(s.name, s.shape.sdf_params()[0]))
        for name in grids:
            walls.append(WallBody(name, "grid"))
    elif not all(periodic):
        # without walls nothing keeps particles in; accept only for fully periodic domains
        pass
    if "impulse" in conf.effects:
        _check_impulse_parts(conf.impulse, [w.name for w in walls])

    vol = volumes[0]
    return Scene(config=conf, dim=dim, dtype=conf.dtype, spacing=dx, smoothing_length=h, volume=vol,
                 kernels=kernels, cutoff=float(cutoff), eos=eos, max_speed=float(max_speed),
                 effects=tuple(conf.effects), density_method=conf.density.method, walls=tuple(walls),
                 dt=float(dt), dt_limit=float(dt_limit), steps_per_frame=steps, n_frames=n_frames,
                 lower=tuple(lower.tolist()), upper=tuple(upper.tolist()), periodic=tuple(periodic),
                 initial_position=pos, initial_velocity=vel, initial_density=rho,
                 mass=float(conf.material.rest_density * vol), grids=grids, notes=tuple(notes), wavemaker=paddle)


def _paddle_motion(conf: SceneConfig, lower, upper, gravity) -> PaddleMotion:
    """The piston's trajectory from the ``wavemaker`` section (absolute x, m).

    Raises:
      ConfigError: an unreadable series, no depth for a Goring paddle, or a paddle that
        leaves the domain (behind its lower x bound or within 10 % of its length from the
        upper one).
    """
    w = conf.wavemaker
    rest = float(lower[0]) if w.position is None else float(w.position)
    if w.type == "series":
        try:
            t, x = read_paddle_series(w.file)
        except OSError as e:
            raise ConfigError(f"wavemaker.file: cannot read {w.file!r}: {e.strerror or e}") from None
        except ValueError as e:
            raise ConfigError(f"wavemaker.file: {e}") from None
    else:
        depth = w.depth
        if depth is None:
            levels = [b.region.level for b in conf.fluid if b.region.type == "water"]
            if not levels:
                raise ConfigError("wavemaker.depth: give the still-water depth (there is no water region to take it from)")
            depth = levels[0] - float(lower[conf.dim - 1])
        g = 9.81 if gravity is None else float(np.linalg.norm(gravity))
        t, x = goring_paddle(w.height, depth, conf.solver.t_end, w.x0, g)
    x = rest + x
    if x.min() < lower[0] - 1e-12:
        raise ConfigError(f"wavemaker: the paddle reaches x = {x.min():g} m, behind the domain's lower bound "
                          f"{lower[0]:g} m")
    if x.max() > upper[0] - 0.1 * (upper[0] - lower[0]):
        raise ConfigError(f"wavemaker: the paddle reaches x = {x.max():g} m, too close to the domain's upper "
                          f"bound {upper[0]:g} m")
    return PaddleMotion(time=np.asarray(t, float), position=np.asarray(x, float))
