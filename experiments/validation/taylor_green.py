"""2D Taylor-Green vortex at Re = 100 (configs/taylor_green_2d.yaml) at full resolution:
decay of the max velocity and of the kinetic energy against the analytic solution.

Prints the fitted exponential decay rates (least squares on ln max|u| and ln E_kin over
t in [0, t_end]) against -8 pi^2/Re (and twice that for E_kin), the criterion of issue 2
being 5 %, and writes experiments/validation/out/taylor_green.png.  With
``--without-shifting`` the same scene is also run with the ``shifting`` effect removed,
to show what the shifting is for.

Usage:  python experiments/validation/taylor_green.py [--spacing 0.02] [--t-end 2.0] [--without-shifting]
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

import sphjax

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))     # the repository root: experiments.*

from experiments.validation.metrics import decay_rate, read_reference, taylor_green_rate  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
OUT = Path(__file__).resolve().parent / "out"
REFERENCE = ROOT / "tests" / "data" / "tgv2d_Re100_decay.csv"
RE = 100.0
RATE = taylor_green_rate(RE)


def run_case(overrides, label):
    """Run the vortex with config overrides; return times, max|u| and E_kin per frame."""
    scene = sphjax.load_scene(ROOT / "configs" / "taylor_green_2d.yaml", overrides)
    print(f"{label}: L/dx = {1.0 / scene.spacing:.0f}, {scene.n_particles} particles, dt = {scene.dt:.3g} s, "
          f"{scene.n_frames * scene.steps_per_frame} steps, effects {', '.join(scene.effects)}", flush=True)
    t0 = time.perf_counter()
    result = sphjax.run(scene, progress=True, raise_on_error=False)
    wall = time.perf_counter() - t0
    speed = np.linalg.norm(result.frames["velocity"], axis=-1)
    case = {"label": label, "t": result.frames["time"], "umax": speed.max(axis=1),
            "ekin": 0.5 * np.mean(speed**2, axis=1), "wall": wall, "error": result.error,
            "rate_per_s": result.stats["particle_steps_per_s"]}
    case["b_umax"] = decay_rate(case["t"], case["umax"])
    case["b_ekin"] = decay_rate(case["t"], case["ekin"])
    return case


def report(c):
    ok_u = abs(c["b_umax"] / RATE - 1) < 0.05
    ok_e = abs(c["b_ekin"] / (2 * RATE) - 1) < 0.05
    print(f"{c['label']}: {c['wall']:.0f} s wall ({c['rate_per_s'] / 1e6:.2f} M particle-steps/s)"
          + (f", STOPPED: {c['error']}" if c["error"] else ""))
    print(f"  max|u| decay rate over t in [0, {c['t'][-1]:.2f}] s: {c['b_umax']:.4f} 1/s vs {RATE:.4f} "
          f"({c['b_umax'] / RATE - 1:+.2%}; criterion 5 %: {'PASS' if ok_u else 'FAIL'})")
    print(f"  E_kin  decay rate: {c['b_ekin']:.4f} 1/s vs {2 * RATE:.4f} "
          f"({c['b_ekin'] / (2 * RATE) - 1:+.2%}; criterion 5 %: {'PASS' if ok_e else 'FAIL'})")
    print(f"  max|u| at t = {c['t'][-1]:.2f} s: {c['umax'][-1]:.4f} (analytic {np.exp(RATE * c['t'][-1]):.4f})")


def plot(cases, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    _, ref = read_reference(REFERENCE)
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.5))
    t_end = max(c["t"][-1] for c in cases)
    keep = ref["t"] <= t_end + 1e-9
    tt = np.linspace(0.0, t_end, 200)
    for a, key, col, lab in ((ax[0], "umax", "umax_over_U", "max|u| / U"), (ax[1], "ekin", "Ekin_mean", r"$E_{kin}$")):
        scale = 1.0 if key == "umax" else 0.25
        mult = 1 if key == "umax" else 2
        a.semilogy(tt, scale * np.exp(mult * RATE * tt), "k-", lw=1, label=f"analytic, b = {mult * RATE:.3f}/s")
        a.semilogy(ref["t"][keep], ref[col][keep], "ko", ms=4, mfc="none", label="tgv2d_Re100_decay.csv")
        for c in cases:
            a.semilogy(c["t"], c[key], ".-", ms=3, label=f"{c['label']}, b = {c['b_' + key]:.3f}/s")
        a.set(xlabel="t [s]", ylabel=lab, title=f"Taylor-Green, Re = {RE:.0f}")
        a.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spacing", type=float, default=None, help="dx in m (default: the config's)")
    ap.add_argument("--t-end", type=float, default=None, help="end time in s (default: the config's)")
    ap.add_argument("--without-shifting", action="store_true", help="also run with the shifting effect removed")
    args = ap.parse_args(argv)
    base = ([f"particles.spacing={args.spacing!r}"] if args.spacing else []) + \
           ([f"solver.t_end={args.t_end!r}"] if args.t_end else [])
    cases = [run_case(base, "with shifting")]
    if args.without_shifting:
        conf = sphjax.load_config(ROOT / "configs" / "taylor_green_2d.yaml")
        effects = "[" + ",".join(e for e in conf.effects if e != "shifting") + "]"
        cases.append(run_case(base + [f"effects={effects}"], "without shifting"))
    for c in cases:
        report(c)
    OUT.mkdir(parents=True, exist_ok=True)
    path = OUT / "taylor_green.png"
    plot(cases, path)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
