"""The ``impulse`` effect: an observer, not a force.  Listing it makes the walls effect
return its per-body split and the step accumulate the shore-impulse record of
:mod:`sphjax.impulse`; scenes that do not list it compile none of that."""
from __future__ import annotations

import dataclasses

from sphjax.effects.base import Effect


@dataclasses.dataclass(frozen=True)
class ImpulseRecord(Effect):
    name: str = "impulse"
