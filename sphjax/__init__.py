"""sphjax: differentiable weakly compressible SPH in JAX.

Typical use::

    scene = sphjax.load_scene("dam_break_2d")          # a bundled scene, or a YAML path
    result = sphjax.run(scene)
    ds = result.to_xarray()

For differentiation, the pure functions of ``sim = sphjax.build(scene)``: ``sim.init()``,
``sim.step_fn``, ``sim.frame_fn``, ``sim.rollout_fn``.
"""
from sphjax import _clock  # noqa: F401  (first: it notes when the import began)
from sphjax.config import ConfigError, SceneConfig, load_config, parse_config
from sphjax.errors import GeometryError, SimulationUnstable
from sphjax.params import Params
from sphjax.runner import Result, run
from sphjax.scene import Scene, build_scene, load_scene
from sphjax.simulate import Simulation, build
from sphjax.state import ParticleState, Status
from sphjax.xla import enable_compilation_cache, jit

__all__ = ["ConfigError", "GeometryError", "Params", "ParticleState", "Result", "Scene", "SceneConfig", "Simulation",
           "SimulationUnstable", "Status", "build", "build_scene", "enable_compilation_cache", "jit", "load_config",
           "load_scene", "parse_config", "run"]
from sphjax.version import __version__  # noqa: E402
