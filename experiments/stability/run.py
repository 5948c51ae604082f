"""Hard stability cases of issue 5 at full size; prints the measured criteria of each.

The CI versions (tests/stability/) run the same scenes, from experiments/stability/cases.py, reduced:
  case              CI size                         full size (this script)
  violent_impact    a/dx = 10, tau = 8               a/dx = 40, tau = 8
  still_water       H/dx = 10, 20 s                  H/dx = 50, 20 s (~100k steps, the slowest)
  dry_runup         a/dx = 10, tau = 10              a/dx = 40, tau = 10
  thin_breakwater   a/dx = 10, tau = 8               a/dx = 40, tau = 8
  box_corner_3d     a/dx = 6, tau = 6                a/dx = 20, tau = 6
  jet               dx = 4 mm, 30 ms, 0.9 dt_limit   dx = 1 mm, 30 ms, 0.9 dt_limit
  gradients         a/dx = 10, 2,000 steps           a/dx = 20, 2,000 steps (obstacle: 2,000 after contact)
The float32 run of 100k steps is experiments/stability/float32_long.py.

Usage:  python experiments/stability/run.py [CASE ...] [--ci]   (--ci: the CI sizes)
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))     # the repository root: experiments.*

from experiments.stability import cases as st  # noqa: E402

FULL = {
    "violent_impact": lambda: st.violent_impact(a_dx=40.0, tau_end=8.0),
    "still_water": lambda: st.still_water(depth_dx=50.0, t_end=20.0),
    "dry_runup": lambda: st.dry_runup(a_dx=40.0, tau_end=10.0),
    "thin_breakwater": lambda: st.thin_breakwater(a_dx=40.0, tau_end=8.0, frames=1600),
    "box_corner_3d": lambda: st.box_corner_3d(a_dx=20.0, tau_end=6.0),
    "jet": lambda: st.jet(spacing=0.001, t_end=0.03, dt_fraction=0.9),
}
CI = {
    "violent_impact": lambda: st.violent_impact(a_dx=10.0, tau_end=8.0),
    "still_water": lambda: st.still_water(depth_dx=10.0, t_end=20.0),
    "dry_runup": lambda: st.dry_runup(a_dx=10.0, tau_end=10.0),
    "thin_breakwater": lambda: st.thin_breakwater(a_dx=10.0, tau_end=8.0),
    "box_corner_3d": lambda: st.box_corner_3d(a_dx=6.0, tau_end=6.0),
    "jet": lambda: st.jet(spacing=0.004, t_end=0.03, dt_fraction=0.9),
}
H_DAM = 2 * st.A


def criteria(case: str, m: dict) -> dict:
    """The case's measured criteria (what its test asserts), as name -> (value, bound)."""
    e = m["kinetic"] + m["potential"]
    out = {"energy rise / E(0)": (float((e.max() - e[0]) / e[0]), 0.01),
           "max speed, m/s": (float(m["max_speed"].max()), None)}
    dx = float(m["spacing"])
    if case == "violent_impact":
        out["max speed, m/s"] = (float(m["max_speed"].max()), 2 * np.sqrt(2 * st.G * H_DAM))
    elif case == "still_water":
        out["max |u| / sqrt(gH)"] = (float(m["max_speed"].max() / np.sqrt(st.G)), 0.01)
        out["surface span / dx"] = (float(m["surface_span"].max() / dx), 1.0)
        out.pop("energy rise / E(0)")
    elif case == "dry_runup":
        bound = 3 * H_DAM          # H + v^2 / 2g with v = 2 sqrt(gH), Ritter's front speed
        out["run-up / H"] = (float(m["runup"]) / H_DAM, bound / H_DAM)
        out["bore speed at the toe, m/s"] = (float(m["bore_speed"]), 2 * np.sqrt(st.G * H_DAM))
        out["min distance to slope / dx"] = (float(m["slope_distance_min"]) / dx, 0.0)
    elif case == "thin_breakwater":
        out["plate thickness / h"] = (float(m["thickness"]) / float(m["h"]), 0.5)
        out["crossings over the crest"] = (int(m["crossings"]), None)
        out["lowest crossing above crest / dx"] = ((float(m["lowest_crossing"]) - st.BREAKWATER_TOP) / dx, -1.0)
    elif case == "box_corner_3d":
        out["min wall distance / dx"] = (float(m["min_wall_distance"]) / dx, 0.0)
    elif case == "jet":
        out["dt / dt_limit"] = (float(m["dt"]) / float(m["dt_limit"]), 0.9)
        out["max speed, m/s"] = (float(m["max_speed"].max()), st.JET_SPEED_BOUND)
    return out


def run_case(case: str, ci: bool):
    scene = (CI if ci else FULL)[case]()
    print(f"== {case}: {scene.n_particles} particles, dx = {scene.spacing:.4g} m, dt = {scene.dt:.4g} s "
          f"({scene.dt / scene.dt_limit:.2f} dt_limit), {scene.n_frames * scene.steps_per_frame} steps", flush=True)
    t0 = time.perf_counter()
    m = st.measure(case, st.run_checked(scene))
    print(f"   run {m['wall_time']:.1f} s, compile {m['compile_time']:.1f} s, total {time.perf_counter() - t0:.1f} s, "
          f"{m['reallocations']} re-allocations")
    print(f"   status: {m['error'] or 'clean'}; reached t = {m['end_time']:.5g} of {m['t_expected']:.5g} s; "
          f"non-finite {m['nonfinite']}, outside {m['outside']}, min solid distance "
          f"{m['min_solid_distance'] / scene.spacing:.3g} dx, masses equal {m['mass_equal']}, "
          f"count constant {m['count_constant']}")
    for name, (value, bound) in criteria(case, m).items():
        print(f"   {name:36s} {value:10.4g}" + ("" if bound is None else f"   (bound {bound:.4g})"))


def run_gradients(ci: bool):
    a_dx = 10.0 if ci else 20.0
    steps, norms, cx, seconds = st.gradient_growth(st.obstacle_dam_break(a_dx=a_dx), 250, 8)
    print(f"== gradients: a/dx = {a_dx:g}, {seconds:.1f} s with compile; steps {steps.tolist()}")
    for name, v in norms.items():
        print(f"   |d cx / d {name}|: " + ", ".join(f"{x:.4g}" for x in v))
    g = norms[".gravity"]                  # the leaf path of Params.gravity
    print("   gravity-gradient growth per doubling (bound 8):",
          ", ".join(f"{g[2 * k - 1] / g[k - 1]:.3g}" for k in (1, 2, 4)))
    # the obstacle acts from the bore's arrival: judged in the steps since then (2,000 of them
    # at full size, where the bore arrives later in steps; to step 2,000 in CI, as the test)
    n_c, elapsed, norms, seconds = st.contact_gradient_growth(
        st.obstacle_dam_break(a_dx=a_dx), "obstacle", 2000 if ci else 4000, 8, steps_after=None if ci else 2000)
    print(f"== obstacle gradients: contact at step {n_c}, {seconds:.1f} s with compile; "
          f"steps since contact {elapsed.tolist()}")
    for name, v in norms.items():
        if "obstacle" in name:
            print(f"   |d cx / d {name}|: " + ", ".join(f"{x:.4g}" for x in v)
                  + f"; growth per doubling (bound 8): {v[3] / v[1]:.3g}, {v[7] / v[3]:.3g}")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("cases", nargs="*", default=list(FULL) + ["gradients"])
    ap.add_argument("--ci", action="store_true", help="run the CI sizes instead")
    args = ap.parse_args()
    for case in args.cases:
        run_gradients(args.ci) if case == "gradients" else run_case(case, args.ci)


if __name__ == "__main__":
    main()
