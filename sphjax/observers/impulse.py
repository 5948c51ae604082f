"""The shore-impulse record: every impulse the fluid deals to every solid, accumulated
inside the jitted step (so it is differentiable and costs no host round trips).

At each step the force a fluid particle exerts on wall body b is equal and opposite to
the wall force it feels, F_ib = -m_i a_ib (each body's share of every effect's wall terms,
the ``wall_friction`` shear included when the scene has it); F_ib dt is accumulated

* per particle of contact (the normal impulse each particle dealt to each part),
* into bins on the solid's surface, located by the contact point x_i - d_ib n_ib:
  in 2D along x for the coast and solids (the shore's arc length is given as a
  coordinate of the output) and along the wall for vertical domain walls; in 3D on a
  plan-view (x, y) grid (vertical domain walls: on their own plane),
* per part: by default the coast, each named solid and the wavemaker are parts of their
  own, and so is the shore when it is a domain face (``impulse.parts`` names others, or
  ``all`` for every face of the domain box); the walls not recorded on their own are one
  part, ``other``, with its total impulse, peaks and one bin (its sum), no surface map.
  That part's force is the particle's whole wall force less the recorded parts' share, so
  the walls' per-body split is computed only for the recorded parts (on the 2D beach that
  split was most of the record's cost, with the box's four faces split out too).

Also kept: the total impulse vector and the peak total force (with its time) of each
part; the **dynamic** load, the part beyond the still-water load (``still_normal``,
``still_force``: the mean load of a companion run with the water at rest, set by the runner,
see ``impulse.still_water``; zero without one), so that a tank at rest records none of it;
the **onshore** load, from contacts above the still-water level (the shore above the
still-water line, a building on it, a breakwater's emerged crest); and the peak wall pressure per bin (the largest pressure of a particle within h
of the wall).  Units: N s for impulses, N for forces, Pa for pressures (per metre of
span in 2D).

The record is the ``impulse`` observer's (:class:`ImpulseRecord`): the rollout carries it
in ``records["impulse"]``, and scenes that do not list ``impulse`` compile none of it.
"""
from __future__ import annotations

import dataclasses
import math

from typing import ClassVar

import jax
import jax.numpy as jnp
import numpy as np

from sphjax.errors import ConfigError
from sphjax.observers.base import Observation, Observer


@dataclasses.dataclass(frozen=True)
class PartGrid:
    """Bins of one part: ``axes`` (1 or 2 coordinate axes), ``lower`` corner, ``size`` of a
    bin and ``shape`` (bins per axis), all static."""

    name: str
    axes: tuple
    lower: tuple
    size: float
    shape: tuple

    @property
    def n_bins(self) -> int:
        return int(np.prod(self.shape))

    def centres(self, k: int) -> np.ndarray:
        return self.lower[k] + self.size * (np.arange(self.shape[k]) + 0.5)


OTHER = "other"          # the part of the walls not recorded on their own


def bin_axes(scene, body) -> tuple:
    """Coordinate axes along which a body's surface is binned."""
    dim = scene.dim
    if body.kind == "plane" and body.axis != dim - 1:
        # a vertical domain wall: bin on its own plane
        return tuple(a for a in range(dim) if a != body.axis)
    return tuple(range(dim - 1))                     # plan view: x (2D), (x, y) (3D)


def recorded_bodies(scene) -> tuple:
    """Indices into ``scene.walls`` of the walls recorded as parts of their own
    (``impulse.parts``; by default every wall but the domain box's faces, plus the shore)."""
    conf = scene.config.impulse
    if conf.parts == "all":
        return tuple(range(len(scene.walls)))
    chosen = set(conf.parts) if conf.parts is not None else {b.name for b in scene.walls if b.kind != "plane"}
    if conf.shore:
        chosen.add(conf.shore)
    return tuple(k for k, b in enumerate(scene.walls) if b.name in chosen)


def other_bodies(scene) -> tuple:
    """Indices into ``scene.walls`` of the walls recorded together as the part ``other``."""
    own = set(recorded_bodies(scene))
    return tuple(k for k in range(len(scene.walls)) if k not in own)


def layout(scene) -> tuple:
    """One :class:`PartGrid` per recorded wall (``recorded_bodies`` order), then one for
    ``other`` (no axes, a single bin) if any wall is not recorded on its own."""
    conf = scene.config.impulse
    size = conf.bin_size or 4.0 * scene.spacing
    lo, hi = np.asarray(scene.lower, float), np.asarray(scene.upper, float)
    parts = []
    for k in recorded_bodies(scene):
        body = scene.walls[k]
        axes = bin_axes(scene, body)
        shape = tuple(max(int(math.ceil((hi[a] - lo[a]) / size - 1e-9)), 1) for a in axes)
        parts.append(PartGrid(body.name, axes, tuple(float(lo[a]) for a in axes), float(size), shape))
    if other_bodies(scene):
        parts.append(PartGrid(OTHER, (), (), float(size), ()))
    return tuple(parts)


def still_level(scene) -> float | None:
    """The still-water level (m along the vertical axis): ``impulse.level``, else the highest
    level of the scene's water regions, else None (no still water)."""
    if scene.config.impulse.level is not None:
        return float(scene.config.impulse.level)
    levels = [b.region.level for b in scene.config.fluid if b.region.kind == "water"]
    return float(max(levels)) if levels else None


def has_wave(conf) -> bool:
    """A scene with something to subtract a still-water load from: a solitary wave or a wavemaker."""
    return ("wavemaker.piston" in conf.effects
            or any(b.initial.type == "solitary_wave" for b in conf.fluid))


def needs_still_water(conf) -> bool:
    """Whether a run of ``conf`` runs a still-water companion (``impulse.still_water``)."""
    sw = conf.impulse.still_water
    if "impulse" not in conf.effects or conf.impulse.history:
        return False
    if sw == "auto":
        return has_wave(conf)
    return bool(sw)


def check_parts(conf, names: list[str]) -> None:
    """The walls that ``impulse.shore`` and ``impulse.parts`` (the config section ``conf``) name
    must be among ``names``; raises ConfigError naming the key."""
    known = ", ".join(names)
    if OTHER in names:
        raise ConfigError(f"impulse: a wall named {OTHER!r} clashes with the record's part of that name "
                          "(the walls not recorded on their own); rename the solid")
    if conf.shore is not None and conf.shore not in names:
        raise ConfigError(f"impulse.shore: no wall named {conf.shore!r}; the walls are {known}")
    if isinstance(conf.parts, list):
        for k, name in enumerate(conf.parts):
            if name not in names:
                raise ConfigError(f"impulse.parts.{k}: no wall named {name!r}; the walls are {known}")


def part_of_body(scene) -> np.ndarray:
    """(B,) the part index of each wall in ``scene.walls``."""
    rec = recorded_bodies(scene)
    return np.array([rec.index(k) if k in rec else len(rec) for k in range(len(scene.walls))], np.int32)


def _bin_index(parts, contact):
    """Flat bin index (N, B) of contact points (N, B, D); clipped to each part's grid."""
    cols = []
    for b, p in enumerate(parts):
        flat = jnp.zeros(contact.shape[0], jnp.int32)
        for k, a in enumerate(p.axes):
            i = jnp.floor((contact[:, b, a] - p.lower[k]) / p.size).astype(jnp.int32)
            i = jnp.clip(i, 0, p.shape[k] - 1)
            flat = flat * p.shape[k] + i
        cols.append(flat)
    return jnp.stack(cols, axis=1)


def part_accelerations(scene, recorded, particle_total, pair_part, distance):
    """Per-part wall acceleration (N, P, D).

    Args:
      recorded: (N, R, D) each recorded wall's share of the wall terms (box-corner
        corrections go to the body whose normal they act along).
      particle_total: (N, D) the wall terms of all bodies.
      pair_part: (N, D) the wall forces with no per-body split (the tangential pressure
        continuation), given to the part of each particle's nearest wall.
      distance: (N, B) distance to each wall.

    Part ``other`` (if any) takes the per-particle term less the recorded walls' share."""
    n_parts = len(layout(scene))
    per = recorded
    if n_parts > recorded.shape[1]:
        per = jnp.concatenate([recorded, (particle_total - jnp.sum(recorded, axis=1))[:, None, :]], axis=1)
    part = jnp.asarray(part_of_body(scene))[jnp.argmin(distance, axis=1)]
    nearest = jax.nn.one_hot(part, n_parts, dtype=pair_part.dtype)
    return per + nearest[..., None] * pair_part[:, None, :]


class ImpulseRecord(Observer):
    """The ``impulse`` observer: the loads the fluid puts on each wall part, integrated over
    the run (module docstring).

    Running record (``init``), per part P and bin (padded to the most bins of a part):
    ``impulse`` (P, bins, D) and ``normal_impulse`` (P, bins), N s; ``peak_pressure``
    (P, bins), Pa; ``peak_bin_force`` (P, bins), N; ``total_impulse`` (P, D), N s;
    ``peak_force`` (P,), N, and ``peak_force_time`` (P,), s; ``contact_impulse`` (N, P), the
    normal impulse each particle dealt to each part, N s, in original particle order; the
    still-water loads ``still_normal`` (P, bins) and ``still_force`` (P, D), N (constants,
    set before the run); the dynamic ``dynamic_normal_impulse`` (P, bins),
    ``dynamic_impulse`` (P, D), ``peak_dynamic_force`` (P,) with its time and
    ``peak_dynamic_bin_force`` (P, bins); the onshore ``onshore_impulse``,
    ``peak_onshore_force`` and its time (P,).
    """

    name: ClassVar[str] = "impulse"
    section: ClassVar[str] = "impulse"

    def __init__(self, scene):
        super().__init__(scene)
        self.parts = layout(scene)
        self.recorded = recorded_bodies(scene)
        self.others = other_bodies(scene)
        self.history = bool(scene.config.impulse.history)
        self.filter = float(scene.config.impulse.filter)
        level = still_level(scene)
        self.level = -np.inf if level is None else level

    def init(self, n_particles: int, dtype):
        nb = max(p.n_bins for p in self.parts)
        n_parts, dim = len(self.parts), self.scene.dim
        z = lambda *shape: jnp.zeros(shape, dtype)
        return {
            "impulse": z(n_parts, nb, dim),            # sum F dt per bin, N s
            "normal_impulse": z(n_parts, nb),           # sum (F . -n) dt per bin, N s
            "peak_pressure": z(n_parts, nb),            # max wall pressure per bin, Pa
            "peak_bin_force": z(n_parts, nb),           # max normal force per bin, N
            "total_impulse": z(n_parts, dim),           # N s
            "peak_force": z(n_parts),                   # max |sum F| over time, N
            "peak_force_time": z(n_parts),              # s
            "contact_impulse": z(n_particles, n_parts),  # per particle (original order), N s
            "still_normal": z(1, n_parts, nb),          # still-water normal force per frame and bin (runner), N
            "still_force": z(1, n_parts, dim),          # still-water force per step on each part (runner), N
            "dynamic_normal_impulse": z(n_parts, nb),   # sum (F.-n - still) dt per bin, N s
            "dynamic_impulse": z(n_parts, dim),         # sum (F - still) dt per part, N s
            "peak_dynamic_force": z(n_parts),           # max |F - still| over time, N
            "peak_dynamic_force_time": z(n_parts),      # s
            "peak_dynamic_bin_force": z(n_parts, nb),   # max (F.-n - still) per bin, N
            "onshore_impulse": z(n_parts),              # normal impulse from contacts above still water, N s
            "peak_onshore_force": z(n_parts),           # max normal force from them, N
            "peak_onshore_force_time": z(n_parts),      # s
            "filtered_dynamic_force": z(n_parts, dim),  # low-passed dynamic force (impulse.filter), N
            "filtered_onshore_force": z(n_parts),       # low-passed onshore normal force, N
            **({"force_history": z(self.scene.n_frames * self.scene.steps_per_frame, n_parts, dim),
                "bin_history": z(self.scene.n_frames, n_parts, nb)} if self.history else {}),
        }

    def observe(self, obs: Observation):
        """This step's loads: per-bin force (P, bins, D) and normal force (P, bins) in N,
        per-bin largest wall pressure (P, bins) in Pa, each part's force (P, D) in N and
        each particle's normal force on each part (N, P) in N.  Part ``other``'s normal
        force is taken along the normal of its nearest wall (exact away from the corners
        where two of its walls meet) and it has one bin, its sum."""
        scene, parts = self.scene, self.parts
        rec, other = list(self.recorded), list(self.others)
        aux = obs.rates
        d, n = aux.walls
        part_acc = part_accelerations(scene, aux.wall_body_acceleration(rec), aux.wall_acceleration,
                                      aux.wall_unsplit_acceleration, d)
        n_rec, dim = len(rec), scene.dim
        nb = max(p.n_bins for p in parts)
        d_p, n_p = d[:, rec], n[:, rec]                              # (N, R), (N, R, D)
        if other:
            d_o = d[:, other]
            k = jnp.argmin(d_o, axis=1)
            n_o = jnp.take_along_axis(n[:, other], k[:, None, None], axis=1)
            d_p = jnp.concatenate([d_p, jnp.min(d_o, axis=1)[:, None]], axis=1)
            n_p = jnp.concatenate([n_p, n_o], axis=1)
        force = -obs.mass[:, None, None] * part_acc                  # (N, P, D) on the part
        normal = -jnp.sum(force * n_p, axis=-1)                      # (N, P), > 0 pushing into it
        near = d_p < scene.smoothing_length
        wall_p = jnp.where(near, obs.pressure[:, None], 0.0)         # (N, P)
        bin_force = jnp.zeros((0, nb, dim), force.dtype)
        bin_normal = bin_p = jnp.zeros((0, nb), force.dtype)
        if n_rec:
            contact = obs.position[:, None, :] - d_p[:, :n_rec, None] * n_p[:, :n_rec]
            seg = (_bin_index(parts[:n_rec], contact) + nb * jnp.arange(n_rec)[None, :]).reshape(-1)
            # force and normal force binned in one scatter (each scatter is a serial loop on CPU)
            packed = jnp.concatenate([force[:, :n_rec], normal[:, :n_rec, None]], axis=-1).reshape(-1, dim + 1)
            binned = jax.ops.segment_sum(packed, seg, n_rec * nb).reshape(n_rec, nb, dim + 1)
            bin_force, bin_normal = binned[..., :dim], binned[..., dim]
            bin_p = jax.ops.segment_max(wall_p[:, :n_rec].reshape(-1), seg, n_rec * nb).reshape(n_rec, nb)
        if other:
            first = lambda v: jnp.pad(v[None, None], ((0, 0), (0, nb - 1)) + ((0, 0),) * v.ndim)   # the one bin
            bin_force = jnp.concatenate([bin_force, first(jnp.sum(force[:, -1], axis=0))])
            bin_normal = jnp.concatenate([bin_normal, first(jnp.sum(normal[:, -1]))])
            bin_p = jnp.concatenate([bin_p, first(jnp.max(wall_p[:, -1]))])
        # contacts above the still-water level: the onshore load
        vertical = scene.dim - 1
        contact_z = obs.position[:, None, vertical] - d_p * n_p[..., vertical]          # (N, P)
        onshore = jnp.sum(jnp.where(contact_z > self.level, normal, 0.0), axis=0)
        return {"bin_force": bin_force, "bin_normal": bin_normal, "bin_pressure": bin_p,
                "part_force": jnp.sum(force, axis=0), "contact": normal, "onshore": onshore}

    def accumulate(self, running, step, obs: Observation):
        dt = obs.dt
        part_force = step["part_force"]
        mag = jnp.sqrt(jnp.sum(part_force**2, axis=-1))
        new_peak = mag > running["peak_force"]
        # this step's index and frame (the still-water run's loads at the same time)
        k = jnp.round(obs.time / dt).astype(jnp.int32) - 1
        frame = k // self.scene.steps_per_frame
        hist, bins_still = running["still_force"], running["still_normal"]
        dyn = part_force - hist[jnp.clip(k, 0, hist.shape[0] - 1)]
        # peaks of the low-passed forces (first-order filter of time constant impulse.filter):
        # the raw wall force carries the acoustic noise of weak compressibility
        w = jnp.minimum(dt / self.filter, 1.0) if self.filter > 0 else 1.0
        dyn_f = running["filtered_dynamic_force"] + w * (dyn - running["filtered_dynamic_force"])
        dyn_mag = jnp.sqrt(jnp.sum(dyn_f**2, axis=-1))
        new_dyn = dyn_mag > running["peak_dynamic_force"]
        dyn_bin = step["bin_normal"] - bins_still[jnp.clip(frame, 0, bins_still.shape[0] - 1)]
        extra = {}
        if self.history:
            extra = {"force_history": running["force_history"].at[k].set(part_force),
                     "bin_history": running["bin_history"].at[frame].add(dt * step["bin_normal"])}
        onshore = running["filtered_onshore_force"] + w * (step["onshore"] - running["filtered_onshore_force"])
        new_on = onshore > running["peak_onshore_force"]
        return {
            **running,                      # the constants (still-water loads) pass through
            "impulse": running["impulse"] + dt * step["bin_force"],
            "normal_impulse": running["normal_impulse"] + dt * step["bin_normal"],
            "peak_pressure": jnp.maximum(running["peak_pressure"], step["bin_pressure"]),
            "peak_bin_force": jnp.maximum(running["peak_bin_force"], step["bin_normal"]),
            "total_impulse": running["total_impulse"] + dt * part_force,
            "peak_force": jnp.where(new_peak, mag, running["peak_force"]),
            "peak_force_time": jnp.where(new_peak, obs.time, running["peak_force_time"]),
            "contact_impulse": running["contact_impulse"].at[obs.particle_id].add(
                dt * step["contact"], unique_indices=True),
            "dynamic_normal_impulse": running["dynamic_normal_impulse"] + dt * dyn_bin,
            "dynamic_impulse": running["dynamic_impulse"] + dt * dyn,
            "peak_dynamic_force": jnp.where(new_dyn, dyn_mag, running["peak_dynamic_force"]),
            "peak_dynamic_force_time": jnp.where(new_dyn, obs.time, running["peak_dynamic_force_time"]),
            "peak_dynamic_bin_force": jnp.maximum(running["peak_dynamic_bin_force"], dyn_bin),
            "onshore_impulse": running["onshore_impulse"] + dt * step["onshore"],
            "filtered_dynamic_force": dyn_f,
            "filtered_onshore_force": onshore,
            "peak_onshore_force": jnp.where(new_on, onshore, running["peak_onshore_force"]),
            "peak_onshore_force_time": jnp.where(new_on, obs.time, running["peak_onshore_force_time"]),
            **extra,
        }

    def to_dataset(self, records):
        return to_dataset(self.scene, records)

    def summary(self, records) -> str:
        return summary(self.scene, records)


# ------------------------------------------------------------------ losses (differentiable)
def part_index(scene, name: str) -> int:
    """Index of part ``name`` in the record (see :func:`layout`)."""
    names = [p.name for p in layout(scene)]
    if name not in names:
        if name in [b.name for b in scene.walls]:
            raise KeyError(f"impulse: the wall {name!r} is recorded within the part {OTHER!r}, not on its own; "
                           f"list it in impulse.parts (or set impulse.parts: all)")
        raise KeyError(f"impulse: no wall part named {name!r}; parts are {', '.join(names)}")
    return names.index(name)


def shore_name(scene) -> str:
    """The protected part: ``impulse.shore``, else the coast, else an error."""
    conf = scene.config.impulse
    if conf.shore:
        return conf.shore
    if scene.config.coast is not None:
        return scene.config.coast.name
    raise KeyError("impulse.shore: name the protected part (a coast or solid name, or domain.upper.0, ...)")


def protected_mask(scene, part: str) -> np.ndarray:
    """(bins,) 1 for the bins of ``part`` whose centres lie in ``impulse.protected``
    (all bins if it is not given), 0 elsewhere; padded to the record's bin count."""
    parts = layout(scene)
    p = parts[part_index(scene, part)]
    nb = max(q.n_bins for q in parts)
    mask = np.zeros(nb)
    grid = np.meshgrid(*[p.centres(k) for k in range(len(p.axes))], indexing="ij")
    inside = np.ones(p.shape, bool)
    prot = scene.config.impulse.protected
    if prot is not None:
        for k, a in enumerate(p.axes):
            if a < len(prot.lower):
                inside &= (grid[k] >= prot.lower[a]) & (grid[k] <= prot.upper[a])
    mask[: p.n_bins] = inside.reshape(-1)
    return mask


def shore_impulse(scene, records, kind: str = "total", part: str | None = None):
    """Scalar loss from a record: ``total`` (sum of the normal impulse over the part),
    ``peak`` (its largest bin, a log-sum-exp soft maximum at 1 % of the peak), or
    ``protected`` (sum over the ``impulse.protected`` stretch).  N s."""
    part = part or shore_name(scene)
    k = part_index(scene, part)
    bins = records["normal_impulse"][k]
    if kind == "total":
        return jnp.sum(bins)
    if kind == "protected":
        return jnp.sum(bins * jnp.asarray(protected_mask(scene, part), bins.dtype))
    if kind == "peak":
        nbins = layout(scene)[k].n_bins
        mask = (protected_mask(scene, part) if scene.config.impulse.protected is not None
                else np.pad(np.ones(nbins), (0, bins.shape[0] - nbins)))
        z = jnp.where(jnp.asarray(mask) > 0, bins, -jnp.inf)
        # soft maximum at a temperature of 1 % of the peak: above the true peak by at
        # most 0.01 ln(bins) of it, and smooth in the parameters
        tau = 0.01 * jax.lax.stop_gradient(jnp.maximum(jnp.max(jnp.abs(jnp.where(mask > 0, bins, 0.0))), 1e-12))
        return tau * jax.nn.logsumexp(z / tau)
    raise ValueError(f"impulse loss kind {kind!r}: use total, peak or protected")


# ------------------------------------------------------------------ output
def to_dataset(scene, records):
    """The record (:meth:`ImpulseRecord.init`'s keys, numpy or jax arrays) as an xarray
    Dataset (coordinates in m), for ``impulse.nc``.

    Per part ``<p>``: ``<p>_impulse(<p>_u[, <p>_v], dim)``, ``<p>_normal_impulse``,
    ``<p>_peak_pressure``, ``<p>_peak_bin_force``; and over parts: ``total_impulse(part, dim)``,
    ``peak_force(part)``, ``peak_force_time(part)``; ``contact_impulse(particle, part)`` if
    the record holds it.
    """
    import xarray as xr

    from sphjax.post.cf import cf_attrs, grid_axis_attrs

    parts = layout(scene)
    dims = ["x", "y", "z"][: scene.dim]
    rec = {k: np.asarray(v) for k, v in records.items()}
    ds = xr.Dataset(coords={"part": ("part", [p.name for p in parts]), "dim": ("dim", dims)})
    for k, p in enumerate(parts):
        key = p.name.replace(".", "_")
        bdims = [f"{key}_{dims[a]}" for a in p.axes]
        for bd, kk in zip(bdims, range(len(p.axes))):
            ds.coords[bd] = (bd, p.centres(kk), {"units": "m", "long_name": f"bin centre along {dims[p.axes[kk]]}",
                                                 **grid_axis_attrs(scene, p.axes[kk])})
        nbins = p.n_bins
        def put(name, arr, units, long, extra=()):
            ds[f"{key}_{name}"] = xr.Variable(bdims + list(extra), arr[:nbins].reshape(p.shape + arr.shape[1:]),
                                              {"units": units, "long_name": f"{long} on {p.name}"})
        put("impulse", rec["impulse"][k], "N s", "impulse vector per bin", ["dim"])
        put("normal_impulse", rec["normal_impulse"][k], "N s", "normal impulse per bin (into the solid)")
        put("peak_pressure", rec["peak_pressure"][k], "Pa", "peak wall pressure per bin")
        put("peak_bin_force", rec["peak_bin_force"][k], "N", "peak normal force per bin")
        if "dynamic_normal_impulse" in rec:
            put("dynamic_normal_impulse", rec["dynamic_normal_impulse"][k], "N s",
                "dynamic normal impulse per bin (beyond the still-water load)")
            put("peak_dynamic_bin_force", rec["peak_dynamic_bin_force"][k], "N",
                "peak dynamic normal force per bin (beyond the still-water load)")
            put("still_normal_force", rec["still_normal"][:, k].mean(axis=0), "N",
                "still-water normal force per bin (mean over the still-water run)")
    ds["total_impulse"] = xr.Variable(("part", "dim"), rec["total_impulse"],
                                      {"units": "N s", "long_name": "impulse vector on each part (sum over its bins)"})
    ds["peak_force"] = xr.Variable(("part",), rec["peak_force"], {"units": "N", "long_name": "peak |total force|"})
    # a time of the run (s since its start, like result.nc's time axis), but a data variable,
    # not a time coordinate: long_name only (standard_name time would ask for a calendar epoch)
    ds["peak_force_time"] = xr.Variable(("part",), rec["peak_force_time"],
                                        {"units": "s", "long_name": "simulated time of the peak |total force|"})
    if "dynamic_impulse" in rec:
        ds["dynamic_impulse"] = xr.Variable(("part", "dim"), rec["dynamic_impulse"], {
            "units": "N s", "long_name": "impulse vector beyond the still-water load on each part"})
        ds["still_force"] = xr.Variable(("part", "dim"), rec["still_force"].mean(axis=0), {
            "units": "N", "long_name": "still-water force vector on each part (mean over the still-water run)"})
        ds["dynamic_normal_impulse"] = xr.Variable(("part",), rec["dynamic_normal_impulse"].sum(axis=1), {
            "units": "N s", "long_name": "normal impulse beyond the still-water load on each part (sum over its bins)"})
        for name, units, long in (
                ("peak_dynamic_force", "N", "peak |force - still-water force|"),
                ("peak_dynamic_force_time", "s", "simulated time of the peak dynamic force"),
                ("onshore_impulse", "N s", "normal impulse from contacts above the still-water level"),
                ("peak_onshore_force", "N", "peak normal force from contacts above the still-water level"),
                ("peak_onshore_force_time", "s", "simulated time of the peak onshore force")):
            ds[name] = xr.Variable(("part",), rec[name], {"units": units, "long_name": long})
        ds["peak_pressure_max"] = xr.Variable(("part",), rec["peak_pressure"].max(axis=1), {
            "units": "Pa", "long_name": "peak wall pressure on each part (largest over its bins)"})
    if "contact_impulse" in rec:
        ci = rec["contact_impulse"]
        ds["contact_impulse"] = xr.Variable(("particle", "part"), ci,
                                            {"units": "N s", "long_name": "normal impulse dealt by each particle"})
    # the shore's arc length along its bins (2D coasts: s(x) of the profile)
    if scene.dim == 2 and scene.grids:
        for name, grid in scene.grids.items():
            if name not in [p.name for p in parts]:
                continue
            key = name.replace(".", "_")
            xs = ds[f"{key}_x"].values
            zs = np.array([_surface_height(grid, x) for x in xs])
            s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(xs), np.diff(zs)))])
            ds.coords[f"{key}_arc_length"] = (f"{key}_x", s, {"units": "m", "long_name": "arc length along the shore"})
            ds.coords[f"{key}_surface_z"] = (f"{key}_x", zs, {"units": "m", "long_name": "shore height"})
    if other_bodies(scene):
        ds.attrs["other"] = ("the walls recorded together as the part 'other' (one bin, its sum): "
                             + ", ".join(scene.walls[k].name for k in other_bodies(scene)))
    ds.attrs["shore"] = _safe_shore(scene)
    level = still_level(scene)
    ds.attrs["still_water_level_m"] = "none" if level is None else level
    ds.attrs["still_water_run_s"] = (float(rec["still_water_run_s"]) if "still_water_run_s" in rec
                                     else "none: the dynamic load is the whole load")
    ds.attrs.update(cf_attrs(f"sphjax shore-impulse record of scene {scene.name}",
                             f"weakly compressible SPH, {scene.dim}D, {scene.dtype}: the wall impulse accumulated "
                             "over the run (docs/impulse.md)"))
    ds["part"].attrs["long_name"] = "wall part (a solid, a domain face or 'other')"
    ds["dim"].attrs["long_name"] = "spatial dimension (axis of the impulse vectors)"
    return ds


def _safe_shore(scene):
    try:
        return shore_name(scene)
    except KeyError:
        return ""


def _surface_height(grid, x):
    """Highest z where the 2D grid SDF column at x changes sign (the ground surface)."""
    vals = np.asarray(grid.values)
    ix = int(np.clip(round((x - grid.origin[0]) / grid.spacing[0]), 0, vals.shape[0] - 1))
    col = vals[ix]
    zs = grid.origin[1] + grid.spacing[1] * np.arange(col.size)
    inside = np.nonzero(col < 0)[0]
    if inside.size == 0:
        return float(zs[0])
    k = inside[-1]
    if k + 1 < col.size:
        t = col[k] / (col[k] - col[k + 1])
        return float(zs[k] + t * (zs[k + 1] - zs[k]))
    return float(zs[k])


def with_still_water(records: dict, still: dict, frame_interval: float, duration: float) -> dict:
    """The zeroed running record ``records`` with the still-water loads of a companion run at
    rest over the same horizon (its record ``still``, kept with ``impulse.history``): its force
    on each part at every step and its mean normal force per bin over every frame, subtracted
    from the same step's loads to give the dynamic load; ``duration``: the companion's length, s."""
    out = dict(records)
    dt = np.asarray(records["still_normal"]).dtype
    out["still_force"] = np.asarray(still["force_history"], dt)
    out["still_normal"] = (np.asarray(still["bin_history"], float) / frame_interval).astype(dt)
    out["still_water_run_s"] = np.asarray(duration, dt)
    return out


def part_loads(scene, records) -> dict:
    """Per part, the loads a coastal engineer reads (host floats): {name: {impulse, dynamic_impulse,
    onshore_impulse (N s), peak_force, peak_dynamic_force, peak_onshore_force (N) and their
    times (s), peak_pressure (Pa), still_force (N)}}.  Impulses are normal (into the part)."""
    rec = {k: np.asarray(v) for k, v in records.items()}
    out = {}
    for k, b in enumerate(layout(scene)):
        d = {"impulse": float(rec["normal_impulse"][k].sum()),
             "peak_force": float(rec["peak_force"][k]), "peak_force_time": float(rec["peak_force_time"][k]),
             "peak_pressure": float(rec["peak_pressure"][k].max())}
        if "dynamic_normal_impulse" in rec:
            d.update({"dynamic_impulse": float(rec["dynamic_normal_impulse"][k].sum()),
                      "peak_dynamic_force": float(rec["peak_dynamic_force"][k]),
                      "peak_dynamic_force_time": float(rec["peak_dynamic_force_time"][k]),
                      "onshore_impulse": float(rec["onshore_impulse"][k]),
                      "peak_onshore_force": float(rec["peak_onshore_force"][k]),
                      "peak_onshore_force_time": float(rec["peak_onshore_force_time"][k]),
                      "still_force": float(np.linalg.norm(rec["still_force"][:, k].mean(axis=0)))})
        out[b.name] = d
    return out


def summary(scene, records) -> str:
    """A few lines per part: its normal impulse, the dynamic part of it (beyond the still-water
    load) and the onshore part (contacts above the still-water level), peak forces with their
    times and the peak wall pressure."""
    per = "/m" if scene.dim == 2 else ""
    has_still = "still_water_run_s" in records
    level = still_level(scene)
    lines = []
    if "dynamic_normal_impulse" in records:
        lines.append("loads            " + (
            f"dynamic = beyond the still-water load (a {float(records['still_water_run_s']):g} s run at rest, step by step); "
            if has_still else "no still-water run: dynamic = the whole load; ")
            + ("onshore = contacts above the still-water level "
               + (f"z = {level:g} m" if level is not None else "(none: every contact)"))
            + (" (2D: per metre of span)" if scene.dim == 2 else ""))
    for name, d in part_loads(scene, records).items():
        if d["impulse"] == 0 and d["peak_force"] == 0:
            continue
        lines.append(f"impulse {name:<16} normal {d['impulse']:10.4g} N s{per}, peak force {d['peak_force']:9.4g} N{per} "
                     f"at t = {d['peak_force_time']:.3g} s, peak pressure {d['peak_pressure'] / 1e3:.3g} kPa")
        if "dynamic_impulse" in d:
            lines.append(f"        {'':<16} dynamic {d['dynamic_impulse']:9.4g} N s{per}, peak dynamic force "
                         f"{d['peak_dynamic_force']:9.4g} N{per} at t = {d['peak_dynamic_force_time']:.3g} s"
                         + (f"; onshore {d['onshore_impulse']:9.4g} N s{per}, peak {d['peak_onshore_force']:.4g} "
                            f"N{per} at t = {d['peak_onshore_force_time']:.3g} s" if d["onshore_impulse"] else ""))
    return "\n".join(lines)
