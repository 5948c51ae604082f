"""Piston wavemaker (effect ``wavemaker.piston``, configs/piston_solitary_2d.yaml): Goring's
paddle motion, a paddle that follows a time series from a file, the moving wall that no
particle crosses, and a solitary wave made by the paddle.

The Goring wave (test_goring_paddle_makes_the_solitary_wave) runs the shipped config at
d/dx = 15, dt_factor 0.3 (~40 s on 2 cores).  Measured 2026-12-18 (quintic spline), crest
fitted while it runs from 6 d to 10 d: celerity -0.4 % of sqrt(g (d + H)), crest height
0.983 H (0.980-0.984 over the window), largest elevation at a gauge 8 d out 0.982 H.  With the
Wendland C2 kernel the config had until then (2026-12-12): celerity -0.0 %, crest height 0.85 H,
gauge 0.83 H (0.89 H at d/dx = 20), the same loss as the flat-bed solitary wave's
(configs/solitary_wave_2d.yaml).  Near the paddle, before 6 d, the forming crest ran ahead of
Goring's x = c t - x0 by ~4 cm and a crest tracked from 3 d read 5-10 % fast (not re-measured).
"""
from __future__ import annotations

import math
from pathlib import Path

import jax
import numpy as np
import pytest

import sphjax
from sphjax.config import ConfigError
from sphjax.post.recorders import surface_elevation
from sphjax.waves import goring_paddle, paddle_state, read_paddle_series, solitary_celerity, solitary_wavenumber

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "piston_solitary_2d.yaml"
DEPTH, HEIGHT, LENGTH = 0.1, 0.01, 2.0          # m, as in the config


# ------------------------------------------------------------------ paddle motion (host)
def test_goring_stroke_and_speed():
    """The stroke is 2H/(k d) = sqrt(16 H d / 3) (to the O(H/d) of the motion's d + eta), the
    fastest paddle speed c H / (d + H) is reached when the crest passes the paddle, and the
    paddle only moves forward."""
    t, x = goring_paddle(HEIGHT, DEPTH, duration=4.0)
    u = np.diff(x) / np.diff(t)
    c = solitary_celerity(HEIGHT, DEPTH)
    stroke = math.sqrt(16 * HEIGHT * DEPTH / 3)
    assert np.all(u >= 0)
    assert abs(x[-1] / stroke - 1) < 0.03, (x[-1], stroke)
    np.testing.assert_allclose(u.max(), c * HEIGHT / (DEPTH + HEIGHT), rtol=2e-3)
    x0 = math.acosh(10.0) / solitary_wavenumber(HEIGHT, DEPTH)
    t_peak = t[np.argmax(u)]
    assert abs(t_peak - (x0 + x[np.argmax(u)]) / c) < 0.01          # crest at the paddle


def test_paddle_state_is_linear_between_samples():
    tt, xx = np.array([0.0, 1.0, 3.0]), np.array([0.0, 0.2, 0.1])
    for t, want_x, want_u in [(-1.0, 0.0, 0.0), (0.5, 0.1, 0.2), (2.0, 0.15, -0.05), (4.0, 0.1, 0.0)]:
        x, u = paddle_state(tt, xx, t)
        assert abs(float(x) - want_x) < 1e-6 and abs(float(u) - want_u) < 1e-6


def test_series_file_errors(tmp_path):
    bad = tmp_path / "paddle.csv"
    bad.write_text("t,x\n0,0\n0,1\n")
    with pytest.raises(ValueError, match="increase"):
        read_paddle_series(bad)
    conf = sphjax.load_config(CONFIG)
    raw = conf.model_dump()
    raw["wavemaker"] = {"type": "series", "file": str(bad)}
    with pytest.raises(ConfigError, match="wavemaker.file"):
        sphjax.build_scene(sphjax.parse_config(raw))
    raw["effects"] = [e for e in raw["effects"] if e != "walls"]
    with pytest.raises(ConfigError, match="needs the walls effect"):
        sphjax.parse_config(raw)


# ------------------------------------------------------------------ a paddle from a file
SPACING = 0.01


def series_scene(tmp_path, **over):
    """A 0.6 m x 0.1 m tank whose back wall follows paddle.csv: 3 dx forward in 0.15 s, a
    pause, 1.5 dx back."""
    path = tmp_path / "paddle.csv"
    path.write_text("# t (s), x (m)\nt,x\n0.0,0.0\n0.05,0.0\n0.20,0.03\n0.25,0.03\n0.40,0.015\n")
    raw = {"name": "series_paddle", "dim": 2, "domain": {"lower": [0.0, 0.0], "upper": [0.6, 0.2]},
           "fluid": [{"region": {"type": "water", "level": 0.1}}],
           "wavemaker": {"type": "series", "file": str(path)},
           "particles": {"spacing": SPACING, "hdx": 1.3}, "kernels": {"default": "wendland_c2"},
           "eos": {"max_speed": 1.0},
           "effects": ["gravity", "pressure", "viscosity.artificial", "density_diffusion.molteni", "walls",
                       "wavemaker.piston"],
           "gravity": [0.0, -9.81], "solver": {"t_end": 0.5, "frame_interval": 0.01}}
    raw.update(over)
    return sphjax.build_scene(sphjax.parse_config(raw)), path


def test_unlisted_wavemaker_is_not_compiled(tmp_path):
    scene, _ = series_scene(tmp_path)
    plain, _ = series_scene(tmp_path, effects=["gravity", "pressure", "walls"], wavemaker=None)
    for sc, listed in ((scene, True), (plain, False)):
        sim = sphjax.build(sc)
        params, state, nbrs = sim.init()
        text = jax.jit(sim.step_fn).lower(params, state, nbrs).as_text(debug_info=True)
        assert ("effect.wavemaker.piston" in text) is listed
        assert [b.name for b in sc.walls][0] == ("wavemaker" if listed else "domain.lower.0")


def test_paddle_follows_the_series_and_no_particle_gets_behind_it(tmp_path):
    scene, path = series_scene(tmp_path)
    result = sphjax.run(scene)
    assert result.error is None and np.all(result.frames["status"] == 0)
    ds = result.to_xarray()
    t = ds["time"].values
    tt, xx = read_paddle_series(path)
    np.testing.assert_allclose(ds["paddle_position"].values, np.interp(t, tt, xx), atol=1e-6)
    gap = ds["position"].values[:, :, 0].min(axis=1) - ds["paddle_position"].values   # (T,)
    print(f"gap between the paddle and the nearest particle: {gap.min() / SPACING:.3f} - {gap.max() / SPACING:.3f} dx")
    assert gap.min() > 0.05 * SPACING                 # never behind (the projection keeps 0.1 dx)
    # the water keeps contact: forward the paddle pushes it, backward it follows the paddle
    assert gap.max() < 0.75 * SPACING
    # the pushed water is displaced: near the paddle the surface rose while it moved forward
    x = np.array([0.08])
    eta = surface_elevation(ds["position"].values, SPACING, x, 0.1, width=3 * SPACING)[:, 0]
    assert eta[np.argmin(np.abs(t - 0.2))] > 0.2 * SPACING


# ------------------------------------------------------------------ Goring's solitary wave
def solitary_fit(x, eta, start):
    """Least-squares fit of A sech^2(kappa (x - x_c)) to eta(x) beyond ``start``: (A, x_c, kappa)."""
    from scipy.optimize import curve_fit
    m = x > start
    k0 = solitary_wavenumber(HEIGHT, DEPTH)
    f = lambda x, a, xc, kappa: a / np.cosh(kappa * (x - xc)) ** 2
    p, _ = curve_fit(f, x[m], eta[m], p0=[eta[m].max(), x[m][np.argmax(eta[m])], k0])
    return p


@pytest.fixture(scope="module")
def goring_wave():
    spacing = DEPTH / 15
    scene = sphjax.load_scene(CONFIG, [f"particles.spacing={spacing!r}", "solver.dt_factor=0.3"])
    result = sphjax.run(scene)
    return scene, result, spacing


@pytest.mark.slow
def test_goring_paddle_makes_the_solitary_wave(goring_wave):
    """The crest, fitted by A sech^2(kappa (x - x_c)) frame by frame, while it runs from 6 d
    to 10 d from the paddle (the wave has formed; its front has not reached the far wall):
    height A against H and the slope of x_c(t) against sqrt(g (d + H)).  Also the largest
    elevation at a gauge 8 d out.  The elevation is the particles' volume m/rho per unit
    length (recorders.surface_elevation), smoothed over 4 dx."""
    scene, result, spacing = goring_wave
    assert result.error is None and np.all(result.frames["status"] == 0)
    frames = result.frames
    t = frames["time"]
    paddle = np.array([float(scene.wavemaker.at(tt)[0]) for tt in t])
    assert np.all(frames["position"][:, :, 0].min(axis=1) > paddle)              # nobody behind the paddle
    volume = scene.mass / frames["density"]
    x = np.linspace(0.0, LENGTH, 401)
    eta = surface_elevation(frames["position"], spacing, x, DEPTH, width=4 * spacing, volume=volume)
    eta = eta - eta[0]                                  # from the still water of this run
    fits = np.array([solitary_fit(x, e, xp + DEPTH) if tt > 1.2 else [np.nan] * 3
                     for tt, e, xp in zip(t, eta, paddle)])
    sel = (fits[:, 1] > 6 * DEPTH) & (fits[:, 1] < 10 * DEPTH)
    assert sel.sum() >= 10
    c = np.polyfit(t[sel], fits[sel, 1], 1)[0]
    c_exact = solitary_celerity(HEIGHT, DEPTH, float(np.linalg.norm(scene.gravity)))
    amplitude = fits[sel, 0].mean() / HEIGHT
    gauge = surface_elevation(frames["position"], spacing, np.array([8 * DEPTH]), DEPTH, width=4 * spacing,
                              volume=volume)[:, 0]
    gauge_peak = (gauge - gauge[0]).max() / HEIGHT
    print(f"celerity {c:.4f} m/s ({c / c_exact - 1:+.1%}), fitted crest height {amplitude:.3f} H "
          f"(range {fits[sel, 0].min() / HEIGHT:.3f}-{fits[sel, 0].max() / HEIGHT:.3f}), "
          f"gauge at 8 d: {gauge_peak:.3f} H")
    assert abs(c / c_exact - 1) < 0.05, f"celerity {c:.4f} vs {c_exact:.4f} m/s"
    # with Wendland C2 at h = 1.3 dx the wave came out 15 % low: see the module docstring
    assert 0.93 < amplitude < 1.05
    assert 0.92 < gauge_peak < 1.05
