"""A design study's outputs: ``design.nc`` (each iteration's loss, parameters, gradient and
constraints), ``best_design.yaml`` (a ready-to-run scene) and the comparison figure."""
from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import yaml

from sphjax.config import parse_config
from sphjax.design.loss import loss_fn
from sphjax.geometry.shapes import shape_of
from sphjax.observers import impulse
from sphjax.xla import jit as sim_jit

# units of the shapes' SDF parameters (sphjax.geometry.shapes: "m, rad"); every other
# parameter (center, base, radius, half_size, heights, ...) is a length in m
PARAMETER_UNITS = {"slope": "1", "angle": "rad", "normal": "1"}


def _per(num: str, den: str) -> str:
    """UDUNITS string of num / den for den in m, rad or 1."""
    if den == "1":
        return num
    return f"{den}-1" if num == "1" else f"{num} {den}-1"


def design_dataset(history: list[dict], conf, scene=None):
    """Per-iteration record as an xarray Dataset (``design.nc``), with CF attributes.

    Args:
      history: one dict per iteration (see :func:`sphjax.design.study.run_study`).
      conf: the study's :class:`~sphjax.design.config.DesignConfig`.
      scene: the study's scene, for the units of the material (m2 in 2D, m3 in 3D) and the
        title; without it the material's units are not known and it has a long_name only.
    """
    import xarray as xr

    from sphjax.post.cf import cf_attrs, status_attrs
    it = np.arange(len(history), dtype=np.int32)
    loss_units = "1" if conf.loss.normalise else "N s"    # the impulse part over the initial design's
    mat_units = {} if scene is None else {"units": f"m{scene.dim}"}
    data = {
        "loss": ("iteration", [h["loss"] for h in history],
                 {"units": loss_units, "long_name": "objective (impulse part + material + penalty)"}),
        "impulse": ("iteration", [h["impulse"] for h in history], {"units": "N s", "long_name": "shore impulse"}),
        "loss_impulse": ("iteration", [h["parts"]["impulse"] for h in history],
                         {"units": loss_units, "long_name": "impulse part of the objective"}),
        "loss_material": ("iteration", [h["parts"]["material"] for h in history],
                          {"units": loss_units, "long_name": "material part of the objective (material_weight x material)"}),
        "loss_penalty": ("iteration", [h["parts"]["penalty"] for h in history],
                         {"units": loss_units, "long_name": "constraint-penalty part of the objective"}),
        "material": ("iteration", [h["material"] for h in history],
                     {**mat_units, "long_name": "section area (2D, m2) or volume (3D, m3)"}),
        "wall_time": ("iteration", [h["wall_time"] for h in history],
                      {"units": "s", "long_name": "wall time of the iteration"}),
        "status": ("iteration", np.asarray([h["status"] for h in history], np.int32),
                   status_attrs("status bitmask of the iteration's rollout (0 = ok)")),
        "fd_dropped": ("iteration", np.asarray([h.get("fd_dropped", 0) for h in history], np.int32),
                       {"units": "1", "long_name": "finite-difference points left out (their rollouts went bad)"}),
    }
    var_units = {k: PARAMETER_UNITS.get(k, "m") for k in conf.variables}
    common = set(var_units.values())
    grad_units = _per(loss_units, common.pop()) if len(common) == 1 else None
    data["grad_norm"] = ("iteration", [h["grad_norm"] for h in history],
                         {"units": grad_units or "1", "long_name": "norm of the objective's gradient over the variables"
                          + ("" if grad_units else " (of different units: a number, not a physical quantity)")})
    ds = xr.Dataset({k: xr.Variable(*v) for k, v in data.items()}, coords={
        "iteration": ("iteration", it, {"units": "1", "long_name": "optimiser iteration (0: the initial design)"})})
    for k in conf.variables:
        vals = np.stack([np.atleast_1d(h["params"][k]) for h in history])
        grads = np.stack([np.atleast_1d(h["grad"][k]) for h in history])
        dim = f"{k}_component"
        ds[f"param_{k}"] = xr.Variable(("iteration", dim), vals, {
            "units": var_units[k], "long_name": f"design variable {k} of {conf.structure} (SDF parameter)"})
        ds[f"grad_{k}"] = xr.Variable(("iteration", dim), grads, {
            "units": _per(loss_units, var_units[k]), "long_name": f"gradient of the objective with respect to {k}"})
    for k in history[0]["constraints"]:
        # in physical units: the budget in the material's, a bound in its variable's, the rest in m
        if k == "budget":
            units = mat_units
        elif k.startswith("bounds."):
            units = {"units": var_units.get(k[len("bounds."):], "m")}
        else:
            units = {"units": "m"}
        ds[f"constraint_{k.replace('.', '_')}"] = xr.Variable(
            ("iteration",), [h["constraints"][k] for h in history],
            {**units, "long_name": f"constraint {k} (<= 0 satisfied; the margin to binding)"})
    ds.attrs.update(cf_attrs(f"sphjax design study of {conf.structure}"
                             + ("" if scene is None else f" in scene {scene.name}"),
                             "gradient-based breakwater design on weakly compressible SPH rollouts "
                             "(docs/design-gradients.md)"))
    ds.attrs["design_config"] = json.dumps(conf.model_dump(mode="json"))
    return ds


def best_scene_dict(study, best_vars: dict) -> dict:
    """The scene config (raw dict) with the structure set to a design's parameters."""
    raw = copy.deepcopy(study.scene_raw)
    solid = next(s for s in raw["solids"] if s["name"] == study.config.structure)
    solid["shape"] = shape_of(solid["shape"]["type"]).with_values(solid["shape"], best_vars)
    parse_config(raw)            # the best design must be a valid scene
    return raw


def write_best(study, out, best_vars):
    """``best_design.yaml``: the scene with the best design, ready to run."""
    raw = best_scene_dict(study, best_vars)
    text = ("# best design found by `sphjax optimize " + str(study.path) + "`; run it with\n"
            f"#   sphjax run {out / 'best_design.yaml'}\n" + yaml.safe_dump(raw, sort_keys=False))
    # the coast paths were resolved to absolute paths on loading, so the file runs from anywhere
    (out / "best_design.yaml").write_text(text)


def shore_profile(study, params, *more):
    """(bin centres along the shore's first bin axis, normal impulse per bin) of the
    design objective's rollout at ``params`` (the plain rollout, no ensemble).  With more
    designs (``shore_profile(study, a, b)``), a list of those pairs, one per design, from
    one compiled rollout."""
    c = study.config
    f = loss_fn(study.scene, c.loss.kind, c.loss.part, structure=c.structure)
    rollout = sim_jit(f.final_state)
    scene = f.scene
    part = c.loss.part or impulse.shore_name(scene)
    k = impulse.part_index(scene, part)
    grid = impulse.layout(scene)[k]
    profiles = []
    for p in (params, *more):
        _, record = rollout(p)
        bins = np.asarray(record["normal_impulse"][k])[: grid.n_bins].reshape(grid.shape)
        while bins.ndim > 1:
            bins = bins.sum(axis=-1)
        profiles.append((grid.centres(0), bins))
    return profiles if more else profiles[0]


def comparison_figure(study, summary: dict, path) -> Path:
    """Shore impulse per bin for the initial and the best design (PNG)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    p0 = study.scene.initial_params()
    best = p0.with_solid(study.config.structure, summary["best_params"])
    (x0, b0), (x1, b1) = shore_profile(study, p0, best)
    axis = "xyz"[impulse.layout(study.scene)[impulse.part_index(study.scene, study.config.loss.part or
                                                                impulse.shore_name(study.scene))].axes[0]]
    fig, ax = plt.subplots(figsize=(7, 3.5), constrained_layout=True)
    ax.step(x0, b0, where="mid", label=f"initial design (total {b0.sum():.4g} N s)")
    ax.step(x1, b1, where="mid", label=f"best design, iteration {summary['best_iteration']} (total {b1.sum():.4g} N s)")
    ax.set_xlabel(f"{axis} along the shore (m)")
    ax.set_ylabel("normal impulse per bin (N s" + (" per m)" if study.scene.dim == 2 else ")"))
    ax.set_title(f"shore impulse, {study.scene.name}: ratio {b1.sum() / max(b0.sum(), 1e-30):.3f}")
    ax.legend()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
