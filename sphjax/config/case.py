"""The physical case of a scene: the domain, the water and how it starts, the solids and the
coast, the material, gravity and the wave maker.  (How it is discretised and solved is in
:mod:`sphjax.config.numerics`.)"""
from __future__ import annotations

from typing import Annotated, Literal, Optional, Union

from pydantic import Field, model_validator

from sphjax.config.base import Model, Vec
from sphjax.geometry.shapes import (Box, Capsule, CrestProfile, Cylinder, Halfspace, Mesh, Mound, RoundedBox, Sphere,
                                    Water)

SolidShape = Annotated[Union[Box, RoundedBox, Sphere, Halfspace, Capsule, Cylinder, Mound, CrestProfile],
                       Field(discriminator="type")]
FluidRegion = Annotated[Union[Box, RoundedBox, Sphere, Halfspace, Capsule, Cylinder, Water],
                        Field(discriminator="type")]

#: the ``type`` tags of the shape unions, left out of error paths
SHAPE_TAGS = {"box", "rounded_box", "sphere", "halfspace", "capsule", "cylinder", "mound", "crest_profile", "water",
              "mesh"}


class Domain(Model):
    """Simulation box [lower, upper] in m; non-periodic axes get walls when the
    scene lists the ``walls`` effect."""
    lower: Vec = Field(description="lower corner (D,), m")
    upper: Vec = Field(description="upper corner (D,), m")
    periodic: Union[bool, list[bool]] = Field(False, description="periodic axes: all (true) or one flag per axis")

    @model_validator(mode="after")
    def _order(self):
        if len(self.lower) != len(self.upper) or any(a >= b for a, b in zip(self.lower, self.upper)):
            raise ValueError("domain needs lower < upper in every coordinate, with equal lengths")
        return self


class InitialFlow(Model):
    """Initial velocity/pressure: ``rest`` (uniform velocity, zero pressure),
    ``hydrostatic`` (pressure from gravity below the block's top, or below the water
    level), ``taylor_green`` (2D vortex of amplitude ``speed`` on a periodic square of
    side ``length``) or ``solitary_wave`` (a water region with a solitary wave of
    ``height`` H whose crest is at x = ``crest``, travelling along +x (``direction: 1``)
    or -x over still water of ``depth`` d, default the level above the domain floor)."""
    type: Literal["rest", "hydrostatic", "taylor_green", "solitary_wave"] = "hydrostatic"
    velocity: Optional[Vec] = Field(None, description="uniform initial velocity (D,), m/s")
    speed: float = Field(1.0, gt=0, description="taylor_green: amplitude, m/s")
    length: float = Field(1.0, gt=0, description="taylor_green: side of the periodic square, m")
    height: Optional[float] = Field(None, gt=0, description="solitary_wave: wave height H, m")
    crest: Optional[float] = Field(None, description="solitary_wave: crest position x, m")
    depth: Optional[float] = Field(None, gt=0, description="solitary_wave: still-water depth d, m")
    direction: Literal[1, -1] = Field(1, description="solitary_wave: travelling along +x (1) or -x (-1)")

    @model_validator(mode="after")
    def _solitary(self):
        if self.type == "solitary_wave" and (self.height is None or self.crest is None):
            raise ValueError("a solitary_wave needs height and crest")
        return self


class FluidBlock(Model):
    """A block of fluid: its ``region``, the ``lattice`` it is filled on and how it starts."""
    region: FluidRegion = Field(description="where the fluid is: a shape, or still water below a level")
    lattice: Literal["square", "hex", "cubic", "hcp"] = Field("square", description=(
        "the initial lattice: square or hex (2D), cubic or hcp (3D)"))
    initial: InitialFlow = Field(InitialFlow(), description="how it starts (fluid[].initial)")


class Solid(Model):
    """A named solid structure; its numeric shape parameters are differentiable."""
    name: str = Field(description="the wall's name (impulse parts, design structures)")
    shape: SolidShape = Field(description="its shape")


BodyShape = Annotated[Union[Box, Sphere, Cylinder, Mesh], Field(discriminator="type")]

#: the degrees of freedom a body may be given, by dimension (``rotation``: about the out-of-plane
#: axis in 2D, every rotation in 3D)
BODY_DOFS = {2: ("x", "y", "rotation"), 3: ("x", "y", "z", "rotation")}


class Hinge(Model):
    """A hinge that holds a body to a fixed pivot: the body only turns about it (a flap gate,
    a hinged breakwater flap).  In 2D about the out-of-plane axis; in 3D about ``axis``."""
    point: Vec = Field(description="the pivot (D,), m, fixed in space")
    axis: Optional[Vec] = Field(None, description="3D: the hinge's axis (3,), fixed in space")


class Mooring(Model):
    """A mooring line from a fixed ``anchor`` to a ``fairlead`` on the body: a spring that
    pulls only (slack when shorter than its ``length``), integrated by the engine (a MuJoCo
    cable tendon).  Tension S = ``stiffness`` x stretch when taut; with ``damping`` c, MJX's
    smooth cable law S (1 + g phi(D / (g S))), D = c x the stretch rate, phi(z) = z / sqrt(1 + z^2),
    g = 2 while the line lengthens and 1 while it shortens: about S + D for |D| << S, at most
    3 S, and never below zero."""
    anchor: Vec = Field(description="the anchor (D,), m, fixed in space (the bed)")
    fairlead: Vec = Field(description="where the line meets the body (D,), m, where the body starts")
    stiffness: float = Field(gt=0, description="N/m of stretch (per metre of depth in 2D)")
    length: Optional[float] = Field(None, gt=0, description="unstretched length, m (default: anchor to fairlead "
                                                            "at the start, taut without tension)")
    damping: float = Field(0.0, ge=0, description="N s/m of stretch rate while taut (per metre of depth in 2D)")


class Contact(Model):
    """How hard a body's contacts are (MuJoCo's soft contact, its ``solref``): a contact pushes
    back like a spring and damper that close a penetration over about ``time_constant`` s, at
    ``damping_ratio`` (1: critical, no bounce; below 1 the body bounces).  A body that sets
    it has its values used against everything that does not (the domain's faces, fixed solids,
    the coast, bodies without a ``contact``); between two bodies that both set it MuJoCo takes
    the mean of their time constants and of their damping ratios.  For a body of mass m
    against a rigid wall this is a stiffness of about m / (tc dr)^2 N/m once the penetration
    passes MuJoCo's 1 mm impedance width, so a debris stiffness k (ASCE 7 Chapter 6) gives
    tc = sqrt(m / k) / dr; at dr = 1 the peak force is the damper's, about twice the elastic
    v sqrt(k m) of ASCE 7 (take dr < 1 to approach it).  The engine needs tc >= 2 of its steps."""
    time_constant: float = Field(0.02, gt=0, description="s (MuJoCo's default 0.02)")
    damping_ratio: float = Field(1.0, gt=0, description="1 = critically damped")


class Body(Model):
    """A rigid body that the water moves, integrated by the rigid-body engine (MuJoCo MJX)
    with its contacts against the domain's faces and the other bodies.

    Its ``shape`` is given where it starts (a box by its corners, a sphere by its centre;
    a cylinder in 3D; a closed triangle mesh in 3D, placed by its centre of volume); the
    shape's centre is the body's origin.  Give its ``density``
    (kg/m^3; in 2D the body is 1 m deep, so a 2D mass is per metre of depth) or its ``mass``
    (kg), its initial ``velocity`` (m/s) and ``angular_velocity`` (rad/s: a number in 2D,
    counter-clockwise; a 3-vector in 3D), and which degrees of freedom are ``free``
    (x, y, rotation in 2D; x, y, z, rotation in 3D; the others are held)."""
    name: str = Field(description="the body's name (its wall, impulse part and output)")
    shape: BodyShape = Field(description="its shape where it starts")
    density: Optional[float] = Field(None, gt=0, description="kg/m^3")
    mass: Optional[float] = Field(None, gt=0, description="kg (per metre of depth in 2D)")
    velocity: Optional[Vec] = Field(None, description="initial velocity (D,), m/s")
    angular_velocity: Union[float, Vec] = Field(0.0, description="initial angular velocity, rad/s")
    free: Optional[list[str]] = Field(None, description="free degrees of freedom (default all)")
    hinge: Optional[Hinge] = Field(None, description="a pivot the body turns about (then it only turns)")
    moorings: list[Mooring] = Field([], description="mooring lines to fixed anchors")
    contact: Optional[Contact] = Field(None, description="how hard its contacts are (default MuJoCo's: "
                                                         "time_constant 0.02 s, damping_ratio 1)")

    @model_validator(mode="after")
    def _mass(self):
        if (self.density is None) == (self.mass is None):
            raise ValueError("give exactly one of density and mass")
        if self.free is not None and len(set(self.free)) != len(self.free):
            raise ValueError("free: a degree of freedom is listed twice")
        if self.hinge is not None and self.free is not None and list(self.free) != ["rotation"]:
            raise ValueError("free: a hinged body only turns about its hinge: give free: [rotation] or leave it out")
        return self

    def dofs(self, dim: int) -> tuple:
        """The body's free degrees of freedom (``rotation`` alone with a hinge)."""
        if self.hinge is not None:
            return ("rotation",)
        return tuple(self.free) if self.free is not None else BODY_DOFS[dim]


class Window(Model):
    """A crop of a raster, in its own coordinates: ``lon``/``lat`` (degrees) of a geographic
    raster, or ``x``/``y`` (its own units, m) of a projected one; each [low, high]."""
    lon: Optional[list[float]] = None
    lat: Optional[list[float]] = None
    x: Optional[list[float]] = None
    y: Optional[list[float]] = None

    @model_validator(mode="after")
    def _pairs(self):
        for k in ("lon", "lat", "x", "y"):
            v = getattr(self, k)
            if v is not None and (len(v) != 2 or not v[0] < v[1]):
                raise ValueError(f"{k}: give [low, high] with low < high (got {v})")
        if (self.lon is not None or self.lat is not None) and (self.x is not None or self.y is not None):
            raise ValueError("give lon/lat (a geographic raster) or x/y (a projected one), not both")
        return self


class Coast(Model):
    """A coastline solid from exactly one of a triangle ``mesh`` (STL/OBJ/PLY/GLB, 3D),
    an elevation ``raster`` (netCDF, e.g. GEBCO's ``elevation(lat, lon)``; in 2D take the
    cross-shore ``slice_y``), or a cross-shore ``profile`` CSV of (x, z) (2D).  A raster can be
    cropped to a ``window`` and resampled to cells of ``cell`` m (prototype).  The model is
    scaled by ``scale`` (and by ``froude_scale``, the model/prototype length ratio, e.g.
    0.002 for 1:500: summaries then also give prototype quantities), moved to the origin,
    then shifted by ``offset``; its SDF is sampled on a grid of spacing ``sdf_spacing``
    (default: the particle spacing)."""
    name: str = "coast"
    mesh: Optional[str] = None
    raster: Optional[str] = None
    profile: Optional[str] = None
    variable: Optional[str] = None
    slice_y: Optional[float] = None
    scale: Union[float, list[float]] = 1.0
    offset: Optional[Vec] = None
    repair: bool = False
    sdf_spacing: Optional[float] = Field(None, gt=0)
    window: Optional[Window] = Field(None, description="raster crop (lon/lat or x/y)")
    cell: Optional[float] = Field(None, gt=0, description="resample the raster to cells of this size, m (prototype)")
    froude_scale: Optional[float] = Field(None, gt=0, le=1.0, description=(
        "model/prototype length ratio of a Froude-scaled model (e.g. 0.002 = 1:500)"))

    @model_validator(mode="after")
    def _one_source(self):
        given = [k for k in ("mesh", "raster", "profile") if getattr(self, k)]
        if len(given) != 1:
            raise ValueError("give exactly one of mesh, raster or profile")
        if (self.window is not None or self.cell is not None) and not self.raster:
            raise ValueError("window and cell crop and resample a raster: this coast has none")
        return self


class Material(Model):
    """The fluid: ``rest_density`` rho0 (kg/m^3) and kinematic ``viscosity`` nu (m^2/s, used
    by the ``viscosity.laminar`` effect)."""
    rest_density: float = Field(1000.0, gt=0)
    viscosity: float = Field(0.0, ge=0, description="kinematic viscosity nu, m^2/s (laminar)")


class Wavemaker(Model):
    """Piston wavemaker for the ``wavemaker.piston`` effect: a vertical wall that replaces the
    domain's lower x face and moves along +x.  ``type: goring`` follows Goring's (1978)
    solitary-wave motion for a wave of ``height`` H on ``depth`` d (default: the water depth
    of the first water region), phase offset ``x0`` (m, default arccosh(10)/k: the paddle
    starts at 1 % of H); ``type: series`` follows the (t, x) rows of the CSV ``file``
    (linear in between, at rest before the first and after the last row).  The displacement
    is added to the rest ``position`` (m, default the domain's lower x bound)."""
    type: Literal["goring", "series"] = "goring"
    height: Optional[float] = Field(None, gt=0)
    depth: Optional[float] = Field(None, gt=0)
    x0: Optional[float] = Field(None, gt=0)
    file: Optional[str] = None
    position: Optional[float] = None

    @model_validator(mode="after")
    def _complete(self):
        if self.type == "goring" and self.height is None:
            raise ValueError("a goring wavemaker needs the wave height")
        if self.type == "series" and not self.file:
            raise ValueError("a series wavemaker needs a file of (t, x) rows")
        if self.type == "goring" and self.file:
            raise ValueError("file is for type: series (a goring paddle computes its own motion)")
        return self
