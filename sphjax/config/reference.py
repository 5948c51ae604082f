"""The config reference (docs/config.md), generated from the pydantic models, so that it
cannot drift from the code: ``python -m sphjax.config.reference > docs/config.md``."""
from __future__ import annotations

import inspect
import sys
import typing

from pydantic import BaseModel

from sphjax.config.case import (Body, Coast, Contact, Domain, FluidBlock, Hinge, InitialFlow, Material, Mooring, Solid,
                               Wavemaker)
from sphjax.config.effects import (EFFECT_NAMES, ArtificialViscosity, Damping, DensityDiffusion, Impulse, Inundation,
                                   Protected, Settle,
                                   Shifting, WallFriction, Walls)
from sphjax.config.numerics import DensityConfig, EOSConfig, Kernels, Neighbours, Particles, Solver
from sphjax.config.output import Output
from sphjax.config.scene import SceneConfig
from sphjax.geometry.shapes import SOLID_SHAPES, Mesh, Water

#: (title, section key in a scene file, model), in the order of a scene file
SECTIONS = (
    ("The physical case", [("domain", Domain), ("fluid[]", FluidBlock), ("fluid[].initial", InitialFlow),
                           ("solids[]", Solid), ("bodies[]", Body), ("bodies[].hinge", Hinge),
                           ("bodies[].moorings[]", Mooring), ("bodies[].contact", Contact), ("coast", Coast), ("material", Material), ("wavemaker", Wavemaker)]),
    ("The numerics", [("particles", Particles), ("eos", EOSConfig), ("kernels", Kernels), ("density", DensityConfig),
                      ("neighbours", Neighbours), ("solver", Solver)]),
    ("The effects' sections", [("artificial_viscosity", ArtificialViscosity), ("density_diffusion", DensityDiffusion),
                               ("walls", Walls), ("wall_friction", WallFriction), ("shifting", Shifting),
                               ("damping", Damping), ("impulse", Impulse), ("impulse.protected", Protected),
                               ("inundation", Inundation), ("settle", Settle)]),
    ("Output", [("output", Output)]),
)


def _type_name(annotation) -> str:
    origin = typing.get_origin(annotation)
    args = typing.get_args(annotation)
    if origin is typing.Literal:
        return " \\| ".join(repr(a) for a in args)
    if origin is typing.Union or str(origin) == "types.UnionType":
        models = [a for a in args if isinstance(a, type) and issubclass(a, BaseModel)]
        if len(models) > 1:
            return "a shape (see Shapes)"
        names = [_type_name(a) for a in args if a is not type(None)]
        return " \\| ".join(names) + (" (optional)" if type(None) in args else "")
    if origin is typing.Annotated:
        return _type_name(args[0])
    if origin in (list, tuple):
        return f"list of {_type_name(args[0])}" if args else "list"
    if origin is dict:
        return "mapping"
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return "section"
    return getattr(annotation, "__name__", str(annotation))


def _default(field) -> str:
    if field.is_required():
        return "**required**"
    d = field.get_default(call_default_factory=True)
    if isinstance(d, BaseModel):
        return "(section defaults)"
    return f"`{d!r}`"


def _doc(model) -> str:
    doc = inspect.getdoc(model) or ""
    return " ".join(doc.split())


def _table(key: str, model) -> list[str]:
    lines = [f"### `{key}`", "", _doc(model), "", "| key | type | default | meaning |", "| --- | --- | --- | --- |"]
    for name, field in model.model_fields.items():
        meaning = " ".join((field.description or "").split())
        lines.append(f"| `{name}` | {_type_name(field.annotation)} | {_default(field)} | {meaning} |")
    return lines + [""]


def _shapes() -> list[str]:
    lines = ["### Shapes (`solids[].shape`, `fluid[].region`, `bodies[].shape`)", "",
             "Every shape has a `type`; its numbers are the differentiable parameters of the solid "
             "(`Params.solids[name]`).  Regions of fluid may also be `water`; a body is a `box`, a `sphere`, "
             "a 3D `cylinder` or a 3D `mesh`.", ""]
    for cls in SOLID_SHAPES + (Water, Mesh):
        fields = ", ".join(f"`{n}`" for n in cls.model_fields if n != "type")
        where = " (`bodies[].shape` only)" if cls is Mesh else ""
        lines.append(f"- **`{cls.model_fields['type'].annotation.__args__[0]}`**{where} ({fields}): {_doc(cls)}")
    return lines + [""]


def render() -> str:
    """The whole reference as Markdown."""
    top = SceneConfig.model_fields
    lines = ["# Scene config reference", "",
             "Generated from the pydantic models by `python -m sphjax.config.reference > docs/config.md` "
             "(a test checks that this file is current).  Unknown keys are errors that name their path; "
             "`--set key.path=value` overrides any key from the command line.", "",
             "## Top level", "", "| key | type | default | meaning |", "| --- | --- | --- | --- |"]
    for name in ("name", "dim", "dtype", "effects", "gravity"):
        f = top[name]
        meaning = {"name": "the scene's name (the default run folder is runs/<name>)",
                   "dim": "2 or 3 (the last axis is vertical)",
                   "dtype": "floating-point precision of the run",
                   "effects": "the physics compiled into the step, in order: " + ", ".join(f"`{e}`" for e in EFFECT_NAMES),
                   "gravity": "body force (D,), m/s^2 (needed by the gravity effect)"}[name]
        lines.append(f"| `{name}` | {_type_name(f.annotation)} | {_default(f)} | {meaning} |")
    lines.append("")
    for title, sections in SECTIONS:
        lines += [f"## {title}", ""]
        for key, model in sections:
            lines += _table(key, model)
        if title == "The physical case":
            lines += _shapes()
    return "\n".join(lines).rstrip() + "\n"


if __name__ == "__main__":
    sys.stdout.write(render())
