"""Hard stability cases (issue 5): their scenes and the criteria they are judged by, shared
by the reduced CI tests in tests/stability/ and the full-size runs of run.py here.

Every case is run by :func:`run_checked` through the host driver (:class:`sphjax.driver.Driver`),
keeping the initial and final :class:`~sphjax.state.ParticleState` (so particle masses can
be compared exactly).  :func:`integrity` measures what every case must satisfy: no
non-finite value, no particle outside the domain or inside a solid, mass and particle count
unchanged.  The case functions return raw configs; the criteria are computed from frames.
"""
from __future__ import annotations

import copy
import dataclasses
import math
import time

import jax
import jax.numpy as jnp
import numpy as np

from sphjax.config import parse_config
from sphjax.data import CONFIG_DIR as CONFIGS
from sphjax.driver import Driver
from sphjax.geometry.shapes import shape_sdf
from sphjax.scene import Scene, build_scene, load_scene
from sphjax.simulate import build
from sphjax.state import Status
A = 0.05715          # Martin & Moyce column width a, m
G = 9.81             # |g|, m/s^2


# ------------------------------------------------------------------ driver
@dataclasses.dataclass
class CheckedRun:
    """Frames and end states of one run.

    Attributes:
      scene: the scene run.
      frames: dict of host arrays with a leading time axis, the initial frame first:
        position (T, N, D) m, velocity (T, N, D) m/s, density (T, N) kg/m^3,
        pressure (T, N) Pa, time (T,) s, status (T,) bitmask; particles in original order.
      initial, final: the ParticleState at t = 0 and after the last good frame.
      error: diagnostic text if the status mask went non-zero (frames stop before it).
      wall_time: seconds spent running compiled rollouts; compile_time: seconds compiling.
      reallocations: neighbour-list re-allocations after an overflow.
    """

    scene: Scene
    frames: dict
    initial: object
    final: object
    error: str | None
    wall_time: float
    compile_time: float
    reallocations: int


def _chunk(n_frames: int, calls: int = 4) -> int:
    """Largest divisor of ``n_frames`` not above ceil(n_frames / calls): one compile, few calls."""
    top = max(1, -(-n_frames // calls))
    return max(d for d in range(1, top + 1) if n_frames % d == 0)


def run_checked(scene: Scene, capacity_factor: float | None = 2.0, max_reallocations: int = 5,
                calls: int = 4) -> CheckedRun:
    """Run ``scene`` to its end in ``calls`` equal chunks of frames (one compilation).

    A chunk whose first failure is a neighbour overflow is re-run from the last good state
    with 1.5x the capacity; any other status bit stops the run, keeping the good frames.
    """
    sim = build(scene)
    params, state, nbrs = sim.init(capacity_factor=capacity_factor)
    driver = Driver(sim, params, capacity_factor=capacity_factor, max_reallocations=max_reallocations)
    out = driver.run(state, nbrs, sim.init_records(), scene.n_frames, chunk=_chunk(scene.n_frames, calls))
    keep = ("position", "velocity", "density", "pressure", "time", "status")
    frames = {name: out.frames[name] for name in keep}
    return CheckedRun(scene, frames, state, out.state, out.error, out.stats["wall_time"], out.stats["compile_time"],
                      out.stats["reallocations"])


# ------------------------------------------------------------------ criteria
def solid_distance(scene: Scene, position: np.ndarray, params: dict | None = None) -> np.ndarray:
    """Signed distance (..., ) m from each point (..., D) to the nearest solid (inf: no solid);
    negative inside a solid."""
    params = scene.initial_params() if params is None else params
    flat = jnp.asarray(position.reshape(-1, scene.dim))
    d = np.full(flat.shape[0], np.inf)
    for body in scene.walls:
        if body.kind == "plane":
            continue
        p = params.solids[body.name]
        d = np.minimum(d, np.asarray(jax.vmap(lambda x: shape_sdf(body.kind, x, p))(flat), float))
    return d.reshape(position.shape[:-1])


def integrity(run: CheckedRun) -> dict:
    """What every stability case must satisfy, measured on all frames.

    Returns:
      dict with ``error`` (the driver's diagnostic or None), ``nonfinite`` (count of
      non-finite position / velocity / density values), ``outside`` (particle-frames outside
      the domain on a walled axis), ``min_solid_distance`` (m, over all frames; inf without
      solids), ``mass_equal`` (every particle's mass bit-identical to its initial mass),
      ``count_constant`` (same N in every frame and in the final state as at t = 0),
      ``frames`` (frames kept) and ``end_time`` (s).
    """
    s, f = run.scene, run.frames
    x = f["position"]
    nonfinite = int(sum(np.size(v) - np.count_nonzero(np.isfinite(v))
                        for v in (x, f["velocity"], f["density"])))
    walled = ~np.asarray(s.periodic)
    lo, hi = np.asarray(s.lower), np.asarray(s.upper)
    outside = int(np.sum(np.any(((x < lo) | (x > hi)) & walled, axis=-1)))
    pid0, pid1 = np.asarray(run.initial.particle_id), np.asarray(run.final.particle_id)
    m0 = np.empty(s.n_particles, np.asarray(run.initial.mass).dtype)
    m1 = np.empty_like(m0)
    m0[pid0] = np.asarray(run.initial.mass)
    m1[pid1] = np.asarray(run.final.mass)
    n_ok = (x.shape[1] == s.n_particles and run.final.position.shape[0] == s.n_particles
            and np.array_equal(np.sort(pid1), np.arange(s.n_particles)))
    return {"error": run.error, "nonfinite": nonfinite, "outside": outside,
            "min_solid_distance": float(np.min(solid_distance(s, x))) if x.size else math.inf,
            "mass_equal": bool(np.array_equal(m0, m1)), "count_constant": bool(n_ok),
            "frames": int(x.shape[0]), "end_time": float(f["time"][-1])}


def summary(run: CheckedRun) -> dict:
    """:func:`integrity` plus energies, speeds and timings, as plain numbers and numpy
    arrays (savable with ``np.savez``; ``error`` is "" when the run was clean).

    Adds: ``time``, ``kinetic``, ``potential`` (see :func:`energy`) and ``max_speed`` per
    frame; ``t_expected`` (steps x dt in float64, s); ``n_particles``, ``spacing`` (m),
    ``steps``, ``wall_time`` and ``compile_time`` (s), ``reallocations``.
    """
    s = run.scene
    m = integrity(run)
    m["error"] = m["error"] or ""
    kinetic, potential = energy(s, run.frames)
    m.update(time=run.frames["time"].astype(float), kinetic=kinetic, potential=potential,
             max_speed=max_speed(run.frames), t_expected=s.n_frames * s.steps_per_frame * s.dt,
             n_particles=s.n_particles, spacing=s.spacing, steps=s.n_frames * s.steps_per_frame,
             wall_time=run.wall_time, compile_time=run.compile_time, reallocations=run.reallocations)
    return m


def assert_integrity(m: dict, spacing: float):
    """Assert what every case must satisfy on a :func:`summary` dict: a clean status mask
    over the whole run, no non-finite value, nothing outside the domain or inside a solid,
    masses bit-identical and the particle count constant."""
    assert not str(m["error"]), str(m["error"])
    assert abs(float(m["end_time"]) - float(m["t_expected"])) <= 1e-3 * float(m["t_expected"]), \
        f"run ended at t = {float(m['end_time']):.6g} s, not {float(m['t_expected']):.6g} s"
    assert int(m["nonfinite"]) == 0, f"{int(m['nonfinite'])} non-finite values"
    assert int(m["outside"]) == 0, f"{int(m['outside'])} particle-frames outside the domain"
    assert float(m["min_solid_distance"]) >= 0.0, \
        f"a particle {-float(m['min_solid_distance']) / spacing:.3f} dx inside a solid"
    assert bool(m["mass_equal"]), "particle masses changed"
    assert bool(m["count_constant"]), "particle count changed"


def energy(scene: Scene, frames: dict) -> tuple[np.ndarray, np.ndarray]:
    """Kinetic and potential energy per frame, J (per m in 2D): sum m |v|^2 / 2 and
    sum m |g| (z - z_floor), z along -g from the domain's lower corner.  Returns two (T,) arrays."""
    m = scene.mass
    v = frames["velocity"].astype(float)
    kinetic = 0.5 * m * np.sum(v * v, axis=(1, 2))
    g = scene.gravity
    gn = float(np.linalg.norm(g))
    if gn == 0:
        return kinetic, np.zeros_like(kinetic)
    up = -g / gn
    height = (frames["position"].astype(float) - np.asarray(scene.lower)) @ up
    return kinetic, m * gn * height.sum(axis=1)


def max_speed(frames: dict) -> np.ndarray:
    """Largest particle speed per frame, (T,) m/s."""
    return np.sqrt(np.max(np.sum(frames["velocity"].astype(float) ** 2, axis=-1), axis=1))


# ------------------------------------------------------------------ cases (scenes)
def tau_scale(height: float) -> float:
    """sqrt(H / g), s: tau = t / sqrt(H / g)."""
    return math.sqrt(height / G)


def violent_impact(a_dx: float = 10.0, tau_end: float = 8.0, frames: int = 80, dtype: str = "float32") -> Scene:
    """configs/dam_break_2d.yaml (column a x 2a, tank 5a x 3.5a) at a/dx, run to tau_end."""
    t_end = tau_end * tau_scale(2 * A)
    return load_scene(CONFIGS / "dam_break_2d.yaml",
                      [f"particles.spacing={A / a_dx!r}", f"solver.t_end={t_end!r}", f"dtype={dtype}",
                       f"solver.frame_interval={t_end / frames!r}"])


def still_water(depth_dx: float = 10.0, t_end: float = 20.0, frames: int = 40) -> Scene:
    """configs/hydrostatic_2d.yaml (H = 1 m, tank 2 m wide) at H/dx, run for t_end s."""
    return load_scene(CONFIGS / "hydrostatic_2d.yaml",
                      [f"particles.spacing={1.0 / depth_dx!r}", f"solver.t_end={t_end!r}",
                       f"solver.frame_interval={t_end / frames!r}"])


def _dam_break_raw(a_dx, tau_end, frames, length, height, solids=(), dim=2, width=None, lattice="square"):
    t_end = tau_end * tau_scale(2 * A)
    if dim == 2:
        upper, col, g = [length, height], [A, 2 * A], [0.0, -G]
    else:
        upper, col, g = [length, width, height], [A, width, 2 * A], [0.0, 0.0, -G]
    return {
        "name": "stability", "dim": dim, "dtype": "float32",
        "domain": {"lower": [0.0] * dim, "upper": upper},
        "fluid": [{"region": {"type": "box", "lower": [0.0] * dim, "upper": col}, "lattice": lattice,
                   "initial": {"type": "hydrostatic"}}],
        "solids": [dict(s) for s in solids],
        "particles": {"spacing": A / a_dx, "hdx": 1.3},
        "kernels": {"default": "wendland_c2"},
        "effects": ["gravity", "pressure", "viscosity.artificial", "density_diffusion.molteni", "walls"],
        "gravity": g, "artificial_viscosity": {"alpha": 0.02}, "density_diffusion": {"delta": 0.1},
        "solver": {"t_end": t_end, "frame_interval": t_end / frames, "dt_factor": 0.25},
    }


RUNUP_TOE = 2.5 * A          # x of the slope's toe, m
RUNUP_ANGLE = 30.0           # slope angle, degrees


def dry_runup(a_dx: float = 10.0, tau_end: float = 10.0, frames: int = 100) -> Scene:
    """Dam-break bore (column a x 2a) running over a dry floor and up a dry 30 degree plane
    (a halfspace solid, toe at x = 2.5a) in a tank 15a x 8a.  The plane meets the right
    wall at 7.2a, above the energy bound on the run-up (H + v^2 / 2g ~ 5a), so the film
    tip runs up and back down the open slope without reaching the slope-wall corner."""
    th = math.radians(RUNUP_ANGLE)
    slope = {"name": "slope", "shape": {"type": "halfspace", "point": [RUNUP_TOE, 0.0],
                                        "normal": [-math.sin(th), math.cos(th)]}}
    return build_scene(parse_config(_dam_break_raw(a_dx, tau_end, frames, 15 * A, 8 * A, [slope])))


def slope_distance(position: np.ndarray) -> np.ndarray:
    """Signed distance (m) of points (..., 2) above the run-up slope of :func:`dry_runup`."""
    th = math.radians(RUNUP_ANGLE)
    return (position[..., 0] - RUNUP_TOE) * -math.sin(th) + position[..., 1] * math.cos(th)


BREAKWATER_X = 3.0 * A       # centre line of the thin breakwater, m
BREAKWATER_TOP = 1.0 * A     # its crest height, m


def thin_breakwater(a_dx: float = 10.0, tau_end: float = 8.0, frames: int = 400,
                    thickness_h: float = 0.5) -> Scene:
    """Dam break (column a x 2a) in a tank 6a x 3a onto a vertical plate thickness_h x h thick
    and a high (a box solid standing on the floor at x = 3a), overtopped by the bore."""
    dx = A / a_dx
    half = 0.5 * thickness_h * 1.3 * dx
    plate = {"name": "breakwater", "shape": {"type": "box", "lower": [BREAKWATER_X - half, -2 * dx],
                                             "upper": [BREAKWATER_X + half, BREAKWATER_TOP]}}
    return build_scene(parse_config(_dam_break_raw(a_dx, tau_end, frames, 6 * A, 3 * A, [plate])))


def box_corner_3d(a_dx: float = 6.0, tau_end: float = 6.0, frames: int = 60) -> Scene:
    """3D dam break: column a x a x 2a in the corner of a box 3a x a x 2.5a, so the fluid
    fills two three-plane (octant) corners at t = 0 and hits the two far ones."""
    return build_scene(parse_config(_dam_break_raw(a_dx, tau_end, frames, 3 * A, 2.5 * A, dim=3, width=A)))


JET_SPEED = 20.0             # m/s


# the mound of design 107 of the equal-budget random search (experiments/design/equal_budget):
# its shoreward foot 0.3 dx from the beach toe at x = 1.2 m
POCKET_MOUND = {"center": [1.1123247], "crest_height": 0.08288053, "crest_width": 0.05224274, "slope": 0.41782171}


def narrow_pocket(spacing: float = 0.02, t_end: float = 1.4, mound: dict | None = None, frames: int = 14) -> Scene:
    """configs/breakwater_runup_2d.yaml's run-up flume (solitary wave H = 0.03 m on d = 0.1 m,
    1:4 beach from x = 1.2 m) with a mound whose shoreward foot nearly meets the beach toe:
    a pocket whose particles sit within 0.7 dx of the floor, the mound and the beach, where
    the three solids' ghost regions overlap.  ``mound``: the mound's shape parameters
    (default :data:`POCKET_MOUND`).  The impulse record is left out (not what is tested)."""
    shape = {**POCKET_MOUND, **(mound or {})}
    return load_scene(CONFIGS / "breakwater_runup_2d.yaml",
                      [f"solids.1.shape.{k}={v!r}" for k, v in shape.items()]
                      + [f"particles.spacing={spacing!r}", f"solver.t_end={t_end!r}",
                         f"solver.frame_interval={t_end / frames!r}",
                         "effects=[gravity,pressure,viscosity.artificial,density_diffusion.molteni,walls]"])


JET_SPEED_BOUND = 5.0 * JET_SPEED   # m/s: the jet case's speed criterion (see tests/stability/test_jet.py)


def jet(spacing: float = 0.004, t_end: float = 0.03, dt_fraction: float = 0.9, frames: int = 30,
        beta: float = 8.0) -> Scene:
    """A water block 0.1 x 0.04 m fired at 20 m/s onto the right wall of a 0.3 x 0.2 m tank
    (gravity on), with a fixed dt = dt_fraction x the scene's stability limit ``dt_limit``.

    ``beta`` is Monaghan's quadratic artificial-viscosity coefficient, the same 8 as
    configs/dam_break_2d.yaml: without it (beta = 0) the water hammer of the impact is stored
    elastically and handed on to the corner jets' leading particles, and at dx = 1 mm one of
    them reached 214 m/s (the CFL design limit) at t = 14.8 ms."""
    raw = {
        "name": "jet", "dim": 2, "dtype": "float32",
        "domain": {"lower": [0.0, 0.0], "upper": [0.3, 0.2]},
        "fluid": [{"region": {"type": "box", "lower": [0.05, 0.02], "upper": [0.15, 0.06]},
                   "initial": {"type": "rest", "velocity": [JET_SPEED, 0.0]}}],
        "particles": {"spacing": spacing, "hdx": 1.3},
        "kernels": {"default": "wendland_c2"},
        "effects": ["gravity", "pressure", "viscosity.artificial", "density_diffusion.molteni", "walls"],
        "gravity": [0.0, -G],
        "artificial_viscosity": {"alpha": 0.02, "beta": beta},
        "solver": {"t_end": t_end, "frame_interval": t_end / frames},
    }
    probe = build_scene(parse_config(raw))
    dt = dt_fraction * probe.dt_limit
    steps = max(1, math.ceil(t_end / frames / dt))
    raw = copy.deepcopy(raw)
    raw["solver"].update({"dt": dt, "frame_interval": steps * dt, "t_end": frames * steps * dt})
    return build_scene(parse_config(raw))


def sloshing(spacing: float = 0.006, steps: int = 5000, frames: int = 50, dtype: str = "float32") -> Scene:
    """Water 0.2 x 0.06 m at the left of a closed 0.3 x 0.15 m tank, hydrostatic, set moving
    at 0.3 m/s along +x: it slams into the far wall and sloshes; ``steps`` steps of the
    automatic dt (rounded to whole frames)."""
    raw = {
        "name": "sloshing", "dim": 2, "dtype": dtype,
        "domain": {"lower": [0.0, 0.0], "upper": [0.3, 0.15]},
        "fluid": [{"region": {"type": "box", "lower": [0.0, 0.0], "upper": [0.2, 0.06]},
                   "initial": {"type": "hydrostatic", "velocity": [0.3, 0.0]}}],
        "particles": {"spacing": spacing, "hdx": 1.3},
        "kernels": {"default": "wendland_c2"},
        "effects": ["gravity", "pressure", "viscosity.artificial", "density_diffusion.molteni", "walls"],
        "gravity": [0.0, -G],
        "solver": {"t_end": 1.0, "frame_interval": 0.1},
    }
    probe = build_scene(parse_config(raw))
    per_frame = steps // frames
    raw["solver"] = {"dt": probe.dt, "frame_interval": per_frame * probe.dt, "t_end": frames * per_frame * probe.dt}
    return build_scene(parse_config(raw))


GRADIENT_ALPHA = 0.1    # artificial viscosity of the gradient case (issue 5; see obstacle_dam_break)


def obstacle_dam_break(a_dx: float = 10.0, dtype: str = "float32", alpha: float = GRADIENT_ALPHA) -> Scene:
    """Dam break (column a x 2a, tank 5a x 3.5a) onto a box obstacle 0.5a x 0.5a on the
    floor at x = 2.5a: the scene of the gradient case (params: gravity and the box).

    ``alpha`` is the artificial viscosity, 0.1 rather than the 0.02 of the other cases: with
    0.02 the splashing flow over the box has chaotic tangent dynamics at a/dx = 20, and the
    obstacle gradient grows x13.4 and x22.1 per doubling of the time since contact (x16.4 and
    x97.2 with particle shifting; x2.67 and x8.75 with the quadratic term beta = 8, which
    also makes the gravity gradient grow x13.2); with 0.05, x8.48 and x0.87; with 0.1,
    x2.25-3.93 and x2.82-5.49 at a/dx = 10, 16, 20 and 24 (2026-12-19, README, Hard cases)."""
    box = {"name": "obstacle", "shape": {"type": "box", "lower": [2.5 * A, -0.5 * A], "upper": [3.0 * A, 0.5 * A]}}
    raw = _dam_break_raw(a_dx, 1.0, 1, 5 * A, 3.5 * A, [box])
    raw["dtype"] = dtype
    raw["artificial_viscosity"]["alpha"] = alpha
    return build_scene(parse_config(raw))


def _leaf_norms(jac, n_frames):
    """{leaf path: (n_frames,) norms of that leaf's per-frame gradient} of a jacrev result."""
    return {jax.tree_util.keystr(path): np.linalg.norm(np.asarray(leaf, float).reshape(n_frames, -1), axis=1)
            for path, leaf in jax.tree_util.tree_leaves_with_path(jac)}


def gradient_growth(scene: Scene, steps_per_frame: int = 250, n_frames: int = 8):
    """Reverse-mode gradients of the x-centroid after k x steps_per_frame steps, k = 1..n_frames.

    One reverse pass per frame (``jax.jacrev`` of the per-frame centroids, one compile)
    through the checkpointed rollout.

    Returns:
      (steps (K,), {leaf path: (K,) gradient norms}, centroid (K,) m, seconds).
    """
    scene = dataclasses.replace(scene, steps_per_frame=steps_per_frame)
    sim = build(scene)
    capacity = 2.0
    t0 = time.perf_counter()
    while True:      # an overflow re-allocates 1.5x larger and repeats (never a dropped neighbour)
        params, state, nbrs = sim.init(capacity_factor=capacity)

        def centroids(p):
            _, nb, _, frames = sim.rollout_fn(p, state, nbrs, {}, n_frames)
            cx = jnp.mean(frames["position"][:, :, 0], axis=1)
            return cx, (cx, frames["status"], nb.overflow)

        jac, (cx, status, overflow) = sim.jit(jax.jacrev(centroids, has_aux=True))(params)
        jax.block_until_ready(jac)
        if bool(overflow) and capacity < 8.0:
            capacity *= 1.5
            continue
        break
    seconds = time.perf_counter() - t0
    assert not bool(overflow) and np.all(np.asarray(status) == 0), Status.describe(int(np.asarray(status)[-1]))
    norms = _leaf_norms(jac, n_frames)
    return steps_per_frame * np.arange(1, n_frames + 1), norms, np.asarray(cx), seconds


def contact_step(scene: Scene, body: str, max_steps: int, every: int = 10, capacity: float = 3.0) -> int:
    """The last step, a multiple of ``every``, before any fluid particle comes within the
    kernel support of wall body ``body`` (a forward run of up to ``max_steps`` steps).

    Until then no wall term of that body acts on the fluid (the ghost sums vanish beyond the
    support, and so do their derivatives), so every derivative with respect to the body's
    parameters is exactly zero at that step.  Raises ValueError if the fluid never comes near."""
    names = [b.name for b in scene.walls]
    if body not in names:
        raise ValueError(f"contact_step: no wall body {body!r} in the scene (bodies: {names})")
    k_body = names.index(body)
    sim = build(dataclasses.replace(scene, steps_per_frame=every))
    params, state, nbrs = sim.init(capacity_factor=capacity)
    n_frames = max_steps // every

    def closest(p, s, n):
        _, nb, _, frames = sim.rollout_fn(p, s, n, {}, n_frames)
        d = jax.vmap(lambda x: jnp.min(sim.walls_fn(p, x)[0][:, k_body]))(frames["position"])
        return d, nb.overflow, frames["status"]

    d, overflow, status = sim.jit(closest)(params, state, nbrs)
    assert not bool(overflow) and np.all(np.asarray(status) == 0), Status.describe(int(np.asarray(status)[-1]))
    near = np.nonzero(np.asarray(d) < scene.cutoff)[0]
    if near.size == 0:
        raise ValueError(f"contact_step: the fluid never comes within {scene.cutoff:g} m of {body!r} "
                         f"in {max_steps} steps")
    return every * int(near[0])          # frame k ends at step every * (k + 1); the one before is clean


def contact_gradient_growth(scene: Scene, body: str, total_steps: int = 2000, n_frames: int = 8,
                            capacity: float = 3.0, steps_after: int | None = None):
    """Reverse-mode gradients of the fluid's x-centroid with respect to every param, as a
    function of the time since the fluid reached wall body ``body``.

    The rollout runs forward (no gradient: every derivative with respect to ``body`` is zero
    until then) to :func:`contact_step` n_c, and from there ``total_steps - n_c`` steps
    differentiably in ``n_frames`` equal frames (``jax.jacrev`` of the per-frame centroids
    through the checkpointed ``rollout_fn``); with ``steps_after``, ``steps_after`` steps
    from n_c instead (the contact is searched for within ``total_steps``).  A parameter that starts acting at n_c is judged
    by growth in the elapsed steps n - n_c, as gravity, acting from step 0, is judged in n.

    Returns:
      (n_c, elapsed steps (K,), {leaf path: (K,) gradient norms}, seconds).
    """
    t0 = time.perf_counter()
    n_c = contact_step(scene, body, total_steps, capacity=capacity)
    per_frame = ((total_steps - n_c) if steps_after is None else steps_after) // n_frames
    if per_frame < 1:
        raise ValueError(f"contact_gradient_growth: contact at step {n_c} leaves no room for {n_frames} frames "
                         f"before step {total_steps}")
    params = scene.initial_params()
    if n_c > 0:
        pre = build(dataclasses.replace(scene, steps_per_frame=n_c))
        _, state, nbrs = pre.init(capacity_factor=capacity)
        state, nbrs, _, _ = pre.jit(lambda p, s, n: pre.rollout_fn(p, s, n, {}, 1))(params, state, nbrs)
        if bool(nbrs.overflow):
            raise RuntimeError("contact_gradient_growth: neighbour overflow before contact; raise capacity")
    sim = build(dataclasses.replace(scene, steps_per_frame=per_frame))
    if n_c == 0:
        _, state, nbrs = sim.init(capacity_factor=capacity)

    def centroids(p):
        _, nb, _, frames = sim.rollout_fn(p, state, nbrs, {}, n_frames)
        cx = jnp.mean(frames["position"][:, :, 0], axis=1)
        return cx, (frames["status"], nb.overflow)

    jac, (status, overflow) = sim.jit(jax.jacrev(centroids, has_aux=True))(params)
    jax.block_until_ready(jac)
    assert not bool(overflow) and np.all(np.asarray(status) == 0), Status.describe(int(np.asarray(status)[-1]))
    norms = _leaf_norms(jac, n_frames)
    return n_c, per_frame * np.arange(1, n_frames + 1), norms, time.perf_counter() - t0


# ------------------------------------------------------------------ case measurements
def surface_span(position: np.ndarray, spacing: float, lower_x: float, upper_x: float) -> np.ndarray:
    """How far the free surface is from flat, per frame, (T,) m.

    The surface height at x is the highest particle within a horizontal distance dx of x
    (always one of the top layer on a lattice that has drifted by less than dx/2); it is
    sampled every dx across the tank and its range (max - min) is returned.
    """
    xs = np.arange(lower_x + 0.5 * spacing, upper_x, spacing)
    out = []
    for x in position:
        near = np.abs(x[None, :, 0] - xs[:, None]) <= spacing          # (S, N)
        tops = np.where(near, x[None, :, 1], -np.inf).max(axis=1)
        tops = tops[np.isfinite(tops)]
        out.append(tops.max() - tops.min())
    return np.asarray(out)


def measure(case: str, run: CheckedRun) -> dict:
    """:func:`summary` of a run plus the case's own measures (see the case's test)."""
    m = summary(run)
    s, x, v = run.scene, run.frames["position"], run.frames["velocity"]
    if case == "still_water":
        m["surface_span"] = surface_span(x, s.spacing, s.lower[0], s.upper[0])
    elif case == "dry_runup":
        on_slope = x[..., 0] > RUNUP_TOE
        m["slope_distance_min"] = float(slope_distance(x).min())
        m["runup"] = float(np.where(on_slope, x[..., 1], -np.inf).max())
        # the incoming bore: the largest speed in the frames before any particle passes the toe
        before = ~np.any(on_slope, axis=1)
        m["bore_speed"] = float(np.linalg.norm(v[before], axis=-1).max())
        m["toe_time"] = float(run.frames["time"][np.argmin(before)]) if not before.all() else np.inf
    elif case == "thin_breakwater":
        far = x[..., 0] > BREAKWATER_X
        cross = far[1:] != far[:-1]
        crest = np.maximum(x[1:, :, 1], x[:-1, :, 1])
        m["crossings"] = int(cross.sum())
        m["lowest_crossing"] = float(crest[cross].min()) if cross.any() else np.inf
        m["far_side_end"] = int(far[-1].sum())
        m["thickness"] = float(2 * s.initial_params().solids["breakwater"]["half_size"][0])
        m["h"] = s.smoothing_length
    elif case == "box_corner_3d":
        m["min_wall_distance"] = float(np.min(np.minimum(x - np.asarray(s.lower), np.asarray(s.upper) - x)))
    elif case == "jet":
        m["dt"], m["dt_limit"] = s.dt, s.dt_limit
    elif case == "sloshing":
        m["position_dtype"] = str(x.dtype)
    if case in ("violent_impact", "dry_runup", "thin_breakwater", "box_corner_3d"):
        m["tau"] = m["time"] / tau_scale(2 * A)
    return m
