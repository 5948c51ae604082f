"""Which gradient does a design step on the chaotic flume need, and which remedy delivers it?

The reference is the slope of the *smoothed* objective J(h) = E_jitter[L(h, jitter)] (L the
protected-shore impulse of configs/breakwater_flume_2d.yaml, h the mound's crest height):
central differences of L with common random numbers (the same jitter draw at h + eps and
h - eps), pooled over ``--draws`` independent single-member draws (seeds 0.., the same draws
as gradient_noise.py's jittered single rollouts), at several relative steps ``--steps``
(the slope must not depend much on the step for it to be a property of J).

The remedy measured is the estimator sphjax.design uses with ``smoothing.gradient:
finite_difference``: the central difference of an M-member jitter ensemble.  Its spread
across independent draws is read off by grouping the single-member differences into
disjoint M-member ensembles (M = 1, 2, 4).  The reverse-mode (pathwise) gradients of the
same draws come from gradient_noise.py's JSON when it was run with the same settings, or
are computed here with ``--pathwise N``; ``--truncate K`` adds reverse-mode gradients with
the horizon truncated to windows of K frames (``smoothing.truncate``).

Run: python experiments/design/gradient_remedy.py [--horizon 0.7] [--draws 8]
     [--steps 0.05 0.1] [--set eos.allow_tension=true] [--pathwise 0] [--truncate K ...]
Prints a markdown table; writes experiments/design/out/gradient_remedy[_TAG].json.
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


def cv(x):
    x = np.asarray(x, float)
    return float(x.std(ddof=1) / abs(x.mean())) if len(x) > 1 else float("nan")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--horizon", type=float, default=0.7)
    ap.add_argument("--frames", type=int, default=7, help="frames over the horizon (truncation windows count frames)")
    ap.add_argument("--draws", type=int, default=8, help="independent single-member jitter draws")
    ap.add_argument("--sigma", type=float, default=0.05, help="jitter, lattice spacings")
    ap.add_argument("--steps", type=float, nargs="+", default=[0.05, 0.1], help="relative FD steps")
    ap.add_argument("--batch", type=int, default=8, help="rollouts per compiled forward call")
    ap.add_argument("--pathwise", type=int, default=0, help="reverse-mode gradients of the first N draws")
    ap.add_argument("--truncate", type=int, nargs="*", default=[], help="truncation windows (frames) to measure")
    ap.add_argument("--truncate-draws", type=int, default=3)
    ap.add_argument("--set", action="append", default=[])
    ap.add_argument("--tag", default="")
    args = ap.parse_args(argv)
    T = args.horizon
    scene = sphjax.load_scene(ROOT / "configs" / "breakwater_flume_2d.yaml",
                              [f"solver.t_end={T}", f"solver.frame_interval={T / args.frames:.6g}"] + args.set)
    p0 = scene.initial_params()
    h0 = float(p0.solids["breakwater"]["crest_height"])
    steps = scene.n_frames * scene.steps_per_frame
    f = design.loss_fn(scene, "protected", structure="breakwater", capacity_factor=2.0, with_status=True)
    par = lambda h: design.with_variables(p0, "breakwater", {"crest_height": jnp.asarray(h, jnp.float32)})
    draw = lambda seed: jnp.asarray(f.draw_offsets(1, args.sigma, seed)[0], jnp.float32)

    # one compiled forward call of `batch` single-member rollouts: (h (B,), offsets (B, N, D)) -> (B,)
    batched = sphjax.jit(jax.vmap(lambda h, o: f.with_jitter(par(h), o[None])))
    jobs = [(s, rel, sign) for rel in args.steps for s in range(args.draws) for sign in (+1, -1)]
    values, bad, status, t0, t_first = {}, {}, 0, time.perf_counter(), None
    for i in range(0, len(jobs), args.batch):
        chunk = jobs[i:i + args.batch]
        pad = chunk + [chunk[-1]] * (args.batch - len(chunk))
        h = jnp.asarray([h0 * (1 + sign * rel) for _, rel, sign in pad], jnp.float32)
        o = jnp.stack([draw(s) for s, _, _ in pad])
        loss, st = batched(h, o)
        loss, st = np.asarray(loss), np.asarray(st)
        status |= int(np.bitwise_or.reduce(st))
        for j, key in enumerate(chunk):
            values[key] = float(loss[j])
            if st[j]:
                bad[key] = int(st[j])
        t_first = t_first or time.perf_counter() - t0
        print(f"forward chunk {i // args.batch + 1}/{-(-len(jobs) // args.batch)}: {time.perf_counter() - t0:.0f} s",
              flush=True)
    t_fwd = (time.perf_counter() - t0 - t_first) / max(len(jobs) - args.batch, 1) if len(jobs) > args.batch else t_first / args.batch
    for (s, rel, sign), code in bad.items():
        print(f"draw {s}, step {sign * rel:+.0%}: the rollout was not clean ({sphjax.state.Status.describe(code)}); "
              "its difference is left out")
    # a difference with an unclean rollout is left out (a design study re-allocates or stops there)
    fd = {rel: np.asarray([(values[(s, rel, 1)] - values[(s, rel, -1)]) / (2 * rel * h0) for s in range(args.draws)
                           if (s, rel, 1) not in bad and (s, rel, -1) not in bad]) for rel in args.steps}
    ref_rel = args.steps[0]
    reference = float(fd[ref_rel].mean())
    row = {"horizon_s": T, "steps": steps, "frames": scene.n_frames, "sigma": args.sigma, "set": args.set,
           "draws": args.draws, "status": status,
           "unclean_rollouts": [{"draw": s, "step": sign * rel, "status": c} for (s, rel, sign), c in bad.items()], "seconds_per_forward_rollout": t_fwd,
           "reference_smoothed_slope": reference, "reference_step": ref_rel,
           "fd_single_member": {str(r): v.tolist() for r, v in fd.items()},
           "fd_pooled": {str(r): float(v.mean()) for r, v in fd.items()},
           "fd_pooled_stderr": {str(r): float(v.std(ddof=1) / np.sqrt(len(v))) for r, v in fd.items()},
           "remedy": {}}
    for rel, v in fd.items():
        for m in (1, 2, 4):
            if len(v) // m < 2:
                continue
            g = v[: len(v) // m * m].reshape(-1, m).mean(1)
            row["remedy"][f"fd{rel}_M{m}"] = {"values": g.tolist(), "mean": float(g.mean()), "cv": cv(g),
                                              "ratio_to_reference": (g / reference).tolist(),
                                              "same_sign": int(np.sum(np.sign(g) == np.sign(reference))),
                                              "rollouts_per_estimate": 2 * m}

    def reverse(truncate, n):
        g_fn = design.loss_fn(scene, "protected", structure="breakwater", capacity_factor=2.0, truncate=truncate)
        grad = sphjax.jit(jax.grad(lambda h, o: g_fn.with_jitter(par(h), o[None])))
        out, t = [], []
        for s in range(n):
            t1 = time.perf_counter()
            out.append(float(grad(jnp.float32(h0), draw(s))))
            t.append(time.perf_counter() - t1)
            print(f"reverse (truncate={truncate}) draw {s}: {out[-1]:.4g}  {t[-1]:.0f} s", flush=True)
        return {"values": out, "mean": float(np.mean(out)), "cv": cv(out),
                "median": float(np.median(out)), "ratio_to_reference": (np.asarray(out) / reference).tolist(),
                "same_sign": int(np.sum(np.sign(out) == np.sign(reference))),
                "seconds_per_gradient": float(np.mean(t[1:])) if len(t) > 1 else float(t[0])}
    if args.pathwise:
        row["pathwise"] = reverse(None, args.pathwise)
    for k in args.truncate:
        row[f"truncated_{k}"] = reverse(k, args.truncate_draws)
    print(json.dumps(row))
    print()
    print(f"Reference (smoothed slope, central FD at {ref_rel:.0%} step pooled over {args.draws} draws): "
          f"{reference:.4g} +- {row['fd_pooled_stderr'][str(ref_rel)]:.2g}; at the other steps: "
          + ", ".join(f"{r:.0%}: {row['fd_pooled'][str(r)]:.4g}" for r in args.steps))
    print()
    print("| estimator | rollouts per estimate | estimates | mean | CV | same sign as reference | estimate / reference |")
    print("|---|---|---|---|---|---|---|")
    for key, r in list(row["remedy"].items()) + [(k, row[k]) for k in row if k == "pathwise" or k.startswith("truncated_")]:
        n = r.get("rollouts_per_estimate", "1 reverse")
        ratios = ", ".join(f"{x:.2g}" for x in r["ratio_to_reference"])
        print(f"| {key} | {n} | {len(r['values'])} | {r['mean']:.4g} | {r['cv']:.2f} | {r['same_sign']}/{len(r['values'])} "
              f"| {ratios} |")
    out = Path(__file__).resolve().parent / "out"
    out.mkdir(exist_ok=True)
    (out / f"gradient_remedy{'_' + args.tag if args.tag else ''}.json").write_text(json.dumps(row, indent=2))


if __name__ == "__main__":
    main()
