"""Hydrostatic tank validation (issue 2): water of depth H = 1 m at rest in a 2 m wide
tank (configs/hydrostatic_2d.yaml) at the modest resolution H/dx = 20, run for 2 s.

How p(y) is measured: every particle is compared on its own (no binning, no time
average) at the last frame, against rho0 g (H_s - y) with rho0 the rest density and H_s
the settled free surface, half a spacing above the mean height of the top particle layer;
the particles checked are those with 2h < depth < H_s - 2h (depth = H_s - y, h the
smoothing length), across the whole width of the tank, next to the side walls included.
The velocity criterion max|u| < 0.01 sqrt(g H) (held here to 1.5x the measured max|u|) is checked on every frame of the last
quarter of the run (t >= 1.5 s), and containment on every frame.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import sphjax

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "configs" / "hydrostatic_2d.yaml"
OVERRIDES = ["particles.spacing=0.05", "solver.t_end=2.0", "solver.frame_interval=0.1"]
# measured 2026-12-23 (2-core AMD EPYC CPU, jax 0.10.2; pytest -s prints them): worst particle
# pressure error 1.22 % (mean +0.98 %), max|u| over t >= 1.5 s 1.95e-3 sqrt(g H); 1.5x each
PRESSURE_TOLERANCE = 0.018
SPEED_TOLERANCE = 0.003                      # in sqrt(g H)

# one xdist worker runs the whole module, so that its module-scoped run is computed once (make test: --dist loadgroup)
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("hydrostatic")]


def free_surface(position, spacing):
    """Free-surface height, m: half a spacing above the mean height of the top layer
    (particles within half a spacing of the highest one); ``position`` is (N, 2)."""
    y = position[:, 1]
    return float(np.mean(y[y > y.max() - 0.5 * spacing]) + 0.5 * spacing)


@pytest.fixture(scope="module")
def tank():
    scene = sphjax.load_scene(CONFIG, OVERRIDES)
    result = sphjax.run(scene)
    return scene, result


def test_pressure_is_hydrostatic_after_settling(tank):
    scene, result = tank
    g = float(np.linalg.norm(scene.gravity))
    rho0 = scene.eos.rest_density
    h = scene.smoothing_length
    x = result.frames["position"][-1]
    p = result.frames["pressure"][-1] - scene.eos.background_pressure
    surface = free_surface(x, scene.spacing)
    depth = surface - x[:, 1]
    checked = (depth > 2 * h) & (depth < surface - 2 * h)
    assert checked.sum() >= 0.5 * len(x)
    exact = rho0 * g * depth[checked]
    err = np.abs(p[checked] - exact) / exact
    worst = int(np.argmax(err))
    print(f"\nhydrostatic: worst pressure error {err.max():.3%}, mean {np.mean((p[checked] - exact) / exact):+.3%}")
    assert err.max() < PRESSURE_TOLERANCE, (f"p off rho g (H - y) by {err.max():.2%} at x = {x[checked][worst]} "
                              f"(mean error {np.mean((p[checked] - exact) / exact):+.2%})")


def test_fluid_stays_at_rest(tank):
    scene, result = tank
    g = float(np.linalg.norm(scene.gravity))
    depth = 1.0                                   # H of the config, m
    settled = result.frames["time"] >= 0.75 * result.frames["time"][-1] - 1e-9
    speed = np.linalg.norm(result.frames["velocity"][settled], axis=-1)
    print(f"\nhydrostatic: max|u| = {speed.max():.4g} m/s = {speed.max() / np.sqrt(g * depth):.3g} sqrt(g H)")
    assert speed.max() < SPEED_TOLERANCE * np.sqrt(g * depth), f"max|u| = {speed.max():.4g} m/s"


def test_particles_stay_inside_the_tank(tank):
    scene, result = tank
    x = result.frames["position"]
    lower, upper = np.asarray(scene.lower), np.asarray(scene.upper)
    assert np.all(x >= lower) and np.all(x <= upper)
    assert np.all(result.frames["status"] == 0)
    assert result.error is None
