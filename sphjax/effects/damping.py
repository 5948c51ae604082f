"""Damping zone: a sponge layer that absorbs waves at the offshore end of a long run.

a_i -= rate * s(x_i)^2 * v_i, with s rising linearly from 0 at ``start`` to 1 at ``end``
along ``axis`` (either direction), so reflections do not pollute long runs.
"""
from __future__ import annotations

import dataclasses
from typing import ClassVar

import jax.numpy as jnp

from sphjax.effects.base import Effect


@dataclasses.dataclass(frozen=True)
class DampingZone(Effect):
    """The ``damping`` section: ``axis``, ``start`` and ``end`` (m) of the zone, ``rate`` (1/s)."""
    axis: int = 0
    start: float = 0.0
    end: float = 1.0
    rate: float = 10.0

    name: ClassVar[str] = "damping"
    section: ClassVar[str] = "damping"

    def particle(self, ctx):
        x = ctx.position[:, self.axis]
        s = jnp.clip((x - self.start) / (self.end - self.start), 0.0, 1.0)
        return {"acceleration": -self.rate * (s * s)[:, None] * ctx.velocity}
