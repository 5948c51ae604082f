"""Running a scene to its end: :func:`run` drives the simulation (:mod:`sphjax.driver`) and
returns a :class:`Result`, the frames and records on the host, with its summary and its
xarray forms (:mod:`sphjax.post.io`)."""
from __future__ import annotations

import dataclasses

import numpy as np

from sphjax.driver import Driver
from sphjax.errors import SimulationUnstable
from sphjax.scene import Scene
from sphjax.simulate import build


@dataclasses.dataclass
class Result:
    """Frames of a finished (or stopped) run, on the host.

    Attributes:
      scene: the scene that was run.
      frames: dict of numpy arrays with a leading time axis: position (T, N, D),
        velocity (T, N, D), density, pressure, neighbour_count (T, N), time (T,), status (T,);
        particles in original order.
      stats: timings and counts (wall_time, compile_time, steps, particle_steps_per_s, ...).
      error: diagnostic text if the run stopped early, else None.
      observations: observer name -> its record at the last good state (numpy arrays);
        empty if the scene lists no observer.
      interrupted: Ctrl-C or SIGTERM stopped the run (``error`` is then "interrupted").
    """

    scene: Scene
    frames: dict
    stats: dict
    error: str | None = None
    observations: dict = dataclasses.field(default_factory=dict)
    interrupted: bool = False

    @property
    def records(self) -> dict:
        """The shore-impulse record (:mod:`sphjax.observers.impulse`), or {} if not recorded."""
        return self.observations.get("impulse", {})

    @property
    def contact_impulse(self):
        """(N, P) normal impulse each particle (original order) dealt to each part, or None."""
        return self.records.get("contact_impulse")

    def impulse_dataset(self):
        """The shore-impulse record as an xarray Dataset (``impulse.nc``), or None."""
        if not self.records:
            return None
        from sphjax.observers.impulse import to_dataset
        return to_dataset(self.scene, self.records)

    def to_xarray(self):
        """The frames as an xarray Dataset (see :func:`sphjax.post.io.to_dataset`)."""
        from sphjax.post.io import to_dataset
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
            from sphjax.observers.impulse import summary
            lines.append(summary(s, self.records))
        if self.error:
            lines.append(f"STOPPED          {self.error}")
        return "\n".join(lines)


def run(scene: Scene, progress: bool = False, raise_on_error: bool = True, max_reallocations: int = 5,
        capacity_factor: float | None = None, folder=None, resume: bool = False) -> Result:
    """Run a scene to its end time.

    Args:
      scene: a built scene (see :func:`sphjax.load_scene`).
      progress: show a progress bar with simulated time, steps/s and ETA.
      raise_on_error: raise :class:`SimulationUnstable` (with the partial result) if
        the run goes unstable; otherwise return the partial result with ``error`` set.
      max_reallocations: give up after this many neighbour-list re-allocations.
      capacity_factor: initial neighbour-buffer head-room (default: the config's);
        a tight value forces re-allocations.
      folder: a :class:`sphjax.rundir.RunFolder` to stream the frames into and checkpoint the
        run in (every ``folder.every`` chunks and when it is interrupted).
      resume: continue the run checkpointed in ``folder``.

    Returns:
      Result with frames at t = 0, frame_interval, ..., t_end (or up to the last good one,
      ``error`` saying why; ``interrupted`` if Ctrl-C or SIGTERM stopped it).
    """
    sim = build(scene)
    params, state, nbrs = sim.init(capacity_factor=capacity_factor)
    records = sim.init_records()
    start, frames = 0, None
    if resume:
        start, state, nbrs, records, capacity_factor = folder.load_checkpoint(state, nbrs, records)
        frames = folder.frames(upto=start + 1)

    def stream(fr, st, nb, rec, done):
        folder.add_frames(done - len(fr["time"]) + 1, fr)
        folder.checkpoint(done, st, nb, rec, driver.capacity)

    driver = Driver(sim, params, capacity_factor=capacity_factor, max_reallocations=max_reallocations,
                    progress=progress, on_frames=stream if folder is not None else None)
    if frames is None:
        frames = [driver.initial_frame(state, nbrs)]
        if folder is not None:
            folder.add_frames(0, frames[0])
            folder.checkpoint(0, state, nbrs, records, driver.capacity, force=True)
    out = driver.run(state, nbrs, records, scene.n_frames - start, start_frame=start, frames=frames)
    if out.interrupted and folder is not None and folder.stored == out.stats["frames_done"]:
        folder.checkpoint(out.stats["frames_done"], out.state, out.nbrs, out.records, driver.capacity, force=True)
    stats = dict(out.stats)
    stats["particle_steps_per_s"] = stats["steps"] * scene.n_particles / max(stats["wall_time"], 1e-12)
    observations = {name: {k: np.asarray(v) for k, v in rec.items()} for name, rec in out.records.items()}
    error = out.error or ("interrupted" if out.interrupted else None)
    result = Result(scene=scene, frames=out.frames, stats=stats, error=error, observations=observations,
                    interrupted=out.interrupted)
    if out.error and raise_on_error:
        raise SimulationUnstable(out.error, result)
    return result
