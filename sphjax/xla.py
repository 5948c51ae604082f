"""XLA settings for compiling rollouts: the CPU compiler options, ``sphjax.jit``, the
persistent compilation cache, the float64 switch, and a fusion barrier."""
from __future__ import annotations

import os
import warnings
from pathlib import Path

import jax
import jax.numpy as jnp

COMPILATION_CACHE_BYTES = 4 << 30      # at most this much on disk; least recently used entries go first


def compiler_options() -> dict:
    """XLA options for compiling steps and rollouts on the default backend.

    On CPU, XLA's YNNPACK library fusions take over every reduction, including the many
    reductions over the D components of per-pair vectors (``v_ij . x_ij``, ``|x_ij|^2``),
    and run them ~5x slower than XLA's own fused loops; turning them off makes the 2D dam
    break step ~1.6x faster.  Other backends get no options.
    """
    if jax.default_backend() == "cpu":
        return {"xla_cpu_experimental_ynn_fusion_type": ""}
    return {}


def jit(fn, **kwargs):
    """``jax.jit(fn, **kwargs)`` with :func:`compiler_options`: use it (as ``sphjax.jit``) for
    anything that runs a rollout, e.g. ``sphjax.jit(jax.value_and_grad(design.loss_fn(scene)))``.
    A plain ``jax.jit`` of the same function runs the same maths about 2x slower on CPU."""
    return jax.jit(fn, compiler_options=compiler_options(), **kwargs)


def enable_dtype(dtype: str):
    """float64 scenes need JAX's x64 mode (a process-wide switch; it is never switched off here)."""
    if dtype == "float64" and not jax.config.jax_enable_x64:
        jax.config.update("jax_enable_x64", True)


#: programs that compile faster than this (s) are not kept on disk: 0 keeps every one, so that a
#: rerun compiles nothing (JAX's default of 1 s left out the set-up's programs, 0.1-0.5 s each,
#: and a threshold in between caches a program or not as the machine's speed varies)
MIN_CACHED_COMPILE_S = 0.0


def enable_compilation_cache(path: str | Path | None = None, max_bytes: int = COMPILATION_CACHE_BYTES,
                             min_compile_s: float = MIN_CACHED_COMPILE_S) -> Path | None:
    """Keep XLA's compiled programs on disk, so that a program compiled once (a scene's
    rollout chunk, a design study's loss and gradient) is read back instead of compiled
    again by later runs: a rerun, ``--resume`` of a study, the demo's second scene with
    the same shapes.  XLA:CPU takes 5-40 s to compile a rollout or its gradient.

    ``path``: the folder (default ``$XDG_CACHE_HOME/sphjax/xla``, i.e.
    ``~/.cache/sphjax/xla``); ``max_bytes``: its size limit; ``min_compile_s``: programs that
    compile faster are not kept (default 0: every one).  The entries are keyed by the
    optimised program, the compile options and the jax/jaxlib versions, so a changed
    scene or a new jax compiles afresh.  Call it before the first compile.  The ``sphjax``
    commands run, compare and optimize call it (bench does not: it reports compile
    times).  Returns the folder, or None when it is off: with the environment variable
    ``SPHJAX_COMPILATION_CACHE=0``, or when the folder cannot be created (a warning).  A
    cache folder already chosen through JAX (``JAX_COMPILATION_CACHE_DIR``) is kept.
    """
    if os.environ.get("SPHJAX_COMPILATION_CACHE", "1") == "0":
        return None
    if jax.config.jax_compilation_cache_dir:
        return Path(jax.config.jax_compilation_cache_dir)
    if path is None:
        path = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "sphjax" / "xla"
    path = Path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        warnings.warn(f"compilation cache off: cannot create {path} ({err})", stacklevel=2)
        return None
    jax.config.update("jax_compilation_cache_dir", str(path))
    jax.config.update("jax_compilation_cache_max_size", int(max_bytes))
    # keep the set-up's programs too (the neighbour build, the rates at t = 0, the frame record),
    # unless the environment sets JAX's own threshold
    if "JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS" not in os.environ:
        jax.config.update("jax_persistent_cache_min_compile_time_secs", float(min_compile_s))
    return path


def materialise(tree):
    """The arrays of ``tree``, computed once into memory (an identity scatter along each
    array's first axis, usually the particles).

    XLA:CPU fuses cheap per-particle arithmetic into every consumer, so per-particle
    values used inside (N, C) loops are recomputed C times; an identity scatter is a
    fusion boundary (``optimization_barrier`` is not one on CPU).
    """
    def one(a):
        return jnp.zeros_like(a).at[jnp.arange(a.shape[0])].set(a, unique_indices=True, indices_are_sorted=True)
    return jax.tree_util.tree_map(one, tree)
