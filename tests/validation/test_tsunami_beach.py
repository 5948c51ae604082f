"""The 2D tsunami scenes of issue 3 run stably and do what they are for:
configs/tsunami_beach_2d.yaml (solitary wave H/d = 0.3 up a 1:19.85 beach, as shipped) and
configs/dam_break_bore_2d.yaml (a dam-break bore onto the same beach, at a/dx = 12.5).

Numbers measured on 2026-12-23 (2-core AMD EPYC CPU, jax 0.10.2; ``pytest -s`` prints them):
beach: the crest runs at sqrt(g (d + H)) - 4.4 % on the flat bed (the ~0.5 s it is there); the
shoreline moves up the slope; maximum run-up (ground height at the landward tip) R/d = 0.196 at
t = 3.15 s, against Synolakis' breaking law 1.109 (H/d)^0.582 = 0.550: at d/dx = 10 the run-up
sheet thins below one particle early.  Bore at a/dx = 12.5: front error mean 12.2 %, max 15.0 %
over 1 < T < 3 (no gate shift); the bore reaches the seawall at t = 0.80 s.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import sphjax
from sphjax.post.recorders import shoreline, surge_front
from sphjax.waves import solitary_celerity

ROOT = Path(__file__).resolve().parents[2]

# Synolakis (1987), breaking solitary waves on the 1:19.85 beach: R/d = 1.109 (H/d)^0.582, here H/d = 0.3
RUNUP_LAW = 1.109 * 0.3**0.582
# the run-up at the config's d/dx = 10 (to 3.2 s) is far below the law: measured 2026-12-23
# (2-core AMD EPYC, jax 0.10.2) R/d = 0.196, 0.354 low; it converges towards the law with dx
# (docs/validation.md: 0.345 / 0.452 at d/dx 20 / 30).  The test holds the figure the docs quote
# for this resolution, R/d = 0.196 within 15 % (the run-up tip is one particle: R moves by a
# particle height, 0.1 d, only in steps of the slope's dx / 19.85), and that it stays below the law
RUNUP_AT_THIS_RESOLUTION = 0.196
RUNUP_TOLERANCE = 0.15
# the offshore crest's celerity, measured the same day: -4.4 % of sqrt(g (d + H)); tolerance 1.35x
CELERITY_TOLERANCE = 0.06

# one xdist worker runs the whole module, so that its module-scoped run is computed once (make test: --dist loadgroup)
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("tsunami_beach")]


@pytest.fixture(scope="module")
def beach():
    scene = sphjax.load_scene(ROOT / "configs" / "tsunami_beach_2d.yaml")
    return scene, sphjax.run(scene)


def test_beach_run_is_stable_and_contained(beach):
    scene, result = beach
    assert result.error is None and np.all(result.frames["status"] == 0)
    # the config's jittered partner count sizes the neighbour list for the whole run (the
    # lattice count re-allocated twice, each a recompile), and every chunk is one program
    assert result.stats["reallocations"] == 0
    x = result.frames["position"]
    assert np.all(x >= np.asarray(scene.lower)) and np.all(x <= np.asarray(scene.upper))
    # no particle inside the beach: the bundled profile, z = (x - 1.3) / 19.85 above the toe
    ground = np.interp(x[..., 0], [0.0, 1.3, 5.27], [0.0, 0.0, 0.2])
    assert np.all(x[..., 1] > ground)


def test_wave_travels_at_the_solitary_celerity_offshore(beach):
    from sphjax.post.recorders import wave_crest
    scene, result = beach
    t = result.frames["time"]
    sel = t <= 0.45                                      # crest on the flat bed (toe at 1.3 m)
    xc, _ = wave_crest(result.frames["position"][sel], scene.spacing, np.arange(0.0, 1.6, 0.0025), 0.1)
    c = np.polyfit(t[sel], xc, 1)[0]
    print(f"\nbeach: offshore celerity {c:.4f} m/s, {c / solitary_celerity(0.03, 0.1) - 1:+.2%} of sqrt(g (d + H))")
    assert abs(c / solitary_celerity(0.03, 0.1) - 1) < CELERITY_TOLERANCE, f"c = {c:.3f} m/s"


def test_wave_runs_up_the_beach(beach):
    scene, result = beach
    tip = shoreline(result.frames["position"], scene.spacing)
    level = 0.1
    assert tip[:, 0].max() - tip[0, 0] > 0.3                       # the shoreline moves up the slope
    # run-up: the ground elevation at the water's landward tip above still water (the tip of a
    # plunging jet is landward of the shoreline only briefly and sits above the ground, so the
    # particle's own height would overstate it)
    ground = np.interp(tip[:, 0] + 0.5 * scene.spacing, [0.0, 1.3, 5.27], [0.0, 0.0, 0.2])
    runup = (ground - level).max() / 0.1
    t_max = result.frames["time"][np.argmax(ground)]
    print(f"\nbeach: R/d = {runup:.4f} at t = {t_max:.2f} s; Synolakis {RUNUP_LAW:.4f}, error {runup - RUNUP_LAW:+.4f}")
    assert abs(runup / RUNUP_AT_THIS_RESOLUTION - 1) <= RUNUP_TOLERANCE, \
        f"R/d = {runup:.3f}, docs: {RUNUP_AT_THIS_RESOLUTION} at d/dx = 10 (Synolakis' law {RUNUP_LAW:.3f})"
    assert runup < RUNUP_LAW                          # the known under-prediction at d/dx = 10
    assert 2.5 < t_max < 3.2, f"maximum run-up at t = {t_max:.2f} s"   # after the crest reaches the shoreline


def test_dam_break_bore_front_and_impact():
    a = 0.125
    scene = sphjax.load_scene(ROOT / "configs" / "dam_break_bore_2d.yaml",
                              ["particles.spacing=0.01", "solver.t_end=0.9"])
    result = sphjax.run(scene)
    assert result.error is None and np.all(result.frames["status"] == 0)
    t = result.frames["time"]
    x = result.frames["position"]
    T = t * np.sqrt(2 * 9.81 / a)
    ref = np.loadtxt(ROOT / "tests" / "data" / "mm1952_n2_a225in_table2_front.csv", delimiter=",",
                     comments="#", skiprows=4)
    front = surge_front(x, scene.spacing) / a
    sel = (T > 1.0) & (T < 3.0)
    expected = np.interp(T[sel], ref[:, 0], ref[:, 1])
    # a/dx = 12.5 and no gate-time shift: the front runs ahead of Martin & Moyce (measured with
    # the no-tension clamp: mean 12 %, max 15.0 % over 1 < T < 3; a/dx = 40 with the 0.2 shift is
    # tests/validation/test_dam_break.py)
    err = np.abs(front[sel] / expected - 1)
    print(f"\nbore: front error mean {err.mean():.2%}, max {err.max():.2%}")
    assert err.mean() < 0.15 and err.max() < 0.2, np.c_[T[sel], front[sel], expected]
    tip = shoreline(x, scene.spacing)
    arrival = t[np.argmax(tip[:, 0] > scene.upper[0] - 2 * scene.spacing)]
    print(f"bore: reaches the seawall at t = {arrival:.3f} s")
    assert 0.6 < arrival < 0.9, f"bore reaches the seawall at t = {arrival:.2f} s"
