"""Breakwater design by gradient: the accumulated shore impulse as a differentiable function
of a structure's shape parameters, minimised with optax under a material budget, bounds,
keep-out zones and the rule that the structure stays wet.

:mod:`.config` (the study's config), :mod:`.problem` (loading a study; the structure's
material, footprint and wet stretch), :mod:`.loss` (the objective), :mod:`.gradients`
(central differences), :mod:`.constraints` (values, penalty, projection, and the optax
transformations that enforce them), :mod:`.study` (the optimisation loop) and :mod:`.io`
(design.nc, the best design and its figure).
"""
from sphjax.design.config import DesignConfig
from sphjax.design.constraints import constraint_values, penalty, project, slide_along
from sphjax.design.gradients import central_difference_fn
from sphjax.design.io import best_scene_dict, comparison_figure, design_dataset, shore_profile
from sphjax.design.loss import displaced_mass, loss_fn, open_water_scene
from sphjax.design.problem import Study, footprint, load_study, material, members_mesh_of, wet_interval
from sphjax.design.study import make_optimizer, run_study


def with_variables(params, structure, variables: dict):
    """``params`` with the structure's design variables replaced (``Params.with_solid``)."""
    return params.with_solid(structure, variables)


__all__ = ["DesignConfig", "Study", "best_scene_dict", "central_difference_fn", "comparison_figure",
           "constraint_values", "design_dataset", "displaced_mass", "footprint", "load_study", "loss_fn",
           "make_optimizer", "material", "members_mesh_of", "open_water_scene", "penalty", "project", "run_study", "shore_profile",
           "slide_along", "wet_interval", "with_variables"]
