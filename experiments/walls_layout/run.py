"""The two layouts of the wall terms side by side (``walls.body_axis``): the per-body lists of
(N,) arrays against the (B, N) body axis, forward and in reverse mode, in one process with
interleaved rounds (medians), so that the figures that decide which layout runs where are
measured together.

Cases:

* ``forward``: 100 steps of the 2D dam break of ``sphjax bench`` at ~20k particles;
* ``design forward`` and ``design gradient``: the design loss of the 2D flume
  (``breakwater_flume_2d``, the mound's centre, crest height and width) over ``--horizon``
  seconds, its value and its reverse-mode ``value_and_grad`` (nested checkpoints, as the
  studies run it).

The two layouts are the same maths (tests/test_walls.py::test_body_axis_layout_is_the_same_maths).

    python experiments/walls_layout/run.py [--repeats 5] [--horizon 0.35]
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import jax

OUT = Path(__file__).resolve().parent / "out"
VARIABLES = ("center", "crest_height", "crest_width")


def forward_case(axis: bool):
    import sphjax
    from sphjax.bench import scaled_scene
    from sphjax.simulate import build
    scene, _ = scaled_scene(2, 20000, steps=100, overrides=[f"walls.body_axis={str(axis).lower()}"])
    sim = build(scene)
    params, state, nbrs = sim.init()
    fn = sphjax.jit(sim.frame_fn).lower(params, state, nbrs, {}).compile()
    return lambda: jax.block_until_ready(fn(params, state, nbrs, {}))


def design_cases(axis: bool, horizon: float):
    import sphjax
    from sphjax import design
    scene = sphjax.load_scene("breakwater_flume_2d", [f"walls.body_axis={str(axis).lower()}",
                                                        f"solver.t_end={horizon!r}"])
    f = design.loss_fn(scene, structure="breakwater")
    p0 = scene.initial_params()
    v0 = {k: p0.solids["breakwater"][k] for k in VARIABLES}
    loss = lambda v: f(p0.with_solid("breakwater", v))
    value = sphjax.jit(loss).lower(v0).compile()
    grad = sphjax.jit(jax.value_and_grad(loss)).lower(v0).compile()
    steps = scene.n_frames * scene.steps_per_frame
    return (lambda: jax.block_until_ready(value(v0)), lambda: jax.block_until_ready(grad(v0)), steps,
            scene.n_particles)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--horizon", type=float, default=0.35, help="design rollout length, s")
    ap.add_argument("--json", default=str(OUT / "walls_layout.json"))
    args = ap.parse_args(argv)
    from sphjax.bench import environment
    print(f"walls layout: {environment()}", flush=True)
    fns, meta = {}, {}
    for axis in (False, True):
        name = "axis" if axis else "lists"
        fns[("forward", name)] = forward_case(axis)
        v, g, steps, n = design_cases(axis, args.horizon)
        fns[("design forward", name)], fns[("design gradient", name)] = v, g
        meta = {"design_steps": steps, "design_particles": n}
    for fn in fns.values():
        fn()
    times = {k: [] for k in fns}
    for _ in range(args.repeats):
        for k, fn in fns.items():
            t0 = time.perf_counter()
            fn()
            times[k].append(time.perf_counter() - t0)
    med = {k: statistics.median(v) for k, v in times.items()}
    rows = []
    print(f"\nmedian of {args.repeats} interleaved rounds (s); design: {meta['design_particles']} particles, "
          f"{meta['design_steps']} steps")
    print(f"{'case':18s} {'lists':>9s} {'axis':>9s} {'axis/lists':>11s}")
    for case in ("forward", "design forward", "design gradient"):
        a, b = med[(case, "lists")], med[(case, "axis")]
        rows.append({"case": case, "lists_s": a, "axis_s": b, "axis_over_lists": b / a})
        print(f"{case:18s} {a:9.3f} {b:9.3f} {b / a:11.3f}")
    for layout in ("lists", "axis"):
        r = med[("design gradient", layout)] / med[("design forward", layout)]
        print(f"gradient / forward, {layout}: {r:.2f}")
    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    Path(args.json).write_text(json.dumps({"environment": environment(), "command": " ".join(sys.argv),
                                           "date": time.strftime("%Y-%m-%d"), "repeats": args.repeats,
                                           **meta, "results": rows}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
