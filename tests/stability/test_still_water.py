"""Long still water (issue 5): 20 s of physical time in the tank of
configs/hydrostatic_2d.yaml (H = 1 m deep, 2 m wide, Wendland C2 with h = 2 dx), at rest.

CI size: H/dx = 10 (200 particles, 20 s, float32).  Full size: H/dx = 50, the config's
resolution, also for 20 s (experiments/stability/run.py still_water).

Criteria, on every frame from t = 0 to 20 s:
  * integrity: status mask clean, no NaN, no particle outside the tank, masses
    bit-identical, particle count constant;
  * velocity: max |u| < 0.01 sqrt(g H);
  * flat surface: the free surface, the top particle of each lattice column (particles
    within dx horizontally of points every dx across the tank; see
    :func:`experiments.stability.cases.surface_span`) spans less than dx from its lowest to its highest point.
"""
from __future__ import annotations

import numpy as np
import pytest

from experiments.stability import cases as st
from stability_util import report, shared

pytestmark = pytest.mark.slow
DEPTH = 1.0


@pytest.fixture(scope="module")
def tank(tmp_path_factory, worker_id):
    def compute():
        scene = st.still_water(depth_dx=10.0, t_end=20.0)
        return st.measure("still_water", st.run_checked(scene))
    return shared("still_water", compute, tmp_path_factory, worker_id)


def test_still_water_stays_at_rest_and_flat(tank):
    m = tank
    umax = m["max_speed"].max() / np.sqrt(st.G * DEPTH)
    span = m["surface_span"].max() / float(m["spacing"])
    report("long still water", m, t_end=float(m["time"][-1]), umax_over_sqrt_gH=float(umax),
           surface_span_over_dx=float(span))
    st.assert_integrity(m, float(m["spacing"]))
    assert float(m["t_expected"]) >= 20.0 - 1e-9
    assert umax < 0.01, f"max |u| = {umax:.4f} sqrt(gH)"
    assert span < 1.0, f"the free surface spans {span:.3f} dx"
