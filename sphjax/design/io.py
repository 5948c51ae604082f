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


def design_dataset(history: list[dict], conf):
    """Per-iteration record as an xarray Dataset (``design.nc``)."""
    import xarray as xr
    it = np.arange(len(history))
    data = {
        "loss": ("iteration", [h["loss"] for h in history], {"long_name": "objective (impulse part + material + penalty)"}),
        "impulse": ("iteration", [h["impulse"] for h in history], {"units": "N s", "long_name": "shore impulse"}),
        "loss_impulse": ("iteration", [h["parts"]["impulse"] for h in history]),
        "loss_material": ("iteration", [h["parts"]["material"] for h in history]),
        "loss_penalty": ("iteration", [h["parts"]["penalty"] for h in history]),
        "material": ("iteration", [h["material"] for h in history], {"long_name": "section area (2D, m2) or volume (3D, m3)"}),
        "grad_norm": ("iteration", [h["grad_norm"] for h in history]),
        "wall_time": ("iteration", [h["wall_time"] for h in history], {"units": "s"}),
        "status": ("iteration", [h["status"] for h in history]),
        "fd_dropped": ("iteration", [h.get("fd_dropped", 0) for h in history],
                       {"long_name": "finite-difference points left out (their rollouts went bad)"}),
    }
    ds = xr.Dataset({k: xr.Variable(*v) for k, v in data.items()}, coords={"iteration": it})
    for k in conf.variables:
        vals = np.stack([np.atleast_1d(h["params"][k]) for h in history])
        grads = np.stack([np.atleast_1d(h["grad"][k]) for h in history])
        dim = f"{k}_component"
        ds[f"param_{k}"] = xr.Variable(("iteration", dim), vals)
        ds[f"grad_{k}"] = xr.Variable(("iteration", dim), grads)
    for k in history[0]["constraints"]:
        ds[f"constraint_{k.replace('.', '_')}"] = xr.Variable(
            ("iteration",), [h["constraints"][k] for h in history],
            {"long_name": f"constraint {k} (<= 0 satisfied; the margin to binding)"})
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


def shore_profile(study, params) -> tuple[np.ndarray, np.ndarray]:
    """(bin centres along the shore's first bin axis, normal impulse per bin) of the
    design objective's rollout at ``params`` (the plain rollout, no ensemble)."""
    c = study.config
    f = loss_fn(study.scene, c.loss.kind, c.loss.part, structure=c.structure)
    _, record = sim_jit(f.final_state)(params)
    scene = f.scene
    part = c.loss.part or impulse.shore_name(scene)
    k = impulse.part_index(scene, part)
    grid = impulse.layout(scene)[k]
    bins = np.asarray(record["normal_impulse"][k])[: grid.n_bins].reshape(grid.shape)
    while bins.ndim > 1:
        bins = bins.sum(axis=-1)
    return grid.centres(0), bins


def comparison_figure(study, summary: dict, path) -> Path:
    """Shore impulse per bin for the initial and the best design (PNG)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    p0 = study.scene.initial_params()
    best = p0.with_solid(study.config.structure, summary["best_params"])
    x0, b0 = shore_profile(study, p0)
    x1, b1 = shore_profile(study, best)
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
