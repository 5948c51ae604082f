"""Violent impact (issue 5): the 2D dam break of configs/dam_break_2d.yaml (column a x 2a,
H = 2a, tank 5a x 3.5a, closed at the top) runs into the far wall, up it to the ceiling,
along the ceiling and down the back wall, to tau = t sqrt(g / H) = 8.

CI size: a/dx = 10 (200 particles, 7,680 steps, float32).  Full size: a/dx = 40, the
config's resolution (experiments/stability/run.py violent_impact).

Criteria, on every frame:
  * integrity: status mask clean, no NaN, no particle outside the tank, every particle's
    mass bit-identical to its initial mass, particle count constant;
  * energy: E = kinetic + potential (above the floor) never exceeds E(0) by more than 1 %
    (the only source is the elastic energy of the hydrostatic start, ~gH/c0^2 = 0.5 % of E(0));
  * speed: max |u| < 2 sqrt(2 g H), twice the free-fall speed from the column top.
"""
from __future__ import annotations

import numpy as np
import pytest

from experiments.stability import cases as st
from stability_util import report, shared

pytestmark = pytest.mark.slow
H = 2 * st.A


@pytest.fixture(scope="module")
def impact(tmp_path_factory, worker_id):
    def compute():
        scene = st.violent_impact(a_dx=10.0, tau_end=8.0)
        return st.measure("violent_impact", st.run_checked(scene))
    return shared("violent_impact", compute, tmp_path_factory, worker_id)


def test_violent_impact_integrity_and_energy(impact):
    m = impact
    e = m["kinetic"] + m["potential"]
    rise = float((e.max() - e[0]) / e[0])
    report("violent impact", m, tau_end=float(m["tau"][-1]), energy_rise=rise,
           max_speed=float(m["max_speed"].max()))
    st.assert_integrity(m, float(m["spacing"]))
    assert float(m["t_expected"]) / st.tau_scale(H) >= 8.0 - 1e-9
    assert rise <= 0.01, f"E rose {rise:.2%} above E(0)"


def test_violent_impact_speed_bounded(impact):
    m = impact
    bound = 2.0 * np.sqrt(2 * st.G * H)
    k = int(np.argmax(m["max_speed"]))
    assert m["max_speed"].max() < bound, (f"max |u| = {m['max_speed'].max():.3f} m/s at tau = {m['tau'][k]:.2f} "
                                          f"exceeds 2 sqrt(2gH) = {bound:.3f} m/s")
