"""Typed, validated configs: YAML in, frozen pydantic objects out.

The physical case (:mod:`~sphjax.config.case`) apart from the numerics
(:mod:`~sphjax.config.numerics`), the effects' sections (:mod:`~sphjax.config.effects`)
and the output (:mod:`~sphjax.config.output`), assembled in :class:`SceneConfig`.  Unknown
keys and out-of-range values raise :class:`ConfigError` naming the key's dotted path;
``--set a.b=value`` overrides are applied before validation (:mod:`~sphjax.config.load`).
"""
from sphjax.config.base import Model
from sphjax.config.case import Coast, Domain, FluidBlock, InitialFlow, Material, Solid, Wavemaker
from sphjax.config.effects import (EFFECT_NAMES, ArtificialViscosity, Damping, DensityDiffusion, Impulse, Inundation, Protected,
                                   Shifting, WallFriction, Walls)
from sphjax.config.load import (apply_overrides, config_path, format_error, load_config, parse_config,
                                parse_override, read_yaml)
from sphjax.config.numerics import DensityConfig, EOSConfig, Kernels, Neighbours, Particles, Solver
from sphjax.config.output import OUTPUT_FIELDS, Output
from sphjax.config.scene import SceneConfig
from sphjax.data import resolve_data_path
from sphjax.errors import ConfigError

__all__ = ["EFFECT_NAMES", "OUTPUT_FIELDS", "ArtificialViscosity", "Coast", "ConfigError", "Damping",
           "DensityConfig", "DensityDiffusion", "Domain", "EOSConfig", "FluidBlock", "Impulse", "InitialFlow", "Inundation",
           "Kernels", "Material", "Model", "Neighbours", "Output", "Particles", "Protected", "SceneConfig",
           "Shifting", "Solid", "Solver", "WallFriction", "Walls", "Wavemaker", "apply_overrides", "config_path",
           "format_error", "load_config", "parse_config", "parse_override", "read_yaml", "resolve_data_path"]
