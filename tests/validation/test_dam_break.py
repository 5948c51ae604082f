"""Dam-break validation (issue 2): a 2D column a x 2a released in a tank 5a long, against
Martin & Moyce (1952) Tables 2 (surge front) and 6 (residual height at the back wall),
and a coarse 3D column extruded across a thin tank.

The front is the largest x of main-body particles within 3 dx of the floor, plus dx/2:
particles closer than 1.5 dx are linked and only the largest linked body counts, so
spray and isolated drops are ignored (:func:`sphjax.post.recorders.surge_front`).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import sphjax
from conftest import shared
from sphjax.post.recorders import column_height, surge_front
from experiments.validation.metrics import MM_FRONT_WINDOW, MM_MAX_SHIFT, martin_moyce_scores

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "tests" / "data"
FRONT_CSV = DATA / "mm1952_n2_a225in_table2_front.csv"
HEIGHT_CSV = DATA / "mm1952_n2_a225in_table6_height.csv"
A = 0.05715          # column width a, m (2.25 in)
G = 9.81

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group(__name__)]

# Measured 2026-12-23 (2-core AMD EPYC CPU, jax 0.10.2; pytest -s prints the tables): 2D front
# mean 5.0 %, max 8.6 % (shift at the +0.2 bound; unconstrained best fit +0.302); Table 6 mean
# 3.0 %, max 9.2 %; 3D front (a/dx = 10) mean 3.9 %, max 5.4 %.  Each bound is 1.3-1.5x its figure.
FRONT_MEAN, FRONT_MAX = 0.07, 0.12
HEIGHT_MEAN, HEIGHT_MAX = 0.045, 0.12
FRONT_3D_MEAN, FRONT_3D_MAX = 0.058, 0.08


def _table(name, err, t_label):
    rows = "\n".join(f"    {t:5.2f}  {r:6.3f}  {s:6.3f}  {abs(s - r) / r:6.1%}"
                     for t, r, s in zip(err.t_ref, err.ref, err.sim))
    return f"{name}: shift {err.shift:+.3f}, mean {err.mean:.1%}, max {err.max:.1%}\n    {t_label}  ref     sim     err\n{rows}"


def _dam_break_2d_measurements():
    """Run the 2D scene once and reduce it to the measured curves (host arrays)."""
    # t_end covers Table 6 up to tau = 3.06; frames every 5 ms (dT = 0.09) for the front fit
    scene = sphjax.load_scene(ROOT / "configs" / "dam_break_2d.yaml",
                              ["solver.t_end=0.24", "solver.frame_interval=0.005"])
    result = sphjax.run(scene, raise_on_error=False)
    x = result.frames["position"]
    return {"time": result.frames["time"], "front": surge_front(x, scene.spacing),
            "height": column_height(x, scene.spacing), "status": result.frames["status"],
            "lowest": x.min(axis=(0, 1)), "highest": x.max(axis=(0, 1)), "failed": result.error is not None,
            "wall_time": result.stats["wall_time"], "steps": result.stats["steps"]}


@pytest.fixture(scope="module")
def dam_break_2d(tmp_path_factory, worker_id):
    """(scene, measurements, scores) of the 2D dam break at a/dx = 40.

    Under pytest-xdist the run happens once per session (``conftest.shared``).
    """
    scene = sphjax.load_scene(ROOT / "configs" / "dam_break_2d.yaml")
    assert A / scene.spacing >= 40 - 1e-9, "the Martin & Moyce criterion is stated for a/dx >= 40"
    data = shared("dam_break_2d", _dam_break_2d_measurements, tmp_path_factory, worker_id)
    scores = martin_moyce_scores(data["time"], data["front"], data["height"], A, G, FRONT_CSV, HEIGHT_CSV)
    print(f"\n2D dam break: a/dx = {A / scene.spacing:.0f}, {scene.n_particles} particles, "
          f"{int(data['steps'])} steps, {float(data['wall_time']):.1f} s wall")
    for key, label in (("front", "T"), ("front_free", "T"), ("height", "tau"), ("height_shifted", "tau")):
        print(_table(key, scores[key], label))
    return scene, data, scores


def test_front_matches_martin_moyce(dam_break_2d):
    """Table 2: mean relative error <= 7% and max <= 12% (1.4x the measured 5.0 / 8.6 %) over T in
    [0.8, 3.3], with a time shift fitted within the gate-removal allowance |shift| <= 0.2."""
    scene, _, scores = dam_break_2d
    err = scores["front"]
    assert abs(err.shift) <= MM_MAX_SHIFT + 1e-9
    assert err.mean <= FRONT_MEAN, _table("front", err, "T")
    assert err.max <= FRONT_MAX, _table("front", err, "T")
    # the compared fronts must be clear of the far wall: a free surge, no wall contact yet
    assert np.max(err.sim) * A < scene.upper[0] - 2 * scene.smoothing_length


@pytest.mark.xfail(strict=True, reason=(
    "known failure: the unconstrained best-fit gate shift is 0.302 at a/dx = 40 (2026-12-23; 0.25-0.29 before, "
    "0.22 at 20, 0.27 at 80), "
    "so the free-slip front leads Martin & Moyce by more than the 0.2 allowance; the column height at the "
    "back wall matches Table 6 without any shift, so it is not a late release of the column"))
def test_front_best_fit_shift_within_gate_allowance(dam_break_2d):
    """The unconstrained best-fit shift itself should lie within |shift| <= 0.2."""
    err = dam_break_2d[2]["front_free"]
    assert abs(err.shift) <= MM_MAX_SHIFT, _table("front_free", err, "T")


def test_column_height_matches_table6(dam_break_2d):
    """Table 6 (residual height at the back wall, no time shift): mean error <= 4.5%, max <= 12%
    (1.5x / 1.3x the measured 3.0 / 9.2 %) over tau = t sqrt(g/a) in [0.56, 3.06]."""
    err = dam_break_2d[2]["height"]
    assert err.t_ref[-1] >= 3.0
    assert err.mean <= HEIGHT_MEAN, _table("height", err, "tau")
    assert err.max <= HEIGHT_MAX, _table("height", err, "tau")


def test_dam_break_2d_stays_inside(dam_break_2d):
    scene, data, _ = dam_break_2d
    assert not data["failed"] and np.all(data["status"] == 0)
    assert np.all(data["lowest"] >= np.asarray(scene.lower)) and np.all(data["highest"] <= np.asarray(scene.upper))


def test_dam_break_3d_front_early():
    """Coarse 3D column (a/dx = 10, HCP, tank a/2 wide with free-slip side walls): the front
    over T in [0.8, 2.0] follows Table 2 within mean 5.8% / max 8% (1.5x the measured 3.9 / 5.4 %)
    with |shift| <= 0.2, and no particle leaves the domain."""
    scene = sphjax.load_scene(ROOT / "configs" / "dam_break_3d.yaml",
                              ["particles.spacing=0.005715", "solver.t_end=0.11", "solver.frame_interval=0.005"])
    result = sphjax.run(scene)
    x = result.frames["position"]
    front = surge_front(x, scene.spacing, vertical=2)
    scores = martin_moyce_scores(result.frames["time"], front, None, A, G, FRONT_CSV, HEIGHT_CSV,
                                 window=(MM_FRONT_WINDOW[0], 2.0))
    err = scores["front"]
    print(f"\n3D dam break: a/dx = {A / scene.spacing:.0f}, {scene.n_particles} particles, "
          f"{result.stats['wall_time']:.1f} s wall\n" + _table("front 3D", err, "T")
          + f"\n  best-fit shift {scores['front_free'].shift:+.3f}")
    assert result.error is None and np.all(result.frames["status"] == 0)
    assert np.all(x >= np.asarray(scene.lower)) and np.all(x <= np.asarray(scene.upper))
    assert err.mean <= FRONT_3D_MEAN and err.max <= FRONT_3D_MAX, _table("front 3D", err, "T")
