"""Uniform body force g (a differentiable parameter, ``Params.gravity``)."""
from __future__ import annotations

import dataclasses
from typing import ClassVar

import jax.numpy as jnp

from sphjax.effects.base import Effect


@dataclasses.dataclass(frozen=True)
class Gravity(Effect):
    """a_i += g, with g = ``Params.gravity`` (D,) m/s^2 (the scene's ``gravity`` vector)."""
    name: ClassVar[str] = "gravity"

    def particle(self, ctx):
        return {"acceleration": jnp.broadcast_to(ctx.params.gravity, ctx.velocity.shape)}
