"""Differentiable rollouts (issue 5): gradients through 2,000 steps stay finite and grow
no faster than a stated bound.

Scene: a dam break (column a x 2a, tank 5a x 3.5a, float32) onto a box obstacle
0.5a x 0.5a on the floor at x = 2.5a; the loss is the x-centroid of the fluid after
n = 250, 500, ..., 2000 steps (frames of 250 steps), differentiated in reverse mode
(``jax.jacrev`` of the per-frame centroids, i.e. one ``jax.grad`` per frame, through the
checkpointed ``rollout_fn``) with respect to all params: gravity and the obstacle's centre
and half size.  The bore reaches the obstacle after ~1,000 steps and overtops it.

CI size: a/dx = 10 (200 particles) and 2,000 steps.  Full size: a/dx = 20 and
2,000 steps (experiments/stability/run.py gradients).

Criteria:
  * every gradient entry is finite at every n, and the gradients are non-zero at 2,000 steps;
  * growth: between successive doublings of n (250 -> 500 -> 1000 -> 2000) the norm of the
    gravity gradient grows by at most 2^3 = 8, i.e. no faster than n^3 (a free-falling
    centroid gives n^2; chaotic amplification would be exponential).
"""
from __future__ import annotations

import numpy as np
import pytest

from sphjax import stability as st
from stability_util import shared

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def growth(tmp_path_factory, worker_id):
    def compute():
        steps, norms, cx, seconds = st.gradient_growth(st.obstacle_dam_break(a_dx=10.0), 250, 8)
        out = {"steps": steps, "centroid": cx, "seconds": seconds}
        for name, v in norms.items():
            out["norm" + name.replace("'", "").replace("[", "_").replace("]", "")] = v
        return out
    return shared("gradient_growth", compute, tmp_path_factory, worker_id)


def test_gradient_through_2000_steps_is_finite_and_bounded(growth):
    m = growth
    steps = np.asarray(m["steps"])
    leaves = {k: np.asarray(v) for k, v in m.items() if k.startswith("norm")}
    print(f"\ngradients ({float(m['seconds']):.1f} s with compile), steps {steps.tolist()}:")
    for k, v in leaves.items():
        print(f"  {k}: " + ", ".join(f"{x:.4g}" for x in v))
    assert steps[-1] == 2000
    for k, v in leaves.items():
        assert np.all(np.isfinite(v)), k
    assert sum(v[-1] for v in leaves.values()) > 0
    g = leaves["norm_gravity"]
    at = [int(np.nonzero(steps == n)[0][0]) for n in (250, 500, 1000, 2000)]
    ratios = g[at[1:]] / g[at[:-1]]
    print("  gravity-gradient growth per doubling:", ", ".join(f"{r:.3g}" for r in ratios))
    assert np.all(ratios <= 8.0), f"growth per doubling {ratios} exceeds 8 (n^3)"
