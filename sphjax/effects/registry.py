"""The effects a scene's ``effects`` list can name, by name, and the list a scene's step is
composed of."""
from __future__ import annotations

from sphjax.effects.base import Effect
from sphjax.effects.damping import DampingZone
from sphjax.effects.density import Continuity, FourtakasDiffusion, MolteniDiffusion
from sphjax.effects.friction import WallFriction
from sphjax.effects.gravity import Gravity
from sphjax.effects.pressure import Pressure
from sphjax.effects.shifting import ParticleShifting
from sphjax.effects.viscosity import ArtificialViscosity, LaminarViscosity
from sphjax.effects.walls import Walls
from sphjax.effects.wavemaker import PistonWavemaker

#: name -> effect class (each built from its config section by ``from_scene``)
REGISTRY: dict[str, type[Effect]] = {cls.name: cls for cls in (
    Gravity, Pressure, ArtificialViscosity, LaminarViscosity, MolteniDiffusion, FourtakasDiffusion, Walls,
    WallFriction, DampingZone, ParticleShifting, PistonWavemaker)}


def effects_for(scene) -> list[Effect]:
    """The effects a scene's step is composed of, in order (the continuity equation first with
    continuity density); names of observers (:mod:`sphjax.observers`) are left out."""
    out = [Continuity.from_scene(scene)] if scene.density_method == "continuity" else []
    return out + [REGISTRY[name].from_scene(scene) for name in scene.effects if name in REGISTRY]
