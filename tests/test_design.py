"""Breakwater design: the shore-impulse gradient against central finite differences,
constraints and projection, and a study run end to end through the CLI (with --resume)."""
import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import xarray as xr
import yaml

import sphjax
from sphjax import design
from sphjax.cli import main as cli_main
from sphjax.geometry import sdf


def wave_dict(t_end=0.1, dtype="float64", spacing=0.01, tension=True):
    """A solitary wave (H/d = 0.2) over a submerged mound towards the far wall (the shore).

    ``tension``: eos.allow_tension.  The no-tension clamp (p >= 0, rho >= rho0) makes the
    objective piecewise smooth with kinks wherever a free-surface particle crosses rho0, so
    finite differences and the exact reverse-mode derivative part (23 % apart at 215 steps
    for the crest height, measured); the check is made on the smooth law."""
    return {"name": "fd_wave", "dim": 2, "dtype": dtype,
            "domain": {"lower": [0, 0], "upper": [0.6, 0.2]},
            "fluid": [{"region": {"type": "water", "level": 0.1}, "lattice": "square",
                       "initial": {"type": "solitary_wave", "height": 0.02, "crest": 0.12, "depth": 0.1}}],
            "solids": [{"name": "breakwater", "shape": {"type": "mound", "center": [0.38], "base": -0.01,
                                                         "crest_height": 0.06, "crest_width": 0.02, "slope": 1.0}}],
            "particles": {"spacing": spacing, "hdx": 1.3}, "kernels": {"default": "wendland_c2"},
            "eos": {"max_speed": 1.0, "allow_tension": tension},
            "effects": ["gravity", "pressure", "viscosity.artificial", "density_diffusion.molteni", "walls", "impulse"],
            "gravity": [0, -9.81], "impulse": {"shore": "domain.upper.0"},
            "solver": {"t_end": t_end, "frame_interval": t_end / 5, "dt_factor": 0.4}}


@pytest.mark.slow
def test_shore_impulse_gradient_matches_central_differences():
    """215 steps in float64, 630 particles: reverse mode through walls, SDF, record and
    checkpointed rollout agrees with central differences (step 6e-6 m) to 5 % in every
    component (measured: 0.3 %, 0.05 %, 0.4 %)."""
    jax.config.update("jax_enable_x64", True)
    scene = sphjax.build_scene(sphjax.parse_config(wave_dict()))
    assert scene.n_frames * scene.steps_per_frame >= 200
    f = design.loss_fn(scene)
    p0 = scene.initial_params()
    names = ("center", "crest_height", "crest_width")
    v0 = {k: p0["solids"]["breakwater"][k] for k in names}
    loss = lambda v: f(design.with_variables(p0, "breakwater", v))
    value, grad = jax.jit(jax.value_and_grad(loss))(v0)
    assert np.isfinite(float(value)) and float(value) > 0
    lj = jax.jit(loss)
    eps = 6e-6
    for k in names:
        fd = (lj({**v0, k: v0[k] + eps}) - lj({**v0, k: v0[k] - eps})) / (2 * eps)
        ad = float(np.sum(grad[k]))
        assert abs(ad - float(fd)) <= 0.05 * abs(float(fd)), f"{k}: reverse mode {ad:.5g}, central FD {float(fd):.5g}"


def test_mound_area_and_sdf():
    verts = sdf.mound_section(0.0, 0.0, 0.5, 0.2, 1.5)
    assert float(sdf.polygon_area(verts)) == pytest.approx(0.5 * (0.2 + 1.7) / 2, rel=1e-6)
    args = (jnp.array([1.0]), 0.0, 0.5, 0.2, 1.5, 1.0, 0.0)
    assert float(sdf.mound(jnp.array([1.0, 0.25]), *args)) == pytest.approx(-0.25, abs=1e-6)
    assert float(sdf.mound(jnp.array([1.0, 0.6]), *args)) == pytest.approx(0.1, abs=1e-6)
    # 3D extrusion: past the end of a 2 m crest along its (rotated) axis
    a3 = (jnp.array([0.0, 0.0]), 0.0, 0.5, 0.2, 1.5, 1.0, np.deg2rad(90.0))
    assert float(sdf.mound(jnp.array([1.5, 0.0, 0.25]), *a3)) == pytest.approx(0.5, abs=1e-5)
    g = jax.grad(lambda h: sdf.mound(jnp.array([1.0, 0.6]), jnp.array([1.0]), 0.0, h, 0.2, 1.5, 1.0, 0.0))(0.5)
    assert float(g) == pytest.approx(-1.0, abs=1e-6)


def _study(tmp_path, **over):
    scene = wave_dict(t_end=0.03, dtype="float32", spacing=0.02)
    (tmp_path / "scene.yaml").write_text(yaml.safe_dump(scene))
    raw = {"scene": "scene.yaml", "structure": "breakwater",
           "variables": {"center": {"lower": 0.3, "upper": 0.45}, "crest_height": {"lower": 0.02, "upper": 0.08}},
           "constraints": {"method": "projection", "budget": 0.004, "keep_out": [{"lower": [0.2], "upper": [0.25]}]},
           "optimizer": {"name": "adam", "learning_rate": 0.005}, "iterations": 2}
    raw.update(over)
    path = tmp_path / "design.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


def test_projection_meets_budget_bounds_and_keep_out(tmp_path):
    study = design.load_study(_study(tmp_path))
    p0 = study.scene.initial_params()
    big = design.with_variables(p0, "breakwater", {"crest_height": jnp.asarray(0.2, jnp.float32),
                                                    "center": jnp.asarray([0.25], jnp.float32)})
    proj = design.project(study.scene, study.config, big)
    g = {k: float(v) for k, v in design.constraint_values(study, study.config, proj).items()}
    assert g["budget"] <= 1e-6 and g["budget"] > -1e-4          # on the budget, not far inside it
    assert all(v <= 1e-6 for v in g.values()), g
    assert float(proj["solids"]["breakwater"]["center"][0]) >= 0.3
    # penalty: zero when satisfied, positive when not
    assert float(design.penalty(study.scene, study.config, proj)) == pytest.approx(0.0, abs=1e-9)
    assert float(design.penalty(study.scene, study.config, big)) > 0


def test_bad_design_config_names_the_key(tmp_path):
    path = _study(tmp_path, variables={"heigth": {"lower": 0, "upper": 1}})
    with pytest.raises(sphjax.config.ConfigError, match="variables.heigth"):
        design.load_study(path)
    path = _study(tmp_path, structure="pier")
    with pytest.raises(sphjax.config.ConfigError, match="no solid named 'pier'"):
        design.load_study(path)


@pytest.mark.slow
def test_optimize_cli_writes_design_nc_best_config_and_resumes(tmp_path):
    path = _study(tmp_path)
    out = tmp_path / "study"
    assert cli_main(["optimize", str(path), "--out", str(out), "--no-progress"]) == 0
    ds = xr.open_dataset(out / "design.nc")
    assert ds.sizes["iteration"] == 2
    for v in ("loss", "loss_impulse", "loss_material", "loss_penalty", "param_center", "grad_center",
              "grad_norm", "wall_time", "constraint_budget", "constraint_keep_out_0"):
        assert v in ds, v
    assert np.all(np.isfinite(ds["grad_norm"])) and float(ds["grad_norm"][0]) > 0
    assert np.all(ds["constraint_budget"].values <= 1e-6)
    best = yaml.safe_load((out / "best_design.yaml").read_text())
    sphjax.parse_config(best)                                  # a ready-to-run scene
    assert (out / "impulse_comparison.png").stat().st_size > 0
    ds.close()
    # an existing study is not overwritten without --resume or --force
    assert cli_main(["optimize", str(path), "--out", str(out), "--no-progress"]) == 2
    assert cli_main(["optimize", str(path), "--out", str(out), "--no-progress", "--resume", "--iterations", "3"]) == 0
    ds = xr.open_dataset(out / "design.nc")
    assert ds.sizes["iteration"] == 3
    summary = json.loads((out / "summary.json").read_text())
    assert summary["iterations"] == 3
