"""Still water that starts at rest over any bed: a damped settling pre-pass.

A lattice cut by an irregular bed is not in equilibrium: the particles next to the bed sit
at distances the wall terms do not balance, so a hydrostatic fill slumps at the start (in
3D over a raster coast, 45 % of sqrt(g d) within 0.05 s) and loads the coast with up to
twice the water's weight.  The ``settle`` section runs the scene's still water (solitary
waves flattened to their still level, no wavemaker, no observers) for ``settle.time`` s so
that the particles pack to the bed and walls, in two phases (:func:`damping_schedule`):

- for the first ``settle.quench`` s every velocity is zeroed each ``settle.interval`` s (a
  kinetic-energy quench), which stops the lattice's start-up burst against the bed;
- for the rest the velocities are damped at ``settle.damping`` 1/s, by default the critical
  damping of the basin's gravest seiche.  Quenching alone is an overdamping so strong that
  the level, tilted by the start-up, relaxes only by diffusion, with a time of
  L^2 / (pi^2 g d interval / 2): minutes for a 2 m flume.  Released, that tilt became a
  seiche of 7 % of sqrt(g d) (docs/main-job.md has the measurements).

The wave is then laid over the settled water: the
particles below the still level take their settled positions and densities, with the
wave's extra hydrostatic pressure added; the crest's particles above the still level and
every initial velocity are the lattice fill's.  The settled fill is cached on disk, keyed
by the still-water config, so a scene settles once.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import os
from pathlib import Path

import numpy as np

from sphjax.scene import Scene

#: particles of the wave's fill and the still fill closer than this (lattice spacings) are one
MATCH = 1e-3


def cache_dir() -> Path:
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "sphjax" / "settled"


def still_config(conf, t_end: float):
    """The config of ``conf``'s still water, run for ``t_end`` s with no observers (the bodies
    held as fixed solids)."""
    from sphjax.config import parse_config
    raw = conf.model_dump(mode="json")
    for block in raw["fluid"]:
        if block["initial"]["type"] == "solitary_wave":
            block["initial"] = {"type": "hydrostatic"}
    raw["effects"] = [e for e in raw["effects"] if e not in ("wavemaker.piston", "inundation", "impulse", "bodies")]
    raw["wavemaker"] = None
    # the bodies are held where they start (fixed solids of their shapes): the water settles
    # around them as the run will start them
    raw["solids"] = raw["solids"] + [{"name": b["name"], "shape": b["shape"]} for b in raw.get("bodies", [])]
    raw["bodies"] = []
    raw["settle"] = {"time": 0.0}
    raw["impulse"], raw["inundation"] = {}, {}            # (no observers: and the same key for any)
    raw["solver"]["t_end"] = t_end
    raw["solver"]["frame_interval"] = t_end
    return parse_config(raw)


def _key(conf) -> str:
    text = json.dumps(still_config(conf, conf.settle.time).model_dump(mode="json"), sort_keys=True)
    text += json.dumps(conf.settle.model_dump(mode="json"), sort_keys=True)
    from sphjax.version import __version__
    return hashlib.sha256((text + __version__).encode()).hexdigest()[:20]


def basin(scene) -> tuple[float, float]:
    """(d, L): the deepest still water along gravity and the water's largest horizontal
    extent, m, of ``scene``'s fill."""
    g = np.asarray(scene.config.gravity, float)
    x = np.asarray(scene.initial_position, float)
    if not np.any(g):
        ext = x.max(axis=0) - x.min(axis=0)
        return float(ext.min() + scene.spacing), float(ext.max() + scene.spacing)
    up = -g / np.linalg.norm(g)
    height = x @ up
    horizontal = x - height[:, None] * up
    d = float(height.max() - height.min() + scene.spacing)
    # the extent along each horizontal direction of the domain (the axes least along gravity)
    axes = np.argsort(np.abs(up))[: scene.dim - 1]
    L = float(max(horizontal[:, a].max() - horizontal[:, a].min() for a in axes) + scene.spacing)
    return d, L


def damping_schedule(conf, scene) -> tuple[float, float]:
    """(quench, damping): the quench phase's length, s, and the damping rate after it, 1/s
    (``settle.quench`` or time / 10; ``settle.damping`` or 2 pi sqrt(|g| d) / L, twice the
    gravest seiche's angular frequency pi sqrt(g d) / L of a basin of length L and depth d,
    :func:`basin`; without gravity, 1 / interval)."""
    s = conf.settle
    quench = s.time / 10 if s.quench is None else s.quench
    if s.damping is not None:
        return float(quench), float(s.damping)
    d, L = basin(scene)
    g = float(np.linalg.norm(np.asarray(conf.gravity, float)))
    return float(quench), float(2 * np.pi * np.sqrt(g * d) / L) if g > 0 else 1.0 / max(s.interval, 1e-9)


def settle_still_water(conf, progress: bool = False) -> dict:
    """Run the damped settling of ``conf``'s still water; returns {position, density (original
    order), speed: (frames,) the largest speed at the end of each interval before it is
    quenched or damped, m/s, times (frames,) s, quench s, damping 1/s, depth m}."""
    from sphjax.driver import Driver
    from sphjax.scene import build_scene
    from sphjax.simulate import build
    s = conf.settle
    scene = build_scene(still_config(conf, s.time), max_nodes=None)
    scene = dataclasses.replace(scene, steps_per_frame=max(int(round(s.interval / scene.dt)), 1),
                                n_frames=max(int(round(s.time / s.interval)), 1))
    sim = build(scene)
    params, state, nbrs = sim.init()
    records = sim.init_records()
    driver = Driver(sim, params, record_frames=False)
    quench, damping = damping_schedule(conf, scene)
    damp = float(np.exp(-damping * scene.steps_per_frame * scene.dt))
    speeds, times = [], []
    from sphjax.driver import _progress
    import time as _time
    start = _time.perf_counter()
    with _progress(progress, s.time) as bar:
        task = bar.add_task("settle", total=scene.n_frames, sim_time=0.0, rate=0.0)
        for _ in range(scene.n_frames):
            step = driver.advance(state, nbrs, records, 1)
            if int(step.state.status):
                from sphjax.state import Status
                raise RuntimeError(f"settling {conf.name}: unstable at t = {float(step.state.time):.4g} s "
                                   f"({Status.describe(int(step.state.bad_status))})")
            v = np.asarray(step.state.velocity)
            speeds.append(float(np.sqrt((v**2).sum(axis=1)).max()))
            times.append(float(step.state.time))
            factor = 0.0 if times[-1] <= quench + 1e-9 else damp
            state = step.state.replace(velocity=step.state.velocity * factor)
            nbrs = step.nbrs
            bar.update(task, advance=1, sim_time=times[-1],
                       rate=len(times) * scene.steps_per_frame / max(_time.perf_counter() - start, 1e-9))
    order = np.argsort(np.asarray(state.particle_id))
    return {"position": np.asarray(state.position)[order], "density": np.asarray(state.density)[order],
            "speed": np.asarray(speeds), "times": np.asarray(times), "quench": quench, "damping": damping,
            "depth": basin(scene)[0], "still_initial": scene.initial_position,
            "still_initial_density": scene.initial_density}


def settled_fill(conf, progress: bool = False) -> dict:
    """:func:`settle_still_water`, from the cache when ``settle.cache`` and it holds it."""
    path = cache_dir() / f"{conf.name}-{_key(conf)}.npz"
    if conf.settle.cache and path.is_file():
        with np.load(path) as z:
            return {k: z[k] for k in z.files}
    out = settle_still_water(conf, progress)
    if conf.settle.cache:
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_suffix(".tmp.npz")
            np.savez(tmp, **out)
            os.replace(tmp, path)
        except OSError:
            pass
    return out


def settled_scene(scene: Scene, progress: bool = False) -> Scene:
    """``scene`` with its fill laid over its settled still water (module docstring); the
    scene itself if ``settle.time`` is 0.  Adds ``settled_speed`` to its notes."""
    conf = scene.config
    if conf.settle.time <= 0:
        return scene
    from scipy.spatial import cKDTree
    still = settled_fill(conf, progress)
    x0 = still["still_initial"]
    dist, idx = cKDTree(x0).query(scene.initial_position, distance_upper_bound=MATCH * scene.spacing)
    hit = np.isfinite(dist)
    position = scene.initial_position.copy()
    density = scene.initial_density.copy()
    position[hit] = still["position"][idx[hit]]
    # the wave's extra hydrostatic pressure over the still fill's, at the same lattice point
    eos = scene.eos
    extra = (np.asarray(eos.pressure(scene.initial_density[hit]))
             - np.asarray(eos.pressure(still["still_initial_density"][idx[hit]])))
    density[hit] = np.asarray(eos.density(np.asarray(eos.pressure(still["density"][idx[hit]])) + extra))
    g = float(np.linalg.norm(np.asarray(conf.gravity, float)))
    share = (f", {100 * still['speed'][-1] / np.sqrt(g * float(still['depth'])):.2g} % of sqrt(g d)"
             if g > 0 and "depth" in still else "")
    note = (f"settle: still water settled for {conf.settle.time:g} s (quenched for {float(still.get('quench', 0)):g} s, "
            f"then damped at {float(still.get('damping', 0)):.3g}/s; largest speed at the end "
            f"{still['speed'][-1]:.3g} m/s{share}); {int(hit.sum())} of {hit.size} particles take their settled place")
    return dataclasses.replace(scene, initial_position=position, initial_density=density.astype(scene.initial_density.dtype),
                               notes=tuple(scene.notes) + (note,))

