"""Does the reverse-mode design gradient agree with converged central differences in the
masked mode (``design.loss_fn(scene, structure=...)``: fluid filled as if the structure
were absent, displaced particles removed through their masses) as it does in the plain
mode (the structure in the scene, the fluid filled around it)?

The scene is tests/test_design.py's ``wave_dict()`` (a solitary wave over a submerged
mound, float64, 630 particles, allow_tension true), cut to ``--t-end`` seconds (0.1 s is
215 steps, 0.05 s 107).  For each mode and horizon it prints the reverse-mode gradient
of the shore impulse in (center, crest_height, crest_width) and central differences at
several steps ``--eps`` (m), with the relative difference to the smallest step and the
two one-sided differences at it (they part where the loss has a kink).  ``--center``,
``--crest-height``, ``--crest-width`` move the mound (the defaults put its vertices'
normal rays through lattice points: a kink at that design in both modes).

Measured (215 steps): at the default design the one-sided centre derivatives are 1.533
and 1.767 (masked) and -72.08, -71.83 (plain), the same kink, and reverse mode gives one
side; at --center 0.3833 --crest-height 0.0613 --crest-width 0.0217 reverse mode and
central differences at 1e-7 m agree to 1e-4 in both modes, while masked-mode differences
at 3e-6 and 1e-5 m are 2x off (the masked loss is rough on micrometre scales).

``--laws`` picks the equation of state's treatment of tension: ``tension`` (the smooth law,
``eos.allow_tension: true``) or ``hard`` (the design scenes' no-tension clamp and floor).
Measured 2026-12-24 (215 steps, the off-lattice design below, ``--laws hard``): reverse mode
and central differences at 1e-7 m agree to 0.00 % (plain) and 0.01 % (masked): the clamp's
kinks do not spoil the derivative at this step.

Run: python experiments/design/masked_gradient_check.py [--t-end 0.05 0.1]
     [--modes plain masked] [--eps 1e-5 3e-6 1e-6 1e-7] [--center 0.38] [--laws tension hard 1]
     [--tag TAG]
Writes experiments/design/out/masked_gradient_check[_TAG].json.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import numpy as np  # noqa: E402

import sphjax  # noqa: E402
from sphjax import design  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
NAMES = ("center", "crest_height", "crest_width")


def wave_dict(t_end=0.1, tension=True, **mound):
    """tests/test_design.py's wave_dict() (float64, spacing 0.01 m, allow_tension unless
    ``tension`` is False), with the mound's shape entries replaced by ``mound``."""
    shape = {"type": "mound", "center": [0.38], "base": -0.01, "crest_height": 0.06, "crest_width": 0.02,
             "slope": 1.0, **mound}
    return {"name": "fd_wave", "dim": 2, "dtype": "float64",
            "domain": {"lower": [0, 0], "upper": [0.6, 0.2]},
            "fluid": [{"region": {"type": "water", "level": 0.1}, "lattice": "square",
                       "initial": {"type": "solitary_wave", "height": 0.02, "crest": 0.12, "depth": 0.1}}],
            "solids": [{"name": "breakwater", "shape": shape}],
            "particles": {"spacing": 0.01, "hdx": 1.3}, "kernels": {"default": "wendland_c2"},
            "eos": {"max_speed": 1.0, "allow_tension": tension},
            "effects": ["gravity", "pressure", "viscosity.artificial", "density_diffusion.molteni", "walls", "impulse"],
            "gravity": [0, -9.81], "impulse": {"shore": "domain.upper.0"},
            "solver": {"t_end": t_end, "frame_interval": t_end / 5, "dt_factor": 0.4}}


def check(t_end, mode, eps_list, mound, law="tension"):
    scene = sphjax.build_scene(sphjax.parse_config(wave_dict(t_end, law == "tension", **mound)))
    f = design.loss_fn(scene, structure="breakwater" if mode == "masked" else None)
    p0 = scene.initial_params()
    v0 = {k: p0.solids["breakwater"][k] for k in NAMES}
    loss = lambda v: f(design.with_variables(p0, "breakwater", v))
    t0 = time.perf_counter()
    value, grad = sphjax.jit(jax.value_and_grad(loss))(v0)
    t_ad = time.perf_counter() - t0
    lj = sphjax.jit(loss)
    fd, one_sided = {k: {} for k in NAMES}, {}
    for k in NAMES:
        for eps in eps_list:
            up, down = float(lj({**v0, k: v0[k] + eps})), float(lj({**v0, k: v0[k] - eps}))
            fd[k][eps] = (up - down) / (2 * eps)
        # one-sided differences at the smallest step: they part where the loss has a kink
        one_sided[k] = ((float(value) - down) / eps, (up - float(value)) / eps)
    return {"t_end": t_end, "steps": scene.n_frames * scene.steps_per_frame, "mode": mode,
            "law": law, "n_particles": scene.n_particles, "loss": float(value), "reverse_s": t_ad,
            "reverse": {k: float(np.sum(grad[k])) for k in NAMES},
            "fd": {k: {f"{e:g}": v for e, v in fd[k].items()} for k in NAMES}, "one_sided": one_sided,
            "mound": mound}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--t-end", type=float, nargs="+", default=[0.05, 0.1])
    ap.add_argument("--modes", nargs="+", default=["plain", "masked"], choices=["plain", "masked"])
    ap.add_argument("--eps", type=float, nargs="+", default=[1e-5, 3e-6, 1e-6])
    ap.add_argument("--center", type=float, default=0.38, help="the mound's centre x, m")
    ap.add_argument("--crest-height", type=float, default=0.06, help="m")
    ap.add_argument("--crest-width", type=float, default=0.02, help="m")
    ap.add_argument("--laws", nargs="+", default=["tension"], choices=["tension", "hard"],
                    help="tension (eos.allow_tension true) or hard (the design scenes' no-tension clamp "
                         "p >= 0 and floor rho >= rho0)")
    ap.add_argument("--tag", default="")
    args = ap.parse_args(argv)
    args.eps = sorted(args.eps, reverse=True)
    rows = []
    mound = {"center": [args.center], "crest_height": args.crest_height, "crest_width": args.crest_width}
    print(f"mound {mound}")
    eh = " | ".join(f"FD {e:g}" for e in args.eps)
    e = f"{args.eps[-1]:g}"
    print(f"| law | mode | steps | variable | reverse mode | {eh} | rel. diff to FD {e} | one-sided {e} (-, +) |")
    print("|---" * (7 + len(args.eps)) + "|")
    for law, t_end, mode in ((a, b, c) for a in args.laws for b in args.t_end for c in args.modes):
        r = check(t_end, mode, args.eps, mound, law)
        rows.append(r)
        for k in NAMES:
            ad, fds = r["reverse"][k], r["fd"][k]
            ref = fds[f"{args.eps[-1]:g}"]
            cells = " | ".join(f"{fds[f'{e:g}']:.6g}" for e in args.eps)
            lo, hi = r["one_sided"][k]
            print(f"| {law} | {mode} | {r['steps']} | {k} | {ad:.6g} | {cells} | {(ad - ref) / abs(ref):+.2%} "
                  f"| {lo:.6g}, {hi:.6g} |", flush=True)
    out = ROOT / "experiments" / "design" / "out" / f"masked_gradient_check{'_' + args.tag if args.tag else ''}.json"
    out.write_text(json.dumps(rows, indent=2))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
