"""Piston wavemaker: a vertical wall at x = X(t) that moves with velocity U(t) and pushes the
water (Goring's solitary-wave paddle, or a paddle trajectory read from a file).

The paddle is one more body of the walls (a ``piston`` :class:`~sphjax.scene.WallBody`
that replaces the domain's lower x face), so every effect's wall terms treat it like a
static wall, with the ghosts' velocity mirrored about the paddle's velocity (the relative
normal velocity (v - U).n enters the continuity and viscous wall terms) and a position
projection that never lets a particle behind it.  This effect adds no force of its own: its
``kinematics`` hook gives the paddle's position and velocity at the time of evaluation,
which the step passes to the walls as ``Params.moving["wavemaker"]``.
"""
from __future__ import annotations

import dataclasses
from typing import ClassVar

import jax.numpy as jnp

from sphjax.effects.base import Effect


@dataclasses.dataclass(frozen=True)
class PistonWavemaker(Effect):
    """The ``wavemaker.piston`` effect; ``motion``: the paddle's :class:`~sphjax.scene.PaddleMotion`."""
    motion: object = None

    name: ClassVar[str] = "wavemaker.piston"

    @classmethod
    def from_scene(cls, scene):
        return cls(motion=scene.wavemaker)

    def kinematics(self, time):
        """Paddle state at ``time`` (s, a scalar array): {"wavemaker": {"position": X in m,
        "velocity": U in m/s along +x}}, scalars of ``time``'s dtype."""
        dt = jnp.asarray(time).dtype
        x, u = self.motion.at(jnp.asarray(time, dt))
        return {"wavemaker": {"position": jnp.asarray(x, dt), "velocity": jnp.asarray(u, dt)}}
