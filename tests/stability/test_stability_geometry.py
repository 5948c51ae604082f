"""Geometry (issue 5): sharp 90 degree corners and a thin breakwater.

Thin breakwater: a dam break (column a x 2a, H = 2a) in a closed tank 6a x 3a onto a
vertical plate half a smoothing length thick (0.5 h = 0.65 dx, a box solid) and a high,
standing on the floor at x = 3a; the bore overtops it, so the plate's two convex 90 degree
top corners and the tank's four corners are all hit.  Run to tau = t sqrt(g / H) = 8 with
400 frames (one every 0.1 dx of travel at the bore speed).
3D box corner: a column a x a x 2a in the corner of a box 3a x a x 2.5a (float32): at t = 0
it fills two three-plane corners, then the flow hits the far pair (three-plane corners are
not corrected by the wall scheme, so this is its worst case).  Run to tau = 6.

CI size: a/dx = 10 (2D, 200 particles) and a/dx = 6 (3D, 432 particles).  Full size:
a/dx = 40 and 20 (experiments/stability/run.py thin_breakwater box_corner_3d).

Criteria, on every frame:
  * integrity: status mask clean, no NaN, nothing outside the box, nothing inside the
    plate (SDF >= 0), masses bit-identical, particle count constant;
  * nothing passes through the plate: every particle whose side of the plate's centre line
    changes between consecutive frames is above the crest (y > top - dx) in one of them;
  * energy: kinetic + potential never exceeds E(0) by more than 1 %.
"""
from __future__ import annotations

import numpy as np
import pytest

from experiments.stability import cases as st
from stability_util import report, shared

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def breakwater(tmp_path_factory, worker_id):
    def compute():
        scene = st.thin_breakwater(a_dx=10.0, tau_end=8.0)
        return st.measure("thin_breakwater", st.run_checked(scene))
    return shared("thin_breakwater", compute, tmp_path_factory, worker_id)


def test_thin_breakwater_is_never_crossed(breakwater):
    m = breakwater
    dx = float(m["spacing"])
    e = m["kinetic"] + m["potential"]
    rise = float((e.max() - e[0]) / e[0])
    report("thin breakwater", m, thickness_over_h=float(m["thickness"]) / float(m["h"]),
           crossings=int(m["crossings"]), lowest_crossing_above_crest_over_dx=(float(m["lowest_crossing"]) - st.BREAKWATER_TOP) / dx,
           far_side_at_end=int(m["far_side_end"]), energy_rise=rise, max_speed=float(m["max_speed"].max()))
    assert float(m["thickness"]) == pytest.approx(0.5 * float(m["h"]), rel=1e-6)
    st.assert_integrity(m, dx)
    assert int(m["crossings"]) > 0, "the bore never overtopped the plate"
    assert float(m["lowest_crossing"]) > st.BREAKWATER_TOP - dx, "a particle passed through the plate"
    assert rise <= 0.01, f"E rose {rise:.2%} above E(0)"


@pytest.fixture(scope="module")
def corner_3d(tmp_path_factory, worker_id):
    def compute():
        scene = st.box_corner_3d(a_dx=6.0, tau_end=6.0)
        return st.measure("box_corner_3d", st.run_checked(scene))
    return shared("box_corner_3d", compute, tmp_path_factory, worker_id)


def test_3d_box_corner(corner_3d):
    m = corner_3d
    dx = float(m["spacing"])
    e = m["kinetic"] + m["potential"]
    rise = float((e.max() - e[0]) / e[0])
    report("3D box corner", m, min_wall_distance_over_dx=float(m["min_wall_distance"]) / dx, energy_rise=rise,
           max_speed=float(m["max_speed"].max()))
    st.assert_integrity(m, dx)
    assert float(m["min_wall_distance"]) >= 0.0
    assert rise <= 0.01, f"E rose {rise:.2%} above E(0)"


@pytest.fixture(scope="module")
def pocket(tmp_path_factory, worker_id):
    def compute():
        return st.measure("narrow_pocket", st.run_checked(st.narrow_pocket()))
    return shared("narrow_pocket", compute, tmp_path_factory, worker_id)


def test_narrow_pocket_between_two_solids(pocket):
    """A mound whose shoreward foot is 0.3 dx from a beach toe (design 107 of the equal-budget
    random search), d/dx = 5, a solitary wave to 1.4 s.  The three solids' ghost regions
    overlap in the pocket; before the walls' moment floor (walls._floored) the fluid moment
    matrix there was indefinite and this run stopped at step 4 (CFL violated; 5 of the 8
    such designs blew up as regular runs, all 8 in the design study's masked mode).
    Criteria: integrity, and no particle faster than the wave's celerity
    sqrt(g (d + H)) = 1.13 m/s (measured 2026-12-17: 0.61 m/s)."""
    m = pocket
    report("narrow pocket", m, max_speed=float(m["max_speed"].max()))
    st.assert_integrity(m, float(m["spacing"]))
    assert float(m["max_speed"].max()) <= np.sqrt(st.G * 0.13)
