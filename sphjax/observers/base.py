"""What an observer is: something a run records while it runs, without changing it (the
shore-impulse record, probes).

An observer sees each step through an :class:`Observation` and returns that step's record;
the rollout integrates the records over the steps with the observer's ``accumulate``, in a
pytree of its own (``records[name]``), apart from the particle state.  Scenes that do not
list an observer compile none of it.
"""
from __future__ import annotations

import dataclasses
from typing import ClassVar


@dataclasses.dataclass(frozen=True)
class Observation:
    """One step as an observer sees it, at the end of the step.

    Attributes:
      scene, params: the scene and the params at the time of evaluation (moving walls
        where they stand).
      position: (N, D) m, mass (N,) kg, pressure (N,) Pa: the state the rates were
        evaluated at (storage order); velocity: (N, D) m/s at the end of the step.
      particle_id: (N,) int32, each stored particle's original index.
      rates: the rates' by-products (:class:`sphjax.rates.RatesAux`): the walls' geometry
        and each body's share of the wall forces.
      time: () s, the time of the end of the step.  dt: () s, the step.
    """

    scene: object
    params: object
    position: object
    mass: object
    pressure: object
    particle_id: object
    rates: object
    time: object
    dt: object
    velocity: object = None


class Observer:
    """Base class of observers.

    Class attribute ``name``: the name a scene's ``effects`` list gives it; ``section``: its
    config section.  Hooks: ``init(n_particles, dtype)`` -> the zeroed running record (a
    pytree); ``observe(obs)`` -> this step's record; ``accumulate(running, step, obs)`` -> the
    running record with this step's added (inside jit); ``to_dataset(records)`` and
    ``summary(records)`` -> the host-side forms.
    """

    name: ClassVar[str] = "observer"
    section: ClassVar[str | None] = None

    @classmethod
    def from_scene(cls, scene) -> "Observer":
        return cls(scene)

    def __init__(self, scene):
        self.scene = scene

    def init(self, n_particles: int, dtype):
        raise NotImplementedError

    def observe(self, obs: Observation):
        raise NotImplementedError

    def accumulate(self, running, step, obs: Observation):
        raise NotImplementedError

    def to_dataset(self, records):
        return None

    def summary(self, records) -> str:
        return ""
