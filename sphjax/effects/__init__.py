"""Physics terms, one module each; the scene's effect list picks them at trace time.

Each effect owns all of its terms, those against the walls included (:mod:`.base` lists the
hooks); :mod:`.registry` maps the names a config uses to the effect classes.
"""
from sphjax.effects.base import QUANTITIES, Effect, PairContext, ParticleContext
from sphjax.effects.registry import REGISTRY, effects_for

__all__ = ["QUANTITIES", "REGISTRY", "Effect", "PairContext", "ParticleContext", "effects_for"]
