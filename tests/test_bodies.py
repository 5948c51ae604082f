"""Rigid bodies moved by the water (the ``bodies`` effect, MuJoCo MJX): config checks,
scenes without bodies unchanged, Archimedes, momentum and the impulse books, and the
gradient of a body's position against central differences (docs/bodies.md)."""
import copy

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import sphjax
from sphjax.bodies import rigid_bodies_for
from sphjax.bodies.engine import _mjx
from sphjax.config import ConfigError
from sphjax.params import initial_params
from sphjax.simulate import build

#: one worker runs the tests on the engine-only 2D fixture, so that it is made once; the
#: module's other tests spread over the workers
ENGINE_2D = pytest.mark.xdist_group("bodies_engine_2d")


def float_dict(**kw):
    """A small tank with a floating box (configs/floating_box_2d.yaml, narrower and shallower)."""
    raw = {"name": "float", "dim": 2, "domain": {"lower": [0.0, 0.0], "upper": [0.6, 0.3]},
           "fluid": [{"region": {"type": "box", "lower": [0.0, 0.0], "upper": [0.6, 0.2]},
                      "initial": {"type": "hydrostatic"}}],
           "bodies": [{"name": "box", "shape": {"type": "box", "lower": [0.2, 0.16], "upper": [0.4, 0.26]},
                       "density": 500.0}],
           "particles": {"spacing": 0.01, "hdx": 2.0}, "eos": {"type": "tait", "gamma": 7.0},
           "kernels": {"default": "wendland_c2"}, "density": {"method": "continuity"},
           "effects": ["gravity", "pressure", "viscosity.artificial", "density_diffusion.fourtakas", "walls",
                       "bodies", "damping"],
           "gravity": [0.0, -9.81], "artificial_viscosity": {"alpha": 0.02}, "density_diffusion": {"delta": 0.1},
           "damping": {"axis": 0, "start": -1.0, "end": 0.0, "rate": 3.0},
           "solver": {"t_end": 2.0, "frame_interval": 0.05, "dt_factor": 0.25}}
    raw.update(kw)
    return raw


@pytest.mark.parametrize("change, key", [
    ({"effects": ["gravity", "pressure", "walls", "damping"]}, "bodies"),
    ({"bodies": []}, "bodies"),
    ({"effects": ["gravity", "pressure", "bodies"]}, "walls"),
    ({"bodies": [{"name": "box", "shape": {"type": "box", "lower": [0.2, 0.1], "upper": [0.4, 0.2]}}]}, "density"),
    ({"bodies": [{"name": "box", "shape": {"type": "box", "lower": [0.2, 0.1], "upper": [0.4, 0.2]},
                  "density": 500.0, "free": ["y", "z"]}]}, "bodies.0.free"),
    ({"bodies": [{"name": "box", "shape": {"type": "cylinder", "center": [0.3, 0.2], "radius": 0.05,
                                           "half_height": 0.05}, "density": 500.0}]}, "bodies.0.shape"),
    ({"bodies": [{"name": "b", "shape": {"type": "sphere", "center": [0.3, 0.2], "radius": 0.05},
                  "density": 500.0, "angular_velocity": [0.0, 1.0]}]}, "bodies.0.angular_velocity"),
    ({"solids": [{"name": "box", "shape": {"type": "box", "lower": [0.0, 0.0], "upper": [0.1, 0.05]}}]}, "bodies.0.name"),
    ({"bodies": [{"name": "domain.lower.0", "shape": {"type": "sphere", "center": [0.3, 0.2], "radius": 0.05},
                  "density": 500.0}]}, "bodies.0.name"),
    ({"bodies": [{"name": "b", "shape": {"type": "sphere", "center": [0.3, 0.2], "radius": 0.05},
                  "density": 500.0, "free": ["y"], "velocity": [1.0, 0.0]}]}, "bodies.0"),
    ({"bodies": [{"name": "b", "shape": {"type": "sphere", "center": [0.3, 0.2], "radius": 0.05},
                  "density": 500.0, "hinge": {"point": [0.3, 0.25]}, "free": ["x", "rotation"]}]}, "bodies.0: free"),
    ({"bodies": [{"name": "b", "shape": {"type": "sphere", "center": [0.3, 0.2], "radius": 0.05},
                  "density": 500.0, "hinge": {"point": [0.3, 0.25], "axis": [0.0, 0.0, 1.0]}}]}, "bodies.0.hinge.axis"),
    ({"bodies": [{"name": "b", "shape": {"type": "sphere", "center": [0.3, 0.2], "radius": 0.05},
                  "density": 500.0, "hinge": {"point": [0.3]}}]}, "bodies.0.hinge.point"),
    ({"bodies": [{"name": "b", "shape": {"type": "sphere", "center": [0.3, 0.2], "radius": 0.05},
                  "density": 500.0, "hinge": {"point": [0.3, 0.25]}, "velocity": [0.1, 0.0]}]}, "bodies.0.velocity"),
    ({"bodies": [{"name": "b", "shape": {"type": "sphere", "center": [0.3, 0.2], "radius": 0.05}, "density": 500.0,
                  "moorings": [{"anchor": [0.3, 0.15], "fairlead": [0.3, 0.15], "stiffness": 10.0}]}]},
     "bodies.0.moorings.0"),
    ({"bodies": [{"name": "b", "shape": {"type": "sphere", "center": [0.3, 0.2], "radius": 0.05}, "density": 500.0,
                  "moorings": [{"anchor": [0.3, 0.0, 0.0], "fairlead": [0.3, 0.15], "stiffness": 10.0}]}]},
     "bodies.0.moorings.0.anchor"),
    ({"bodies": [{"name": "b", "shape": {"type": "sphere", "center": [0.3, 0.2], "radius": 0.05}, "density": 500.0,
                  "moorings": [{"anchor": [0.3, 0.0], "fairlead": [0.3, 0.15], "stiffness": -1.0}]}]},
     "stiffness"),
    ({"bodies": [{"name": "b", "shape": {"type": "mesh", "file": "hull.stl", "center": [0.3, 0.2]}, "density": 500.0}]},
     "bodies.0.shape"),
    ({"bodies": [{"name": "b", "shape": {"type": "mesh", "file": "hull.stl", "center": [0.3, 0.2], "scale": -1.0},
                  "density": 500.0}]}, "scale"),
])
def test_bad_bodies_config_names_the_key(change, key):
    raw = float_dict()
    raw.update(change)
    with pytest.raises(ConfigError) as err:
        sphjax.parse_config(raw)
    assert key in str(err.value), str(err.value)


def _lowered(raw):
    sim = build(sphjax.build_scene(sphjax.parse_config(raw)))
    params, state, nbrs = sim.init()
    return sim, state, jax.jit(sim.step_fn).lower(params, state, nbrs).as_text(debug_info=True)


def test_scene_without_bodies_has_no_body_state_or_code():
    raw = float_dict(solver={"t_end": 0.05, "frame_interval": 0.05})
    sim_b, state_b, text_b = _lowered(raw)
    plain = copy.deepcopy(raw)
    plain.pop("bodies")
    plain["effects"] = [e for e in raw["effects"] if e != "bodies"]
    plain["solids"] = [{"name": "box", "shape": raw["bodies"][0]["shape"]}]     # the same box, fixed
    sim_p, state_p, text_p = _lowered(plain)
    assert sim_p.bodies is None and state_p.bodies == {}
    assert len(jax.tree.leaves(state_p)) == 13            # the particle state's own fields only
    assert "effect.bodies" not in text_p and "effect.bodies" in text_b
    assert sorted(state_b.bodies) == ["contact_force", "force", "part_contact_force", "peak_contact_force",
                                      "peak_contact_time", "peak_part_contact_force", "peak_part_contact_time",
                                      "qacc_warmstart", "qpos", "qvel", "torque"]


def _run(raw):
    scene = sphjax.build_scene(sphjax.parse_config(raw))
    sim = build(scene)
    params, state, nbrs = sim.init()
    records = sim.init_records()
    frame = jax.jit(sim.frame_fn)
    for _ in range(scene.n_frames):
        state, nbrs, records = frame(params, state, nbrs, records)
    assert int(state.status) == 0, sphjax.Status.describe(int(state.status))
    return sim, state, records


def test_archimedes_box_of_half_the_water_density_floats_at_half_its_height():
    """Dropped at 0.04 m draught, the box settles at 0.05 m below the level: at this
    resolution (draught/dx = 5) 1.6 % short (measured; the bundled tank's box, dropped from
    0.03 m, settles 2.4 % short at draught/dx 5: docs/bodies.md); asserted within 2 %.
    Run as a user runs it (sphjax.run), so its outputs are checked too."""
    scene = sphjax.build_scene(sphjax.parse_config(float_dict()))
    res = sphjax.run(scene)
    f = res.frames
    dx = scene.spacing
    x = np.asarray(f["position"][-1])
    origin = np.asarray(f["body_origin"][-1, 0])
    bottom = float(origin[1]) - 0.05
    away = np.abs(x[:, 0] - float(origin[0])) > 0.15
    top = x[away, 1].max()
    level = x[away & (x[:, 1] > top - 0.5 * dx), 1].mean() + 0.5 * dx
    draught = level - bottom
    assert abs(draught / 0.05 - 1.0) < 0.02, draught
    # at rest: the water carries the box's weight and the box neither heaves nor turns
    weight = float(build(scene).bodies.masses()[0]) * 9.81
    assert abs(float(f["body_force"][-1, 0, 1]) / weight - 1.0) < 0.01
    assert abs(float(f["body_velocity"][-1, 0, 1])) < 2e-3
    assert abs(float(f["body_angular_velocity"][-1, 0, 0])) < 1e-2
    ds = res.to_xarray()
    assert ds["body_position"].dims == ("time", "body", "dim") and list(ds["body"].values) == ["box"]
    assert ds["body_angle"].attrs["units"] == "rad" and ds["body_force"].attrs["units"] == "N m-1"
    assert "body box         from [0.3, 0.21] m" in res.summary()


def _closed_box(dtype="float64", **kw):
    """A periodic square of water at rest without gravity and a disc sent through it."""
    raw = {"name": "closed", "dim": 2, "dtype": dtype,
           "domain": {"lower": [0.0, 0.0], "upper": [0.4, 0.4], "periodic": True},
           "fluid": [{"region": {"type": "box", "lower": [0.0, 0.0], "upper": [0.4, 0.4]},
                      "initial": {"type": "rest"}}],
           "bodies": [{"name": "disc", "shape": {"type": "sphere", "center": [0.2, 0.2], "radius": 0.06},
                       "density": 800.0, "velocity": [0.2, 0.05], "angular_velocity": 1.0}],
           "particles": {"spacing": 0.02, "hdx": 1.5}, "eos": {"max_speed": 1.0},
           "effects": ["pressure", "viscosity.artificial", "walls", "bodies", "impulse"],
           "impulse": {"parts": ["disc"], "still_water": False, "filter": 0.0},
           "solver": {"t_end": 0.02, "frame_interval": 0.01}}
    raw.update(kw)
    return raw


def test_fluid_and_body_momentum_is_conserved_and_the_impulse_books_balance():
    """Closed periodic box, no gravity: the body's momentum change is the force the fluid
    booked on it, and fluid + body momentum is conserved to round-off.  The body is kicked
    once per step by the last evaluation's force (MJX's Euler step) while the fluid's
    leapfrog takes the mean of two: the conserved total carries the half kick dt F / 2."""
    sim, state0 = None, None
    scene = sphjax.build_scene(sphjax.parse_config(_closed_box()))
    sim = build(scene)
    params, state0, nbrs = sim.init()
    records = sim.init_records()
    frame = jax.jit(sim.frame_fn)
    state, nbrs, records = frame(params, state0, nbrs, records)
    state, nbrs, records = frame(params, state, nbrs, records)
    assert int(state.status) == 0
    dt = scene.dt

    def total(st):
        fluid = np.sum(np.asarray(st.mass)[:, None] * np.asarray(st.velocity), axis=0)
        body = np.asarray(sim.bodies.momentum(st.bodies))[0]
        return fluid + body + 0.5 * dt * np.asarray(st.bodies["force"][0])

    p0, p1 = total(state0), total(state)
    body0 = np.asarray(sim.bodies.momentum(state0.bodies))[0]
    body1 = np.asarray(sim.bodies.momentum(state.bodies))[0]
    change = np.linalg.norm(body1 - body0)
    assert change > 1e-3 * np.linalg.norm(body0)                 # the water really slowed the disc
    np.testing.assert_allclose(p1, p0, rtol=0, atol=1e-12 * np.linalg.norm(body0))
    # the impulse record books dt F at the end of each step; the body took dt F at its start
    booked = np.asarray(records["impulse"]["total_impulse"])[0]
    f0, f1 = np.asarray(state0.bodies["force"][0]), np.asarray(state.bodies["force"][0])
    np.testing.assert_allclose(body1 - body0, booked - dt * (f1 - f0), rtol=0, atol=1e-12 * np.linalg.norm(body0))


def test_gradient_of_a_body_position_by_a_breakwater_parameter_matches_central_differences():
    """float64, 30 steps: a floating box behind a fixed breakwater block; d(final heave)/d
    (block height) through the fluid and MJX against central differences.  Forward mode
    here (its compile takes half of reverse mode's 70 s; measured 3.82677e-6 against
    3.82980e-6 by central differences, as reverse mode: docs/bodies.md)."""
    raw = float_dict(dtype="float64", particles={"spacing": 0.02, "hdx": 2.0},
                     effects=["gravity", "pressure", "walls", "bodies"],
                     bodies=[{"name": "box", "shape": {"type": "box", "lower": [0.35, 0.17], "upper": [0.5, 0.23]},
                              "density": 500.0}],
                     solids=[{"name": "block", "shape": {"type": "box", "lower": [0.05, 0.0], "upper": [0.15, 0.1]}}],
                     solver={"t_end": 0.05, "frame_interval": 0.05, "dt_factor": 0.25})
    scene = sphjax.build_scene(sphjax.parse_config(raw))
    sim = build(scene)
    params, state, nbrs = sim.init()
    half = params.solids["block"]["half_size"]
    n_steps = 30

    def heave(height):
        p = params.with_solid("block", {"half_size": half.at[1].set(height)})
        st = sim.prime_fn(p, state, nbrs)

        def body(c, _):
            st, nb = c
            st, nb, _ = sim.step_fn(p, st, nb)
            return (st, nb), None
        (st, _), _ = jax.lax.scan(body, (st, nbrs), None, length=n_steps)
        return sim.bodies.poses(st.bodies)["box"]["origin"][1]

    h0 = float(half[1])
    # one compiled function gives the derivative at h0 and the values at h0 +- eps
    jvp = jax.jit(lambda h: jax.jvp(heave, (h,), (jnp.ones_like(h),)))
    grad = float(jvp(jnp.asarray(h0))[1])
    eps = 1e-6
    fd = (float(jvp(jnp.asarray(h0 + eps))[0]) - float(jvp(jnp.asarray(h0 - eps))[0])) / (2 * eps)
    assert abs(fd) > 1e-6                                   # the block's height reaches the box
    print(f"forward mode {grad:.8e}, central differences {fd:.8e}")
    assert abs(grad - fd) <= 1e-3 * abs(fd), (grad, fd)


def _engine_run(raw, n_steps, *names, kinematics=True):
    """The engine alone (no water force) over ``n_steps`` fluid steps: the bodies, the scene,
    each step's pose of the bodies ``names`` and (``kinematics``) MuJoCo's own body positions
    (xpos)."""
    sphjax.xla.enable_dtype(raw.get("dtype", "float32"))
    scene = sphjax.build_scene(sphjax.parse_config(raw))
    bodies = rigid_bodies_for(scene)
    _, mjx = _mjx()

    @jax.jit
    def run(s):
        def one(s, _):
            s = bodies.advance(s, 0.0)
            xpos = (mjx.kinematics(bodies.mjx_model, bodies.data0.replace(qpos=s["qpos"])).xpos if kinematics
                    else None)
            return s, ({n: bodies.poses(s)[n] for n in names}, xpos, s.get("mooring_tension"))
        return jax.lax.scan(one, s, None, length=n_steps)
    state, out = run(jax.tree.map(jnp.asarray, bodies.init_state(np.dtype(scene.dtype))))
    return bodies, scene, state, jax.tree.map(np.asarray, out)


K_LINE = 2000.0       # N/m per m, the test lines' stiffness


def _hung(name, x0, **kw):
    """A box hung from a vertical line (free to heave only)."""
    return {"name": name, "shape": {"type": "box", "lower": [x0, 0.22], "upper": [x0 + 0.1, 0.26]}, "density": 500.0,
            "free": ["y"], "moorings": [{"anchor": [x0 + 0.05, 0.29], "fairlead": [x0 + 0.05, 0.26],
                                         "stiffness": K_LINE, **kw}]}


def _flap(dim):
    """A flap 0.04 m x 0.1 m (0.1 m wide in 3D) hinged at its top edge, pushed at 0.3 rad/s
    (in 2D with two hung boxes beside it, one on a taut line and one on a slack line)."""
    if dim == 2:
        return float_dict(dtype="float64", bodies=[
            {"name": "flap", "shape": {"type": "box", "lower": [0.28, 0.15], "upper": [0.32, 0.25]}, "density": 500.0,
             "hinge": {"point": [0.3, 0.25]}, "angular_velocity": 0.3},
            _hung("taut", 0.05), _hung("slack", 0.42, length=0.05), *_dropped(), *_stacked()])
    return {"name": "flap3d", "dim": 3, "dtype": "float64", "domain": {"lower": [0.0, 0.0, 0.0], "upper": [0.6, 0.6, 0.4]},
            "fluid": [{"region": {"type": "box", "lower": [0.0, 0.0, 0.0], "upper": [0.2, 0.2, 0.1]},
                       "lattice": "cubic", "initial": {"type": "hydrostatic"}}],
            "bodies": [{"name": "flap", "shape": {"type": "box", "lower": [0.28, 0.3, 0.15], "upper": [0.32, 0.4, 0.25]},
                        "density": 500.0, "hinge": {"point": [0.3, 0.35, 0.25], "axis": [0.0, 1.0, 0.0]},
                        "angular_velocity": [0.0, 0.3, 0.0]}],
            "particles": {"spacing": 0.05}, "effects": ["gravity", "pressure", "walls", "bodies"],
            "gravity": [0.0, 0.0, -9.81], "solver": {"t_end": 0.1, "frame_interval": 0.1}}


def _dropped():
    """Two boxes 0.1 m x 0.04 m sent down at 1 m/s 6 cm above the floor (free to heave only):
    one with MuJoCo's default contact, one five times stiffer."""
    return [{"name": name, "shape": {"type": "box", "lower": [x0, 0.06], "upper": [x0 + 0.1, 0.1]},
             "density": 500.0, "velocity": [0.0, -1.0], "free": ["y"], **extra}
            for name, x0, extra in (("soft", 0.1, {}), ("hard", 0.4, {"contact": {"time_constant": 0.004}}))]


def _stacked():
    """A box 0.14 m x 0.03 m on the floor under the flap and a heavier one 0.08 m x 0.03 m
    dropped on it from 1 cm (both free to heave only)."""
    return [{"name": "base", "shape": {"type": "box", "lower": [0.22, 0.0], "upper": [0.36, 0.03]},
             "density": 500.0, "free": ["y"]},
            {"name": "top", "shape": {"type": "box", "lower": [0.25, 0.04], "upper": [0.33, 0.07]},
             "density": 800.0, "free": ["y"]}]


@pytest.fixture(scope="module")
def engine_2d():
    """The engine alone on the 2D flap, the hung, dropped and stacked boxes, 6,000 steps (one
    compile for their tests)."""
    return _engine_run(_flap(2), 6000, "flap", "taut", "slack", "soft", "hard")


@ENGINE_2D
def test_a_mooring_line_is_a_pull_only_spring(engine_2d):
    """The engine alone: a box hung from a taut vertical line (free to heave only) oscillates
    about its weight's stretch m g / k with the period 2 pi sqrt(m / k) (measured 0.005 %),
    the line's peak tension twice its weight; a box on a line 2 cm longer than its start
    distance falls freely (the line slack, no tension) until the line is taut."""
    g = 9.81
    bodies, scene, state, (poses, _, tension) = engine_2d
    m = float(bodies.masses()[1])
    y = poses["taut"]["origin"][:, 1] - 0.24
    dt = scene.dt
    crossings = np.nonzero(np.diff(np.sign(y + m * g / K_LINE)))[0]
    period = 2 * np.mean(np.diff(crossings)) * dt
    assert period == pytest.approx(2 * np.pi * np.sqrt(m / K_LINE), rel=2e-3), period
    assert -y.min() == pytest.approx(2 * m * g / K_LINE, rel=1e-2)
    assert float(state["peak_mooring_tension"][0]) == pytest.approx(2 * m * g, rel=1e-2)
    # the slack line: free fall through its 2 cm of slack, no tension; then it pulls
    t = dt * np.arange(1, len(y) + 1)
    fall = poses["slack"]["origin"][:, 1] - 0.24
    free = t < np.sqrt(2 * 0.02 / g) - 2 * dt
    assert np.all(tension[free, 1] == 0.0) and tension[:, 1].max() > m * g
    assert np.allclose(fall[free], -0.5 * g * t[free] ** 2, atol=2 * g * dt * t[free].max())


@pytest.mark.parametrize("dim", [pytest.param(2, marks=ENGINE_2D), 3])
def test_a_hinged_body_turns_about_its_pivot(dim, request):
    """The engine alone: a flap hinged at its top swings about the pivot as a compound
    pendulum (period 2 pi sqrt(I_p / (m g d)) within 0.1 %: measured 0.002 % in 2D); its
    origin is MuJoCo's own body position, at its distance from the pivot, and its velocity
    omega x r."""
    raw = _flap(dim)
    pivot = np.asarray(raw["bodies"][0]["hinge"]["point"])
    bodies, scene, state, (poses, xpos, _) = (request.getfixturevalue("engine_2d") if dim == 2
                                              else _engine_run(raw, 6000, "flap"))
    p = poses["flap"]
    o = p["origin"]
    mine = xpos[:, bodies.layouts[0].mj_body]
    assert np.abs(o - (mine[:, [0, 2]] if dim == 2 else mine)).max() < 1e-9
    assert np.abs(np.linalg.norm(o - pivot, axis=1) - 0.05).max() < 1e-9
    m = float(bodies.masses()[0])
    inertia = m * (0.04 ** 2 + 0.1 ** 2) / 12 + m * 0.05 ** 2
    angle = p["angle"] if dim == 2 else np.arctan2(p["rotation"][:, 0, 2], p["rotation"][:, 0, 0])
    assert 0.02 < np.abs(angle).max() < 0.03
    crossings = np.nonzero(np.diff(np.sign(angle)))[0]
    period = 2 * np.mean(np.diff(crossings)) * scene.dt
    assert period == pytest.approx(2 * np.pi * np.sqrt(inertia / (m * 9.81 * 0.05)), rel=1e-3)
    arm = o - pivot
    w = p["angular_velocity"]
    expected = w[:, :1] * np.stack([-arm[:, 1], arm[:, 0]], -1) if dim == 2 else np.cross(w, arm)
    assert np.allclose(p["velocity"], expected, atol=1e-12)


def test_a_body_rests_on_the_coast_height_field():
    """The engine alone (no water force): a crate dropped on the dry beach of the bundled
    Synolakis profile (1:19.85) comes to rest on it, its bottom within 1 mm of the profile's
    height (the coast is a MuJoCo height field sampled from the coast's SDF)."""
    conf = sphjax.load_config("tsunami_beach_2d", overrides=[
        'bodies=[{"name": "crate", "shape": {"type": "box", "lower": [4.5, 0.25], "upper": [4.56, 0.28]}, '
        '"density": 600.0}]', "effects=[gravity, pressure, walls, bodies]"])
    bodies = rigid_bodies_for(sphjax.build_scene(conf))
    state = jax.tree.map(jnp.asarray, bodies.init_state(np.float32))

    @jax.jit
    def settle(s):
        return jax.lax.scan(lambda s, _: (bodies.advance(s, 0.0), None), s, None, length=4000)[0]
    pose = bodies.poses(settle(state))["crate"]
    x, y = (float(v) for v in pose["origin"])
    ground = (x - 1.3) / 19.85                          # the profile's slope from its toe at x = 1.3 m
    angle = float(np.arctan2(pose["rotation"][1, 0], pose["rotation"][0, 0]))
    assert abs(angle - np.arctan(1 / 19.85)) < 0.01     # lying on the slope
    bottom = y - 0.015 / np.cos(angle)                  # its bottom face's height under its centre
    assert abs(bottom - ground) < 1e-3, (bottom, ground)
    assert float(jnp.linalg.norm(pose["velocity"])) < 1e-3


@pytest.fixture(scope="module")
def meshes(tmp_path_factory):
    """STL files of a box 0.1 x 0.06 x 0.06 m and a 16-sided cone (radius 0.04 m, height 0.08 m,
    its base at z = 0) made by trimesh."""
    import trimesh
    folder = tmp_path_factory.mktemp("meshes")
    trimesh.creation.box(extents=[0.1, 0.06, 0.06]).export(folder / "box.stl")
    trimesh.creation.cone(radius=0.04, height=0.08, sections=16).export(folder / "cone.stl")
    return {"box": str(folder / "box.stl"), "cone": str(folder / "cone.stl")}


def test_bodies_in_3d_come_to_rest_on_the_floor_and_on_a_block(meshes):
    """The engine alone in 3D: a spinning box (ball joint, quaternion pose) dropped on the floor,
    a cylinder (a prism in the engine) dropped on a fixed block and a cone read from an STL
    file (a mesh body: its convex hull in the engine) dropped on its base come to rest on them,
    the cone's centre of volume at a quarter of its height; each is carried by what it rests
    on with its weight, and a bar hinged at one end, resting its other on the block, by the
    block with its moment's share.  The scene's 1.05 ms step is taken
    in 5 engine substeps (at 1 ms steps they kept bouncing)."""
    import trimesh

    from sphjax.bodies.mjcf import substeps
    raw = {"name": "rest3d", "dim": 3, "domain": {"lower": [0.0, 0.0, 0.0], "upper": [1.0, 1.0, 0.6]},
           "fluid": [{"region": {"type": "box", "lower": [0.0, 0.0, 0.0], "upper": [0.2, 0.2, 0.1]},
                      "lattice": "cubic", "initial": {"type": "hydrostatic"}}],
           "solids": [{"name": "block", "shape": {"type": "box", "lower": [0.6, 0.6, 0.0], "upper": [0.9, 0.9, 0.2]}}],
           "bodies": [{"name": "crate", "shape": {"type": "box", "lower": [0.3, 0.3, 0.2], "upper": [0.4, 0.36, 0.24]},
                       "density": 400.0, "angular_velocity": [0.0, 1.0, 0.0]},
                      {"name": "log", "shape": {"type": "cylinder", "center": [0.75, 0.75, 0.4], "radius": 0.05,
                                                "half_height": 0.03}, "density": 600.0},
                      {"name": "cone", "shape": {"type": "mesh", "file": meshes["cone"], "center": [0.75, 0.2, 0.3]},
                       "density": 600.0},
                      {"name": "gate", "shape": {"type": "box", "lower": [0.35, 0.62, 0.2], "upper": [0.65, 0.66, 0.24]},
                       "density": 500.0, "hinge": {"point": [0.35, 0.64, 0.2], "axis": [0.0, 1.0, 0.0]}}],
           "particles": {"spacing": 0.05}, "effects": ["gravity", "pressure", "walls", "bodies"],
           "gravity": [0.0, 0.0, -9.81], "solver": {"t_end": 0.1, "frame_interval": 0.1}}
    scene = sphjax.build_scene(sphjax.parse_config(raw))
    assert substeps(scene) == 5
    bodies = rigid_bodies_for(scene)
    cone = trimesh.load(meshes["cone"])
    np.testing.assert_allclose(bodies.masses(), [400.0 * 0.1 * 0.06 * 0.04, 600.0 * np.pi * 0.05 ** 2 * 0.06,
                                                 600.0 * cone.volume, 500.0 * 0.3 * 0.04 * 0.04])
    state = jax.tree.map(jnp.asarray, bodies.init_state(np.float32))

    @jax.jit
    def settle(s):
        return jax.lax.scan(lambda s, _: (bodies.advance(s, 0.0), None), s, None, length=1000)[0]
    state = settle(state)
    poses = bodies.poses(state)
    crate, log = poses["crate"], poses["log"]
    up = np.abs(np.asarray(crate["rotation"])[2])              # how each body axis points up
    k = int(np.argmax(up))                                      # the axis that ends vertical
    assert up[k] > 0.999
    half = [0.05, 0.03, 0.02][k]
    assert abs(float(crate["origin"][2]) - half) < 1e-3         # lying on the floor on one face
    assert abs(float(log["origin"][2]) - (0.2 + 0.03)) < 1e-3   # standing on the block
    assert abs(float(poses["cone"]["origin"][2]) - 0.02) < 1e-3   # on its base: h / 4
    assert float(np.asarray(poses["cone"]["rotation"])[2, 2]) > 0.999
    assert float(jnp.linalg.norm(crate["velocity"])) < 1e-2 and float(jnp.linalg.norm(log["velocity"])) < 1e-2
    # each carried by what it rests on (the substeps' mean force): its weight, within 1e-5
    # (measured 2026-12-24: 1 + 6.7e-8 crate, 1 + 1.6e-9 log, 1 + 8.9e-8 cone; sideways < 5e-9)
    parts, by = [name for name, _ in bodies.parts], np.asarray(state["part_contact_force"])
    for k, part in enumerate(("domain.lower.2", "block", "domain.lower.2")):
        weight = np.zeros(3)
        weight[2] = 9.81 * bodies.masses()[k]
        print(f"{bodies.names[k]} on {part}: force / m g", (by[k, parts.index(part)] / weight[2]).tolist())
        np.testing.assert_allclose(by[k, parts.index(part)], weight, atol=1e-5 * weight[2])
        np.testing.assert_allclose(np.delete(by[k], parts.index(part), axis=0), 0.0, atol=1e-6 * weight[2])
    # the hinged gate (pivot at its bottom edge, its centre 0.15 m out) rests its last 5 cm on
    # the block: the block holds it up with m g 0.15 / x, x the lever of the contact's centre,
    # 0.25 to 0.30 m; the contact force is the contacts' own, not the hinge's reaction
    lift = by[3, parts.index("block")]
    print("gate: lift from the block / m g", (lift / (9.81 * bodies.masses()[3])).tolist())
    mg = 9.81 * bodies.masses()[3]
    assert 0.5 * mg * (1 - 1e-3) < lift[2] < 0.6 * mg and abs(lift[0]) < 1e-2 * mg and abs(lift[1]) < 1e-6 * mg
    np.testing.assert_allclose(np.delete(by[3], parts.index("block"), axis=0), 0.0, atol=1e-6 * mg)
    np.testing.assert_allclose(np.asarray(state["contact_force"])[3], lift, rtol=1e-6)


@ENGINE_2D
def test_a_body_s_contact_time_constant_sets_how_hard_it_lands(engine_2d):
    """The engine alone: two boxes dropped at 1.3 m/s on the floor, one with MuJoCo's default
    contact (time constant 0.02 s) and one five times stiffer (0.004 s): the critically damped
    contact's peak force is its damper's at first touch and the weight, about
    m (2 v / (0.95 tc) + g) (within 3 %: measured 2.1 % and 0.3 %), about five times higher for
    the stiffer one; both come to rest on the floor.
    The soft box's peak is its own although the other lands in the same steps: with one Newton
    iteration of MJX's solver (before ``engine_step``'s unrolled ones) it came out 2.2x too high.
    A time constant under 2 engine steps is refused naming its key."""
    bodies, scene, state, (poses, _, _) = engine_2d
    k = [lay.name for lay in bodies.layouts].index("soft")
    m = float(bodies.masses()[k])
    v = np.abs(poses["soft"]["velocity"][:, 1]).max()                       # at first touch
    peaks = np.asarray(state["peak_contact_force"])[k:k + 2]
    for peak, tc in zip(peaks, (0.02, 0.004)):
        assert peak == pytest.approx(m * (2 * v / (0.95 * tc) + 9.81), rel=0.03)
    assert 4.5 < peaks[1] / peaks[0] < 5.0
    for name in ("soft", "hard"):
        assert abs(poses[name]["origin"][-1, 1] - 0.02) < 2e-4 and abs(poses[name]["velocity"][-1, 1]) < 1e-2
    # booked against what they touched: the floor, and nothing else
    parts = [name for name, _ in bodies.parts]
    floor = parts.index("domain.lower.1")
    by = np.asarray(state["peak_part_contact_force"])[k:k + 2]
    np.testing.assert_allclose(by[:, floor], peaks, rtol=1e-6)
    assert np.all(np.delete(by, floor, axis=1) == 0.0)
    too_short = float_dict(bodies=[{**_dropped()[1], "contact": {"time_constant": 1e-4}}])
    with pytest.raises(ConfigError, match="bodies.0.contact.time_constant"):
        rigid_bodies_for(sphjax.build_scene(sphjax.parse_config(too_short)))


@ENGINE_2D
def test_contact_forces_are_booked_against_what_each_body_touches(engine_2d):
    """The engine alone: a box dropped on a box lying on the floor; at rest the top box is
    held up by the bottom one with its own weight, the bottom one by the floor with both
    weights and pressed down by the top one with the top's (to 1e-4 relative); each body's
    forces by part sum to its contact force; nothing else touches them."""
    bodies, _, state, _ = engine_2d
    names, parts = [lay.name for lay in bodies.layouts], [name for name, _ in bodies.parts]
    g = 9.81 * bodies.masses()
    by = np.asarray(state["part_contact_force"])                       # (R, P, D), the last step
    np.testing.assert_allclose(by.sum(axis=1), np.asarray(state["contact_force"]), rtol=1e-9, atol=1e-9)
    b, t = names.index("base"), names.index("top")
    expect = {(t, "base"): g[t], (b, "domain.lower.1"): g[b] + g[t], (b, "top"): -g[t]}
    for k in (b, t):
        for j, part in enumerate(parts):
            np.testing.assert_allclose(by[k, j], [0.0, expect.get((k, part), 0.0)], rtol=1e-4, atol=1e-6 * g[k],
                                       err_msg=f"{names[k]} from {part}")
    assert parts == ["domain.lower.0", "domain.upper.0", "domain.lower.1", "domain.upper.1", *names]


def _held_pair(box_stl, dx):
    """A 3D tank of still water 0.2 m deep holding two boxes 0.1 x 0.06 x 0.06 m held fast
    (``free: []``) 2 cm under the surface: one given as a box, one read from an STL file (their
    faces between lattice rows)."""
    return {"name": "held3d", "dim": 3, "domain": {"lower": [0.0, 0.0, 0.0], "upper": [0.6, 0.26, 0.26]},
            "fluid": [{"region": {"type": "box", "lower": [0.0, 0.0, 0.0], "upper": [0.6, 0.26, 0.2]},
                       "lattice": "cubic", "initial": {"type": "hydrostatic"}}],
            "bodies": [{"name": "crate", "shape": {"type": "box", "lower": [0.1, 0.1, 0.06], "upper": [0.2, 0.16, 0.12]},
                        "density": 400.0, "free": []},
                       {"name": "hull", "shape": {"type": "mesh", "file": box_stl, "center": [0.45, 0.13, 0.09]},
                        "density": 400.0, "free": []}],
            "particles": {"spacing": dx}, "kernels": {"default": "wendland_c2"},
            "effects": ["gravity", "pressure", "viscosity.artificial", "density_diffusion.fourtakas", "walls", "bodies"],
            "artificial_viscosity": {"alpha": 0.05}, "density_diffusion": {"delta": 0.1},
            "gravity": [0.0, 0.0, -9.81], "solver": {"t_end": 0.25, "frame_interval": 0.05}}


def test_a_mesh_body_is_the_shape_it_was_read_from(meshes, tmp_path):
    """A box read from an STL file is the box: its wall distance, carried by a turned pose, is
    the box's to round-off where a face is nearest and within 0.25 dx at its edges and corners
    (the grid's trilinear interpolation, measured 0.21 dx); its normal there within 0.3 of
    the box's (measured: dot product >= 0.78 at 0-1 dx, 1.0 over faces); its engine mass and
    principal inertia are the box's.  A missing file, an open mesh and a mesh scaled to a
    grid of too many nodes are refused naming the file."""
    from sphjax.bodies.engine import axis_angle_matrix
    from sphjax.effects.walls.geometry import wall_geometry
    dx = 0.01
    raw = _held_pair(meshes["box"], dx)
    raw["fluid"][0]["region"]["upper"] = [0.1, 0.1, 0.05]       # the fill is not what is checked
    scene = sphjax.build_scene(sphjax.parse_config(raw))
    assert scene.config.bodies[1].shape.sdf_spacing == dx       # defaults to the particle spacing
    bodies = rigid_bodies_for(scene)
    np.testing.assert_allclose(bodies.masses(), [400.0 * 0.1 * 0.06 * 0.06] * 2, rtol=1e-6)  # STL: float32
    inertia = [np.sort(bodies.model.body_inertia[lay.mj_body]) for lay in bodies.layouts]
    np.testing.assert_allclose(inertia[1], inertia[0], rtol=1e-6)
    # both posed at the same place, turned 0.7 rad about an oblique axis
    axis = np.array([0.3, 0.5, 0.81]) / np.linalg.norm([0.3, 0.5, 0.81])
    rot = axis_angle_matrix(jnp.asarray(axis), 0.7)
    c = jnp.asarray([0.3, 0.13, 0.15])
    zero = jnp.zeros(3)
    pose = {"origin": c, "rotation": rot, "velocity": zero, "angular_velocity": zero}
    params = initial_params(scene).replace(moving={"crate": pose, "hull": pose})
    half = np.array([0.05, 0.03, 0.03])
    local = np.random.default_rng(0).uniform(-1.0, 1.0, (4000, 3)) * (half + 3 * dx)
    x = np.asarray(c) + local @ np.asarray(rot).T
    d, n = jax.jit(lambda x: wall_geometry(scene, params, x))(jnp.asarray(x, jnp.float32))
    names = [w.name for w in scene.walls]
    d, n = np.asarray(d), np.asarray(n)
    db, dm = d[:, names.index("crate")], d[:, names.index("hull")]
    nb, nm = n[:, names.index("crate")], n[:, names.index("hull")]
    outside = (db > 0) & (db < 3 * dx)
    face = outside & (np.sum(np.abs(local) > half - 1.5 * dx, axis=1) == 1)
    assert face.sum() > 100 and np.abs(dm - db)[face].max() < 1e-3 * dx
    assert np.sum(nm[face] * nb[face], axis=1).min() > 0.999
    assert np.abs(dm - db)[outside].max() < 0.25 * dx
    assert np.sum(nm * nb, axis=1)[outside].min() > 0.7
    # its file must exist and be a closed mesh of a sensible size: each refused naming the file
    import trimesh
    box = trimesh.load(meshes["box"])
    trimesh.Trimesh(box.vertices, box.faces[:-2]).export(tmp_path / "open.stl")
    for file, scale, match in ((tmp_path / "missing.stl", 1.0, "bodies.1.shape.file: mesh file .* does not exist"),
                               (tmp_path / "open.stl", 1.0, "open.stl.*not watertight .*repair: true"),
                               (meshes["box"], 1000.0, "box.stl.*SDF grid .* nodes")):
        bad = {**raw, "bodies": [raw["bodies"][0], {**raw["bodies"][1], "shape": {
            **raw["bodies"][1]["shape"], "file": str(file), "scale": scale}}]}
        with pytest.raises(ConfigError, match=match):
            sphjax.build_scene(sphjax.parse_config(bad))


def test_a_held_body_in_3d_feels_the_water_the_same_as_its_mesh(meshes):
    """Coupled in 3D (dx = 2 cm): two boxes held fast under still water, one a box and one the
    same box read from a mesh, feel the same lift from the water: within 2 % on average over
    the frames after the first and 5 % in each (measured 0.9 % and 0.1-3.1 %), about their buoyancy
    rho g V (within 10 %: each box is 3 dx thick, and the tank's start-up oscillation is not
    settled in 0.25 s); across the tank (y) no force, along it (x) the oscillation's, below
    3 % of the lift (measured 1.8 %)."""
    scene = sphjax.build_scene(sphjax.parse_config(_held_pair(meshes["box"], 0.02)))
    res = sphjax.run(scene)
    f = np.asarray(res.frames["body_force"])[1:]                 # (frames, body, 3)
    buoyancy = 1000.0 * 9.81 * 0.1 * 0.06 * 0.06
    lift = f[..., 2]
    print("lift", lift.tolist(), "buoyancy", buoyancy)
    assert np.abs(lift[:, 1] / lift[:, 0] - 1.0).max() < 0.05
    assert abs(lift[:, 1].mean() / lift[:, 0].mean() - 1.0) < 0.02
    assert np.abs(lift.mean(axis=0) / buoyancy - 1.0).max() < 0.10
    assert np.abs(f[..., 0]).max() < 0.03 * buoyancy and np.abs(f[..., 1]).max() < 1e-3 * buoyancy


def test_compare_reports_a_body_outcome_with_its_spread():
    """``sphjax compare`` of a debris scene: the variant without the seawall drops it from the
    impulse record's parts too (it would be refused otherwise), and each member's body outcome
    (peak contact force, where it ended, ...) is a measure with its spread and significance;
    a position changes by a distance, landward or seaward."""
    from sphjax.post import compare
    conf = sphjax.load_config("debris_2d")
    bare = compare.without(conf, "seawall")
    assert [s.name for s in bare.solids] == ["beach"] and "seawall" not in (bare.impulse.parts or [])
    sphjax.build_scene(bare)                                       # builds: the parts name only walls it has
    scene = sphjax.build_scene(conf)

    def frames(end_x, contact):
        t = np.linspace(0.0, 1.0, 3)
        x = np.stack([np.tile([0.74, 0.02], (3, 1)) + np.outer(t, [end_x - 0.74, 0.0])], 1)
        return {"time": t, "body_origin": x, "body_force": np.full((3, 1, 2), [3.0, 4.0]),
                "body_peak_contact_force": np.full((3, 1), contact), "body_peak_contact_time": np.full((3, 1), 0.5)}
    m = compare.body_measures(scene, frames(1.25, 1700.0))
    assert m == pytest.approx({"body:container:peak_contact_force": 1700.0, "body:container:peak_contact_force_time": 0.5,
                               "body:container:peak_fluid_force": 5.0, "body:container:final_x": 1.25,
                               "body:container:displacement": 0.51})
    members = {"with_seawall": [compare.body_measures(scene, frames(x, c)) for x, c in ((1.25, 1700.0), (1.26, 1500.0))],
               "without_seawall": [compare.body_measures(scene, frames(x, c)) for x, c in ((1.9, 3500.0), (1.95, 3300.0))]}
    text, rows = compare.report("seawall", ("with_seawall", "without_seawall"), members, 2, "beach")
    assert [r["key"].rsplit(":", 1)[1] for r in rows] == ["peak_contact_force", "peak_fluid_force", "final_x", "displacement"]
    assert "the seawall cuts the peak contact force of body container (solids, bodies, domain) by 52.9 %" in text
    assert "the seawall moves the final position of body container along x 67 cm" in text and "seaward" in text
    assert compare.body_measures(sphjax.build_scene(sphjax.load_config("dam_break_2d")), {"time": [0.0]}) == {}
    # by what it touched: the beach's column in the table, the seawall's (with it only) in the
    # line on the seawall itself; the parts nothing touched and the body's own left out
    from sphjax.bodies.mjcf import contact_parts
    bare_scene = sphjax.build_scene(bare)

    def parted(sc, end_x, contact, **peaks):
        names, by = contact_parts(sc), np.zeros((3, 1, len(contact_parts(sc))))
        for part, p in peaks.items():
            by[:, 0, names.index(part)] = p
        return {**frames(end_x, contact), "body_peak_part_contact_force": by}
    assert contact_parts(scene) == ["domain.lower.0", "domain.upper.0", "domain.lower.1", "domain.upper.1",
                                    "beach", "seawall", "container"]
    m = compare.body_measures(scene, parted(scene, 1.25, 1700.0, seawall=1900.0, beach=800.0))
    assert m["body:container:peak_contact_force_from_seawall"] == 1900.0
    assert m["body:container:peak_contact_force_from_beach"] == 800.0
    assert m["body:container:peak_contact_force_from_domain.lower.1"] == 0.0
    assert "body:container:peak_contact_force_from_container" not in m
    members = {"with_seawall": [compare.body_measures(scene, parted(scene, x, c, seawall=w, beach=b))
                                for x, c, w, b in ((1.25, 1700.0, 1900.0, 800.0), (1.26, 1500.0, 1700.0, 600.0))],
               "without_seawall": [compare.body_measures(bare_scene, parted(bare_scene, x, c, beach=c))
                                   for x, c in ((1.9, 3500.0), (1.95, 3300.0))]}
    text, rows = compare.report("seawall", ("with_seawall", "without_seawall"), members, 2, "beach")
    assert [r["key"].rsplit(":", 1)[1] for r in rows] == ["peak_contact_force", "peak_contact_force_from_beach",
                                                         "peak_fluid_force", "final_x", "displacement"]
    assert rows[1]["words"] == "peak contact force of body container from beach"
    assert rows[1]["change"] == pytest.approx(700.0 / 3400.0 - 1.0)
    assert "loads on the seawall itself (with it only): peak contact force of body container on it 1800 ± 1.4e+02 N/m" in text
