"""The bundled 3D coast (sphjax/data/bay_coast.stl, configs/tsunami_coast_3d.yaml): the water
fills the bay over the mesh with the solitary wave's volume and velocity, keeps out of the
coast and the breakwater, and a short coarse run stays stable and contained.
"""
from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest
import trimesh

import sphjax
from sphjax.data import DATA_DIR
from sphjax.waves import solitary_surface, solitary_wavenumber

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "configs" / "tsunami_coast_3d.yaml"
LEVEL, DEPTH, HEIGHT, CREST = 0.1, 0.1, 0.03, 0.7      # m, as in the config
VOLUME_DRIFT = 1.0e-2                                   # 1.5x the measured drift of sum m / rho (below)

# one xdist worker runs the whole module, so that its module-scoped run is computed once (make test: --dist loadgroup)
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("tsunami_coast_3d")]


def _ground():
    spec = importlib.util.spec_from_file_location("make_bay_coast", ROOT / "experiments" / "make_bay_coast.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.ground


@pytest.fixture(scope="module")
def scene():
    # (no still-water run: the stability of the wave run is the point here)
    return sphjax.load_scene(CONFIG, ["particles.spacing=0.04", "solver.t_end=0.1", "impulse.still_water=false"])


def test_bundled_mesh_matches_its_generator():
    mesh = trimesh.load(DATA_DIR / "bay_coast.stl", force="mesh")
    assert mesh.is_watertight
    ground = _ground()
    pts = np.array([[0.5, 0.6], [1.5, 0.6], [2.2, 0.6], [1.5, 0.1], [1.5, 1.1]])
    top = ground(pts[:, 0], pts[:, 1])
    assert np.all(mesh.contains(np.c_[pts, top - 0.01]))              # the file keeps the generator's z
    assert not np.any(mesh.contains(np.c_[pts, top + 0.01]))
    assert np.allclose(top[[1, 2]], (pts[[1, 2], 0] - 1.1) / 6.0)       # the 1:6 beach


def test_water_volume_and_wave(scene):
    x = scene.initial_position
    dx = scene.spacing
    ground = _ground()
    # no water below the ground or inside the breakwater
    assert np.all(x[:, 2] > ground(x[:, 0], x[:, 1]))
    bw = [s for s in scene.config.solids if s.name == "breakwater"][0].shape
    inside_bw = np.all((x > np.asarray(bw.lower)) & (x < np.asarray(bw.upper)), axis=1)
    assert not inside_bw.any()
    # the wave: u = sqrt(g/d) eta along +x, peak sqrt(g/d) H at the crest
    u = scene.initial_velocity[:, 0]
    assert np.isclose(u.max(), np.sqrt(9.81 / DEPTH) * HEIGHT, rtol=0.02)
    assert np.allclose(u, np.sqrt(9.81 / DEPTH) * solitary_surface(x[:, 0], HEIGHT, DEPTH, CREST), atol=1e-6)
    # offshore (x < 0.12 m: flat bed, full width, eta < 1 % of H, where the fill's error diffusion
    # of eta has not yet added a layer) every column holds the lattice rows between half a spacing
    # above the bed and the still-water level
    off = x[:, 0] < 0.12
    rows = scene.lower[2] + (np.arange(40) + 0.5) * dx
    expected = np.sum((rows > 0.5 * dx) & (rows < LEVEL)) * dx
    n_columns = len(np.unique(np.floor(x[off, 0] / dx))) * len(np.unique(np.floor(x[off, 1] / dx)))
    column = off.sum() * dx / n_columns
    assert abs(column / expected - 1) < 0.03, (column, expected)
    # the wave's extra water: particles minus still water equals the integral of eta over the bay
    # width.  Offshore of the headlands (x < 0.8 m: flat bed, full width) the particles above the
    # still water's whole layers are the wave's; the analytic volume there is
    # W H/k (tanh(k (0.8 - x_c)) + tanh(k x_c)), eta = H sech^2(k (x - x_c)), k = sqrt(3H/(4d^3))
    # (2 W H/k for the whole line).  The fill's error diffusion along x rounds the cumulative
    # count of each alongshore row to a whole particle: at dx = 0.04 m one particle per row is
    # 18 % of it (measured 2026-12-23, 2-core AMD EPYC, jax 0.10.2: +5.5 %; the tolerance is 1.5x that)
    eta = solitary_surface(x[:, 0], HEIGHT, DEPTH, CREST)
    assert np.all(x[:, 2][eta > 0.9 * HEIGHT] < LEVEL + HEIGHT + dx)
    k = solitary_wavenumber(HEIGHT, DEPTH)
    assert k == pytest.approx(np.sqrt(3 * HEIGHT / (4 * DEPTH**3)))
    width = scene.upper[1] - scene.lower[1]
    base = scene.lower[2] + np.ceil((LEVEL - scene.lower[2]) / dx - 0.5) * dx     # top of the still water's layers
    offshore = x[:, 0] < 0.8
    excess = np.sum(offshore & (x[:, 2] > base)) * dx**3
    exact = width * HEIGHT / k * (np.tanh(k * (0.8 - CREST)) + np.tanh(k * (CREST - scene.lower[0])))
    print(f"\ncoast: wave volume offshore of x = 0.8 m {excess:.5f} m^3, analytic {exact:.5f} m^3 "
          f"({excess / exact - 1:+.2%}); whole bay {np.sum(x[:, 2] > base) * dx**3:.5f}, 2 W H/k {2 * width * HEIGHT / k:.5f}")
    assert abs(excess / exact - 1) < 0.08, (excess, exact)
    # the headlands and the beach hold the rest of the line's 2 W H/k, less where they rise above the wave
    assert np.sum(x[:, 2] > base) * dx**3 < 2 * width * HEIGHT / k


def test_short_coarse_run_is_stable(scene):
    result = sphjax.run(scene)
    assert result.error is None and np.all(result.frames["status"] == 0)
    # the water's volume: the particle count is fixed, and the density-weighted sum of m / rho
    # (the density-weighted volume) stays within VOLUME_DRIFT of its start: measured 2026-12-23
    # (2-core AMD EPYC, jax 0.10.2), dx = 0.04 m to 0.1 s: 6.8e-3 (0.11198 m^3 against N dx^3 = 0.11219)
    volume = np.sum(np.asarray(scene.mass) / result.frames["density"], axis=1)
    assert result.frames["position"].shape[1] == scene.n_particles
    drift = np.abs(volume / volume[0] - 1).max()
    print(f"\ncoast: sum m/rho {volume[0]:.6f} m^3 at t = 0 (N dx^3 = {scene.n_particles * scene.spacing**3:.6f}), "
          f"largest drift {drift:.3e} over {result.frames['time'][-1]:.2f} s")
    assert drift < VOLUME_DRIFT, drift
    x = result.frames["position"][-1]
    assert np.all(x >= np.asarray(scene.lower)) and np.all(x <= np.asarray(scene.upper))
    assert np.all(x[:, 2] > _ground()(x[:, 0], x[:, 1]) - 0.1 * scene.spacing)
    # momentum is carried onshore by the wave: the mean u stays positive and bounded by sqrt(g/d) H
    u = result.frames["velocity"][..., 0].mean(axis=1)
    assert np.all(u > 0) and np.all(u < np.sqrt(9.81 / DEPTH) * HEIGHT)
