"""Neighbour list (issue 5): an overflow forced mid-run recovers and gives the same
trajectory as a run allocated large enough from the start.

Moved here from tests/test_invariants.py (it was
``test_overflow_mid_run_recovers_with_identical_trajectory``) and extended with the
stability criteria.  Two float64 blocks collide at 2 m/s relative speed, so the pair count
grows past a tight buffer (capacity factor 1.0) mid-run; :func:`sphjax.run` re-allocates
and re-runs the chunk from the last good state.

CI size = full size: 2 x 400 particles, 0.04 s (~1,000 steps).

Criteria: at least one re-allocation, all after t = 0; positions equal to the roomy run
(capacity factor 3.0, no re-allocation) to 1e-10 m on every frame; status clean, no NaN,
nothing outside the box and the particle count constant in both runs; kinetic energy
never above its initial value (no gravity: the collision only dissipates).
"""
from __future__ import annotations

import numpy as np

import sphjax
from experiments.stability import cases as st


def test_overflow_mid_run_recovers_with_identical_trajectory():
    raw = {"name": "collide", "dim": 2, "dtype": "float64", "domain": {"lower": [0, 0], "upper": [0.4, 0.2]},
           "fluid": [{"region": {"type": "box", "lower": [0.05, 0.05], "upper": [0.15, 0.15]},
                      "initial": {"type": "rest", "velocity": [1.0, 0.0]}},
                     {"region": {"type": "box", "lower": [0.17, 0.05], "upper": [0.27, 0.15]},
                      "initial": {"type": "rest", "velocity": [-1.0, 0.0]}}],
           "particles": {"spacing": 0.005}, "eos": {"max_speed": 2.0, "allow_tension": True},
           "effects": ["pressure", "viscosity.artificial", "walls"],
           # the neighbour list's own overflow: the blocks start beyond every wall's cutoff, so
           # the room near the walls would overflow too (tests/test_walls.py re-allocates that)
           "walls": {"cull": False},
           "solver": {"t_end": 0.04, "frame_interval": 0.005, "chunk_frames": 1}}
    scene = sphjax.build_scene(sphjax.parse_config(raw))
    tight = sphjax.run(scene, capacity_factor=1.0)
    roomy = sphjax.run(scene, capacity_factor=3.0)
    assert tight.stats["reallocations"] >= 1 and roomy.stats["reallocations"] == 0
    assert all(t > 0 for t in tight.stats["reallocated_at"])          # mid-run, not at the start
    assert np.abs(tight.frames["position"] - roomy.frames["position"]).max() <= 1e-10
    lower, upper = np.asarray(scene.lower), np.asarray(scene.upper)
    for res in (tight, roomy):
        f = res.frames
        assert res.error is None and np.all(f["status"] == 0)
        assert len(f["time"]) == scene.n_frames + 1
        assert f["position"].shape[1] == scene.n_particles
        for k in ("position", "velocity", "density"):
            assert np.all(np.isfinite(f[k])), k
        assert np.all((f["position"] >= lower) & (f["position"] <= upper))
        kinetic, _ = st.energy(scene, f)
        assert kinetic.max() <= kinetic[0] * (1 + 1e-9)
