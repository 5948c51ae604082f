"""The base of every config model: frozen, unknown keys rejected, and the length check of
coordinate vectors against the scene's dimension."""
from __future__ import annotations

from pydantic import BaseModel, ConfigDict

Vec = list[float]


class Model(BaseModel):
    """A frozen config section; unknown keys are errors that name their path, and every
    number must be finite (``inf`` and ``nan`` are refused where they are read)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


def check_len(path: str, vec, dim: int):
    """Raise ValueError naming ``path`` unless ``vec`` has ``dim`` components."""
    if len(vec) != dim:
        raise ValueError(f"{path} has {len(vec)} components but dim is {dim}")
