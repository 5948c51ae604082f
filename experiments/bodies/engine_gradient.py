"""Reverse mode through the rigid-body engine's contacts against central differences.

The engine alone, float64: a box 0.1 m x 0.04 m thrown down (1 m/s) and sideways (0.3 m/s)
2 cm above the floor lands and slides over ``--steps`` steps.  Prints the reverse-mode
derivative of where it ends along x with respect to a sideways force on it (through every
step's NEWTON_ITERATIONS unrolled solves of MJX's contact solver) beside central differences.
Its compile takes about a minute on the project's 2-core CPU, so it is an experiment rather
than a test (docs/bodies.md quotes its figure).

    python experiments/bodies/engine_gradient.py --steps 120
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
from sphjax.bodies import rigid_bodies_for
from sphjax.bodies.engine import NEWTON_ITERATIONS

OUT = Path(__file__).resolve().parent / "out"


def scene_dict():
    return {"name": "engine_gradient", "dim": 2, "dtype": "float64",
            "domain": {"lower": [0.0, 0.0], "upper": [0.6, 0.3]},
            "fluid": [{"region": {"type": "box", "lower": [0.0, 0.0], "upper": [0.05, 0.05]},
                       "initial": {"type": "hydrostatic"}}],
            "bodies": [{"name": "a", "shape": {"type": "box", "lower": [0.1, 0.02], "upper": [0.2, 0.06]},
                        "density": 500.0, "velocity": [0.3, -1.0]}],
            "particles": {"spacing": 0.01, "hdx": 2.0}, "kernels": {"default": "wendland_c2"},
            "effects": ["gravity", "pressure", "walls", "bodies"], "gravity": [0.0, -9.81],
            "solver": {"t_end": 0.1, "frame_interval": 0.05, "dt_factor": 0.25}}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=120)
    ap.add_argument("--eps", type=float, default=1e-4, help="central-difference step, N per m")
    args = ap.parse_args(argv)
    sphjax.xla.enable_dtype("float64")
    scene = sphjax.build_scene(sphjax.parse_config(scene_dict()))
    bodies = rigid_bodies_for(scene)
    s0 = jax.tree.map(jnp.asarray, bodies.init_state(np.float64))

    def final_x(push):
        s = {**s0, "force": s0["force"].at[0, 0].set(push)}
        s = jax.lax.scan(lambda s, _: (bodies.advance(s, 0.0), None), s, None, length=args.steps)[0]
        return bodies.poses(s)["a"]["origin"][0], s["peak_contact_force"][0]

    t0 = time.perf_counter()
    grad, peak = jax.jit(jax.grad(final_x, has_aux=True))(0.5)
    t_grad = time.perf_counter() - t0
    f = jax.jit(final_x)
    fd = (float(f(0.5 + args.eps)[0]) - float(f(0.5 - args.eps)[0])) / (2 * args.eps)
    rel = abs(float(grad) / fd - 1.0)
    print(f"{args.steps} steps of {scene.dt:.4g} s, {NEWTON_ITERATIONS} Newton iterations a step; peak contact "
          f"{float(peak):.4g} N/m (it landed)")
    print(f"reverse mode {float(grad):.12e}, central differences {fd:.12e}: {rel:.2g} relative "
          f"(compile and run of the gradient {t_grad:.0f} s)")
    OUT.mkdir(exist_ok=True)
    meta = {"command": f"python experiments/bodies/engine_gradient.py --steps {args.steps}",
            "date": time.strftime("%Y-%m-%d"), "jax": jax.__version__}
    (OUT / "engine_gradient.json").write_text(json.dumps(
        {"meta": meta, "steps": args.steps, "newton_iterations": NEWTON_ITERATIONS, "reverse_mode": float(grad),
         "central_differences": fd, "relative_difference": rel, "peak_contact_force": float(peak)}, indent=1))


if __name__ == "__main__":
    main()
