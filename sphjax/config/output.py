"""Where a run's output goes and which optional per-particle fields it holds."""
from __future__ import annotations

from typing import Literal, Optional

from pydantic import Field

from sphjax.config.base import Model

OUTPUT_FIELDS = ("colour", "free_surface")


class Output(Model):
    """Where a run goes and which optional per-particle fields ``result.nc`` gets besides the
    state: ``colour`` (the SPH colour function c_i = sum_j V_j W_ij, the walls' ghosts
    included) and ``free_surface`` (1 where c_i < ``free_surface_threshold``; by default
    midway between the bulk value 1 and that of the top layer under a flat surface, which
    depends on the kernel and h/dx: 0.90 for Wendland C2 at h = 1.3 dx)."""
    dir: Optional[str] = None
    fields: list[Literal["colour", "free_surface"]] = []
    free_surface_threshold: Optional[float] = Field(None, gt=0, lt=1)
