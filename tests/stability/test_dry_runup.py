"""Dry-bed run-up (issue 5): the dam-break bore of a column a x 2a (H = 2a) runs over a dry
floor, up a dry 30 degree plane (a halfspace solid, toe at x = 2.5a) as a thin film, and
back down; tank 15a x 8a, run to tau = t sqrt(g / H) = 10.

CI size: a/dx = 10 (200 particles, 9,600 steps, float32).  Full size: a/dx = 40
(experiments/stability/run.py dry_runup).

Criteria, on every frame:
  * integrity: status mask clean, no NaN, nothing outside the tank, masses bit-identical,
    particle count constant; and no particle inside the slope: the signed distance of every
    particle to the plane (computed here from the plane, independently of the engine) >= 0;
  * run-up: the highest particle over the slope, R = max y (x > toe), never exceeds the
    energy bound H + v^2 / (2g) = 3H, with v = 2 sqrt(gH) Ritter's dry-bed front speed (the
    fastest a dam-break front can run; the measured bore reaches the toe at ~1.4 m/s < v);
  * energy: kinetic + potential never exceeds E(0) by more than 1 %.
"""
from __future__ import annotations

import numpy as np
import pytest

from experiments.stability import cases as st
from stability_util import report, shared

pytestmark = pytest.mark.slow
H = 2 * st.A


@pytest.fixture(scope="module")
def runup(tmp_path_factory, worker_id):
    def compute():
        scene = st.dry_runup(a_dx=10.0, tau_end=10.0)
        return st.measure("dry_runup", st.run_checked(scene))
    return shared("dry_runup", compute, tmp_path_factory, worker_id)


def _energy_rise(m):
    e = m["kinetic"] + m["potential"]
    return float((e.max() - e[0]) / e[0])


def test_dry_runup_stays_out_of_the_slope(runup):
    m = runup
    dx = float(m["spacing"])
    bound = H + (2 * np.sqrt(st.G * H)) ** 2 / (2 * st.G)
    report("dry run-up", m, runup_over_H=float(m["runup"]) / H, bound_over_H=bound / H,
           bore_speed=float(m["bore_speed"]), min_slope_distance_over_dx=float(m["slope_distance_min"]) / dx,
           energy_rise=_energy_rise(m), max_speed=float(m["max_speed"].max()))
    st.assert_integrity(m, dx)
    assert float(m["slope_distance_min"]) >= 0.0, "a particle below the slope"
    assert float(m["runup"]) > H, "the bore did not run up the slope"


def test_dry_runup_below_the_energy_bound(runup):
    m = runup
    bound = H + (2 * np.sqrt(st.G * H)) ** 2 / (2 * st.G)
    assert float(m["runup"]) <= bound, f"run-up {float(m['runup']) / H:.3f} H above the bound {bound / H:.3f} H"
    rise = _energy_rise(m)
    assert rise <= 0.01, f"E rose {rise:.2%} above E(0)"
