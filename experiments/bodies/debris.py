"""Debris on the coast: the bundled configs/debris_2d.yaml (a dam-break bore picks up a
container resting on the bed and carries it against a seawall on a 1:5 beach), with and
without the seawall.  Prints, for each, where the container went and came to rest, the
water's largest force on it and the largest contact force on it (the impact) with its
time; draws four snapshots, the trajectories and the forces (debris.png) and an animation
of the run with the seawall (debris.gif).

Usage:  python experiments/bodies/debris.py [--t-end 4.0] [--no-compare]
Writes experiments/bodies/out/debris.json, debris.png and debris.gif.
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

ROOT = Path(__file__).resolve().parents[2]
OUT = Path(__file__).resolve().parent / "out"
CONFIG = ROOT / "configs" / "debris_2d.yaml"


def box_outline(origin, rotation, half):
    corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1], [-1, -1]], float) * half
    return origin + corners @ rotation.T


def by_part(scene, f) -> dict:
    """The container's peak contact force from each part it touched, with its time (every step)."""
    from sphjax.bodies.mjcf import contact_parts
    peak = np.asarray(f["body_peak_part_contact_force"], float)[-1, 0]
    when = np.asarray(f["body_peak_part_contact_time"], float)[-1, 0]
    return {name: {"peak_n_per_m": float(peak[j]), "time_s": float(when[j])}
            for j, name in enumerate(contact_parts(scene)) if peak[j] > 0}


def run(overrides: list[str]) -> dict:
    scene = sphjax.load_scene(CONFIG, overrides)
    t0 = time.perf_counter()
    res = sphjax.run(scene, progress=False)
    wall = time.perf_counter() - t0
    f = res.frames
    t = np.asarray(f["time"])
    x = np.asarray(f["body_origin"])[:, 0]
    v = np.asarray(f["body_velocity"])[:, 0]
    force = np.linalg.norm(np.asarray(f["body_force"])[:, 0], axis=1)
    contact = np.linalg.norm(np.asarray(f["body_contact_force"])[:, 0], axis=1)
    j = int(np.argmax(force))
    moving = np.linalg.norm(v, axis=1) > 0.02
    rest = int(np.nonzero(moving)[0][-1] + 1) if moving.any() else 0
    return {"scene": scene, "frames": f, "wall_s": wall, "time": t, "position": x, "fluid_force": force,
            "contact_force": contact, "summary": {
                "final_position_m": x[-1].tolist(), "final_speed_m_s": float(np.linalg.norm(v[-1])),
                "at_rest_from_s": float(t[rest]) if rest < len(t) else None,
                "furthest_x_m": float(x[:, 0].max()),
                "peak_fluid_force_n_per_m": float(force[j]), "peak_fluid_force_time_s": float(t[j]),
                "peak_contact_force_n_per_m": float(np.asarray(f["body_peak_contact_force"])[-1, 0]),
                "peak_contact_time_s": float(np.asarray(f["body_peak_contact_time"])[-1, 0]),
                "peak_contact_by_part": by_part(scene, f),
                "wall_s": wall, "particles": scene.n_particles}}


def draw(cases: dict, path: Path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    main = cases["seawall"]
    f, scene = main["frames"], main["scene"]
    half = np.asarray(scene.config.bodies[0].shape.params()["half_size"])
    fig = plt.figure(figsize=(11, 7.5))
    times = [0.25, 0.41, 0.8, float(main["time"][-1])]
    xs = np.linspace(0, 2, 50)
    for k, tt in enumerate(times):
        ax = fig.add_subplot(3, 2, k + 1)
        i = int(np.argmin(np.abs(main["time"] - tt)))
        p = np.asarray(f["position"][i])
        speed = np.linalg.norm(np.asarray(f["velocity"][i]), axis=1)
        ax.scatter(p[:, 0], p[:, 1], c=speed, s=1.5, cmap="Blues", vmin=0, vmax=3)
        ax.fill_between(xs, 0, np.maximum(0.2 * (xs - 1.2), 0), color="0.6")
        ax.add_patch(plt.Rectangle((1.3, 0.0), 0.08, 0.2, color="0.3"))
        o = box_outline(np.asarray(f["body_origin"][i, 0]), np.asarray(f["body_rotation"][i, 0]), half)
        ax.fill(o[:, 0], o[:, 1], color="tab:orange")
        ax.set_xlim(0, 2)
        ax.set_ylim(0, 0.6)
        ax.set_aspect("equal")
        ax.set_title(f"t = {main['time'][i]:.2f} s", fontsize=9)
    ax = fig.add_subplot(3, 2, 5)
    for name, c in cases.items():
        ax.plot(c["position"][:, 0], c["position"][:, 1], label=name)
    ax.fill_between(xs, 0, np.maximum(0.2 * (xs - 1.2), 0), color="0.6")
    ax.add_patch(plt.Rectangle((1.3, 0.0), 0.08, 0.2, color="0.3", alpha=0.5))
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title("container's path (origin)", fontsize=9)
    ax.legend(fontsize=8)
    ax = fig.add_subplot(3, 2, 6)
    for name, c in cases.items():
        ax.plot(c["time"], c["contact_force"], label=f"{name}: contact (frame's last step)")
        ax.plot(c["time"], c["fluid_force"], ls="--", label=f"{name}: water")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("force on the container (N/m)")
    ax.set_yscale("symlog", linthresh=10)
    ax.legend(fontsize=7)
    s = main["summary"]
    fig.suptitle(f"debris_2d: peak contact {s['peak_contact_force_n_per_m']:.0f} N/m at t = {s['peak_contact_time_s']:.3f} s "
                 f"(every step); at t = {main['time'][-1]:.1f} s at x = {s['final_position_m'][0]:.2f} m", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def animate(case: dict, path: Path, every: int = 2):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation, PillowWriter
    f, scene = case["frames"], case["scene"]
    half = np.asarray(scene.config.bodies[0].shape.params()["half_size"])
    fig, ax = plt.subplots(figsize=(8, 2.9))
    xs = np.linspace(0, 2, 50)
    ax.fill_between(xs, 0, np.maximum(0.2 * (xs - 1.2), 0), color="0.6")
    ax.add_patch(plt.Rectangle((1.3, 0.0), 0.08, 0.2, color="0.3"))
    sc = ax.scatter(f["position"][0][:, 0], f["position"][0][:, 1], s=1.5, c="tab:blue")
    (body,) = ax.fill([0], [0], color="tab:orange")
    title = ax.set_title("")
    ax.set_xlim(0, 2)
    ax.set_ylim(0, 0.6)
    ax.set_aspect("equal")
    fig.tight_layout()

    def update(k):
        sc.set_offsets(f["position"][k])
        body.set_xy(box_outline(np.asarray(f["body_origin"][k, 0]), np.asarray(f["body_rotation"][k, 0]), half))
        title.set_text(f"debris_2d, t = {case['time'][k]:.2f} s")
        return sc, body, title
    anim = FuncAnimation(fig, update, frames=range(0, len(case["time"]), every), blit=False)
    anim.save(path, writer=PillowWriter(fps=20))
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--t-end", type=float, default=None)
    ap.add_argument("--no-compare", action="store_true", help="only the scene with the seawall")
    args = ap.parse_args(argv)
    extra = [f"solver.t_end={args.t_end!r}"] if args.t_end else []
    cases = {"seawall": run(extra)}
    if not args.no_compare:
        cases["no seawall"] = run(extra + ['solids=[{"name": "beach", "shape": {"type": "halfspace", '
                                           '"point": [1.2, 0.0], "normal": [-0.19611614, 0.98058068]}}]',
                                           "impulse.parts=[]"])
    for name, c in cases.items():
        s = c["summary"]
        print(f"{name:<11} container from {np.round(c['position'][0].astype(float), 3).tolist()} to {np.round(np.asarray(s['final_position_m'], float), 3).tolist()} m "
              f"(furthest x {s['furthest_x_m']:.3f} m; speed {s['final_speed_m_s']:.3f} m/s at the end); water's peak force "
              f"{s['peak_fluid_force_n_per_m']:.0f} N/m at {s['peak_fluid_force_time_s']:.2f} s; peak contact force "
              f"{s['peak_contact_force_n_per_m']:.0f} N/m at {s['peak_contact_time_s']:.3f} s; {s['wall_s']:.0f} s")
        print(f"{'':<11} its peak contact force by what it touched: " + "; ".join(
            f"{part} {p['peak_n_per_m']:.0f} N/m at {p['time_s']:.3f} s"
            for part, p in sorted(s["peak_contact_by_part"].items(), key=lambda kv: -kv[1]["peak_n_per_m"])))
    OUT.mkdir(exist_ok=True)
    meta = {"command": "python experiments/bodies/debris.py" + (f" --t-end {args.t_end}" if args.t_end else ""),
            "date": date.today().isoformat(), "machine": f"{platform.processor() or platform.machine()}, "
            f"{os.cpu_count()} cores", "jax": __import__("jax").__version__}
    (OUT / "debris.json").write_text(json.dumps({"meta": meta, "cases": {k: c["summary"] for k, c in cases.items()}},
                                                indent=1))
    draw(cases, OUT / "debris.png")
    animate(cases["seawall"], OUT / "debris.gif")
    print(f"wrote {OUT / 'debris.json'}, debris.png and debris.gif")


if __name__ == "__main__":
    main()
