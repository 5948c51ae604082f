"""Piston wavemaker: a vertical wall at x = X(t) that moves with velocity U(t) and pushes the
water (Goring's solitary-wave paddle, or a paddle trajectory read from a file).

The paddle is one more body of the walls effect (a ``piston`` :class:`~sphjax.scene.WallBody`
that replaces the domain's lower x face), so it gets the same mirror-lattice wall terms as a
static wall, with the ghosts' velocity mirrored about the paddle's velocity (the relative
normal velocity (v - U).n enters the continuity and viscous wall terms) and a position
projection that never lets a particle behind it.  This effect adds no force of its own: its
``kinematics`` hook gives the paddle's position and velocity at the time of evaluation,
which the step passes to the walls as ``params["wavemaker"]``.
"""
from __future__ import annotations

import dataclasses

import jax.numpy as jnp

from sphjax.effects.base import Effect


@dataclasses.dataclass(frozen=True)
class PistonWavemaker(Effect):
    """The ``wavemaker.piston`` effect (see the module docstring)."""

    name: str = "wavemaker.piston"

    def kinematics(self, scene, time):
        """Paddle state at ``time`` (s, a scalar array): {"wavemaker": {"position": X in m,
        "velocity": U in m/s along +x}}, scalars of ``time``'s dtype."""
        motion = scene.wavemaker
        dt = jnp.asarray(time).dtype
        x, u = motion.at(jnp.asarray(time, dt))
        return {"wavemaker": {"position": jnp.asarray(x, dt), "velocity": jnp.asarray(u, dt)}}
