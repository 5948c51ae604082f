"""Solitary wave on a flat bed (issue 3): configs/solitary_wave_2d.yaml as shipped, H/d = 0.1 at
d/dx = 20 (11,490 particles, quintic spline), run while the crest travels 10 d.

How it is measured: the surface elevation is the particles' volume per unit length,
Gaussian-smoothed over 8 dx (sphjax.post.recorders.surface_elevation), and the crest is the
vertex of a parabola fitted within 8 dx of its maximum (recorders.wave_crest).  The
celerity is the least-squares slope of x_crest(t) over all frames; the amplitude change
compares the last crest height with the first, both measured the same way.
Measured (2026-12-18, this configuration): celerity +0.06 % of sqrt(g (d + H)), amplitude
-0.25 % over 10 d of travel.  With the Wendland C2 kernel the config had before (support
2.6 dx) the crest decayed and the front flattened into a shelf: -5.3 % at d/dx = 14 and
-10.5 % at 20, which is why this test ran at 14 until then.  The bounds below (1.5x the
errors measured on 2026-12-23, the same figures) are far tighter than the issue's 10 %, so that
such a regression shows.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import sphjax
from conftest import shared
from sphjax.post.recorders import wave_crest
from sphjax.waves import solitary_celerity, solitary_surface

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "configs" / "solitary_wave_2d.yaml"
DEPTH, HEIGHT, CREST, LENGTH = 0.1, 0.01, 0.9, 2.8     # m, as in the config
SPACING = DEPTH / 20                                   # as in the config
OVERRIDES: list[str] = []
# measured 2026-12-23 (2-core AMD EPYC CPU, jax 0.10.2; pytest -s prints them): celerity
# +0.063 % of sqrt(g (d + H)), crest height -0.253 % over 9.99 d; the tolerances are ~1.5x each
CELERITY_TOLERANCE = 0.001
AMPLITUDE_TOLERANCE = 0.0038

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def wave(tmp_path_factory, worker_id):
    """The run's crest track (computed once per session, shared by the xdist workers)."""
    def compute():
        scene = sphjax.load_scene(CONFIG, OVERRIDES)
        assert scene.spacing == pytest.approx(SPACING)
        result = sphjax.run(scene)
        x = np.arange(0.0, LENGTH, 0.25 * SPACING)
        xc, hc = wave_crest(result.frames["position"], SPACING, x, DEPTH, bounds=(0.0, LENGTH))
        return {"time": result.frames["time"], "xc": xc, "hc": hc, "status": result.frames["status"],
                "failed": result.error is not None, "gravity": float(np.linalg.norm(scene.gravity))}
    return shared("solitary_wave", compute, tmp_path_factory, worker_id)


def test_initial_fill_carries_the_wave_volume():
    scene = sphjax.load_scene(CONFIG, OVERRIDES)
    n_still = int(round(LENGTH * DEPTH / SPACING**2))
    x = np.linspace(0, LENGTH, 20001)
    wave_volume = np.trapezoid(solitary_surface(x, HEIGHT, DEPTH, CREST), x) / SPACING**2
    assert abs(scene.n_particles - n_still - wave_volume) <= 1.0


def test_celerity_matches_sqrt_g_d_plus_h(wave):
    t, xc = wave["time"], wave["xc"]
    assert xc[-1] - xc[0] > 9.0 * DEPTH                  # it did travel ~10 d
    c = np.polyfit(t, xc, 1)[0]
    g = float(wave["gravity"])
    c_exact = solitary_celerity(HEIGHT, DEPTH, g)
    print(f"\nsolitary wave: celerity {c:.5f} m/s, {c / c_exact - 1:+.3%} of sqrt(g (d + H)); travel {(xc[-1] - xc[0]) / DEPTH:.2f} d")
    lines = [ln for ln in (ROOT / "tests" / "data" / "solitary_wave_params.csv").read_text().splitlines()
             if ln.strip() and not ln.startswith("#")]
    cols = lines[0].split(",")
    ref = np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]])
    row = ref[np.isclose(ref[:, cols.index("H_over_d")], HEIGHT / DEPTH)][0]
    assert np.isclose(c_exact / np.sqrt(g * DEPTH), row[cols.index("c_over_sqrt_gd_Rayleigh")], rtol=1e-5)
    assert abs(c / c_exact - 1) < CELERITY_TOLERANCE, f"celerity {c:.4f} m/s vs {c_exact:.4f} m/s"


def test_amplitude_is_preserved(wave):
    hc = wave["hc"]
    change = hc[-1] / hc[0] - 1
    print(f"\nsolitary wave: crest height {hc[0]:.6f} -> {hc[-1]:.6f} m ({change:+.3%})")
    assert abs(change) < AMPLITUDE_TOLERANCE, f"crest height {hc[0]:.5f} -> {hc[-1]:.5f} m ({change:+.1%})"
    assert np.all(wave["status"] == 0) and not bool(wave["failed"])
