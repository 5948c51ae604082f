"""The ``wall_friction`` effect (:mod:`sphjax.effects.friction`): its law of the wall against
an independent root find, the wall stress that a fluid layer feels against the log law,
and gradients against central differences."""
from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import sphjax
from sphjax.observers import impulse
from sphjax.config import ConfigError
from sphjax.effects.friction import E_SMOOTH, KAPPA, friction_velocity

NU = 1.0e-6


@pytest.fixture(autouse=True)
def x64():
    jax.config.update("jax_enable_x64", True)       # switched back after each test by conftest.restore_jax_flags


def _bisect_log_law(u, y, nu, ks):
    """u_tau of u / u_tau = ln(y / (nu / (E u_tau) + ks / 30)) / kappa, by bisection (float64)."""
    def f(ut):
        return ut * math.log(y / (nu / (E_SMOOTH * ut) + ks / 30.0)) / KAPPA - u
    lo, hi = 1e-8, u
    for _ in range(200):
        mid = math.sqrt(lo * hi)
        if f(lo) * f(mid) <= 0.0:
            hi = mid
        else:
            lo = mid
    return math.sqrt(lo * hi)


@pytest.mark.parametrize("u, y, ks", [(1.0, 0.01, 0.0), (4.0, 0.0075, 0.0), (0.3, 0.002, 0.0),
                                      (2.0, 0.01, 1e-3), (2.0, 0.01, 1e-5), (5.0, 0.05, 0.01)])
def test_friction_velocity_solves_the_law_of_the_wall(u, y, ks):
    """Smooth, transitional and fully rough walls, y+ from ~30 to ~1e4: within 1e-5."""
    got = float(friction_velocity(jnp.float64(u), jnp.float64(y), NU, ks))
    want = _bisect_log_law(u, y, NU, ks)
    assert y * want / NU > 11.06
    assert got == pytest.approx(want, rel=1e-5)


def test_friction_velocity_is_the_linear_sublayer_below_y_plus_11():
    u, y = 0.01, 2e-4                               # y+ = y sqrt(nu u / y) / nu ~ 1.4
    for ks in (0.0, 1e-3):                          # smooth and rough walls alike
        got = float(friction_velocity(jnp.float64(u), jnp.float64(y), NU, ks))
        assert got == pytest.approx(math.sqrt(NU * u / y), rel=1e-12)
    # and the two branches meet at y+ = 11.06 (continuous, within the constants' rounding)
    ut = 0.05
    y11 = 11.06 * NU / ut
    lin = math.sqrt(NU * 11.06 * ut / y11)
    log = _bisect_log_law(11.06 * ut, y11, NU, 0.0)
    assert lin == pytest.approx(log, rel=2e-3)


LENGTH = 0.4     # m, the channel's period along x


def _channel(spacing, lattice="square", ks=1e-3, depth=0.12, effects=("walls", "wall_friction"), height=0.4,
             **extra):
    """A fluid layer on the floor of a channel periodic along x, with the wall_friction effect
    (``extra``: further config sections)."""
    raw = {"name": "friction_channel", "dim": 2, "dtype": "float64",
           "domain": {"lower": [0.0, 0.0], "upper": [LENGTH, height], "periodic": [True, False]},
           "fluid": [{"region": {"type": "box", "lower": [0.0, 0.0], "upper": [LENGTH, depth]},
                      "lattice": lattice}],
           "particles": {"spacing": spacing, "hdx": 1.3}, "material": {"rest_density": 1000.0},
           "eos": {"max_speed": 2.0},
           "effects": list(effects), "wall_friction": {"roughness": ks},
           "solver": {"t_end": 0.01, "frame_interval": 0.01}, **extra}
    return sphjax.build_scene(sphjax.parse_config(raw, source="test_friction"))


@pytest.mark.parametrize("spacing, lattice, rtol", [(0.02, "square", 1e-3), (0.01, "square", 1e-3),
                                                    (0.015, "hex", 0.03)])
def test_the_floor_takes_the_log_law_stress_at_any_resolution(spacing, lattice, rtol):
    """A layer with the log-law profile u(y) = (u_tau / kappa) ln(y / y0) of a rough floor
    (y0 = nu / (E u_tau) + k_s / 30) loses x-momentum at rho u_tau^2 per unit floor length, the wall stress, whatever dx:
    exactly (to the tables' interpolation) on the square lattice that the layer weight is
    normalised on, within 3 % on a hexagonal one."""
    ks, u_tau = 1e-3, 0.08
    scene = _channel(spacing, lattice, ks)
    sim = sphjax.build(scene)
    params, state, nbrs = sim.init()
    y = state.position[:, 1]
    y0 = NU / (E_SMOOTH * u_tau) + ks / 30.0
    u = u_tau / KAPPA * jnp.log(jnp.maximum(y, 1e-9) / y0)
    vel = jnp.stack([u, jnp.zeros_like(u)], -1)
    acc, _, _, _ = jax.jit(sim.rates_fn)(params, state.position, vel, state.density, state.mass, nbrs)
    force_x = float(jnp.sum(state.mass * acc[:, 0]))
    assert force_x == pytest.approx(-1000.0 * u_tau**2 * LENGTH, rel=rtol)
    # the stress acts against the flow and along the wall only: no normal force from it
    base = sphjax.build(_channel(spacing, lattice, ks, effects=("walls",)))
    acc0, _, _, _ = jax.jit(base.rates_fn)(params, state.position, vel, state.density, state.mass, nbrs)
    np.testing.assert_allclose(np.asarray(acc[:, 1]), np.asarray(acc0[:, 1]), atol=1e-9)
    assert float(jnp.max(acc[:, 0] - acc0[:, 0])) <= 0.0


def _impulse_channel(spacing, effects):
    """The channel of :func:`_channel` with gravity, pressure and the impulse record (the floor
    as the shore, the lid as part ``other``)."""
    return _channel(spacing, depth=0.1, height=0.2, effects=effects, gravity=[0.0, -9.81],
                    impulse={"shore": "domain.lower.1"}, solver={"t_end": 0.02, "frame_interval": 0.02})


def test_the_impulse_record_holds_the_friction_and_balances_the_fluids_momentum():
    """With wall_friction the record takes the shear's reaction: over a rollout of a sheared
    layer the fluid's loss of x-momentum equals the x-impulse recorded on the walls, to
    round-off (the pair forces conserve momentum and the floor's normal terms have no x part;
    the record sums each step's end-of-step force, the kick-drift-kick's velocity the half
    kicks, so the two differ by dt/2 (F_0 - F_n), which is added).  The bins' normal impulse,
    which the design losses read, is the same as without friction."""
    effects = ["gravity", "pressure", "walls", "wall_friction", "impulse"]
    scene = _impulse_channel(0.02, effects)
    sim = sphjax.build(scene)
    params, state, nbrs = sim.init()
    y = state.position[:, 1]
    u = 0.08 / KAPPA * jnp.log(jnp.maximum(y, 1e-9) / (NU / (E_SMOOTH * 0.08) + 1e-3 / 30.0))
    state = state.replace(velocity=jnp.stack([u, jnp.zeros_like(u)], -1))

    def momentum_and_record(sim, state):
        start = sim.prime_fn(params, state, nbrs)
        end, _, records = jax.jit(sim.frame_fn)(params, start, nbrs, sim.init_records())
        assert int(end.status) == 0
        px = lambda st: float(jnp.sum(st.mass * st.velocity[:, 0]))
        fx = lambda st: float(jnp.sum(st.mass * st.acceleration[:, 0]))
        return px(start) - px(end), 0.5 * scene.dt * (fx(start) - fx(end)), records["impulse"]

    lost, offset, records = momentum_and_record(sim, state)
    assert float(jnp.sum(records["total_impulse"][:, 0])) == pytest.approx(lost + offset, rel=1e-9)
    shore = impulse.part_index(scene, "domain.lower.1")
    assert float(records["total_impulse"][shore, 0]) == pytest.approx(lost + offset, rel=1e-9)
    # without friction the record balances too (the floor's tangential pressure continuation,
    # on the shearing lattice, takes some x-momentum), and friction's share is about its
    # stress rho u_tau^2 over the floor's length and the rollout
    plain = sphjax.build(_impulse_channel(0.02, [e for e in effects if e != "wall_friction"]))
    lost0, offset0, records0 = momentum_and_record(plain, state)
    assert float(jnp.sum(records0["total_impulse"][:, 0])) == pytest.approx(lost0 + offset0, rel=1e-9)
    t_end = scene.n_frames * scene.steps_per_frame * scene.dt
    assert lost - lost0 == pytest.approx(1000.0 * 0.08**2 * LENGTH * t_end, rel=0.05)
    # the floor's normal impulse is the same with and without the shear
    np.testing.assert_allclose(np.asarray(records["normal_impulse"][shore]),
                               np.asarray(records0["normal_impulse"][shore]), rtol=1e-3, atol=1e-9)


def test_friction_gradients_match_central_differences_and_are_finite_at_rest():
    """d(sum_i a_i . w)/d(velocity) by reverse mode against central differences, and finite
    (no NaN from |u_t| or the logarithm) for particles at rest."""
    scene = _channel(0.05, ks=0.0)
    sim = sphjax.build(scene)
    params, state, nbrs = sim.init()
    rng = np.random.default_rng(0)
    w = jnp.asarray(rng.normal(size=state.position.shape))

    @jax.jit
    def objective(vel):
        fields = {"position": state.position, "velocity": vel, "density": state.density,
                  "pressure": scene.eos.pressure(state.density), "mass": state.mass}
        terms = sim.wall_terms(params, fields)          # the channel's only wall terms are friction's
        return jnp.sum(terms.acceleration_total() * w)

    vel = jnp.asarray(rng.normal(scale=0.5, size=state.position.shape))
    grad = jax.jit(jax.grad(objective))
    g = grad(vel)
    near = np.nonzero(np.asarray(state.position[:, 1]) < scene.smoothing_length)[0]   # in the layer weight
    for k in rng.choice(near, 6, replace=False) * 2:          # the x components: along the floor
        e = jnp.zeros(vel.size).at[k].set(1e-6).reshape(vel.shape)
        fd = (objective(vel + e) - objective(vel - e)) / 2e-6
        assert abs(float(fd)) > 1e-5
        assert float(g.reshape(-1)[k]) == pytest.approx(float(fd), rel=1e-5)
    g0 = grad(jnp.zeros_like(vel))
    assert bool(jnp.all(jnp.isfinite(g0)))


def test_wall_friction_needs_the_walls_effect():
    raw = {"name": "x", "dim": 2, "domain": {"lower": [0, 0], "upper": [1, 1]},
           "fluid": [{"region": {"type": "box", "lower": [0, 0], "upper": [1, 0.5]}}],
           "particles": {"spacing": 0.1}, "effects": ["gravity", "wall_friction"],
           "solver": {"t_end": 0.1, "frame_interval": 0.05}}
    with pytest.raises(ConfigError, match="wall_friction.*walls"):
        sphjax.parse_config(raw)
