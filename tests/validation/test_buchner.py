"""Buchner (2002) dam break wall pressure (issue 2) at CI size: column 2H x H in a tank
5.366H long, the far wall's pressure at y = 0.2H, H/dx = 20 (800 particles), to tau = 4.3.

Two measures of the wall pressure (experiments/validation/dam_break_buchner.py has the
full-resolution runs):
  * the wall load, :func:`sphjax.post.recorders.wall_pressure`: the normal force the wall takes
    per unit area (Newton's third law on the wall terms), what a transducer measures;
  * the particle probe, :func:`sphjax.post.recorders.probe_pressure`: a Shepard average of the
    pressures of the particles within the kernel support of the wall point.
At rest both are rho0 g (H - y); both are held to the plateau criterion.  The probe reads
the pressures of the first particle layer, which carried an excess in the run-up (probe
plateau ~0.77 at H/dx = 20) while the walls' continuity term gave the ghosts the mirrored
particle velocity alone: a flow turning at the wall then read as a compression.  Where a
particle approaches the wall in such a stagnation flow the ghosts now mirror the fluid's
velocity field, extrapolated with a limited wall-normal strain rate
(:func:`sphjax.effects.walls._extrapolated_ghost_rate`).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import sphjax
from conftest import shared
from sphjax.post.recorders import probe_pressure, wall_pressure
from experiments.validation.metrics import (BUCHNER_DEPTH, BUCHNER_PLATEAU, buchner_config, free_surface, impact_time,
                               plateau_pressure)

ROOT = Path(__file__).resolve().parents[2]
H = BUCHNER_DEPTH
G = 9.81
RHO0 = 1000.0
RESOLUTION = 20

pytestmark = pytest.mark.slow


def _measurements():
    """Run the scene once: p* = p / (rho0 g H) of both measures at the far-wall probe.  And
    the wall load in the settled hydrostatic tank (configs/hydrostatic_2d.yaml, 1 m deep,
    H/dx = 20, after 0.5 s) on both side walls and the floor, over rho0 g (H_s - y)."""
    scene = sphjax.build_scene(sphjax.parse_config(buchner_config(RESOLUTION, 4.3, frame_tau=0.02),
                                                   source="test_buchner"))
    f = sphjax.run(scene).frames
    probe = np.array([5.366 * H, 0.2 * H])
    tank = sphjax.load_scene(ROOT / "configs" / "hydrostatic_2d.yaml",
                             ["particles.spacing=0.05", "solver.t_end=0.5", "solver.frame_interval=0.5"])
    ft = sphjax.run(tank).frames
    last = {k: ft[k][-1:] for k in ("position", "velocity", "density", "pressure", "time")}
    surface = free_surface(last["position"][0], tank.spacing)
    points = np.array([[0.0, 0.2], [0.0, 0.6], [2.0, 0.4], [0.5, 0.0], [1.3, 0.0]])
    rest = np.array([wall_pressure(tank, last, p)[0] for p in points])
    return {"tau": f["time"] * np.sqrt(G / H),
            "load": wall_pressure(scene, f, probe) / (RHO0 * G * H),
            "probe": probe_pressure(f, probe, scene.smoothing_length, mass=scene.mass,
                                    kernel=scene.config.kernels.for_quantity("pressure")) / (RHO0 * G * H),
            "rest_load": rest / (tank.eos.rest_density * G * (surface - points[:, 1]))}


@pytest.fixture(scope="module")
def buchner(tmp_path_factory, worker_id):
    """Measurements of the H/dx = 20 run (computed once per session under pytest-xdist)."""
    data = shared("buchner", _measurements, tmp_path_factory, worker_id)
    tau = data["tau"]
    print(f"\nBuchner H/dx = {RESOLUTION}: wall load plateau {plateau_pressure(tau, data['load']):.3f}, "
          f"impact {impact_time(tau, data['load']):.3f}; particle probe plateau "
          f"{plateau_pressure(tau, data['probe']):.3f}, impact {impact_time(tau, data['probe']):.3f}")
    return data


def test_wall_load_at_rest_is_hydrostatic(buchner):
    # the settled tank: side walls at y = 0.2, 0.6 and 0.4 m, floor at x = 0.5 and 1.3 m
    np.testing.assert_allclose(buchner["rest_load"], 1.0, atol=0.02)


def test_wall_load_plateau_matches_buchner(buchner):
    value, tol = BUCHNER_PLATEAU
    plateau = plateau_pressure(buchner["tau"], buchner["load"])
    assert abs(plateau - value) <= tol, f"wall-load plateau p* = {plateau:.3f}, criterion {value} +- {tol}"


def test_particle_probe_plateau_matches_buchner(buchner):
    value, tol = BUCHNER_PLATEAU
    plateau = plateau_pressure(buchner["tau"], buchner["probe"])
    assert abs(plateau - value) <= tol, f"particle-probe plateau p* = {plateau:.3f}, criterion {value} +- {tol}"
