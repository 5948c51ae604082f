"""What a design gradient costs against a forward rollout of the same scene (issue 4: the
ratio of gradient evaluation time to forward rollout time, target <= 4).

For the design loss of a scene (default: configs/breakwater_flume_2d.yaml, the 2D design
study's flume, protected-shore impulse, crest height, width and centre of its mound) it
compiles, in one process and for each ``solver.checkpoint`` policy asked for,

- the forward rollout ``params -> loss`` and
- the reverse-mode ``jax.value_and_grad`` of it, once per policy,

times each call ``--repeats`` times in interleaved rounds (forward, then each policy's
gradient) so that all see the same machine load, and prints the medians, their ratio, the compile times and XLA's buffer sizes of each compiled call (temporaries + arguments +
outputs: the peak memory of the call).  The finite-difference remedy's cost needs no timing:
it is (2 P + 1) x members forward rollouts per gradient (README).

Run: python experiments/design/gradient_cost.py [--horizon 0.35] [--repeats 5]
     [--checkpoint true steps] [--body-axis] [--set KEY=VALUE ...]
Writes experiments/design/out/gradient_cost[_TAG].json.
"""
from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import jax
import numpy as np

import sphjax
from sphjax import design

ROOT = Path(__file__).resolve().parents[2]
OUT = Path(__file__).resolve().parent / "out"
VARIABLES = ("crest_height", "crest_width", "center")


def timed(fn, *args):
    """(seconds, output) of one call."""
    t0 = time.perf_counter()
    out = jax.block_until_ready(fn(*args))
    return time.perf_counter() - t0, out


def compiled(jitted, *args):
    """(compile seconds, the compiled call, its XLA buffers in MB: temporaries + arguments +
    outputs, the peak memory of the call)."""
    t0 = time.perf_counter()
    c = jitted.lower(*args).compile()
    m = c.memory_analysis()
    return time.perf_counter() - t0, c, (m.temp_size_in_bytes + m.argument_size_in_bytes + m.output_size_in_bytes) / 1e6


def measure(scene_path, overrides, policies, repeats, structure="breakwater", body_axis=False):
    """Compile the forward loss once and its gradient once per checkpoint policy (the
    policy does not change the forward rollout), then time them in interleaved rounds.
    ``body_axis``: also each policy's gradient with ``walls.body_axis: true`` (the wall terms
    over the body axis, as pathwise design studies run them; the forward stays the faster
    per-body lists), labelled ``<policy> + body_axis``."""
    scene = sphjax.load_scene(scene_path, overrides)
    p0 = scene.initial_params()
    v0 = {k: p0.solids[structure][k] for k in VARIABLES if k in p0.solids[structure]}

    def loss_of(policy):
        layout = ["walls.body_axis=true"] if policy.endswith(" + body_axis") else []
        sc = sphjax.load_scene(scene_path, overrides + [f"solver.checkpoint={policy.split(' ')[0]}"] + layout)
        f = design.loss_fn(sc, "protected", structure=structure, capacity_factor=2.0)
        return lambda v: f(design.with_variables(p0, structure, v))

    if body_axis:
        policies = [q for p in policies for q in (p, f"{p} + body_axis")]
    cf, fwd, mb_f = compiled(sphjax.jit(loss_of(policies[0])), v0)
    grads = [compiled(sphjax.jit(jax.value_and_grad(loss_of(p))), v0) for p in policies]
    tf, tg, outs = [], [[] for _ in policies], [None] * len(policies)
    for _ in range(repeats):
        tf.append(timed(fwd, v0)[0])
        for k, (_, g, _) in enumerate(grads):
            t, outs[k] = timed(g, v0)
            tg[k].append(t)
    mf = statistics.median(tf)
    rows = []
    for k, policy in enumerate(policies):
        value, g = outs[k]
        mg = statistics.median(tg[k])
        rows.append({"policy": policy, "particles": scene.n_particles,
                     "steps": scene.n_frames * scene.steps_per_frame, "frames": scene.n_frames,
                     "steps_per_frame": scene.steps_per_frame, "forward_s": tf, "gradient_s": tg[k],
                     "forward_median_s": mf, "gradient_median_s": mg, "ratio": mg / mf,
                     "ratios_paired": [b / a for a, b in zip(tf, tg[k])],
                     "compile_forward_s": cf, "compile_gradient_s": grads[k][0],
                     "forward_mb": mb_f, "gradient_mb": grads[k][2],
                     "loss": float(value), "grad": {n: np.asarray(x).tolist() for n, x in g.items()}})
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default=str(ROOT / "configs" / "breakwater_flume_2d.yaml"))
    ap.add_argument("--horizon", type=float, default=0.35, help="rollout length, s (solver.t_end)")
    ap.add_argument("--frame-interval", type=float, default=None, help="solver.frame_interval, s")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--checkpoint", nargs="+", default=["true"], help="solver.checkpoint policies to compare")
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--tag", default="")
    ap.add_argument("--body-axis", action="store_true",
                    help="also time each policy's gradient with walls.body_axis: true")
    args = ap.parse_args(argv)
    overrides = [f"solver.t_end={args.horizon}"] + (
        [f"solver.frame_interval={args.frame_interval}"] if args.frame_interval else []) + args.overrides
    rows = measure(args.scene, overrides, args.checkpoint, args.repeats, body_axis=args.body_axis)
    for r in rows:
        policy = r["policy"]
        print(f"checkpoint={policy}: {r['particles']} particles, {r['steps']} steps ({r['frames']} frames x "
              f"{r['steps_per_frame']}); forward {r['forward_median_s']:.2f} s, gradient {r['gradient_median_s']:.2f} s "
              f"(medians of {args.repeats}): ratio {r['ratio']:.2f} (paired {min(r['ratios_paired']):.2f}-"
              f"{max(r['ratios_paired']):.2f}); compile {r['compile_forward_s']:.1f} / {r['compile_gradient_s']:.1f} s; "
              f"buffers {r['forward_mb']:.1f} / {r['gradient_mb']:.1f} MB; loss {r['loss']:.6g}", flush=True)
    print("\n| checkpoint | particles | steps | forward s | gradient s | gradient / forward | compile fwd / grad s | "
          "buffers fwd / grad MB |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['policy']} | {r['particles']} | {r['steps']} | {r['forward_median_s']:.2f} | "
              f"{r['gradient_median_s']:.2f} | **{r['ratio']:.2f}** | {r['compile_forward_s']:.0f} / "
              f"{r['compile_gradient_s']:.0f} | {r['forward_mb']:.1f} / {r['gradient_mb']:.1f} |")
    OUT.mkdir(parents=True, exist_ok=True)
    path = OUT / f"gradient_cost{'_' + args.tag if args.tag else ''}.json"
    path.write_text(json.dumps({"argv": argv, "overrides": overrides, "rows": rows}, indent=1))
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
