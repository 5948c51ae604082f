"""sphjax: differentiable weakly compressible SPH in JAX.

Typical use::

    scene = sphjax.load_scene("configs/dam_break_2d.yaml")
    result = sphjax.run(scene)
    ds = result.to_xarray()
"""
from sphjax.config import ConfigError, SceneConfig, load_config, parse_config
from sphjax.runner import Result, SimulationUnstable, run
from sphjax.scene import Scene, build_scene, load_scene
from sphjax.simulate import Simulation, build, enable_compilation_cache, jit
from sphjax.state import ParticleState, Status

__all__ = ["ConfigError", "ParticleState", "Result", "Scene", "SceneConfig", "Simulation", "SimulationUnstable",
           "Status", "build", "build_scene", "enable_compilation_cache", "jit", "load_config", "load_scene",
           "parse_config", "run"]
__version__ = "0.1.0"
