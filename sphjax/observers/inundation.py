"""The onshore inundation record: how deep and how fast the water runs over the ground, and
how high it climbs, accumulated inside the jitted step (every step, not only at frames).

The ground is one wall (``inundation.ground``; by default the impulse record's shore, else
the coast).  The domain is cut into plan-view bins (along x in 2D, an (x, y) grid in 3D) of
``inundation.bin_size`` (default 2 dx).  At every step, per bin:

* (sampled every ``inundation.interval``, default 2 ms) the water depth h: the column's water volume per plan area (its particles' mass over rho0
  and the bin's plan area), so that spray adds only its own volume, not its height;
* the depth-averaged flow speed U = sqrt(<|u|^2>) (mass-weighted over the column) and the
  momentum flux h U^2 (m^3/s^2; times rho0 it is the flux in N per metre of width), the
  quantities ASCE 7 chapter 6 sizes tsunami loads with;
* whether water touches the ground there (a particle within ``contact`` spacings of it,
  binned at its contact point).

The record keeps the largest h, U and h U^2 per bin over the run, the wetted bins, and the
run-up: the highest contact point on the ground (its height, time and position), with the
current contact tip, from which the driver ends a run once the run-up is over
(``inundation.stop_after_runup``).  Ground heights and the onshore bins (ground above the
still-water level) are computed once on the host.  Units: m, m/s, m^3/s^2, s.

The inundation limit (the most landward wetted point, the cross-shore axis x pointing
landward) and the maximum run-up are derived from the record by :func:`limits`.
"""
from __future__ import annotations

import math
from typing import ClassVar

import jax
import jax.numpy as jnp
import numpy as np

from sphjax.errors import ConfigError
from sphjax.observers.base import Observation, Observer


def ground_name(scene) -> str:
    """The ground wall: ``inundation.ground``, else the impulse record's shore, else the coast."""
    conf = scene.config
    names = [w.name for w in scene.walls]
    name = conf.inundation.ground or conf.impulse.shore or (conf.coast.name if conf.coast is not None else None)
    if name is None:
        raise ConfigError("inundation.ground: name the ground wall (a coast or solid name, or domain.lower.1, ...); "
                          f"the walls are {', '.join(names)}")
    if name not in names:
        raise ConfigError(f"inundation.ground: no wall named {name!r}; the walls are {', '.join(names)}")
    return name


def level(scene) -> float | None:
    """Still-water level: ``inundation.level``, else the impulse record's (:func:`still_level`)."""
    from sphjax.observers.impulse import still_level
    lv = scene.config.inundation.level
    return float(lv) if lv is not None else still_level(scene)


def bins(scene) -> tuple:
    """(lower (A,), size, shape (A,)) of the plan-view bins over the horizontal axes."""
    size = scene.config.inundation.bin_size or 2.0 * scene.spacing
    lo, hi = np.asarray(scene.lower, float)[:-1], np.asarray(scene.upper, float)[:-1]
    shape = tuple(max(int(math.ceil((b - a) / size - 1e-9)), 1) for a, b in zip(lo, hi))
    return lo, float(size), shape


def centres(scene) -> list[np.ndarray]:
    lo, size, shape = bins(scene)
    return [lo[k] + size * (np.arange(n) + 0.5) for k, n in enumerate(shape)]


def ground_height(scene, params=None) -> np.ndarray:
    """(bins,) the ground's height at each bin centre (m): the highest point of the vertical
    through it that lies inside the ground wall, to 1/8 spacing (linear between samples);
    the domain floor where the vertical misses the ground."""
    from sphjax.effects.walls.geometry import wall_geometry
    params = scene.initial_params() if params is None else params
    k = [w.name for w in scene.walls].index(ground_name(scene))
    grid = np.meshgrid(*centres(scene), indexing="ij")
    plan = np.stack([g.reshape(-1) for g in grid], axis=1)                      # (M, D-1)
    z0, z1 = scene.lower[-1], scene.upper[-1]
    zs = np.linspace(z0, z1, max(int(math.ceil((z1 - z0) / (scene.spacing / 8))), 2) + 1)
    pts = np.concatenate([np.repeat(plan, zs.size, axis=0), np.tile(zs, plan.shape[0])[:, None]], axis=1)
    d = np.asarray(jax.jit(lambda x: wall_geometry(scene, params, x)[0][:, k])(jnp.asarray(pts, jnp.float32)))
    d = d.reshape(plan.shape[0], zs.size)
    out = np.full(plan.shape[0], z0)
    for m in range(plan.shape[0]):
        inside = np.nonzero(d[m] <= 0)[0]
        if inside.size == 0:
            continue
        j = inside[-1]
        if j + 1 < zs.size:
            t = d[m, j] / (d[m, j] - d[m, j + 1]) if d[m, j] != d[m, j + 1] else 0.0
            out[m] = zs[j] + t * (zs[j + 1] - zs[j])
        else:
            out[m] = zs[j]
    return out


class InundationRecord(Observer):
    """The ``inundation`` observer (module docstring).

    Running record: ``max_depth``, ``max_speed``, ``max_flux`` and ``wetted`` (bins,) in m,
    m/s, m^3/s^2 and 0/1; ``runup`` () the highest ground contact (m, height), its
    ``runup_time`` (s) and ``runup_point`` (D,) m; ``tip`` () this step's highest contact
    (m; the domain floor when nothing touches the ground)."""

    name: ClassVar[str] = "inundation"
    section: ClassVar[str] = "inundation"

    def __init__(self, scene):
        super().__init__(scene)
        self.ground = [w.name for w in scene.walls].index(ground_name(scene))
        self.lower, self.size, self.shape = bins(scene)
        self.n_bins = int(np.prod(self.shape))
        self.every = max(int(round(scene.config.inundation.interval / scene.dt)), 1)

    def init(self, n_particles: int, dtype):
        z = lambda *shape: jnp.zeros(shape, dtype)
        floor = jnp.asarray(self.scene.lower[-1], dtype)
        return {"max_depth": z(self.n_bins), "max_speed": z(self.n_bins), "max_flux": z(self.n_bins),
                "wetted": z(self.n_bins), "runup": floor, "runup_time": z(), "runup_point": z(self.scene.dim),
                "tip": floor, "below_since": jnp.asarray(-1.0, dtype), "sample_time": z()}

    def _bin(self, plan):
        flat = jnp.zeros(plan.shape[0], jnp.int32)
        for k, n in enumerate(self.shape):
            i = jnp.clip(jnp.floor((plan[:, k] - self.lower[k]) / self.size).astype(jnp.int32), 0, n - 1)
            flat = flat * n + i
        return flat

    def observe(self, obs: Observation):
        """Nothing at every step: :meth:`accumulate` samples the flow every ``inundation.interval``."""
        return {}

    def _sample(self, obs: Observation):
        scene = self.scene
        dim, nb = scene.dim, self.n_bins
        x, m = obs.position, obs.mass
        u2 = jnp.sum(obs.velocity**2, axis=-1)
        seg = self._bin(x[:, : dim - 1])
        sums = jax.ops.segment_sum(jnp.stack([m, m * u2], axis=1), seg, nb)          # one scatter
        area = self.size ** (dim - 1)
        depth = sums[:, 0] / (scene.config.material.rest_density * area)
        mean_u2 = sums[:, 1] / jnp.maximum(sums[:, 0], 1e-30)
        d, n = obs.rates.walls
        dg, ng = d[:, self.ground], n[:, self.ground]
        touching = (dg < scene.config.inundation.contact * scene.spacing) & (m > 0)
        contact = x - dg[:, None] * ng                                                # (N, D)
        wet = jax.ops.segment_max(touching.astype(x.dtype), self._bin(contact[:, : dim - 1]), nb)
        cz = jnp.where(touching, contact[:, -1], -jnp.inf)
        top = jnp.argmax(cz)
        floor = jnp.asarray(scene.lower[-1], x.dtype)
        tip = jnp.where(jnp.any(touching), cz[top], floor)
        return {"depth": depth, "speed": jnp.sqrt(mean_u2), "flux": depth * mean_u2, "wet": jnp.maximum(wet, 0.0),
                "tip": tip, "tip_point": contact[top]}

    def accumulate(self, running, step, obs: Observation):
        # the maxima of the depth, speed and flux are those of a flow that changes over many
        # acoustic steps: sampled every inundation.interval (the scatters cost ~1 ms per step on CPU)
        k = jnp.round(obs.time / obs.dt).astype(jnp.int32)
        return jax.lax.cond(k % self.every == 0, lambda: self._update(running, obs), lambda: running)

    def _update(self, running, obs):
        step = self._sample(obs)
        higher = step["tip"] > running["runup"]
        runup = jnp.where(higher, step["tip"], running["runup"])
        below = step["tip"] < runup - self.scene.config.inundation.drop * self.scene.spacing
        since = jnp.where(below, jnp.where(running["below_since"] < 0, obs.time, running["below_since"]), -1.0)
        return {**running, "below_since": since.astype(running["below_since"].dtype),
                "sample_time": obs.time.astype(running["sample_time"].dtype),
                "max_depth": jnp.maximum(running["max_depth"], step["depth"]),
                "max_speed": jnp.maximum(running["max_speed"], step["speed"]),
                "max_flux": jnp.maximum(running["max_flux"], step["flux"]),
                "wetted": jnp.maximum(running["wetted"], step["wet"]),
                "runup": runup,
                "runup_time": jnp.where(higher, obs.time, running["runup_time"]),
                "runup_point": jnp.where(higher, step["tip_point"], running["runup_point"]),
                "tip": step["tip"]}

    def finished(self, records) -> str | None:
        """Why the run can end (host check), or None: the run-up is over once it has climbed
        above the still-water level and the contact tip has since stayed ``inundation.drop``
        spacings below its highest point for ``inundation.hold`` s."""
        conf = self.scene.config.inundation
        if not conf.stop_after_runup:
            return None
        lv = level(self.scene)
        runup, since = float(records["runup"]), float(records["below_since"])
        drop = conf.drop * self.scene.spacing
        if (lv is None or runup > lv + drop) and since >= 0 and float(records["sample_time"]) - since >= conf.hold:
            return (f"the run-up is over (its highest contact z = {runup:.4g} m at t = {float(records['runup_time']):.3g} s; "
                    f"the tip has stayed {conf.drop:g} dx below it for {conf.hold:g} s)")
        return None

    def to_dataset(self, records):
        return to_dataset(self.scene, records)

    def summary(self, records) -> str:
        return summary(self.scene, records)


def limits(scene, records, ground: np.ndarray | None = None) -> dict:
    """Host numbers from the record: ``run_up`` (m above still water; the highest contact height
    if there is no still water), its time and cross-shore position, ``inundation_limit`` (the
    most landward wetted onshore bin's centre x, m; per alongshore bin in 3D), and the largest
    onshore depth, speed and momentum flux with where they occurred."""
    rec = {k: np.asarray(v) for k, v in records.items()}
    lv = level(scene)
    ground = ground_height(scene) if ground is None else ground
    onshore = ground > (lv if lv is not None else -np.inf)
    cs = centres(scene)
    shape = tuple(len(c) for c in cs)
    wet = (rec["wetted"] > 0) & onshore
    xs = np.meshgrid(*cs, indexing="ij")[0].reshape(-1)
    out = {"run_up": float(rec["runup"]) - (lv if lv is not None else 0.0),
           "run_up_time": float(rec["runup_time"]), "run_up_x": float(rec["runup_point"][0]),
           "level": lv}
    if scene.dim == 2:
        out["inundation_limit"] = float(xs[wet].max() + 0.5 * bins(scene)[1]) if wet.any() else float("nan")
    else:
        w2 = wet.reshape(shape)
        lim = np.where(w2.any(axis=0), np.where(w2, xs.reshape(shape), -np.inf).max(axis=0), np.nan)
        out["inundation_limit"] = lim + 0.5 * bins(scene)[1]
    for key in ("max_depth", "max_speed", "max_flux"):
        v = np.where(onshore, rec[key], 0.0)
        k = int(np.argmax(v))
        out[key] = float(v[k])
        out[key + "_x"] = float(xs[k])
    return out


def to_dataset(scene, records):
    """The record as an xarray Dataset (merged into ``impulse.nc``): per plan-view bin
    ``ground_z``, ``onshore``, ``max_depth``, ``max_speed``, ``max_momentum_flux``, ``wetted``;
    scalars ``run_up`` (m above still water), ``run_up_time``, ``run_up_x`` and, in 2D,
    ``inundation_limit`` (per alongshore bin in 3D)."""
    import xarray as xr

    from sphjax.post.cf import grid_axis_attrs
    rec = {k: np.asarray(v) for k, v in records.items()}
    cs = centres(scene)
    names = ["x", "y"][: scene.dim - 1]
    dims = [f"inundation_{a}" for a in names]
    ds = xr.Dataset()
    for k, (dname, c) in enumerate(zip(dims, cs)):
        ds.coords[dname] = (dname, c, {"units": "m", "long_name": f"inundation bin centre along {names[k]}",
                                       **grid_axis_attrs(scene, k)})
    shape = tuple(len(c) for c in cs)
    ground = ground_height(scene)
    lv = level(scene)
    lim = limits(scene, records, ground)
    put = lambda name, arr, units, long: ds.__setitem__(name, xr.Variable(dims, np.asarray(arr).reshape(shape),
                                                                          {"units": units, "long_name": long}))
    put("ground_z", ground, "m", f"ground height ({ground_name(scene)})")
    put("onshore", (ground > (lv if lv is not None else -np.inf)).astype(np.int8), "1",
        "1 where the ground is above the still-water level")
    put("max_depth", rec["max_depth"], "m", "largest water depth (column volume per plan area)")
    put("max_speed", rec["max_speed"], "m s-1", "largest depth-averaged flow speed")
    put("max_momentum_flux", rec["max_flux"], "m3 s-2", "largest momentum flux h U^2 per unit width and density")
    put("wetted", (rec["wetted"] > 0).astype(np.int8), "1", "1 where water touched the ground")
    ds["run_up"] = xr.Variable((), lim["run_up"], {"units": "m", "long_name": (
        "highest ground contact above the still-water level" if lv is not None else "highest ground contact height")})
    ds["run_up_time"] = xr.Variable((), lim["run_up_time"], {"units": "s", "long_name": "simulated time of the run-up"})
    ds["run_up_x"] = xr.Variable((), lim["run_up_x"], {"units": "m", "long_name": "cross-shore position of the run-up"})
    if scene.dim == 2:
        ds["inundation_limit"] = xr.Variable((), lim["inundation_limit"], {
            "units": "m", "long_name": "most landward wetted onshore point (x)"})
    else:
        ds["inundation_limit"] = xr.Variable((dims[1],), lim["inundation_limit"], {
            "units": "m", "long_name": "most landward wetted onshore point (x) per alongshore bin"})
    ds.attrs["inundation_ground"] = ground_name(scene)
    return ds


def summary(scene, records) -> str:
    lim = limits(scene, records)
    per = "2D: per m of span" if scene.dim == 2 else ""
    lv = lim["level"]
    ref = f"above still water (z = {lv:g} m)" if lv is not None else "height"
    lim_x = (f"{lim['inundation_limit']:.4g} m" if scene.dim == 2
             else f"{np.nanmax(lim['inundation_limit']):.4g} m (farthest; per alongshore bin in impulse.nc)")
    lines = [f"run-up           {lim['run_up']:.4g} m {ref} at t = {lim['run_up_time']:.3g} s, x = {lim['run_up_x']:.4g} m; "
             f"inundation limit x = {lim_x}",
             f"onshore maxima   depth {lim['max_depth']:.3g} m (x = {lim['max_depth_x']:.4g} m), "
             f"speed {lim['max_speed']:.3g} m/s (x = {lim['max_speed_x']:.4g} m), "
             f"momentum flux h U^2 {lim['max_flux']:.3g} m^3/s^2 (x = {lim['max_flux_x']:.4g} m)" + (f" [{per}]" if per else "")]
    return "\n".join(lines)
