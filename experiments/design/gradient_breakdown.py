"""Where a design gradient's time goes: the reverse-mode cost of one step against its forward
cost, with and without the walls' geometry in the backward pass.

For each scene it compiles, in one process, a rollout of ``--steps`` steps checkpointed per
step (``solver.checkpoint: steps``: the backward pass replays each step once) and

- ``forward``: the rollout;
- ``gradient``: ``jax.value_and_grad`` of ``sum |v|^2 + sum x`` at its end with respect to the
  scene parameters and the initial positions and velocities;
- ``gradient, walls geometry fixed``: the same with ``jax.lax.stop_gradient`` on every wall
  distance and normal (a diagnostic, not a correct gradient: it drops the derivative of the
  wall terms with respect to where the particles are relative to the walls);

- ``gradient, walls.body_axis``: the gradient with the wall terms written over the body axis
  (``walls.body_axis: true``, as pathwise design studies run it; the ratio is still to the
  default forward step);

then times them in interleaved rounds (medians of ``--repeats``).  The ratio gradient / forward
of a step-checkpointed rollout is 1 (the rollout) + 1 (the replay) + the backward pass, so a
ratio of 4 means a backward pass of two forward steps.  Scenes without walls (the periodic
Taylor-Green vortex) show what the fluid terms alone cost.

Run: python experiments/design/gradient_breakdown.py [--steps 100] [--repeats 7]
     [--scene configs/breakwater_flume_2d.yaml configs/taylor_green_2d.yaml]
Writes experiments/design/out/gradient_breakdown.json.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import time
from pathlib import Path

import jax
import jax.numpy as jnp

import sphjax
from sphjax.simulate import Simulation, build

ROOT = Path(__file__).resolve().parents[2]
OUT = Path(__file__).resolve().parent / "out"


@dataclasses.dataclass(frozen=True, eq=False)
class FixedWalls(Simulation):
    """The scene's simulation with the wall geometry cut out of reverse mode."""

    def walls_fn(self, params, position):
        return jax.lax.stop_gradient(super().walls_fn(params, position))


def variants(scene_path, steps):
    scene = sphjax.load_scene(scene_path)
    base = build(scene)
    sims = {"gradient": base}
    if scene.walls:
        sims["gradient, walls geometry fixed"] = FixedWalls(
            **{f.name: getattr(base, f.name) for f in dataclasses.fields(base)})
        sims["gradient, walls.body_axis"] = build(sphjax.load_scene(scene_path, ["walls.body_axis=true"]))
    _, st0, nb0 = base.init(capacity_factor=2.0)
    params = scene.initial_params()
    st0 = base.prime_fn(params, st0, nb0)
    rec0 = base.init_records()

    def loss_of(sim):
        def loss(params, xv):
            def one(params, s, nb, rec):
                s, nb, step_record = sim.step_fn(params, s, nb)
                return s, nb, sim.accumulate(rec, step_record)       # the records, as a rollout keeps them
            step = jax.checkpoint(one)

            def body(c, _):
                return step(params, *c), None
            (s, _, _), _ = jax.lax.scan(body, (st0.replace(position=xv[0], velocity=xv[1]), nb0, rec0), None,
                                        length=steps)
            return jnp.sum(s.velocity**2) + jnp.sum(s.position)
        return loss

    xv = (st0.position, st0.velocity)
    fns = {"forward": sphjax.jit(loss_of(base)).lower(params, xv).compile()}
    for name, sim in sims.items():
        fns[name] = sphjax.jit(jax.value_and_grad(loss_of(sim), argnums=(0, 1))).lower(params, xv).compile()
    return scene, fns, (params, xv)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", nargs="+", default=[str(ROOT / "configs" / "breakwater_flume_2d.yaml"),
                                                  str(ROOT / "configs" / "taylor_green_2d.yaml")])
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args(argv)
    rows = []
    for path in args.scene:
        scene, fns, call = variants(path, args.steps)
        times = {k: [] for k in fns}
        for _ in range(args.repeats):
            for k, fn in fns.items():
                t0 = time.perf_counter()
                jax.block_until_ready(fn(*call))
                times[k].append(time.perf_counter() - t0)
        med = {k: statistics.median(v) for k, v in times.items()}
        for k in fns:
            row = {"scene": scene.name, "particles": scene.n_particles, "variant": k,
                   "ms_per_step": 1e3 * med[k] / args.steps, "ratio": med[k] / med["forward"],
                   "times_s": times[k]}
            rows.append(row)
            print(f"{scene.name:22s} {scene.n_particles:6d}  {k:32s} {row['ms_per_step']:8.3f} ms/step  "
                  f"x{row['ratio']:.2f}", flush=True)
    OUT.mkdir(parents=True, exist_ok=True)
    out = OUT / "gradient_breakdown.json"
    out.write_text(json.dumps({"steps": args.steps, "repeats": args.repeats, "rows": rows}, indent=1))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
