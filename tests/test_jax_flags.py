"""conftest.restore_jax_flags: a test that switches a process-wide JAX flag (x64, NaN checks,
the matmul precision) leaves the next test the flags it found.  The tests of this module run
in file order and depend on it (the second checks what the first switched)."""
from __future__ import annotations

import jax
import jax.numpy as jnp
import pytest

import sphjax
from conftest import JAX_FLAGS, restore_jax_flags

# one xdist worker runs the module, in file order (make test: --dist loadgroup)
pytestmark = pytest.mark.xdist_group("jax_flags")

FLIPPED = {"jax_enable_x64": True, "jax_debug_nans": True, "jax_default_matmul_precision": "highest",
           "jax_numpy_rank_promotion": "raise"}
_seen: dict = {}


def test_a_test_switches_flags(restore_jax_flags):
    _seen.update(restore_jax_flags)
    assert set(FLIPPED) <= set(JAX_FLAGS)
    for name, value in FLIPPED.items():
        jax.config.update(name, value)
    sphjax.xla.enable_dtype("float64")           # what building a float64 scene does
    assert jnp.zeros(1).dtype == jnp.float64


def test_the_next_test_finds_them_as_they_were():
    assert _seen, "runs after test_a_test_switches_flags"
    for name in JAX_FLAGS:
        assert getattr(jax.config, name) == _seen[name], name
    assert jnp.zeros(1).dtype == (jnp.float64 if _seen["jax_enable_x64"] else jnp.float32)


def test_the_fixture_restores_what_its_test_switched():
    fixture = restore_jax_flags.__wrapped__()             # the generator the autouse fixture runs
    before = next(fixture)
    jax.config.update("jax_enable_x64", not before["jax_enable_x64"])
    jax.config.update("jax_disable_jit", True)
    with pytest.raises(StopIteration):
        next(fixture)
    assert {name: getattr(jax.config, name) for name in JAX_FLAGS} == before
