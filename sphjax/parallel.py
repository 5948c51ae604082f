"""Independent runs spread over devices: a one-axis ``members`` mesh of the local (or, under
``jax.distributed``, every process's) devices, and :func:`map_members`, which maps a pure
function over a leading axis with each device running its share (``jax.shard_map``).

The design study's finite-difference points and ensemble members are independent
rollouts: laid out on the ``members`` axis they run side by side, one share per device, with
no communication until their results are gathered.  On one CPU, split it into N devices
with ``XLA_FLAGS=--xla_force_host_platform_device_count=N`` (set before JAX starts); join
several processes (hosts) with :func:`initialize_distributed`.
"""
from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec

AXIS = "members"


#: the variables a plain multi-process launch sets on every process (a cluster's own, e.g.
#: SLURM's or Open MPI's, are detected by ``jax.distributed`` when these are unset)
LAUNCH_VARIABLES = ("JAX_COORDINATOR_ADDRESS", "JAX_NUM_PROCESSES", "JAX_PROCESS_ID")


def initialize_distributed() -> tuple[int, int]:
    """Join this process to a multi-process run (``jax.distributed.initialize``), before JAX
    has touched a device.  With ``JAX_COORDINATOR_ADDRESS`` (host:port of process 0),
    ``JAX_NUM_PROCESSES`` and ``JAX_PROCESS_ID`` set, those are used; otherwise JAX detects
    the cluster (SLURM, Open MPI, ...).  On CPU the processes' collectives go through gloo.

    Returns:
      (process index, number of processes).

    Raises:
      ValueError: a launch variable is set but not usable, or none is set and no cluster is
        detected; the message names the variable.
    """
    import os
    given = {k: os.environ.get(k) for k in LAUNCH_VARIABLES}
    kwargs = {}
    if any(given.values()):
        missing = [k for k, v in given.items() if not v]
        if missing:
            raise ValueError(f"--distributed: {', '.join(missing)} not set (a plain launch sets all of "
                             f"{', '.join(LAUNCH_VARIABLES)} on every process)")
        for key in ("JAX_NUM_PROCESSES", "JAX_PROCESS_ID"):
            try:
                int(given[key])
            except ValueError:
                raise ValueError(f"--distributed: {key}={given[key]!r} is not a whole number") from None
        n, k = int(given["JAX_NUM_PROCESSES"]), int(given["JAX_PROCESS_ID"])
        if n < 1 or not 0 <= k < n:
            raise ValueError(f"--distributed: JAX_PROCESS_ID={k} must lie in 0..JAX_NUM_PROCESSES-1 = {n - 1}")
        if ":" not in given["JAX_COORDINATOR_ADDRESS"]:
            raise ValueError(f"--distributed: JAX_COORDINATOR_ADDRESS={given['JAX_COORDINATOR_ADDRESS']!r} "
                             "is not host:port")
        kwargs = {"coordinator_address": given["JAX_COORDINATOR_ADDRESS"], "num_processes": n, "process_id": k}
    # the CPU devices' collectives across processes (a GPU's go through NCCL whatever this says)
    jax.config.update("jax_cpu_collectives_implementation", "gloo")
    try:
        jax.distributed.initialize(**kwargs)
    except (ValueError, RuntimeError) as e:
        if not kwargs:
            raise ValueError(f"--distributed: no cluster detected and {', '.join(LAUNCH_VARIABLES)} not set "
                             f"({e})") from None
        raise
    return jax.process_index(), jax.process_count()


def members_mesh(devices: int | None = None) -> Mesh:
    """A one-axis mesh named ``members`` over the first ``devices`` of ``jax.devices()``
    (every device of every process by default).

    Raises:
      ValueError: ``devices`` is not between 1 and the number of devices there are.
    """
    every = jax.devices()
    n = len(every) if devices is None else int(devices)
    if not 1 <= n <= len(every):
        raise ValueError(f"parallel.devices = {devices}: this process sees {len(every)} device(s) "
                         f"({every[0].platform}); give 1 to {len(every)}, or split a CPU with "
                         "XLA_FLAGS=--xla_force_host_platform_device_count=N")
    return Mesh(np.array(every[:n]), (AXIS,))


def replicated(mesh: Mesh) -> NamedSharding:
    """Every device of ``mesh`` holds the whole array."""
    return NamedSharding(mesh, PartitionSpec())


def map_members(fn, mesh: Mesh | None, batch: int | None = None):
    """``xs -> fn`` mapped over the leading axis of ``xs`` (a pytree, every leaf with the same
    leading length M), spread over the ``members`` axis of ``mesh``.

    Each device evaluates its ceil(M / n) entries (the last entry repeated to fill the share
    of the last devices, and dropped again: M = 3 on 2 devices costs 2 rollouts' time, M = 1
    runs on one device), vmapped, or with ``batch`` at a time through
    ``jax.lax.map`` (1: one after another, one rollout's memory).  The results are
    gathered onto every device (replicated), so what follows (a mean over members, a
    difference of points) is computed in one place in the order an unsharded evaluation
    uses, and its float32 rounding is the same: the result is bitwise the unsharded one
    wherever XLA compiles one member's program the same at both batch sizes (tested on
    CPU, tests/test_parallel.py).

    Args:
      fn: a pure function of one entry (a pytree of arrays without the leading axis).
      mesh: a :func:`members_mesh`, or None: plain ``jax.vmap`` / ``jax.lax.map`` on one device.
      batch: entries per vectorised call on each device; None: all of a device's share at once.

    Returns:
      A function of ``xs`` (traceable: call it inside ``jax.jit``) whose outputs have the
      leading axis M.
    """
    def local(xs):
        m = jax.tree.leaves(xs)[0].shape[0]
        if batch is None or batch >= m:
            return jax.vmap(fn)(xs)
        return jax.lax.map(fn, xs, batch_size=None if batch == 1 else batch)

    if mesh is None or mesh.size == 1:
        return local

    def spread(xs):
        m = jax.tree.leaves(xs)[0].shape[0]
        n = mesh.size
        if m == 1:          # nothing to spread: the other devices would only repeat it
            return local(xs)
        per = math.ceil(m / n)
        pad = per * n - m
        if pad:
            xs = jax.tree.map(lambda a: jnp.concatenate([a, jnp.repeat(a[-1:], pad, axis=0)]), xs)
        spec = PartitionSpec(AXIS)
        xs = jax.lax.with_sharding_constraint(xs, NamedSharding(mesh, spec))
        out = jax.shard_map(local, mesh=mesh, in_specs=spec, out_specs=spec, check_vma=False)(xs)
        out = jax.lax.with_sharding_constraint(out, replicated(mesh))
        return jax.tree.map(lambda a: a[:m], out) if pad else out
    return spread
