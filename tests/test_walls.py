"""Walls (sphjax.effects.walls): the virtual mirror lattice completes the kernel sums of a
fluid lattice at rest, box corners included, the wall terms are differentiable in the
parameters of a solid's SDF, and the two per-body layouts are the same maths."""
from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import sphjax


def _scene(raw):
    return sphjax.build_scene(sphjax.parse_config(raw))


@pytest.mark.parametrize("kernel,hdx", [("wendland_c2", 1.3), ("quintic_spline", 1.0)])
def test_lattice_filling_a_box_at_uniform_pressure_feels_no_force(kernel, hdx):
    """A square lattice filling the whole walled box at a uniform pressure P: every
    particle, next to walls and in corners too, is in equilibrium."""
    pressure, rho0, dx = 100.0, 1000.0, 0.01
    raw = {"name": "full_box", "dim": 2, "dtype": "float64", "domain": {"lower": [0, 0], "upper": [0.16, 0.12]},
           "fluid": [{"region": {"type": "box", "lower": [0.0, 0.0], "upper": [0.16, 0.12]}, "initial": {"type": "rest"}}],
           "particles": {"spacing": dx, "hdx": hdx}, "kernels": {"default": kernel},
           "eos": {"max_speed": 1.0, "background_pressure": pressure},
           "effects": ["pressure", "viscosity.artificial", "density_diffusion.molteni", "walls"],
           "solver": {"t_end": 0.01, "frame_interval": 0.01}}
    scene = _scene(raw)
    _, state, _ = sphjax.build(scene).init()
    # one wall alone would push the first layer with ~ P / (rho dx)
    assert np.abs(np.asarray(state.acceleration)).max() < 1e-3 * pressure / (rho0 * dx)
    assert np.abs(np.asarray(state.density_rate)).max() < 1e-9


def test_wall_terms_are_differentiable_in_the_solid_parameters():
    """d(sum of accelerations and density rates)/d(sphere centre, radius) by reverse mode
    matches central differences for fluid approaching a submerged sphere."""
    raw = {"name": "sphere", "dim": 2, "dtype": "float64", "domain": {"lower": [0, 0], "upper": [0.6, 0.3]},
           "fluid": [{"region": {"type": "box", "lower": [0.0, 0.0], "upper": [0.25, 0.2]}}],
           "solids": [{"name": "rock", "shape": {"type": "sphere", "center": [0.42, 0.1], "radius": 0.03}}],
           "particles": {"spacing": 0.01}, "gravity": [0, -9.81],
           "effects": ["gravity", "pressure", "viscosity.artificial", "density_diffusion.molteni", "walls"],
           "solver": {"t_end": 0.01, "frame_interval": 0.01}}
    scene = _scene(raw)
    sim = sphjax.build(scene)
    params, state, _ = sim.init()
    x = state.position + jnp.asarray([0.13, 0.0])          # the fluid's front within reach of the sphere
    v = state.velocity + jnp.asarray([0.5, 0.0])
    nbrs = sim.neighbours.allocate(x, 1.5, volume=scene.volume)

    def loss(p):
        acc, drho, _, _ = sim.rates_fn(p, x, v, state.density, state.mass, nbrs)
        return jnp.sum(acc[:, 0]) + jnp.sum(drho)

    loss_jit = jax.jit(loss)
    grad = jax.jit(jax.grad(loss))(params).solids["rock"]
    for key, index in (("center", 0), ("center", 1), ("radius", None)):
        base = params.solids["rock"][key]
        step = 1e-5 if index is None else jnp.zeros(2).at[index].set(1e-5)

        def at(value):
            return loss_jit(params.with_solid("rock", {key: value}))

        fd = float((at(base + step) - at(base - step)) / 2e-5)
        ad = float(grad[key] if index is None else grad[key][index])
        assert np.isfinite(ad) and ad == pytest.approx(fd, rel=2e-3, abs=1e-6 * abs(fd) + 1e-3)


@pytest.mark.parametrize("variant", ["artificial, continuity with the stagnation share, impulse",
                                     "laminar, no-slip, summation density"])
def test_body_axis_layout_is_the_same_maths(variant):
    """walls.body_axis (the wall terms over (B, N) arrays, used by pathwise design studies for
    their faster reverse mode) gives the per-body lists' rates, per-body wall accelerations and
    gradients, to round-off in float64: a box (four planes, four corners) with a sphere in it
    and the fluid, which fills the box's lower left corner, moving into the floor and the
    sphere (2 dx from its surface)."""
    if variant.startswith("artificial"):
        extra = {"effects": ["gravity", "pressure", "viscosity.artificial", "density_diffusion.molteni", "walls",
                             "impulse"],
                 "density": {"method": "continuity"}, "walls": {"stagnation_continuity": True},
                 "artificial_viscosity": {"alpha": 0.05, "beta": 2.0},
                 "impulse": {"parts": "all"}}           # every wall's per-body split, both layouts
    else:
        extra = {"effects": ["gravity", "pressure", "viscosity.laminar", "walls"],
                 "material": {"viscosity": 1e-3}, "walls": {"no_slip": True}}
    rates = {}
    for flag in (False, True):
        raw = {"name": "sphere", "dim": 2, "dtype": "float64", "domain": {"lower": [0, 0], "upper": [0.6, 0.3]},
               "fluid": [{"region": {"type": "box", "lower": [0.0, 0.0], "upper": [0.25, 0.2]}}],
               "solids": [{"name": "rock", "shape": {"type": "sphere", "center": [0.30, 0.1], "radius": 0.03}}],
               "particles": {"spacing": 0.01}, "gravity": [0, -9.81],
               "solver": {"t_end": 0.01, "frame_interval": 0.01}, **extra}
        raw["walls"] = {**raw["walls"], "body_axis": flag}
        scene = _scene(raw)
        sim = sphjax.build(scene)
        params, state, _ = sim.init()
        x = state.position
        v = state.velocity + jnp.asarray([0.5, -0.2])
        nbrs = sim.neighbours.allocate(x, 1.5, volume=scene.volume)

        def loss(p, x):
            acc, drho, _, _ = sim.rates_fn(p, x, v, state.density * 1.01, state.mass, nbrs)
            return jnp.sum(acc * acc) + jnp.sum(drho)

        def per_body(p, x):
            acc, drho, _, _, aux = sim.rates_fn(p, x, v, state.density * 1.01, state.mass, nbrs, with_aux=True)
            return acc, drho, aux.wall_body_acceleration(range(len(scene.walls)))

        out = jax.jit(per_body)(params, x)
        grad = jax.jit(jax.grad(loss, argnums=(0, 1)))(params, x)
        rates[flag] = (out[0], out[1], out[2], grad)
    (a0, r0, w0, g0), (a1, r1, w1, g1) = rates[False], rates[True]
    scale = float(jnp.max(jnp.abs(a0)))
    assert scale > 1.0 and float(jnp.max(jnp.abs(a1 - a0))) <= 1e-12 * scale
    assert float(jnp.max(jnp.abs(r1 - r0))) <= 1e-12 * float(jnp.max(jnp.abs(r0)))
    assert w0.shape == w1.shape == (x.shape[0], 5, 2)
    assert float(jnp.max(jnp.abs(w1 - w0))) <= 1e-12 * scale
    for l0, l1 in zip(jax.tree_util.tree_leaves(g0), jax.tree_util.tree_leaves(g1)):
        assert float(jnp.max(jnp.abs(l1 - l0))) <= 1e-10 * (float(jnp.max(jnp.abs(l0))) + 1e-30)


def _rates_with_and_without_culling(raw, x_shift, v_shift):
    """(culled, full, nbrs) of one scene: the rates, per-body wall accelerations, the unsplit wall
    term and the gradients of a loss in the params and positions, evaluated once for the
    particles near a wall only (``wall_index``) and once for all."""
    scene = _scene(raw)
    sim = sphjax.build(scene)
    params, state, _ = sim.init()
    x = state.position + jnp.asarray(x_shift)
    v = state.velocity + jnp.asarray(v_shift)
    st = state.replace(position=x)
    culled = sim.allocate(params, st)
    out = {}
    for label, nbrs in (("culled", culled), ("full", culled.replace(wall_index=None))):
        def loss(p, x):
            acc, drho, _, _ = sim.rates_fn(p, x, v, state.density * 1.01, state.mass, nbrs)
            return jnp.sum(acc * acc) + jnp.sum(drho)

        def terms(p, x):
            acc, drho, _, _, aux = sim.rates_fn(p, x, v, state.density * 1.01, state.mass, nbrs, with_aux=True)
            return acc, drho, aux.wall_body_acceleration(range(len(scene.walls))), aux.wall_unsplit_acceleration

        out[label] = (jax.jit(terms)(params, x), jax.jit(jax.grad(loss, argnums=(0, 1)))(params, x))
    return out["culled"], out["full"], culled


@pytest.mark.parametrize("variant", ["artificial, continuity with the stagnation share, impulse"])
def test_wall_terms_of_the_particles_near_a_wall_only_are_the_same_maths(variant):
    """walls.cull (the default): the wall terms evaluated only for the particles within the
    cutoff (plus a margin) of some wall, scattered back, give the rates, per-body wall
    accelerations, the unsplit wall term and the gradients of evaluating them for all, to
    round-off in float64.  A box with a sphere in it; the fluid, in the box's lower left
    corner, moves into the floor and the sphere, and its upper right part is far from every
    wall.  (The laminar, no-slip, summation-density variant passed as well, 2026-12-25; it is
    left out of the suite for time.)"""
    if variant.startswith("artificial"):
        extra = {"effects": ["gravity", "pressure", "viscosity.artificial", "density_diffusion.molteni", "walls",
                             "impulse"],
                 "density": {"method": "continuity"}, "walls": {"stagnation_continuity": True},
                 "impulse": {"parts": "all"}}
    else:
        extra = {"effects": ["gravity", "pressure", "viscosity.laminar", "walls"],
                 "material": {"viscosity": 1e-3}, "walls": {"no_slip": True}, "density": {"method": "summation"}}
    raw = {"name": "sphere", "dim": 2, "dtype": "float64", "domain": {"lower": [0, 0], "upper": [0.6, 0.4]},
           "fluid": [{"region": {"type": "box", "lower": [0.0, 0.0], "upper": [0.3, 0.3]}}],
           "solids": [{"name": "rock", "shape": {"type": "sphere", "center": [0.34, 0.1], "radius": 0.03}}],
           "particles": {"spacing": 0.01}, "gravity": [0, -9.81],
           "solver": {"t_end": 0.01, "frame_interval": 0.01}, **extra}
    (t1, g1), (t0, g0), nbrs = _rates_with_and_without_culling(raw, [0.0, 0.0], [0.5, -0.2])
    n = t0[0].shape[0]
    room = nbrs.wall_index.shape[0]
    near = int(jnp.sum(nbrs.wall_index < n))
    assert 0 < near < room < 0.4 * n          # most particles are far from every wall
    scales = [float(jnp.max(jnp.abs(b))) for b in t0]
    assert scales[0] > 1.0 and scales[2] > 1.0       # the density rate is 0 with summation density
    for a, b, scale in zip(t1, t0, scales):
        assert float(jnp.max(jnp.abs(a - b))) <= 1e-12 * scale
    for l1, l0 in zip(jax.tree_util.tree_leaves(g1), jax.tree_util.tree_leaves(g0)):
        assert float(jnp.max(jnp.abs(l1 - l0))) <= 1e-10 * (float(jnp.max(jnp.abs(l0))) + 1e-30)


def test_a_particle_beyond_every_walls_cutoff_has_no_wall_terms():
    """What culling rests on: the wall terms of every effect, evaluated for all particles, are
    exactly zero beyond the cutoff of every wall (and not zero within it)."""
    raw = {"name": "sphere", "dim": 2, "dtype": "float64", "domain": {"lower": [0, 0], "upper": [0.6, 0.4]},
           "fluid": [{"region": {"type": "box", "lower": [0.0, 0.0], "upper": [0.25, 0.3]}}],
           "solids": [{"name": "rock", "shape": {"type": "sphere", "center": [0.30, 0.1], "radius": 0.03}}],
           "particles": {"spacing": 0.01}, "gravity": [0, -9.81],
           "effects": ["gravity", "pressure", "viscosity.artificial", "density_diffusion.molteni", "walls"],
           "walls": {"stagnation_continuity": True},
           "solver": {"t_end": 0.01, "frame_interval": 0.01}}
    scene = _scene(raw)
    sim = sphjax.build(scene)
    params, state, _ = sim.init()
    x, v = state.position + jnp.asarray([0.02, 0.0]), state.velocity + jnp.asarray([0.5, -0.2])
    fields = {"position": x, "velocity": v, "density": state.density * 1.01,
              "pressure": scene.eos.pressure(state.density * 1.01), "mass": state.mass}
    terms = sim.wall_terms(params, fields)
    d, _ = sim.walls_fn(params, x)
    far = np.asarray(jnp.min(d, axis=1) >= scene.cutoff)
    assert 0.2 < far.mean() < 0.9
    acc, drho = np.asarray(terms.acceleration_total()), np.asarray(terms.density_rate)
    gain = terms.by_effect["pressure"]["wall_gain"]
    assert np.all(acc[far] == 0) and np.all(drho[far] == 0)
    assert all(np.all(np.asarray(gain[i][k])[far] == 0) for i in range(2) for k in range(2))
    assert np.abs(acc[~far]).max() > 1.0


def test_a_run_that_outgrows_the_room_near_the_walls_is_reallocated_and_unchanged(monkeypatch):
    """A dam break's front spreads over the floor and climbs the far wall, so more particles
    come near a wall than the room made at the start holds (here no head-room, and culled
    however small the scene): the driver re-allocates and re-runs, and the run and its impulse
    record (whose walls the culled evaluation gives only the listed particles) equal one that
    evaluates the wall terms for every particle."""
    import sphjax.simulate
    monkeypatch.setattr(sphjax.simulate, "WALL_HEADROOM", 1.0)
    monkeypatch.setattr(sphjax.simulate, "CULL_MOST", 1.0)
    raw = {"name": "dam", "dim": 2, "dtype": "float64", "domain": {"lower": [0, 0], "upper": [0.4, 0.2]},
           "fluid": [{"region": {"type": "box", "lower": [0.0, 0.0], "upper": [0.1, 0.15]}}],
           "particles": {"spacing": 0.01}, "gravity": [0, -9.81],
           "effects": ["gravity", "pressure", "viscosity.artificial", "density_diffusion.molteni", "walls",
                       "impulse"],
           "impulse": {"parts": "all", "still_water": False},
           "solver": {"t_end": 0.15, "frame_interval": 0.05}}
    out = {}
    for cull in (True, False):
        raw["walls"] = {"cull": cull}
        out[cull] = sphjax.run(_scene(raw), still_water=None)
    culled, full = out[True], out[False]
    scene = culled.scene
    sim = sphjax.build(scene)
    params, state, nbrs = sim.init()
    room = nbrs.wall_index.shape[0]
    last = state.replace(position=jnp.asarray(culled.frames["position"][-1]))     # (a count: any order)
    assert int(sim.near_wall_count(params, last)) > room        # the front outgrew the first room
    assert culled.error is None and culled.stats["reallocations"] >= 1
    x1, x0 = np.asarray(culled.frames["position"]), np.asarray(full.frames["position"])
    assert x1.shape == x0.shape and np.abs(x1 - x0).max() < 1e-9
    for key in ("total_impulse", "normal_impulse", "peak_force", "peak_pressure"):
        a, b = np.asarray(culled.records[key]), np.asarray(full.records[key])
        assert np.abs(b).max() > 0 and np.abs(a - b).max() <= 1e-9 * np.abs(b).max(), key


def test_a_list_that_outgrew_its_room_near_the_walls_stays_whole_at_the_next_reallocation(monkeypatch):
    """A re-allocation after a list counted more particles near the walls than culling allows
    makes a list without the index; a later re-allocation (its pairs overflowed) must not bring
    the index back at the start's count (a run that re-ran its first chunk 5 times did)."""
    import sphjax.simulate
    from sphjax.driver import Driver
    monkeypatch.setattr(sphjax.simulate, "CULL_MOST", 1.0)
    raw = {"name": "dam", "dim": 2, "domain": {"lower": [0, 0], "upper": [0.4, 0.2]},
           "fluid": [{"region": {"type": "box", "lower": [0.0, 0.0], "upper": [0.1, 0.15]}}],
           "particles": {"spacing": 0.01}, "gravity": [0, -9.81], "effects": ["gravity", "pressure", "walls"],
           "solver": {"t_end": 0.05, "frame_interval": 0.05}}
    sim = sphjax.build(_scene(raw))
    params, state, nbrs = sim.init()
    n = state.position.shape[0]
    assert nbrs.wall_index is not None and nbrs.wall_index.shape[0] < n
    driver = Driver(sim, params)
    whole = driver.reallocate(state, nbrs.replace(wall_count=jnp.asarray(n, jnp.int32)))   # all near a wall
    assert whole.wall_index is None
    assert driver.reallocate(state, whole).wall_index is None
