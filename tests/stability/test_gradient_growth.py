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

Criteria (the bound is the same for every parameter):
  * every gradient entry is finite at every n, and the gradients are non-zero at 2,000 steps;
  * growth: between successive doublings of n the gradient norm grows by at most
    2^3 = 8, i.e. no faster than n^3 (a free-falling centroid gives n^2; chaotic
    amplification would be exponential).  Gravity: checked over 250 -> 500 -> 1000 -> 2000.
    Obstacle (centre, half size): its gradient is exactly zero until the bore reaches it
    (~1,000 steps), so checked over 1000 -> 2000.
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


def _leaves(m):
    return {k: np.asarray(v) for k, v in m.items() if k.startswith("norm")}


def _growth(m, leaf, ns):
    steps = np.asarray(m["steps"])
    at = [int(np.nonzero(steps == n)[0][0]) for n in ns]
    g = _leaves(m)[leaf]
    return g[at[1:]] / g[at[:-1]]


def test_gradient_through_2000_steps_is_finite_and_gravity_gradient_bounded(growth):
    m = growth
    steps = np.asarray(m["steps"])
    leaves = _leaves(m)
    print(f"\ngradients ({float(m['seconds']):.1f} s with compile), steps {steps.tolist()}:")
    for k, v in leaves.items():
        print(f"  {k}: " + ", ".join(f"{x:.4g}" for x in v))
    assert steps[-1] == 2000
    for k, v in leaves.items():
        assert np.all(np.isfinite(v)), k
        assert v[-1] > 0, k
    ratios = _growth(m, "norm_gravity", (250, 500, 1000, 2000))
    print("  gravity-gradient growth per doubling:", ", ".join(f"{r:.3g}" for r in ratios))
    assert np.all(ratios <= 8.0), f"growth per doubling {ratios} exceeds 8 (n^3)"


@pytest.mark.xfail(strict=True, reason=(
    "measured at a/dx = 10 (two runs): |d cx / d centre| = 0.042, 0.20, 1.1-1.6, 3.2-4.1, "
    "9.6-12.4 at 1000, 1250, 1500, 1750, 2000 steps: x230-300 from 1000 to 2000 steps, "
    "exponential at ~50 1/s (~5 per sqrt(H/g)); central finite differences of 1e-4..1e-3 m "
    "agree to 10 % up to 1250 steps and then stay O(1) (0.6-1.5): the tangent dynamics of "
    "the splashing flow are chaotic."))
def test_obstacle_gradient_grows_no_faster_than_n_cubed(growth):
    for leaf in ("norm_solids_obstacle_center", "norm_solids_obstacle_half_size"):
        ratio = _growth(growth, leaf, (1000, 2000))
        assert np.all(ratio <= 8.0), f"{leaf}: x{ratio[0]:.3g} from 1000 to 2000 steps (bound 8)"
