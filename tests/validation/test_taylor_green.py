"""Taylor-Green vortex validation (issue 2): periodic unit square, U = 1, nu = 0.01 (Re = 100),
laminar (Morris) viscosity, configs/taylor_green_2d.yaml at the modest resolution L/dx = 32.

The criterion is on the max velocity: max|u| over all particles is taken at every frame
(every 0.05 s) and ln max|u| is fitted by least squares with a straight line over the
whole run, t in [0, 2] s; the slope must be within 5 % (the issue's criterion; held here to
2.2 %, 1.5x the measured error) of the slope of the same fit to the reference series
tests/data/tgv2d_Re100_decay.csv (analytic, -8 pi^2/Re = -0.7896 1/s).  The kinetic energy
(domain mean of |u|^2 / 2, Ekin_mean in the CSV) decays at twice that rate (held to 1.3 %).

The scheme needs the ``shifting`` effect, which moves particles (the step applies the
effects' shift hooks, ``Simulation.shift_fn``).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import sphjax
from sphjax.post.reference import read_reference

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "configs" / "taylor_green_2d.yaml"
REFERENCE = ROOT / "tests" / "data" / "tgv2d_Re100_decay.csv"
OVERRIDES = ["particles.spacing=0.03125", "solver.t_end=2.0", "solver.frame_interval=0.05"]
WINDOW = (0.0, 2.0)          # fit window, s
RE = 100.0
# measured 2026-12-23 (2-core AMD EPYC CPU, jax 0.10.2; pytest -s prints them): max|u| decays
# 1.52 % slower than the reference, E_kin 0.86 % slower; the tolerances are ~1.5x each
UMAX_TOLERANCE = 0.022
EKIN_TOLERANCE = 0.013

# one xdist worker runs the whole module, so that its module-scoped run is computed once (make test: --dist loadgroup)
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("taylor_green")]


def decay_rate(t, values, window=WINDOW):
    """Least-squares slope of ln(values) against t (1/s) over t in ``window``."""
    t = np.asarray(t, float)
    keep = (t >= window[0] - 1e-9) & (t <= window[1] + 1e-9)
    return float(np.polyfit(t[keep], np.log(np.asarray(values, float)[keep]), 1)[0])


@pytest.fixture(scope="module")
def vortex():
    scene = sphjax.load_scene(CONFIG, OVERRIDES)
    assert scene.config.material.viscosity * RE == pytest.approx(1.0)
    result = sphjax.run(scene)
    speed = np.linalg.norm(result.frames["velocity"], axis=-1)              # (T, N)
    _, ref = read_reference(REFERENCE)
    return {"t": result.frames["time"], "umax": speed.max(axis=1), "ekin": 0.5 * np.mean(speed**2, axis=1),
            "ref": ref, "result": result}


def test_reference_is_the_analytic_decay():
    _, ref = read_reference(REFERENCE)
    assert decay_rate(ref["t"], ref["umax_over_U"]) == pytest.approx(-8 * np.pi**2 / RE, rel=1e-4)


def test_max_velocity_decay_rate(vortex):
    ref = vortex["ref"]
    expected = decay_rate(ref["t"], ref["umax_over_U"])
    rate = decay_rate(vortex["t"], vortex["umax"])
    print(f"\nTaylor-Green: max|u| decay rate {rate:.5f} 1/s, {rate / expected - 1:+.3%} of {expected:.5f}")
    assert vortex["result"].error is None
    assert abs(rate / expected - 1) < UMAX_TOLERANCE, f"max|u| decays at {rate:.4f} 1/s, reference {expected:.4f} 1/s"


def test_kinetic_energy_decay_rate(vortex):
    ref = vortex["ref"]
    expected = decay_rate(ref["t"], ref["Ekin_mean"])
    rate = decay_rate(vortex["t"], vortex["ekin"])
    print(f"\nTaylor-Green: E_kin decay rate {rate:.5f} 1/s, {rate / expected - 1:+.3%} of {expected:.5f}")
    assert abs(rate / expected - 1) < EKIN_TOLERANCE, f"E_kin decays at {rate:.4f} 1/s, reference {expected:.4f} 1/s"
