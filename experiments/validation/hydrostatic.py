"""2D hydrostatic tank (configs/hydrostatic_2d.yaml) at full resolution: pressure against
rho0 g (H - y), residual speed and containment after settling.

Prints the metrics of issue 2 (worst and mean relative pressure error of single particles
with 2h < depth < H - 2h at the last frame, max|u| / sqrt(g H) over the last quarter of the
run, particles outside the tank) and writes experiments/validation/out/hydrostatic.png:
p(y) of every particle against the hydrostatic line, the relative error against depth,
and max|u| against time.

Usage:  python experiments/validation/hydrostatic.py [--spacing 0.02] [--t-end 4.0]
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

import sphjax

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))     # the repository root: experiments.*

from experiments.validation.metrics import hydrostatic_scores  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
OUT = Path(__file__).resolve().parent / "out"
DEPTH = 1.0  # H of the config, m


def run_case(spacing: float | None, t_end: float | None, extra: list[str] = ()):
    """Run the tank; return the scene, result, wall time and the measured metrics.
    ``extra``: more config overrides (KEY=VALUE)."""
    overrides = (([f"particles.spacing={spacing!r}"] if spacing else []) + ([f"solver.t_end={t_end!r}"] if t_end else [])
                 + list(extra))
    scene = sphjax.load_scene(ROOT / "configs" / "hydrostatic_2d.yaml", overrides)
    print(f"dx = {scene.spacing:g} m (H/dx = {DEPTH / scene.spacing:.0f}), h = {scene.smoothing_length:g} m: "
          f"{scene.n_particles} particles, dt = {scene.dt:.3g} s, {scene.n_frames * scene.steps_per_frame} steps",
          flush=True)
    t0 = time.perf_counter()
    result = sphjax.run(scene, progress=True)
    wall = time.perf_counter() - t0
    g = float(np.linalg.norm(scene.gravity))
    rho0, h = scene.eos.rest_density, scene.smoothing_length
    x = result.frames["position"][-1]
    p = result.frames["pressure"][-1] - scene.eos.background_pressure
    sc = hydrostatic_scores(x, p, scene.spacing, h, rho0, g)
    surface, depth, checked, rel = sc["surface"], sc["depth"], sc["mask"], sc["rel"]
    times = result.frames["time"]
    umax = np.linalg.norm(result.frames["velocity"], axis=-1).max(axis=1)
    settled = times >= 0.75 * times[-1] - 1e-9
    xs = result.frames["position"]
    outside = int(np.sum(np.any((xs < np.asarray(scene.lower)) | (xs > np.asarray(scene.upper)), axis=-1)))
    metrics = {"p_err_max": sc["max"], "p_err_mean": sc["mean"], "p_err_l2": sc["l2"],
               "umax_settled": float(umax[settled].max() / np.sqrt(g * DEPTH)), "outside": outside,
               "surface": surface, "checked": int(checked.sum())}
    return scene, result, wall, {"x": x, "p": p, "rel": rel, "depth": depth, "checked": checked, "surface": surface,
                                 "times": times, "umax": umax, "g": g}, metrics


def plot(scene, data, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    g, rho0, h = data["g"], scene.eos.rest_density, scene.smoothing_length
    fig, ax = plt.subplots(1, 3, figsize=(15, 4.5))
    y = np.linspace(0.0, data["surface"], 50)
    ax[0].plot(data["p"] / 1e3, data["x"][:, 1], ".", ms=2, label="particles")
    ax[0].plot(rho0 * g * (data["surface"] - y) / 1e3, y, "k-", lw=1, label=r"$\rho_0 g (H - y)$")
    ax[0].set(xlabel="p [kPa]", ylabel="y [m]", title="pressure at the last frame")
    ax[0].legend()
    ax[1].plot(100 * data["rel"][data["checked"]], data["depth"][data["checked"]], ".", ms=2)
    ax[1].axvspan(-2, 2, color="g", alpha=0.1, label="criterion (2 %)")
    ax[1].set(xlabel="(p - rho0 g d) / (rho0 g d) [%]", ylabel="depth d [m]",
              title=f"2h < depth < H - 2h (h = {h:g} m)")
    ax[1].invert_yaxis()
    ax[1].legend()
    ax[2].semilogy(data["times"][1:], data["umax"][1:] / np.sqrt(g * DEPTH))
    ax[2].axhline(0.01, color="r", ls="--", label="criterion")
    ax[2].set(xlabel="t [s]", ylabel=r"max|u| / $\sqrt{gH}$", title="residual speed")
    ax[2].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spacing", type=float, default=None, help="dx in m (default: the config's)")
    ap.add_argument("--t-end", type=float, default=None, help="end time in s (default: the config's)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a config override (e.g. eos.no_tension_width=1)")
    ap.add_argument("--tag", default="", help="suffix of the figure's file name")
    args = ap.parse_args(argv)
    scene, result, wall, data, m = run_case(args.spacing, args.t_end, args.set)
    print(f"wall time {wall:.0f} s ({result.stats['particle_steps_per_s'] / 1e6:.2f} M particle-steps/s), "
          f"free surface at {m['surface']:.4f} m, {m['checked']} particles checked")
    print(f"  pressure: worst |p - rho0 g (H - y)| / rho0 g (H - y) = {m['p_err_max']:.2%}, mean {m['p_err_mean']:+.2%}"
          f"  (criterion < 2 %: {'PASS' if m['p_err_max'] < 0.02 else 'FAIL'})")
    print(f"  max|u| / sqrt(g H) over the last quarter = {m['umax_settled']:.2e}"
          f"  (criterion < 0.01: {'PASS' if m['umax_settled'] < 0.01 else 'FAIL'})")
    print(f"  particle positions outside the tank (all frames): {m['outside']}"
          f"  ({'PASS' if m['outside'] == 0 and result.error is None else 'FAIL'})")
    OUT.mkdir(parents=True, exist_ok=True)
    path = OUT / f"hydrostatic{'_' + args.tag if args.tag else ''}.png"
    plot(scene, data, path)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
