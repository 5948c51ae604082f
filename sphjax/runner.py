"""Host-side driver: runs a scene chunk by chunk with a progress bar, re-allocates the
neighbour list on overflow, and stops an unstable run keeping its last good frame."""
from __future__ import annotations

import dataclasses
import time

import jax
import jax.numpy as jnp
import numpy as np

from sphjax.scene import Scene
from sphjax.simulate import Simulation, build
from sphjax.state import Status


class SimulationUnstable(RuntimeError):
    """Raised when a run goes unstable; ``result`` holds the frames up to the last good one."""

    def __init__(self, message, result):
        super().__init__(message)
        self.result = result


@dataclasses.dataclass
class Result:
    """Frames of a finished (or stopped) run, on the host.

    Attributes:
      scene: the scene that was run.
      frames: dict of numpy arrays with a leading time axis: position (T, N, D),
        velocity (T, N, D), density, pressure, neighbour_count (T, N), time (T,), status (T,).
      stats: timings and counts (wall_time, compile_time, steps, particle_steps_per_s, ...).
      error: diagnostic text if the run stopped early, else None.
      records: the shore-impulse record at the last good state (see :mod:`sphjax.impulse`),
        numpy arrays; empty if the scene does not list the ``impulse`` effect.
      contact_impulse: (N, B) normal impulse per particle (original order) and wall body.
    """

    scene: Scene
    frames: dict
    stats: dict
    error: str | None = None
    records: dict = dataclasses.field(default_factory=dict)
    contact_impulse: np.ndarray | None = None

    def impulse_dataset(self):
        """The shore-impulse record as an xarray Dataset (``impulse.nc``), or None."""
        if not self.records:
            return None
        from sphjax import impulse
        return impulse.to_dataset(self.scene, self.records, self.contact_impulse)

    def to_xarray(self):
        """The frames as an xarray Dataset (see :func:`sphjax.io.to_dataset`)."""
        from sphjax.io import to_dataset
        return to_dataset(self)

    def summary(self) -> str:
        """One-screen text summary of the run."""
        s, st = self.scene, self.stats
        nc = self.frames["neighbour_count"]
        lines = [
            f"scene            {s.name} ({s.dim}D, {s.dtype}, effects: {', '.join(s.effects)})",
            f"particles        {s.n_particles}",
            f"spacing, h       {s.spacing:g} m, {s.smoothing_length:g} m (cutoff {s.cutoff:g} m)",
            f"sound speed      {s.sound_speed:.4g} m/s (design max speed {s.max_speed:.4g} m/s)",
            f"dt               {s.dt:.4g} s (limit {s.dt_limit:.4g} s)",
            f"steps            {st['steps']} ({len(self.frames['time']) - 1} frames x {s.steps_per_frame})",
            f"wall time        {st['wall_time']:.2f} s (+ compile {st['compile_time']:.2f} s)",
            f"particle-steps/s {st['particle_steps_per_s'] / 1e6:.3f} M",
            f"neighbours       mean {nc.mean():.1f}, max {int(nc.max())}",
            f"neighbour list   {st['rebuilds']} rebuilds, {st['reallocations']} re-allocations",
        ]
        if self.records:
            from sphjax import impulse
            lines.append(impulse.summary(s, self.records))
        if self.error:
            lines.append(f"STOPPED          {self.error}")
        return "\n".join(lines)


def _progress(enabled, total_time):
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn
    return Progress(TextColumn("[bold]t = {task.fields[sim_time]:.4f} / " + f"{total_time:.4g} s"),
                    BarColumn(), TextColumn("{task.fields[rate]:.0f} steps/s"), TextColumn("ETA"),
                    TimeRemainingColumn(), disable=not enabled, transient=False)


def _initial_frame(sim: Simulation, params, state, nbrs):
    rec = sim.jit(sim.frame_record)(params, state, nbrs)
    return {k: np.asarray(v)[None] for k, v in rec.items()}


def even_chunk(n_frames: int, chunk: int) -> int:
    """Frames per compiled chunk: the largest divisor of ``n_frames`` that is at most
    ``chunk`` and at least half of it, so that every chunk is one compiled program (a
    shorter last chunk is a second compile, 3-8 s of a 2D run); ``chunk`` itself when
    no such divisor exists."""
    chunk = max(min(chunk, n_frames), 1)
    for k in range(chunk, (chunk + 1) // 2 - 1, -1):
        if n_frames % k == 0:
            return k
    return chunk


def run(scene: Scene, progress: bool = False, raise_on_error: bool = True, max_reallocations: int = 5,
        capacity_factor: float | None = None) -> Result:
    """Run a scene to its end time.

    Args:
      scene: a built scene (see :func:`sphjax.load_scene`).
      progress: show a progress bar with simulated time, steps/s and ETA.
      raise_on_error: raise :class:`SimulationUnstable` (with the partial result) if
        the run goes unstable; otherwise return the partial result with ``error`` set.
      max_reallocations: give up after this many neighbour-list re-allocations.
      capacity_factor: initial neighbour-buffer head-room (default: the config's);
        a tight value forces re-allocations.

    Returns:
      Result with frames at t = 0, frame_interval, ..., t_end.
    """
    sim = build(scene)
    params, state, nbrs = sim.init(capacity_factor=capacity_factor)
    frames = [_initial_frame(sim, params, state, nbrs)]
    n_frames = scene.n_frames
    chunk = even_chunk(n_frames, scene.config.solver.chunk_frames)
    rollout = sim.jit(sim.rollout_fn, static_argnums=3)
    compiled = {}
    compile_time = 0.0
    wall = 0.0
    reallocations = 0
    realloc_times = []
    cap = capacity_factor or scene.config.neighbours.capacity_factor
    error = None
    done = 0
    with _progress(progress, n_frames * scene.config.solver.frame_interval) as bar:
        task = bar.add_task("run", total=n_frames, sim_time=0.0, rate=0.0)
        while done < n_frames:
            k = min(chunk, n_frames - done)
            key = (k, jax.tree.structure(nbrs), tuple(a.shape for a in jax.tree.leaves(nbrs)))
            if key not in compiled:
                t0 = time.perf_counter()
                compiled[key] = rollout.lower(params, state, nbrs, k).compile()
                compile_time += time.perf_counter() - t0
            t0 = time.perf_counter()
            new_state, new_nbrs, fr = compiled[key](params, state, nbrs)
            jax.block_until_ready(fr)
            elapsed = time.perf_counter() - t0
            status = np.asarray(fr["status"])
            if int(new_state.bad_status) == Status.NEIGHBOUR_OVERFLOW:
                # only the list overflowed first: re-allocate and re-run from the last good state
                if reallocations >= max_reallocations:
                    error = "neighbour list kept overflowing after re-allocation"
                    break
                reallocations += 1
                realloc_times.append(float(state.time))
                cap *= 1.5
                nbrs = sim.neighbours.allocate(state.position, cap, volume=scene.volume)   # from the last good state
                continue
            wall += elapsed
            fr = {k2: np.asarray(v) for k2, v in fr.items()}
            bad = np.nonzero(status)[0]
            if bad.size:
                first = int(bad[0])
                frames.append({k2: v[:first] for k2, v in fr.items()})
                st = int(new_state.bad_status)
                error = (f"unstable at step {int(new_state.bad_step)} (t = {int(new_state.bad_step) * scene.dt:.5g} s): "
                         f"{Status.describe(st)}; first bad particle {int(new_state.bad_particle)}; "
                         f"output keeps frames up to t = {float(np.concatenate([f['time'] for f in frames])[-1]):.5g} s")
                done += first
                break
            frames.append(fr)
            state, nbrs = new_state, new_nbrs
            done += k
            steps_done = done * scene.steps_per_frame
            bar.update(task, completed=done, sim_time=float(state.time),
                       rate=steps_done / max(wall, 1e-9))
    out = {k: np.concatenate([f[k] for f in frames]) for k in frames[0]}
    steps = done * scene.steps_per_frame
    stats = {"steps": steps, "wall_time": wall, "compile_time": compile_time,
             "particle_steps_per_s": steps * scene.n_particles / max(wall, 1e-12),
             "rebuilds": int(nbrs.rebuilds), "reallocations": reallocations, "reallocated_at": realloc_times,
             "pair_capacity": nbrs.capacity}
    records, contact = {}, None
    if state.records:
        records = {k2: np.asarray(v) for k2, v in state.records.items()}
        ci = np.asarray(state.contact_impulse)
        contact = np.zeros_like(ci)
        contact[np.asarray(state.particle_id)] = ci
    result = Result(scene=scene, frames=out, stats=stats, error=error, records=records, contact_impulse=contact)
    if error and raise_on_error:
        raise SimulationUnstable(error, result)
    return result
