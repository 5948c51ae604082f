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


def wave_dict(t_end=0.1, dtype="float64", spacing=0.01, tension=True, body_axis=None, alpha=None):
    """A solitary wave (H/d = 0.2) over a submerged mound towards the far wall (the shore).

    ``body_axis``: walls.body_axis.  The reverse-mode tests set it, as ``design.load_study``
    does for a pathwise study: it is the layout whose gradient the studies use, and it
    compiles ~30 % faster (the same maths as the per-body lists to round-off:
    tests/test_walls.py::test_body_axis_layout_is_the_same_maths).

    ``tension``: eos.allow_tension (False: the design scenes' no-tension clamp p >= 0 and
    floor rho >= rho0).  ``alpha``: the artificial viscosity (None: the default 0.02; the
    design flumes use 0.05)."""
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
            "solver": {"t_end": t_end, "frame_interval": t_end / 5, "dt_factor": 0.4},
            **({} if body_axis is None else {"walls": {"body_axis": body_axis}}),
            **({} if alpha is None else {"artificial_viscosity": {"alpha": alpha}})}


@pytest.mark.slow
def test_shore_impulse_gradient_matches_central_differences():
    """215 steps in float64, 632 particles, in the design scenes' equations (the no-tension
    clamp p >= 0 and floor rho >= rho0, artificial viscosity 0.05): reverse mode through
    walls, SDF, record and checkpointed rollout agrees with central differences (step
    1e-7 m) to 0.1 % in every component (measured 2026-12-24: 0.00 %, 0.00 %, 0.00 %; with
    the smooth law allow_tension and viscosity 0.02 at a step of 6e-6 m, 0.03 %, 0.00 %,
    0.05 %).  The clamp's kinks, where a particle's density crosses rho0, are too sparse
    to fall within a step of 1e-7 m here; the 23 % once quoted against the clamp was the
    lattice-tie kink below.

    The mound is moved off the lattice, as in the masked test below: at wave_dict()'s round
    numbers two lattice rows sit exactly half a spacing above the mound's crest, on the fill's
    keep-out threshold (kept since 2026-12-24, whatever the round-off), and the loss has a kink
    there (crest height: reverse mode 1.516 against central differences 1.609)."""
    jax.config.update("jax_enable_x64", True)
    raw = wave_dict(body_axis=True, tension=False, alpha=0.05)
    raw["solids"][0]["shape"].update(center=[0.3833], crest_height=0.0613, crest_width=0.0217)
    _reverse_mode_matches_central_differences(raw, eps=1e-7)


def _reverse_mode_matches_central_differences(raw, eps, structure=None, rel=1e-3):
    """The loss's reverse-mode gradient in the mound's centre, crest height and crest width
    agrees with central differences of step ``eps`` to ``rel`` in every component."""
    scene = sphjax.build_scene(sphjax.parse_config(raw))
    assert scene.n_frames * scene.steps_per_frame >= 200
    f = design.loss_fn(scene, structure=structure)
    p0 = scene.initial_params()
    names = ("center", "crest_height", "crest_width")
    v0 = {k: p0.solids["breakwater"][k] for k in names}
    loss = lambda v: f(design.with_variables(p0, "breakwater", v))
    value, grad = sphjax.jit(jax.value_and_grad(loss))(v0)
    assert np.isfinite(float(value)) and float(value) > 0
    lj = sphjax.jit(loss)
    for k in names:
        fd = (lj({**v0, k: v0[k] + eps}) - lj({**v0, k: v0[k] - eps})) / (2 * eps)
        ad = float(np.sum(grad[k]))
        print(f"{k}: reverse mode {ad:.6g}, central FD {float(fd):.6g}, {abs(ad / float(fd) - 1):.2%} apart")
        assert abs(ad - float(fd)) <= rel * abs(float(fd)), f"{k}: reverse mode {ad:.5g}, central FD {float(fd):.5g}"


@pytest.mark.slow
def test_masked_shore_impulse_gradient_matches_central_differences():
    """The design studies' masked mode (fluid filled without the structure, displaced
    particles removed through their masses, massless ones frozen), 215 steps in float64:
    in the design scenes' equations (no-tension law, artificial viscosity 0.05): reverse mode
    agrees with central differences (step 1e-7 m) to 0.1 % in every component (measured
    2026-12-24: 0.00 %, 0.01 %, 0.01 %; with the smooth law and viscosity 0.02, 0.00 %,
    0.01 %, 0.00 %; experiments/design/masked_gradient_check.py).

    The mound is moved off the lattice: with wave_dict()'s round numbers six fluid
    particles lie exactly on normal rays from the mound's vertices, where the wall normal
    is only continuous, so the loss has a kink at that design in both modes (one-sided
    centre derivatives 1.536 and 1.765 at 1e-7 m in masked mode; reverse mode gives one
    side, central differences their mean).  The masked objective is also rough on
    micrometre scales (the partly massive particles within half a spacing of the
    structure): central differences at 3e-6 m and 1e-5 m are not the local slope."""
    jax.config.update("jax_enable_x64", True)
    raw = wave_dict(body_axis=True, tension=False, alpha=0.05)
    raw["solids"][0]["shape"].update(center=[0.3833], crest_height=0.0613, crest_width=0.0217)
    _reverse_mode_matches_central_differences(raw, eps=1e-7, structure="breakwater")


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
    assert float(proj.solids["breakwater"]["center"][0]) >= 0.3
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
    # the loss's part must be recorded on its own (the scene's shore is; the floor is in 'other')
    path = _study(tmp_path, loss={"part": "domain.lower.1"})
    with pytest.raises(sphjax.config.ConfigError, match="loss.part: .*'domain.lower.1' is recorded within the part 'other'"):
        design.load_study(path)
    path = _study(tmp_path, loss={"part": "pier"})
    with pytest.raises(sphjax.config.ConfigError, match="loss.part: .*no wall part named 'pier'"):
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


def test_central_difference_fn_is_exact_on_quadratics_and_one_sided_at_bounds():
    """The finite-difference remedy's estimator: exact on a quadratic (central), one-sided
    and still exact for a linear term at a bound, zero where the bounds pin a component,
    and the value and aux at the centre."""
    a = jnp.asarray([1.0, -2.0, 0.5])

    def fun(v):
        x = jnp.concatenate([v["u"], v["w"][None]])
        return jnp.sum(a * x) + 3.0 * x[0] ** 2, x[0]

    v = {"u": jnp.asarray([0.2, 0.7]), "w": jnp.asarray(0.9)}
    fd = design.central_difference_fn(fun, {"u": 0.05, "w": 0.05}, {"u": [0.0, 0.7], "w": 0.0},
                                      {"u": [1.0, 0.7], "w": 0.92})
    value, aux, g, aux_all = jax.jit(fd)(v)
    assert float(value) == pytest.approx(float(fun(v)[0]), rel=1e-6) and float(aux) == pytest.approx(0.2)
    assert aux_all.shape == (2 * 3 + 1,)
    assert float(g["u"][0]) == pytest.approx(1.0 + 6.0 * 0.2, rel=1e-4)     # central: exact for x^2
    assert float(g["u"][1]) == 0.0                                          # pinned by lower == upper
    assert float(g["w"]) == pytest.approx(0.5, rel=1e-3)                    # one-sided at the upper bound
    # smoothing.batch: the points one after another (lax.map) or 2 at a time (with a
    # remainder: 7 points) give the same value, gradient and aux as one vmapped call
    for batch in (1, 2):
        fdb = design.central_difference_fn(fun, {"u": 0.05, "w": 0.05}, {"u": [0.0, 0.7], "w": 0.0},
                                           {"u": [1.0, 0.7], "w": 0.92}, batch=batch)
        vb, ab, gb, ab_all = jax.jit(fdb)(v)
        assert float(vb) == pytest.approx(float(value), rel=1e-6)
        np.testing.assert_allclose(np.asarray(ab_all), np.asarray(aux_all), rtol=1e-6)
        for k in g:
            np.testing.assert_allclose(np.asarray(gb[k]), np.asarray(g[k]), rtol=1e-5, atol=1e-6)


@pytest.mark.slow
def test_truncated_horizon_gradient(tmp_path):
    """smoothing.truncate: one frame per window leaves the loss unchanged but changes its
    gradient (the cut is applied) and keeps it finite; a cut that never applies passes the
    gradient through unchanged (checked on the state alone, which spares the rollout a
    third reverse-mode compile of ~40 s on a shared 2-core machine)."""
    scene = sphjax.build_scene(sphjax.parse_config(wave_dict(t_end=0.03, dtype="float32", spacing=0.02,
                                                             body_axis=True)))
    p0 = scene.initial_params()
    v0 = {"crest_height": p0.solids["breakwater"]["crest_height"]}

    def value_and_grad(truncate):
        f = design.loss_fn(scene, structure="breakwater", truncate=truncate)
        return sphjax.jit(jax.value_and_grad(lambda v: f(design.with_variables(p0, "breakwater", v))))(v0)

    full, g_full = value_and_grad(None)
    cut, g_cut = value_and_grad(1)
    g_full, g_cut = (float(g["crest_height"]) for g in (g_full, g_cut))
    assert float(cut) == pytest.approx(float(full), rel=1e-6)
    assert np.isfinite(g_cut) and abs(g_cut - g_full) > 1e-3 * abs(g_full)

    # the cut itself: open, every field's gradient passes; shut, the dynamic fields' stop
    # and the masses' stays
    from sphjax.design.loss import _cut_gradient
    state = sphjax.simulate.build(scene).init()[1]

    def through(cut_now):
        def g(scale):
            s = state.replace(position=state.position * scale, mass=state.mass * scale)
            s = _cut_gradient(s, jnp.asarray(cut_now))
            return jnp.sum(s.position) + jnp.sum(s.mass)
        return float(jax.grad(g)(1.0))
    total = float(jnp.sum(state.position) + jnp.sum(state.mass))
    assert through(False) == pytest.approx(total, rel=1e-6)
    assert through(True) == pytest.approx(float(jnp.sum(state.mass)), rel=1e-6)


def test_finite_difference_smoothing_in_a_study(tmp_path):
    """smoothing.gradient = finite_difference: one iteration's recorded gradient is the
    central difference of the loss it records, with the points evaluated one after
    another (batch = 1, as the 3D study does; the other studies here vmap them all), and
    truncate is refused with it, batch without it."""
    path = _study(tmp_path, smoothing={"gradient": "finite_difference", "step": 0.05, "batch": 1}, iterations=1)
    study = design.load_study(path)
    summary = design.run_study(study, tmp_path / "out", progress=False, log=lambda *a: None)
    assert summary["iterations"] == 1
    ds = xr.open_dataset(tmp_path / "out" / "design.nc")
    g = float(ds["grad_crest_height"].values.ravel()[0])
    h = float(ds["param_crest_height"].values.ravel()[0])
    impulse0 = float(ds["impulse"][0])
    ds.close()
    conf = study.config
    f = design.loss_fn(study.scene, conf.loss.kind, structure="breakwater",
                      capacity_factor=study.scene.config.neighbours.capacity_factor * 1.3)
    p0 = design.project(study.scene, conf, study.scene.initial_params())
    lj = sphjax.jit(lambda hh: f(design.with_variables(p0, "breakwater", {"crest_height": hh})))
    eps = 0.05 * (0.08 - 0.02)
    fd = (float(lj(jnp.float32(h + eps))) - float(lj(jnp.float32(h - eps)))) / (2 * eps) / impulse0
    assert np.isfinite(g) and g == pytest.approx(fd, rel=2e-2, abs=1e-6)
    with pytest.raises(sphjax.config.ConfigError, match="truncate"):
        design.load_study(_study(tmp_path, smoothing={"gradient": "finite_difference", "truncate": 2}))
    with pytest.raises(sphjax.config.ConfigError, match="batch"):
        design.load_study(_study(tmp_path, smoothing={"gradient": "pathwise", "batch": 1}))


def test_normalised_optimiser_steps_scale_with_each_bound_range(tmp_path, monkeypatch):
    """optimizer.normalise: Adam runs in u = (v - lower) / range, so its first step moves
    every variable by learning_rate x that variable's own bound range, against the sign
    of its gradient (plain Adam moves each by learning_rate, in its own units).  The step
    does not depend on which gradient, so the rollout is a smooth synthetic loss (the real
    pathwise study runs in test_optimize_cli_writes_design_nc_best_config_and_resumes)."""
    lr = 0.02

    def fake_loss_fn(scene, *args, **kwargs):
        def f(params):
            h = params.solids["breakwater"]["crest_height"]
            c = jnp.sum(params.solids["breakwater"]["center"])
            return 10.0 + 100.0 * (h - 0.03) ** 2 + 5.0 * c + 20.0 * c ** 2, jnp.zeros((), jnp.int32)
        return f

    monkeypatch.setattr(design.study, "loss_fn", fake_loss_fn)
    path = _study(tmp_path, optimizer={"name": "adam", "learning_rate": lr, "normalise": True},
                  constraints={"method": "projection", "budget": 1.0}, iterations=1)
    design.run_study(design.load_study(path), tmp_path / "run", progress=False, log=lambda *a: None)
    saved = np.load(tmp_path / "run" / "state.npz")
    with xr.open_dataset(tmp_path / "run" / "design.nc") as ds:
        for k, r in {"center": 0.45 - 0.3, "crest_height": 0.08 - 0.02}.items():
            v0, g0 = float(ds[f"param_{k}"].values.ravel()[0]), float(ds[f"grad_{k}"].values.ravel()[0])
            assert abs(g0) > 0
            step = float(np.ravel(saved[f"var_{k}"])[0]) - v0
            assert step == pytest.approx(-lr * r * np.sign(g0), rel=1e-3), k


def test_slide_along_removes_only_the_component_that_spends_more():
    g = {"a": jnp.array([1.0]), "b": jnp.array(-2.0)}
    n = {"a": jnp.array([1.0]), "b": jnp.array(1.0)}          # descent along -g would raise n . v
    s = design.slide_along(g, n)
    assert float(s["a"][0]) == pytest.approx(1.5) and float(s["b"]) == pytest.approx(-1.5)
    assert float(s["a"][0] * n["a"][0] + s["b"] * n["b"]) == pytest.approx(0.0, abs=1e-7)
    same = design.slide_along({"a": jnp.array([1.0]), "b": jnp.array(0.5)}, n)   # descent spends less
    assert float(same["a"][0]) == 1.0 and float(same["b"]) == 0.5


def test_finite_difference_study_regrows_overflowing_neighbour_buffers(tmp_path):
    """A study whose neighbour buffers are far too small re-allocates them and records the
    same iteration as one allocated large enough from the start (the re-jitted gradient
    must use the new buffers, not a cached trace holding the old ones).  A capacity factor
    of 0.375, under half the head-room needed: the first rollout overflows at 0.375 and
    0.56 and runs at 0.84 (each re-allocation is a recompile; starting at 0.25 took three,
    at 0.05 seven).  The reference starts at that 0.84, so its programs are the re-allocated
    ones (read back from the compilation cache, not compiled again)."""
    path = _study(tmp_path, smoothing={"gradient": "finite_difference", "step": 0.05}, iterations=1)
    results = {}
    for tag, factor in (("small", 0.375), ("ok", 0.375 * 1.5 * 1.5)):
        logs = []
        design.run_study(design.load_study(path), tmp_path / tag, progress=False, log=logs.append,
                         capacity_factor=factor)
        with xr.open_dataset(tmp_path / tag / "design.nc") as ds:
            results[tag] = (float(ds["loss"][0]), float(ds["grad_crest_height"].values.ravel()[0]),
                            int(ds["status"][0]), logs)
    (loss_small, g_small, status_small, logs), (loss_ok, g_ok, _, _) = results["small"], results["ok"]
    assert sum("re-allocating" in line for line in logs) >= 2        # measured: 2, both in the first rollout
    assert status_small == 0
    assert loss_small == pytest.approx(loss_ok, rel=1e-5) and g_small == pytest.approx(g_ok, rel=1e-4, abs=1e-7)


def test_central_difference_fn_falls_back_to_one_sided_where_a_point_is_bad():
    """A perturbed point flagged bad by ``valid`` (here: a blow-up beyond x = 0.95, with a
    NaN value) is left out: its component's difference is one-sided from the centre, exact
    for a linear term; with both sides bad the component is 0; good components stay central."""
    a = jnp.asarray([1.0, -2.0, 0.5])

    def fun(v):
        x = v["x"]
        bad = jnp.any(x > 0.95) | jnp.any(x < -0.95)
        value = jnp.sum(a * x) + 3.0 * x[2] ** 2
        return jnp.where(bad, jnp.nan, value), jnp.where(bad, 8, 0).astype(jnp.int32)

    fd = design.central_difference_fn(fun, {"x": [0.1, 0.1, 0.1]}, {"x": -2.0}, {"x": 2.0},
                                      valid=lambda aux: aux == 0)
    value, aux, g, statuses = jax.jit(fd)({"x": jnp.asarray([0.9, 0.0, 0.3])})
    assert int(aux) == 0 and np.isfinite(float(value))
    assert float(g["x"][0]) == pytest.approx(1.0, rel=1e-4)              # + side bad: backward difference
    assert float(g["x"][1]) == pytest.approx(-2.0, rel=1e-4)             # central
    assert float(g["x"][2]) == pytest.approx(0.5 + 6.0 * 0.3, rel=1e-4)  # central, exact for x^2
    assert int(jnp.sum(statuses != 0)) == 1
    # both sides bad: a zero component
    fd2 = design.central_difference_fn(fun, {"x": [1.0, 0.1, 0.1]}, {"x": -2.0}, {"x": 2.0},
                                       valid=lambda aux: aux == 0)
    _, _, g2, _ = jax.jit(fd2)({"x": jnp.asarray([0.0, 0.0, 0.3])})
    assert float(g2["x"][0]) == 0.0 and float(g2["x"][1]) == pytest.approx(-2.0, rel=1e-4)


def test_finite_difference_study_leaves_out_a_perturbed_design_that_blows_up(tmp_path, monkeypatch):
    """In a study, a finite-difference point whose rollout goes bad (here a synthetic loss
    that flags a blow-up above a crest height just past the start) no longer stops the
    study: that component is differenced one-sided, the iteration records fd_dropped = 1
    and says so in the log; the other component stays central."""
    path = _study(tmp_path, smoothing={"gradient": "finite_difference", "step": 0.05}, iterations=1)
    study = design.load_study(path)
    p0 = design.project(study.scene, study.config, study.scene.initial_params())
    h0 = float(p0.solids["breakwater"]["crest_height"])
    c0 = float(np.ravel(p0.solids["breakwater"]["center"])[0])
    eps = 0.05 * (0.08 - 0.02)

    def imp(h, c):
        return 10.0 + 100.0 * (h - 0.03) ** 2 + 5.0 * c + 20.0 * c ** 2

    def fake_loss_fn(scene, *args, **kwargs):
        def f(params):
            h = params.solids["breakwater"]["crest_height"]
            c = jnp.sum(params.solids["breakwater"]["center"])
            status = jnp.where(h > h0 + 0.5 * eps, 8, 0).astype(jnp.int32)     # CFL blow-up above h0
            return jnp.where(status > 0, jnp.nan, imp(h, c)), status
        return f

    monkeypatch.setattr(design.study, "loss_fn", fake_loss_fn)
    logs = []
    design.run_study(study, tmp_path / "out", progress=False, log=logs.append)
    with xr.open_dataset(tmp_path / "out" / "design.nc") as ds:
        g_h = float(ds["grad_crest_height"].values.ravel()[0])
        g_c = float(ds["grad_center"].values.ravel()[0])
        assert int(ds["fd_dropped"][0]) == 1 and int(ds["status"][0]) == 0
    i0 = imp(h0, c0)
    assert g_h == pytest.approx((imp(h0, c0) - imp(h0 - eps, c0)) / eps / i0, rel=1e-3)     # backward
    ec = 0.05 * (0.45 - 0.3)
    assert g_c == pytest.approx((imp(h0, c0 + ec) - imp(h0, c0 - ec)) / (2 * ec) / i0, rel=1e-3)   # central
    assert any("1 of 4 finite-difference points went bad" in line for line in logs)
