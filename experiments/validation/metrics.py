"""The validation cases' scores against their references: Martin & Moyce (1952) dam-break
front and column height, the Buchner (2002) wall pressure (and its scene), the hydrostatic
tank, the Taylor-Green vortex and the solitary wave.  Shared by the CI tests in
tests/validation/ and the full-resolution runs in this folder."""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from sphjax.post.reference import curve_error, read_reference

#: the sourced reference data (each CSV's ``#`` lines name its source)
DATA = Path(__file__).resolve().parents[2] / "tests" / "data"


# ---------------------------------------------------------------- Martin & Moyce (1952)
MM_FRONT_WINDOW = (0.8, 3.3)      # T = t sqrt(2g/a) range of the front comparison (issue 2)
MM_MAX_SHIFT = 0.2                # largest time shift in T allowed for the gate removal


def martin_moyce_scores(time, front, height, column_width: float, gravity: float, front_csv, height_csv,
                        max_shift: float = MM_MAX_SHIFT, window=MM_FRONT_WINDOW) -> dict:
    """Score a 2D (or extruded 3D) dam break of an a x 2a column against Martin & Moyce (1952).

    Args:
      time: (K,) frame times, s.
      front: (K,) surge-front position measured from the back wall, m
        (e.g. :func:`sphjax.post.recorders.surge_front`).
      height: (K,) residual water height at the back wall, m, or None
        (e.g. :func:`sphjax.post.recorders.column_height`).
      column_width: a, m.  gravity: |g|, m/s^2.
      front_csv, height_csv: Table 2 (T, Z) and Table 6 (tau, Hs) files.
      max_shift: the time shift (in T) allowed for the gate removal.
      window: T range of the front comparison.

    Returns:
      dict with ``front`` (:class:`CurveError` with the shift fitted in [-max_shift,
      max_shift]), ``front_free`` (shift fitted in [-0.5, 0.5], i.e. unconstrained by the
      allowance), ``front_unshifted``, and, if ``height`` is given, ``height`` (no shift) and
      ``height_shifted`` (the front's shift, converted to tau = T / sqrt(2)).
      T = t sqrt(2g/a), Z = x/a, tau = t sqrt(g/a), Hs = h/(2a).
    """
    a, g = column_width, gravity
    t = np.asarray(time, float)
    T = t * np.sqrt(2.0 * g / a)
    Z = np.asarray(front, float) / a
    _, fr = read_reference(front_csv)
    out = {
        "front": curve_error(T, Z, fr["T"], fr["Z"], window, fit_shift=True, shift_bounds=(-max_shift, max_shift)),
        "front_free": curve_error(T, Z, fr["T"], fr["Z"], window, fit_shift=True, shift_bounds=(-0.5, 0.5)),
        "front_unshifted": curve_error(T, Z, fr["T"], fr["Z"], window),
    }
    if height is not None:
        _, ht = read_reference(height_csv)
        tau = t * np.sqrt(g / a)
        Hs = np.asarray(height, float) / (2.0 * a)
        shift_tau = out["front"].shift / np.sqrt(2.0)
        out["height"] = curve_error(tau, Hs, ht["tau"], ht["Hs"], (0.0, tau[-1]))
        shifted = curve_error(tau + shift_tau, Hs, ht["tau"], ht["Hs"], (tau[0] + max(shift_tau, 0.0), tau[-1]))
        out["height_shifted"] = dataclasses.replace(shifted, shift=float(shift_tau))
    return out


# ---------------------------------------------------------------- Buchner (2002) wall pressure
BUCHNER_DEPTH = 0.6               # column height H, m (the column is 2H x H, the tank 5.366H long)
BUCHNER_IMPACT_WINDOW = (2.35, 2.65)   # criterion on the impact time tau = t sqrt(g/H) (issue 2)
BUCHNER_PLATEAU = (0.54, 0.08)         # criterion on the plateau p/(rho g H): value, tolerance
BUCHNER_PLATEAU_WINDOW = (3.2, 4.2)    # tau range of the flat part of the data, after the first peak
BUCHNER_IMPACT_THRESHOLD = 0.25        # impact = first tau at which p* exceeds this (half the plateau;
                                       # above the +-0.16 noise of the data before the impact)


def buchner_config(resolution: int, t_end_tau: float, frame_tau: float = 0.01, gravity: float = 9.81,
                   rest_density: float = 1000.0) -> dict:
    """Raw scene config of the Buchner (2002) dam break with H/dx = ``resolution``.

    Args:
      resolution: H/dx.
      t_end_tau, frame_tau: end time and frame interval in tau = t sqrt(g/H).

    Returns:
      a raw config dict (validate with :func:`sphjax.parse_config`).
    """
    H = BUCHNER_DEPTH
    t_scale = np.sqrt(H / gravity)               # s per unit tau
    return {
        "name": f"buchner_2002_H{resolution}",
        "dim": 2,
        "dtype": "float32",
        "domain": {"lower": [0.0, 0.0], "upper": [5.366 * H, 3.0 * H]},
        "fluid": [{"region": {"type": "box", "lower": [0.0, 0.0], "upper": [2.0 * H, H]},
                   "lattice": "square", "initial": {"type": "hydrostatic"}}],
        "particles": {"spacing": H / resolution, "hdx": 1.3},
        "material": {"rest_density": rest_density},
        "eos": {"type": "tait", "gamma": 7.0},
        "kernels": {"default": "wendland_c2"},
        "density": {"method": "continuity"},
        "effects": ["gravity", "pressure", "viscosity.artificial", "density_diffusion.molteni", "walls"],
        "gravity": [0.0, -gravity],
        "artificial_viscosity": {"alpha": 0.02},
        "density_diffusion": {"delta": 0.1},
        "walls": {"stagnation_continuity": True},
        "solver": {"t_end": t_end_tau * t_scale, "frame_interval": frame_tau * t_scale, "dt_factor": 0.25,
                   "chunk_frames": 20},
    }


def impact_time(tau, p_star, threshold: float = BUCHNER_IMPACT_THRESHOLD) -> float:
    """First tau at which p* crosses ``threshold`` (linear interpolation), or NaN."""
    tau, p_star = np.asarray(tau, float), np.asarray(p_star, float)
    above = np.nonzero(p_star > threshold)[0]
    if above.size == 0:
        return float("nan")
    k = int(above[0])
    if k == 0:
        return float(tau[0])
    f = (threshold - p_star[k - 1]) / (p_star[k] - p_star[k - 1])
    return float(tau[k - 1] + f * (tau[k] - tau[k - 1]))


def plateau_pressure(tau, p_star, window=BUCHNER_PLATEAU_WINDOW) -> float:
    """Mean p* over tau in ``window``, or NaN if no sample falls in it."""
    tau, p_star = np.asarray(tau, float), np.asarray(p_star, float)
    sel = (tau >= window[0]) & (tau <= window[1])
    return float(np.mean(p_star[sel])) if sel.any() else float("nan")


def buchner_scores(tau, p_star, reference_csv) -> dict:
    """Impact time and plateau of a far-wall probe signal against the Buchner data.

    Args:
      tau: (K,) times t sqrt(g/H).  p_star: (K,) probe pressure p / (rho g H).
      reference_csv: the digitised data (columns tau, p_star).

    Returns:
      dict: ``impact``, ``plateau`` (simulated), ``impact_ref``, ``plateau_ref`` (the data's,
      measured the same way), ``impact_error`` = |impact - impact_ref| / impact_ref and
      ``plateau_error`` = |plateau - plateau_ref| / plateau_ref.
    """
    _, ref = read_reference(reference_csv)
    order = np.argsort(ref["tau"])
    imp_ref = impact_time(ref["tau"][order], ref["p_star"][order])
    pl_ref = plateau_pressure(ref["tau"], ref["p_star"])
    imp, pl = impact_time(tau, p_star), plateau_pressure(tau, p_star)
    return {"impact": imp, "plateau": pl, "impact_ref": imp_ref, "plateau_ref": pl_ref,
            "impact_error": abs(imp - imp_ref) / imp_ref, "plateau_error": abs(pl - pl_ref) / pl_ref}


# ---------------------------------------------------------------- hydrostatic tank
def free_surface(position, spacing: float) -> float:
    """Free-surface height, m: half a spacing above the mean height of the top layer
    (particles within half a spacing of the highest one); ``position`` is (N, D), last axis up."""
    y = np.asarray(position)[:, -1]
    return float(np.mean(y[y > y.max() - 0.5 * spacing]) + 0.5 * spacing)


def hydrostatic_scores(position, pressure, spacing: float, smoothing_length: float, rest_density: float,
                       gravity: float) -> dict:
    """Particle pressures against rho0 g (H_s - y) in the interior of a tank at rest.

    Every particle with 2h < depth < H_s - 2h is compared on its own (H_s the settled free
    surface, :func:`free_surface`; depth = H_s - y).

    Args:
      position: (N, D) positions, m, at one frame.  pressure: (N,) gauge pressure, Pa.
      spacing, smoothing_length: dx and h, m.  rest_density: kg/m^3.  gravity: |g|, m/s^2.

    Returns:
      dict: ``max`` and ``mean`` (signed) of the per-particle relative error, ``l2`` =
      ||p - p_exact||_2 / ||p_exact||_2 over the checked particles, ``surface`` (m),
      ``checked`` (count) and the per-particle arrays ``rel``, ``depth``, ``mask``.
    """
    x, p = np.asarray(position, float), np.asarray(pressure, float)
    surface = free_surface(x, spacing)
    depth = surface - x[:, -1]
    h = smoothing_length
    checked = (depth > 2 * h) & (depth < surface - 2 * h)
    exact = rest_density * gravity * depth
    rel = (p - exact) / (rest_density * gravity * np.maximum(depth, 1e-12))
    l2 = float(np.linalg.norm(p[checked] - exact[checked]) / np.linalg.norm(exact[checked]))
    return {"max": float(np.abs(rel[checked]).max()), "mean": float(rel[checked].mean()), "l2": l2,
            "surface": surface, "checked": int(checked.sum()), "rel": rel, "depth": depth, "mask": checked}


# ---------------------------------------------------------------- Taylor-Green vortex
def decay_rate(t, values, window=(-np.inf, np.inf)) -> float:
    """Least-squares slope of ln(values) against t (1/s) over t in ``window``."""
    t = np.asarray(t, float)
    keep = (t >= window[0] - 1e-9) & (t <= window[1] + 1e-9)
    return float(np.polyfit(t[keep], np.log(np.asarray(values, float)[keep]), 1)[0])


def taylor_green_rate(reynolds: float) -> float:
    """Analytic decay rate of the 2D Taylor-Green velocity, -8 pi^2 / Re (1/s for U = L = 1)."""
    return -8.0 * np.pi**2 / reynolds


# ---------------------------------------------------------------- solitary wave
def solitary_wave_scores(time, positions, spacing: float, depth: float, height: float, length: float,
                         gravity: float = 9.81) -> dict:
    """Celerity and amplitude change of a solitary wave on a flat bed.

    The crest is measured by :func:`sphjax.post.recorders.wave_crest` (volume-based surface
    elevation, parabolic crest) on a grid of dx/4; the celerity is the least-squares slope
    of x_crest(t) over all frames, the amplitude change compares the last crest height with
    the first.

    Args:
      time: (K,) s.  positions: (K, N, 2) m.  spacing: dx.  depth, height: still-water
      depth d and wave height H, m.  length: channel length, m.

    Returns:
      dict: ``c`` (m/s), ``c_exact`` = sqrt(g (d + H)), ``celerity_error`` = c / c_exact - 1,
      ``amplitude_change`` = eta_last / eta_first - 1, ``travel`` (crest travel / d) and the
      crest series ``x_crest``, ``eta_crest`` (m).
    """
    from sphjax.post.recorders import wave_crest
    from sphjax.waves import solitary_celerity
    t = np.asarray(time, float)
    xc, hc = wave_crest(np.asarray(positions), spacing, np.arange(0.0, length, 0.25 * spacing), depth,
                        bounds=(0.0, length))
    c_exact = solitary_celerity(height, depth, gravity)
    c = float(np.polyfit(t, xc, 1)[0])
    return {"c": c, "c_exact": float(c_exact), "celerity_error": c / c_exact - 1,
            "amplitude_change": float(hc[-1] / hc[0] - 1), "travel": float((xc[-1] - xc[0]) / depth),
            "x_crest": xc, "eta_crest": hc}
