"""What a run records while it runs, through its own hook (:mod:`.base`): the shore-impulse
record (:mod:`.impulse`) and the onshore inundation record (:mod:`.inundation`)."""
from sphjax.observers.base import Observation, Observer
from sphjax.observers.impulse import ImpulseRecord
from sphjax.observers.inundation import InundationRecord

#: name -> observer class (each built from its config section by ``from_scene``)
OBSERVERS: dict[str, type[Observer]] = {cls.name: cls for cls in (ImpulseRecord, InundationRecord)}


def observers_for(scene) -> list[Observer]:
    """The observers a scene lists (in its ``effects`` list), in order."""
    return [OBSERVERS[name].from_scene(scene) for name in scene.effects if name in OBSERVERS]


__all__ = ["OBSERVERS", "ImpulseRecord", "InundationRecord", "Observation", "Observer", "observers_for"]
