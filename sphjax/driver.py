"""The one host loop: a simulation run chunk by chunk of compiled frames, with a progress bar,
neighbour-list re-allocation on overflow (the chunk is re-run from the last good state),
and a stop on instability that keeps the last good frame.

Everything that advances a rollout on the host goes through :class:`Driver` (``sphjax.run``,
the benchmark, the experiments' harnesses); whole-rollout functions that are differentiated
(the design loss) are re-made larger on overflow by :class:`Reallocating`.
"""
from __future__ import annotations

import dataclasses
import time
import weakref

import jax
import numpy as np

from sphjax.state import Status


@dataclasses.dataclass
class Outcome:
    """What a :meth:`Driver.run` produced.

    Attributes:
      frames: host arrays with a leading time axis, the initial frame first (the records of
        :meth:`~sphjax.simulate.Simulation.frame_record`: position (T, N, D), velocity,
        density, pressure, neighbour_count (T, N), time (T,), status (T,)); the frames up to
        the last good one if the run stopped.
      state, nbrs, records: the last good state, neighbour list and observers' records.
      error: why the run stopped early, or None.
      interrupted: the run was interrupted (Ctrl-C or SIGTERM); ``state`` is the last good one.
      stats: ``steps`` run, ``wall_time`` (s, compiled calls that were kept),
        ``compile_time`` (s), ``reallocations``, ``reallocated_at`` (simulated times, s),
        ``rebuilds`` and ``pair_capacity`` of the last neighbour list.
    """

    frames: dict
    state: object
    nbrs: object
    records: dict
    error: str | None
    stats: dict
    interrupted: bool = False


@dataclasses.dataclass
class Step:
    """One compiled call of :meth:`Driver.advance`: the new state, neighbour list and records,
    the frames it produced (device arrays), its wall and CPU seconds, the neighbour rebuilds
    during it, and the neighbour list it started from (re-allocated if the first try
    overflowed)."""

    state: object
    nbrs: object
    records: dict
    frames: dict
    wall: float
    cpu: float
    rebuilds: int
    start_nbrs: object


class NeighbourOverflow(RuntimeError):
    """The neighbour list kept overflowing after the allowed re-allocations."""


def even_chunk(n_frames: int, chunk: int) -> int:
    """Frames per compiled chunk: the largest divisor of ``n_frames`` that is at most
    ``chunk`` and at least half of it, so that the chunks are of one length; ``chunk`` itself
    when no such divisor exists (the shorter last chunk then runs in the same program, its
    frames beyond the run's end skipped: :meth:`Driver.advance`)."""
    chunk = max(min(chunk, n_frames), 1)
    for k in range(chunk, (chunk + 1) // 2 - 1, -1):
        if n_frames % k == 0:
            return k
    return chunk


#: simulation -> its compiled programs, shared by its drivers (dropped with the simulation)
_PROGRAMS: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


class Driver:
    """Runs a :class:`~sphjax.simulate.Simulation` with ``params`` on the host.

    Args:
      sim: the simulation.  params: its differentiable parameters.
      capacity_factor: head-room of the neighbour buffers; multiplied by 1.5 at every
        re-allocation (default: the scene's ``neighbours.capacity_factor``).
      max_reallocations: give up (an error, or :class:`NeighbourOverflow` from
        :meth:`advance`) after this many re-allocations.
      progress: show a progress bar (simulated time, steps/s, ETA).
      on_frames: called on the host after every good chunk with (frames, state, nbrs, records,
        frames done): its frames as host arrays, the carry after it and the frame count.
      record_frames: a call returns the frame records (``Simulation.frame_record``); without,
        only each frame's time and status (what a benchmark times: the steps alone).
    """

    def __init__(self, sim, params, capacity_factor: float | None = None, max_reallocations: int = 5,
                 progress: bool = False, on_frames=None, record_frames: bool = True, until=None):
        self.sim, self.params = sim, params
        self.capacity = capacity_factor or sim.scene.config.neighbours.capacity_factor
        self.max_reallocations = max_reallocations
        self.progress, self.on_frames = progress, on_frames
        self.until = until if until is not None else _observers_finished(sim)
        self.compile_time = 0.0
        self.overflow_time = 0.0            # wall time of calls that overflowed and were re-run, s
        self.reallocation_time = 0.0        # host time of the re-allocations, s
        self.reallocations = 0
        self.reallocated_at = []
        self.wall_count = 0                 # the most particles any list counted near the walls
        self._rollout = sim.jit(sim.rollout_fn if record_frames else self._frames_only, static_argnums=4)
        # compiled programs are shared by every driver of one simulation (ensemble members)
        self._compiled = _PROGRAMS.setdefault(sim, {})
        self._record_frames = record_frames

    def _frames_only(self, params, state, nbrs, records, n_frames, active):
        from sphjax.simulate import masked_scan
        return masked_scan(lambda c: self.sim.frame_fn(params, *c), lambda c: {"time": c[0].time, "status": c[0].status},
                           (state, nbrs, records), n_frames, active)

    # ------------------------------------------------------------ one chunk
    def program(self, state, nbrs, records, frames: int):
        """The compiled rollout of ``frames`` frames for these shapes (compiled once, cached); it
        takes (params, state, nbrs, records, active) and advances the first ``active`` frames
        (:meth:`~sphjax.simulate.Simulation.rollout_fn`)."""
        key = (frames, self._record_frames, jax.tree.structure((nbrs, records)),
               tuple(a.shape for a in jax.tree.leaves(nbrs)))
        if key not in self._compiled:
            t0 = time.perf_counter()
            self._compiled[key] = self._rollout.lower(self.params, state, nbrs, records, frames,
                                                      np.int32(frames)).compile()
            self.compile_time += time.perf_counter() - t0
        return self._compiled[key]

    def reallocate(self, state, overflowed=None):
        """A neighbour list 1.5x larger for ``state`` (the last good one), with room near the
        walls for as many particles as the list ``overflowed`` counted there; where only that
        room overflowed, the pairs' buffers keep their size (should they have overflowed too,
        the re-run says so, and the next re-allocation grows them)."""
        if self.reallocations >= self.max_reallocations:
            raise NeighbourOverflow("neighbour list kept overflowing after re-allocation")
        self.reallocations += 1
        self.reallocated_at.append(float(state.time))
        if overflowed is None or not overflowed.wall_overflow:
            self.capacity *= 1.5
        t0 = time.perf_counter()
        counted = 0 if overflowed is None or overflowed.wall_count is None else int(overflowed.wall_count)
        # the most counted so far: a list made without the index (too many near the walls) counts
        # nothing, and must not bring back an index that room already outgrew
        self.wall_count = max(self.wall_count, counted)
        nbrs = self.sim.allocate(self.params, state, self.capacity, wall_count=self.wall_count)
        self.reallocation_time += time.perf_counter() - t0
        return nbrs

    def advance(self, state, nbrs, records, frames: int, active: int | None = None) -> Step:
        """One compiled call of ``frames`` frames from ``state``, of which the first ``active``
        (default all) are run and returned: the last chunk of a run that is shorter than the
        others runs in the others' program.  A call whose first fault is a neighbour overflow
        is re-run from ``state`` with a re-allocated list (and so the step returned may carry
        a new ``nbrs``).  Other faults are left in the status bits."""
        active = frames if active is None else active
        if not 1 <= active <= frames:
            raise ValueError(f"active = {active}: run 1 to {frames} of the chunk's frames")
        while True:
            fn = self.program(state, nbrs, records, frames)
            c0, t0 = time.process_time(), time.perf_counter()
            new_state, new_nbrs, new_records, fr = fn(self.params, state, nbrs, records, np.int32(active))
            jax.block_until_ready(fr)
            if active < frames:
                fr = {name: v[:active] for name, v in fr.items()}
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            if int(new_state.bad_status) == Status.NEIGHBOUR_OVERFLOW:
                # only the list overflowed first: re-allocate and re-run from the last good state
                self.overflow_time += wall
                nbrs = self.reallocate(state, new_nbrs)
                continue
            return Step(new_state, new_nbrs, new_records, fr, wall, cpu, int(new_nbrs.rebuilds) - int(nbrs.rebuilds),
                        nbrs)

    # ------------------------------------------------------------ the run
    def initial_frame(self, state, nbrs) -> dict:
        """The frame record of ``state`` on the host, with a leading time axis of 1."""
        rec = self.sim.jit(self.sim.frame_record)(self.params, state, nbrs)
        return {k: np.asarray(v)[None] for k, v in rec.items()}

    def run(self, state, nbrs, records, n_frames: int, chunk: int | None = None, start_frame: int = 0,
            frames: list | None = None) -> Outcome:
        """Advance ``n_frames`` frames in chunks of ``chunk`` (default ``solver.chunk_frames``,
        made a divisor of the frame count by :func:`even_chunk`), stopping at the first
        frame whose status is bad (it is not kept).

        ``start_frame``: frames already run (a resumed run), and ``frames`` their host frame
        records (default: the frame record of ``state``).  An interrupt (Ctrl-C, or a SIGTERM
        turned into one) stops the run after the chunk in progress is dropped:
        ``Outcome.interrupted`` is set and the outcome holds the last good state."""
        scene = self.sim.scene
        frames = list(frames) if frames is not None else [self.initial_frame(state, nbrs)]
        total = start_frame + n_frames
        chunk = even_chunk(total, chunk or scene.config.solver.chunk_frames)
        wall, error, done, interrupted, stopped = 0.0, None, 0, False, None
        with _progress(self.progress, total * scene.config.solver.frame_interval) as bar:
            task = bar.add_task("run", total=total, completed=start_frame, sim_time=float(state.time), rate=0.0)
            try:
                while done < n_frames:
                    k = min(chunk, n_frames - done)
                    try:
                        step = self.advance(state, nbrs, records, chunk, active=k)
                    except NeighbourOverflow as e:
                        error = str(e)
                        break
                    wall += step.wall
                    fr = {name: np.asarray(v) for name, v in step.frames.items()}
                    bad = np.nonzero(fr["status"])[0]
                    if bad.size:
                        first = int(bad[0])
                        frames.append({name: v[:first] for name, v in fr.items()})
                        new = step.state
                        kept = float(np.concatenate([f["time"] for f in frames])[-1])
                        error = (f"unstable at step {int(new.bad_step)} (t = {int(new.bad_step) * scene.dt:.5g} s): "
                                 f"{Status.describe(int(new.bad_status))}; first bad particle "
                                 f"{int(new.bad_particle)}; output keeps frames up to t = {kept:.5g} s")
                        done += first
                        break
                    frames.append(fr)
                    state, nbrs, records = step.state, step.nbrs, step.records
                    done += k
                    if self.on_frames is not None:
                        self.on_frames(fr, state, nbrs, records, start_frame + done)
                    bar.update(task, completed=start_frame + done, sim_time=float(state.time),
                               rate=done * scene.steps_per_frame / max(wall, 1e-9))
                    if done < n_frames and self.until is not None:
                        why = self.until(records)
                        if why:
                            stopped = f"stopped at t = {float(state.time):.4g} s, before solver.t_end: {why}"
                            break
            except KeyboardInterrupt:
                interrupted = True
        out = {name: np.concatenate([f[name] for f in frames]) for name in frames[0]}
        stats = {"steps": done * scene.steps_per_frame, "wall_time": wall, "compile_time": self.compile_time,
                 "rebuilds": int(nbrs.rebuilds), "reallocations": self.reallocations,
                 "reallocated_at": list(self.reallocated_at), "pair_capacity": nbrs.capacity,
                 "capacity_factor": self.capacity, "frames_done": start_frame + done, "stopped": stopped,
                 "overflow_time": self.overflow_time, "reallocation_time": self.reallocation_time}
        return Outcome(out, state, nbrs, records, error, stats, interrupted)


def _observers_finished(sim):
    """A check of the observers that can end a run (``finished(records)``), or None."""
    ends = [o for o in sim.observers if hasattr(o, "finished")]
    if not ends:
        return None

    def until(records):
        for o in ends:
            why = o.finished({k: np.asarray(v) for k, v in records[o.name].items()})
            if why:
                return why
        return None
    return until


def _progress(enabled, total_time):
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn
    return Progress(TextColumn("[bold]t = {task.fields[sim_time]:.4f} / " + f"{total_time:.4g} s"),
                    BarColumn(), TextColumn("{task.fields[rate]:.0f} steps/s"), TextColumn("ETA"),
                    TimeRemainingColumn(), disable=not enabled, transient=False)


class Reallocating:
    """A compiled function (or object of functions) of the neighbour buffers' head-room,
    re-made larger whenever a result reports a neighbour overflow (never accepted): for
    whole rollouts that are evaluated or differentiated as one function (the design loss
    and its gradient).

    Args:
      make: ``capacity -> fn``: builds the (jitted) function(s) for a head-room.
      capacity: the first head-room.
      overflowed: ``result -> bool``: whether a result's status is an overflow alone (used
        by ``__call__``; :meth:`run` takes its own).
      grow: the factor per re-allocation.  limit: give up above this head-room.
      log: called with a line at every re-allocation.
    """

    def __init__(self, make, capacity: float, overflowed=None, grow: float = 1.5, limit: float = 8.0, log=None):
        self.make, self.capacity, self.overflowed = make, capacity, overflowed
        self.grow, self.limit, self.log = grow, limit, log
        self.fn = make(capacity)

    def regrow(self):
        """Re-make the function with ``grow`` times the head-room."""
        if self.capacity > self.limit:
            raise NeighbourOverflow("the neighbour list keeps overflowing after re-allocation")
        self.capacity *= self.grow
        if self.log is not None:
            self.log(f"neighbour list overflowed: re-allocating with capacity factor {self.capacity:.2f}")
        self.fn = self.make(self.capacity)

    def run(self, call, overflowed):
        """``call(fn)``, repeated with a larger head-room while ``overflowed(result)``."""
        while True:
            out = call(self.fn)
            if overflowed(out):
                self.regrow()
                continue
            return out

    def __call__(self, *args):
        return self.run(lambda fn: fn(*args), self.overflowed)


def overflow_only(status) -> bool:
    """Whether a status bitmask is a neighbour overflow and nothing else."""
    return int(status) == Status.NEIGHBOUR_OVERFLOW
