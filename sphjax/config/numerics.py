"""The numerics of a scene: resolution, kernels, equation of state, density method, time
stepping and the neighbour list.  (What is simulated is in :mod:`sphjax.config.case`.)"""
from __future__ import annotations

from typing import Literal, Optional, Union

from pydantic import Field, field_validator, model_validator

from sphjax.config.base import Model


class Particles(Model):
    """``spacing`` dx (m) of the initial lattice and ``hdx``: the smoothing length h = hdx dx."""
    spacing: float = Field(gt=0, description="lattice spacing dx in m")
    hdx: float = Field(1.3, gt=0.5, le=4.0, description="smoothing length h = hdx * dx")


class EOSConfig(Model):
    """Equation of state: ``tait`` or ``linear``; the sound speed c0 is ``sound_speed``, or
    ``speed_factor`` x ``max_speed`` (the expected largest flow speed, by default derived
    from gravity and the fluid's height or initial flow)."""
    type: Literal["tait", "linear"] = "tait"
    gamma: float = Field(7.0, gt=0)
    sound_speed: Optional[float] = Field(None, gt=0)
    speed_factor: float = Field(10.0, ge=10.0, description="c0 = speed_factor * max_speed")
    max_speed: Optional[float] = Field(None, gt=0, description="expected maximum flow speed, m/s")
    background_pressure: float = Field(0.0, ge=0)
    allow_tension: bool = Field(False, description=(
        "False (free-surface flows): pressure is clamped at >= 0 and continuity density floored at "
        "rho0, so splashed particles are not pulled back by tension; True for confined flows that "
        "need negative pressure (Taylor-Green)"))


class Kernels(Model):
    """The smoothing kernel of each quantity: ``default``, and optionally ``density``
    (summation density), ``pressure`` (the pressure gradient and everything else) and
    ``viscosity`` (the laminar viscous term)."""
    default: str = "cubic_spline"
    density: Optional[str] = None
    pressure: Optional[str] = None
    viscosity: Optional[str] = None

    def for_quantity(self, q: str) -> str:
        return getattr(self, q) or self.default


class DensityConfig(Model):
    """``continuity`` (density evolved by the continuity equation) or ``summation``."""
    method: Literal["continuity", "summation"] = "continuity"


class Neighbours(Model):
    """The neighbour list (LP grid): Verlet ``skin`` in units of h, buffer head-room
    ``capacity_factor``, ``count_jitter`` of the allocation count, cell ``reorder`` and the
    pair ``format`` (``half``: each pair once; ``full``: both ways)."""
    skin: float = Field(0.25, ge=0, le=2.0, description="Verlet skin in units of h")
    capacity_factor: float = Field(1.15, ge=1.0, le=10.0)
    count_jitter: float = Field(0.0, ge=0.0, le=0.5, description=(
        "jitter (lattice spacings) of a second partner count at allocation; > 0 where a "
        "lattice start's degenerate counts under-size the rows (see neighbors.capacity)"))
    reorder: bool = True
    format: Literal["half", "full"] = "half"


class Solver(Model):
    """Time stepping: run to ``t_end`` saving a frame every ``frame_interval`` (s), with
    dt = ``dt_factor`` h / (c0 + v_max) unless a fixed ``dt`` is given; ``checkpoint``: what
    reverse mode rematerialises; ``chunk_frames``: frames per compiled call of a run."""
    t_end: float = Field(gt=0)
    frame_interval: float = Field(gt=0, description="time between saved frames, s")
    dt_factor: float = Field(0.25, gt=0, le=0.4, description="C in dt = C h / (c0 + v_max)")
    dt: Optional[float] = Field(None, gt=0)
    checkpoint: Union[bool, Literal["nested", "frames", "steps", "none"]] = Field("nested", description=(
        "reverse-mode rematerialisation: nested (or true) checkpoints each frame and each step, "
        "frames only each frame, steps only each step, none (or false) nothing (Simulation.frame_fn)"))
    chunk_frames: int = Field(5, ge=1)

    @model_validator(mode="after")
    def _frames_fit(self):
        if self.frame_interval > self.t_end * (1 + 1e-9):
            raise ValueError(f"solver.frame_interval = {self.frame_interval:g} s is longer than solver.t_end = "
                             f"{self.t_end:g} s: the run would save no frame before its end")
        return self

    @field_validator("checkpoint")
    @classmethod
    def _checkpoint_policy(cls, v):
        """true / false are spelled nested / none from here on."""
        return {True: "nested", False: "none"}.get(v, v) if isinstance(v, bool) else v
