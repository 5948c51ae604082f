"""Builds the pure step function from a scene's effect list and rolls it out with
nested lax.scan (frames x steps), checkpointed so reverse-mode memory grows with frames.

``sim = build(scene)`` gives :class:`Simulation`, whose functions close over the static
scene only: ``step_fn(params, state, nbrs) -> (state, nbrs, record)``, ``frame_fn`` and
``rollout_fn`` over ``(params, state, nbrs, records)``, all pure and jittable.
"""
from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np

from sphjax.bodies import rigid_bodies_for
from sphjax.effects import effects_for
from sphjax.effects.walls.geometry import wall_geometry
from sphjax.integrate import CFL_MAX, courant_number, kick, kick_drift, predict
from sphjax.neighbors import Neighbours, NeighbourSystem
from sphjax.observers import Observation, observers_for
from sphjax.params import Params
from sphjax.rates import RateModel
from sphjax.scene import Scene
from sphjax.state import ParticleState, Status, mark_status, permute
from sphjax.xla import enable_dtype, jit

# room for the particles near the walls over their count at allocation (a dam break's count
# grows 2.5x as it spreads, and re-allocates once; a wave on a beach's 1.15x)
WALL_HEADROOM = 1.5
# with room for more than this share of the particles, the walls' terms are evaluated for all
# (gathering and scattering them back costs more: the 2D beach, 53 %, stepped 0.88x as fast)
CULL_MOST = 0.4


@dataclasses.dataclass(frozen=True, eq=False)
class Simulation:
    """Pure functions for one scene; build with :func:`build`.

    ``step_fn(params, state, nbrs) -> (state, nbrs, record)`` advances one dt (``record``:
    each observer's record of that step); ``frame_fn(params, state, nbrs, records) ->
    (state, nbrs, records)`` advances one output frame, accumulating the observers' records
    (storage is reordered by cell at every neighbour rebuild); ``rollout_fn(params, state,
    nbrs, records, n_frames) -> (state, nbrs, records, frames)`` scans frames and returns the
    stacked frame records.  All are pure and jittable; params are never closed over.

    Attributes:
      scene: the static scene.  neighbours: the :class:`NeighbourSystem`.
      effects: the effects the step is composed of; observers: what it records.
      freeze_massless: particles of zero mass stay where they are (a design study's fluid
        displaced by the structure: it sits inside the solid, carries nothing and is not
        checked).
      bodies: the rigid bodies (:class:`sphjax.bodies.RigidBodies`) of a scene that lists
        the ``bodies`` effect, else None.
    """

    scene: Scene
    neighbours: NeighbourSystem
    effects: tuple
    observers: tuple = ()
    freeze_massless: bool = False
    bodies: object = None

    @property
    def rates(self) -> RateModel:
        """The rate evaluation (:class:`sphjax.rates.RateModel`), with this simulation's walls."""
        return RateModel(self.scene, self.effects, self.neighbours, self.walls_fn)

    # ------------------------------------------------------------ set-up (host)
    def jit(self, fn, **kwargs):
        """``jax.jit(fn, **kwargs)`` with this backend's compiler options (:func:`sphjax.jit`)."""
        return jit(fn, **kwargs)

    def initial_state(self) -> ParticleState:
        """The scene's particles at t = 0 (rates not yet evaluated), in cell order: built and
        sorted on the host in numpy, then put on the device in one transfer."""
        s = self.scene
        enable_dtype(s.dtype)
        dt = np.dtype(s.dtype)
        n = s.n_particles
        x = np.asarray(s.initial_position, dt)
        i32 = np.int32
        state = ParticleState(
            position=x, velocity=np.asarray(s.initial_velocity, dt),
            density=np.asarray(s.initial_density, dt), mass=np.full((n,), s.mass, dt),
            acceleration=np.zeros_like(x), density_rate=np.zeros((n,), dt),
            particle_id=np.arange(n, dtype=i32), time=np.zeros((), dt),
            step=np.zeros((), i32), status=np.zeros((), i32),
            bad_step=np.full((), -1, i32), bad_particle=np.full((), -1, i32),
            bad_status=np.zeros((), i32),
            bodies={} if self.bodies is None else self.bodies.init_state(dt))
        if s.config.neighbours.reorder:
            state = permute(state, self.neighbours.cells.host_order(x))
        return jax.device_put(state)

    def init(self, params=None, capacity_factor=None):
        """Initial (params, state, nbrs) on the host: the scene's params (or ``params``), its
        particles with the rates evaluated, and a neighbour list allocated for them."""
        s = self.scene
        params = s.initial_params() if params is None else params
        state = self.initial_state()
        nbrs = self.allocate(params, state, capacity_factor)
        state = self.jit(self.prime_fn)(params, state, nbrs)
        return params, state, nbrs

    def allocate(self, params, state, capacity_factor=None, wall_count: int = 0) -> Neighbours:
        """A neighbour list for ``state`` (:meth:`NeighbourSystem.allocate`), with room for the
        particles near the walls (``wall_index``; :meth:`wall_room`), at least ``wall_count``
        of them (the count an overflowed list recorded)."""
        nbrs = self.neighbours.allocate(state.position, capacity_factor, volume=self.scene.volume)
        room = self.wall_room(params, state, wall_count)
        if not room:
            return nbrs
        return self.jit(self._first_wall_index, static_argnums=3)(params, state, nbrs, room)

    def _first_wall_index(self, params, state, nbrs, room: int):
        params = self.with_bodies(self.at_time(params, state.time), state.bodies)
        nbrs = nbrs.replace(wall_index=jnp.zeros(room, jnp.int32), wall_count=jnp.zeros((), jnp.int32))
        return self.refresh_wall_index(params, state.position, nbrs, force=True)

    def near_wall_count(self, params, state):
        """How many particles are within the cutoff plus :attr:`wall_margin` of some wall body
        at ``state``, () int32."""
        params = self.with_bodies(self.at_time(params, state.time), state.bodies)
        return self.rates.near_walls(self.walls_fn(params, state.position), 1, self.wall_margin)[1]

    @property
    def wall_margin(self) -> float:
        """How far beyond the cutoff the wall index reaches, m: half the skin (the most a
        particle moves between rebuilds) where walls move (the index is re-made when a particle
        within the cutoff is missing from it); where they are fixed it is only re-made at a
        rebuild, so the margin is sqrt(D) half skins: a distance interpolated on a grid (the
        coasts' and meshes' SDFs) changes by at most sqrt(D) times a move."""
        half = 0.5 * self.neighbours.skin
        return half if self.walls_move else math.sqrt(self.scene.dim) * half

    def wall_room(self, params, state, wall_count: int = 0) -> int:
        """How many particles the walls' terms are evaluated for: WALL_HEADROOM x those near a
        wall at ``state`` (:meth:`near_wall_count`, or ``wall_count`` if more) plus 2 % of N
        plus 8; 0 (every particle) without walls, with ``walls.cull: false`` or where that would
        be more than CULL_MOST of them."""
        s = self.scene
        if not s.walls or not s.config.walls.cull:
            return 0
        count = max(int(self.jit(self.near_wall_count)(params, state)), int(wall_count))
        room = int(math.ceil(WALL_HEADROOM * count + 0.02 * s.n_particles)) + 8
        return 0 if room >= CULL_MOST * s.n_particles else room

    def refresh_wall_index(self, params, position, nbrs: Neighbours, force=False) -> Neighbours:
        """``nbrs`` with its ``wall_index`` made again from ``position`` where ``force`` (at a
        rebuild, which reorders the storage) or where a particle within the cutoff of a wall
        is not in it (a wall moved); the index holds the particles within the cutoff plus
        :attr:`wall_margin`, so that between rebuilds (each particle moving under half the
        skin) a fixed wall's particles stay in it.  More of them than it has room for flags ``overflow``
        (the host re-allocates and re-runs).  Where no wall moves (no wavemaker, no bodies),
        the walls' geometry is evaluated only when the index is made."""
        if nbrs.wall_index is None:
            return nbrs
        n = position.shape[0]
        index = nbrs.wall_index
        if self.walls_move:
            walls = self.walls_fn(params, position)
            near = jnp.min(walls[0], axis=1) < self.scene.cutoff
            member = jnp.zeros(n, bool).at[index].set(True, mode="drop")
            stale = jnp.any(near & ~member)
        else:           # fixed walls: a particle listed at the rebuild stays listed until the next
            walls, stale = None, jnp.zeros((), bool)
        if not isinstance(force, bool):
            stale = stale | force
        elif force:
            stale = jnp.ones((), bool)

        def remake(_):
            w = walls if walls is not None else self.walls_fn(params, position)
            idx, count = self.rates.near_walls(w, index.shape[0], self.wall_margin)
            return idx, jnp.maximum(nbrs.wall_count, count.astype(jnp.int32))

        index, count = jax.lax.cond(stale, remake, lambda _: (index, nbrs.wall_count), None)
        return nbrs.replace(wall_index=index, wall_count=count, overflow=nbrs.overflow | (count > index.shape[0]))

    def init_records(self, dtype=None) -> dict:
        """The observers' zeroed running records, {name: record} (empty without observers)."""
        dt = jnp.dtype(dtype or self.scene.dtype)
        return {obs.name: obs.init(self.scene.n_particles, dt) for obs in self.observers}

    def prime_fn(self, params, state, nbrs):
        """Evaluate the rates at the initial state (so the first kick has them); the walls'
        terms for every particle (the list's room near the walls may be too small for this
        state: its first step then flags the overflow)."""
        params = self.with_bodies(self.at_time(params, state.time), state.bodies)
        nbrs = nbrs.replace(wall_index=None)
        acc, drho, rho, _, aux = self.rates_fn(params, state.position, state.velocity, state.density,
                                               state.mass, nbrs, with_aux=True)
        if self.freeze_massless:
            acc = jnp.where((state.mass > 0)[:, None], acc, 0.0)
            drho = jnp.where(state.mass > 0, drho, 0.0)
        bodies = state.bodies
        if self.bodies is not None:
            bodies = {**bodies, **self.bodies.reaction(params, aux, state.position, state.mass)}
        return state.replace(acceleration=acc, density_rate=drho, density=rho, bodies=bodies)

    # ------------------------------------------------------------ physics
    def at_time(self, params: Params, time) -> Params:
        """``params`` with the state of moving walls at ``time`` (s) in ``params.moving``: each
        effect's kinematics (the piston wavemaker's paddle); unchanged in scenes without one."""
        moving = {}
        for eff in self.effects:
            with jax.named_scope(f"effect.{eff.name}"):
                moving.update(eff.kinematics(time))
        return params.replace(moving={**params.moving, **moving}) if moving else params

    def with_bodies(self, params: Params, bodies: dict) -> Params:
        """``params`` with the rigid bodies' poses (from their state ``bodies``) in
        ``params.moving``, where their walls read them; unchanged in scenes without bodies."""
        if self.bodies is None:
            return params
        return params.replace(moving={**params.moving, **self.bodies.poses(bodies)})

    def walls_fn(self, params, position):
        """Distance (N, B) and normal (N, B, D) of every wall body at ``position``."""
        return wall_geometry(self.scene, params, position)

    @property
    def walls_move(self) -> bool:
        """Whether some wall moves during a run: a body, or an effect's moving wall (its
        ``kinematics``, e.g. the piston wavemaker's paddle)."""
        from sphjax.effects.base import Effect
        return self.bodies is not None or any(type(e).kinematics is not Effect.kinematics for e in self.effects)

    def rates_fn(self, params, position, velocity, density, mass, nbrs, with_aux: bool = False):
        """Acceleration (N, D), density rate (N,), density and pressure (N,) at one state
        (:class:`sphjax.rates.RateModel`); with ``with_aux`` also its by-products."""
        return self.rates(params, position, velocity, density, mass, nbrs, with_aux=with_aux)

    def wall_terms(self, params, fields):
        """Every effect's per-body wall terms at ``fields`` (:meth:`RateModel.wall_terms`)."""
        return self.rates.wall_terms(params, fields)

    # ------------------------------------------------------------ stepping
    def _wrap(self, position):
        s = self.scene
        per = np.asarray(s.periodic)
        if not per.any():
            return position
        lo = jnp.asarray(s.lower, position.dtype)
        size = jnp.asarray(np.asarray(s.upper) - np.asarray(s.lower), position.dtype)
        return jnp.where(jnp.asarray(per), lo + jnp.mod(position - lo, size), position)

    def _constrain(self, params, x, v, index=None):
        """The effects' constraints (the walls push particles out of them).  ``index``: a
        neighbour list's ``wall_index``; where no wall moves, only its particles are
        constrained (every other one is farther than the cutoff from every wall)."""
        if index is not None and not self.walls_move:
            take = jnp.minimum(index, x.shape[0] - 1)
            xs, vs = self._constrain(params, x[take], v[take])
            return x.at[index].set(xs, mode="drop"), v.at[index].set(vs, mode="drop")
        for eff in self.effects:
            with jax.named_scope(f"effect.{eff.name}"):
                x, v = eff.constrain(self.scene, params, x, v, lambda p: self.walls_fn(params, p))
        return x, v

    def step_fn(self, params, state: ParticleState, nbrs: Neighbours):
        """One kick-drift-kick step of size scene.dt; returns (state, nbrs, record), the record
        being {observer name: what it recorded of this step}."""
        s = self.scene
        dt = jnp.asarray(s.dt, state.position.dtype)
        evolve = s.density_method == "continuity"
        with jax.named_scope("integrate"):
            x, v_half, rho_half = kick_drift(state.position, state.velocity, state.density,
                                             state.acceleration, state.density_rate, dt, evolve)
            x = self._wrap(x)
        # everything below is evaluated at the end of the step: moving walls stand there,
        # and the bodies, moved one dt by the engine under the fluid's last force on them
        bodies = state.bodies
        if self.bodies is not None:
            with jax.named_scope("effect.bodies"):
                bodies = self.bodies.advance(bodies, state.time)
        params = self.with_bodies(self.at_time(params, (state.step + 1).astype(dt.dtype) * dt), bodies)
        x, v_half = self._constrain(params, x, v_half, nbrs.wall_index)
        if self.freeze_massless:
            active = (state.mass > 0)[:, None]
            x, v_half = jnp.where(active, x, state.position), jnp.where(active, v_half, 0.0)
        # a rebuild of the neighbour list also permutes the particles into cell order
        with jax.named_scope("neighbours"):
            rebuilds = nbrs.rebuilds
            mid, nbrs = self.neighbours.update(state.replace(position=x, velocity=v_half, density=rho_half), nbrs)
            nbrs = self.refresh_wall_index(params, mid.position, nbrs, force=nbrs.rebuilds != rebuilds)
        x, v_half, rho_half = mid.position, mid.velocity, mid.density
        with jax.named_scope("integrate"):
            v_pred, rho_pred = predict(v_half, rho_half, mid.acceleration, mid.density_rate, dt, evolve)
        with jax.named_scope("rates"):
            acc, drho, rho_eval, p_eval, aux = self.rates_fn(params, x, v_pred, rho_pred, mid.mass, nbrs,
                                                             with_aux=True)
        if self.freeze_massless:
            acc = jnp.where((mid.mass > 0)[:, None], acc, 0.0)
            drho = jnp.where(mid.mass > 0, drho, 0.0)
        with jax.named_scope("integrate"):
            v, rho = kick(v_half, rho_half, acc, drho, dt, evolve)
        if not evolve:
            rho = rho_eval
        elif not s.eos.allow_tension:
            # no tension: below rho0 the density carries no pressure, and left free it can
            # drift without bound (even below zero) on splashed particles
            rho = jnp.maximum(rho, jnp.asarray(s.eos.rest_density, rho.dtype))
        if self.bodies is not None:
            with jax.named_scope("effect.bodies"):
                bodies = {**bodies, **self.bodies.reaction(params, aux, x, mid.mass)}
        new = mid.replace(position=x, velocity=v, density=rho, acceleration=acc, density_rate=drho,
                          time=(mid.step + 1).astype(dt.dtype) * dt, step=mid.step + 1, bodies=bodies)
        record = {}
        if self.observers:
            obs = Observation(scene=s, params=params, position=x, mass=mid.mass, pressure=p_eval,
                              particle_id=mid.particle_id, rates=aux, time=new.time, dt=dt, velocity=v)
            for observer in self.observers:
                with jax.named_scope(f"effect.{observer.name}"):
                    record[observer.name] = (observer.observe(obs), obs)
        if any(eff.shifts for eff in self.effects):
            with jax.named_scope("effect.shifting"):
                new = self.shift_fn(params, new, nbrs)
        with jax.named_scope("status"):
            new = self.check(params, new, nbrs)
        return new, nbrs, record

    def accumulate(self, records, record):
        """The running ``records`` with one step's ``record`` (from :meth:`step_fn`) added."""
        out = dict(records)
        for observer in self.observers:
            with jax.named_scope(f"effect.{observer.name}"):
                step, obs = record[observer.name]
                out[observer.name] = observer.accumulate(records[observer.name], step, obs)
        return out

    def shift_fn(self, params, state, nbrs):
        """Apply the shifting effects' position updates after a step.

        Each shifting effect gives per-pair terms (``shift_pair``, reduced like the
        rates) and per-particle terms against the walls (``shift_wall``); their sum is
        capped by the effect's ``shift_limit``, wrapped through periodic boundaries and
        passed through the wall constraints, so a shift can never carry a particle into a
        solid.  The neighbour list stays valid: the skin check sees the shifted positions.
        """
        s = self.scene
        rates = self.rates
        n = state.position.shape[0]
        x = state.position
        fields = {"position": x, "velocity": state.velocity, "density": state.density, "mass": state.mass}
        shifting = tuple(eff for eff in self.effects if eff.shifts)
        wctx = None
        if s.walls:       # the ghosts' share: a wall context with the tables the shifting effects read
            wctx = RateModel(s, shifting, self.neighbours, self.walls_fn).wall_context(params, fields,
                                                                                      self.walls_fn(params, x))
        contexts = rates.pair_contexts(params, fields, nbrs)
        for eff in shifting:
            total = jnp.zeros_like(x) if wctx is None else eff.shift_wall(wctx)
            for pairs, ctx in contexts:
                total = total + rates.reduce(pairs, [eff.shift_pair(ctx)], n, (s.dim,))
            x = x + eff.shift_limit(s, total)
        x = self._wrap(x)
        x, v = self._constrain(params, x, state.velocity)
        return state.replace(position=x, velocity=v)

    def check(self, params, state, nbrs):
        """Update the status bitmask: NaN, overflow, outside the domain, inside a solid, CFL."""
        s = self.scene
        finite = (jnp.all(jnp.isfinite(state.position), axis=1) & jnp.all(jnp.isfinite(state.velocity), axis=1)
                  & jnp.isfinite(state.density))
        checks = [(Status.NAN, ~finite, jnp.where(finite, 0.0, jnp.inf)),
                  (Status.NEIGHBOUR_OVERFLOW, jnp.broadcast_to(nbrs.overflow, finite.shape), None)]
        if self.bodies is not None:       # a body's non-finite pose or velocity stops the run too
            bad = ~(jnp.all(jnp.isfinite(state.bodies["qpos"])) & jnp.all(jnp.isfinite(state.bodies["qvel"])))
            checks.append((Status.NAN, jnp.broadcast_to(bad, finite.shape), None))
        walled = ~np.asarray(s.periodic)
        if walled.any():
            lo = jnp.asarray(s.lower, state.position.dtype)
            hi = jnp.asarray(s.upper, state.position.dtype)
            out = jnp.any(((state.position < lo) | (state.position > hi)) & jnp.asarray(walled), axis=1)
            checks.append((Status.OUTSIDE_DOMAIN, out, None))
        solids = [k for k, b in enumerate(s.walls) if b.kind != "plane"]
        if solids:
            index = nbrs.wall_index if not self.walls_move else None
            x = state.position if index is None else state.position[jnp.minimum(index, state.position.shape[0] - 1)]
            d, _ = self.walls_fn(params, x)
            inside = jnp.any(d[:, jnp.asarray(solids)] < -0.01 * s.spacing, axis=1)
            if index is not None:        # the unlisted particles are beyond the cutoff of every wall
                inside = jnp.zeros(state.position.shape[0], bool).at[index].set(inside, mode="drop")
            if self.freeze_massless:
                inside = inside & (state.mass > 0)
            checks.append((Status.INSIDE_SOLID, inside, None))
        speed = jnp.sqrt(jnp.sum(state.velocity**2, axis=1))
        cfl = courant_number(s.dt, s.smoothing_length, s.sound_speed, speed)
        checks.append((Status.CFL_VIOLATED, cfl > 2.0 * CFL_MAX, cfl))
        return mark_status(state, checks)

    def neighbour_count(self, params, state, nbrs):
        """Neighbours within the kernel support of each particle, (N,) int32 (storage order)."""
        n = state.position.shape[0]
        count = jnp.zeros(n, jnp.int32)
        rates = self.rates
        for pairs, ctx in rates.pair_contexts(params, {"position": state.position}, nbrs):
            inside = (ctx.mask & (ctx.r < self.scene.cutoff)).astype(jnp.int32)
            count = count + rates.reduce(pairs, [(inside, inside)], n, ())
        return count

    def frame_record(self, params, state, nbrs):
        """Per-frame output in original particle order."""
        pid = state.particle_id
        unperm = lambda a: jnp.zeros_like(a).at[pid].set(a)
        out = {
            "position": unperm(state.position), "velocity": unperm(state.velocity),
            "density": unperm(state.density), "pressure": unperm(self.scene.eos.pressure(state.density)),
            "neighbour_count": unperm(self.neighbour_count(params, state, nbrs)),
            "time": state.time, "status": state.status,
        }
        if self.bodies is not None:
            out.update(self.bodies.frame_record(state.bodies))
        return out

    def frame_fn(self, params, state, nbrs, records):
        """Advance scene.steps_per_frame steps (storage is reordered by cell at every
        neighbour rebuild inside the steps), accumulating the observers' ``records``.

        ``solver.checkpoint`` sets what reverse mode rematerialises (measured costs:
        docs/design-gradients.md; the config spells ``true`` / ``false`` as ``nested`` /
        ``none``).  ``nested``: the frame and each step inside it, so the backward pass
        stores one carry per frame plus, while it replays a frame, one carry per step of
        that frame, instead of every intermediate of every step; each step runs three times
        forward (rollout, frame replay, step replay) and once backward.  ``steps``: each
        step only, so one carry per step of the whole rollout is stored (memory grows with
        the step count) and each step runs forward twice.  ``frames``: the frame only, so a
        replayed frame keeps its steps' intermediates (memory grows with steps_per_frame x
        the step's residuals).  ``none``: nothing (every intermediate of every step is
        stored).
        """
        s = self.scene
        ckpt = s.config.solver.checkpoint

        def one_step(p, st, nb, rec):
            st, nb, step_record = self.step_fn(p, st, nb)
            return st, nb, self.accumulate(rec, step_record)

        step = jax.checkpoint(one_step) if ckpt in ("nested", "steps") else one_step

        def steps(carry):
            def body(c, _):
                return step(params, *c), None
            carry, _ = jax.lax.scan(body, carry, None, length=s.steps_per_frame)
            return carry

        run = jax.checkpoint(steps) if ckpt in ("nested", "frames") else steps
        return run((state, nbrs, records))

    def rollout_fn(self, params, state, nbrs, records, n_frames: int, active=None):
        """Advance n_frames frames; returns (state, nbrs, records, frames) with frames stacked
        on a leading time axis (the state *after* each frame).

        ``active`` (an int, may be traced): advance only the first ``active`` of the
        ``n_frames`` frames; the carry passes through the others unchanged and their frame
        records are zeros.  One compiled program of ``n_frames`` frames then also runs a
        shorter last chunk (the driver's use), instead of a second compile.
        """
        return masked_scan(lambda c: self.frame_fn(params, *c), lambda c: self.frame_record(params, c[0], c[1]),
                           (state, nbrs, records), n_frames, active)


def masked_scan(frame, record, carry, n_frames: int, active=None):
    """Run ``frame`` (carry -> carry) ``n_frames`` times, stacking ``record(carry)`` after each;
    returns (*carry, records).  With ``active`` (may be traced), only the first ``active``
    frames run (a loop with that trip count) and the records of the others are zeros; not
    reverse-differentiable then (the driver's use: a shorter last chunk runs in the program
    compiled for the others)."""
    carry = tuple(carry)
    if active is None or n_frames == 1:                # (a one-frame chunk runs its frame)
        def body(c, _):
            c = tuple(frame(c))
            return c, record(c)
        carry, frames = jax.lax.scan(body, carry, None, length=n_frames)
        return (*carry, frames)
    shapes = jax.eval_shape(lambda c: record(tuple(frame(c))), carry)
    frames = jax.tree.map(lambda a: jnp.zeros((n_frames, *a.shape), a.dtype), shapes)

    def loop(i, val):
        c, out = val
        c = tuple(frame(c))
        out = jax.tree.map(lambda b, x: jax.lax.dynamic_update_index_in_dim(b, x, i, 0), out, record(c))
        return c, out
    carry, frames = jax.lax.fori_loop(0, active, loop, (carry, frames))
    return (*carry, frames)


def build(scene: Scene) -> Simulation:
    """Compose the simulation of a scene from exactly the effects and observers it lists."""
    enable_dtype(scene.dtype)
    return Simulation(scene=scene, neighbours=NeighbourSystem.for_scene(scene), effects=tuple(effects_for(scene)),
                      observers=tuple(observers_for(scene)), bodies=rigid_bodies_for(scene))
