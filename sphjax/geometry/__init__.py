"""Geometry as signed distance: analytic primitives, the shape definitions built on them,
sampled grids, and coasts imported from meshes, rasters and profiles."""
from sphjax.geometry.sdf import (box, capsule, cylinder, halfspace, rounded_box, safe_norm, smooth_subtract,
                                 smooth_union, sphere)
from sphjax.geometry.shapes import SHAPES, shape_of, shape_sdf

__all__ = ["SHAPES", "box", "capsule", "cylinder", "halfspace", "rounded_box", "safe_norm", "shape_of",
           "shape_sdf", "smooth_subtract", "smooth_union", "sphere"]
