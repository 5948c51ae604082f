"""Reverse-mode memory of the rollout grows with frames, not with steps (jax.checkpoint)."""
import dataclasses
import functools

import jax
import jax.numpy as jnp
import pytest

import sphjax
from sphjax.simulate import build

from conftest import dam_break_dict

#: one worker runs both tests, so that the programs they share are compiled once
pytestmark = pytest.mark.xdist_group(__name__)


# the pressure and the walls alone: the memory per frame and per step, in carries, is that
# of the full dam break (0.95 and 0.48 carries with or without viscosity and density
# diffusion, measured 2026-12-24), and each reverse-mode compile takes 13 s instead of 19 s
EFFECTS = ["gravity", "pressure", "walls"]


@functools.lru_cache(maxsize=None)
def _compiled(frames, steps, checkpoint):
    """The compiled reverse-mode gradient of a rollout of ``frames`` x ``steps``, its params
    and the carry's size in bytes (each program compiled once for the module's tests)."""
    raw = dam_break_dict(effects=EFFECTS)
    raw["solver"]["checkpoint"] = checkpoint
    raw["walls"] = {"body_axis": True}       # the layout of the design studies' gradients (compiles faster)
    scene = sphjax.build_scene(sphjax.parse_config(raw))
    scene = dataclasses.replace(scene, steps_per_frame=steps)
    sim = build(scene)
    params, state, nbrs = sim.init()

    def loss(p):
        final, _, _, _ = sim.rollout_fn(p, state, nbrs, {}, frames)
        return jnp.sum(final.position[:, 0])

    compiled = jax.jit(jax.grad(loss)).lower(params).compile()
    carry = sum(a.nbytes for a in jax.tree_util.tree_leaves((state, nbrs)))
    return compiled, params, carry


def _grad_memory(frames, steps, checkpoint, value=False):
    compiled, params, carry = _compiled(frames, steps, checkpoint)
    if value:
        return compiled(params)
    return compiled.memory_analysis().temp_size_in_bytes, carry


def test_reverse_mode_memory_grows_with_frames_not_steps():
    m_2x8, carry = _grad_memory(2, 8, True)
    m_8x8, _ = _grad_memory(8, 8, True)
    m_2x32, _ = _grad_memory(2, 32, True)
    u_8x8, _ = _grad_memory(8, 8, False)
    per_frame = (m_8x8 - m_2x8) / 6
    per_step = (m_2x32 - m_2x8) / 48
    # without checkpointing every step keeps all its intermediates (pair arrays etc.): over
    # five carries a step, on average over the 64 steps (one compile less than a difference
    # of two unchecked rollouts, which the suite's time did not afford)
    assert u_8x8 / 64 > 5 * carry
    # with it, a frame costs about one stored carry, and a step within a frame too
    assert per_frame <= 3 * carry
    assert per_step <= 1.5 * carry
    assert m_8x8 < 0.2 * u_8x8


def test_step_only_checkpointing_stores_a_carry_per_step_and_gives_the_same_gradient():
    """solver.checkpoint = steps (no frame replay, one forward less): memory grows by about
    one carry per step of the whole rollout, and the gradient is the nested policy's."""
    s_2x8, carry = _grad_memory(2, 8, "steps")
    s_8x8, _ = _grad_memory(8, 8, "steps")
    per_step = (s_8x8 - s_2x8) / 48
    assert 0.5 * carry <= per_step <= 1.5 * carry
    g_nested = jax.tree_util.tree_leaves(_grad_memory(2, 8, True, value=True))
    g_steps = jax.tree_util.tree_leaves(_grad_memory(2, 8, "steps", value=True))
    for a, b in zip(g_nested, g_steps):
        assert jnp.allclose(a, b, rtol=1e-5, atol=1e-7 * float(jnp.max(jnp.abs(a)) + 1e-30))
