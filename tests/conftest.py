"""Shared tiny scenes for fast tests."""
from __future__ import annotations

import copy
import fcntl
import os

import jax
import numpy as np

import pytest

import sphjax

A = 0.05715  # Martin & Moyce column width, m

# XLA compilation cache of the test runs, under .pytest_cache (shared by the xdist workers
# and kept between runs; at most this many bytes, least recently used entries evicted)
COMPILATION_CACHE_BYTES = 2 << 30


def pytest_configure(config):
    """One persistent XLA compilation cache for the session's workers.

    Most of the suite's time is XLA:CPU compiling rollouts and their gradients (measured:
    backend compilation was 519 s of the 722 s that tests/test_design.py took on 2
    workers), and several tests compile the same program: a study's loss in each test
    that runs the same study, a gradient again for its value, both workers the same
    scene.  With the cache the second compile is a file read (the key is the optimised
    program, the compile options and the jax/jaxlib versions, so a changed program is
    compiled afresh).  A clean clone, as CI runs it, starts with an empty cache.  Set
    SPHJAX_TEST_COMPILATION_CACHE=0 to compile everything (the CLI's own cache in
    ~/.cache is then off too), or JAX_COMPILATION_CACHE_DIR to choose the folder.
    """
    if os.environ.get("SPHJAX_TEST_COMPILATION_CACHE", "1") == "0" or getattr(config, "cache", None) is None:
        os.environ["SPHJAX_COMPILATION_CACHE"] = "0"
        return
    # JAX's own threshold (1 s): the tests' many eager ops and small programs are not worth a
    # cache entry each
    folder = sphjax.enable_compilation_cache(config.cache.mkdir("xla_compilation_cache"), COMPILATION_CACHE_BYTES,
                                             min_compile_s=1.0)
    if folder is not None:      # the CLI runs that tests start as subprocesses use it too, not ~/.cache
        os.environ["JAX_COMPILATION_CACHE_DIR"] = str(folder)


#: the process-wide JAX flags that tests or sphjax switch (sphjax.xla.enable_dtype turns x64 on
#: for a float64 scene and never off; tests/test_design.py and tests/test_friction.py turn it on)
JAX_FLAGS = ("jax_enable_x64", "jax_default_matmul_precision", "jax_debug_nans", "jax_debug_infs",
             "jax_disable_jit", "jax_numpy_rank_promotion", "jax_numpy_dtype_promotion",
             "jax_compilation_cache_dir", "jax_compilation_cache_max_size")


@pytest.fixture(autouse=True)
def restore_jax_flags():
    """Every test starts from the flags the previous one started from, whatever it switched
    (e.g. x64 on for a float64 scene), so that results do not depend on the test order."""
    saved = {name: getattr(jax.config, name) for name in JAX_FLAGS}
    yield saved
    for name, value in saved.items():
        if getattr(jax.config, name) != value:
            jax.config.update(name, value)


def dam_break_dict(spacing=0.004, effects=None, dim=2, t_end=0.02, frame=0.01, **over):
    """Raw config dict of a small dam break (column a x 2a, tank 4a x 3.5a)."""
    lower = [0.0] * dim
    upper = [4 * A, 3.5 * A] if dim == 2 else [4 * A, 3.5 * A, 0.5 * A]
    col = [A, 2 * A] if dim == 2 else [A, 2 * A, 0.5 * A]
    if dim == 3:
        upper = [4 * A, 0.5 * A, 3.5 * A]
        col = [A, 0.5 * A, 2 * A]
    g = [0.0, -9.81] if dim == 2 else [0.0, 0.0, -9.81]
    raw = {
        "name": "tiny_dam_break",
        "dim": dim,
        "domain": {"lower": lower, "upper": upper},
        "fluid": [{"region": {"type": "box", "lower": [0.0] * dim, "upper": col},
                   "lattice": "square", "initial": {"type": "hydrostatic"}}],
        "particles": {"spacing": spacing, "hdx": 1.3},
        "kernels": {"default": "wendland_c2"},
        "effects": effects or ["gravity", "pressure", "viscosity.artificial", "density_diffusion.molteni", "walls"],
        "gravity": g,
        "solver": {"t_end": t_end, "frame_interval": frame},
    }
    for k, v in over.items():
        raw[k] = v
    return copy.deepcopy(raw)


@pytest.fixture
def tiny_dam_break():
    return sphjax.build_scene(sphjax.parse_config(dam_break_dict()))


def shared(name, compute, tmp_path_factory, worker_id) -> dict:
    """``compute()`` (a dict of numbers and numpy arrays) once per test session.

    Without xdist it is computed in place; under xdist the first worker to ask computes
    it under a lock and saves it, and the others load the saved copy.
    """
    if worker_id == "master":
        return compute()
    root = tmp_path_factory.getbasetemp().parent
    with open(root / f"shared_{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        cached = root / f"shared_{name}.npz"
        if not cached.exists():
            np.savez(cached, **compute())
        return dict(np.load(cached))
