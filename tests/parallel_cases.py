"""Run in a process split into 4 CPU devices (tests/test_parallel.py starts it with
XLA_FLAGS=--xla_force_host_platform_device_count=4): the sharded evaluations of
sphjax.parallel against the same evaluations on one device.  Prints one JSON line."""
import json
import sys

import jax
import jax.numpy as jnp
import numpy as np

import sphjax
from sphjax import design
from sphjax.parallel import map_members, members_mesh

sys.path.insert(0, __file__.rsplit("/", 1)[0])
from test_design import wave_dict  # noqa: E402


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

    # central differences (3 points) of the design loss of 4 jittered members with the
    # members spread (one per device, the points vmapped around them, as a study does when
    # that pads fewer rollouts; the points spread are the two-process test's)
    scene = sphjax.build_scene(sphjax.parse_config(wave_dict(t_end=0.03, dtype="float32", spacing=0.02)))
    p0 = scene.initial_params()
    v0 = {"crest_height": p0.solids["breakwater"]["crest_height"]}
    args = ({"crest_height": 0.005}, {"crest_height": 0.02}, {"crest_height": 0.09})

    def fd(loss_mesh, points_mesh, **kw):
        loss = design.loss_fn(scene, structure="breakwater", with_status=True, mesh=loss_mesh, **kw)
        g = design.central_difference_fn(lambda v: loss(p0.with_solid("breakwater", v)), *args,
                                         valid=lambda aux: aux == 0, mesh=points_mesh)
        value, _, grad, statuses = sphjax.jit(g)(v0)
        return float(value), float(grad["crest_height"]), np.asarray(statuses).tolist()
    ensemble = dict(members=4, sigma=0.05, seed=3)
    out["members"] = [fd(None, None, **ensemble), fd(mesh, None, **ensemble)]
    print(json.dumps(out))


if __name__ == "__main__":
    main()
