"""A design problem: the study's config and scene loaded and checked, and what the designed
structure is, through its shape definition (:mod:`sphjax.geometry.shapes`): its material
(area or volume), its footprint, and where it may stand (the wet stretch of the coast)."""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
from pydantic import ValidationError

from sphjax.config import apply_overrides, config_path, format_error, load_config, read_yaml
from sphjax.data import CONFIG_DIR
from sphjax.design.config import DesignConfig
from sphjax.errors import ConfigError
from sphjax.geometry.shapes import shape_of
from sphjax.observers import impulse
from sphjax.scene import MAX_NODES, Scene, build_scene, solid_sdf_np


@dataclasses.dataclass
class Study:
    """A loaded design study: its config, the scene, the file it came from and the scene's
    config as written (a dict; the best design's config is made from it)."""

    config: DesignConfig
    scene: Scene
    path: Path
    scene_raw: dict

    @property
    def structure(self) -> str:
        return self.config.structure

    @property
    def shape(self):
        """The designed structure's shape definition."""
        return structure_shape(self.scene, self.config.structure)


def members_mesh_of(conf: DesignConfig, source: str = "design file"):
    """The study's ``members`` mesh (``parallel.members_axis: devices``), or None.

    Raises:
      ConfigError: ``parallel.devices`` asks for more devices than JAX sees."""
    if conf.parallel.members_axis == "none":
        return None
    from sphjax.parallel import members_mesh
    try:
        return members_mesh(conf.parallel.devices)
    except ValueError as e:
        raise ConfigError(f"{source}: {e}") from None


def structure_shape(scene, name: str):
    """The shape definition of the wall body ``name``."""
    return shape_of(next(b for b in scene.walls if b.name == name).kind)


def load_study(path, overrides: list[str] | None = None, max_nodes: int | None = MAX_NODES) -> Study:
    """Read a design YAML (or a bundled study by name), load its scene (relative to it) and
    check the names it uses.

    With a pathwise gradient the study's scene gets ``walls.body_axis: true`` unless its
    config sets it (the wall terms over the body axis: the same maths, reverse mode faster;
    docs/walls.md); ``Study.scene_raw`` (the best design's config) stays as written."""
    path = config_path(path, "design file")
    raw = read_yaml(path, "design file")
    if "scene" not in raw and ("dim" in raw or "fluid" in raw):
        raise ConfigError(f"{str(path)!r} is a scene, not a design study (it names no scene: to run it, "
                          f"sphjax run {path.stem if path.parent == CONFIG_DIR else path})")
    raw = apply_overrides(raw, overrides or [])
    try:
        conf = DesignConfig.model_validate(raw)
    except ValidationError as e:
        raise ConfigError(format_error(e, str(path))) from None
    sconf = load_config((path.parent / conf.scene).resolve(), conf.set)
    names = [s.name for s in sconf.solids]
    if conf.structure not in names:
        raise ConfigError(f"{path}: structure: no solid named {conf.structure!r} in {conf.scene}; "
                          f"solids are {names or 'none'}")
    if "impulse" not in sconf.effects:
        raise ConfigError(f"{path}: the scene {conf.scene} must list the 'impulse' effect")
    shape = next(s.shape for s in sconf.solids if s.name == conf.structure)
    p = shape.params()
    for k, b in conf.variables.items():
        if k not in p:
            raise ConfigError(f"{path}: variables.{k}: the {shape.type} {conf.structure!r} has parameters "
                              f"{', '.join(p)}")
        lo, hi = np.broadcast_to(b.lower, np.shape(p[k])), np.broadcast_to(b.upper, np.shape(p[k]))
        if np.any(lo > hi):
            raise ConfigError(f"{path}: variables.{k}: lower > upper")
    dump = sconf.model_dump(mode="json")        # as written (the best design's config is a forward run)
    if conf.smoothing.gradient == "pathwise" and sconf.walls.body_axis is None:
        # reverse mode of the wall terms is faster over the body axis
        sconf = sconf.model_copy(update={"walls": sconf.walls.model_copy(update={"body_axis": True})})
    members_mesh_of(conf, str(path))            # as many devices as it asks for
    scene = build_scene(sconf, max_nodes=max_nodes)
    try:        # the loss's part (default: the shore) must be one the record keeps on its own
        impulse.part_index(scene, conf.loss.part or impulse.shore_name(scene))
    except KeyError as e:
        raise ConfigError(f"{path}: loss.part: {e.args[0]}") from None
    return Study(conf, scene, path, dump)


def material(scene, params, structure):
    """Cross-section area (2D, m^2) or volume (3D, m^3) of the structure."""
    return structure_shape(scene, structure).material(params.solids[structure], scene.dim)


def footprint(scene, params, structure):
    """Plan-view extent of the structure: (lower, upper) along x in 2D; in 3D the corners
    (4, 2) of its (rotated) footprint."""
    return structure_shape(scene, structure).footprint(params.solids[structure], scene.dim)


def wet_interval(scene, structure=None):
    """x range (2D) where the still-water line lies outside every solid but ``structure``:
    where the ground is below the water, so a structure's footprint may sit there."""
    levels = [b.region.level for b in scene.config.fluid if b.region.type == "water"]
    if not levels:
        return float(scene.lower[0]), float(scene.upper[0])
    conf = scene.config.model_copy(update={"solids": [s for s in scene.config.solids if s.name != structure]})
    f = solid_sdf_np(conf, scene.grids)
    if f is None:
        return float(scene.lower[0]), float(scene.upper[0])
    xs = np.linspace(scene.lower[0], scene.upper[0], 2001)
    wet = f(np.stack([xs, np.full_like(xs, levels[0])], axis=1)) > 0
    if not wet.any():
        return float(scene.lower[0]), float(scene.upper[0])
    # the wet stretch that holds the most water: the longest run of wet samples
    edges = np.flatnonzero(np.diff(np.concatenate([[0], wet.astype(int), [0]])))
    runs = edges.reshape(-1, 2)
    k = int(np.argmax(runs[:, 1] - runs[:, 0]))
    return float(xs[runs[k, 0]]), float(xs[runs[k, 1] - 1])
