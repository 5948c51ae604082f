"""The wall terms evaluated only for the particles near a wall (``walls.cull``, the default)
against evaluating them for every particle, side by side in one process.

For each case it builds the scene once, allocates one neighbour list with its near-wall index
and one without (the same list otherwise), compiles one frame of steps for each, and times the
two alternately (``--repeats`` rounds, after one warm-up call each); it prints the median
step time of each, their ratio, the room (listed particles / N) and the largest difference of
the positions after one frame.

  python experiments/walls_cull/run.py                       # the default cases
  python experiments/walls_cull/run.py --cases bench2d:80000,tsunami_coast_3d --repeats 7
  python experiments/walls_cull/run.py --cases tsunami_beach_2d --cull-most 1   # cull however many

A case is a bundled scene's name, or ``bench2d:N`` / ``bench3d:N``: the dam break of
``sphjax bench`` at about N particles, moving at its design speed.
"""
from __future__ import annotations

import argparse
import statistics
import time

import jax
import numpy as np

DEFAULT = "bench2d:20000,bench2d:80000,bench3d:50000,tsunami_shore_2d,tsunami_coast_3d"


def scene_of(case: str, steps: int):
    from sphjax.bench import scaled_scene
    from sphjax.config import load_config
    from sphjax.scene import build_scene
    if case.startswith("bench"):
        dim, n = int(case[5]), int(case.split(":")[1])
        return scaled_scene(dim, n, "float32", None, steps, [])[0]
    return build_scene(load_config(case))


def time_case(case: str, repeats: int, steps: int) -> dict:
    from sphjax.simulate import build
    scene = scene_of(case, steps)
    sim = build(scene)
    params, state, nbrs = sim.init()
    if nbrs.wall_index is None:
        return {"case": case, "particles": scene.n_particles, "note": "not culled (no walls, or room > CULL_MOST of N)"}
    records = sim.init_records()
    frame = sim.jit(sim.frame_fn)
    variants = {"near walls": nbrs, "all": nbrs.replace(wall_index=None, wall_count=None)}
    steps_per_call = scene.steps_per_frame
    out, times = {}, {k: [] for k in variants}
    for label, nb in variants.items():
        t0 = time.perf_counter()
        out[label] = jax.block_until_ready(frame(params, state, nb, records))
        print(f"  {case}: {label}: compiled and warmed up in {time.perf_counter() - t0:.1f} s", flush=True)
    for _ in range(repeats):
        for label, nb in variants.items():
            t0 = time.perf_counter()
            jax.block_until_ready(frame(params, state, nb, records))
            times[label].append((time.perf_counter() - t0) / steps_per_call * 1e3)
    med = {k: statistics.median(v) for k, v in times.items()}
    dx = float(np.abs(np.asarray(out["near walls"][0].position) - np.asarray(out["all"][0].position)).max())
    return {"case": case, "particles": scene.n_particles, "steps": steps_per_call,
            "room": nbrs.wall_index.shape[0] / scene.n_particles,
            "ms_near": med["near walls"], "ms_all": med["all"], "speed-up": med["all"] / med["near walls"],
            "max_dx_over_spacing": dx / scene.spacing,
            "overflow": bool(out["near walls"][1].overflow)}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", default=DEFAULT)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--steps", type=int, default=100, help="steps per timed call of the bench cases")
    ap.add_argument("--cull-most", type=float, default=None,
                    help="cull up to this share of the particles (default sphjax.simulate.CULL_MOST, 0.4)")
    args = ap.parse_args(argv)
    if args.cull_most is not None:
        import sphjax.simulate
        sphjax.simulate.CULL_MOST = args.cull_most
    from sphjax import enable_compilation_cache
    enable_compilation_cache()
    rows = [time_case(c, args.repeats, args.steps) for c in args.cases.split(",")]
    print("\n| case | particles | room / N | ms per step, near walls | all | speed-up | max |dx| / spacing after a frame |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        if "note" in r:
            print(f"| {r['case']} | {r['particles']} | {r['note']} | | | | |")
            continue
        print(f"| {r['case']} | {r['particles']} | {r['room']:.2f} | {r['ms_near']:.3f} | {r['ms_all']:.3f} | "
              f"**{r['speed-up']:.2f}** | {r['max_dx_over_spacing']:.1e}{' (overflowed)' if r['overflow'] else ''} |")
    print(f"\nmedians of {args.repeats} alternated calls of one frame each; jax {jax.__version__}")


if __name__ == "__main__":
    main()
