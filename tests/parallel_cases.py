"""Run in a process split into 4 CPU devices (tests/test_parallel.py starts it with
XLA_FLAGS=--xla_force_host_platform_device_count=4): sphjax.parallel.map_members against
the same evaluation on one device.  Prints one JSON line."""
import json

import jax
import jax.numpy as jnp
import numpy as np

from sphjax.parallel import map_members, members_mesh


def main():
    out = {"devices": len(jax.devices())}
    mesh = members_mesh()

    # a pure per-entry function with reductions, 6 entries on 4 devices (padded to 8)
    def f(x):
        return jnp.sum(jnp.sin(x) * x[::-1]), jnp.cumsum(x)[-1]
    xs = jnp.asarray(np.random.default_rng(0).normal(size=(6, 257)), jnp.float32)
    a = jax.jit(map_members(f, None))(xs)
    b = jax.jit(map_members(f, mesh))(xs)
    out["pure_bitwise"] = all(bool(jnp.all(u == v)) for u, v in zip(a, b))
    out["pure_shape"] = list(b[0].shape)
    # reverse mode through the spread (a pathwise study's members): the gradient of the mean
    g = [jax.jit(jax.grad(lambda x, m=m: jnp.mean(map_members(f, m)(x)[0])))(xs) for m in (None, mesh)]
    out["pure_grad_bitwise"] = bool(jnp.all(g[0] == g[1]))

    print(json.dumps(out))


if __name__ == "__main__":
    main()
