"""Equal-budget breakwater design: gradient descent against random search, and a check of
the result at a finer resolution with different random perturbations.

    python experiments/design/equal_budget/run.py [--iterations 16] [--out DIR] [--force]

Stages (each writes its output under --out and is reused on a rerun unless --force):

1. ``study``: ``sphjax optimize configs/breakwater_design_runup_2d.yaml`` (the study API, ``design.run_study``): Adam
   on central differences of the 2-member smoothed loss, from the wide, low starting mound,
   with every design projected onto the material budget (equal to the starting mound's).
2. ``random``: random search with the same number of forward rollouts: designs drawn
   uniformly within the variables' bounds, projected onto the budget exactly as the
   optimiser's designs are, and scored with the same loss (same ensemble, same jitter
   draws).  Besides the one random sequence, the expected best of k random designs is
   computed from all of them (order statistics), so the comparison does not hang on one
   lucky or unlucky sequence.
3. ``confirm``: independent forward runs at ``--confirm-spacing`` (d/dx 10 by default,
   twice the study's resolution) with another jitter seed, for the starting design, the
   gradient's best, random search's best and no breakwater.

Outputs: ``study/`` (design.nc, best_design.yaml, impulse_comparison.png), ``random.json``,
``confirm.json``, ``results.json`` and ``equal_budget.png``.
"""
from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

import sphjax
from sphjax import design
from sphjax.driver import Reallocating
from sphjax.geometry.sdf import mound_section
from sphjax.state import Status

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[2]


def forwards_per_iteration(conf, params) -> int:
    """Forward rollouts one finite-difference iteration costs: (2 P + 1) x members."""
    p = sum(int(np.size(params.solids[conf.structure][k])) for k in conf.variables)
    return (2 * p + 1) * conf.smoothing.members


def batched_loss(scene, conf, members, sigma, seed, capacity_factor=None):
    """A compiled ``stacked params -> (loss, status)`` of the study's smoothed loss."""
    f = design.loss_fn(scene, conf.loss.kind, conf.loss.part, structure=conf.structure, members=members,
                       sigma=sigma, seed=seed, with_status=True, capacity_factor=capacity_factor)
    offsets = f.draw_offsets(members, sigma, seed) if sigma > 0 else None
    return sphjax.jit(jax.vmap(lambda p: f.with_jitter(p, offsets)))


def stack(trees):
    return jax.tree.map(lambda *a: jnp.stack(a), *trees)


def evaluate(fn, designs, batch, log=print, label=""):
    """Losses and status words of ``designs`` (full params trees), ``batch`` at a time
    (the last batch is padded with copies, so one compile serves all)."""
    losses, statuses = [], []
    t0 = time.perf_counter()
    for i in range(0, len(designs), batch):
        chunk = designs[i:i + batch]
        pad = chunk + [chunk[-1]] * (batch - len(chunk))
        loss, status = fn(stack(pad))
        losses += np.asarray(loss)[:len(chunk)].tolist()
        statuses += np.asarray(status)[:len(chunk)].astype(int).tolist()
        log(f"{label} {min(i + batch, len(designs))}/{len(designs)} designs, {time.perf_counter() - t0:.0f} s")
    return losses, statuses


def evaluate_regrowing(make_fn, designs, batch, capacity_factor, label=""):
    """:func:`evaluate` with ``make_fn(capacity_factor)``, re-allocating the neighbour
    buffers 1.5x larger while any design's status is a neighbour overflow alone (a blown-up
    rollout sets more bits and is returned as it is; sphjax.driver.Reallocating)."""
    fn = Reallocating(make_fn, capacity_factor, log=lambda line: print(f"{label} {line}"))
    losses, statuses = fn.run(lambda f: evaluate(f, designs, batch, label=label),
                              lambda out: any(s == Status.NEIGHBOUR_OVERFLOW for s in out[1]))
    return losses, statuses, fn.capacity


def expected_best_of(losses, k):
    """E[min of k draws without replacement] from the sample ``losses`` (exact order statistics)."""
    s = np.sort(np.asarray(losses, float))          # failed designs are +inf: they never win
    n = s.size
    w = np.array([math.comb(n - j, k - 1) for j in range(1, n + 1)], float) / math.comb(n, k)
    return float(np.sum(np.where(w > 0, w * np.where(np.isfinite(s), s, 0.0), 0.0))) if np.isfinite(
        s[n - k]) else float("inf")


def section(study, vars_):
    p = design.with_variables(study.scene.initial_params(), study.config.structure, vars_)
    q = p.solids[study.config.structure]
    return np.asarray(mound_section(q["center"][0], q["base"], q["crest_height"],
                                                        q["crest_width"], q["slope"]))


def material_of(study, vars_):
    p = design.with_variables(study.scene.initial_params(), study.config.structure, vars_)
    return float(design.material(study.scene, p, study.config.structure))


def run_study_stage(study, out, iterations, force):
    out_s = out / "study"
    summary_file = out_s / "summary.json"
    if summary_file.is_file() and not force:
        summ = json.loads(summary_file.read_text())
        if summ["iterations"] >= iterations:
            print(f"study: reusing {out_s}")
            return summ
    stopped = out_s / "stopped.txt"
    if stopped.is_file() and not force:
        print(f"study: reusing {out_s} (it stopped: {stopped.read_text().strip()})")
        return {"stopped": stopped.read_text().strip()}
    t0 = time.perf_counter()
    try:
        summ = design.run_study(study, out_s, resume=(out_s / "state.npz").is_file() and not force,
                                progress=False, iterations=iterations)
    except RuntimeError as e:       # a rollout went bad: design.nc keeps every iteration up to it
        stopped.write_text(str(e) + "\n")
        print(f"study stopped: {e}")
        return {"stopped": str(e)}
    summ["wall_s"] = time.perf_counter() - t0
    summary_file.write_text(json.dumps(summ, indent=2))
    design.comparison_figure(study, summ, out_s / "impulse_comparison.png")
    return summ


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--design", default=str(ROOT / "configs" / "breakwater_design_runup_2d.yaml"))
    ap.add_argument("--iterations", type=int, default=16)
    ap.add_argument("--out", default=str(HERE / "out"))
    ap.add_argument("--seed", type=int, default=2026, help="random-search seed")
    ap.add_argument("--confirm-spacing", type=float, default=0.01)
    ap.add_argument("--confirm-seed", type=int, default=1, help="jitter seed of the confirmation runs")
    ap.add_argument("--force", action="store_true", help="recompute every stage")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    study = design.load_study(args.design)
    conf, scene = study.config, study.scene
    params0 = scene.initial_params()
    per_it = forwards_per_iteration(conf, params0)
    m = conf.smoothing.members

    # 1. the gradient study
    summ = run_study_stage(study, out, args.iterations, args.force)
    import xarray as xr
    with xr.open_dataset(out / "study" / "design.nc") as ds:
        g_loss = ds["loss"].values.astype(float)
        g_imp = ds["impulse"].values.astype(float)
        g_wall = ds["wall_time"].values.astype(float)
        g_params = [{k: ds[f"param_{k}"].values[i].tolist() for k in conf.variables} for i in range(ds.sizes["iteration"])]
        g_status = ds["status"].values.astype(int)
    g_loss = np.where(g_status == 0, g_loss, np.inf)     # an iteration whose batch went bad never wins
    imp0 = float(g_imp[0])
    n_forward = m + per_it * len(g_loss)          # the initial rollout, then one batch per iteration

    # 2. random search with as many forward rollouts
    rfile = out / "random.json"
    n_random = (n_forward - m) // m               # the same start rollout is shared
    if rfile.is_file() and not args.force and json.loads(rfile.read_text())["n"] == n_random:
        rnd = json.loads(rfile.read_text())
        print(f"random: reusing {rfile}")
    else:
        rng = np.random.default_rng(args.seed)
        designs, vars_list = [], []
        for _ in range(n_random):
            v = {}
            for k, b in conf.variables.items():
                shape = np.shape(params0.solids[conf.structure][k])
                lo = np.broadcast_to(np.asarray(b.lower, float), shape)
                hi = np.broadcast_to(np.asarray(b.upper, float), shape)
                v[k] = lo + rng.uniform(size=shape) * (hi - lo)
            p = design.project(scene, conf, design.with_variables(params0, conf.structure, v))
            designs.append(p)
            vars_list.append({k: np.asarray(p.solids[conf.structure][k]).tolist() for k in conf.variables})
        t0 = time.perf_counter()
        losses, statuses, _ = evaluate_regrowing(
            lambda cap: batched_loss(scene, conf, m, conf.smoothing.sigma, conf.smoothing.seed, capacity_factor=cap),
            designs, per_it // m, scene.config.neighbours.capacity_factor * 1.3, label="random search:")
        rnd = {"n": n_random, "seed": args.seed, "wall_s": time.perf_counter() - t0,
               "impulse": losses, "loss": [x / imp0 for x in losses], "status": statuses, "params": vars_list,
               "material": [material_of(study, v) for v in vars_list]}
        rfile.write_text(json.dumps(rnd, indent=1))
    r_loss = np.where(np.asarray(rnd["status"]) == 0, np.asarray(rnd["loss"]), np.inf)
    r_best = int(np.argmin(r_loss))

    # 3. confirmation at a finer resolution with another jitter draw
    g_best = int(np.argmin(g_loss))
    cands = {"start": g_params[0], "gradient_best": g_params[g_best], "random_best": rnd["params"][r_best],
             "no_breakwater": {**g_params[0], "crest_height": 0.0, "crest_width": 0.0}}
    cfile = out / "confirm.json"
    if cfile.is_file() and not args.force and json.loads(cfile.read_text()).get("designs") == cands \
            and not any(json.loads(cfile.read_text())["status"].values()):
        conf_res = json.loads(cfile.read_text())
        print(f"confirm: reusing {cfile}")
    else:
        fine = sphjax.load_scene(str((study.path.parent / conf.scene).resolve()),
                                 conf.set + [f"particles.spacing={args.confirm_spacing}"])
        p_fine = fine.initial_params()
        designs = [design.with_variables(p_fine, conf.structure, v) for v in cands.values()]
        t0 = time.perf_counter()
        losses, statuses, cap = evaluate_regrowing(
            lambda c: batched_loss(fine, conf, m, conf.smoothing.sigma, args.confirm_seed, capacity_factor=c),
            designs, len(designs), fine.config.neighbours.capacity_factor * 1.3, label="confirmation:")
        conf_res = {"designs": cands, "spacing": args.confirm_spacing, "seed": args.confirm_seed,
                    "particles": int(fine.n_particles), "steps": int(fine.n_frames * fine.steps_per_frame),
                    "wall_s": time.perf_counter() - t0, "capacity_factor": cap,
                    "impulse": dict(zip(cands, losses)), "status": dict(zip(cands, statuses))}
        cfile.write_text(json.dumps(conf_res, indent=1))
    ci = conf_res["impulse"]

    # summary
    k_at = [per_it * (i + 1) // m for i in range(len(g_loss))]      # random designs per iteration budget
    res = {
        "study": {"iterations": len(g_loss), "stopped": summ.get("stopped"), "status": g_status.tolist(), "forward_rollouts": n_forward, "forwards_per_iteration": per_it,
                  "loss": [float(x) if np.isfinite(x) else None for x in g_loss], "impulse": g_imp.tolist(), "wall_time": g_wall.tolist(),
                  "best_iteration": g_best, "best_loss": float(g_loss[g_best]), "best_params": g_params[g_best],
                  "best_material": material_of(study, g_params[g_best]),
                  "start_material": material_of(study, g_params[0]), "budget": conf.constraints.budget},
        "random": {"n": n_random, "best": float(r_loss[r_best]), "best_index": r_best, "best_params": rnd["params"][r_best],
                   "best_material": rnd["material"][r_best], "failed": int(np.sum(np.asarray(rnd["status"]) != 0)),
                   "expected_best_at_iteration_budget": [expected_best_of(r_loss, k) for k in k_at],
                   "fraction_below_0.7": float(np.mean(r_loss <= 0.7)), "wall_s": rnd["wall_s"]},
        "confirm": {"spacing": conf_res["spacing"], "seed": conf_res["seed"], "impulse": ci,
                    "gradient_ratio": ci["gradient_best"] / ci["start"], "random_ratio": ci["random_best"] / ci["start"],
                    "status": conf_res["status"], "wall_s": conf_res["wall_s"]},
    }
    (out / "results.json").write_text(json.dumps(res, indent=2))
    figure(study, res, g_loss, r_loss, per_it, m, cands, out / "equal_budget.png")
    s = res["study"]
    print(f"\nstart: impulse {imp0:.3f} N s, material {s['start_material']:.5f} m^2 (budget {s['budget']})")
    print(f"gradient: best loss {s['best_loss']:.3f} at iteration {g_best} ({(g_best + 1) * per_it + m} forward rollouts), "
          f"material {s['best_material']:.5f}, params {s['best_params']}")
    print(f"random search: {n_random} designs ({n_random * m} rollouts): best {res['random']['best']:.3f}, "
          f"params {res['random']['best_params']}; {res['random']['failed']} unclean")
    for i in sorted({0, 2, 5, len(g_loss) - 1}):      # a set: a short study has no duplicate lines
        if i < len(g_loss):
            print(f"  budget of {i + 1} iterations ({k_at[i]} random designs): gradient best {np.min(g_loss[:i + 1]):.3f}, "
                  f"random expected best {res['random']['expected_best_at_iteration_budget'][i]:.3f}")
    print(f"confirmation (spacing {conf_res['spacing']}, seed {conf_res['seed']}): " +
          ", ".join(f"{k} {v:.3f} N s" for k, v in ci.items()) +
          f"; gradient best / start {res['confirm']['gradient_ratio']:.3f}, random best / start {res['confirm']['random_ratio']:.3f}")


def figure(study, res, g_loss, r_loss, per_it, m, cands, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 4.2))
    x_g = m + per_it * np.arange(1, len(g_loss) + 1)
    a.step(x_g, np.minimum.accumulate(g_loss), where="post", label="gradient (Adam on smoothed central differences)", lw=2)
    r_best = np.minimum.accumulate(r_loss)
    x_r = m + m * np.arange(1, r_loss.size + 1)
    a.step(x_r, r_best, where="post", label="random search (one sequence)", lw=1.5)
    k = np.arange(1, r_loss.size + 1)
    a.plot(m + m * k, [expected_best_of(r_loss, int(j)) for j in k], "--",
           label="random search, expected best of k")
    a.axhline(0.7, color="0.5", lw=0.8, ls=":")
    a.text(x_r[-1], 0.71, "30 % cut", ha="right", va="bottom", fontsize=8, color="0.4")
    a.set_xlabel("forward rollouts (each ensemble member counts one)")
    a.set_ylabel("protected run-up impulse / starting design's")
    a.set_ylim(bottom=0)
    a.legend(fontsize=8)
    a.set_title("best design so far, d/dx = 5")
    xs = np.linspace(0.5, 2.0, 200)
    b.fill_between(xs, 0, np.maximum(0.25 * (xs - 1.2), 0), color="0.75", label="beach")
    b.axhline(0.1, color="tab:blue", lw=0.8, label="still water")
    for name, style in (("start", "k--"), ("gradient_best", "C0-"), ("random_best", "C1-")):
        sec = section(study, cands[name])
        sec = np.vstack([sec, sec[:1]])
        imp = res["confirm"]["impulse"][name] / res["confirm"]["impulse"]["start"]
        b.plot(sec[:, 0], np.maximum(sec[:, 1], 0), style, label=f"{name.replace('_', ' ')}: {imp:.2f} at d/dx 10")
    b.axvspan(1.6, 2.0, color="tab:red", alpha=0.08, label="protected stretch")
    b.set_xlim(0.5, 2.0)
    b.set_ylim(0, 0.2)
    b.set_aspect("auto")
    b.set_xlabel("x (m)")
    b.set_ylabel("z (m)")
    b.legend(fontsize=8, loc="upper left")
    b.set_title("designs at equal section area (impulse / start, confirmation run)")
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


if __name__ == "__main__":
    main()
