"""Single precision (issue 5): a long float32 run.

Water 0.2 x 0.06 m at the left of a closed 0.3 x 0.15 m tank starts hydrostatic and moving
at 0.3 m/s: it slams into the far wall, sloshes, and slowly settles, so the run covers a
violent phase and a long quiet one where float32 round-off is largest against the signal.

CI size: 5,000 steps at dx = 6 mm (330 particles, 0.78 s).  Full size: 100,000 steps at
the same resolution (15.6 s; experiments/stability/float32_long.py).

Criteria:
  * integrity on every frame: status mask clean, no NaN, nothing outside the tank, masses
    bit-identical, particle count constant;
  * energy: kinetic + potential never exceeds E(0) by more than 1 % (E(0) includes the
    initial kinetic energy);
  * clock: the float32 simulated time after n steps is n dt (computed in float64) to within
    4 float32 ulps of t, i.e. the clock is as exact as float32 allows (it is kept apart
    from the physics criteria: the engine accumulates t += dt in float32, which fails it).
"""
from __future__ import annotations

import numpy as np
import pytest

from experiments.stability import cases as st
from stability_util import report, shared

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def sloshing(tmp_path_factory, worker_id):
    def compute():
        scene = st.sloshing(steps=5000, dtype="float32")
        return st.measure("sloshing", st.run_checked(scene))
    return shared("float32_sloshing", compute, tmp_path_factory, worker_id)


def test_float32_sloshing_5k_steps(sloshing):
    m = sloshing
    e = m["kinetic"] + m["potential"]
    rise = float((e.max() - e[0]) / e[0])
    clock = abs(float(m["end_time"]) - float(m["t_expected"])) / float(m["t_expected"])
    report("float32 sloshing", m, energy_rise=rise, clock_error=clock, max_speed=float(m["max_speed"].max()),
           final_ke_fraction=float(m["kinetic"][-1] / m["kinetic"][0]))
    assert str(m["position_dtype"]) == "float32"
    assert int(m["steps"]) >= 5000
    st.assert_integrity(m, float(m["spacing"]))
    assert rise <= 0.01, f"E rose {rise:.2%} above E(0)"


def test_float32_clock_is_exact_to_a_few_ulps(sloshing):
    m = sloshing
    t, exact = float(m["end_time"]), float(m["t_expected"])
    ulp = float(np.spacing(np.float32(exact)))
    assert abs(t - exact) <= 4 * ulp, f"t = {t:.9g} s vs n dt = {exact:.9g} s: {abs(t - exact) / ulp:.0f} ulps"
