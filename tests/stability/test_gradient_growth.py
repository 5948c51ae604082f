"""Differentiable rollouts (issue 5): gradients through 2,000 steps stay finite and grow
no faster than a stated bound.

Scene: a dam break (column a x 2a, tank 5a x 3.5a, float32) onto a box obstacle
0.5a x 0.5a on the floor at x = 2.5a; the loss is the x-centroid of the fluid after
n = 250, 500, ..., 2000 steps (frames of 250 steps), differentiated in reverse mode
(``jax.jacrev`` of the per-frame centroids, i.e. one ``jax.grad`` per frame, through the
checkpointed ``rollout_fn``) with respect to all params: gravity and the obstacle's centre
and half size.  The bore comes within the kernel support of the obstacle after ~820 steps
and overtops it.

CI size: a/dx = 10 (200 particles) and 2,000 steps.  Full size: a/dx = 20 and
2,000 steps, the obstacle 2,000 steps after contact (experiments/stability/run.py gradients).

Criteria (the bound is the same for every parameter: growth no faster than the cube of the
time over which the parameter has acted):
  * every gradient entry is finite at every n, and the gradients are non-zero at 2,000 steps;
  * growth: between successive doublings of that time the gradient norm grows by at most
    2^3 = 8 (a free-falling centroid gives n^2; chaotic amplification would be exponential).
    Gravity acts from step 0: checked over n = 250 -> 500 -> 1000 -> 2000.  The obstacle
    (centre, half size) acts from the step n_c at which the bore first comes within the
    kernel support of it (:func:`experiments.stability.cases.contact_step`; ~820 steps here); every
    derivative with respect to it is exactly zero before, so its rollout is differentiated
    from n_c on, to step 2,000 in 8 equal frames of E/8 (E = 2000 - n_c), and it is checked
    over the elapsed time E/4 -> E/2 -> E.  Measured against n instead (1000 -> 2000, as this
    test did until 2026-12-18, a strict xfail), the ratio is that of a gradient 2,000 - n_c
    steps old to one 1,000 - n_c ~ 180 steps old, which measures the onset, not the growth.
    The scheme: artificial viscosity alpha = 0.1 (:func:`experiments.stability.cases.obstacle_dam_break`).
    With the 0.02 of the other cases the full size (a/dx = 20, 2,000 steps after contact)
    fails the criterion, x13.4 and x22.1 per doubling: the splashing flow's tangent dynamics
    are chaotic there; particle shifting makes it worse (x16.4, x97.2), the quadratic term
    beta = 8 helps the obstacle (x2.67, x8.75) but not gravity (x13.2), alpha = 0.05 gives
    x8.48 and x0.87.  With alpha = 0.1 it passes at a/dx = 10, 16, 20 and 24 (2026-12-19,
    README, Hard cases).  So the criterion discriminates: it fails the scheme with less
    dissipation (and, at CI size, alpha = 0.02 with ``eos.allow_tension``: x10.0, x9.1).
"""
from __future__ import annotations

import numpy as np
import pytest

from experiments.stability import cases as st
from stability_util import shared

pytestmark = pytest.mark.slow


def _norm_keys(norms):
    """{leaf path: norms} -> {"norm_<path>": norms}, keys that np.savez accepts."""
    return {"norm" + k.replace("'", "").replace(".", "_").replace("[", "_").replace("]", ""): v
            for k, v in norms.items()}


@pytest.fixture(scope="module")
def growth(tmp_path_factory, worker_id):
    def compute():
        steps, norms, cx, seconds = st.gradient_growth(st.obstacle_dam_break(a_dx=10.0), 250, 8)
        return {"steps": steps, "centroid": cx, "seconds": seconds, **_norm_keys(norms)}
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


@pytest.fixture(scope="module")
def obstacle_growth(tmp_path_factory, worker_id):
    def compute():
        n_c, elapsed, norms, seconds = st.contact_gradient_growth(st.obstacle_dam_break(a_dx=10.0), "obstacle", 2000, 8)
        return {"contact": n_c, "elapsed": elapsed, "seconds": seconds, **_norm_keys(norms)}
    return shared("obstacle_gradient_growth", compute, tmp_path_factory, worker_id)


def test_obstacle_gradient_grows_no_faster_than_the_cube_of_the_time_since_contact(obstacle_growth):
    m = obstacle_growth
    n_c, elapsed = int(m["contact"]), np.asarray(m["elapsed"])
    print(f"\nobstacle gradients ({float(m['seconds']):.1f} s with compile), contact at step {n_c}, "
          f"elapsed {elapsed.tolist()}:")
    assert 500 <= n_c <= 1200, n_c          # the bore reaches the obstacle at x = 2.5a after ~820 steps
    assert n_c + elapsed[-1] > 1990
    for leaf in ("norm_solids_obstacle_center", "norm_solids_obstacle_half_size"):
        g = np.asarray(m[leaf])
        print(f"  {leaf}: " + ", ".join(f"{x:.4g}" for x in g))
        assert np.all(np.isfinite(g)) and g[-1] > 0, leaf
        ratios = g[[3, 7]] / g[[1, 3]]          # E/4 -> E/2 -> E
        print(f"  growth per doubling of the time since contact: {ratios[0]:.3g}, {ratios[1]:.3g}")
        assert np.all(ratios <= 8.0), f"{leaf}: growth per doubling {ratios} exceeds 8"


def test_contact_step_names_an_unknown_body():
    with pytest.raises(ValueError, match="'pier'.*obstacle"):
        st.contact_step(st.obstacle_dam_break(a_dx=10.0), "pier", 100)
