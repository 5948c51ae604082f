"""Dam-break wall pressure against Buchner (2002): column 2H x H in a tank 5.366H long,
pressure probe on the far wall at y = 0.2H.  Full-resolution experiment, not a CI test.

Criteria (issue 2): impact time tau = t sqrt(g/H) in [2.35, 2.65] and the plateau
p/(rho g H) = 0.54 +- 0.08 after the impact.  Two measures of the wall pressure are scored:
the wall load (:func:`sphjax.post.recorders.wall_pressure`, the normal force the wall takes per
unit area) and the particle-pressure probe (:func:`sphjax.post.recorders.probe_pressure`, a
Shepard average of the pressures of the particles next to the wall point).  At rest they
agree; ``wall_layer_profile`` shows the particle pressures against the distance from the
wall in the plateau (a first-layer excess there is what the probe reads and the wall does
not feel; the walls' velocity-gradient continuity share in stagnation flows removed most
of the one it once had).
Prints each criterion for both and whether it passes; writes a PNG of both signals
against the data to experiments/validation/out/.

Usage:  python experiments/validation/dam_break_buchner.py [--resolution 40 80] [--t-end 5]
                                                           [--kernel quintic_spline]
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

import sphjax
from sphjax.post.recorders import probe_pressure, wall_pressure

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))     # the repository root: experiments.*

from experiments.validation.metrics import (  # noqa: E402
    BUCHNER_DEPTH, BUCHNER_IMPACT_THRESHOLD, BUCHNER_IMPACT_WINDOW, BUCHNER_PLATEAU,
    BUCHNER_PLATEAU_WINDOW, buchner_config, impact_time, plateau_pressure, read_reference)

ROOT = Path(__file__).resolve().parents[2]
OUT = Path(__file__).resolve().parent / "out"
DATA = ROOT / "tests" / "data" / "buchner2002_p1_pysph.csv"
H = BUCHNER_DEPTH  # column height, m (Buchner 2002)
G = 9.81
RHO0 = 1000.0
IMPACT_WINDOW = BUCHNER_IMPACT_WINDOW
PLATEAU = BUCHNER_PLATEAU
PLATEAU_WINDOW = BUCHNER_PLATEAU_WINDOW
IMPACT_THRESHOLD = BUCHNER_IMPACT_THRESHOLD


def buchner_scene(resolution: int, t_end_tau: float, frame_tau: float = 0.01, **overrides):
    """Scene of the Buchner dam break with H/dx = ``resolution``, run to tau = ``t_end_tau``.

    Frames are saved every ``frame_tau`` (in tau = t sqrt(g/H)) so that the probe can
    resolve the impact.  ``overrides`` replace top-level config sections.
    """
    raw = buchner_config(resolution, t_end_tau, frame_tau, gravity=G, rest_density=RHO0)
    raw.update(overrides)
    return sphjax.build_scene(sphjax.parse_config(raw, source="buchner_scene"))


def run_case(resolution: int, t_end_tau: float, kernel: str | None = None):
    scene = buchner_scene(resolution, t_end_tau, **({"kernels": {"default": kernel}} if kernel else {}))
    print(f"H/dx = {resolution}: {scene.n_particles} particles, dt = {scene.dt:.3g} s, "
          f"{scene.n_frames} frames x {scene.steps_per_frame} steps", flush=True)
    t0 = time.perf_counter()
    result = sphjax.run(scene)
    wall = time.perf_counter() - t0
    f = result.frames
    tau = f["time"] * np.sqrt(G / H)
    probe = np.array([5.366 * H, 0.2 * H])
    p = probe_pressure(f, probe, scene.smoothing_length, mass=scene.mass,
                       kernel=scene.config.kernels.for_quantity("pressure"))
    p_star = p / (RHO0 * G * H)
    load = wall_pressure(scene, f, probe) / (RHO0 * G * H)
    profile = wall_layer_profile(f, scene.spacing, scene.smoothing_length, tau)
    return {"resolution": resolution, "particles": scene.n_particles, "wall_s": wall, "tau": tau,
            "p_star": p_star, "impact": impact_time(tau, p_star), "plateau": plateau_pressure(tau, p_star),
            "load": load, "impact_load": impact_time(tau, load), "plateau_load": plateau_pressure(tau, load),
            "profile": profile, "steps_per_s": result.stats["particle_steps_per_s"]}


def wall_layer_profile(frames, spacing, h, tau, window=PLATEAU_WINDOW, n_bins=8):
    """Mean particle pressure p/(rho g H) against the distance from the far wall, over the
    particles within h of the probe height and the frames of the plateau window: (bin
    edges in units of dx, mean p* per half-dx bin, particles per bin relative to a lattice)."""
    edges = np.arange(0.0, 0.5 * n_bins + 1e-9, 0.5)
    total, count = np.zeros(n_bins), np.zeros(n_bins)
    frames_in = np.nonzero((tau >= window[0]) & (tau <= window[1]))[0]
    for k in frames_in:
        x, p = frames["position"][k], frames["pressure"][k]
        sel = np.abs(x[:, 1] - 0.2 * H) < h
        b = np.digitize((5.366 * H - x[sel, 0]) / spacing, edges) - 1
        ok = (b >= 0) & (b < n_bins)
        np.add.at(total, b[ok], p[sel][ok])
        np.add.at(count, b[ok], 1)
    lattice = len(frames_in) * (2.0 * h / spacing) * 0.5
    return edges, total / np.maximum(count, 1) / (RHO0 * G * H), count / lattice


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--resolution", type=int, nargs="+", default=[40, 80], help="H/dx values")
    ap.add_argument("--t-end", type=float, default=4.3, help="end time in tau = t sqrt(g/H)")
    ap.add_argument("--kernel", default=None, help="kernels.default instead of buchner_config's wendland_c2")
    args = ap.parse_args(argv)
    _, ref = read_reference(DATA)
    OUT.mkdir(parents=True, exist_ok=True)
    cases = []
    for res in args.resolution:
        c = run_case(res, args.t_end, args.kernel)
        cases.append(c)
        print(f"H/dx = {res} ({c['particles']} particles, {c['wall_s']:.0f} s wall, "
              f"{c['steps_per_s'] / 1e6:.2f} M particle-steps/s)")
        for label, suffix in (("wall load", "_load"), ("particle probe", "")):
            imp, pl = c["impact" + suffix], c["plateau" + suffix]
            ok_imp = IMPACT_WINDOW[0] <= imp <= IMPACT_WINDOW[1]
            ok_pl = abs(pl - PLATEAU[0]) <= PLATEAU[1]
            print(f"  {label}: impact time tau = {imp:.3f} (p* > {IMPACT_THRESHOLD}); "
                  f"criterion [{IMPACT_WINDOW[0]}, {IMPACT_WINDOW[1]}]: {'PASS' if ok_imp else 'FAIL'}")
            print(f"  {label}: plateau p* = {pl:.3f} (mean over tau in {PLATEAU_WINDOW}); "
                  f"criterion {PLATEAU[0]} +- {PLATEAU[1]}: {'PASS' if ok_pl else 'FAIL'}")
        edges, p_bin, n_bin = c["profile"]
        print("  particle pressure p* against the distance from the wall (plateau window, |y - 0.2H| < h):")
        print("    d/dx   " + " ".join(f"{a:.1f}-{b:.1f}" for a, b in zip(edges[:-1], edges[1:])))
        print("    p*     " + " ".join(f"{v:7.3f}" for v in p_bin))
        print("    n/n_lat" + " ".join(f"{v:7.2f}" for v in n_bin))
        np.savez(OUT / f"buchner_H{res}.npz", tau=c["tau"], p_star=c["p_star"], load=c["load"])
    order = np.argsort(ref["tau"])
    exp_imp = impact_time(ref["tau"][order], ref["p_star"][order])
    sel = (ref["tau"] >= PLATEAU_WINDOW[0]) & (ref["tau"] <= PLATEAU_WINDOW[1])
    print(f"data: impact tau = {exp_imp:.3f}, plateau p* = {ref['p_star'][sel].mean():.3f}")

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(ref["tau"], ref["p_star"], "ko", ms=3, label="Buchner (2002)")
    for k, c in enumerate(cases):
        ax.plot(c["tau"], c["load"], lw=1, color=f"C{k}", label=f"sphjax wall load, H/dx = {c['resolution']}")
        ax.plot(c["tau"], c["p_star"], lw=0.7, ls=":", color=f"C{k}",
                label=f"sphjax particle probe, H/dx = {c['resolution']}")
    ax.axvspan(*IMPACT_WINDOW, color="C2", alpha=0.15, label="impact window")
    ax.axhspan(PLATEAU[0] - PLATEAU[1], PLATEAU[0] + PLATEAU[1], color="C3", alpha=0.1, label="plateau band")
    ax.set_xlabel(r"$\tau = t\sqrt{g/H}$")
    ax.set_ylabel(r"$p/(\rho g H)$ at $y = 0.2H$, far wall")
    ax.set_xlim(0, args.t_end)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path = OUT / "dam_break_buchner.png"
    fig.savefig(path, dpi=130)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
