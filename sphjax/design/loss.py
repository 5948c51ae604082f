"""The design objective: the shore impulse of a whole rollout as a pure, differentiable
function of the params, with the fluid that the structure displaces removed smoothly
through the particle masses, optionally averaged over an ensemble of jittered rollouts.

Free-surface SPH is chaotic, so the gradient of one long rollout is noisy
(docs/design-gradients.md).  The loss can be averaged over ``members`` rollouts whose
initial particle positions are jittered by ``sigma`` lattice spacings (common random
numbers, fixed across iterations, so the smoothed objective is deterministic), vmapped in
one compiled call.
"""
from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from sphjax.config import parse_config
from sphjax.geometry.shapes import shape_sdf
from sphjax.observers import impulse
from sphjax.parallel import map_members
from sphjax.scene import Scene, build_scene
from sphjax.simulate import build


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
    kind = next(b for b in scene.walls if b.name == structure).kind
    p = params.solids[structure]
    d = jax.vmap(lambda x: shape_sdf(kind, x, p))(position)
    t = jnp.clip((d - 0.25 * scene.spacing) / (0.5 * scene.spacing), 0.0, 1.0)
    return mass * t * t * (3.0 - 2.0 * t)


def _cut_gradient(state, cut):
    """The state with the gradient through its dynamic fields (position, velocity,
    density and their rates) stopped where ``cut`` (a traced bool) holds.  The masses
    (a direct function of the design through :func:`displaced_mass`) and the running
    records keep theirs, so the impulse accumulated after the cut still reaches the
    parameters through the walls and the masses, and the impulse before it is kept."""
    def cut_(x):
        return jnp.where(cut, jax.lax.stop_gradient(x), x)
    return state.replace(position=cut_(state.position), velocity=cut_(state.velocity), density=cut_(state.density),
                         acceleration=cut_(state.acceleration), density_rate=cut_(state.density_rate),
                         bodies=jax.tree.map(cut_, state.bodies))


def loss_fn(scene: Scene, kind: str = "total", part: str | None = None, structure: str | None = None,
            members: int = 1, sigma: float = 0.0, seed: int = 0, capacity_factor: float | None = None,
            with_status: bool = False, truncate: int | None = None, mesh=None):
    """A pure ``params -> loss`` (shore impulse in N s, or N s per metre in 2D) of a whole
    rollout of ``scene`` to its end time.

    Args:
      scene: a scene that lists the ``impulse`` effect.
      kind, part: see :func:`sphjax.observers.impulse.shore_impulse`.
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
      mesh: a :func:`sphjax.parallel.members_mesh`: the ensemble members are spread over its
        devices (the same loss, gathered before the mean); None: vmapped on one device.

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
    # every particle's wall terms: the rollout is one function whose sticky status cannot tell
    # an overflow of the room near the walls (made for the initial design) from what follows it
    nbrs0 = nbrs0.replace(wall_index=None, wall_count=None)
    records0 = sim.init_records()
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
            x, v = sim._constrain(sim.with_bodies(sim.at_time(params, st.time), st.bodies), x, v)
            st = st.replace(position=jnp.where((st.mass > 0)[:, None], x, st.position))
        st = sim.prime_fn(params, st, nbrs0)

        def body(c, i):
            s_, nb, rec = c
            if truncate:            # static: an untruncated rollout never traces the cut
                s_ = _cut_gradient(s_, (i > 0) & (i % truncate == 0))
            return sim.frame_fn(params, s_, nb, rec), None
        (st, _, rec), _ = jax.lax.scan(body, (st, nbrs0, records0), jnp.arange(n_frames))
        return st, rec["impulse"]

    def one_loss(params, offset):
        st, rec = one(params, offset)
        return impulse.shore_impulse(scene, rec, kind, part), st.status

    def with_jitter(params, offsets):
        """The loss with explicit initial-position offsets: ``offsets`` (M, N, D) in m (one
        rollout per member, averaged) or None (the plain rollout).  Jitting this once
        serves every draw of the same size."""
        if offsets is None:
            loss, status = one_loss(params, None)
        else:
            losses, statuses = map_members(lambda o: one_loss(params, o), mesh)(
                jnp.asarray(offsets, state0.position.dtype))
            loss, status = jnp.mean(losses), jax.lax.reduce(statuses, np.int32(0), jax.lax.bitwise_or, (0,))
        return (loss, status) if with_status else loss

    def f(params):
        return with_jitter(params, jitter)
    f.with_jitter = with_jitter
    f.draw_offsets = draw_offsets
    f.scene = scene
    f.simulation = sim
    f.final_state = lambda params: one(params, None)      # the plain rollout's (last state, impulse record)
    return f
