"""Does the main job resolve what it measures?  ``tsunami_shore_2d`` (the scene of ``make
demo``) at its spacing and at half of it, each with its breakwater and its still-water
companion, one member each: the wave's height in particles where it meets the breakwater,
the run-up, and the dynamic loads on the shore and the building, with the fine/coarse ratios.

    python -m experiments.main_job.run [--factor 2] [--out experiments/main_job/out]

Prints a table and writes ``convergence.json`` (figures in docs/main-job.md)."""
from __future__ import annotations

import argparse
import json
import platform
import time
from datetime import date
from pathlib import Path

import numpy as np

from sphjax.observers.impulse import part_loads
from sphjax.observers.inundation import limits
from sphjax.post.recorders import surface_elevation
from sphjax.runner import run
from sphjax.scene import load_scene

SCENE = "tsunami_shore_2d"


def wave_height(result, x_probe: float = 0.62) -> float:
    """Largest surface elevation at ``x_probe`` (the breakwater's seaward toe) over the run, m."""
    s = result.scene
    fr = result.frames
    vol = result.scene.mass / fr["density"]
    eta = surface_elevation(fr["position"], s.spacing, np.array([x_probe]), level=0.1, volume=vol,
                            width=2 * s.spacing)
    return float(np.nanmax(eta))


def one(spacing: float | None) -> dict:
    over = [] if spacing is None else [f"particles.spacing={spacing}"]
    scene = load_scene(SCENE, over)
    t0 = time.perf_counter()
    res = run(scene, progress=True)
    wall = time.perf_counter() - t0
    loads = part_loads(res.scene, res.records)
    lim = limits(res.scene, res.observations["inundation"])
    h = wave_height(res)
    return {"spacing": res.scene.spacing, "particles": res.scene.n_particles, "wall_s": wall,
            "wave_height_m": h, "wave_height_dx": h / res.scene.spacing,
            "run_up_m": lim["run_up"], "inundation_limit_m": lim["inundation_limit"],
            "beach_dynamic_impulse": loads["beach"]["dynamic_impulse"],
            "beach_onshore_impulse": loads["beach"]["onshore_impulse"],
            "building_impulse": loads["building"]["dynamic_impulse"],
            "building_peak_force": loads["building"]["peak_dynamic_force"],
            "breakwater_dynamic_impulse": loads["breakwater"]["dynamic_impulse"],
            "ended": res.stats.get("stopped") or f"t_end {res.scene.config.solver.t_end}"}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--factor", type=float, default=2.0, help="refinement factor of the fine run (default 2)")
    ap.add_argument("--out", default="experiments/main_job/out")
    args = ap.parse_args(argv)
    coarse = one(None)
    fine = one(coarse["spacing"] / args.factor)
    keys = [k for k in coarse if isinstance(coarse[k], float) and k not in ("spacing",)]
    print(f"{'quantity':<28}{'coarse':>12}{'fine':>12}{'fine/coarse':>13}")
    for k in ["spacing", "particles"] + keys:
        c, f = coarse[k], fine[k]
        print(f"{k:<28}{c:12.4g}{f:12.4g}{(f / c if c else float('nan')):13.3f}")
    print(f"ended: coarse {coarse['ended']}; fine {fine['ended']}")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "convergence.json").write_text(json.dumps(
        {"date": date.today().isoformat(), "machine": f"{platform.node()} {platform.processor() or platform.machine()}",
         "coarse": coarse, "fine": fine}, indent=2) + "\n")


if __name__ == "__main__":
    main()
