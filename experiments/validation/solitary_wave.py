"""Solitary wave on a flat bed (configs/solitary_wave_2d.yaml, H/d = 0.1) at full resolution:
celerity against sqrt(g (d + H)) and amplitude change over 10 d of travel; then the maximum
run-up of configs/tsunami_beach_2d.yaml (H/d = 0.3 on a 1:19.85 beach) against Synolakis (1987).

Prints one table row per resolution (d/dx, particles, celerity error, amplitude change, wall
time) and writes experiments/validation/out/solitary_wave.png (crest x(t) and eta_crest(t))
and out/tsunami_runup.png (shoreline height over time against the run-up laws).
Crest measurement as in tests/validation/test_solitary_wave.py (volume-based surface
elevation, parabolic crest).  Run-up: the ground elevation above still water at the landward
tip of the main body of water (sphjax.post.recorders.shoreline, plus half a spacing), maximised
over time.

Run-up laws (Synolakis 1987, J. Fluid Mech. 185): non-breaking R/d = 2.831 sqrt(cot beta)
(H/d)^(5/4); breaking (H/d above ~0.044 on this beach) R/d = 1.109 (H/d)^0.582.  No measured
run-up series is in ../shared/refdata, so only the laws are compared.

Usage:  python experiments/validation/solitary_wave.py [--resolutions 20 40] [--dt-factor C]
                                                         [--no-runup | --runup-only] [--runup-resolutions 10 20 30] [--runup-t-end 5]
                                                         [--plot-only] [--set KEY=VALUE ...]
(``--set`` overrides both scenes' configs, as ``sphjax run --set`` does.)
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

import sphjax
from sphjax.post.recorders import shoreline
from sphjax.waves import solitary_celerity

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))     # the repository root: experiments.*

from experiments.validation.metrics import solitary_wave_scores  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
OUT = Path(__file__).resolve().parent / "out"
DEPTH, HEIGHT, LENGTH = 0.1, 0.01, 2.8          # solitary_wave_2d.yaml, m
BEACH_DEPTH, BEACH_HEIGHT, COT_BETA = 0.1, 0.03, 19.85   # tsunami_beach_2d.yaml
RUNUP_T_END = 5.0        # s: past the maximum run-up (the tip still climbs at the config's 3.2 s)


def solitary_case(d_over_dx: int, dt_factor: float | None = None, extra: list[str] = ()):
    """Run the flat-bed wave at d/dx; return the measured numbers and the crest series."""
    dx = DEPTH / d_over_dx
    overrides = ([f"particles.spacing={dx!r}"] + ([f"solver.dt_factor={dt_factor!r}"] if dt_factor else [])
                 + list(extra))
    scene = sphjax.load_scene(ROOT / "configs" / "solitary_wave_2d.yaml", overrides)
    print(f"d/dx = {d_over_dx}: {scene.n_particles} particles, "
          f"{scene.n_frames * scene.steps_per_frame} steps", flush=True)
    t0 = time.perf_counter()
    result = sphjax.run(scene, progress=True)
    wall = time.perf_counter() - t0
    t = result.frames["time"]
    sc = solitary_wave_scores(t, result.frames["position"], dx, DEPTH, HEIGHT, LENGTH,
                              float(np.linalg.norm(scene.gravity)))
    xc, hc = sc["x_crest"], sc["eta_crest"]
    return {"d_over_dx": d_over_dx, "particles": scene.n_particles, "c": sc["c"], "c_err": sc["celerity_error"],
            "amp": sc["amplitude_change"], "travel_d": sc["travel"], "wall": wall,
            "error": result.error, "t": t, "xc": xc, "hc": hc}


def runup_case(d_over_dx: int = 10, t_end: float = RUNUP_T_END, extra: list[str] = ()):
    """Run tsunami_beach_2d.yaml at d/dx (the config's own is 10) to ``t_end`` (the config
    stops at 3.2 s, while the tip is still climbing); return the tip series and the maximum
    run-up R/d."""
    overrides = [f"solver.t_end={t_end!r}"]
    if d_over_dx != 10:
        overrides.append(f"particles.spacing={BEACH_DEPTH / d_over_dx!r}")
    overrides += list(extra)
    scene = sphjax.load_scene(ROOT / "configs" / "tsunami_beach_2d.yaml", overrides)
    print(f"run-up, d/dx = {d_over_dx}: {scene.n_particles} particles, "
          f"{scene.n_frames * scene.steps_per_frame} steps", flush=True)
    t0 = time.perf_counter()
    result = sphjax.run(scene, progress=True)
    wall = time.perf_counter() - t0
    tip = shoreline(result.frames["position"], scene.spacing)
    ground = np.interp(tip[:, 0] + 0.5 * scene.spacing, [0.0, 1.3, 5.27], [0.0, 0.0, 0.2])   # the bundled beach
    tip[:, 1] = ground
    R = (ground - BEACH_DEPTH).max()
    out = {"t": result.frames["time"], "tip": tip, "R_over_d": R / BEACH_DEPTH, "wall": wall,
           "particles": scene.n_particles, "error": result.error or "", "d_over_dx": d_over_dx}
    OUT.mkdir(parents=True, exist_ok=True)
    np.savez(OUT / f"runup_d{d_over_dx}.npz", **out)       # --plot-only redraws from these
    return out


def plot(rows, runup):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    OUT.mkdir(parents=True, exist_ok=True)
    if rows:
        plot_solitary(plt, rows)
    if runup is not None:
        plot_runup(plt, runup)


def plot_solitary(plt, rows):
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    c_exact = solitary_celerity(HEIGHT, DEPTH)
    for r in rows:
        ax[0].plot(r["t"], r["xc"], ".-", label=f"d/dx = {r['d_over_dx']}")
        ax[1].plot(r["t"], r["hc"] / HEIGHT, ".-", label=f"d/dx = {r['d_over_dx']}")
    t = rows[0]["t"]
    ax[0].plot(t, rows[0]["xc"][0] + c_exact * t, "k--", label=r"$\sqrt{g(d+H)}\,t$")
    ax[0].set(xlabel="t [s]", ylabel="crest x [m]", title="solitary wave, H/d = 0.1")
    ax[1].set(xlabel="t [s]", ylabel=r"$\eta_{crest}$ / H", title="crest height (smoothed surface)")
    for a in ax:
        a.legend()
    fig.tight_layout()
    fig.savefig(OUT / "solitary_wave.png", dpi=120)
    plt.close(fig)


def plot_runup(plt, runups):
    fig, ax = plt.subplots(figsize=(6, 4))
    for runup in runups:
        ax.plot(runup["t"], (runup["tip"][:, 1] - BEACH_DEPTH) / BEACH_DEPTH,
                label=f"SPH (landward tip), d/dx = {runup['d_over_dx']}")
    ax.axhline(1.109 * (BEACH_HEIGHT / BEACH_DEPTH) ** 0.582, color="r", ls="--", label="Synolakis breaking law")
    ax.axhline(2.831 * math.sqrt(COT_BETA) * (BEACH_HEIGHT / BEACH_DEPTH) ** 1.25, color="g", ls=":",
               label="non-breaking law")
    ax.set(xlabel="t [s]", ylabel="R / d", title="run-up, H/d = 0.3, 1:19.85 beach")
    ax.legend()
    fig.tight_layout()
    fig.savefig(OUT / "tsunami_runup.png", dpi=120)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--resolutions", type=int, nargs="+", default=[20, 40], help="d/dx values")
    ap.add_argument("--dt-factor", type=float, default=None, help="C in dt = C h / (c0 + v_max)")
    ap.add_argument("--no-runup", action="store_true", help="skip the tsunami_beach_2d run-up run")
    ap.add_argument("--runup-only", action="store_true", help="only the tsunami_beach_2d run-up run")
    ap.add_argument("--runup-resolutions", type=int, nargs="+", default=[10],
                    help="d/dx values of the run-up runs (the config's own is 10)")
    ap.add_argument("--runup-t-end", type=float, default=RUNUP_T_END, help="end time of the run-up runs, s")
    ap.add_argument("--plot-only", action="store_true",
                    help="redraw the run-up figure from the runs saved in out/runup_d*.npz")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="config override for both scenes, e.g. kernels.default=wendland_c2 (repeatable)")
    args = ap.parse_args(argv)
    if args.plot_only:
        runs = [dict(np.load(f)) for f in sorted(OUT.glob("runup_d*.npz"), key=lambda f: int(f.stem[7:]))]
        plot([], [{**r, "d_over_dx": int(r["d_over_dx"])} for r in runs])
        for r in runs:
            print(f"d/dx = {int(r['d_over_dx'])}: R/d = {float(r['R_over_d']):.3f}")
        return
    rows = [] if args.runup_only else [solitary_case(n, args.dt_factor, args.set) for n in args.resolutions]
    print(f"\n{'d/dx':>5} {'particles':>9} {'travel/d':>8} {'c [m/s]':>8} {'c err':>7} {'amp change':>10} "
          f"{'wall [s]':>8}")
    for r in rows:
        print(f"{r['d_over_dx']:>5} {r['particles']:>9} {r['travel_d']:>8.2f} {r['c']:>8.4f} {r['c_err']:>+7.2%} "
              f"{r['amp']:>+10.2%} {r['wall']:>8.0f}" + (f"  STOPPED: {r['error']}" if r["error"] else ""))
    print(f"exact c = sqrt(g (d + H)) = {solitary_celerity(HEIGHT, DEPTH):.4f} m/s; criteria |c err| < 3 %, "
          "amplitude loss < 10 %")
    runup = None if args.no_runup else [runup_case(n, args.runup_t_end, args.set) for n in args.runup_resolutions]
    if runup is not None:
        hd = BEACH_HEIGHT / BEACH_DEPTH
        print(f"\nrun-up, tsunami_beach_2d (H/d = {hd:g}, 1:{COT_BETA}); Synolakis breaking law "
              f"R/d = {1.109 * hd ** 0.582:.3f}, non-breaking law {2.831 * math.sqrt(COT_BETA) * hd ** 1.25:.3f}")
        print(f"{'d/dx':>5} {'particles':>9} {'R/d':>6} {'wall [s]':>8}")
        for r in runup:
            print(f"{r['d_over_dx']:>5} {r['particles']:>9} {r['R_over_d']:>6.3f} {r['wall']:>8.0f}"
                  + (f"  STOPPED: {r['error']}" if r["error"] else ""))
    plot(rows, runup)
    print("wrote " + ", ".join(str(OUT / n) for n, ok in (("solitary_wave.png", rows), ("tsunami_runup.png", runup))
                               if ok))


if __name__ == "__main__":
    main()
