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
from experiments.validation.metrics import (BUCHNER_DEPTH, BUCHNER_IMPACT_WINDOW, BUCHNER_PLATEAU, buchner_config,
                                            buchner_scores, free_surface, impact_time, plateau_pressure)

ROOT = Path(__file__).resolve().parents[2]
H = BUCHNER_DEPTH
G = 9.81
RHO0 = 1000.0
RESOLUTION = 20
REFERENCE = ROOT / "tests" / "data" / "buchner2002_p1_pysph.csv"
# CI tolerance on the plateau p* about the criterion's 0.54: 1.5x the error measured at H/dx 20
# (2026-12-23, 2-core AMD EPYC, jax 0.10.2: load 0.519, probe 0.516, i.e. 0.021 / 0.024 low)
PLATEAU_TOLERANCE = 0.035

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group(__name__)]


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
    print(f"  rest load / rho0 g (H_s - y): {np.round(data['rest_load'], 4)}, "
          f"worst {np.abs(data['rest_load'] - 1).max():.4f}; reference impact {buchner_scores(tau, data['load'], REFERENCE)['impact_ref']:.3f}")
    return data


def test_wall_load_at_rest_is_hydrostatic(buchner):
    # the settled tank: side walls at y = 0.2, 0.6 and 0.4 m, floor at x = 0.5 and 1.3 m (measured
    # 2026-12-23: 1.0057, 1.0079, 1.0064, 1.0041, 1.0040; the tolerance is 1.5x the worst)
    np.testing.assert_allclose(buchner["rest_load"], 1.0, atol=0.012)


def test_wall_load_plateau_matches_buchner(buchner):
    value, tol = BUCHNER_PLATEAU[0], PLATEAU_TOLERANCE
    plateau = plateau_pressure(buchner["tau"], buchner["load"])
    assert abs(plateau - value) <= tol, f"wall-load plateau p* = {plateau:.3f}, criterion {value} +- {tol}"


def test_particle_probe_plateau_matches_buchner(buchner):
    value, tol = BUCHNER_PLATEAU[0], PLATEAU_TOLERANCE
    plateau = plateau_pressure(buchner["tau"], buchner["probe"])
    assert abs(plateau - value) <= tol, f"particle-probe plateau p* = {plateau:.3f}, criterion {value} +- {tol}"


@pytest.mark.xfail(strict=True, reason=(
    "known gap (docs/validation.md, Buchner): the impact is late.  Measured 2026-12-23 (2-core AMD EPYC, "
    "jax 0.10.2) at H/dx 20: wall load 2.691, particle probe 2.655, against Buchner's 2.511 (the data's first "
    "p* > 0.25) and the criterion 2.35-2.65; at H/dx 40 (2026-12-17) 2.713 / 2.712.  The free-slip floor "
    "lets a thin wedge run ahead, which runs up the wall as a sheet before the load rises (the probe is 0.005 "
    "past the window, within round-off of it; the load, 0.04 past, keeps this failing)"))
def test_impact_time_matches_buchner(buchner):
    """Both measures first exceed p* = 0.25 within the criterion tau in [2.35, 2.65], which holds
    Buchner's own 2.51 (``buchner_scores``: the data measured the same way)."""
    lo, hi = BUCHNER_IMPACT_WINDOW
    scores = {k: buchner_scores(buchner["tau"], buchner[k], REFERENCE) for k in ("load", "probe")}
    assert lo <= scores["load"]["impact_ref"] <= hi
    for k, sc in scores.items():
        assert lo <= sc["impact"] <= hi, f"{k}: impact tau = {sc['impact']:.3f}, Buchner {sc['impact_ref']:.3f}"
