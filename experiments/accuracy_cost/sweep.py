"""What accuracy costs: error against reference data versus wall time, compile time and
memory, for the choices a user makes (resolution, kernel, density method, viscosity, dt
factor, precision, neighbour policy) on the five validation cases.
``python experiments/accuracy_cost/run.py --help``.

The sweep is one choice at a time around a baseline (the validation configs), plus a
resolution ladder of the baseline, not a full factorial.  Each run is scored with the
metric code of :mod:`experiments.validation.metrics`:

- ``dam_break``: mean relative error of the surge front x/a against Martin & Moyce (1952)
  Table 2 over T = t sqrt(2g/a) in [0.8, 3.3], with a start-time shift fitted within
  |shift| <= 0.2 (:func:`experiments.validation.metrics.martin_moyce_scores`, key ``front``).
- ``buchner``: the worse of the relative errors of the impact time (first tau = t sqrt(g/H)
  with p/(rho g H) > 0.25 at the far-wall probe, y = 0.2H) and of the plateau (mean p* over
  tau in [3.2, 4.2]), both measured the same way on the Buchner (2002) data.
- ``hydrostatic``: relative L2 error ||p - rho0 g (H_s - y)|| / ||rho0 g (H_s - y)|| of
  single particles with 2h < depth < H_s - 2h at t = 2 s.
- ``taylor_green``: |b / b_exact - 1|, b the least-squares decay rate of ln max|u| over
  t in [0, 1] s, b_exact = -8 pi^2 / Re (Re = 100).
- ``solitary``: the worse of |c / sqrt(g (d + H)) - 1| and |eta_end / eta_start - 1|
  after 10 d of travel (H/d = 0.1).

Timing: the whole rollout (all frames, with the per-frame records the metric needs) is
jitted, lowered and compiled ahead of time; ``compile_s`` is that compile, ``wall_s`` the
median over repeated calls of the compiled rollout from the same initial state (up to
``repeats`` calls, fewer once the timed calls exceed ``time_budget_s``; ``repeats``
says how many).  Memory is XLA's ``memory_analysis()`` of the compiled rollout: argument +
output + temporary buffer bytes (the output includes the stored frames); no host RSS.
"""
from __future__ import annotations

import argparse
import copy
import dataclasses
import json
import os
import re
import statistics
import sys
import time
from pathlib import Path
from typing import Callable

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "tests" / "data"
OUT = Path(__file__).resolve().parent / "out"

G = 9.81
DAM_A = 0.05715              # Martin & Moyce column width a, m
HYDRO_DEPTH = 1.0            # hydrostatic_2d.yaml
TG_RE = 100.0
TG_T_END = 1.0
SOL_DEPTH, SOL_HEIGHT, SOL_LENGTH = 0.1, 0.01, 2.8    # solitary_wave_2d.yaml
WATER_VISCOSITY = 1.0e-6     # m^2/s, for the laminar-viscosity setting of the water cases


# ---------------------------------------------------------------- cases
@dataclasses.dataclass(frozen=True)
class Case:
    """One validation case of the sweep.

    Attributes:
      name: short name (a coordinate of the results).
      resolution_name: what the resolution counts, e.g. ``a/dx``.
      length: the length the resolution divides, m (dx = length / resolution).
      baseline_resolution: resolution of the one-at-a-time settings sweep.
      ladder, quick_ladder: resolutions of the baseline's resolution ladder.
      metric: what ``error`` measures (one line).
      raw_fn: resolution -> raw config dict (the baseline scheme).
      score_fn: (scene, frames) -> dict with ``error`` and the case's other numbers.
    """

    name: str
    resolution_name: str
    length: float
    baseline_resolution: int
    ladder: tuple
    quick_ladder: tuple
    metric: str
    raw_fn: Callable
    score_fn: Callable


def _file_raw(config: str, resolution: int, length: float, overrides: list[str]) -> dict:
    from sphjax.config import load_config
    conf = load_config(config, [f"particles.spacing={length / resolution!r}"] + overrides)
    return conf.model_dump(mode="json")


def _dam_break_raw(res):
    return _file_raw("dam_break_2d.yaml", res, DAM_A, ["solver.t_end=0.2", "solver.frame_interval=0.005"])


def _dam_break_score(scene, frames):
    from sphjax.post.recorders import surge_front
    from experiments.validation.metrics import martin_moyce_scores
    front = surge_front(frames["position"], scene.spacing)
    s = martin_moyce_scores(frames["time"], front, None, DAM_A, G, DATA / "mm1952_n2_a225in_table2_front.csv",
                            None)
    f = s["front"]
    return {"error": f.mean, "front_mean": f.mean, "front_max": f.max, "front_shift": f.shift}


def _buchner_raw(res):
    from experiments.validation.metrics import buchner_config
    return buchner_config(res, 4.3, frame_tau=0.02)


def _buchner_score(scene, frames):
    from sphjax.post.recorders import probe_pressure
    from experiments.validation.metrics import BUCHNER_DEPTH, buchner_scores
    H = BUCHNER_DEPTH
    rho0 = scene.eos.rest_density
    tau = frames["time"] * np.sqrt(G / H)
    p = probe_pressure(frames, np.array([5.366 * H, 0.2 * H]), scene.smoothing_length, mass=scene.mass,
                       kernel=scene.config.kernels.for_quantity("pressure"))
    s = buchner_scores(tau, p / (rho0 * G * H), DATA / "buchner2002_p1_pysph.csv")
    err = max(s["impact_error"], s["plateau_error"])
    return {"error": err if np.isfinite(err) else np.inf, "impact_tau": s["impact"], "impact_error": s["impact_error"],
            "plateau": s["plateau"], "plateau_error": s["plateau_error"]}


def _hydrostatic_raw(res):
    return _file_raw("hydrostatic_2d.yaml", res, HYDRO_DEPTH, ["solver.t_end=2.0", "solver.frame_interval=0.1"])


def _hydrostatic_score(scene, frames):
    from experiments.validation.metrics import hydrostatic_scores
    s = hydrostatic_scores(frames["position"][-1], frames["pressure"][-1] - scene.eos.background_pressure,
                           scene.spacing, scene.smoothing_length, scene.eos.rest_density,
                           float(np.linalg.norm(scene.gravity)))
    return {"error": s["l2"], "p_l2": s["l2"], "p_max": s["max"]}


def _taylor_green_raw(res):
    return _file_raw("taylor_green_2d.yaml", res, 1.0, [f"solver.t_end={TG_T_END}", "solver.frame_interval=0.05"])


def _taylor_green_score(scene, frames):
    from experiments.validation.metrics import decay_rate, taylor_green_rate
    speed = np.linalg.norm(frames["velocity"], axis=-1).max(axis=1)
    b = decay_rate(frames["time"], speed)
    return {"error": abs(b / taylor_green_rate(TG_RE) - 1), "decay_rate": b}


def _solitary_raw(res):
    return _file_raw("solitary_wave_2d.yaml", res, SOL_DEPTH, [])


def _solitary_score(scene, frames):
    from experiments.validation.metrics import solitary_wave_scores
    s = solitary_wave_scores(frames["time"], frames["position"], scene.spacing, SOL_DEPTH, SOL_HEIGHT, SOL_LENGTH,
                             float(np.linalg.norm(scene.gravity)))
    return {"error": max(abs(s["celerity_error"]), abs(s["amplitude_change"])),
            "celerity_error": s["celerity_error"], "amplitude_change": s["amplitude_change"]}


CASES = {c.name: c for c in (
    Case("dam_break", "a/dx", DAM_A, 20, (10, 20, 40), (10, 20),
         "mean |Z - Z_MM| / Z_MM of the surge front over T in [0.8, 3.3], shift fitted within 0.2",
         _dam_break_raw, _dam_break_score),
    Case("buchner", "H/dx", 0.6, 20, (10, 20, 40), (10, 20),
         "max(relative error of the impact time, of the plateau p/(rho g H)) at the far-wall probe",
         _buchner_raw, _buchner_score),
    Case("hydrostatic", "H/dx", HYDRO_DEPTH, 20, (10, 20, 40), (10, 20),
         "relative L2 error of p against rho0 g (H - y), particles with 2h < depth < H - 2h, t = 2 s",
         _hydrostatic_raw, _hydrostatic_score),
    Case("taylor_green", "L/dx", 1.0, 32, (16, 32, 64), (16, 32),
         "|b / (-8 pi^2 / Re) - 1|, b the fitted decay rate of max|u| over t in [0, 1] s",
         _taylor_green_raw, _taylor_green_score),
    Case("solitary", "d/dx", SOL_DEPTH, 10, (8, 10, 14), (8, 10),
         "max(|celerity / sqrt(g (d + H)) - 1|, |amplitude change|) over 10 d of travel",
         _solitary_raw, _solitary_score),
)}


# ---------------------------------------------------------------- settings
def _replace_effect(raw, old_prefix, new):
    effects = [e for e in raw["effects"] if not e.startswith(old_prefix)]
    if new:
        effects.insert(min(2, len(effects)), new)
    raw["effects"] = effects
    return raw


def _kernel(raw):
    if raw["kernels"].get("default") == "quintic_spline":
        raw["kernels"] = {"default": "wendland_c2"}
    else:
        raw["kernels"] = {"default": "quintic_spline"}
    return raw


def _summation(raw):
    raw["density"] = {"method": "summation"}
    return _replace_effect(raw, "density_diffusion.", None)


def _laminar(raw):
    if "viscosity.laminar" in raw["effects"]:
        return None                       # Taylor-Green: the laminar viscosity is the physics under test
    raw["material"]["viscosity"] = WATER_VISCOSITY
    return _replace_effect(raw, "viscosity.", "viscosity.laminar")


def _set(path, value):
    def apply(raw):
        node = raw
        for key in path[:-1]:
            node = node.setdefault(key, {})
        node[path[-1]] = value
        return raw
    return apply


@dataclasses.dataclass(frozen=True)
class Setting:
    """One choice changed from the baseline.

    Attributes:
      name: coordinate value in the results, e.g. ``dt_factor=0.4``.
      apply: raw config dict -> changed dict, or None where the choice does not apply.
      description: what it changes (table text).
    """

    name: str
    apply: Callable
    description: str


SETTINGS = {s.name: s for s in (
    Setting("baseline", lambda raw: raw, "the validation config (continuity + delta-SPH, artificial viscosity "
            "alpha = 0.02 (Taylor-Green: laminar), dt factor 0.25, skin 0.25 h, float32)"),
    Setting("kernel", _kernel, "the other kernel: quintic spline (support 3h) instead of Wendland C2 (2h); "
                              "Taylor-Green and solitary (quintic configs): Wendland C2 instead"),
    Setting("summation", _summation, "density by summation, no density diffusion"),
    Setting("laminar", _laminar, f"laminar (Morris) viscosity nu = {WATER_VISCOSITY:g} m^2/s instead of artificial"),
    Setting("dt_factor=0.125", _set(("solver", "dt_factor"), 0.125), "dt factor C = 0.125"),
    Setting("dt_factor=0.4", _set(("solver", "dt_factor"), 0.4), "dt factor C = 0.4 (the largest admitted)"),
    Setting("skin=0", _set(("neighbours", "skin"), 0.0), "Verlet skin 0: the neighbour list is rebuilt every step"),
    Setting("skin=0.5", _set(("neighbours", "skin"), 0.5), "Verlet skin 0.5 h (default 0.25 h)"),
    Setting("float64", _set(("dtype",), "float64"), "float64 instead of float32"),
)}


#: the settings of the default sweep (``skin=0.5`` only on request)
DEFAULT_SETTINGS = ("baseline", "kernel", "summation", "laminar", "dt_factor=0.125", "dt_factor=0.4", "skin=0",
                    "float64")
QUICK_SETTINGS = ("baseline", "summation", "float64")


# ---------------------------------------------------------------- one run
@dataclasses.dataclass(frozen=True)
class RunSpec:
    """One (case, setting, resolution) of the sweep; ``ladder`` marks resolution-ladder runs."""

    case: str
    setting: str
    resolution: int
    ladder: bool = False


def scene_for(spec: RunSpec):
    """The scene of a run, or None where the setting does not apply to the case."""
    from sphjax.config import parse_config
    from sphjax.scene import build_scene
    raw = SETTINGS[spec.setting].apply(copy.deepcopy(CASES[spec.case].raw_fn(spec.resolution)))
    if raw is None:
        return None
    raw["name"] = f"{spec.case}_{spec.setting}_{spec.resolution}".replace("=", "-")
    return build_scene(parse_config(raw, source=raw["name"]))


def _memory(compiled) -> dict:
    try:
        m = compiled.memory_analysis()
        out = {"argument_bytes": int(m.argument_size_in_bytes), "output_bytes": int(m.output_size_in_bytes),
               "temp_bytes": int(m.temp_size_in_bytes)}
    except Exception:                       # a backend without the analysis
        out = {"argument_bytes": -1, "output_bytes": -1, "temp_bytes": -1}
    out["peak_bytes"] = (out["argument_bytes"] + out["output_bytes"] + out["temp_bytes"]
                         if out["temp_bytes"] >= 0 else -1)
    return out


def timed_run(scene, repeats: int = 3, time_budget_s: float = 20.0, max_reallocations: int = 4):
    """Run a scene to its end as one compiled rollout and time it.

    Args:
      scene: the scene.
      repeats: most timed calls of the compiled rollout (the median is reported).
      time_budget_s: no further call once the timed calls add up to this.
      max_reallocations: neighbour-buffer re-allocations (x1.5 capacity) before giving up.

    Returns:
      (frames, stats): frames as in :class:`sphjax.Result` (host arrays, t = 0 first);
      stats with ``wall_s`` (median), ``walls`` (all), ``compile_s`` (every compile,
      re-allocations included), the memory figures, ``steps``, ``rebuilds``,
      ``reallocations`` and ``overflow_s`` (the wall time of the rollouts that overflowed
      the neighbour buffer and were run again from t = 0 with a larger one: not in
      ``wall_s``, but in the sweep's own run time) and ``error`` (None, or why the run
      stopped: instability or overflow).
    """
    import jax
    from sphjax.driver import Driver, NeighbourOverflow
    from sphjax.simulate import build
    from sphjax.state import Status
    sim = build(scene)
    params, state0, nbrs = sim.init()
    records0 = sim.init_records()
    driver = Driver(sim, params, max_reallocations=max_reallocations)
    first = driver.initial_frame(state0, nbrs)
    try:
        step = driver.advance(state0, nbrs, records0, scene.n_frames)       # the whole run, one call
    except NeighbourOverflow:
        raise RuntimeError("the neighbour list kept overflowing after re-allocation") from None
    walls, cpus = [step.wall], [step.cpu]
    state, nb, frames = step.state, step.nbrs, step.frames
    start_nbrs = step.start_nbrs
    compiled = driver.program(state0, start_nbrs, records0, scene.n_frames)
    status = np.asarray(frames["status"])
    frames = {k: np.concatenate([first[k], np.asarray(v)]) for k, v in frames.items()}
    error = None
    if status.any():
        bad = int(np.nonzero(status)[0][0])
        error = (f"stopped at step {int(state.bad_step)} (t = {int(state.bad_step) * scene.dt:.4g} s): "
                 f"{Status.describe(int(state.bad_status))}")
        frames = {k: v[:bad + 1] for k, v in frames.items()}
    else:
        while len(walls) < repeats and sum(walls) < time_budget_s:
            c0, t0 = time.process_time(), time.perf_counter()
            jax.block_until_ready(compiled(params, state0, start_nbrs, records0)[3])
            walls.append(time.perf_counter() - t0)
            cpus.append(time.process_time() - c0)
    stats = {"wall_s": statistics.median(walls), "walls": walls, "cpu_s": statistics.median(cpus),
             "compile_s": driver.compile_time, "load_avg": os.getloadavg()[0],
             "steps": scene.n_frames * scene.steps_per_frame, "rebuilds": int(nb.rebuilds),
             "reallocations": driver.reallocations, "overflow_s": driver.overflow_time, "error": error,
             **_memory(compiled)}
    return frames, stats


METRIC_KEYS = ("front_mean", "front_max", "front_shift", "impact_tau", "impact_error", "plateau", "plateau_error",
               "p_l2", "p_max", "decay_rate", "celerity_error", "amplitude_change")


def run_spec(spec: RunSpec, repeats: int = 3, time_budget_s: float = 20.0, log=print) -> dict | None:
    """Run and score one (case, setting, resolution); None where the setting does not apply.

    Returns:
      a flat dict: the spec, ``particles``, ``dt``, ``error`` (the case's metric; NaN if the
      run stopped or could not be scored), the case's other numbers (:data:`METRIC_KEYS`),
      the timings and memory of :func:`timed_run` and ``message`` (why it failed, or "").
    """
    scene = scene_for(spec)
    if scene is None:
        return None
    case = CASES[spec.case]
    log(f"  {spec.case:13s} {spec.setting:16s} {case.resolution_name} = {spec.resolution:3d}: "
        f"{scene.n_particles} particles, {scene.n_frames * scene.steps_per_frame} steps ...", end="", flush=True)
    row = {"case": spec.case, "setting": spec.setting, "resolution": spec.resolution, "ladder": spec.ladder,
           "particles": scene.n_particles, "dt": scene.dt, "dtype": scene.dtype, "message": ""}
    row.update({k: np.nan for k in METRIC_KEYS})
    try:
        frames, stats = timed_run(scene, repeats, time_budget_s)
    except Exception as e:                   # report and go on with the sweep
        row.update(error=np.nan, wall_s=np.nan, cpu_s=np.nan, load_avg=os.getloadavg()[0], compile_s=np.nan,
                   repeats=0, steps=0, rebuilds=0, reallocations=0, overflow_s=np.nan,
                   peak_bytes=-1, argument_bytes=-1, output_bytes=-1, temp_bytes=-1,
                   message=f"{type(e).__name__}: {e}"[:300])
        log(f" FAILED ({row['message']})")
        return row
    row.update({k: stats[k] for k in ("wall_s", "cpu_s", "load_avg", "compile_s", "steps", "rebuilds", "reallocations",
                                      "overflow_s", "peak_bytes", "argument_bytes", "output_bytes", "temp_bytes")})
    row["repeats"] = len(stats["walls"])
    if stats["error"]:
        row.update(error=np.nan, message=stats["error"])
    else:
        try:
            row.update(case.score_fn(scene, frames))
        except Exception as e:
            row.update(error=np.nan, message=f"scoring failed: {type(e).__name__}: {e}"[:300])
    log(f" error {row['error']:.4g}, wall {row['wall_s']:.2f} s (median of {row['repeats']}), "
        f"compile {row['compile_s']:.1f} s, {row['peak_bytes'] / 2**20:.1f} MiB"
        + (f", {row['reallocations']} neighbour re-allocation(s) ({row['overflow_s']:.1f} s of overflowed runs)"
           if row["reallocations"] else "")
        + (f"  [{row['message']}]" if row["message"] else ""))
    return row


# ---------------------------------------------------------------- the sweep
def plan(cases, settings, resolutions: dict | None = None, quick: bool = False) -> list[RunSpec]:
    """The runs of a sweep: every setting at the case's baseline resolution, plus the
    baseline at every ladder resolution.  float32 runs come first (float64 switches JAX's
    x64 mode on for the rest of the process).

    Args:
      cases, settings: names from :data:`CASES`, :data:`SETTINGS`.
      resolutions: {case: ladder} replacing the default ladders.
      quick: the short ladders.
    """
    specs = []
    for name in cases:
        c = CASES[name]
        ladder = (resolutions or {}).get(name) or (c.quick_ladder if quick else c.ladder)
        base = c.baseline_resolution if c.baseline_resolution in ladder or not resolutions else min(ladder)
        for s in settings:
            specs.append(RunSpec(name, s, base, ladder=(s == "baseline" and base in ladder)))
        if "baseline" in settings:
            specs += [RunSpec(name, "baseline", r, ladder=True) for r in ladder if r != base]
    # setting by setting across the cases, so that a sweep cut short has whole settings
    order = list(settings)
    return sorted(specs, key=lambda s: (s.setting == "float64", order.index(s.setting), list(cases).index(s.case),
                                        s.resolution))


def to_dataset(rows: list[dict], meta: dict | None = None):
    """The results as an xarray Dataset with one ``run`` dimension (case, setting and
    resolution are coordinates along it); units and meanings in attrs."""
    import xarray as xr
    n = len(rows)
    coords = {"case": ("run", [r["case"] for r in rows], {"long_name": "validation case"}),
              "setting": ("run", [r["setting"] for r in rows], {"long_name": "setting of the scheme (see setting_* attrs)"}),
              "resolution": ("run", np.array([r["resolution"] for r in rows], np.int32),
                             {"units": "1", "long_name": "resolution (particles per the case's length, see resolution_* attrs)"}),
              "ladder": ("run", np.array([bool(r["ladder"]) for r in rows]),         # int8 in the file
                         {"long_name": "run on the case's resolution ladder", "flag_values": np.array([0, 1], np.int8),
                          "flag_meanings": "off_ladder on_ladder"})}
    units = {"error": ("1", "error against the reference (the case's metric, see attrs)"),
             "wall_s": ("s", "wall time of the compiled rollout, median of repeats, compile excluded"),
             "cpu_s": ("s", "CPU time of this process during the timed calls, median (all threads)"),
             "load_avg": ("1", "1-minute load average at the end of the run (the machine is shared)"),
             "compile_s": ("s", "lower + compile time of the rollout (re-allocations included)"),
             "peak_bytes": ("bytes", "XLA memory_analysis: argument + output + temp bytes of the compiled rollout"),
             "argument_bytes": ("bytes", "XLA argument buffer bytes"), "output_bytes": ("bytes", "XLA output bytes"),
             "temp_bytes": ("bytes", "XLA temporary buffer bytes"), "particles": ("1", "particle count"),
             "steps": ("1", "time steps"), "dt": ("s", "time step"), "repeats": ("1", "timed calls"),
             "rebuilds": ("1", "neighbour-list rebuilds in the run"),
             "reallocations": ("1", "neighbour-buffer re-allocations (x1.5) before the timed run"),
             "overflow_s": ("s", "wall time of the rollouts that overflowed and were run again (not in wall_s)"),
             "front_mean": ("1", "dam break: mean front error (shift fitted)"),
             "front_max": ("1", "dam break: max front error"), "front_shift": ("1", "dam break: fitted shift in T"),
             "impact_tau": ("1", "Buchner: impact time tau"), "impact_error": ("1", "Buchner: impact time error"),
             "plateau": ("1", "Buchner: plateau p/(rho g H)"), "plateau_error": ("1", "Buchner: plateau error"),
             "p_l2": ("1", "hydrostatic: relative L2 pressure error"),
             "p_max": ("1", "hydrostatic: worst particle relative pressure error"),
             "decay_rate": ("1/s", "Taylor-Green: fitted decay rate of max|u|"),
             "celerity_error": ("1", "solitary: c / sqrt(g(d+H)) - 1"),
             "amplitude_change": ("1", "solitary: eta_end / eta_start - 1")}
    data = {}
    for key, (unit, long) in units.items():
        data[key] = ("run", np.array([float(r.get(key, np.nan)) for r in rows], float), {"units": unit,
                                                                                          "long_name": long})
    data["dtype"] = ("run", np.array([r["dtype"] for r in rows], dtype=object),
                     {"long_name": "floating-point type of the run"})
    data["message"] = ("run", np.array([r["message"] for r in rows], dtype=object),
                       {"long_name": "what went wrong, if anything"})
    ds = xr.Dataset(data, coords=coords)
    ds["run"] = ("run", np.arange(n, dtype=np.int32), {"units": "1", "long_name": "run index"})
    from sphjax.post.cf import cf_attrs
    ds.attrs.update(cf_attrs("sphjax accuracy-cost sweep: error against cost for each choice of the scheme",
                             "the validation cases of experiments/accuracy_cost (docs/accuracy-cost.md)"))
    ds.attrs.update({f"metric_{c.name}": c.metric for c in CASES.values()})
    ds.attrs.update({f"resolution_{c.name}": c.resolution_name for c in CASES.values()})
    # CF §2.3: attribute names of letters, digits and underscores ("dt_factor=0.4" -> "dt_factor_0_4")
    ds.attrs.update({"setting_" + re.sub(r"\W", "_", s.name): s.description for s in SETTINGS.values()})
    ds.attrs["timing"] = ("wall_s: median over repeated calls of the AOT-compiled rollout from the same initial "
                          "state; compile_s: lower + compile; memory: XLA memory_analysis of the compiled rollout")
    ds.attrs.update({k: str(v) for k, v in (meta or {}).items()})
    return ds


def convergence_orders(ds) -> dict:
    """Observed order per case: least-squares slope of log(error) against log(dx) over the
    baseline's ladder runs with finite, positive errors.  {case: (order, resolutions, errors)}."""
    out = {}
    for case in dict.fromkeys(ds["case"].values.tolist()):
        sel = ds.where((ds["case"] == case) & (ds["setting"] == "baseline") & ds["ladder"], drop=True)
        res = np.asarray(sel["resolution"].values, float)
        err = np.asarray(sel["error"].values, float)
        order = np.argsort(res)
        res, err = res[order], err[order]
        ok = np.isfinite(err) & (err > 0)
        p = float(np.polyfit(np.log(1.0 / res[ok]), np.log(err[ok]), 1)[0]) if ok.sum() >= 2 else float("nan")
        out[case] = (p, res.astype(int).tolist(), err.tolist())
    return out


def pareto_mask(wall, error) -> np.ndarray:
    """True for the runs no other run beats in both wall time and error (NaNs never)."""
    wall, error = np.asarray(wall, float), np.asarray(error, float)
    ok = np.isfinite(wall) & np.isfinite(error)
    mask = np.zeros(len(wall), bool)
    for i in np.nonzero(ok)[0]:
        dominated = ok & (wall <= wall[i]) & (error <= error[i]) & ((wall < wall[i]) | (error < error[i]))
        mask[i] = not dominated.any()
    return mask


def _case_rows(ds, case):
    return [i for i in range(ds.sizes["run"]) if ds["case"].values[i] == case]


def plot_pareto(ds, out_dir: Path) -> list[Path]:
    """Error against wall time (log-log), one panel per case, Pareto front marked;
    writes pareto.png (all cases) and pareto_<case>.png.  Returns the paths."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import ticker
    cases = list(dict.fromkeys(ds["case"].values.tolist()))
    paths = []

    def draw(ax, case):
        idx = _case_rows(ds, case)
        wall, err = ds["wall_s"].values[idx], ds["error"].values[idx]
        sett, res = ds["setting"].values[idx], ds["resolution"].values[idx]
        lad = ds["ladder"].values[idx] & (sett == "baseline")
        ax.set_title(f"{case} ({CASES[case].resolution_name})", fontsize=9)
        if not np.any(np.isfinite(wall) & np.isfinite(err) & (err > 0)):
            # every run of the case failed or scored 0: nothing to draw on log axes (which
            # cannot lay out an empty panel)
            ax.text(0.5, 0.5, "no scored run", ha="center", va="center", transform=ax.transAxes)
            return
        order = np.argsort(res[lad])
        ax.plot(wall[lad][order], err[lad][order], "k-", lw=0.8, alpha=0.5, label="baseline ladder")
        names = list(SETTINGS)
        for k in range(len(idx)):
            if not (np.isfinite(wall[k]) and np.isfinite(err[k]) and err[k] > 0):
                continue
            c = f"C{names.index(sett[k]) % 10}"
            ax.plot(wall[k], err[k], "o", color=c, ms=6, mec="k", mew=0.5)
            ax.annotate(f"{sett[k]}" + (f" {res[k]}" if sett[k] == "baseline" else ""), (wall[k], err[k]),
                        fontsize=6, xytext=(3, 3), textcoords="offset points")
        m = pareto_mask(wall, np.where(err > 0, err, np.nan))
        if m.any():
            o = np.argsort(wall[m])
            ax.step(wall[m][o], err[m][o], where="post", color="r", lw=1.2, label="Pareto front")
            ax.plot(wall[m], err[m], "o", mfc="none", mec="r", ms=10, mew=1.2)
        ax.set_xscale("log")
        ax.set_yscale("log")
        # labels at 1, 2, 5 x 10^k in plain numbers, none on the minor ticks (matplotlib labels
        # every minor tick of an axis spanning less than a decade, and they overlap)
        for axis in (ax.xaxis, ax.yaxis):
            axis.set_major_locator(ticker.LogLocator(base=10.0, subs=(1.0, 2.0, 5.0)))
            axis.set_major_formatter(ticker.FuncFormatter(lambda v, _: f"{v:g}"))
            axis.set_minor_formatter(ticker.NullFormatter())
        ax.set_xlabel("wall time, s (median, compile excluded)")
        ax.set_ylabel("error")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=6, loc="best")

    ncol = min(3, len(cases))
    nrow = -(-len(cases) // ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(5 * ncol, 4 * nrow), squeeze=False)
    for ax, case in zip(axes.flat, cases):
        draw(ax, case)
    for ax in list(axes.flat)[len(cases):]:
        ax.set_visible(False)
    fig.tight_layout()
    paths.append(out_dir / "pareto.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    for case in cases:
        fig, ax = plt.subplots(figsize=(6, 4.5))
        draw(ax, case)
        fig.tight_layout()
        paths.append(out_dir / f"pareto_{case}.png")
        fig.savefig(paths[-1], dpi=110)
        plt.close(fig)
    return paths


def markdown(ds) -> str:
    """The results table and the observed orders, as markdown."""
    lines = ["| case | setting | resolution | particles | error | wall s | CPU s | load | compile s | peak MiB | steps "
             "| Pareto |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for case in dict.fromkeys(ds["case"].values.tolist()):
        idx = _case_rows(ds, case)
        err = ds["error"].values[idx]
        front = pareto_mask(ds["wall_s"].values[idx], err)
        order = sorted(range(len(idx)), key=lambda k: (ds["setting"].values[idx[k]] != "baseline",
                                                       list(SETTINGS).index(ds["setting"].values[idx[k]]),
                                                       ds["resolution"].values[idx[k]]))
        for k in order:
            i = idx[k]
            msg = ds["message"].values[i]
            e = f"{err[k]:.3g}" if np.isfinite(err[k]) else f"failed: {msg[:60]}"
            mem = ds["peak_bytes"].values[i]
            lines.append(f"| {case} | {ds['setting'].values[i]} | {CASES[case].resolution_name} = "
                         f"{ds['resolution'].values[i]} | {int(ds['particles'].values[i])} | {e} | "
                         f"{ds['wall_s'].values[i]:.2f} | {ds['cpu_s'].values[i]:.2f} | "
                         f"{ds['load_avg'].values[i]:.1f} | {ds['compile_s'].values[i]:.1f} | {mem / 2**20:.1f} | "
                         f"{int(ds['steps'].values[i])} | {'**yes**' if front[k] else ''} |")
    lines += ["", "| case | error metric | ladder | errors | observed order |", "|---|---|---|---|---|"]
    for case, (p, res, err) in convergence_orders(ds).items():
        metric = CASES[case].metric.replace("|", "\\|")
        lines.append(f"| {case} | {metric} | {CASES[case].resolution_name} = "
                     f"{', '.join(map(str, res))} | {', '.join(f'{e:.3g}' for e in err)} | {p:.2f} |")
    return "\n".join(lines)


def summary_markdown(ds) -> str:
    """Compact table: one row per setting (and baseline resolution), one column per case,
    each cell ``error / wall s (CPU s)``; the Pareto-optimal cells in bold."""
    cases = list(dict.fromkeys(ds["case"].values.tolist()))
    front = np.zeros(ds.sizes["run"], bool)
    for case in cases:
        idx = _case_rows(ds, case)
        front[idx] = pareto_mask(ds["wall_s"].values[idx], ds["error"].values[idx])
    keys = []
    for i in range(ds.sizes["run"]):
        s = ds["setting"].values[i]
        key = (s, "") if s != "baseline" else (s, f"ladder {cases_rank(ds, i)}")
        if key not in keys:
            keys.append(key)
    ranks = [f"ladder {r}" for r in RANK_NAMES]
    keys.sort(key=lambda k: (list(SETTINGS).index(k[0]), ranks.index(k[1]) if k[1] in ranks else len(ranks), k[1]))
    head = "| setting | " + " | ".join(f"{c} ({CASES[c].resolution_name})" for c in cases) + " |"
    lines = [head, "|" + "---|" * (len(cases) + 1)]
    for setting, rank in keys:
        cells = []
        for case in cases:
            hit = [i for i in _case_rows(ds, case) if ds["setting"].values[i] == setting
                   and (setting != "baseline" or f"ladder {cases_rank(ds, i)}" == rank)]
            if not hit:
                cells.append("n/a")
                continue
            i = hit[0]
            e, w, c = ds["error"].values[i], ds["wall_s"].values[i], ds["cpu_s"].values[i]
            res = f"{ds['resolution'].values[i]}: " if setting == "baseline" else ""
            text = f"{res}{e:.3g} / {w:.1f} s ({c:.1f})" if np.isfinite(e) else f"{res}failed"
            cells.append(f"**{text}**" if front[i] else text)
        label = f"baseline, {rank.replace('ladder ', '')} resolution" if setting == "baseline" else setting
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def cases_rank(ds, i) -> str:
    """'coarse', 'middle', 'fine' (and 'finest' in a ladder of four): the place of a baseline
    run in its case's ladder."""
    case = ds["case"].values[i]
    res = sorted({int(ds["resolution"].values[j]) for j in _case_rows(ds, case)
                  if ds["setting"].values[j] == "baseline"})
    k = res.index(int(ds["resolution"].values[i]))
    names = LADDER_NAMES.get(len(res))
    return names[k] if names else f"#{k + 1}"


# the names of the rungs of a ladder of 1-4 resolutions (longer ladders are numbered)
LADDER_NAMES = {1: ("only",), 2: ("coarse", "fine"), 3: ("coarse", "middle", "fine"),
                4: ("coarse", "middle", "fine", "finest")}
# their order in the summary table: by name, so that a 2-rung ladder's "fine" shares a row with
# a 3-rung ladder's "fine" (every shorter ladder's names are an ordered subset of the longest's)
RANK_NAMES = LADDER_NAMES[1] + LADDER_NAMES[max(LADDER_NAMES)]


def sweep(specs: list[RunSpec], repeats: int = 3, time_budget_s: float = 20.0, log=print,
          rows_path: Path | None = None) -> list[dict]:
    """Run every spec (skipping settings that do not apply); returns the result rows.

    With ``rows_path`` the rows so far are rewritten there (JSON) after every run, so that
    ``--report-only`` can write the outputs of a sweep that was cut short."""
    rows = []
    for k, spec in enumerate(specs):
        log(f"[{k + 1}/{len(specs)}]", end="")
        row = run_spec(spec, repeats, time_budget_s, log)
        if row is None:
            log(f"  {spec.case} {spec.setting}: not applicable, skipped")
            continue
        rows.append(row)
        if rows_path is not None:
            rows_path.parent.mkdir(parents=True, exist_ok=True)
            rows_path.write_text(json.dumps([{k2: _plain(v) for k2, v in r.items()} for r in rows], indent=1))
    return rows


def _plain(v):
    if isinstance(v, (np.floating, np.integer, np.bool_)):
        v = v.item()
    if isinstance(v, float) and not np.isfinite(v):
        return None
    return v


def _unplain(row: dict) -> dict:
    return {k: (np.nan if v is None else v) for k, v in row.items()}


def write_outputs(rows: list[dict], out_dir: Path, meta: dict | None = None) -> dict:
    """Write results.nc, results.md and the Pareto plots into ``out_dir``; returns the paths."""
    from sphjax.post.io import write_netcdf
    out_dir.mkdir(parents=True, exist_ok=True)
    ds = to_dataset(rows, meta)
    nc = write_netcdf(ds, out_dir / "results.nc")
    md = out_dir / "results.md"
    md.write_text("# What accuracy costs: results\n\n" + "\n".join(f"- {k}: {v}" for k, v in ds.attrs.items())
                  + "\n\n## Every run\n\n" + markdown(ds) + "\n\n## Summary: error / wall s (CPU s)\n\n"
                  + summary_markdown(ds) + "\n")
    plots = plot_pareto(ds, out_dir)
    return {"nc": nc, "md": md, "plots": plots, "dataset": ds}


def _parse_resolutions(text: str | None, cases) -> dict:
    """``--resolutions 10,20,40`` (every case) or ``dam_break:10,20,40;hydrostatic:10,20``."""
    if not text:
        return {}
    if ":" not in text:
        ladder = tuple(int(v) for v in text.split(","))
        return {c: ladder for c in cases}
    out = {}
    for part in text.split(";"):
        name, vals = part.split(":")
        out[name.strip()] = tuple(int(v) for v in vals.split(","))
    return out


def main(argv=None) -> int:
    """Run the sweep and write the outputs.  Returns the exit code."""
    p = argparse.ArgumentParser(prog="python experiments/accuracy_cost/run.py", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--cases", default=",".join(CASES), help=f"comma-separated, from {', '.join(CASES)}")
    p.add_argument("--settings", default=None,
                   help=f"comma-separated, from {', '.join(SETTINGS)} (default {','.join(DEFAULT_SETTINGS)}; "
                        f"--quick: {','.join(QUICK_SETTINGS)})")
    p.add_argument("--resolutions", default=None,
                   help="ladder for every case (10,20,40) or per case (dam_break:10,20,40;hydrostatic:10,20); "
                        "the settings run at the case's baseline resolution if it is in the ladder, else at "
                        "the smallest")
    p.add_argument("--quick", action="store_true", help="two-step ladders and fewer settings")
    p.add_argument("--repeats", type=int, default=3, help="most timed calls per run (default 3)")
    p.add_argument("--time-budget", type=float, default=10.0,
                   help="no further timed call once a run's timed calls add up to this many s (default 10)")
    p.add_argument("--out", default=str(OUT), help=f"output folder (default {OUT})")
    p.add_argument("--report-only", action="store_true",
                   help="run nothing: write the outputs from OUT/runs.json (the rows saved after every run)")
    args = p.parse_args(list(argv) if argv is not None else None)
    out_dir = Path(args.out)
    rows_path = out_dir / "runs.json"
    if args.report_only:
        rows = [_unplain(r) for r in json.loads(rows_path.read_text())]
        meta = {"note": f"written by --report-only from {rows_path.name}"}
        if (out_dir / "results.nc").exists():       # keep the sweep's environment line and total time
            import xarray as xr
            with xr.open_dataset(out_dir / "results.nc") as old:
                meta.update({k: old.attrs[k] for k in ("environment", "total_wall_s", "command") if k in old.attrs})
        out = write_outputs(rows, out_dir, meta)
        print(markdown(out["dataset"]))
        return 0
    cases = [c.strip() for c in args.cases.split(",") if c.strip()]
    settings = ([s.strip() for s in args.settings.split(",") if s.strip()] if args.settings
                else list(QUICK_SETTINGS if args.quick else DEFAULT_SETTINGS))
    for c in cases:
        if c not in CASES:
            p.error(f"unknown case {c!r}; choose from {', '.join(CASES)}")
    for s in settings:
        if s not in SETTINGS:
            p.error(f"unknown setting {s!r}; choose from {', '.join(SETTINGS)}")
    specs = plan(cases, settings, _parse_resolutions(args.resolutions, cases), args.quick)
    from sphjax.bench import environment
    env = environment()
    print(f"accuracy-cost sweep: {len(specs)} runs; {env}", flush=True)
    t0 = time.perf_counter()
    rows = sweep(specs, args.repeats, args.time_budget, rows_path=rows_path)
    total = time.perf_counter() - t0
    command = "python experiments/accuracy_cost/run.py " + " ".join(sys.argv[1:] if argv is None else argv)
    out = write_outputs(rows, out_dir, {"environment": env, "total_wall_s": f"{total:.0f}", "command": command})
    print()
    print(markdown(out["dataset"]))
    print(f"\n{len(rows)} runs in {total:.0f} s; wrote {out['nc']}, {out['md']}, "
          + ", ".join(str(q) for q in out["plots"]))
    return 0 if all(np.isfinite(r["error"]) for r in rows) else 1
