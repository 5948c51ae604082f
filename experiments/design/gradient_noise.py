"""How noisy is the shore-impulse gradient, and what does the ensemble remedy buy?

For the 2D design flume (configs/breakwater_flume_2d.yaml) at several horizons, this script
takes the reverse-mode gradient of the protected-shore impulse with respect to the mound's
crest height for K single rollouts whose initial positions are jittered by sigma lattice
spacings (independent seeds), and compares

* their spread (coefficient of variation across seeds),
* with the spread of M-member ensemble gradients (the remedy in sphjax.design), and
* with a smoothed finite difference: the central difference of the ensemble-mean loss
  with a step of 5 % of the crest height.

Run: python experiments/design/gradient_noise.py [--horizons 0.35 0.7 1.4] [--seeds 6] [--members 4]
Prints a markdown table; writes experiments/design/out/gradient_noise.json.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

import sphjax
from sphjax import design

ROOT = Path(__file__).resolve().parents[2]


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--horizons", type=float, nargs="+", default=[0.35, 0.7, 1.4])
    ap.add_argument("--seeds", type=int, default=6)
    ap.add_argument("--members", type=int, default=4)
    ap.add_argument("--sigma", type=float, default=0.05)
    ap.add_argument("--fd-step", type=float, default=0.05, help="relative step of the smoothed FD")
    ap.add_argument("--set", action="append", default=[])
    args = ap.parse_args(argv)
    rows = []
    for T in args.horizons:
        scene = sphjax.load_scene(ROOT / "configs" / "breakwater_flume_2d.yaml",
                                  [f"solver.t_end={T}", f"solver.frame_interval={T / 7:.6g}"] + args.set)
        p0 = scene.initial_params()
        h0 = p0["solids"]["breakwater"]["crest_height"]
        steps = scene.n_frames * scene.steps_per_frame

        def grad_of(f):
            g = jax.jit(jax.grad(lambda h: f(design.with_variables(p0, "breakwater", {"crest_height": h}))))
            return g

        t0 = time.perf_counter()
        singles = []
        for seed in range(args.seeds):
            f = design.loss_fn(scene, "protected", structure="breakwater", members=2, sigma=args.sigma, seed=seed,
                               capacity_factor=2.0)
            # one member of a two-member draw: use the first member only by a 1-member draw below
            f1 = design.loss_fn(scene, "protected", structure="breakwater", members=1, capacity_factor=2.0) \
                if seed == 0 else None
            if seed == 0:
                plain = float(grad_of(f1)(h0))
            singles.append(float(grad_of(f)(h0)))
        t_single = (time.perf_counter() - t0) / args.seeds
        ens = []
        for seed in range(max(2, args.seeds // 2)):
            f = design.loss_fn(scene, "protected", structure="breakwater", members=args.members, sigma=args.sigma,
                               seed=100 + seed, capacity_factor=2.0)
            ens.append(float(grad_of(f)(h0)))
        fsm = jax.jit(lambda h: design.loss_fn(scene, "protected", structure="breakwater", members=args.members,
                                               sigma=args.sigma, seed=999, capacity_factor=2.0)(
            design.with_variables(p0, "breakwater", {"crest_height": h})))
        eps = args.fd_step * float(h0)
        fd = (float(fsm(h0 + eps)) - float(fsm(h0 - eps))) / (2 * eps)
        s, e = np.asarray(singles), np.asarray(ens)
        row = {"horizon_s": T, "steps": steps, "plain_gradient": plain,
               "two_member_mean": float(s.mean()), "two_member_cv": float(s.std(ddof=1) / abs(s.mean())),
               f"ensemble{args.members}_mean": float(e.mean()), f"ensemble{args.members}_cv": float(e.std(ddof=1) / abs(e.mean())),
               "smoothed_fd": fd, "seconds_per_gradient": t_single}
        rows.append(row)
        print(json.dumps(row))
    print()
    print(f"| horizon (s) | steps | plain rollout dL/dh | 2-member: mean (CV) | {args.members}-member: mean (CV) | smoothed FD |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['horizon_s']} | {r['steps']} | {r['plain_gradient']:.4g} | {r['two_member_mean']:.4g} "
              f"({r['two_member_cv']:.2f}) | {r[f'ensemble{args.members}_mean']:.4g} ({r[f'ensemble{args.members}_cv']:.2f}) "
              f"| {r['smoothed_fd']:.4g} |")
    out = Path(__file__).resolve().parent / "out"
    out.mkdir(exist_ok=True)
    (out / "gradient_noise.json").write_text(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()
