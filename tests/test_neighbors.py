"""The LP grid: neighbour rows + spill list against brute force (2D/3D, walled/periodic,
half/full), loud overflow, storage order, and gradients through rebuilds."""
import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import sphjax
from sphjax.neighbors import NeighbourSystem
from sphjax.simulate import build
from sphjax.state import Status

from conftest import dam_break_dict


def _brute_pairs(x, ns):
    """Unordered pairs (a, b), a < b, closer than cutoff + skin (minimum image)."""
    d = x[:, None, :] - x[None, :, :]
    box, per = np.asarray(ns.box), np.asarray(ns.periodic)
    d = np.where(per, d - box * np.round(d / box), d)
    r2 = (d**2).sum(-1)
    a, b = np.triu_indices(len(x), 1)
    close = r2[a, b] < ns.radius**2
    return set(zip(a[close].tolist(), b[close].tolist()))


def _stored_pairs(nb):
    j, m = np.asarray(nb.j), np.asarray(nb.mask)
    rows = [(a, int(j[a, k])) for a, k in zip(*np.nonzero(m))]
    si, sj, sm = (np.asarray(a) for a in (nb.spill_i, nb.spill_j, nb.spill_mask))
    return rows + [(int(a), int(b)) for a, b in zip(si[sm], sj[sm])]


@pytest.mark.parametrize("dim, periodic, fmt", [(2, "none", "half"), (2, "all", "half"), (2, "first", "full"),
                                               (3, "none", "half"), (3, "first", "half"), (3, "all", "full")])
def test_rows_and_spill_hold_exactly_the_close_pairs(dim, periodic, fmt):
    rng = np.random.default_rng(dim)
    box = (1.0, 0.8, 0.6)[:dim]
    per = {"none": (False,) * dim, "all": (True,) * dim, "first": (True,) + (False,) * (dim - 1)}[periodic]
    x = (rng.uniform(0, 1, (300 if dim == 2 else 500, dim)) * np.asarray(box)).astype(np.float32)
    ns = NeighbourSystem(origin=(0.0,) * dim, box=box, periodic=per, cutoff=0.1, skin=0.02, format=fmt)
    nb = ns.allocate(jnp.asarray(x), 1.15)
    assert not bool(nb.overflow)
    assert int(nb.n_spill) > 0                 # random points: the spill list is exercised
    got, ref = _stored_pairs(nb), _brute_pairs(x, ns)
    if fmt == "half":
        unordered = [tuple(sorted(p)) for p in got]
        assert len(unordered) == len(set(unordered))     # each pair exactly once
        assert set(unordered) == ref
    else:
        assert len(got) == 2 * len(ref) and set(got) == ref | {(b, a) for a, b in ref}


def test_overflow_is_flagged_not_dropped():
    scene = sphjax.build_scene(sphjax.parse_config(dam_break_dict(spacing=0.006)))
    sim = build(scene)
    params, state, nbrs = sim.init(capacity_factor=1.0)
    assert not bool(nbrs.overflow)
    # squeeze the column: more candidates and partners than allocated
    lo = jnp.asarray(scene.lower, state.position.dtype)
    squeezed = state.replace(position=lo + 0.6 * (state.position - lo))
    _, nb2 = jax.jit(sim.neighbours.update)(squeezed, nbrs)
    assert int(nb2.rebuilds) == 1 and bool(nb2.overflow)
    assert int(nb2.n_spill) > nb2.spill_i.shape[0] or int(nb2.max_candidates) > nb2.candidate_capacity
    # ... and the step reports it in the status bits
    new, _, _ = jax.jit(sim.step_fn)(params, squeezed, nbrs)
    assert int(new.status) & Status.NEIGHBOUR_OVERFLOW


def test_rebuild_reorders_storage_only_when_asked():
    raw = dam_break_dict(spacing=0.006)
    raw["fluid"][0]["initial"]["velocity"] = [1.5, 0.0]      # moving: the list is rebuilt
    for reorder in (True, False):
        raw["neighbours"] = {"reorder": reorder}
        scene = sphjax.build_scene(sphjax.parse_config(raw))
        sim = build(scene)
        params, state, nbrs = sim.init()
        step = jax.jit(sim.step_fn)
        for _ in range(60):
            state, nbrs, _ = step(params, state, nbrs)
        assert int(nbrs.rebuilds) > 0 and int(state.status) == 0
        ids = np.asarray(state.particle_id)
        if not reorder:
            np.testing.assert_array_equal(ids, np.arange(ids.size))
        got = {tuple(sorted(p)) for p in _stored_pairs(nbrs)}
        assert got == _brute_pairs(np.asarray(nbrs.reference_position), sim.neighbours)


def test_gradient_through_rollout_with_rebuilds_is_finite():
    """Reverse mode through a rollout whose neighbour list is rebuilt on the way (the
    lighter effects and wall layout of tests/test_rollout_memory.py: the rebuilds come from
    the motion, not from the viscosity or the density diffusion)."""
    raw = dam_break_dict(spacing=0.008, t_end=0.01, frame=0.005, effects=["gravity", "pressure", "walls"])
    raw["walls"] = {"body_axis": True}
    raw["fluid"][0]["initial"]["velocity"] = [1.5, 0.0]
    scene = sphjax.build_scene(sphjax.parse_config(raw))
    sim = build(scene)
    params, state, nbrs = sim.init()

    def loss(gravity):
        p = params.replace(gravity=gravity)
        final, nb, _, _ = sim.rollout_fn(p, state, nbrs, {}, 2)
        return jnp.sum(final.position[:, 0] * final.velocity[:, 0]), nb.rebuilds

    (value, rebuilds), grad = jax.jit(jax.value_and_grad(loss, has_aux=True))(params.gravity)
    assert int(rebuilds) > 0
    assert np.all(np.isfinite(np.asarray(grad))) and float(jnp.abs(grad).max()) > 0


def test_jittered_count_sizes_rows_beyond_the_degenerate_lattice_count():
    """On the tsunami beach's square lattice (hdx = 1.3) the shell at 3 dx sits just beyond
    cutoff + skin (2.925 dx), so the partner counts are degenerate and there is no spill;
    the first disorder brings the shell in.  The config's ``count_jitter`` counts a
    jittered copy too: K grows from 12 to 13, and the rows still hold exactly the partners
    of the real positions."""
    scene = sphjax.load_scene("tsunami_beach_2d")
    x = jnp.asarray(scene.initial_position)
    jittered = build(scene).neighbours
    assert jittered.count_jitter == 0.05
    plain = dataclasses.replace(jittered, count_jitter=0.0)
    a = plain.allocate(x, volume=scene.volume)
    b = jittered.allocate(x, volume=scene.volume)
    assert (a.j.shape[1], b.j.shape[1]) == (12, 13)
    assert int(a.n_spill) == 0 and int(b.n_spill) == 0
    assert int(b.n_pairs) == int(a.n_pairs)               # the same pairs, in roomier rows
    assert b.candidate_capacity >= a.candidate_capacity
