"""Builds the pure step function from a scene's effect list and rolls it out with
nested lax.scan (frames x steps), checkpointed so reverse-mode memory grows with frames.
"""
from __future__ import annotations

import dataclasses
import math
import os
import time
import warnings
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from sphjax import impulse
from sphjax.effects import PairContext, effects_for
from sphjax.effects.walls import cut_fraction, wall_geometry
from sphjax.integrate import courant_number, kick, kick_drift, predict
from sphjax.neighbors import Neighbours, NeighbourSystem
from sphjax.scene import CFL_MAX, Scene
from sphjax.state import ParticleState, Status, mark_status, permute

QUANTITIES = ("acceleration", "density_rate")

# step_fn applies the effects' position shifts (see sphjax.effects.shifting.SUPPORT_FLAG)
SUPPORTS_SHIFTING = True


def compiler_options() -> dict:
    """XLA options for compiling steps and rollouts on the default backend.

    On CPU, XLA's YNNPACK library fusions take over every reduction, including the many
    reductions over the D components of per-pair vectors (``v_ij . x_ij``, ``|x_ij|^2``),
    and run them ~5x slower than XLA's own fused loops; turning them off makes the 2D dam
    break step ~1.6x faster.  Other backends get no options.
    """
    if jax.default_backend() == "cpu":
        return {"xla_cpu_experimental_ynn_fusion_type": ""}
    return {}


COMPILATION_CACHE_BYTES = 4 << 30      # at most this much on disk; least recently used entries go first


def enable_compilation_cache(path: str | Path | None = None, max_bytes: int = COMPILATION_CACHE_BYTES) -> Path | None:
    """Keep XLA's compiled programs on disk, so that a program compiled once (a scene's
    rollout chunk, a design study's loss and gradient) is read back instead of compiled
    again by later runs: a rerun, ``--resume`` of a study, the demo's second scene with
    the same shapes.  XLA:CPU takes 5-40 s to compile a rollout or its gradient.

    ``path``: the folder (default ``$XDG_CACHE_HOME/sphjax/xla``, i.e.
    ``~/.cache/sphjax/xla``); ``max_bytes``: its size limit.  The entries are keyed by the
    optimised program, the compile options and the jax/jaxlib versions, so a changed
    scene or a new jax compiles afresh.  Call it before the first compile.  The ``sphjax``
    commands run, compare and optimize call it (bench and study do not: they report
    compile times).  Returns the folder, or None when it is off: with the environment
    variable ``SPHJAX_COMPILATION_CACHE=0``, or when the folder cannot be created (a
    warning).  A cache folder already chosen through JAX (``JAX_COMPILATION_CACHE_DIR``)
    is kept.
    """
    if os.environ.get("SPHJAX_COMPILATION_CACHE", "1") == "0":
        return None
    if jax.config.jax_compilation_cache_dir:
        return Path(jax.config.jax_compilation_cache_dir)
    if path is None:
        path = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "sphjax" / "xla"
    path = Path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        warnings.warn(f"compilation cache off: cannot create {path} ({err})", stacklevel=2)
        return None
    jax.config.update("jax_compilation_cache_dir", str(path))
    jax.config.update("jax_compilation_cache_max_size", int(max_bytes))
    return path


def jit(fn, **kwargs):
    """``jax.jit(fn, **kwargs)`` with :func:`compiler_options`: use it (as ``sphjax.jit``) for
    anything that runs a rollout, e.g. ``sphjax.jit(jax.value_and_grad(design.loss_fn(scene)))``.
    A plain ``jax.jit`` of the same function runs the same maths about 2x slower on CPU."""
    return jax.jit(fn, compiler_options=compiler_options(), **kwargs)


def enable_dtype(dtype: str):
    """float64 scenes need JAX's x64 mode (a process-wide switch)."""
    if dtype == "float64" and not jax.config.jax_enable_x64:
        jax.config.update("jax_enable_x64", True)


@dataclasses.dataclass(frozen=True, eq=False)
class Simulation:
    """Pure functions for one scene; build with :func:`build`.

    ``step_fn(params, state, nbrs) -> (state, nbrs, record)`` advances one dt;
    ``frame_fn`` advances one output frame (storage is reordered by cell at every
    neighbour rebuild);
    ``rollout_fn(params, state, nbrs, n_frames)`` scans frames and returns the
    stacked frame records.  All are pure and jittable; params are never closed over.
    """

    scene: Scene
    neighbours: NeighbourSystem
    effects: tuple
    # particles of zero mass stay where they are (a design study's fluid displaced by
    # the structure: it sits inside the solid, carries nothing and is not checked)
    freeze_massless: bool = False

    # ------------------------------------------------------------ set-up (host)
    def jit(self, fn, **kwargs):
        """``jax.jit(fn, **kwargs)`` with this backend's :func:`compiler_options`."""
        return jit(fn, **kwargs)

    def init(self, params=None, capacity_factor=None):
        """Initial (params, state, nbrs) on the host."""
        s = self.scene
        enable_dtype(s.dtype)
        dt = jnp.dtype(s.dtype)
        params = s.initial_params() if params is None else params
        n = s.n_particles
        x = jnp.asarray(s.initial_position, dt)
        state = ParticleState(
            position=x, velocity=jnp.asarray(s.initial_velocity, dt),
            density=jnp.asarray(s.initial_density, dt), mass=jnp.full((n,), s.mass, dt),
            acceleration=jnp.zeros_like(x), density_rate=jnp.zeros((n,), dt),
            particle_id=jnp.arange(n, dtype=jnp.int32), time=jnp.zeros((), dt),
            step=jnp.zeros((), jnp.int32), status=jnp.zeros((), jnp.int32),
            bad_step=jnp.full((), -1, jnp.int32), bad_particle=jnp.full((), -1, jnp.int32),
            bad_status=jnp.zeros((), jnp.int32))
        records, contact = impulse.initial_records(s, n, dt)
        state = state.replace(records=records, contact_impulse=contact)
        if s.config.neighbours.reorder:
            state = permute(state, self.neighbours.cell_order(x))
        nbrs = self.neighbours.allocate(state.position, capacity_factor, volume=s.volume)
        state = self.jit(self.prime_fn)(params, state, nbrs)
        return params, state, nbrs

    def prime_fn(self, params, state, nbrs):
        """Evaluate the rates at the initial state (so the first kick has them)."""
        params = self.at_time(params, state.time)
        acc, drho, rho, _ = self.rates_fn(params, state.position, state.velocity, state.density,
                                          state.mass, nbrs)
        if self.freeze_massless:
            acc = jnp.where((state.mass > 0)[:, None], acc, 0.0)
            drho = jnp.where(state.mass > 0, drho, 0.0)
        return state.replace(acceleration=acc, density_rate=drho, density=rho)

    # ------------------------------------------------------------ physics
    def at_time(self, params, time):
        """``params`` plus the state of moving walls at ``time`` (s): each effect with a
        ``kinematics(scene, time)`` hook (the piston wavemaker) adds its entries, e.g.
        ``params["wavemaker"]``; scenes without one get ``params`` back unchanged."""
        for eff in self.effects:
            if hasattr(eff, "kinematics"):
                with jax.named_scope(f"effect.{eff.name}"):
                    params = {**params, **eff.kinematics(self.scene, time)}
        return params

    def walls_fn(self, params, position):
        return wall_geometry(self.scene, params, position)

    def _reduce(self, pairs, contributions, n, trailing):
        """Sum per-pair contributions of one pair set onto particles.

        Args:
          pairs: (i, j, mask) of one set from ``Neighbours.pair_sets()``: ``i=None`` for
            (N, K) rows, else a (P,) pair list.
          contributions: list of (to_i, to_j), each (P,) + trailing; the j ends are used
            by the ``half`` format only (each pair once, reduced at both ends).
          n: number of particles N.
          trailing: shape of one particle's value, () or (F,).

        Returns:
          (N,) + trailing sums.
        """
        i, j, _ = pairs
        to_i = sum(c[0] for c in contributions)
        if i is None:
            # rows: the i end is a dense sum over each particle's row, no scatter
            out = to_i.reshape((n, j.shape[1]) + trailing).sum(axis=1)
            j = j.reshape(-1)
        else:
            out = jax.ops.segment_sum(to_i, i, n)
        if self.neighbours.format == "half":
            out = out + jax.ops.segment_sum(sum(c[1] for c in contributions), j, n)
        return out

    def _reduce_rates(self, pairs, pair_terms, n):
        """Reduce the pair terms of one pair set, quantity by quantity (packing them into
        one (P, D + 1) reduction was measured slower on XLA:CPU).

        Returns:
          dict quantity -> (N,) + trailing sums, for the quantities that have pair terms
          (the rates of ``QUANTITIES`` and any by-product an effect reduces for its own
          ``after_pairs``, e.g. the walls' velocity-gradient sum).
        """
        return {q: self._reduce(pairs, terms, n, terms[0][0].shape[1:])
                for q, terms in pair_terms.items() if terms}

    def pair_contexts(self, params, fields, nbrs):
        """One :class:`PairContext` per stored pair set (the rows and the spill list)."""
        return [(pairs, PairContext(self.scene, params, fields, *pairs, self.neighbours.displacement))
                for pairs in nbrs.pair_sets()]

    def summation_density(self, params, position, mass, nbrs, walls):
        """rho_i = sum_j m_j W_ij (self included), renormalised by the wall cut-off."""
        s = self.scene
        with jax.named_scope("density.summation"):
            fields = {"position": position, "mass": mass}
            n = position.shape[0]
            rho = mass * s.kernels["density"].w(0.0, s.smoothing_length, s.dim)
            for pairs, ctx in self.pair_contexts(params, fields, nbrs):
                w = ctx.w("density")
                m_i, m_j = ctx.m
                rho = rho + self._reduce(pairs, [(m_j * w, m_i * w)], n, ())
            if walls is not None:
                rho = rho / jnp.maximum(1.0 - cut_fraction(s, "density", walls[0]), 0.3)
        return rho

    def rates_fn(self, params, position, velocity, density, mass, nbrs, with_aux: bool = False):
        """Acceleration (N, D), density rate (N,), density and pressure (N,) at one state.

        With ``with_aux`` also a dict of by-products for recorders: ``walls`` (distance,
        normal) and whatever per-particle extras the effects return (e.g. the walls'
        per-body ``wall_acceleration``)."""
        s = self.scene
        n = position.shape[0]
        walls = self.walls_fn(params, position) if s.walls else None
        if s.density_method == "summation":
            density = self.summation_density(params, position, mass, nbrs, walls)
        pressure = s.eos.pressure(density)
        fields = {"position": position, "velocity": velocity, "density": density,
                  "pressure": pressure, "mass": mass}
        with jax.named_scope("pairs"):
            contexts = self.pair_contexts(params, fields, nbrs)
        # effects whose reduced pair sums another effect reads (``reads_reduced``) are
        # reduced on their own; all other pair terms are summed per pair and reduced once
        names = {eff.name for eff in self.effects}
        apart = {name for eff in self.effects for name in eff.reads_reduced if name in names}
        pair_terms = {key: [{q: [] for q in QUANTITIES} for _ in contexts] for key in [None, *sorted(apart)]}
        particle_terms = {q: [] for q in QUANTITIES}
        aux = {"walls": walls}
        own = {}          # each effect's particle outputs, handed back to its after_pairs
        for eff in self.effects:
            with jax.named_scope(f"effect.{eff.name}"):
                terms_of = pair_terms[eff.name if eff.name in apart else None]
                for terms, (_, ctx) in zip(terms_of, contexts):
                    for q, c in eff.pair(ctx).items():
                        terms.setdefault(q, []).append(c)
                own[eff.name] = eff.particle(s, params, fields, walls)
                for q, c in own[eff.name].items():
                    if q in particle_terms:
                        particle_terms[q].append(c)
                    else:
                        aux[q] = c
        reduced, by_effect = {}, {}
        with jax.named_scope("reduce"):
            for key, per_set in pair_terms.items():
                part = {}
                for terms, (pairs, _) in zip(per_set, contexts):
                    for q, v in self._reduce_rates(pairs, terms, n).items():
                        part[q] = part[q] + v if q in part else v
                if key is not None:
                    by_effect[key] = part
                for q, v in part.items():
                    reduced[q] = reduced[q] + v if q in reduced else v
        for eff in self.effects:
            if eff.reads_reduced:
                with jax.named_scope(f"effect.{eff.name}"):
                    for q, c in eff.after_pairs(s, params, fields, walls, by_effect, own[eff.name]).items():
                        if q in particle_terms:
                            particle_terms[q].append(c)
                        else:
                            aux[q] = c
        if with_aux and s.has("impulse") and "wall_pair_acceleration" not in aux:
            aux["wall_pair_acceleration"] = jnp.zeros_like(position)
        acc = reduced.get("acceleration", jnp.zeros_like(position))
        drho = reduced.get("density_rate", jnp.zeros_like(density))
        acc = acc + sum(particle_terms["acceleration"], jnp.zeros_like(position))
        drho = drho + sum(particle_terms["density_rate"], jnp.zeros_like(density))
        if with_aux:
            return acc, drho, density, pressure, aux
        return acc, drho, density, pressure

    # ------------------------------------------------------------ stepping
    def _wrap(self, position):
        s = self.scene
        per = np.asarray(s.periodic)
        if not per.any():
            return position
        lo = jnp.asarray(s.lower, position.dtype)
        size = jnp.asarray(np.asarray(s.upper) - np.asarray(s.lower), position.dtype)
        return jnp.where(jnp.asarray(per), lo + jnp.mod(position - lo, size), position)

    def step_fn(self, params, state: ParticleState, nbrs: Neighbours):
        """One kick-drift-kick step of size scene.dt; returns (state, nbrs, record)."""
        s = self.scene
        dt = jnp.asarray(s.dt, state.position.dtype)
        evolve = s.density_method == "continuity"
        with jax.named_scope("integrate"):
            x, v_half, rho_half = kick_drift(state.position, state.velocity, state.density,
                                             state.acceleration, state.density_rate, dt, evolve)
            x = self._wrap(x)
        # everything below is evaluated at the end of the step: moving walls stand there
        params = self.at_time(params, (state.step + 1).astype(dt.dtype) * dt)
        for eff in self.effects:
            with jax.named_scope(f"effect.{eff.name}"):
                x, v_half = eff.constrain(s, params, x, v_half, lambda p: self.walls_fn(params, p))
        if self.freeze_massless:
            active = (state.mass > 0)[:, None]
            x, v_half = jnp.where(active, x, state.position), jnp.where(active, v_half, 0.0)
        # a rebuild of the neighbour list also permutes the particles into cell order
        with jax.named_scope("neighbours"):
            mid, nbrs = self.neighbours.update(state.replace(position=x, velocity=v_half, density=rho_half), nbrs)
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
        new = mid.replace(position=x, velocity=v, density=rho, acceleration=acc, density_rate=drho,
                          time=(mid.step + 1).astype(dt.dtype) * dt, step=mid.step + 1)
        if s.has("impulse"):
            with jax.named_scope("effect.impulse"):
                part_acc = impulse.part_accelerations(s, aux["wall_acceleration"], aux["wall_particle_acceleration"],
                                                      aux["wall_pair_acceleration"], aux["walls"][0],
                                                      friction=aux.get("wall_friction_acceleration"))
                records, contact = impulse.accumulate(s, mid.records, mid.contact_impulse, part_acc,
                                                      x, mid.mass, p_eval, aux["walls"], new.time, dt)
                new = new.replace(records=records, contact_impulse=contact)
        if any(hasattr(eff, "shift_pair") for eff in self.effects):
            with jax.named_scope("effect.shifting"):
                new = self.shift_fn(params, new, nbrs)
        with jax.named_scope("status"):
            new = self.check(params, new, nbrs)
        return new, nbrs, {}

    def shift_fn(self, params, state, nbrs):
        """Apply the shifting effects' position updates after a step.

        Each shifting effect gives per-pair terms (``shift_pair``, reduced like the
        rates) and per-particle terms (``shift_particle``, the wall ghosts); their sum is
        capped by the effect's ``limit``, wrapped through periodic boundaries and passed
        through the wall constraints, so a shift can never carry a particle into a solid.
        The neighbour list stays valid: the skin check sees the shifted positions.
        """
        s = self.scene
        n = state.position.shape[0]
        x = state.position
        walls = self.walls_fn(params, x) if s.walls else None
        fields = {"position": x, "velocity": state.velocity, "density": state.density, "mass": state.mass}
        contexts = self.pair_contexts(params, fields, nbrs)
        v = state.velocity
        for eff in self.effects:
            if not hasattr(eff, "shift_pair"):
                continue
            total = eff.shift_particle(s, params, fields, walls)
            for pairs, ctx in contexts:
                total = total + self._reduce(pairs, [eff.shift_pair(ctx)], n, (s.dim,))
            x = x + eff.limit(s, total)
        x = self._wrap(x)
        for eff in self.effects:
            x, v = eff.constrain(s, params, x, v, lambda p: self.walls_fn(params, p))
        return state.replace(position=x, velocity=v)

    def check(self, params, state, nbrs):
        """Update the status bitmask: NaN, overflow, outside the domain, inside a solid, CFL."""
        s = self.scene
        finite = (jnp.all(jnp.isfinite(state.position), axis=1) & jnp.all(jnp.isfinite(state.velocity), axis=1)
                  & jnp.isfinite(state.density))
        checks = [(Status.NAN, ~finite, jnp.where(finite, 0.0, jnp.inf)),
                  (Status.NEIGHBOUR_OVERFLOW, jnp.broadcast_to(nbrs.overflow, finite.shape), None)]
        walled = ~np.asarray(s.periodic)
        if walled.any():
            lo = jnp.asarray(s.lower, state.position.dtype)
            hi = jnp.asarray(s.upper, state.position.dtype)
            out = jnp.any(((state.position < lo) | (state.position > hi)) & jnp.asarray(walled), axis=1)
            checks.append((Status.OUTSIDE_DOMAIN, out, None))
        solids = [k for k, b in enumerate(s.walls) if b.kind != "plane"]
        if solids:
            d, _ = self.walls_fn(params, state.position)
            inside = jnp.any(d[:, jnp.asarray(solids)] < -0.01 * s.spacing, axis=1)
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
        for pairs, ctx in self.pair_contexts(params, {"position": state.position}, nbrs):
            inside = (ctx.mask & (ctx.r < self.scene.cutoff)).astype(jnp.int32)
            count = count + self._reduce(pairs, [(inside, inside)], n, ())
        return count

    def frame_record(self, params, state, nbrs):
        """Per-frame output in original particle order."""
        pid = state.particle_id
        unperm = lambda a: jnp.zeros_like(a).at[pid].set(a)
        return {
            "position": unperm(state.position), "velocity": unperm(state.velocity),
            "density": unperm(state.density), "pressure": unperm(self.scene.eos.pressure(state.density)),
            "neighbour_count": unperm(self.neighbour_count(params, state, nbrs)),
            "time": state.time, "status": state.status,
        }

    def frame_fn(self, params, state, nbrs):
        """Advance scene.steps_per_frame steps (storage is reordered by cell at every
        neighbour rebuild inside the steps).

        ``solver.checkpoint`` sets what reverse mode rematerialises (measured costs:
        README, "What a gradient costs"; the config spells ``true`` / ``false`` as ``nested`` /
        ``none``).  ``nested``: the frame and each
        step inside it, so the backward pass stores one carry per frame plus, while it
        replays a frame, one carry per step of that frame, instead of every intermediate
        of every step; each step runs three times forward (rollout, frame replay, step
        replay) and once backward.  ``steps``: each step only, so one carry per step of
        the whole rollout is stored (memory grows with the step count) and each step runs
        forward twice.  ``frames``: the frame only, so a replayed frame keeps its steps'
        intermediates (memory grows with steps_per_frame x the step's residuals).
        ``none``: nothing (every intermediate of every step is stored).
        """
        s = self.scene
        ckpt = s.config.solver.checkpoint
        step = jax.checkpoint(self.step_fn) if ckpt in ("nested", "steps") else self.step_fn

        def steps(carry):
            def body(c, _):
                st, nb = c
                st, nb, rec = step(params, st, nb)
                return (st, nb), rec
            (st, nb), recs = jax.lax.scan(body, carry, None, length=s.steps_per_frame)
            return st, nb, recs

        run = jax.checkpoint(steps) if ckpt in ("nested", "frames") else steps
        state, nbrs, recs = run((state, nbrs))
        return state, nbrs, recs

    def rollout_fn(self, params, state, nbrs, n_frames: int):
        """Advance n_frames frames; returns (state, nbrs, frames) with frames stacked on
        a leading time axis (the state *after* each frame)."""
        def body(c, _):
            st, nb = c
            st, nb, _ = self.frame_fn(params, st, nb)
            return (st, nb), self.frame_record(params, st, nb)
        (state, nbrs), frames = jax.lax.scan(body, (state, nbrs), None, length=n_frames)
        return state, nbrs, frames


def build(scene: Scene) -> Simulation:
    """Compose the simulation of a scene from exactly the effects it lists."""
    enable_dtype(scene.dtype)
    conf = scene.config.neighbours
    lower, upper = np.asarray(scene.lower), np.asarray(scene.upper)
    per = np.asarray(scene.periodic)
    margin = np.where(per, 0.0, scene.cutoff + conf.skin * scene.smoothing_length)
    nsys = NeighbourSystem(origin=tuple((lower - margin).tolist()), box=tuple((upper - lower + 2 * margin).tolist()),
                           periodic=tuple(bool(p) for p in per), cutoff=scene.cutoff,
                           skin=conf.skin * scene.smoothing_length, capacity_factor=conf.capacity_factor,
                           format=conf.format, reorder=conf.reorder, count_jitter=conf.count_jitter)
    return Simulation(scene=scene, neighbours=nsys, effects=tuple(effects_for(scene)))
