"""2D dam break against Martin & Moyce (1952) at full resolution: surge front (Table 2)
and residual column height at the back wall (Table 6), for several a/dx.

Prints the metrics of issue 2 (front mean/max relative error over T in [0.8, 3.3] with a
gate shift fitted within |shift| <= 0.2, the unconstrained best-fit shift, and the height
error) and writes experiments/validation/out/dam_break_martin_moyce.png.

``--wall-friction KS`` adds the ``wall_friction`` effect (the log law of the wall, Nikuradse
roughness KS in m, 0 for a smooth wall; :mod:`sphjax.effects.friction`) to every run.

Usage:  python experiments/validation/dam_break_martin_moyce.py [--resolution 40 80] [--wall-friction 0]
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

import sphjax
from sphjax.post.recorders import column_height, surge_front

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))     # the repository root: experiments.*

from experiments.validation.metrics import MM_MAX_SHIFT, martin_moyce_scores, read_reference  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
OUT = Path(__file__).resolve().parent / "out"
FRONT_CSV = ROOT / "tests" / "data" / "mm1952_n2_a225in_table2_front.csv"
HEIGHT_CSV = ROOT / "tests" / "data" / "mm1952_n2_a225in_table6_height.csv"
A = 0.05715
G = 9.81


def run_case(resolution: int, t_end: float, wall_friction: float | None = None, extra: list[str] = ()):
    """Run configs/dam_break_2d.yaml at a/dx = ``resolution`` to ``t_end`` s; return metrics.
    ``wall_friction``: roughness k_s (m) of the ``wall_friction`` effect, None for without;
    ``extra``: more config overrides (KEY=VALUE)."""
    path = ROOT / "configs" / "dam_break_2d.yaml"
    overrides = [f"particles.spacing={A / resolution!r}", f"solver.t_end={t_end}",
                 "solver.frame_interval=0.005", "solver.chunk_frames=8", *extra]
    if wall_friction is not None:
        effects = list(sphjax.load_config(path).effects) + ["wall_friction"]
        overrides += [f"effects={json.dumps(effects)}", f"wall_friction.roughness={wall_friction!r}"]
    scene = sphjax.load_scene(path, overrides)
    print(f"a/dx = {resolution}: {scene.n_particles} particles, dt = {scene.dt:.3g} s, "
          f"{scene.n_frames * scene.steps_per_frame} steps", flush=True)
    t0 = time.perf_counter()
    result = sphjax.run(scene)
    wall = time.perf_counter() - t0
    x = result.frames["position"]
    front = surge_front(x, scene.spacing)
    height = column_height(x, scene.spacing)
    scores = martin_moyce_scores(result.frames["time"], front, height, A, G, FRONT_CSV, HEIGHT_CSV)
    return {"resolution": resolution, "particles": scene.n_particles, "wall_s": wall,
            "rate": result.stats["particle_steps_per_s"], "time": result.frames["time"],
            "front": front, "height": height, "scores": scores}


def report(c):
    s = c["scores"]
    f, ff, f0, h, hs = s["front"], s["front_free"], s["front_unshifted"], s["height"], s["height_shifted"]
    ok_err = f.mean <= 0.07 and f.max <= 0.12
    print(f"a/dx = {c['resolution']} ({c['particles']} particles, {c['wall_s']:.0f} s wall, "
          f"{c['rate'] / 1e6:.2f} M particle-steps/s)")
    print(f"  front, shift fitted in [-{MM_MAX_SHIFT}, {MM_MAX_SHIFT}]: shift {f.shift:+.3f}, mean {f.mean:.1%}, "
          f"max {f.max:.1%}  (criterion mean <= 7%, max <= 12%: {'PASS' if ok_err else 'FAIL'})")
    print(f"  front, unconstrained best-fit shift {ff.shift:+.3f} (mean {ff.mean:.1%}, max {ff.max:.1%}); "
          f"|shift| <= {MM_MAX_SHIFT}: {'PASS' if abs(ff.shift) <= MM_MAX_SHIFT else 'FAIL'}")
    print(f"  front, no shift: mean {f0.mean:.1%}, max {f0.max:.1%}")
    print(f"  column height (Table 6), no shift: mean {h.mean:.1%}, max {h.max:.1%} over tau in "
          f"[{h.t_ref[0]}, {h.t_ref[-1]}]; with the front's shift: mean {hs.mean:.1%}, max {hs.max:.1%}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--resolution", type=int, nargs="+", default=[40, 80], help="a/dx values")
    ap.add_argument("--t-end", type=float, default=0.25,
                    help="end time, s (T = 3.3 at 0.178 s; tau = 3.06, the last Table 6 point, at 0.234 s)")
    ap.add_argument("--wall-friction", type=float, default=None, metavar="KS",
                    help="add the wall_friction effect with Nikuradse roughness KS, m (0: smooth)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a config override for every run (e.g. eos.no_tension_width=1)")
    ap.add_argument("--tag", default="", help="suffix of the saved curves' file names")
    args = ap.parse_args(argv)
    OUT.mkdir(parents=True, exist_ok=True)
    cases = []
    suffix = ("" if args.wall_friction is None else f"_friction{args.wall_friction:g}") + (
        f"_{args.tag}" if args.tag else "")
    for res in args.resolution:
        cases.append(run_case(res, args.t_end, args.wall_friction, args.set))
        report(cases[-1])
        np.savez(OUT / f"martin_moyce_a{res}{suffix}.npz", time=cases[-1]["time"], front=cases[-1]["front"],
                 height=cases[-1]["height"])

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    _, fr = read_reference(FRONT_CSV)
    _, ht = read_reference(HEIGHT_CSV)
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    ax1.plot(fr["T"], fr["Z"], "ks", ms=4, label="Martin & Moyce (1952), Table 2")
    ax2.plot(ht["tau"], ht["Hs"], "ks", ms=4, label="Martin & Moyce (1952), Table 6")
    for k, c in enumerate(cases):
        T = c["time"] * np.sqrt(2 * G / A)
        s = c["scores"]["front"].shift
        ax1.plot(T, c["front"] / A, f"C{k}-", lw=1, alpha=0.5, label=f"a/dx = {c['resolution']}, no shift")
        ax1.plot(T + s, c["front"] / A, f"C{k}--", lw=1.5, label=f"a/dx = {c['resolution']}, shift {s:+.2f}")
        ax2.plot(c["time"] * np.sqrt(G / A), c["height"] / (2 * A), f"C{k}-", lw=1.5,
                 label=f"a/dx = {c['resolution']}")
    ax1.axvspan(0.8, 3.3, color="0.9", zorder=0)
    ax1.set_xlabel(r"$T = t\sqrt{2g/a}$")
    ax1.set_ylabel(r"surge front $Z = x/a$")
    ax1.set_xlim(0, 3.6)
    ax1.set_ylim(1, 4.2)
    ax2.set_xlabel(r"$\tau = t\sqrt{g/a}$")
    ax2.set_ylabel(r"height at the back wall $h/(2a)$")
    ax2.set_xlim(0, 4)
    for ax in (ax1, ax2):
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    path = OUT / f"dam_break_martin_moyce{suffix}.png"
    fig.savefig(path, dpi=130)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
