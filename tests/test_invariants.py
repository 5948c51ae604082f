"""Transformations and invariants: neighbour list vs all pairs, conservation, precision,
recompilation, trace-time effect composition, and the unstable-run diagnostic."""
import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import sphjax
from sphjax.neighbors import pairs_all
from sphjax.simulate import build
from sphjax.state import Status

from conftest import A, dam_break_dict


def _scene(**kw):
    return sphjax.build_scene(sphjax.parse_config(dam_break_dict(**kw)))


def _advance(sim, params, state, nbrs, n):
    step = jax.jit(sim.step_fn)
    for _ in range(n):
        state, nbrs, _ = step(params, state, nbrs)
    return state, nbrs


@pytest.mark.parametrize("fmt", ["half", "full"])
def test_neighbour_list_equals_all_pairs(fmt):
    raw = dam_break_dict()
    raw["neighbours"] = {"format": fmt}
    scene = sphjax.build_scene(sphjax.parse_config(raw))
    sim = build(scene)
    params, state, nbrs = sim.init()
    state, nbrs = _advance(sim, params, state, nbrs, 400)     # disordered, after rebuilds
    assert int(nbrs.rebuilds) > 0 and not bool(nbrs.overflow)
    args = (params, state.position, state.velocity, state.density, state.mass)
    acc, drho, _, _ = jax.jit(sim.rates_fn)(*args, nbrs)
    i, j, mask = pairs_all(scene.n_particles)
    allpairs = nbrs.replace(i=i, j=j, mask=mask)
    ref_sim = dataclasses.replace(sim, neighbours=dataclasses.replace(sim.neighbours, format="half"))
    acc_ref, drho_ref, _, _ = jax.jit(ref_sim.rates_fn)(*args, allpairs)
    scale_a = float(jnp.abs(acc_ref).max())
    scale_r = float(jnp.abs(drho_ref).max())
    assert float(jnp.abs(acc - acc_ref).max()) <= 1e-4 * scale_a
    assert float(jnp.abs(drho - drho_ref).max()) <= 1e-4 * scale_r


def test_mass_exact_and_momentum_conserved_without_external_forces():
    """Periodic box, no walls or gravity: pair forces are antisymmetric, so total
    momentum stays at its initial value to round-off; mass is exactly constant."""
    raw = {
        "name": "periodic_blob", "dim": 2, "dtype": "float64",
        "domain": {"lower": [0, 0], "upper": [1, 1], "periodic": True},
        "fluid": [{"region": {"type": "box", "lower": [0, 0], "upper": [1, 1]},
                   "initial": {"type": "taylor_green", "speed": 1.0, "length": 1.0}}],
        "particles": {"spacing": 0.05},
        "material": {"rest_density": 1.0, "viscosity": 0.01},
        "eos": {"type": "linear", "max_speed": 1.0},
        "effects": ["pressure", "viscosity.artificial", "density_diffusion.molteni"],
        "solver": {"t_end": 0.1, "frame_interval": 0.05},
    }
    scene = sphjax.build_scene(sphjax.parse_config(raw))
    res = sphjax.run(scene)
    f = res.frames
    mass = scene.mass * scene.n_particles
    mom = scene.mass * f["velocity"].sum(axis=1)          # (T, D)
    speed_scale = scene.mass * np.abs(f["velocity"]).sum(axis=1).max()
    assert np.abs(mom - mom[0]).max() <= 1e-10 * speed_scale
    assert f["position"].shape[1] == scene.n_particles
    # exactness of mass: the per-particle mass array is never touched
    sim = build(scene)
    params, state, nbrs = sim.init()
    state2, _ = _advance(sim, params, state, nbrs, 5)
    assert float(jnp.sum(state2.mass)) == float(jnp.sum(state.mass)) == pytest.approx(mass, rel=1e-15)


def test_float32_and_float64_agree():
    r32 = sphjax.run(_scene(t_end=0.02))
    r64 = sphjax.run(_scene(t_end=0.02, dtype="float64"))
    x32, x64 = r32.frames["position"][-1], r64.frames["position"][-1]
    assert x32.dtype == np.float32 and x64.dtype == np.float64
    # dtype-dependent tolerance: ~1e3 float32 ulps of the column width after ~700 steps
    assert np.abs(x32 - x64).max() <= 1e3 * np.finfo(np.float32).eps * A * 10
    p32, p64 = r32.frames["pressure"][-1], r64.frames["pressure"][-1]
    assert np.abs(p32 - p64).max() <= 0.05 * np.abs(p64).max()


def test_second_call_does_not_recompile(tiny_dam_break):
    sim = build(tiny_dam_break)
    params, state, nbrs = sim.init()
    step = jax.jit(sim.step_fn)
    s1, n1, _ = step(params, state, nbrs)
    s2, n2, _ = step(params, s1, n1)
    jax.block_until_ready(s2.position)
    assert step._cache_size() == 1
    frame = jax.jit(sim.rollout_fn, static_argnums=4)
    out = frame(params, s2, n2, {}, 1)
    frame(params, out[0], out[1], out[2], 1)
    assert frame._cache_size() == 1



def test_a_shorter_last_chunk_runs_in_the_same_program_and_stops_at_the_end():
    """3 frames in chunks of 2: one compiled rollout (the last chunk runs 1 of its 2 frames),
    the run ends at t_end with 3 + 1 frame records, and the last state is the one-call run's
    (a 3-frame program) to float32 round-off."""
    from sphjax.driver import Driver
    scene = sphjax.build_scene(sphjax.parse_config(dam_break_dict(t_end=0.03, frame=0.01)))
    sim = build(scene)
    params, state, nbrs = sim.init()
    driver = Driver(sim, params)
    out = driver.run(state, nbrs, sim.init_records(), 3, chunk=2)
    assert len(driver._compiled) == 1
    assert out.stats["steps"] == 3 * scene.steps_per_frame and out.frames["time"].shape == (4,)
    np.testing.assert_allclose(out.frames["time"], [0.0, 0.01, 0.02, 0.03], rtol=1e-5)
    assert float(out.state.time) == pytest.approx(0.03, rel=1e-5)
    one = Driver(sim, params).advance(state, nbrs, sim.init_records(), 3)
    np.testing.assert_allclose(out.frames["position"][-1], np.asarray(one.frames["position"][-1]), atol=1e-6 * A)
    with pytest.raises(ValueError, match="active = 3"):
        driver.advance(state, nbrs, sim.init_records(), 2, active=3)


@pytest.mark.skipif(jax.default_backend() != "cpu", reason="CPU compiler option")
def test_sphjax_jit_compiles_without_library_reduction_fusions(tiny_dam_break):
    """``sphjax.jit`` (and ``Simulation.jit``) turn XLA:CPU's YNNPACK fusions off: they take
    over the reductions and make the step ~2x slower (README, "What each effect costs").
    A plain ``jax.jit`` of the same step uses them, so the check can fail."""
    sim = build(tiny_dam_break)
    params, state, nbrs = sim.init()
    plain = jax.jit(sim.step_fn).lower(params, state, nbrs).compile().as_text()
    ours = sphjax.jit(sim.step_fn).lower(params, state, nbrs).compile().as_text()
    assert "__ynn_fusion" in plain
    assert "__ynn_fusion" not in ours


def _lowered_text(effects):
    scene = _scene(effects=effects)
    sim = build(scene)
    params, state, nbrs = sim.init()
    lowered = jax.jit(sim.step_fn).lower(params, state, nbrs)
    return lowered.as_text(debug_info=True), lowered.compile().cost_analysis()


def test_unlisted_effects_are_absent_from_the_compiled_step():
    base = ["gravity", "pressure", "walls"]
    text, cost = _lowered_text(base)
    text_v, cost_v = _lowered_text(base + ["viscosity.artificial", "density_diffusion.molteni", "wall_friction"])
    for name in ("effect.viscosity.artificial", "effect.density_diffusion.molteni", "effect.wall_friction"):
        assert name not in text
        assert name in text_v
    assert "effect.pressure" in text and "effect.walls" in text
    assert cost_v["flops"] > cost["flops"]


def test_unstable_run_stops_with_diagnostic_and_keeps_last_good_frame(tmp_path):
    scene = _scene(t_end=0.05)
    vel = scene.initial_velocity.copy()
    vel[17] = [60.0, 0.0]                     # one particle fired far beyond the design speed
    scene = dataclasses.replace(scene, initial_velocity=vel)
    with pytest.raises(sphjax.SimulationUnstable) as err:
        sphjax.run(scene)
    res = err.value.result
    msg = str(err.value)
    import re
    m = re.search(r"unstable at step (\d+) .*first bad particle (\d+)", msg)
    assert m, msg
    assert int(m.group(1)) <= 2 and "CFL" in msg
    # the particle named is where the trouble is: particle 17 or one of its neighbours
    x0 = scene.initial_position
    assert np.linalg.norm(x0[int(m.group(2))] - x0[17]) <= 3 * scene.smoothing_length
    assert np.all(res.frames["status"] == 0)           # only good frames are kept
    assert res.frames["time"][-1] == 0.0
    ds = res.to_xarray()
    assert ds.attrs["error"].startswith("unstable at step")


# The overflow-recovery test moved to tests/stability/test_overflow_recovery.py (issue 5).
