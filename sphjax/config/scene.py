"""The scene config: the physical case, its numerics and the effects' sections in one
frozen object, checked for consistency (lengths against ``dim``, effects against sections)."""
from __future__ import annotations

import math
import os
import re
from typing import Literal, Optional

from pydantic import Field, field_validator, model_validator

from sphjax.config.base import Model, Vec, check_len
from sphjax.config.case import BODY_DOFS, Body, Coast, Domain, FluidBlock, Material, Solid, Wavemaker
from sphjax.config.effects import (ArtificialViscosity, Damping, DensityDiffusion, Impulse, Inundation, Settle, Shifting,
                                   WallFriction, Walls, check_effects)
from sphjax.config.numerics import DensityConfig, EOSConfig, Kernels, Neighbours, Particles, Solver
from sphjax.config.output import Output


class SceneConfig(Model):
    """A whole scene.  The physical case: ``domain`` (or a ``coast`` it is derived from),
    ``fluid`` blocks, ``solids``, ``material``, ``gravity``, ``wavemaker``.  The numerics:
    ``particles``, ``eos``, ``kernels``, ``density``, ``neighbours``, ``solver``.  The physics
    compiled into the step: ``effects`` and their sections.  Where it goes: ``output``."""
    name: str
    dim: Literal[2, 3]
    dtype: Literal["float32", "float64"] = "float32"
    domain: Optional[Domain] = None
    coast: Optional[Coast] = None
    fluid: list[FluidBlock] = Field(min_length=1)
    solids: list[Solid] = []
    bodies: list[Body] = []
    particles: Particles
    material: Material = Material()
    eos: EOSConfig = EOSConfig()
    kernels: Kernels = Kernels()
    density: DensityConfig = DensityConfig()
    effects: list[str] = Field(min_length=1)
    gravity: Optional[Vec] = None
    artificial_viscosity: ArtificialViscosity = ArtificialViscosity()
    density_diffusion: DensityDiffusion = DensityDiffusion()
    walls: Walls = Walls()
    wall_friction: WallFriction = WallFriction()
    shifting: Shifting = Shifting()
    damping: Damping = Damping()
    impulse: Impulse = Impulse()
    inundation: Inundation = Inundation()
    settle: Settle = Settle()
    wavemaker: Optional[Wavemaker] = None
    neighbours: Neighbours = Neighbours()
    solver: Solver
    output: Output = Output()

    @model_validator(mode="before")
    @classmethod
    def _mesh_spacing(cls, raw):
        """A mesh body's SDF grid spacing defaults to the particle spacing (written into the
        resolved config, so that a run's outputs say what it was)."""
        if not isinstance(raw, dict) or not isinstance(raw.get("bodies"), list):
            return raw
        particles = raw.get("particles")
        spacing = particles.get("spacing") if isinstance(particles, dict) else getattr(particles, "spacing", None)
        try:
            spacing = float(spacing)            # YAML reads 1e-2 as a string; pydantic would coerce it
        except (TypeError, ValueError):
            return raw                          # particles.spacing itself is reported
        if not (math.isfinite(spacing) and spacing > 0):
            return raw
        bodies = []
        for b in raw["bodies"]:
            shape = b.get("shape") if isinstance(b, dict) else None
            if isinstance(shape, dict) and shape.get("type") == "mesh" and shape.get("sdf_spacing") is None:
                b = {**b, "shape": {**shape, "sdf_spacing": spacing}}
            bodies.append(b)
        return {**raw, "bodies": bodies}

    @field_validator("effects")
    @classmethod
    def _known_effects(cls, v):
        return check_effects(v)

    @field_validator("name")
    @classmethod
    def _plain_name(cls, v):
        """The name is the default run folder (runs/<name>): a plain folder name."""
        if not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9._-]{0,199}", v):
            raise ValueError("the name must be a plain folder name: letters, digits, '.', '_' and '-', "
                             "starting with a letter or digit (it names the run's folder runs/<name>)")
        return v

    @model_validator(mode="after")
    def _consistency(self):
        d = self.dim
        if self.domain is None and self.coast is None:
            raise ValueError("domain: required key is missing (it may only be left out when a coast is given)")
        if self.domain is not None:
            check_len("domain.lower", self.domain.lower, d)
            check_len("domain.upper", self.domain.upper, d)
            if isinstance(self.domain.periodic, list):
                check_len("domain.periodic", self.domain.periodic, d)
        if self.coast is not None:
            if self.coast.mesh and d != 3:
                raise ValueError("coast.mesh: a mesh coast needs dim 3 (use a profile or a raster slice in 2D)")
            if self.coast.profile and d != 2:
                raise ValueError("coast.profile: a cross-shore profile is a 2D coast")
            if self.coast.raster and d == 2 and self.coast.slice_y is None:
                raise ValueError("coast.slice_y: a 2D run from a raster needs the cross-shore slice y")
            if self.coast.offset is not None:
                check_len("coast.offset", self.coast.offset, d)
        if self.gravity is not None:
            check_len("gravity", self.gravity, d)
        for i, b in enumerate(self.fluid):
            for k, vec in b.region.vectors().items():
                check_len(f"fluid.{i}.region.{k}", vec, d)
            if b.initial.velocity is not None:
                check_len(f"fluid.{i}.initial.velocity", b.initial.velocity, d)
            if b.initial.type == "solitary_wave" and b.region.type != "water":
                raise ValueError(f"fluid.{i}.initial: a solitary_wave needs a region of type water")
            if d == 2 and b.lattice == "hcp":
                raise ValueError(f"fluid.{i}.lattice: 'hcp' is a 3D lattice; use 'hex' or 'square' in 2D")
            if d == 3 and b.lattice == "hex":
                raise ValueError(f"fluid.{i}.lattice: 'hex' is a 2D lattice; use 'hcp' or 'cubic' in 3D")
        for i, s in enumerate(self.solids):
            for k, vec in s.shape.vectors().items():
                check_len(f"solids.{i}.shape.{k}", vec, d)
            for k, vec in s.shape.plan_vectors().items():
                check_len(f"solids.{i}.shape.{k}", vec, d - 1)
        names = [s.name for s in self.solids] + ([self.coast.name] if self.coast is not None else [])
        for i, b in enumerate(self.bodies):
            for k, vec in b.shape.vectors().items():
                check_len(f"bodies.{i}.shape.{k}", vec, d)
            if b.velocity is not None:
                check_len(f"bodies.{i}.velocity", b.velocity, d)
            if d == 2 and not isinstance(b.angular_velocity, float):
                raise ValueError(f"bodies.{i}.angular_velocity: a 2D body turns about one axis: give a number")
            if d == 3 and isinstance(b.angular_velocity, list):
                check_len(f"bodies.{i}.angular_velocity", b.angular_velocity, 3)
            if d == 3 and not isinstance(b.angular_velocity, list) and b.angular_velocity != 0.0:
                raise ValueError(f"bodies.{i}.angular_velocity: a 3D body's angular velocity is a 3-vector, rad/s")
            free = b.dofs(d)
            if b.hinge is not None:
                check_len(f"bodies.{i}.hinge.point", b.hinge.point, d)
                if d == 2 and b.hinge.axis is not None:
                    raise ValueError(f"bodies.{i}.hinge.axis: a 2D hinge turns about the out-of-plane axis: "
                                     "leave axis out")
                if d == 3:
                    if b.hinge.axis is None:
                        raise ValueError(f"bodies.{i}.hinge.axis: a 3D hinge needs its axis (3,)")
                    check_len(f"bodies.{i}.hinge.axis", b.hinge.axis, 3)
                    if not any(b.hinge.axis):
                        raise ValueError(f"bodies.{i}.hinge.axis: the axis is zero")
                    w = b.angular_velocity if isinstance(b.angular_velocity, list) else [0.0, 0.0, 0.0]
                    n = math.hypot(*b.hinge.axis)
                    along = sum(wk * ak for wk, ak in zip(w, b.hinge.axis)) / n
                    if math.dist(w, [along * ak / n for ak in b.hinge.axis]) > 1e-9 * max(1.0, math.hypot(*w)):
                        raise ValueError(f"bodies.{i}.angular_velocity: a hinged body turns about its hinge's "
                                         f"axis only: give a multiple of {b.hinge.axis}")
            for j, m in enumerate(b.moorings):
                check_len(f"bodies.{i}.moorings.{j}.anchor", m.anchor, d)
                check_len(f"bodies.{i}.moorings.{j}.fairlead", m.fairlead, d)
                if m.length is None and math.dist(m.anchor, m.fairlead) == 0.0:
                    raise ValueError(f"bodies.{i}.moorings.{j}: the anchor is the fairlead: give its length")
            v = b.velocity or [0.0] * d
            held = [ax for ax, vk in zip(("x", "y", "z"), v) if vk != 0.0 and ax not in free]
            w = b.angular_velocity
            if "rotation" not in free and (any(w) if isinstance(w, list) else w != 0.0):
                held.append("rotation")
            if held and b.hinge is not None:
                raise ValueError(f"bodies.{i}.velocity: a hinged body only turns about its hinge: give it an "
                                 "angular_velocity, not a velocity")
            if held:
                raise ValueError(f"bodies.{i}: it starts moving along {', '.join(held)}, which free does not list "
                                 f"(a held degree of freedom stays at rest)")
            if b.name.startswith("domain.") or b.name in ("wavemaker", "other"):
                raise ValueError(f"bodies.{i}.name: {b.name!r} is a name the walls or the impulse record use "
                                 "(domain.*, wavemaker, other)")
            if d == 2 and b.shape.type in ("cylinder", "mesh"):
                raise ValueError(f"bodies.{i}.shape: a {b.shape.type} is a 3D body (in 2D use a box or a sphere, "
                                 "a disc)")
            if b.shape.type == "mesh" and not os.path.isfile(b.shape.file):
                raise ValueError(f"bodies.{i}.shape.file: mesh file {b.shape.file!r} does not exist")
            bad = [f for f in (b.free or []) if f not in BODY_DOFS[d]]
            if bad:
                raise ValueError(f"bodies.{i}.free: {bad[0]!r} is not a degree of freedom in {d}D; "
                                 f"choose from {', '.join(BODY_DOFS[d])}")
            if b.name in names:
                raise ValueError(f"bodies.{i}.name: {b.name!r} is already the name of a solid, a coast or a body")
            names.append(b.name)
        if self.bodies and "bodies" not in self.effects:
            raise ValueError("bodies: the scene has bodies but its effects do not list 'bodies'")
        if "bodies" in self.effects and not self.bodies:
            raise ValueError("bodies: the bodies effect needs at least one body in a bodies section")
        from sphjax.kernels import KERNELS
        for q in ("default", "density", "pressure", "viscosity"):
            name = getattr(self.kernels, q)
            if name is not None and name not in KERNELS:
                raise ValueError(f"kernels.{q}: unknown kernel {name!r}; choose one of {sorted(KERNELS)}")
            if name is not None and q != "viscosity" and KERNELS[name].laplacian_only:
                raise ValueError(f"kernels.{q}: the {name!r} kernel is defined only through its Laplacian; "
                                 "use it for kernels.viscosity")
        if "viscosity.laminar" in self.effects and self.material.viscosity <= 0:
            raise ValueError("material.viscosity must be > 0 for the viscosity.laminar effect")
        if "damping" in self.effects and self.damping.axis >= d:
            raise ValueError(f"damping.axis = {self.damping.axis} but dim is {d}")
        if "wavemaker.piston" in self.effects:
            if self.wavemaker is None:
                raise ValueError("wavemaker: the wavemaker.piston effect needs a wavemaker section")
            if self.domain is None or self.periodic[0]:
                raise ValueError("wavemaker: the piston replaces the domain's lower x wall, so x must not be periodic")
        if "gravity" in self.effects and self.gravity is None:
            raise ValueError("gravity: the gravity effect needs a gravity vector")
        return self

    @property
    def periodic(self) -> tuple[bool, ...]:
        p = self.domain.periodic if self.domain is not None else False
        return tuple([p] * self.dim) if isinstance(p, bool) else tuple(p)
