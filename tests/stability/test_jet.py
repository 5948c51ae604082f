"""Speed and time step (issue 5): a high-speed jet onto a wall at dt = 0.9 x the stability limit.

A water block 0.1 x 0.04 m moving at 20 m/s (Froude number ~30 on its height; c0 = 200 m/s
from the design speed) is fired onto the right wall of a closed 0.3 x 0.2 m tank with gravity
on, and runs for 30 ms: impact at 7.5 ms (water-hammer pressure rho c0 u ~ 4 MPa), then the
sheet jets up and down the wall and into the corners.  The time step is fixed at
``solver.dt = 0.9 x scene.dt_limit`` (the CFL limit C = 0.4 here, so C = 0.36, against the
automatic 0.25).

CI size: dx = 4 mm (250 particles, ~3,500 steps, float32).  Full size: dx = 1 mm
(experiments/stability/run.py jet).

Criteria, on every frame:
  * integrity: status mask clean (it includes the CFL check), no NaN, nothing outside the
    tank, masses bit-identical, particle count constant;
  * energy: kinetic + potential never exceeds E(0) by more than 1 % (E(0) is almost all
    kinetic, 800 J/m);
  * speed: no particle faster than 5 x the jet, 100 m/s.  The corners of a flat-faced block
    striking a wall throw thin jets faster than the impact (singular in incompressible
    theory, so the peak grows as dx falls: 52.6 / 68.3 / 82.9 m/s at dx = 4 / 2 / 1 mm,
    2026-12-17); the bound is half the CFL design speed, at which the status mask's check
    stops a run.

The scene has Monaghan's quadratic viscosity, beta = 8 (as configs/dam_break_2d.yaml).
Without it the case failed at full size: the impact's water hammer is stored elastically
and handed on to the corner jets' leading particles, and one reached 214 m/s (the CFL check
stopped the run at t = 14.8 ms); at dx = 4 mm it was marginal.  With beta = 4, 8 and 16 the
full size runs clean (peak 76.1, 82.9, 71.7 m/s).
"""
from __future__ import annotations

import pytest

from experiments.stability import cases as st
from stability_util import report, shared

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def jet(tmp_path_factory, worker_id):
    def compute():
        scene = st.jet(spacing=0.004, t_end=0.03, dt_fraction=0.9)
        return st.measure("jet", st.run_checked(scene))
    return shared("jet", compute, tmp_path_factory, worker_id)


def test_jet_at_0p9_cfl(jet):
    m = jet
    e = m["kinetic"] + m["potential"]
    rise = float((e.max() - e[0]) / e[0])
    report("jet at 0.9 CFL", m, dt_over_limit=float(m["dt"]) / float(m["dt_limit"]), energy_rise=rise,
           max_speed=float(m["max_speed"].max()), error=str(m["error"]))
    assert float(m["dt"]) == pytest.approx(0.9 * float(m["dt_limit"]), rel=1e-9)
    st.assert_integrity(m, float(m["spacing"]))
    assert rise <= 0.01, f"E rose {rise:.2%} above E(0)"
    assert float(m["max_speed"].max()) <= st.JET_SPEED_BOUND
