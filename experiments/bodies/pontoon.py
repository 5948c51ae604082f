"""A moored floating breakwater: the bundled configs/moored_pontoon_2d.yaml (a solitary wave,
H/d = 0.2, passes a pontoon held by two pull-only mooring lines, one seaward and one
landward).  Prints the pontoon's largest surge, heave and roll, each line's tension before
the wave (its pretension, against k x stretch of the line's length at that pose) and its
peak with the time, and the water's balance on the pontoon at rest before the wave (its
weight and the lines' pull against the water's force); draws the surface elevation at a
gauge seaward of the pontoon, the pontoon's motions and the line tensions (pontoon.png).

Usage:  python experiments/bodies/pontoon.py [--spacing 0.01] [--t-end 3.5]
Writes experiments/bodies/out/pontoon.json and pontoon.png.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import time
from datetime import date
from pathlib import Path

import numpy as np

import sphjax
from sphjax.bodies.mjcf import mooring_length

ROOT = Path(__file__).resolve().parents[2]
OUT = Path(__file__).resolve().parent / "out"
CONFIG = ROOT / "configs" / "moored_pontoon_2d.yaml"
GAUGE_X = 3.0          # m, seaward of the pontoon (3.9-4.1 m)


def surface_at(position, x0: float, half: float) -> float:
    """The free surface's height at x0: the highest particle within x0 +- half."""
    near = np.abs(position[:, 0] - x0) < half
    return float(position[near, 1].max()) if near.any() else float("nan")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--spacing", type=float, default=None)
    ap.add_argument("--t-end", type=float, default=None)
    args = ap.parse_args(argv)
    overrides = ([f"particles.spacing={args.spacing!r}"] if args.spacing else []) + (
        [f"solver.t_end={args.t_end!r}"] if args.t_end else [])
    scene = sphjax.load_scene(CONFIG, overrides)
    t0 = time.perf_counter()
    res = sphjax.run(scene, progress=True)
    wall = time.perf_counter() - t0
    if res.error:
        raise SystemExit(f"the run stopped: {res.error}")
    f = res.frames
    t = np.asarray(f["time"], float)
    o = np.asarray(f["body_origin"], float)[:, 0]
    angle = np.degrees(np.asarray(f["body_angle"], float)[:, 0])
    tension = np.asarray(f["mooring_tension"], float)
    body = scene.config.bodies[0]
    c0 = np.asarray(body.shape.params()["center"], float)
    level = scene.config.fluid[0].region.level
    dx = scene.spacing
    eta = np.array([surface_at(np.asarray(p), GAUGE_X, dx) for p in f["position"]]) + 0.5 * dx - level
    # before the wave: the frames until the gauge has risen by a tenth of the wave height
    height = scene.config.fluid[0].initial.height
    arrive = int(np.argmax(eta > 0.1 * height)) if (eta > 0.1 * height).any() else len(t)
    calm = slice(max(1, arrive // 2), max(2, arrive))
    weight = float(sphjax.build(scene).bodies.masses()[0]) * 9.81
    lines = []
    pull = np.zeros(2)
    for j, m in enumerate(body.moorings):
        fair = np.asarray(m.fairlead, float) - c0 + o[calm].mean(0)       # no roll before the wave
        span = fair - np.asarray(m.anchor, float)
        stretch = np.linalg.norm(span) - mooring_length(m)
        expected = m.stiffness * max(stretch, 0.0)
        pull -= expected * span / np.linalg.norm(span)
        k = int(np.argmax(tension[:, j]))
        # the engine's tension against k x stretch of the line at the pontoon's pose in that frame
        a = np.radians(angle[k])
        rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        fair_k = o[k] + rot @ (np.asarray(m.fairlead, float) - c0)
        geometric = m.stiffness * max(np.linalg.norm(fair_k - np.asarray(m.anchor, float)) - mooring_length(m), 0.0)
        lines.append({"line": f"{body.name}.{j}", "pretension_n_per_m": float(tension[calm, j].mean()),
                      "k_stretch_at_largest_frame_n_per_m": float(geometric),
                      "k_stretch_n_per_m": float(expected),
                      "peak_tension_n_per_m": float(np.asarray(f["mooring_peak_tension"])[-1, j]),
                      "peak_tension_time_s": float(np.asarray(f["mooring_peak_time"])[-1, j]),
                      "largest_frame_tension_n_per_m": float(tension[k, j]), "at_frame_s": float(t[k])})
    water = np.asarray(f["body_force"], float)[calm, 0].mean(0)
    summary = {
        "particles": scene.n_particles, "spacing_m": dx, "wall_s": wall,
        "wave_height_at_gauge_m": float(np.nanmax(eta)), "wave_arrives_at_gauge_s": float(t[min(arrive, len(t) - 1)]),
        "surge_max_m": float((o[:, 0] - c0[0]).max()), "surge_min_m": float((o[:, 0] - c0[0]).min()),
        "heave_max_m": float((o[:, 1] - c0[1]).max()), "heave_min_m": float((o[:, 1] - c0[1]).min()),
        "roll_max_deg": float(np.abs(angle).max()),
        "at_rest_before_wave": {"heave_m": float(o[calm, 1].mean() - c0[1]), "water_force_n_per_m": water.tolist(),
                                "weight_n_per_m": weight, "lines_pull_n_per_m": pull.tolist(),
                                "balance_n_per_m": (water + pull + np.array([0.0, -weight])).tolist()},
        "lines": lines}
    print(f"moored_pontoon_2d: {scene.n_particles} particles (dx = {dx:g} m), {wall:.0f} s")
    print(f"wave at the gauge x = {GAUGE_X} m: {summary['wave_height_at_gauge_m']:.4f} m (H = {height} m)")
    print(f"pontoon: surge {summary['surge_min_m']:+.4f} .. {summary['surge_max_m']:+.4f} m, heave "
          f"{summary['heave_min_m']:+.4f} .. {summary['heave_max_m']:+.4f} m, roll up to {summary['roll_max_deg']:.2f} deg")
    rest = summary["at_rest_before_wave"]
    print(f"before the wave: heave {rest['heave_m']:+.4f} m; water {np.round(water, 2).tolist()} N/m, weight "
          f"{weight:.2f} N/m, lines {np.round(pull, 2).tolist()} N/m: sum {np.round(rest['balance_n_per_m'], 2).tolist()} N/m")
    for ln in lines:
        print(f"line {ln['line']}: pretension {ln['pretension_n_per_m']:.3f} N/m (k x stretch {ln['k_stretch_n_per_m']:.3f}); "
              f"peak {ln['peak_tension_n_per_m']:.3f} N/m at t = {ln['peak_tension_time_s']:.3f} s (every step); "
              f"largest in a frame {ln['largest_frame_tension_n_per_m']:.3f} N/m at {ln['at_frame_s']:.2f} s against "
              f"k x stretch at that pose {ln['k_stretch_at_largest_frame_n_per_m']:.3f}")
    OUT.mkdir(exist_ok=True)
    cmd = "python experiments/bodies/pontoon.py" + "".join(f" --{k.replace('_', '-')} {v}" for k, v in
                                                            (("spacing", args.spacing), ("t_end", args.t_end)) if v)
    meta = {"command": cmd, "date": date.today().isoformat(),
            "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores",
            "jax": __import__("jax").__version__}
    (OUT / "pontoon.json").write_text(json.dumps({"meta": meta, "summary": summary}, indent=1))

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(4, 1, figsize=(8, 9), sharex=True, constrained_layout=True)
    axes[0].plot(t, eta * 100, color="tab:blue")
    axes[0].set_ylabel(f"surface at x = {GAUGE_X} m\n(cm above still water)")
    axes[1].plot(t, (o[:, 0] - c0[0]) * 100, label="surge")
    axes[1].plot(t, (o[:, 1] - c0[1]) * 100, label="heave")
    axes[1].set_ylabel("pontoon (cm)")
    axes[1].legend(fontsize=8)
    axes[2].plot(t, angle, color="tab:green")
    axes[2].set_ylabel("roll (deg, ccw)")
    for j, ln in enumerate(lines):
        axes[3].plot(t, tension[:, j], label=f"line {ln['line']} ({'seaward' if j == 0 else 'landward'})")
    axes[3].set_ylabel("tension (N/m)\n(frame's last step)")
    axes[3].set_xlabel("t (s)")
    axes[3].legend(fontsize=8)
    fig.suptitle(f"moored_pontoon_2d, dx = {dx:g} m: peak tensions "
                 + ", ".join(f"{ln['peak_tension_n_per_m']:.1f} N/m at {ln['peak_tension_time_s']:.2f} s" for ln in lines),
                 fontsize=10)
    fig.savefig(OUT / "pontoon.png", dpi=110)
    plt.close(fig)
    print(f"wrote {OUT / 'pontoon.json'} and pontoon.png")


if __name__ == "__main__":
    main()
