"""The contact force by part against MJX's own constraint force.

The engine alone, float64, 2D: two boxes sent down on the floor (one five times stiffer), a
box lying on the floor with a heavier one dropped on it, a box sliding along the floor under
the stiff one, and a bar hinged at its bottom-left corner resting its right end on a ledge.
Each engine step the contact force on each body from each part (``RigidBodies.part_forces``:
each contact's own force, its friction pyramid decoded in the contact frame) is summed over
the parts and compared, along each body's free translations, with MJX's constraint force on
those degrees of freedom (``qfrc_constraint``: the contacts' J^T f). Prints the largest
difference over the run, and the hinged bar's force from the ledge against its moment
balance (m g x_c / x, x between the ledge's edge and the bar's end).

    python experiments/bodies/contact_by_part.py --steps 3000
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
from sphjax.bodies.engine import engine_step

OUT = Path(__file__).resolve().parent / "out"


def box(name, lower, upper, **kw):
    return {"name": name, "shape": {"type": "box", "lower": lower, "upper": upper}, "density": 500.0, **kw}


def scene_dict():
    return {"name": "contact_by_part", "dim": 2, "dtype": "float64",
            "domain": {"lower": [0.0, 0.0], "upper": [0.6, 0.3]},
            "fluid": [{"region": {"type": "box", "lower": [0.0, 0.0], "upper": [0.05, 0.05]},
                       "initial": {"type": "hydrostatic"}}],
            "solids": [{"name": "ledge", "shape": {"type": "box", "lower": [0.12, 0.15], "upper": [0.2, 0.2]}}],
            "bodies": [box("soft", [0.1, 0.06], [0.2, 0.1], velocity=[0.0, -1.0], free=["y"]),
                       box("hard", [0.4, 0.06], [0.5, 0.1], velocity=[0.0, -1.0], free=["y"],
                           contact={"time_constant": 0.004}),
                       box("base", [0.22, 0.0], [0.36, 0.03], free=["y"]),
                       {**box("top", [0.25, 0.04], [0.33, 0.07], free=["y"]), "density": 800.0},
                       box("slider", [0.45, 0.0], [0.55, 0.04], velocity=[0.5, 0.0]),
                       box("gate", [0.0, 0.2], [0.15, 0.22], hinge={"point": [0.0, 0.2]})],
            "particles": {"spacing": 0.01, "hdx": 2.0}, "kernels": {"default": "wendland_c2"},
            "effects": ["gravity", "pressure", "walls", "bodies"], "gravity": [0.0, -9.81],
            "solver": {"t_end": 1.0, "frame_interval": 0.05, "dt_factor": 0.25}}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=3000)
    args = ap.parse_args(argv)
    sphjax.xla.enable_dtype("float64")
    scene = sphjax.build_scene(sphjax.parse_config(scene_dict()))
    bodies = rigid_bodies_for(scene)
    state = jax.tree.map(jnp.asarray, bodies.init_state(np.float64))
    free = [(k, ax, iv) for k, lay in enumerate(bodies.layouts) for ax, _, iv in lay.translation]

    @jax.jit
    def run(s):
        def one(s, _):
            d = bodies.data0.replace(qpos=s["qpos"], qvel=s["qvel"], qacc_warmstart=s["qacc_warmstart"])
            d = engine_step(bodies.mjx_model, d)
            parts = bodies.part_forces(d, jnp.float64)
            total = jnp.sum(parts, axis=1)
            mine = jnp.stack([total[k, ax] for k, ax, _ in free])
            theirs = jnp.stack([d.qfrc_constraint[iv] for _, _, iv in free])
            s = {**s, "qpos": d.qpos, "qvel": d.qvel, "qacc_warmstart": d.qacc_warmstart}
            return s, (jnp.max(jnp.abs(mine - theirs)), jnp.max(jnp.abs(theirs)))
        return jax.lax.scan(one, s, None, length=args.steps)

    t0 = time.perf_counter()
    state, (diff, size) = run(state)
    wall = time.perf_counter() - t0
    d = bodies.data0.replace(qpos=state["qpos"], qvel=state["qvel"], qacc_warmstart=state["qacc_warmstart"])
    parts = np.asarray(bodies.part_forces(engine_step(bodies.mjx_model, d), jnp.float64))
    names, part_names = [lay.name for lay in bodies.layouts], [n for n, _ in bodies.parts]
    gate = names.index("gate")
    mg = 9.81 * float(bodies.masses()[gate])
    lift = parts[gate, part_names.index("ledge")] / mg
    worst, peak = float(np.max(diff)), float(np.max(size))
    print(f"{args.steps} engine steps of {scene.dt:.3g} s ({wall:.0f} s with the compile): largest |sum of the "
          f"parts - MJX's constraint force| on a free translation {worst:.3g} N/m (largest constraint force "
          f"{peak:.4g} N/m)")
    print(f"hinged gate held up by the ledge with {lift[1]:.4f} m g (sideways {lift[0]:.2g} m g); its moment "
          f"balance gives 0.5 to 0.625 m g (the contact's centre between the ledge's edge and the bar's end)")
    OUT.mkdir(exist_ok=True)
    meta = {"command": f"python experiments/bodies/contact_by_part.py --steps {args.steps}",
            "date": time.strftime("%Y-%m-%d"), "jax": jax.__version__}
    (OUT / "contact_by_part.json").write_text(json.dumps(
        {"meta": meta, "steps": args.steps, "largest_difference_n_per_m": worst, "largest_constraint_force_n_per_m": peak,
         "gate_lift_over_weight": float(lift[1]), "wall_s": wall}, indent=1))


if __name__ == "__main__":
    main()
