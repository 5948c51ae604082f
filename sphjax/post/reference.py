"""Comparing a run with reference data: reading the sourced reference CSVs (their ``#`` lines
name the source) and scoring a simulated curve against reference points, with an optional
fitted time shift."""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
from scipy.optimize import minimize_scalar


def read_reference(path: str | Path) -> tuple[list[str], dict]:
    """Read a reference CSV whose leading ``#`` lines name its source.

    Args:
      path: the CSV file; after the comment lines comes a header row, then numbers.

    Returns:
      (source lines without the ``#``, {column name: (M,) float array}).
    """
    lines = Path(path).read_text().splitlines()
    source = [ln.lstrip("#").strip() for ln in lines if ln.startswith("#")]
    body = [ln for ln in lines if ln.strip() and not ln.startswith("#")]
    names = [c.strip() for c in body[0].split(",")]
    data = np.array([[float(v) for v in ln.split(",")] for ln in body[1:]])
    return source, {n: data[:, k] for k, n in enumerate(names)}


@dataclasses.dataclass(frozen=True)
class CurveError:
    """Relative error of a simulated curve at the reference points.

    Attributes:
      shift: time shift s (same units as the reference time); the simulation at time
        ``t - s`` is compared with the reference at ``t`` (s > 0: the experiment lags).
      mean, max: mean and largest |sim - ref| / |ref| over the compared points.
      t_ref, ref, sim: (M,) compared reference times, reference values and simulated values.
    """

    shift: float
    mean: float
    max: float
    t_ref: np.ndarray
    ref: np.ndarray
    sim: np.ndarray


def curve_error(t_sim, y_sim, t_ref, y_ref, window=(-np.inf, np.inf), fit_shift: bool = False,
                shift_bounds=(-0.5, 0.5)) -> CurveError:
    """Score a simulated curve y_sim(t_sim) against reference points in a time window.

    The simulated curve is interpolated linearly between frames.  With ``fit_shift``
    the shift s minimising the mean squared relative error is searched in
    ``shift_bounds`` (the caller asserts how large it may be).

    Args:
      t_sim, y_sim: (K,) simulated times (increasing) and values.
      t_ref, y_ref: (M,) reference times and values, in the same units.
      window: (lo, hi) reference times to compare.
      fit_shift: fit a time shift, else s = 0.
      shift_bounds: search interval of s.

    Returns:
      a :class:`CurveError`.
    """
    t_sim, y_sim = np.asarray(t_sim, float), np.asarray(y_sim, float)
    t_ref, y_ref = np.asarray(t_ref, float), np.asarray(y_ref, float)
    sel = (t_ref >= window[0]) & (t_ref <= window[1])
    tr, yr = t_ref[sel], y_ref[sel]

    def rel(s):
        ts = tr - s
        if np.any(ts < t_sim[0]) or np.any(ts > t_sim[-1]):
            return None
        ys = np.interp(ts, t_sim, y_sim)
        return ys, np.abs(ys - yr) / np.abs(yr)

    def cost(s):
        r = rel(s)
        return np.inf if r is None else float(np.mean(r[1] ** 2))

    s = 0.0
    if fit_shift:
        grid = np.linspace(*shift_bounds, 101)
        s0 = grid[np.argmin([cost(g) for g in grid])]
        step = grid[1] - grid[0]
        res = minimize_scalar(cost, bounds=(max(s0 - step, shift_bounds[0]), min(s0 + step, shift_bounds[1])),
                              method="bounded", options={"xatol": 1e-5})
        s = float(res.x) if res.fun <= cost(s0) else float(s0)
    r = rel(s)
    if r is None:
        raise ValueError("the simulated curve does not cover the shifted reference window")
    ys, e = r
    return CurveError(shift=s, mean=float(e.mean()), max=float(e.max()), t_ref=tr, ref=yr, sim=ys)
