"""The shapes of solids and fluid regions: one typed definition per shape, which knows its
config form, its differentiable parameters, its signed distance, and (for structures) its
material (area or volume) and plan-view footprint.

A shape's config form is a pydantic model (``type: mound`` in a scene file); ``params()``
turns it into the SDF's parameters (numpy arrays, SI units), which become the
differentiable ``Params.solids[name]``.  Everything that needs to know what a shape is (the
scene's walls, the fluid fill, the design study's budget, keep-out and projection, the best
design's config) asks its definition here, through :func:`shape_of`.
"""
from __future__ import annotations

import functools
import os
from typing import ClassVar, Literal, Optional, Union

import jax.numpy as jnp
import numpy as np
from pydantic import Field, field_validator, model_validator

from sphjax.config.base import Model, Vec
from sphjax.geometry import sdf as lib
from sphjax.geometry.grid import grid_sdf


class Shape(Model):
    """Base of the shape definitions.

    Class attributes:
      parameters: names of the SDF's parameters, in the order :meth:`sdf` reads them.
      sizes: the parameters that set how much material the shape holds (a design budget is
        met by scaling them together).
    """

    parameters: ClassVar[tuple[str, ...]] = ()
    sizes: ClassVar[tuple[str, ...]] = ()

    @property
    def kind(self) -> str:
        return self.type

    @classmethod
    def kind_name(cls) -> str:
        """The config ``type`` of this shape."""
        return cls.model_fields["type"].annotation.__args__[0]

    def params(self) -> dict:
        """The SDF's parameters from the config form: name -> numpy array (m, rad)."""
        return {k: np.asarray(getattr(self, k), float) for k in self.parameters}

    def vectors(self) -> dict:
        """Config coordinate vectors (name -> list) whose length must equal the scene's dim."""
        return {}

    def plan_vectors(self) -> dict:
        """Config vectors in plan view (length dim - 1)."""
        return {}

    def bounds(self, lower, upper):
        """(lower, upper) corners of a box that holds the shape, within the domain [lower, upper]."""
        return np.asarray(lower, float), np.asarray(upper, float)

    @classmethod
    def with_values(cls, raw: dict, values: dict) -> dict:
        """The raw config dict ``raw`` of this shape with SDF parameters set to ``values``
        (the inverse of :meth:`params`, e.g. for the best design's config)."""
        out = dict(raw)
        for k, v in values.items():
            v = np.asarray(v, float)
            out[k] = v.tolist() if v.ndim else float(v)
        return out

    @staticmethod
    def sdf(x, p):
        """Signed distance (m, negative inside) at one point ``x`` (D,) for parameters ``p``."""
        raise NotImplementedError

    @classmethod
    def material(cls, p, dim: int):
        """Cross-section area (2D, m^2) or volume (3D, m^3) of the structure."""
        raise ValueError(f"no material measure for a {cls.kind_name()!r} structure")

    @classmethod
    def footprint(cls, p, dim: int):
        """Plan-view extent: (lower, upper) along x in 2D; in 3D the corners (4, 2)."""
        raise ValueError(f"no footprint for a {cls.kind_name()!r} structure")


# ---------------------------------------------------------------- primitives
class Box(Shape):
    """Axis-aligned box between the corners ``lower`` and ``upper`` (m)."""
    type: Literal["box"]
    lower: Vec
    upper: Vec

    parameters: ClassVar = ("center", "half_size")
    sizes: ClassVar = ("half_size",)

    @model_validator(mode="after")
    def _order(self):
        if len(self.lower) != len(self.upper) or any(a >= b for a, b in zip(self.lower, self.upper)):
            raise ValueError("box needs lower < upper in every coordinate, with equal lengths")
        return self

    def params(self):
        lo, hi = np.asarray(self.lower, float), np.asarray(self.upper, float)
        return {"center": 0.5 * (lo + hi), "half_size": 0.5 * (hi - lo)}

    def vectors(self):
        return {"lower": self.lower, "upper": self.upper}

    def bounds(self, lower, upper):
        return np.asarray(self.lower, float), np.asarray(self.upper, float)

    @classmethod
    def with_values(cls, raw, values):
        out = dict(raw)
        lo, hi = np.asarray(raw["lower"], float), np.asarray(raw["upper"], float)
        center, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        center = np.asarray(values.get("center", center), float)
        half = np.asarray(values.get("half_size", half), float)
        out["lower"], out["upper"] = (center - half).tolist(), (center + half).tolist()
        for k, v in values.items():
            if k not in ("center", "half_size"):
                v = np.asarray(v, float)
                out[k] = v.tolist() if v.ndim else float(v)
        return out

    @staticmethod
    def sdf(x, p):
        return lib.box(x, p["center"], p["half_size"])

    @classmethod
    def material(cls, p, dim):
        return jnp.prod(2.0 * p["half_size"])

    @classmethod
    def footprint(cls, p, dim):
        c, hs = p["center"], p["half_size"]
        if dim == 2:
            return c[0] - hs[0], c[0] + hs[0]
        return jnp.stack([c[:2] + jnp.stack([sx * hs[0], sy * hs[1]]) for sx in (-1, 1) for sy in (-1, 1)])


class RoundedBox(Box):
    """A box whose edges are rounded by ``radius`` (m); the outer extent stays the box's."""
    type: Literal["rounded_box"]
    radius: float = Field(gt=0)

    parameters: ClassVar = ("center", "half_size", "radius")
    sizes: ClassVar = ("half_size", "radius")

    def params(self):
        return {**super().params(), "radius": np.asarray(self.radius, float)}

    @staticmethod
    def sdf(x, p):
        return lib.rounded_box(x, p["center"], p["half_size"], p["radius"])


class Sphere(Shape):
    """Ball (a disc in 2D) of ``radius`` about ``center`` (m)."""
    type: Literal["sphere"]
    center: Vec
    radius: float = Field(gt=0)

    parameters: ClassVar = ("center", "radius")
    sizes: ClassVar = ("radius",)

    def vectors(self):
        return {"center": self.center}

    @staticmethod
    def sdf(x, p):
        return lib.sphere(x, p["center"], p["radius"])


class Halfspace(Shape):
    """The solid below the plane through ``point`` with outward ``normal`` (a sloped beach)."""
    type: Literal["halfspace"]
    point: Vec
    normal: Vec

    parameters: ClassVar = ("point", "normal")

    def vectors(self):
        return {"point": self.point, "normal": self.normal}

    @staticmethod
    def sdf(x, p):
        return lib.halfspace(x, p["point"], p["normal"])


class Capsule(Shape):
    """The segment from ``a`` to ``b`` thickened by ``radius`` (m)."""
    type: Literal["capsule"]
    a: Vec
    b: Vec
    radius: float = Field(gt=0)

    parameters: ClassVar = ("a", "b", "radius")
    sizes: ClassVar = ("radius",)

    def vectors(self):
        return {"a": self.a, "b": self.b}

    @staticmethod
    def sdf(x, p):
        return lib.capsule(x, p["a"], p["b"], p["radius"])


class Cylinder(Shape):
    """A cylinder with a vertical axis (the last coordinate) about ``center``; in 2D a rectangle."""
    type: Literal["cylinder"]
    center: Vec
    radius: float = Field(gt=0)
    half_height: float = Field(gt=0)

    parameters: ClassVar = ("center", "radius", "half_height")
    sizes: ClassVar = ("radius",)

    def vectors(self):
        return {"center": self.center}

    @staticmethod
    def sdf(x, p):
        return lib.cylinder(x, p["center"], p["radius"], p["half_height"])


# ---------------------------------------------------------------- breakwaters
class _Extruded(Shape):
    """A breakwater section; in 3D extruded over ``length`` along a crest turned by ``angle``
    degrees from the y axis (parameters ``half_length`` in m and ``angle`` in rad)."""

    @classmethod
    def with_values(cls, raw, values):
        out = dict(raw)
        for k, v in values.items():
            v = np.asarray(v, float)
            if k == "half_length":
                out["length"] = float(2 * v)
            elif k == "angle":
                out["angle"] = float(np.rad2deg(v))
            else:
                out[k] = v.tolist() if v.ndim else float(v)
        return out

    def plan_vectors(self):
        return {"center": self.center}

    @classmethod
    def _section_area(cls, p):
        raise NotImplementedError

    @classmethod
    def _half_width(cls, p):
        raise NotImplementedError

    @classmethod
    def material(cls, p, dim):
        area = cls._section_area(p)
        return area * (2.0 * p["half_length"]) if dim == 3 else area

    @classmethod
    def footprint(cls, p, dim):
        half, c = cls._half_width(p), p["center"]
        if dim == 2:
            return c[0] - half, c[0] + half
        ca, sa = jnp.cos(p["angle"]), jnp.sin(p["angle"])
        u, v = jnp.stack([ca, sa]), jnp.stack([-sa, ca])
        return jnp.stack([c + su * half * u + sv * p["half_length"] * v for su in (-1, 1) for sv in (-1, 1)])


class Mound(_Extruded):
    """Rubble-mound breakwater of trapezoidal section: crest ``crest_width`` wide at
    ``base + crest_height``, side slopes ``slope`` (horizontal : vertical).  ``center`` is
    [x] in 2D, [x, y] (middle of the crest) in 3D, where the crest is ``length`` long and
    turned by ``angle`` degrees from the y axis."""
    type: Literal["mound"]
    center: Vec
    base: float
    crest_height: float = Field(gt=0)
    crest_width: float = Field(ge=0)
    slope: float = Field(1.5, ge=0)
    length: float = Field(1.0, gt=0)
    angle: float = 0.0

    parameters: ClassVar = ("center", "base", "crest_height", "crest_width", "slope", "half_length", "angle")
    sizes: ClassVar = ("crest_height", "crest_width", "half_length")

    def params(self):
        return {"center": np.asarray(self.center, float), "base": np.asarray(self.base, float),
                "crest_height": np.asarray(self.crest_height, float),
                "crest_width": np.asarray(self.crest_width, float), "slope": np.asarray(self.slope, float),
                "half_length": np.asarray(0.5 * self.length, float), "angle": np.asarray(np.deg2rad(self.angle))}

    @staticmethod
    def sdf(x, p):
        return lib.mound(x, p["center"], p["base"], p["crest_height"], p["crest_width"], p["slope"],
                         p["half_length"], p["angle"])

    @classmethod
    def _section_area(cls, p):
        return lib.polygon_area(lib.mound_section(0.0, p["base"], p["crest_height"], p["crest_width"], p["slope"]))

    @classmethod
    def _half_width(cls, p):
        return 0.5 * p["crest_width"] + p["slope"] * p["crest_height"]


class CrestProfile(_Extruded):
    """Free-form breakwater: a section ``width`` wide on ``base`` whose crest passes through
    the control-point ``heights`` (above the base, equally spaced across the width);
    3D extrusion as for ``mound``."""
    type: Literal["crest_profile"]
    center: Vec
    base: float
    width: float = Field(gt=0)
    heights: list[float] = Field(min_length=1)
    length: float = Field(1.0, gt=0)
    angle: float = 0.0

    parameters: ClassVar = ("center", "base", "width", "heights", "half_length", "angle")
    sizes: ClassVar = ("width", "heights", "half_length")

    @field_validator("heights")
    @classmethod
    def _positive(cls, v):
        if any(h <= 0 for h in v):
            raise ValueError("crest_profile heights must be > 0")
        return v

    def params(self):
        return {"center": np.asarray(self.center, float), "base": np.asarray(self.base, float),
                "width": np.asarray(self.width, float), "heights": np.asarray(self.heights, float),
                "half_length": np.asarray(0.5 * self.length, float), "angle": np.asarray(np.deg2rad(self.angle))}

    @staticmethod
    def sdf(x, p):
        return lib.crest_profile(x, p["center"], p["base"], p["width"], p["heights"], p["half_length"], p["angle"])

    @classmethod
    def _section_area(cls, p):
        return lib.polygon_area(lib.crest_section(0.0, p["base"], p["width"], p["heights"]))

    @classmethod
    def _half_width(cls, p):
        return 0.5 * p["width"]


# ---------------------------------------------------------------- fluid only
class Water(Model):
    """Still water: everything in the domain below ``level`` (m, along the last axis,
    which must be vertical) and outside the solids, e.g. over a bathymetry."""
    type: Literal["water"]
    level: float

    @property
    def kind(self) -> str:
        return self.type

    def vectors(self):
        return {}


class Grid:
    """A sampled SDF (a coast): parameters ``origin``, ``spacing`` (D,) m and the node
    ``values`` (:func:`sphjax.geometry.grid.grid_sdf`).  Not a config form: coasts come from
    the ``coast`` section."""

    parameters = ("origin", "spacing", "values")

    @staticmethod
    def sdf(x, p):
        return grid_sdf(x, p["origin"], p["spacing"], p["values"])


class Mesh(Shape):
    """A closed triangle mesh (STL, OBJ, PLY, GLB, OFF, read by trimesh), the shape of a 3D
    rigid body: ``file`` scaled by ``scale`` (model units -> m: a number, or one factor per
    axis) and placed with its centre of volume at ``center`` (the body's origin).  Its signed
    distance is sampled once on a grid of ``sdf_spacing`` (default: the particle spacing)
    reaching 4 grid spacings beyond the mesh, kept on disk like a coast's, and interpolated
    trilinearly; the rigid-body engine collides the mesh's convex hull."""
    type: Literal["mesh"]
    file: str
    center: Vec
    scale: Union[float, list[float]] = 1.0
    repair: bool = False
    sdf_spacing: Optional[float] = Field(None, gt=0)

    parameters: ClassVar = ("center", "origin", "spacing", "values")

    @field_validator("scale")
    @classmethod
    def _positive_scale(cls, v):
        factors = v if isinstance(v, list) else [v]
        if len(factors) not in (1, 3) or any(f <= 0 for f in factors):
            raise ValueError("give a positive number, or three positive factors (x, y, z)")
        return v

    def vectors(self):
        return {"center": self.center}

    def mesh(self):
        """The watertight ``trimesh.Trimesh`` in metres, placed (a copy of the one read once per
        process)."""
        mesh = _centred_mesh(*self._key()).copy()
        mesh.apply_translation(np.asarray(self.center, float))
        return mesh

    def _key(self):
        path = os.path.abspath(self.file)
        try:
            stat = os.stat(path)
            stamp = (stat.st_mtime_ns, stat.st_size)
        except OSError:
            stamp = None
        scale = tuple(np.broadcast_to(np.asarray(self.scale, float), (3,)).tolist())
        return path, scale, self.repair, stamp

    def params(self):
        if self.sdf_spacing is None:
            from sphjax.errors import ConfigError
            raise ConfigError("a mesh body's shape needs sdf_spacing (a scene fills it from particles.spacing)")
        grid = _mesh_grid(*self._key(), self.sdf_spacing)       # about the centre of volume
        return {"center": np.asarray(self.center, float), "origin": grid.origin + np.asarray(self.center, float),
                "spacing": grid.spacing, "values": grid.values}

    def bounds(self, lower, upper):
        lo, hi = self.mesh().bounds
        return np.asarray(lo, float), np.asarray(hi, float)

    @staticmethod
    def sdf(x, p):
        return grid_sdf(x, p["origin"], p["spacing"], p["values"])


@functools.lru_cache(maxsize=32)
def _centred_mesh(path, scale, repair, stamp):
    """The mesh of ``path`` scaled, its centre of volume at the origin (cached: not to be
    changed; :meth:`Mesh.mesh` hands out placed copies)."""
    from sphjax.geometry.mesh import load_mesh
    mesh = load_mesh(path, scale=np.asarray(scale), repair=repair, to_origin=False)
    mesh.apply_translation(-mesh.center_mass)
    return mesh


#: most nodes of a mesh body's SDF grid (trimesh's exact distance takes ~3 us a node)
MESH_GRID_NODES = 10_000_000


@functools.lru_cache(maxsize=32)
def _mesh_grid(path, scale, repair, stamp, spacing):
    """The SDF grid of the centred mesh (the same for every place a body starts)."""
    from sphjax.geometry.mesh import GeometryError, mesh_grid_sdf
    mesh = _centred_mesh(path, scale, repair, stamp)
    extent = mesh.bounds[1] - mesh.bounds[0] + 8.0 * spacing
    nodes = float(np.prod(np.ceil(extent / spacing) + 1))
    if nodes > MESH_GRID_NODES:
        raise GeometryError(f"mesh file {path!r}: its SDF grid at sdf_spacing {spacing:g} m would have {nodes:.3g} "
                            f"nodes (the mesh is {' x '.join(f'{e:.3g}' for e in extent - 8.0 * spacing)} m), above "
                            f"{MESH_GRID_NODES:,}: check its scale, or give a coarser sdf_spacing")
    return mesh_grid_sdf(mesh, spacing, padding=4.0 * spacing)


SOLID_SHAPES = (Box, RoundedBox, Sphere, Halfspace, Capsule, Cylinder, Mound, CrestProfile)
REGION_SHAPES = (Box, RoundedBox, Sphere, Halfspace, Capsule, Cylinder)

#: kind -> definition, for every shape a wall body can have
SHAPES = {cls.kind_name(): cls for cls in SOLID_SHAPES}
SHAPES["grid"] = Grid
SHAPES["mesh"] = Mesh          # a body's shape only (coasts read meshes as grids)


def shape_of(kind: str):
    """The definition of the shape ``kind`` (``box``, ``mound``, ..., ``grid``)."""
    try:
        return SHAPES[kind]
    except KeyError:
        raise KeyError(f"unknown shape {kind!r}; shapes are {', '.join(SHAPES)}") from None


def shape_sdf(kind: str, x, params: dict):
    """Signed distance of the shape ``kind`` at one point ``x`` (D,) with parameters ``params``."""
    return shape_of(kind).sdf(x, params)
