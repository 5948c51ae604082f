"""How noisy is the shore-impulse gradient, and what does the ensemble remedy buy?

For the 2D design flume (configs/breakwater_flume_2d.yaml) at several horizons this script
takes the reverse-mode gradient of the protected-shore impulse with respect to the mound's
crest height, and compares

* the plain rollout's gradient (no jitter);
* single rollouts whose initial positions are jittered by sigma lattice spacings
  (``--seeds`` independent draws): their mean and coefficient of variation (CV);
* M-member ensemble gradients (the remedy in sphjax.design, ``smoothing.members``),
  ``--ensembles`` independent draws: their mean and CV;
* a smoothed finite difference: the central difference of one M-member ensemble loss
  with a step of ``--fd-step`` (5 %) of the crest height, the slope a design step sees.

The remedy works if the ensemble CV is below the single-rollout CV (about 1/sqrt(M) of it
for independent members) and the ensemble mean is closer to the smoothed FD than a single
rollout typically is.

(Measured: it does not, reliably; gradient_remedy.py measures the remedy that does, central
differences of the jittered loss, ``smoothing.gradient: finite_difference``.)

Run: python experiments/design/gradient_noise.py [--horizons 0.35 0.7 1.4] [--seeds 4]
     [--ensembles 3] [--members 4]
Prints a markdown table; writes experiments/design/out/gradient_noise.json.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import jax
import numpy as np

import sphjax
from sphjax import design

ROOT = Path(__file__).resolve().parents[2]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--horizons", type=float, nargs="+", default=[0.35, 0.7, 1.4])
    ap.add_argument("--seeds", type=int, default=4, help="jittered single rollouts per horizon")
    ap.add_argument("--ensembles", type=int, default=3, help="independent M-member ensembles per horizon")
    ap.add_argument("--members", type=int, default=4)
    ap.add_argument("--sigma", type=float, default=0.05, help="jitter, lattice spacings")
    ap.add_argument("--fd-step", type=float, default=0.05, help="relative step of the smoothed FD")
    ap.add_argument("--set", action="append", default=[])
    args = ap.parse_args(argv)
    rows = []
    for T in args.horizons:
        scene = sphjax.load_scene(ROOT / "configs" / "breakwater_flume_2d.yaml",
                                  [f"solver.t_end={T}", f"solver.frame_interval={T / 7:.6g}"] + args.set)
        p0 = scene.initial_params()
        h0 = float(p0.solids["breakwater"]["crest_height"])
        steps = scene.n_frames * scene.steps_per_frame

        # one loss function and two compiled gradients per horizon (1 member and M members);
        # the draws are arguments, so new seeds do not recompile
        f = design.loss_fn(scene, "protected", structure="breakwater", capacity_factor=2.0)
        loss = lambda h, o: f.with_jitter(design.with_variables(p0, "breakwater", {"crest_height": h}), o)
        grad = sphjax.jit(jax.grad(loss))
        draw = lambda m, seed: jax.numpy.asarray(f.draw_offsets(m, args.sigma, seed), jax.numpy.float32)

        t0 = time.perf_counter()
        plain = float(grad(h0, jax.numpy.zeros_like(draw(1, 0))))
        t_compile = time.perf_counter() - t0
        t0 = time.perf_counter()
        singles = [float(grad(h0, draw(1, seed))) for seed in range(args.seeds)]
        t_plain = (time.perf_counter() - t0) / args.seeds
        ens = [float(grad(h0, draw(args.members, 100 + seed))) for seed in range(1)]   # compiles the M-member case
        t1 = time.perf_counter()
        ens += [float(grad(h0, draw(args.members, 101 + seed))) for seed in range(args.ensembles - 1)]
        t_ens = (time.perf_counter() - t1) / max(args.ensembles - 1, 1)
        fsm = sphjax.jit(loss)
        o_fd = draw(args.members, 999)
        eps = args.fd_step * h0
        fd = (float(fsm(h0 + eps, o_fd)) - float(fsm(h0 - eps, o_fd))) / (2 * eps)
        s, e = np.asarray(singles), np.asarray(ens)
        row = {"horizon_s": T, "steps": steps, "plain_gradient": plain,
               "single_mean": float(s.mean()), "single_cv": float(s.std(ddof=1) / abs(s.mean())),
               "single_mean_abs_dev_from_fd": float(np.mean(np.abs(s - fd)) / abs(fd)),
               "ensemble_mean": float(e.mean()), "ensemble_cv": float(e.std(ddof=1) / abs(e.mean())),
               "ensemble_mean_abs_dev_from_fd": float(np.mean(np.abs(e - fd)) / abs(fd)),
               "smoothed_fd": fd, "members": args.members, "sigma": args.sigma,
               "seconds_plain_gradient": t_plain, "seconds_ensemble_gradient": t_ens, "compile_s": t_compile,
               "singles": singles, "ensembles": ens}
        rows.append(row)
        print(json.dumps(row), flush=True)
    m = args.members
    print()
    print(f"| horizon (s) | steps | plain dL/dh | single jittered: mean (CV) | |single - FD|/|FD| | "
          f"{m}-member: mean (CV) | |ens - FD|/|FD| | smoothed FD | s per gradient (plain / {m}-member) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['horizon_s']} | {r['steps']} | {r['plain_gradient']:.4g} | {r['single_mean']:.4g} "
              f"({r['single_cv']:.2f}) | {r['single_mean_abs_dev_from_fd']:.2f} | {r['ensemble_mean']:.4g} "
              f"({r['ensemble_cv']:.2f}) | {r['ensemble_mean_abs_dev_from_fd']:.2f} | {r['smoothed_fd']:.4g} | "
              f"{r['seconds_plain_gradient']:.0f} / {r['seconds_ensemble_gradient']:.0f} |")
    out = Path(__file__).resolve().parent / "out"
    out.mkdir(exist_ok=True)
    (out / "gradient_noise.json").write_text(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()
